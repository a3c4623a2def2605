//! Step control of the closed loop (docs/model.md R10): a step bounded by the speed of the run's
//! own pitch mode, and an error estimate on every step that rejects and retries what that
//! bound alone would get wrong. A run that cannot meet its error bound within the step budget
//! ends with status `step_unresolved`, never "ok".
//!
//! ## The pitch-mode bound
//!
//! Linearise the pitch pair (theta, q) of eq. 2.1 under the combined law of paper 7.1,
//! beta = ... + K_theta (theta - theta_cmd) + K_q q (theta_cmd does not depend on theta; with
//! the alpha switch it is gamma):
//!
//! ```text
//! d/dt [dtheta]   [ 0  1 ] [dtheta]        a = (M_alpha - T l cos(beta) K_theta) / Iyy
//!      [dq    ] = [ a  b ] [dq    ],       b = -T l cos(beta) K_q / Iyy
//! ```
//!
//! with M_alpha = qbar S cbar dC_M/dalpha. Its eigenvalues b/2 +- sqrt(b^2/4 + a) have the
//! largest modulus rho = |b|/2 + sqrt(b^2/4 + a) where they are real and sqrt(-a) where they
//! are complex. M_alpha is known only within |dC_M/dalpha| <= aero::moment_slope_bound (no
//! extra transcendental per step), so rho is taken at the worse end of the interval of a it
//! allows, and cos(beta) <= 1: rho is never below the true speed. RK4 is
//! stable for |lambda| h < 2.78 on the real axis and 2.83 on the imaginary one; the step is held
//! to h <= `stiffness_factor` / rho (default 2: a real fast mode is still damped, R(-2) = 0.33).
//! With the nominal vehicle the bound does not bind (rho stays below 1.9 /s, the error
//! estimate holds steps to 2 s or less); at Iyy x 0.1
//! with the nominal's gains rho reaches ~45 /s late in stage 2, and the step follows it.
//!
//! ## The error estimate
//!
//! Classical RK4 with its stages k1..k4 and the derivative at the new point k5 = f(x_{n+1})
//! (which the closed loop computes anyway: it is the next step's k1, "first same as last")
//! has the embedded third-order solution with weights (1/6, 1/3, 1/3, 0, 1/6), so
//!
//! ```text
//! x4 - x3 = h/6 (k4 - k5)
//! ```
//!
//! estimates the local error of the third-order solution, an upper estimate of RK4's own.
//! Scaled per component by atol_i + rtol |x_i| and maximised, it is the step's error norm:
//! above 1 the step is rejected and retried shorter (h x max(0.2, 0.9 err^-1/4), the estimate
//! being O(h^4)); otherwise the next step may grow again, up to dt and the pitch-mode bound.
//!
//! ## Kinks
//!
//! RK4 keeps its order only where the right-hand side is smooth across the step. Two kinks sit
//! inside ordinary flight (docs/performance.md, "Step economy", measures each):
//!
//! - the gimbal clamp, beta = clamp(beta_cmd, +-limit), touched by almost every dispersed run:
//!   a step whose two ends lie on either side of the limit, with the crossing (linear in the
//!   command between the ends) more than KINK_TOL inside it, is rejected and retried ending
//!   at the crossing (`gimbal_kinks`). It cut the worst m_f error of 400 baseline runs against
//!   the step-converged answer from 9.0 g to 1.1 g for 5 more right-hand sides per run;
//! - the schedule's nodes, where the law (linear in mass between nodes) changes slope. The
//!   change is small (the slope of a smooth reference sampled about 1 s apart changes by its
//!   second derivative times the spacing), and by default steps cross them: the error estimate
//!   sees each, and a step it finds too large is retried. With `land_on_nodes` steps end on
//!   each instead (crossed at known times: the mass flow is constant; within NODE_SPLIT steps
//!   of the next node the distance is split into equal steps). That holds a run to one step
//!   per node interval at least: 2 740 right-hand sides per baseline run against 2 270
//!   crossing them, for a worst m_f error of 1.9 g against 3.7 g (400 runs,
//!   docs/performance.md). A slowly damped pitch loop carries each kink's transient further
//!   and adds them up: on the stiff grid, crossing the nodes at a largest step of 0.5, 1 or
//!   1.5 s left one off-design run each beyond a bound with status ok (alpha at staging at
//!   Iyy x 3, m_f at Iyy x 100 with rebuilt gains). So a run whose loop damps slower than
//!   NODE_DAMPING (sigma < 0.8 /s, half the paper's vehicle's 1.6 /s at staging) lands on the
//!   nodes whatever `land_on_nodes` says: every largest step from 0.25 to 2 s then holds the
//!   grid within its bounds, for 8 more right-hand sides per baseline run (docs/performance.md,
//!   the stiff grid's work against precision).
//!
//! Steps that start within APPROACH_TIME (5 s) of a staging are at most APPROACH_STEP (0.25 s,
//! sim::ordinary::before_staging): alpha at staging is sampled there, and its error is the
//! local error of the last few steps before it. Without the rule, 2 s steps put it at 1.6 of
//! its 1e-4 deg bound; with it, 0.21.
//! That holds where the pitch loop damps within a second or two, as the paper's vehicle's does
//! (sigma, the loop's least decay rate, 1.6 /s at staging). An off-design loop damps slower
//! (Iyy x 30 with the nominal's gains: 0.054 /s), and errors made well before the 5 s are still
//! in alpha at staging: 3.4 of its bound on that run. Steps that start within
//! APPROACH_DAMPING / sigma (2.5 / sigma, at most 60 s) of a staging are therefore at most
//! APPROACH_FAR_STEP (0.5 s): 46 s on that run, for 0.57 of the bound (1 s steps there: 1.3;
//! a window of 2 / sigma or 3 / sigma: within 0.6). The paper's vehicle's window stays 5 s.
//!
//! ## The final stretch
//!
//! Steps that start in the last stage within END_TIME (80 s) of the end at a = a_f are at most
//! END_STEP (1 s, sim::ordinary::before_the_end). The time left is the orbit energy still to gain
//! over its present rate, which grows towards the end, so the stretch starts no later than 80 s
//! before it. A local error made there has no time left to be flown out: it lands in the
//! terminal state, and m_f's 0.01 kg bound is an energy error of about 2 J/kg. An off-design
//! pitch loop (Iyy x 30 with the nominal's gains) oscillates with the outer loop's gains, which
//! grow towards the end, and took 2 s steps there that the error estimate passed: m_f was
//! 0.012 kg off the converged answer, 0.002 kg with the rule. The baseline's steps are at most
//! 1 s there already: the rule costs it no right-hand sides (docs/performance.md).
//!
//! A 1-cosine gust (model::wind), a kilometre or so thick, is crossed in at least
//! GUST_STEPS steps (sim::ordinary::through_gust): the error estimate alone takes steps of a second there and
//! misses the peaks the gust shapes. `dense_peaks` locates the peaks between samples
//! (sim::maxima::parabola_peak; max |q| by the step's cubic Hermite interpolant,
//! sim::maxima::hermite_extremum) instead of reading them at step ends.

