//! Aerodynamic coefficients of Appendix A. Mach number `mach`, angle of attack in degrees
//! `a_d` (docs/model.md R7: C_L takes alpha in degrees, as do C_D and C_M); any number of the
//! model (crate::num), transcendentals through the kernels K.

use super::constants::*;
use crate::num::{Kernels, Real};
use std::f64::consts::PI;

/// Lift coefficient C_L = (0.043 + 1.625e-3 M) a_d (Appendix A, docs/model.md R7).
#[inline(always)]
pub(crate) fn lift_coefficient<R: Real>(mach: R, a_d: R) -> R {
    (mach * CL_M + CL_0) * a_d
}

/// Zero-lift drag C_D0 = D0 + (D1 + D2 atan(D3 (M - D4))) (1 + D5 exp(D6 (M - D7)^2)).
#[inline(always)]
pub(crate) fn zero_lift_drag<R: Real, K: Kernels<R>>(mach: R) -> R {
    let d = CD0_D;
    let s = K::atan((mach - d[4]) * d[3]) * d[2] + d[1];
    let dm = mach - d[7];
    let bump = K::exp(dm * dm * d[6]) * d[5] + 1.0;
    s * bump + d[0]
}

/// Drag coefficient C_D = C_D0(M) + k(M) a_d^2, k = -3.125e-5 M + 1.3e-3 (Appendix A),
/// before the stage factor (halved after staging) is applied.
#[inline(always)]
pub(crate) fn drag_coefficient<R: Real, K: Kernels<R>>(mach: R, a_d: R) -> R {
    let k = mach * CDK_M + CDK_0;
    zero_lift_drag::<R, K>(mach) + k * a_d * a_d
}

/// Pitching-moment coefficient C_M = C_M1 + C_M2, positive nose-up (Appendix A; C_M2's
/// exponent as read in docs/model.md R2).
#[inline(always)]
pub(crate) fn moment_coefficient<R: Real, K: Kernels<R>>(mach: R, a_d: R) -> R {
    let p = CM1_P;
    let cm1 = mach * a_d * p[0] + a_d * p[1] + mach * p[2] + p[3];
    let dm = mach - CM2_MACH0;
    let width = -K::atan(dm * CM2_M2) * (2.0 / PI) + CM2_M1;
    let cm2 = (a_d * CM2_E[0] + CM2_E[1]) * K::exp(-(dm * dm) * width / CM2_WN);
    cm1 + cm2
}

/// An upper bound on |dC_M/d(a_d)| (per degree) at Mach `mach`: |P1| M + |P2| + |E1|, since the
/// C_M2 envelope exp(-(M - M0)^2 w / wn) is at most 1 (w = M1 - (2/pi) atan(M2 (M - M0)) lies
/// in [M1 - 1, M1 + 1] = [0.5, 2.5] > 0). The closed loop's step control uses it to bound the
/// aerodynamic part of the pitch-mode speed without another transcendental.
#[inline(always)]
pub(crate) fn moment_slope_bound<R: Real>(mach: R) -> R {
    let (per_mach, constant) = moment_slope_bound_coefficients();
    mach.abs() * per_mach + constant
}

/// The two coefficients of `moment_slope_bound` (per Mach, constant), for the shader prelude.
pub(crate) fn moment_slope_bound_coefficients() -> (f64, f64) {
    (CM1_P[0].abs(), CM1_P[1].abs() + CM2_E[0].abs())
}
