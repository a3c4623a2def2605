//! The planet the vehicle flies over (paper 2.1: spherical, non-rotating, inverse-square
//! gravity), as its vehicle file gives it.

use serde::Serialize;

/// The planet (paper 2.1: spherical, non-rotating, inverse-square gravity).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Planet {
    /// Radius Re \[m\]: altitudes are counted from it.
    pub radius: f64,
    /// Surface gravity g0 \[m/s^2\].
    pub g0: f64,
    /// Gravitational parameter mu = g0 Re^2 \[m^3/s^2\].
    pub mu: f64,
}

crate::num::shared_lane_field!(Planet);