use crate::num::{Mask, Real};
use serde::{Deserialize, Serialize};

/// How the closed loop chooses its steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StepMode {
    /// At most dt, at most `stiffness_factor / rho` (the pitch-mode bound), error-checked on
    /// every step (rejected and retried where the estimate exceeds the tolerance).
    #[default]
    Adaptive,
    /// Exactly dt on every step (but those cut short by an event), no bound, no retry; the
    /// estimate is still computed, and a run with a step above the error bound ends
    /// `step_unresolved` instead of "ok". For step-convergence studies.
    Fixed,
}

/// Settings of the step control.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StepControl {
    pub mode: StepMode,
    /// h <= stiffness_factor / rho, rho the pitch-mode speed bound \[1/s\].
    pub stiffness_factor: f64,
    /// Relative tolerance of the per-step error estimate.
    pub rtol: f64,
    /// Absolute tolerances of (r \[m\], phi \[rad\], V \[m/s\], gamma \[rad\], m \[kg\],
    /// theta \[rad\], q \[rad/s\]).
    pub atol: [f64; 7],
    /// Smallest step the control may take \[s\]; an error above tolerance there ends the run
    /// with `step_unresolved`.
    pub min_step: f64,
    /// Most steps (accepted and rejected) a run may take; past it the run ends with
    /// `step_unresolved`.
    pub max_steps: u32,
    /// Under step control, end steps on the schedule's interior nodes (where the law,
    /// linear in mass between nodes, changes slope: a small kink in the right-hand side).
    /// Crossing times are known: the mass flow is constant. Off by default: the error
    /// estimate handles the kinks at fewer right-hand sides (module docs).
    pub land_on_nodes: bool,
    /// Under step control, end steps where the gimbal command crosses its limit (the clamp's
    /// kink in the right-hand side): a step whose two ends lie on either side of the limit,
    /// with the crossing (located linearly in the command) more than KINK_TOL inside it, is
    /// retried ending at the crossing.
    pub gimbal_kinks: bool,
    /// Peaks (max qbar, max qbar |alpha| with its time and altitude, max |alpha|) located
    /// between samples: where a sample is the largest of its two neighbours, the vertex of the
    /// parabola through the three (sim::maxima::parabola_peak), not the sample itself; alpha at
    /// max qbar is alpha at that vertex, linear between the samples beside it. max |q| is the
    /// extremum inside the step of the cubic Hermite interpolant from q and q' at its two ends
    /// (sim::maxima::hermite_extremum).
    pub dense_peaks: bool,
}

