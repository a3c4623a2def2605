//! The atmosphere of Appendix A: speed of sound, density, pressure, as functions of the
//! altitude above Re in km, over any number of the model (crate::num): one run, its dual
//! numbers (the optimal-control solver differentiates through it) or lanes.

use super::constants::*;
use crate::num::{Kernels, Mask, Real};

/// Speed of sound \[m/s\]: a = a0 sum c_i h^i (Appendix A), held at its 160 km value above
/// 160 km (docs/model.md R4). Horner form.
#[inline(always)]
pub fn sound_speed<R: Real>(h_km: R) -> R {
    let hold = R::splat(SOUND_HOLD_KM);
    let h = h_km.gt(hold).select(hold, h_km);
    let mut p = R::splat(SOUND_C[6]);
    for i in (0..6).rev() {
        p = p * h + SOUND_C[i];
    }
    p * SOUND_A0
}

/// Density \[kg/m^3\]: rho = b3 exp(-b1 - b2 h + b1 exp(-(a1 h + a2 h^2 + a3 h^3 + a4 h^4)))
/// (Appendix A, with a3 per docs/model.md R1).
#[inline(always)]
pub fn density_with<R: Real, K: Kernels<R>>(h_km: R) -> R {
    let h = h_km;
    // Horner: h (a1 + h (a2 + h (a3 + h a4))).
    let mut t = h * RHO_A[3] + RHO_A[2];
    t = h * t + RHO_A[1];
    t = h * t + RHO_A[0];
    let alpha2 = -(h * t);
    let alpha1 = -h * RHO_B[1] - RHO_B[0] + K::exp(alpha2) * RHO_B[0];
    K::exp(alpha1) * RHO_B[2]
}

/// `density_with` the platform's libm.
pub fn density<R: Real>(h_km: R) -> R
where
    crate::num::Libm: Kernels<R>,
{
    density_with::<R, crate::num::Libm>(h_km)
}

/// Static pressure \[Pa\]: p = rho a^2 / gamma_air (Appendix A).
#[inline(always)]
pub fn pressure<R: Real>(rho: R, sound_speed: R) -> R {
    rho * sound_speed * sound_speed / GAMMA_AIR
}

/// The three atmospheric quantities at one altitude.
#[derive(Clone, Copy, Debug)]
pub struct Atmosphere<R> {
    pub sound_speed: R,
    pub density: R,
    pub pressure: R,
}

impl<R: Real> Atmosphere<R> {
    /// The vehicle's atmosphere `model` at altitude `h_km` above Re: Appendix A's fit, or a
    /// table (ln density and speed of sound C1 in the altitude, pressure rho a^2 / gamma_air).
    #[inline(always)]
    pub fn of<K: Kernels<R>>(model: &super::definition::AtmosphereModel, h_km: R) -> Self {
        match model.table() {
            None => Self::at::<K>(h_km),
            Some(t) => {
                let (ln_rho, a) = t.at(h_km);
                let rho = K::exp(ln_rho);
                Atmosphere {
                    sound_speed: a,
                    density: rho,
                    pressure: pressure(rho, a),
                }
            }
        }
    }

    /// Evaluate Appendix A's atmosphere at altitude `h_km` above Re.
    #[inline(always)]
    pub fn at<K: Kernels<R>>(h_km: R) -> Self {
        let a = sound_speed(h_km);
        let rho = density_with::<R, K>(h_km);
        Atmosphere {
            sound_speed: a,
            density: rho,
            pressure: pressure(rho, a),
        }
    }
}
