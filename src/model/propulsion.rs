//! Thrust and mass flow (paper 2.1): T = N (Tvac - p Ae), m' = -N Tvac / c.

use crate::num::{ParamOps, Real};

/// Total thrust \[N\] of `engines` engines of vacuum thrust `tvac` each at ambient pressure
/// `p` \[Pa\]: per-engine thrust minus back-pressure on the exit area `exit_area` \[m^2\]
/// (paper 2.1).
#[inline(always)]
pub fn thrust<R: ParamOps<P>, P>(engines: P, tvac: P, exit_area: P, p: R) -> R {
    (-p * exit_area + tvac) * engines
}

/// Propellant mass flow \[kg/s\] (positive): N Tvac / c (paper eq. 2.1e).
#[inline(always)]
pub fn mass_flow<R: Real>(engines: R, tvac: R, exhaust_velocity: R) -> R {
    engines * tvac / exhaust_velocity
}