impl Default for StepControl {
    fn default() -> Self {
        StepControl {
            mode: StepMode::Adaptive,
            stiffness_factor: 2.0,
            rtol: 0.0,
            atol: DEFAULT_ATOL,
            min_step: 1e-4,
            max_steps: crate::integrate::MAX_STEPS,
            land_on_nodes: false,
            gimbal_kinks: true,
            dense_peaks: true,
        }
    }
}

/// What a user may ask for as the largest step \[s\] (`simulate --dt`, spec `[integration]
/// dt`), and the message when it is outside: below a millisecond no run finishes within any
/// sensible budget, and the step control shortens steps where the dynamics ask anyway.
pub(crate) const DT_RANGE: std::ops::RangeInclusive<f64> = 0.001..=2.0;
/// What a user may ask for as a run's step budget.
pub(crate) const MAX_STEPS_RANGE: std::ops::RangeInclusive<u32> = 1..=50_000_000;

/// Check a requested largest step and step budget against DT_RANGE and MAX_STEPS_RANGE: the
/// name of the offending setting ("dt" or "max_steps") and the reason.
pub(crate) fn check_request(dt: f64, max_steps: u32) -> Result<(), (&'static str, String)> {
    if !DT_RANGE.contains(&dt) {
        return Err((
            "dt",
            format!(
                "must be in [{}, {}] s, got {dt}",
                DT_RANGE.start(),
                DT_RANGE.end()
            ),
        ));
    }
    if !MAX_STEPS_RANGE.contains(&max_steps) {
        return Err((
            "max_steps",
            format!(
                "must be in {}..={}, got {max_steps}",
                MAX_STEPS_RANGE.start(),
                MAX_STEPS_RANGE.end()
            ),
        ));
    }
    Ok(())
}

/// Default absolute tolerances (see `StepControl::atol`), chosen by measurement against the
/// step-converged answer (docs/performance.md, "Step economy"): gamma's sets m_f and the peaks
/// (at 3e-7 rad the worst max qbar |alpha| of 400 winds runs was 0.99 of its bound, at 1.5e-7
/// 0.26); theta's and q's are four times those before, which held every step to a node
/// interval. An unstable or under-resolved pitch loop still fails them by orders of magnitude
/// (docs/validation.md, "Step control").
pub(crate) const DEFAULT_ATOL: [f64; 7] = [1e-2, 1e-9, 1e-4, 1.5e-7, 1e-3, 1.2e-5, 1.2e-4];

