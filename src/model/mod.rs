//! The vehicle and environment of docs/model.md: pure functions, SI units, over any number of
//! the model (crate::num: one run as f64, its dual numbers, or lanes).

pub mod aero;
pub mod atmosphere;
pub mod constants;
pub mod orbit;
pub mod propulsion;
pub mod scales;
pub mod vehicle;
pub mod wind;

pub use orbit::OrbitElements;
pub use vehicle::{Forces, Stage, StageVehicle, Vehicle};

use constants::*;

/// Gravity g = g0 (Re / r)^2 \[m/s^2\] (paper 2.1).
#[inline(always)]
pub(crate) fn gravity<R: crate::num::Real>(r: R) -> R {
    let x = r.recip() * RE;
    x * x * G0
}

/// The paper's initial state (docs/model.md; q0 per R8: -V0 cos(gamma0)/r0 so that theta-dot = 0).
pub fn initial_state() -> [f64; 7] {
    let g0 = GAMMA0_DEG.to_radians();
    [R0, 0.0, V0, g0, M0, g0, -V0 * g0.cos() / R0]
}
