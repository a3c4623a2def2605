//! The atmosphere of Appendix A: speed of sound, density, pressure, as functions of the
//! altitude above Re in km, over any number of the model (crate::num): one run, its dual
//! numbers (the optimal-control solver differentiates through it) or lanes.

use super::atmosphere_table::AtmosphereTable;
use super::constants::*;
use crate::num::{Kernels, Mask, Real};
use serde::Serialize;

/// Speed of sound \[m/s\]: a = a0 sum c_i h^i (Appendix A), held at its 160 km value above
/// 160 km (docs/model.md R4). Horner form (expanded about the middle of the fit's range where
/// the number type asks: Real::polynomial).
#[inline(always)]
pub fn sound_speed<R: Real>(h_km: R) -> R {
    let hold = R::splat(SOUND_HOLD_KM);
    let h = h_km.gt(hold).select(hold, h_km);
    h.polynomial(&SOUND_C, SOUND_HOLD_KM / 2.0) * SOUND_A0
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
    pub fn of<K: Kernels<R>>(model: &AtmosphereModel, h_km: R) -> Self {
        match model.table() {
            None => Self::at::<K>(h_km),
            Some(t) => {
                let (rho, a) = t.density_and_sound::<R, K>(h_km);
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

/// Which atmosphere the vehicle flies through.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum AtmosphereModel {
    /// Appendix A's fit of density and speed of sound (docs/model.md R1, R4).
    Paper,
    /// The US Standard Atmosphere 1976 (isothermal above 86 km), as a C1 table.
    Us1976 { table: AtmosphereTable },
    /// The file's own table of density and speed of sound over altitude, C1.
    Table { table: AtmosphereTable },
}

impl AtmosphereModel {
    /// The table, for the tabulated models.
    pub fn table(&self) -> Option<&AtmosphereTable> {
        match self {
            AtmosphereModel::Paper => None,
            AtmosphereModel::Us1976 { table } | AtmosphereModel::Table { table } => Some(table),
        }
    }

    /// Density \[kg/m^3\], speed of sound \[m/s\] and pressure \[Pa\] at `h_km` (libm).
    pub fn at(&self, h_km: f64) -> Atmosphere<f64> {
        Atmosphere::<f64>::of::<crate::num::Libm>(self, h_km)
    }
}

crate::num::shared_lane_field!(AtmosphereModel);