/// A step that reaches within this of an event time \[s\] lands on the event (staging, the
/// alpha switch): float round-off in the sum of steps never leaves a sliver of a step.
pub(crate) const EVENT_TOL: f64 = 1e-12;

/// The alpha switch is in force from this long before its time \[s\] (a run that landed on
/// the switch time by the sum of its steps is past it).
pub(crate) const SWITCH_TOL: f64 = 1e-9;

/// A gimbal-limit crossing within this of a step's end \[s\] is taken as on it
/// (StepControl::gimbal_kinks).
pub(crate) const KINK_TOL: f64 = 1e-3;

/// A 1-cosine gust is crossed in at least this many steps (sim::ordinary::through_gust).
pub(crate) const GUST_STEPS: f64 = 32.0;

/// Steps that start within this long before a staging \[s\] are at most APPROACH_STEP
/// (sim::ordinary::before_staging): alpha at staging is sampled there, and its error is the local
/// error of the last few steps (the pitch loop damps what came before within a second or two).
pub(crate) const APPROACH_TIME: f64 = 5.0;

/// The largest step \[s\] within APPROACH_TIME before a staging.
pub(crate) const APPROACH_STEP: f64 = 0.25;

/// A slowly damped pitch loop carries its errors to staging from further back: steps that start
/// within APPROACH_DAMPING / sigma of a staging (sigma the loop's least decay rate,
/// step::pitch_mode), at most APPROACH_TIME_MAX, are at most APPROACH_FAR_STEP
/// (sim::ordinary::before_staging; module docs, "Kinks"). The paper's vehicle damps at 1.6 /s
/// there, so the window is its 5 s.
pub(crate) const APPROACH_DAMPING: f64 = 2.5;

/// The largest step \[s\] in the slow loop's window before a staging (APPROACH_DAMPING).
pub(crate) const APPROACH_FAR_STEP: f64 = 0.5;

/// The longest window before a staging \[s\] (a loop that does not damp, or barely).
pub(crate) const APPROACH_TIME_MAX: f64 = 60.0;

/// Steps that start in the last stage within this long of the end at a = a_f \[s\] (as the orbit
/// energy still to gain at its present rate puts it) are at most END_STEP
/// (sim::ordinary::before_the_end; module docs, "The final stretch").
pub(crate) const END_TIME: f64 = 80.0;

/// The largest step \[s\] in the final stretch (END_TIME).
pub(crate) const END_STEP: f64 = 1.0;

/// Under step control, a run whose pitch loop damps slower than this \[1/s\] (sigma, its least
/// decay rate) lands on the schedule's nodes whatever `land_on_nodes` says (module docs,
/// "Kinks"); the paper's vehicle's damps at 1.6 /s at staging.
pub(crate) const NODE_DAMPING: f64 = 0.8;

/// Steps land on the schedule's next node (StepControl::land_on_nodes) once it is within this
/// many steps: the distance is split into equal steps.
pub(crate) const NODE_SPLIT: f64 = 4.0;

/// A distance to the node within this relative margin of a whole number of steps takes that
/// number (not one more).
pub(crate) const SPLIT_ROUND: f64 = 1e-9;

/// A step counts as the smallest (`StepControl::min_step`) within this relative margin.
pub(crate) const MIN_STEP_REL: f64 = 1e-9;

