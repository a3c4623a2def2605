//! Thrust and mass flow (paper 2.1): T = N (Tvac - p Ae), m' = -N Tvac / c.

use crate::num::ParamOps;

/// Total thrust \[N\] of `engines` engines of vacuum thrust `tvac` each at ambient pressure
/// `p` \[Pa\]: per-engine thrust minus back-pressure on the exit area `exit_area` \[m^2\]
/// (paper 2.1).
#[inline(always)]
pub fn thrust<R: ParamOps<P>, P>(engines: P, tvac: P, exit_area: P, p: R) -> R {
    (-p * exit_area + tvac) * engines
}

/// Propellant mass flow \[kg/s\] (positive): N Tvac / c (paper eq. 2.1e).
pub fn mass_flow(engines: f64, tvac: f64, exhaust_velocity: f64) -> f64 {
    engines * tvac / exhaust_velocity
}
