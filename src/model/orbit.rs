//! Orbit elements from (r, V, gamma) (docs/model.md): a = (2/r - V^2/mu)^-1,
//! e^2 = 1 + (r V^2 cos^2 gamma / mu)(r V^2 / mu - 2).

use super::constants::{APOGEE_TARGET, MU, PERIGEE_TARGET, RE};
use crate::num::{Kernels, Libm, Mask, Real};

/// Semi-major axis \[m\].
#[inline(always)]
pub(crate) fn semi_major_axis<R: Real>(r: R, v: R) -> R {
    (r.recip() * 2.0 - v * v / MU).recip()
}

/// Eccentricity (non-negative).
#[inline(always)]
pub(crate) fn eccentricity<R: Real, K: Kernels<R>>(r: R, v: R, gamma: R) -> R {
    let nu = r * v * v / MU;
    let c = K::sin_cos(gamma).1;
    let e2 = nu * c * c * (nu - 2.0) + 1.0;
    let zero = R::splat(0.0);
    e2.le(zero).select(zero, e2.sqrt())
}

/// Osculating orbit of a state, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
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
    /// Elements of the orbit through (r, V, gamma).
    pub fn from_state(r: f64, v: f64, gamma: f64) -> Self {
        let a = semi_major_axis(r, v);
        let e = eccentricity::<f64, Libm>(r, v, gamma);
        OrbitElements {
            a,
            e,
            perigee_alt: a * (1.0 - e) - RE,
            apogee_alt: a * (1.0 + e) - RE,
        }
    }
}

/// The target orbit, 80 x 150 nmi: a_f = Re + (hp + ha)/2, e_f = (ha - hp)/(2 a_f) (docs/model.md).
pub fn target() -> OrbitElements {
    let a = RE + 0.5 * (PERIGEE_TARGET + APOGEE_TARGET);
    let e = (APOGEE_TARGET - PERIGEE_TARGET) / (2.0 * a);
    OrbitElements {
        a,
        e,
        perigee_alt: PERIGEE_TARGET,
        apogee_alt: APOGEE_TARGET,
    }
}
