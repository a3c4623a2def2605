//! The reduced (eps = 0) optimal control problem in the paper's normalised units
//! (ch. 3): slow states z = (r, V, gamma, m) / (Re, sqrt(Re g0), 1, m_t), time / sqrt(Re/g0),
//! costates lambda = (lambda_r, lambda_V, lambda_gamma, lambda_m); lambda_phi = 0 and phi is
//! decoupled, so it is left out.
//!
//! The controls theta and beta and the multiplier lambda_q come from H_theta = 0, H_beta = 0
//! and the moment balance g2 = 0 (eqs. 3.4-3.5, q = 0). Moment balance gives beta(z, theta)
//! explicitly (sin beta = M_aero / (T l)), and with lambda_q = -H_beta / g2_beta the two
//! stationarity conditions collapse into one: d/dtheta of the reduced Hamiltonian
//! H~(z, lambda, theta) = lambda . f(z, theta, beta(z, theta)) vanishes. By the same
//! multiplier identity, dH~/dz at fixed theta equals H_z, so the costate equations (eq. 3.3)
//! are lambda' = -dH~/dz. Every derivative here is taken by automatic differentiation
//! (docs/model.md R6): nothing is transcribed from the paper.

use crate::dynamics::{slow_rates, slow_rates_from_forces};
use crate::model::scales::Scales;
use crate::model::vehicle::forces;
use crate::model::{Stage, Vehicle};
use crate::num::Libm;
use nalgebra::{Const, U1};
use num_dual::{Dual, Dual2_64, DualNum, DualVec};

/// A phase of the flight: which stage burns, on which vehicle.
#[derive(Clone, Copy, Debug)]
pub struct Phase {
    pub vehicle: Vehicle,
    pub stage: Stage,
}

/// Dimensional slow-state rates (r', phi', V', gamma', m') in the paper's normalised units,
/// d(r, V, gamma, m)/dt (phi dropped).
pub(crate) fn to_normalised<S: DualNum<f64> + Copy>(sc: &Scales, d: &[S; 5]) -> [S; 4] {
    let (ls, vs, ts, ms) = (sc.length, sc.velocity(), sc.time(), sc.mass);
    [
        d[0] * (ts / ls),
        d[2] * (ts / vs),
        d[3] * ts,
        d[4] * (ts / ms),
    ]
}

/// Slow-state rates in normalised units, d(r, V, gamma, m)/dt, for angle of attack `alpha`,
/// with beta from moment balance. Returns (rates, beta).
pub(crate) fn normalised_rates<S: DualNum<f64> + Copy>(
    ph: &Phase,
    z: &[S; 4],
    alpha: S,
) -> ([S; 4], S) {
    let sc = ph.vehicle.scales();
    let (ls, vs, ms) = (sc.length, sc.velocity(), sc.mass);
    let r = z[0] * ls;
    let v = z[1] * vs;
    let m = z[3] * ms;
    // The stage's vehicle once, for the forces and the rates.
    let sv = ph.vehicle.in_stage(ph.stage);
    let f = forces::<S, f64, Libm>(&sv, r, v, alpha);
    // Moment balance (eq. 3.1g, eps = 0): sin(beta) = M_aero / (T l), clamped to stay finite
    // where no gimbal could trim (the solver never converges there).
    let mut s = f.moment / (f.thrust * ph.vehicle.moment_arm);
    if s.re() > 0.99 {
        s = S::from(0.99);
    } else if s.re() < -0.99 {
        s = S::from(-0.99);
    }
    let beta = s.asin();
    let d = slow_rates_from_forces(&sv, &f, r, v, z[2], m, alpha, beta);
    (to_normalised(&sc, &d), beta)
}

/// The reduced Hamiltonian H~ = lambda . f(z, alpha, beta(z, alpha)).
pub fn hamiltonian<S: DualNum<f64> + Copy>(ph: &Phase, y: &[S; 8], alpha: S) -> S {
    let z = [y[0], y[1], y[2], y[3]];
    let (f, _) = normalised_rates(ph, &z, alpha);
    y[4] * f[0] + y[5] * f[1] + y[6] * f[2] + y[7] * f[3]
}

/// The optimal control at a real point: alpha minimising H~ (H~_alpha = 0, H~_alpha_alpha > 0),
/// by Newton's method from the vacuum thrust direction alpha + beta = atan2(-lambda_gamma / V, -lambda_V).
/// Returns (alpha, H~_alpha_alpha); alpha is NaN where Newton does not converge to a minimum
/// within 40 iterations (no minimum there, or H~_alpha_alpha <= 0 at the end): the NaN reaches
/// the shooting residual, whose line search and convergence test refuse it.
pub fn optimal_alpha(ph: &Phase, y: &[f64; 8]) -> (f64, f64) {
    let (alpha, h2, converged) = optimal_alpha_newton(ph, y);
    if converged && h2 > 0.0 {
        (alpha, h2)
    } else {
        (f64::NAN, h2)
    }
}

/// Newton on H~_alpha = 0: (alpha, H~_alpha_alpha, converged).
pub(crate) fn optimal_alpha_newton(ph: &Phase, y: &[f64; 8]) -> (f64, f64, bool) {
    let mut alpha = (-y[6] / y[1]).atan2(-y[5]);
    let mut h2 = 0.0;
    let mut converged = false;
    for _ in 0..40 {
        let ys: [Dual2_64; 8] = y.map(Dual2_64::from_re);
        let h = hamiltonian(ph, &ys, Dual2_64::from_re(alpha).derivative());
        let (h1, hh) = (h.v1, h.v2);
        h2 = hh;
        let mut step = if hh > 0.0 {
            -h1 / hh
        } else {
            -0.05 * h1.signum()
        };
        step = step.clamp(-0.2, 0.2);
        alpha += step;
        if step.abs() < 1e-14 * (1.0 + alpha.abs()) {
            converged = true;
            break;
        }
    }
    (alpha, h2, converged)
}

