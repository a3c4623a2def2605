//! Development driver: solve the reference from scratch at several RK4 steps of the shooting
//! arcs and print m_f, t_f, the residual and the time (the step convergence of Table 4.1).
//! `cargo run --release --example solve_reference`
use ascentmc::{Problem, Reference, SolveSettings};

fn main() {
    let p = Problem::default();
    for dt in [1.0, 0.5, 0.25, 0.125] {
        let s = SolveSettings {
            dt,
            ..SolveSettings::default()
        };
        let t = std::time::Instant::now();
        match Reference::solve(&p, &s) {
            Ok(r) => {
                let m = r.summary();
                println!(
                    "dt={dt}: m_f = {:.4} kg, t_f = {:.5} s, |F| = {:.2e}, {} Newton iterations, {:?}",
                    m.m_f_kg,
                    m.t_f_s,
                    m.residual_norm,
                    m.newton_iterations,
                    t.elapsed()
                );
            }
            Err(e) => println!("dt={dt}: failed after {:?}: {e}", t.elapsed()),
        }
    }
}
