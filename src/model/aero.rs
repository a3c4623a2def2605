//! Aerodynamic coefficients of Appendix A. Mach number `mach`, angle of attack in degrees
//! `a_d` (docs/model.md R7: C_L takes alpha in degrees, as do C_D and C_M); any number of the
//! model (crate::num), transcendentals through the kernels K.

use super::aero_table::{AeroTables, Coefficients};
use super::constants::*;
use super::definition::VehicleDef;
use crate::num::{Kernels, ParamOps, Real};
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

/// C_L, C_D, C_M at Mach `mach` and alpha `a_d` \[deg\] (before the run's scales and the
/// stage's drag factor) of the vehicle whose aerodynamic tables are `tables`, in the stage
/// whose table is `table` (each run, or lane, its own; negative: Appendix A's model); with
/// whether the point lay outside the table.
#[inline(always)]
pub(crate) fn coefficients<R: ParamOps<P>, P: Copy, K: Kernels<R>>(
    tables: &AeroTables,
    table: P,
    mach: R,
    a_d: R,
) -> Coefficients<R> {
    if tables.tables.is_empty() {
        return appendix_a::<R, K>(mach, a_d);
    }
    let index = R::splat(0.0) + table;
    let t = tables.at(index, mach, a_d);
    if !tables.appendix_a {
        return t;
    }
    let a = appendix_a::<R, K>(mach, a_d);
    let m = index.lt(R::splat(0.0));
    Coefficients {
        cl: R::select(m, a.cl, t.cl),
        cd: R::select(m, a.cd, t.cd),
        cm: R::select(m, a.cm, t.cm),
        outside: R::select(m, a.outside, t.outside),
        clamp_below_qbar: R::select(m, a.clamp_below_qbar, t.clamp_below_qbar),
    }
}

/// Appendix A's three coefficients, never outside. (A function, not a closure: the lane
/// engine's target-feature code inlines only what is marked so.)
#[inline(always)]
pub(crate) fn appendix_a<R: Real, K: Kernels<R>>(mach: R, a_d: R) -> Coefficients<R> {
    Coefficients {
        cl: lift_coefficient(mach, a_d),
        cd: drag_coefficient::<R, K>(mach, a_d),
        cm: moment_coefficient::<R, K>(mach, a_d),
        outside: R::splat(0.0),
        clamp_below_qbar: R::splat(0.0),
    }
}

/// An upper bound on |dC_M/d(a_d)| (per degree) at Mach `mach` in a stage whose bound's
/// coefficients are `per_mach` and `constant` (`stage_moment_slope_bound`): per_mach |M| +
/// constant. The closed loop's step control uses it to bound the aerodynamic part of the
/// pitch-mode speed without another transcendental.
#[inline(always)]
pub(crate) fn moment_slope_bound<R: ParamOps<P>, P: Copy>(per_mach: P, constant: P, mach: R) -> R {
    mach.abs() * per_mach + constant
}

/// The coefficients (per Mach, constant) of stage `k`'s |dC_M/d(a_d)| bound. Appendix A:
/// |P1| M + |P2| + |E1|, since the C_M2 envelope exp(-(M - M0)^2 w / wn) is at most 1
/// (w = M1 - (2/pi) atan(M2 (M - M0)) lies in [M1 - 1, M1 + 1] = [0.5, 2.5] > 0). A table:
/// its bound over the whole table (AeroTable::cm_slope_bound), independent of Mach.
pub(crate) fn stage_moment_slope_bound(def: &VehicleDef, k: usize) -> (f64, f64) {
    match def.aero_table(k) {
        None => (CM1_P[0].abs(), CM1_P[1].abs() + CM2_E[0].abs()),
        Some(t) => (0.0, t.cm_slope_bound()),
    }
}
