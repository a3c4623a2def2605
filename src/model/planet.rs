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

impl crate::num::LaneField for &'static Planet {
    type One = &'static Planet;
    #[inline(always)]
    fn splat_of(v: &Self::One) -> Self {
        v
    }
    #[inline(always)]
    fn lane_of(&self, _j: usize) -> Self::One {
        self
    }
    #[inline(always)]
    fn set_lane_of(&mut self, _j: usize, v: &Self::One) {
        // Lanes fly one vehicle: every lane's planet is the same.
        debug_assert!(std::ptr::eq(*self, *v) || **self == **v);
        *self = v;
    }
}

impl<S> crate::num::MapField<S> for &'static Planet {
    type Out = &'static Planet;
    #[inline(always)]
    fn map_field(&self, _f: &impl Fn(f64) -> S) -> Self::Out {
        self
    }
}
