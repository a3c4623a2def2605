//! Thrust and mass flow (paper 2.1): T = N (Tvac - p Ae), m' = -N Tvac / c.

use super::constants::*;
use num_dual::DualNum;

/// Total thrust \[N\] of `engines` engines of vacuum thrust `tvac` each at ambient pressure
/// `p` \[Pa\]: per-engine thrust minus back-pressure on the exit area (paper 2.1).
pub fn thrust<D: DualNum<f64> + Copy>(engines: f64, tvac: f64, p: D) -> D {
    (-p * EXIT_AREA_PER_ENGINE + tvac) * engines
}

/// Propellant mass flow \[kg/s\] (positive): N Tvac / c (paper eq. 2.1e).
pub fn mass_flow(engines: f64, tvac: f64, exhaust_velocity: f64) -> f64 {
    engines * tvac / exhaust_velocity
}