/// The linearised pitch loop's speed and damping (module docs): its spectral-radius bound rho
/// \[1/s\] and its least decay rate sigma \[1/s\], both over the M_alpha its bound allows.
/// `thrust` \[N\], `arm` \[m\], `iyy` \[kg m^2\], `m_alpha_bound` \[N m/rad\] (|dMaero/dalpha|
/// bound), `k_theta` \[rad/rad\] and `k_q` \[s\] the law's gains on theta and q.
#[inline(always)]
pub(crate) fn pitch_mode<R: Real>(
    thrust: R,
    arm: R,
    iyy: R,
    m_alpha_bound: R,
    k_theta: R,
    k_q: R,
) -> (R, R) {
    let tl = thrust.abs() * arm;
    let b = tl * k_q / iyy;
    // a lies in [a_lo, a_hi] (M_alpha known only within its bound); rho grows with a where
    // the roots are real and with -a where they are complex, so its largest value over the
    // interval is at one of its ends.
    let a_lo = (-m_alpha_bound - tl * k_theta) / iyy;
    let a_hi = (m_alpha_bound - tl * k_theta) / iyy;
    let rho = pair_spectral_radius(a_lo, b).max(pair_spectral_radius(a_hi, b));
    // The eigenvalues -b/2 +- sqrt(b^2/4 + a): the slower decays at b/2 - sqrt(b^2/4 + a) where
    // real, at b/2 where complex; b^2/4 + a grows with a, so the least rate is at a_hi.
    let disc = b * 0.25 * b + a_hi;
    let sigma = b * 0.5 - disc.max(R::splat(0.0)).sqrt();
    (rho, sigma)
}

/// Spectral radius of [[0, 1], [a, -b]]: |b|/2 + sqrt(b^2/4 + a) for real roots, sqrt(-a) for
/// complex ones.
#[inline(always)]
pub(crate) fn pair_spectral_radius<R: Real>(a: R, b: R) -> R {
    let disc = b * 0.25 * b + a;
    disc.ge(R::splat(0.0))
        .select(b.abs() * 0.5 + disc.sqrt(), (-a).sqrt())
}

/// The error norm of one step: max_i |h/6 (k4_i - k5_i)| / (atol_i + rtol max(|x_i|, |xn_i|)).
/// NaN when the estimate is not finite (a NaN is never <= 1: the step is rejected).
#[inline(always)]
pub(crate) fn error_norm<R: Real>(
    c: &StepControl,
    x: &[R; 7],
    xn: &[R; 7],
    k4: &[R; 7],
    k5: &[R; 7],
    h: R,
) -> R {
    let h6 = h / 6.0;
    let e: [R; 7] = std::array::from_fn(|i| h6 * (k4[i] - k5[i]));
    scaled_norm(c, x, xn, &e)
}

/// The norm of a step's error estimate `e` from `x` to `xn`: max_i |e_i| / (atol_i + rtol
/// max(|x_i|, |xn_i|)); NaN when an e_i is NaN.
#[inline(always)]
pub(crate) fn scaled_norm<R: Real>(c: &StepControl, x: &[R; 7], xn: &[R; 7], e: &[R; 7]) -> R {
    let mut bad = <R::Mask as Mask>::splat(false);
    for e in e {
        bad = bad.or(e.is_nan());
    }
    let atol = c.atol.map(R::splat);
    bad.select(
        R::splat(f64::NAN),
        finite_norm(&atol, R::splat(c.rtol), x, xn, e),
    )
}

/// max_i |e_i| / (atol_i + rtol max(|x_i|, |xn_i|)) of a finite estimate `e` from a finite
/// `x` (the scale is atol_i exactly where rtol is 0). The GPU's `finite_norm` is generated
/// from it; its steps guard the estimate's finiteness themselves.
#[inline(always)]
pub(crate) fn finite_norm<R: Real>(
    atol: &[R; 7],
    rtol: R,
    x: &[R; 7],
    xn: &[R; 7],
    e: &[R; 7],
) -> R {
    let mut err = R::splat(0.0);
    for i in 0..7 {
        let sc = x[i].abs().max(xn[i].abs()) * rtol + atol[i];
        err = err.max(e[i].abs() / sc);
    }
    err
}

/// The safety factor on the step the error estimate asks for.
pub(crate) const STEP_SAFETY: f64 = 0.9;
/// The most a step may shrink after one attempt (also the factor after a NaN estimate).
pub(crate) const STEP_FACTOR_MIN: f64 = 0.2;
/// The most a step may grow after one attempt.
pub(crate) const STEP_FACTOR_MAX: f64 = 5.0;

