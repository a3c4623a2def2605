//! The normalising scales of the paper's chapter 3 and the singular perturbation parameter.

use super::constants::*;

/// Length scale: Re \[m\].
pub(crate) const LENGTH: f64 = RE;
/// Acceleration scale: g0 \[m/s^2\].
pub(crate) const ACCEL: f64 = G0;
/// Mass scale: m_t \[kg\] (docs/model.md R5).
pub(crate) const MASS: f64 = M_T;

/// Velocity scale sqrt(Re g0) \[m/s\] (about 7908.76).
pub fn velocity() -> f64 {
    (LENGTH * ACCEL).sqrt()
}

/// Time scale sqrt(Re / g0) \[s\] (about 806.440).
pub fn time() -> f64 {
    (LENGTH / ACCEL).sqrt()
}

/// Reference pitch inertia Iyy_ref = A + B \[kg m^2\] (full fuel, paper ch. 3).
pub fn iyy_ref() -> f64 {
    IYY_A + IYY_B
}

/// Reference moment: ten engines deflected one degree in vacuum, M_ref = 10 Tvac l sin(1 deg).
pub(crate) fn moment_ref(moment_arm: f64) -> f64 {
    ENGINES_STAGE1 * TVAC_PER_ENGINE * moment_arm * 1f64.to_radians().sin()
}

/// Pitch time scale tau_p = sqrt(Iyy_ref / M_ref) \[s\] (paper ch. 3; about 5.97 s).
pub fn tau_p(iyy_ref: f64, moment_arm: f64) -> f64 {
    (iyy_ref / moment_ref(moment_arm)).sqrt()
}

/// Singular perturbation parameter eps = tau_p / sqrt(Re/g0) (paper eq. 3.2; about 0.0074).
pub fn epsilon(iyy_ref: f64, moment_arm: f64) -> f64 {
    tau_p(iyy_ref, moment_arm) / time()
}
