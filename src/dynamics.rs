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

/// The airflow the aerodynamics see (model::wind::airflow): air-relative speed, the angle
/// delta from the inertial to the air-relative velocity, its cosine and sine.
#[derive(Clone, Copy, Debug)]
pub struct Air<D> {
    pub speed: D,
    pub delta: D,
    pub cos_d: D,
    pub sin_d: D,
}

impl<D: DualNum<f64> + Copy> Air<D> {
    /// Still air: the air-relative velocity is the inertial one.
    pub fn still(v: D) -> Self {
        Air {
            speed: v,
            delta: D::from(0.0),
            cos_d: D::from(1.0),
            sin_d: D::from(0.0),
        }
    }
}

impl Air<f64> {
    /// The airflow at speed `v`, flight-path angle `gamma` in the along-track wind `w`.
    pub fn in_wind(v: f64, gamma: f64, w: f64) -> Self {
        let (speed, delta, cos_d, sin_d) = crate::model::wind::airflow(v, gamma, w);
        Air {
            speed,
            delta,
            cos_d,
            sin_d,
        }
    }
}

/// Slow-state derivatives (paper eqs. 2.1a-e) for angle of attack `alpha` and gimbal `beta`
/// in still air: returns (r', phi', V', gamma', m') and the forces used.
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
    slow_rates_in(veh, stage, r, v, gamma, m, alpha, beta, Air::still(v))
}

/// Slow-state derivatives in the airflow `air`: Mach, qbar and the coefficients from the
/// air-relative speed and angle of attack alpha - delta, lift and drag rotated by delta into
/// the inertial flight-path frame (model::wind::rotate_aero); thrust stays along the body,
/// at alpha + beta from the inertial velocity. In still air (delta = 0, cos 1, sin 0) every
/// term is the still-air one bit for bit: -D cos - L sin = -D - 0 and L cos - D sin = L - 0.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn slow_rates_in<D: DualNum<f64> + Copy>(
    veh: &Vehicle,
    stage: Stage,
    r: D,
    v: D,
    gamma: D,
    m: D,
    alpha: D,
    beta: D,
    air: Air<D>,
) -> ([D; 5], crate::model::Forces<D>) {
    let f = veh.forces(stage, r, air.speed, alpha - air.delta);
    let g = gravity(r);
    let (sg, cg) = (gamma.sin(), gamma.cos());
    let ab = alpha + beta;
    let along = -f.drag * air.cos_d - f.lift * air.sin_d;
    let perp = f.lift * air.cos_d - f.drag * air.sin_d;
    let r_dot = v * sg;
    let phi_dot = v * cg / r;
    let v_dot = (f.thrust * ab.cos() + along) / m - g * sg;
    let gamma_dot = (f.thrust * ab.sin() + perp) / (m * v) + (v / r - g / v) * cg;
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
    full_rhs_with_forces(veh, stage, x, beta, Air::still(x[2])).0
}

/// `full_rhs`, also returning the forces it used (for outputs such as qbar).
#[inline(always)]
pub(crate) fn full_rhs_with_forces<D: DualNum<f64> + Copy>(
    veh: &Vehicle,
    stage: Stage,
    x: &[D; 7],
    beta: D,
    air: Air<D>,
) -> ([D; 7], crate::model::Forces<D>) {
    let (r, v, gamma, m, theta, q) = (x[0], x[2], x[3], x[4], x[5], x[6]);
    let alpha = theta - gamma;
    let (s, f) = slow_rates_in(veh, stage, r, v, gamma, m, alpha, beta, air);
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
