//! Equations of motion: a ballistic orbit conserves its elements, automatic derivatives of
//! the reduced equations match central differences, the mass rate stages at 103.1994 s.

mod common;

use ascentmc::dynamics::{full_rhs, reduced_rhs};
use ascentmc::integrate::rk4_step;
use ascentmc::model::{OrbitElements, Stage, Vehicle};
use common::paper::*;
use num_dual::DualSVec64;

#[test]
fn ballistic_orbit_keeps_a_and_e_over_one_revolution() {
    let veh = Vehicle {
        thrust_scale: 0.0,
        density_scale: 0.0,
        ..Vehicle::default()
    };
    let (r0, v0, g0) = (RE + 200e3, 7900.0, 1.5f64.to_radians());
    let el0 = OrbitElements::from_state(&veh.def.planet, r0, v0, g0);
    let period = 2.0 * std::f64::consts::PI * (el0.a.powi(3) / MU).sqrt();
    let n = (period / 0.5).ceil() as usize;
    let h = period / n as f64;
    let mut x = [r0, 0.0, v0, g0, 1.0e6, g0, 0.0];
    let mut f = |_t: f64, x: &[f64; 7]| full_rhs(&veh, Stage::at(1), x, 0.0);
    for k in 0..n {
        x = rk4_step(&mut f, k as f64 * h, &x, h);
    }
    let el = OrbitElements::from_state(&veh.def.planet, x[0], x[2], x[3]);
    let da = ((el.a - el0.a) / el0.a).abs();
    let de = ((el.e - el0.e) / el0.e).abs();
    println!(
        "one orbit ({period:.1} s, {n} RK4 steps): |da/a| = {da:.2e}, |de/e| = {de:.2e}, phi \
        = {:.9} rad",
        x[1]
    );
    assert!(da < 1e-9 && de < 1e-9, "da/a = {da:e}, de/e = {de:e}");
    // The vehicle came back to its start: one revolution of true anomaly is 2 pi.
    assert!(
        (x[1] - 2.0 * std::f64::consts::PI).abs() < 1e-6,
        "phi = {}",
        x[1]
    );
    assert!((x[0] - r0).abs() < 1e-2, "r = {} vs {}", x[0], r0);
}

#[test]
fn automatic_derivatives_of_the_reduced_equations_match_central_differences() {
    let veh = Vehicle::default();
    // (r, V, gamma, m, theta, beta) at several flight conditions, both stages.
    let points = [
        (
            Stage::FIRST,
            [
                RE + 893.0,
                118.63,
                78f64.to_radians(),
                M0,
                80f64.to_radians(),
                0.5f64.to_radians(),
            ],
        ),
        (
            Stage::FIRST,
            [
                RE + 12_000.0,
                450.0,
                50f64.to_radians(),
                1.2e6,
                53f64.to_radians(),
                1.9f64.to_radians(),
            ],
        ),
        (
            Stage::FIRST,
            [
                RE + 9_500.0,
                440.0,
                52f64.to_radians(),
                1.25e6,
                55f64.to_radians(),
                -1.0f64.to_radians(),
            ],
        ),
        (
            Stage::at(1),
            [
                RE + 90_000.0,
                2500.0,
                20f64.to_radians(),
                7.0e5,
                35f64.to_radians(),
                0.1f64.to_radians(),
            ],
        ),
        (
            Stage::at(1),
            [
                RE + 150_000.0,
                7800.0,
                0.1f64.to_radians(),
                1.6e5,
                8f64.to_radians(),
                0.0,
            ],
        ),
    ];
    let mut worst = 0.0f64;
    for (stage, p) in points {
        let dual: [DualSVec64<6>; 6] =
            std::array::from_fn(|i| DualSVec64::from_re(p[i]).derivative(i));
        let x = [dual[0], DualSVec64::from_re(0.0), dual[1], dual[2], dual[3]];
        let out = reduced_rhs(&veh, stage, &x, dual[4], dual[5]);
        let eval =
            |q: &[f64; 6]| reduced_rhs(&veh, stage, &[q[0], 0.0, q[1], q[2], q[3]], q[4], q[5]);
        for j in 0..6 {
            let hj = 1e-6 * p[j].abs().max(1e-3);
            let (mut qp, mut qm) = (p, p);
            qp[j] += hj;
            qm[j] -= hj;
            let (fp, fm) = (eval(&qp), eval(&qm));
            for i in 0..5 {
                let fd = (fp[i] - fm[i]) / (2.0 * hj);
                let ad = out[i]
                    .eps
                    .unwrap_generic(nalgebra::Const::<6>, nalgebra::U1)[j];
                let scale = ad.abs().max(fd.abs()).max(1e-12 * out[i].re.abs().max(1.0));
                let e = (ad - fd).abs() / scale;
                worst = worst.max(if scale > 1e-14 { e } else { 0.0 });
                assert!(
                    e < 1e-5 || (ad - fd).abs() < 1e-12,
                    "stage {stage:?} d f{i}/d u{j}: AD {ad:e} vs FD {fd:e}"
                );
            }
        }
    }
    println!("reduced equations: worst relative AD-vs-FD difference {worst:.2e}");
}

#[test]
fn mass_rate_gives_staging_at_103_1994_s() {
    let veh = Vehicle::default();
    let mdot = veh.mass_flow(Stage::FIRST);
    assert!((mdot - 6132.04).abs() < 0.01, "stage-1 mass flow {mdot}");
    assert!((veh.mass_flow(Stage::at(1)) - 1839.61).abs() < 0.01);
    // Integrate the 7-state equations (RK4, 0.05 s) and locate the staging mass crossing by
    // linear interpolation within the step that crosses it.
    let mut x = ascentmc::model::initial_state();
    let mut f = |_t: f64, x: &[f64; 7]| full_rhs(&veh, Stage::FIRST, x, 0.0);
    let (h, mut t) = (0.05, 0.0);
    let t_s = loop {
        let xn = ascentmc::integrate::rk4_step(&mut f, t, &x, h);
        if xn[4] <= M_STAGE_MINUS {
            break t + h * (x[4] - M_STAGE_MINUS) / (x[4] - xn[4]);
        }
        x = xn;
        t += h;
        assert!(t < 200.0, "no staging by 200 s");
    };
    println!("staging at t = {t_s:.4} s");
    assert!((t_s - 103.1994).abs() < 5e-5, "t_s = {t_s}");
}

#[test]
fn initial_pitch_rate_makes_theta_dot_zero() {
    let x0 = ascentmc::model::initial_state();
    assert!(x0[6] < 0.0, "R8: q0 is negative");
    let d = full_rhs(&Vehicle::default(), Stage::FIRST, &x0, 0.0);
    assert!(d[5].abs() < 1e-18, "theta-dot at t0 = {}", d[5]);
}
