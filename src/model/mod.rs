//! The vehicle and environment of docs/model.md: pure functions, SI units, over any number of
//! the model (crate::num: one run as f64, its dual numbers, or lanes).

pub mod aero;
pub mod aero_table;
pub mod atmosphere;
pub mod atmosphere_table;
pub mod constants;
pub mod definition;
pub(crate) mod knots;
pub mod orbit;
pub mod pitch_inertia;
pub mod planet;
pub mod propulsion;
pub mod scales;
pub mod vehicle;
pub mod wind;

pub use definition::VehicleDef;
pub use orbit::OrbitElements;
pub use vehicle::{Forces, Stage, StageVehicle, Vehicle, MAX_STAGES};

/// Gravity g = g0 (Re / r)^2 \[m/s^2\] (paper 2.1) on the planet `d`.
#[inline(always)]
pub(crate) fn gravity<R: crate::num::Real>(d: &planet::Planet, r: R) -> R {
    gravity_at(d.radius, d.g0, r)
}

/// Gravity g = g0 (Re / r)^2 \[m/s^2\] (paper 2.1) at radius `r` on a planet of radius
/// `radius` and surface gravity `g0`.
#[inline(always)]
pub(crate) fn gravity_at<R: crate::num::ParamOps<P>, P: Copy>(radius: P, g0: P, r: R) -> R {
    let x = r.recip() * radius;
    x * x * g0
}

/// The paper's initial state (docs/model.md; q0 per R8: -V0 cos(gamma0)/r0 so that theta-dot = 0).
pub fn initial_state() -> [f64; 7] {
    VehicleDef::als().initial_state()
}
