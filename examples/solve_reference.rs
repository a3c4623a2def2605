//! Development driver for the automatic start: vacuum shape search, then continuation.
//! `cargo run --release --example solve_reference` (work in progress: the vacuum search does not
//! converge yet, see src/ocp/start.rs).
use ascentmc::ocp::start::*;
use ascentmc::ocp::Problem;
use ascentmc::model::scales;
fn main() {
    let p = Problem::default();
    let s = SolveSettings::default();
    let t = std::time::Instant::now();
    let mut log = StartLog::default();
    match vacuum_solution(&p, s.n1, s.n2, s.dt, &mut log) {
        Ok((sys, x)) => {
            println!("vacuum shape found after {} starts in {:?}: hist {:?}", log.vacuum_newton_starts_tried, t.elapsed(), log.vacuum_residual_history);
            println!("x = {:?}", x.as_slice());
            let f = sys.residual(&x);
            println!("|F| = {:e}", f.norm());
            let ends = sys.arc_ends(&x);
            let yf = ends.last().unwrap();
            println!("m_f = {} kg, tf = {} s", yf[3]*scales::MASS, x[sys.cols.t_f()]*scales::time());
        }
        Err(e) => println!("vacuum failed: {e}"),
    }
    let t = std::time::Instant::now();
    match solve_from_scratch(&p, &s) {
        Ok((sys, x, log)) => {
            let ends = sys.arc_ends(&x);
            let yf = ends.last().unwrap();
            println!("solved in {:?}: {:?}", t.elapsed(), log);
            println!("m_f = {:.3} kg, tf = {:.4} s |F| = {:e}", yf[3]*scales::MASS, x[sys.cols.t_f()]*scales::time(), sys.residual(&x).norm());
        }
        Err(e) => println!("failed after {:?}: {e}", t.elapsed()),
    }
}
