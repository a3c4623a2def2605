//! Equations of motion (paper eq. 2.1): the full 7-state vehicle for a given gimbal angle,
//! and the reduced (eps = 0) slow-state equations for given (theta, beta). SI units, over any
//! number of the model (crate::num: one run, the dual numbers the optimal-control solver
//! differentiates with, or lanes), transcendentals through the kernels K.

use crate::model::vehicle::{forces, iyy};
use crate::model::wind::rotate_aero;
pub use crate::model::wind::Air;
use crate::model::{gravity, Forces, Stage, StageVehicle, Vehicle};
use crate::num::{Kernels, Libm, ParamOps, Real};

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

/// Slow-state derivatives (paper eqs. 2.1a-e) of the vehicle `veh` in the airflow `air`, for
/// angle of attack `alpha` (against the inertial velocity) and gimbal `beta`: returns
/// (r', phi', V', gamma', m') and the forces used. Mach, qbar and the coefficients come from
/// the air-relative speed and angle of attack alpha - delta, lift and drag rotated by delta
/// into the inertial flight-path frame (model::wind::rotate_aero); thrust stays along the
/// body, at alpha + beta from the inertial velocity. In still air (delta = 0, cos 1, sin 0)
/// every term is the still-air one bit for bit: -D cos - L sin = -D - 0 and L cos - D sin =
/// L - 0. `sg`, `cg`: sin and cos of gamma.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn slow_rates_in<R: ParamOps<P>, P: Copy, K: Kernels<R>>(
    veh: &StageVehicle<P>,
    r: R,
    v: R,
    (sg, cg): (R, R),
    m: R,
    alpha: R,
    beta: R,
    air: &Air<R>,
) -> ([R; 5], Forces<R>) {
    let f = forces::<R, P, K>(veh, r, air.speed, alpha - air.delta);
    let g = gravity(veh.planet, r);
    (
        slow_rates_given::<R, P, K>(veh, &f, g, r, v, (sg, cg), m, alpha, beta, air),
        f,
    )
}

/// The slow-state derivatives of `slow_rates_in` from the forces `f` already computed at
/// (r, air-relative speed, alpha - delta) and the gravity `g` at r: for callers that need
/// the forces first (the reduced problem's moment balance gives beta from them).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn slow_rates_given<R: ParamOps<P>, P: Copy, K: Kernels<R>>(
    veh: &StageVehicle<P>,
    f: &Forces<R>,
    g: R,
    r: R,
    v: R,
    (sg, cg): (R, R),
    m: R,
    alpha: R,
    beta: R,
    air: &Air<R>,
) -> [R; 5] {
    let ab = alpha + beta;
    let (sab, cab) = K::sin_cos(ab);
    let (along, perp) = rotate_aero(f.lift, f.drag, air);
    let r_dot = v * sg;
    let phi_dot = v * cg / r;
    let v_dot = (f.thrust * cab + along) / m - g * sg;
    let gamma_dot = (f.thrust * sab + perp) / (m * v) + (v / r - g / v) * cg;
    let m_dot = -(R::splat(1.0) * veh.mass_flow);
    [r_dot, phi_dot, v_dot, gamma_dot, m_dot]
}

/// Full 7-state equations of motion (paper eq. 2.1) for gimbal angle `beta` (+ gives
/// nose-down q-dot) in the airflow `air`; `sc_gamma` = (sin, cos) of gamma. Returns the
/// derivative and the forces it used (for outputs such as qbar).
#[inline(always)]
pub(crate) fn full_rates<R: ParamOps<P>, P: Copy, K: Kernels<R>>(
    veh: &StageVehicle<P>,
    x: &[R; 7],
    sc_gamma: (R, R),
    beta: R,
    air: &Air<R>,
) -> ([R; 7], Forces<R>) {
    let alpha = x[5] - x[3];
    let f = forces::<R, P, K>(veh, x[0], air.speed, alpha - air.delta);
    let g = gravity(veh.planet, x[0]);
    let i = iyy(veh, x[4]);
    (
        full_rates_given::<R, P, K>(veh, &f, g, i, x, sc_gamma, beta, air),
        f,
    )
}

