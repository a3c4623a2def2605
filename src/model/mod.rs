//! The vehicle and environment of docs/model.md: pure functions, SI units, f64 or dual numbers.

pub mod aero;
pub mod atmosphere;
pub mod constants;
pub mod orbit;
pub mod propulsion;
pub mod scales;
pub mod vehicle;
pub mod wind;

pub use orbit::OrbitElements;
pub use vehicle::{Forces, Stage, Vehicle};

use constants::*;

/// Gravity g = g0 (Re / r)^2 \[m/s^2\] (paper 2.1).
pub(crate) fn gravity<D: num_dual::DualNum<f64> + Copy>(r: D) -> D {
    let x = r.recip() * RE;
    x * x * G0
}

/// The paper's initial state (docs/model.md; q0 per R8: -V0 cos(gamma0)/r0 so that theta-dot = 0).
pub fn initial_state() -> [f64; 7] {
    let g0 = GAMMA0_DEG.to_radians();
    [R0, 0.0, V0, g0, M0, g0, -V0 * g0.cos() / R0]
}
