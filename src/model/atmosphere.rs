//! The atmosphere of Appendix A: speed of sound, density, pressure, as functions of the
//! altitude above Re in km. Generic over a dual-number type so that the optimal-control
//! solver can differentiate through it.

use super::constants::*;
use num_dual::DualNum;

/// Speed of sound \[m/s\]: a = a0 sum c_i h^i (Appendix A), held at its 160 km value above
/// 160 km (docs/model.md R4). Horner form.
#[inline(always)]
pub fn sound_speed<D: DualNum<f64> + Copy>(h_km: D) -> D {
    let h = if h_km.re() > SOUND_HOLD_KM {
        D::from(SOUND_HOLD_KM)
    } else {
        h_km
    };
    let mut p = D::from(SOUND_C[6]);
    for i in (0..6).rev() {
        p = p * h + SOUND_C[i];
    }
    p * SOUND_A0
}

/// Density \[kg/m^3\]: rho = b3 exp(-b1 - b2 h + b1 exp(-(a1 h + a2 h^2 + a3 h^3 + a4 h^4)))
/// (Appendix A, with a3 per docs/model.md R1).
#[inline(always)]
pub fn density<D: DualNum<f64> + Copy>(h_km: D) -> D {
    let h = h_km;
    let poly =
        h * (D::from(RHO_A[0]) + h * (D::from(RHO_A[1]) + h * (D::from(RHO_A[2]) + h * RHO_A[3])));
    let alpha2 = -poly;
    let alpha1 = -h * RHO_B[1] - RHO_B[0] + alpha2.exp() * RHO_B[0];
    alpha1.exp() * RHO_B[2]
}

/// Static pressure \[Pa\]: p = rho a^2 / gamma_air (Appendix A).
pub fn pressure<D: DualNum<f64> + Copy>(rho: D, sound_speed: D) -> D {
    rho * sound_speed * sound_speed / GAMMA_AIR
}

/// The three atmospheric quantities at one altitude.
#[derive(Clone, Copy, Debug)]
pub struct Atmosphere<D> {
    pub sound_speed: D,
    pub density: D,
    pub pressure: D,
}

impl<D: DualNum<f64> + Copy> Atmosphere<D> {
    /// Evaluate the atmosphere at altitude `h_km` above Re.
    #[inline(always)]
    pub fn at(h_km: D) -> Self {
        let a = sound_speed(h_km);
        let rho = density(h_km);
        Atmosphere {
            sound_speed: a,
            density: rho,
            pressure: pressure(rho, a),
        }
    }
}