/// The 7-state derivative of `full_rates` from the forces `f`, the gravity `g` and the
/// pitch inertia `iyy` at the state `x`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn full_rates_given<R: ParamOps<P>, P: Copy, K: Kernels<R>>(
    veh: &StageVehicle<P>,
    f: &Forces<R>,
    g: R,
    iyy: R,
    x: &[R; 7],
    sc_gamma: (R, R),
    beta: R,
    air: &Air<R>,
) -> [R; 7] {
    let (r, v, gamma, m, theta, q) = (x[0], x[2], x[3], x[4], x[5], x[6]);
    let alpha = theta - gamma;
    let s = slow_rates_given::<R, P, K>(veh, f, g, r, v, sc_gamma, m, alpha, beta, air);
    // theta' = q + V cos(gamma) / r: the second term is phi' (eq. 2.1b).
    let theta_dot = q + s[1];
    let q_dot = (f.moment - f.thrust * veh.arm * K::sin(beta)) / iyy;
    [s[0], s[1], s[2], s[3], s[4], theta_dot, q_dot]
}

/// Slow-state derivatives in still air for one run (libm; f64 or dual numbers): returns
/// (r', phi', V', gamma', m') and the forces used.
#[allow(clippy::too_many_arguments)]
pub(crate) fn slow_rates<R: Real>(
    veh: &Vehicle,
    stage: Stage,
    r: R,
    v: R,
    gamma: R,
    m: R,
    alpha: R,
    beta: R,
) -> ([R; 5], Forces<R>)
where
    Libm: Kernels<R>,
{
    let sc = Libm::sin_cos(gamma);
    slow_rates_in::<R, f64, Libm>(
        &veh.in_stage(stage),
        r,
        v,
        sc,
        m,
        alpha,
        beta,
        &Air::still(v),
    )
}

/// Slow-state derivatives in still air from the forces `f` that `model::vehicle::forces` gave
/// for the stage's vehicle `sv` at (r, v, alpha) (libm; f64 or dual numbers): `slow_rates`
/// without computing the forces a second time.
#[allow(clippy::too_many_arguments)]
pub(crate) fn slow_rates_from_forces<R: Real>(
    sv: &StageVehicle<f64>,
    f: &Forces<R>,
    r: R,
    v: R,
    gamma: R,
    m: R,
    alpha: R,
    beta: R,
) -> [R; 5]
where
    Libm: Kernels<R>,
{
    let sc = Libm::sin_cos(gamma);
    let air = Air::still(v);
    let g = gravity(sv.planet, r);
    slow_rates_given::<R, f64, Libm>(sv, f, g, r, v, sc, m, alpha, beta, &air)
}

/// Full 7-state equations of motion (paper eq. 2.1) in still air for gimbal angle `beta`, one
/// run (libm). x = (r, phi, V, gamma, m, theta, q).
pub fn full_rhs<R: Real>(veh: &Vehicle, stage: Stage, x: &[R; 7], beta: R) -> [R; 7]
where
    Libm: Kernels<R>,
{
    let sv = veh.in_stage(stage);
    full_rates::<R, f64, Libm>(&sv, x, Libm::sin_cos(x[3]), beta, &Air::still(x[2])).0
}

/// Reduced (eps = 0) slow-state equations (paper eqs. 3.1a-e, dimensional) for the
/// control-like pitch `theta` and gimbal `beta`, one run (libm). x = (r, phi, V, gamma, m).
pub fn reduced_rhs<R: Real>(veh: &Vehicle, stage: Stage, x: &[R; 5], theta: R, beta: R) -> [R; 5]
where
    Libm: Kernels<R>,
{
    let (r, v, gamma, m) = (x[0], x[2], x[3], x[4]);
    slow_rates(veh, stage, r, v, gamma, m, theta - gamma, beta).0
}
