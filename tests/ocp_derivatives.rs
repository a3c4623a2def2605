//! The indirect method's derivatives, held to finite differences: the costate equations
//! (-dH~/dz by AD), the optimal control (H~_alpha = 0, minimum), the implicit-function
//! derivative of the control, and the assembled multiple-shooting Jacobian.

use ascentmc::model::Stage;
use ascentmc::ocp::hamiltonian::*;
use ascentmc::ocp::start::from_flight;
use ascentmc::ocp::Problem;
use num_dual::DualSVec64;

/// A state/costate point in flight (normalised), stage 1 with aerodynamics.
fn point() -> (Phase, [f64; 8]) {
    let p = Problem::default();
    let ph = p.phase(Stage::FIRST);
    // r = Re + 12 km, V = 450 m/s, gamma = 50 deg, m = 0.8 m_t; costates of plausible shape.
    let y = [
        1.0 + 12e3 / 6_377_940.0,
        450.0 / 7908.76,
        50f64.to_radians(),
        0.8,
        -3.0,
        -1.0,
        -0.02,
        0.3,
    ];
    (ph, y)
}

#[test]
fn optimal_alpha_is_a_minimum_of_the_reduced_hamiltonian() {
    let (ph, y) = point();
    let (a, h2) = optimal_alpha(&ph, &y);
    assert!(h2 > 0.0, "Legendre-Clebsch: H~_aa = {h2}");
    let h = |al: f64| hamiltonian(&ph, &y, al);
    let d = 1e-6;
    let slope = (h(a + d) - h(a - d)) / (2.0 * d);
    assert!(slope.abs() < 1e-9, "H~_alpha at the optimum = {slope:e}");
    for k in [-0.05, -0.01, 0.01, 0.05] {
        assert!(h(a + k) > h(a), "alpha* + {k} gives a lower H~");
    }
}

#[test]
fn vacuum_optimal_thrust_follows_the_primer_direction() {
    let p = Problem::default().with_aero_scale(0.0);
    let ph = p.phase(Stage::at(1));
    let y = [1.02, 0.6, 0.3, 0.3, -2.0, -1.0, -0.15, 0.5];
    let (a, _) = optimal_alpha(&ph, &y);
    let primer = (-y[6] / y[1]).atan2(-y[5]);
    // Newton starts at the primer direction, so check the minimum independently: a golden-
    // section search of H~ over a 2 rad bracket that does not start there.
    let h = |al: f64| hamiltonian(&ph, &y, al);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut lo, mut hi) = (primer - 1.3, primer + 0.7);
    for _ in 0..200 {
        let (c, d) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if h(c) < h(d) {
            hi = d;
        } else {
            lo = c;
        }
    }
    let golden = 0.5 * (lo + hi);
    println!("vacuum: Newton {a:.12}, golden section {golden:.12}, primer {primer:.12}");
    // Measured: 7.8e-9 (the golden section resolves a flat minimum to ~sqrt(eps)).
    assert!(
        (a - golden).abs() < 3e-8,
        "alpha {a} vs golden-section minimum {golden}"
    );
    assert!(
        (golden - primer).abs() < 3e-8,
        "the vacuum optimum is the primer direction"
    );
}

#[test]
fn costate_rates_are_minus_the_gradient_of_h_at_fixed_control() {
    let (ph, y) = point();
    let r = rates(&ph, &y);
    let (a, _) = optimal_alpha(&ph, &y);
    for i in 0..4 {
        let h = 1e-7 * y[i].abs().max(1e-3);
        let (mut yp, mut ym) = (y, y);
        yp[i] += h;
        ym[i] -= h;
        let fd = (hamiltonian(&ph, &yp, a) - hamiltonian(&ph, &ym, a)) / (2.0 * h);
        let e = (r[4 + i] + fd).abs() / fd.abs().max(1e-8);
        assert!(e < 1e-6, "lambda'[{i}] = {} vs -dH/dz = {}", r[4 + i], -fd);
    }
    // And the state rates are dH/dlambda.
    for i in 0..4 {
        let mut yl = y;
        yl[4 + i] += 1.0;
        let fd = hamiltonian(&ph, &yl, a) - hamiltonian(&ph, &y, a);
        assert!((r[i] - fd).abs() < 1e-10 * fd.abs().max(1.0), "z'[{i}]");
    }
}

#[test]
fn control_sensitivity_matches_finite_differences() {
    let (ph, y) = point();
    let yd: [DualSVec64<8>; 8] = std::array::from_fn(|i| DualSVec64::from_re(y[i]).derivative(i));
    let a = alpha_of(&ph, &yd);
    let g = a.eps.unwrap_generic(nalgebra::Const::<8>, nalgebra::U1);
    for i in 0..8 {
        let h = 1e-6 * y[i].abs().max(1e-3);
        let (mut yp, mut ym) = (y, y);
        yp[i] += h;
        ym[i] -= h;
        let fd = (optimal_alpha(&ph, &yp).0 - optimal_alpha(&ph, &ym).0) / (2.0 * h);
        assert!(
            (g[i] - fd).abs() <= 1e-5 * fd.abs().max(1e-3),
            "d alpha / d y[{i}]: AD {} FD {fd}",
            g[i]
        );
    }
}

#[test]
fn shooting_jacobian_matches_finite_differences_of_the_residual() {
    // A coarse system (big steps, few arcs) at an arbitrary, unconverged point.
    let p = Problem::default();
    let (sys, x, _) = from_flight(&p, 1, 2, 8.0).expect("flown guess");
    let (f0, j) = sys.residual_and_jacobian(&x);
    assert!(f0.iter().all(|v| v.is_finite()));
    let mut worst = 0.0f64;
    for c in 0..sys.len() {
        let h = 1e-6 * x[c].abs().max(1e-4);
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[c] += h;
        xm[c] -= h;
        let fd = (sys.residual(&xp) - sys.residual(&xm)) / (2.0 * h);
        let col = j.column(c);
        let scale = fd.amax().max(col.amax()).max(1e-8);
        let e = (&fd - col).amax() / scale;
        worst = worst.max(e);
        assert!(e < 1e-5, "column {c}: |AD - FD| / scale = {e:e}");
    }
    println!(
        "shooting Jacobian ({} unknowns): worst column difference {worst:.2e}",
        sys.len()
    );
}