/// The factor on h after a step with error norm `err` (the estimate is O(h^4)):
/// STEP_SAFETY err^(-1/4) within [STEP_FACTOR_MIN, STEP_FACTOR_MAX]; the least for NaN, the
/// most for 0.
#[inline(always)]
pub(crate) fn step_factor<R: Real>(err: R) -> R {
    // err^(-1/4) as two square roots (a pow per step costs 3% of a run).
    let f = (R::splat(STEP_SAFETY) / err.sqrt().sqrt()).clamp(STEP_FACTOR_MIN, STEP_FACTOR_MAX);
    let f = err.eq(R::splat(0.0)).select(R::splat(STEP_FACTOR_MAX), f);
    // A NaN norm fails the comparison (an error norm is never negative).
    err.ge(R::splat(0.0)).select(f, R::splat(STEP_FACTOR_MIN))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_and_the_damping_are_the_pitch_pairs() {
        // Against an eigen-solve of [[0, 1], [a, b]]: exact where M_alpha is known (bound 0);
        // for any M_alpha within its bound, rho never below the true radius and sigma never
        // above the true least decay rate.
        for (tl, iyy, ma, kt, kq) in [
            (8e8, 5e8, 0.0, 1.1, 1.6),
            (2.6e8, 5.5e6, 0.0, 1.0, 1.6),
            (9e8, 5e8, 2e8, 1.1, 0.1),
            (1e8, 1e9, 0.0, 1.0, 0.0),
            (9e8, 5e8, 2e9, 0.3, 1.0),
            (8e8, 1.5e10, 1e8, 1.1, 1.6),
        ] {
            let (rho, sigma) = pitch_mode(tl, 1.0, iyy, ma, kt, kq);
            for f in [-1.0, -0.5, 0.0, 0.5, 1.0] {
                let a = (f * ma - tl * kt) / iyy;
                let b = -tl * kq / iyy;
                let ev = nalgebra::Matrix2::new(0.0, 1.0, a, b).complex_eigenvalues();
                let true_rho = ev.iter().map(|z| z.norm()).fold(0.0, f64::max);
                let least = ev.iter().map(|z| -z.re).fold(f64::INFINITY, f64::min);
                assert!(rho >= true_rho * (1.0 - 1e-12), "rho {rho} < {true_rho}");
                let tol = 1e-12 * least.abs().max(1e-9);
                assert!(sigma <= least + tol, "sigma {sigma} > {least}");
                if ma == 0.0 {
                    assert!(
                        (rho - true_rho).abs() <= 1e-9 * true_rho,
                        "exact without aerodynamics: {rho} vs {true_rho}"
                    );
                    assert!(
                        (sigma - least).abs() <= 1e3 * tol,
                        "exact without aerodynamics: {sigma} vs {least}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_embedded_estimate_is_third_order() {
        // x' = -x from 1: the estimate h/6 (k4 - k5) shrinks as h^4.
        let est = |h: f64| {
            let f = |x: f64| -x;
            let k1 = f(1.0);
            let k2 = f(1.0 + 0.5 * h * k1);
            let k3 = f(1.0 + 0.5 * h * k2);
            let k4 = f(1.0 + h * k3);
            let xn = 1.0 + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            (h / 6.0 * (k4 - f(xn))).abs()
        };
        let ratio = est(0.02) / est(0.01);
        assert!((ratio - 16.0).abs() < 0.5, "ratio {ratio}");
    }

    #[test]
    fn a_nan_estimate_shrinks_the_step() {
        let c = StepControl::default();
        let x = [1.0; 7];
        let mut k5 = [0.0; 7];
        k5[2] = f64::NAN;
        let e = error_norm(&c, &x, &x, &[0.0; 7], &k5, 0.1);
        assert!(e.is_nan());
        assert_eq!(step_factor(e), 0.2);
    }
}
