//! Development driver: solve the reference from scratch at several steps and print m_f, t_f.
//! `cargo run --release --example solve_reference`
use ascentmc::model::scales;
use ascentmc::ocp::start::*;
use ascentmc::ocp::Problem;
fn main() {
    let p = Problem::default();
    for dt in [1.0, 0.5, 0.25, 0.125] {
        let s = SolveSettings {
            dt,
            ..SolveSettings::default()
        };
        let t = std::time::Instant::now();
        match solve_from_scratch(&p, &s) {
            Ok((sys, x, log)) => {
                let ends = sys.arc_ends(&x);
                println!(
                    "dt={dt}: m_f = {:.4} kg, t_f = {:.5} s, |F| = {:.2e}, {} Newton iterations, {:?}",
                    ends.last().unwrap()[3] * scales::MASS,
                    x[sys.cols.t_f()] * scales::time(),
                    sys.residual(&x).norm(),
                    log.residual_history.len(),
                    t.elapsed()
                );
            }
            Err(e) => println!("dt={dt}: failed after {:?}: {e}", t.elapsed()),
        }
    }
}
