//! Equations of motion (paper eq. 2.1): the full 7-state vehicle for a given gimbal angle,
//! and the reduced (eps = 0) slow-state equations for given (theta, beta). SI units,
//! generic over a dual-number type so that the optimal-control solver can differentiate them.

use crate::model::{gravity, Stage, Vehicle};
use num_dual::DualNum;

/// Index of each state in the full 7-state vector x = (r, phi, V, gamma, m, theta, q).
pub mod idx {
    pub const R: usize = 0;
    pub const PHI: usize = 1;
    pub const V: usize = 2;
    pub const GAMMA: usize = 3;
    pub const M: usize = 4;
    pub const THETA: usize = 5;
    pub const Q: usize = 6;
}

/// Slow-state derivatives (paper eqs. 2.1a-e) for angle of attack `alpha` and gimbal `beta`:
/// returns (r', phi', V', gamma', m') and the forces used.
#[allow(clippy::too_many_arguments)]
pub(crate) fn slow_rates<D: DualNum<f64> + Copy>(
    veh: &Vehicle,
    stage: Stage,
    r: D,
    v: D,
    gamma: D,
    m: D,
    alpha: D,
    beta: D,
) -> ([D; 5], crate::model::Forces<D>) {
    let f = veh.forces(stage, r, v, alpha);
    let g = gravity(r);
    let (sg, cg) = (gamma.sin(), gamma.cos());
    let ab = alpha + beta;
    let r_dot = v * sg;
    let phi_dot = v * cg / r;
    let v_dot = (f.thrust * ab.cos() - f.drag) / m - g * sg;
    let gamma_dot = (f.thrust * ab.sin() + f.lift) / (m * v) + (v / r - g / v) * cg;
    let m_dot = D::from(-veh.mass_flow(stage));
    ([r_dot, phi_dot, v_dot, gamma_dot, m_dot], f)
}

/// Full 7-state equations of motion (paper eq. 2.1) for gimbal angle `beta`
/// (+ gives nose-down q-dot). x = (r, phi, V, gamma, m, theta, q).
pub fn full_rhs<D: DualNum<f64> + Copy>(
    veh: &Vehicle,
    stage: Stage,
    x: &[D; 7],
    beta: D,
) -> [D; 7] {
    full_rhs_with_forces(veh, stage, x, beta).0
}

/// `full_rhs`, also returning the forces it used (for outputs such as qbar).
pub(crate) fn full_rhs_with_forces<D: DualNum<f64> + Copy>(
    veh: &Vehicle,
    stage: Stage,
    x: &[D; 7],
    beta: D,
) -> ([D; 7], crate::model::Forces<D>) {
    let (r, v, gamma, m, theta, q) = (x[0], x[2], x[3], x[4], x[5], x[6]);
    let alpha = theta - gamma;
    let (s, f) = slow_rates(veh, stage, r, v, gamma, m, alpha, beta);
    // theta' = q + V cos(gamma) / r: the second term is phi' (eq. 2.1b).
    let theta_dot = q + s[1];
    let q_dot = (f.moment - f.thrust * veh.moment_arm * beta.sin()) / veh.iyy(m);
    ([s[0], s[1], s[2], s[3], s[4], theta_dot, q_dot], f)
}

/// Reduced (eps = 0) slow-state equations (paper eqs. 3.1a-e, dimensional) for the
/// control-like pitch `theta` and gimbal `beta`. x = (r, phi, V, gamma, m).
pub fn reduced_rhs<D: DualNum<f64> + Copy>(
    veh: &Vehicle,
    stage: Stage,
    x: &[D; 5],
    theta: D,
    beta: D,
) -> [D; 5] {
    let (r, v, gamma, m) = (x[0], x[2], x[3], x[4]);
    slow_rates(veh, stage, r, v, gamma, m, theta - gamma, beta).0
}
