//! Diagnostic: the vacuum shape family of the automatic start (src/ocp/start.rs), lambda_V(0) = -1,
//! scanned over lambda_r(0) at the rocket-equation t_f: where the trajectories go and the residuals.
//! `cargo run --release --example shape_scan`
use ascentmc::ocp::start::*;
use ascentmc::ocp::Problem;
use ascentmc::model::{scales, OrbitElements};
fn main() {
    let p = Problem::default().with_aero_scale(0.0);
    let tf = tf_estimate(&p);
    for i in 0..21 { let lr = -8.0 - 0.1 * i as f64;
    for &u in &[0.0f64] {
            let (e1, yf) = shape_run(&p, lr, u, tf, 2.0);
            let r = shape_residual(&p, &yf);
            let el = OrbitElements::from_state(yf[0]*scales::LENGTH, yf[1]*scales::velocity(), yf[2]);
            println!("lr={lr} u={u:.3}: stage end h={:.1}km g={:.1}  final h={:.1} km V={:.0} g={:.2}deg  hp={:.0} ha={:.0} km res={:.3?}",
              (e1[0]-1.0)*6377.94, e1[2].to_degrees(), (yf[0]-1.0)*6377.94, yf[1]*scales::velocity(), yf[2].to_degrees(), el.perigee_alt/1e3, el.apogee_alt/1e3, r);
    }
    }
}
