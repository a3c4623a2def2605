//! Orbit elements from (r, V, gamma) (docs/model.md): a = (2/r - V^2/mu)^-1,
//! e^2 = 1 + (r V^2 cos^2 gamma / mu)(r V^2 / mu - 2), about the vehicle's planet.

use super::planet::Planet;
use crate::num::{Kernels, Libm, Mask, ParamOps, Real};

/// Semi-major axis \[m\] about a planet of gravitational parameter `mu`.
#[inline(always)]
pub(crate) fn semi_major_axis<R: ParamOps<P>, P: Copy>(mu: P, r: R, v: R) -> R {
    (r.recip() * 2.0 - v * v / mu).recip()
}

/// Eccentricity (non-negative).
#[inline(always)]
pub(crate) fn eccentricity<R: Real, K: Kernels<R>>(mu: f64, r: R, v: R, gamma: R) -> R {
    let nu = r * v * v / mu;
    let c = K::sin_cos(gamma).1;
    let e2 = nu * c * c * (nu - 2.0) + 1.0;
    let zero = R::splat(0.0);
    e2.le(zero).select(zero, e2.sqrt())
}

/// Osculating orbit of a state, SI units.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct OrbitElements {
    /// Semi-major axis \[m\].
    pub a: f64,
    /// Eccentricity.
    pub e: f64,
    /// Perigee altitude above Re \[m\].
    pub perigee_alt: f64,
    /// Apogee altitude above Re \[m\].
    pub apogee_alt: f64,
}

impl OrbitElements {
    /// Elements of the orbit through (r, V, gamma) about `planet`.
    pub fn from_state(planet: &Planet, r: f64, v: f64, gamma: f64) -> Self {
        let a = semi_major_axis(planet.mu, r, v);
        let e = eccentricity::<f64, Libm>(planet.mu, r, v, gamma);
        OrbitElements {
            a,
            e,
            perigee_alt: a * (1.0 - e) - planet.radius,
            apogee_alt: a * (1.0 + e) - planet.radius,
        }
    }
}