/// The optimal alpha as a differentiable function of y: the real optimum plus one Newton
/// step in the dual type, which carries the implicit-function derivative
/// d alpha / dy = -H~_alpha_y / H~_alpha_alpha exactly.
pub fn alpha_of<T: DualNum<f64> + Copy>(ph: &Phase, y: &[T; 8]) -> T {
    let yr = y.map(|v| v.re());
    let (a, h2) = optimal_alpha(ph, &yr);
    let ys: [Dual<T, f64>; 8] = y.map(Dual::from_re);
    let h = hamiltonian(ph, &ys, Dual::new(T::from(a), T::one()));
    T::from(a) - h.eps / h2
}

/// State and costate rates (eqs. 3.1a-e and 3.3): y' = (f, -dH~/dz) at the optimal control.
pub fn rates<T: DualNum<f64> + Copy>(ph: &Phase, y: &[T; 8]) -> [T; 8] {
    rates_at_control(ph, y, alpha_of(ph, y))
}

/// State and costate rates y' = (f, -dH~/dz) at a given angle of attack (not necessarily
/// the optimal one: the automatic start integrates costates along a flown guess).
pub(crate) fn rates_at_control<T: DualNum<f64> + Copy>(ph: &Phase, y: &[T; 8], alpha: T) -> [T; 8] {
    let yg: [DualVec<T, f64, Const<4>>; 8] = std::array::from_fn(|i| {
        let v = num_dual::DualSVec::<T, f64, 4>::from_re(y[i]);
        if i < 4 {
            v.derivative(i)
        } else {
            v
        }
    });
    let z = [yg[0], yg[1], yg[2], yg[3]];
    let (f, _) = normalised_rates(ph, &z, DualVec::from_re(alpha));
    let h = yg[4] * f[0] + yg[5] * f[1] + yg[6] * f[2] + yg[7] * f[3];
    let grad = h.eps.unwrap_generic(Const::<4>, U1);
    [
        f[0].re, f[1].re, f[2].re, f[3].re, -grad[0], -grad[1], -grad[2], -grad[3],
    ]
}

/// H at the optimal control, differentiable in y.
pub(crate) fn hamiltonian_at<T: DualNum<f64> + Copy>(ph: &Phase, y: &[T; 8]) -> T {
    let alpha = alpha_of(ph, y);
    hamiltonian(ph, y, alpha)
}

/// The controls and multipliers at a real point of the solution, for outputs:
/// (alpha, beta, lambda_q (dimensional moment multiplier per N m), H~_alpha_alpha).
pub fn controls(ph: &Phase, y: &[f64; 8]) -> Controls {
    let (alpha, h_aa) = optimal_alpha(ph, y);
    let z = [y[0], y[1], y[2], y[3]];
    let (_, beta) = normalised_rates(ph, &z, alpha);
    // lambda_q from H_beta = 0 with the full H = lambda . f(z, alpha, beta) + lambda_q g2,
    // g2 = (M - T l sin beta) / (Iyy_n M_ref): lambda_q = (lambda . f_beta) / (g2-coefficient).
    let ys = y.map(Dual::<f64, f64>::from_re);
    let zb = [ys[0], ys[1], ys[2], ys[3]];
    let beta_d = Dual::new(beta, 1.0);
    let f_beta = slow_beta_derivative(ph, &zb, alpha, beta_d);
    let lf_beta = y[4] * f_beta[0] + y[5] * f_beta[1] + y[6] * f_beta[2] + y[7] * f_beta[3];
    let veh = &ph.vehicle;
    let sc = veh.scales();
    let (ls, vs, ms) = (sc.length, sc.velocity(), sc.mass);
    let force = veh.forces(ph.stage, y[0] * ls, y[1] * vs, alpha);
    let iyy_n = veh.iyy(ph.stage, y[3] * ms) / sc.iyy_ref;
    let m_ref = sc.moment_ref(veh.moment_arm);
    // d g2 / d beta = -T l cos(beta) / (Iyy_n M_ref)
    let g2_beta = -force.thrust * veh.moment_arm * beta.cos() / (iyy_n * m_ref);
    Controls {
        alpha,
        beta,
        lambda_q: -lf_beta / g2_beta,
        h_alpha_alpha: h_aa,
    }
}

fn slow_beta_derivative(
    ph: &Phase,
    z: &[Dual<f64, f64>; 4],
    alpha: f64,
    beta: Dual<f64, f64>,
) -> [f64; 4] {
    let sc = ph.vehicle.scales();
    let (ls, vs, ms) = (sc.length, sc.velocity(), sc.mass);
    let (d, _) = slow_rates(
        &ph.vehicle,
        ph.stage,
        z[0] * ls,
        z[1] * vs,
        z[2],
        z[3] * ms,
        Dual::from_re(alpha),
        beta,
    );
    to_normalised(&sc, &d).map(|x| x.eps)
}

/// Controls and multipliers at one point.
#[derive(Clone, Copy, Debug)]
pub struct Controls {
    /// Angle of attack \[rad\] (theta = gamma + alpha).
    pub alpha: f64,
    /// Gimbal angle \[rad\].
    pub beta: f64,
    /// Multiplier of the moment balance g2 (normalised units).
    pub lambda_q: f64,
    /// d^2 H~ / d theta^2 along the moment balance: the Legendre-Clebsch quantity (>= 0).
    pub h_alpha_alpha: f64,
}
