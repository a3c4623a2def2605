//! A run's maxima between samples (the parabola through three samples, the extremum of a
//! step's cubic Hermite interpolant) and the time its gimbal command spends beyond the limit,
//! written once over the numbers of crate::num.

use super::closed_loop::Eval;
use super::peaks::{Peaks, Samples};
use super::step;
use crate::model::gravity_at;
use crate::num::{Kernels, Mask, Real};

/// A peak sample not taken yet (finite, as the shader needs; larger than any sample, so that no
/// parabola is fitted through it, and its time 0 is no interval).
pub(crate) const NO_SAMPLE: f64 = 1e30;

/// The most two neighbouring sample spacings may differ by (a factor) for a parabola through
/// them to locate a peak.
pub(crate) const PEAK_SPACING: f64 = 2.0;

/// The peak of the parabola through three samples (t0, y0), (t1, y1), (t2, y2) where y1 is
/// at least both neighbours, the spacings within PEAK_SPACING of each other and the parabola
/// opens downward: whether it applies, its value and
/// its time (within [t0 + (t1 - t0) / 2, t1 + (t2 - t1) / 2]). With a = the divided difference
/// of the two secant slopes s0, s1 and b = s0 + a (t1 - t0), the slope at t1: t* = t1 - b / 2a,
/// y* = y1 - b^2 / 4a.
#[inline(always)]
pub(crate) fn parabola_peak<R: Real>(t0: R, y0: R, t1: R, y1: R, t2: R, y2: R) -> (R::Mask, R, R) {
    let (d0, d1) = (t1 - t0, t2 - t1);
    let zero = R::splat(0.0);
    let (s0, s1) = ((y1 - y0) / d0, (y2 - y1) / d1);
    let a = (s1 - s0) / (d0 + d1);
    let b = s0 + a * d0;
    let ts = t1 - b / (a * 2.0);
    let ys = y1 - b * b / (a * 4.0);
    // Samples about evenly spaced (within PEAK_SPACING of each other): a parabola through
    // uneven ones (a short step at an event or a kink beside a long one) takes its slope from
    // the short one and turns round-off into a peak.
    let ok = d0
        .gt(zero)
        .and(d1.gt(zero))
        .and(d0.le(d1 * PEAK_SPACING))
        .and(d1.le(d0 * PEAK_SPACING))
        .and(y1.ge(y0))
        .and(y1.ge(y2))
        .and(a.lt(zero))
        .and(ys.is_finite());
    (ok, ys, ts)
}

/// The extremum inside a step of the cubic Hermite interpolant through the values `y0`, `y1`
/// and the rates `d0`, `d1` at its ends, `h` apart, where the rate changes sign inside (the
/// one root in (0, 1) of the interpolant's quadratic derivative): whether it applies and its
/// value. With s = (t - t0) / h, m0 = h d0, m1 = h d1, D = y1 - y0:
/// p(s) = y0 + m0 s + c2 s^2 + c3 s^3, c2 = 3 D - 2 m0 - m1, c3 = m0 + m1 - 2 D, and
/// p'(s) = m0 + 2 c2 s + 3 c3 s^2, its roots by the stable form q = -(B + sgn(B) sqrt(B^2 -
/// 4AC)) / 2: q / A and C / q.
#[inline(always)]
pub(crate) fn hermite_extremum<R: Real>(h: R, y0: R, d0: R, y1: R, d1: R) -> (R::Mask, R) {
    let (zero, one) = (R::splat(0.0), R::splat(1.0));
    let (m0, m1) = (h * d0, h * d1);
    let dy = y1 - y0;
    let c2 = dy * 3.0 - m0 * 2.0 - m1;
    let c3 = m0 + m1 - dy * 2.0;
    let (a, b) = (c3 * 3.0, c2 * 2.0);
    let disc = (b * b - a * m0 * 4.0).max(zero);
    let q = (b + b.ge(zero).select(one, -one) * disc.sqrt()) * -0.5;
    let inside = |r: R| r.ge(zero).and(r.le(one));
    // C / q is the root where A vanishes (then q = -B, the linear root); q / A otherwise.
    let r2 = m0 / q;
    let s = inside(r2).select(r2, a.eq(zero).select(r2, q / a));
    let y = y0 + s * (m0 + s * (c2 + s * c3));
    let across = d0
        .gt(zero)
        .and(d1.lt(zero))
        .or(d0.lt(zero).and(d1.gt(zero)));
    let ok = across.and(h.gt(zero)).and(q.eq(zero).not()).and(inside(s));
    (ok.and(y.is_finite()), y)
}

/// The value at `t` of the line through (t0, y0) and (t1, y1).
#[inline(always)]
fn between<R: Real>(t0: R, y0: R, t1: R, y1: R, t: R) -> R {
    y0 + (y1 - y0) * ((t - t0) / (t1 - t0))
}

/// The maxima `p` at the run's time `t`, state `x` and its evaluation `e` there, in the
/// lanes `m`, `sm` the dense peaks' samples (`planet`: its radius and surface gravity; `K`
/// the transcendentals); with
/// `peaks` (StepControl::dense_peaks) a sample that was the largest of its neighbours gives
/// way to its parabola's vertex (and alpha at max qbar to alpha there, linear between the
/// samples beside it), and max |q| to the extremum of the step's cubic Hermite interpolant,
/// `dq_end` the rate q' at the step's end under the step's own law (`e.d[6]` but where the
/// step ends on a switch of the law).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn record<R: Real, K: Kernels<R>>(
    p: &mut Peaks<R>,
    sm: &mut Samples<R>,
    m: R::Mask,
    t: R,
    x: &[R; 7],
    e: &Eval<R>,
    dq_end: R,
    (radius, g0): (R, R),
    peaks: bool,
) {
    let alpha = e.alpha;
    let qa = e.qbar * alpha.abs();
    if peaks {
        let h = x[0] - radius;
        let (ok, ys, ts) = parabola_peak(sm.t0, sm.qa0, sm.t1, sm.qa1, t, qa);
        let up = m.and(ok).and(ys.gt(p.max_qbar_alpha));
        p.max_qbar_alpha = up.select(ys, p.max_qbar_alpha);
        p.t_max_qbar_alpha = up.select(ts, p.t_max_qbar_alpha);
        let h_at = between(sm.t1, sm.h1, t, h, ts);
        p.h_max_qbar_alpha = up.select(h_at, p.h_max_qbar_alpha);
        let (ok, ys, ts) = parabola_peak(sm.t0, sm.qb0, sm.t1, sm.qb1, t, e.qbar);
        let up = m.and(ok).and(ys.gt(p.max_qbar));
        p.max_qbar = up.select(ys, p.max_qbar);
        // alpha at max qbar: linear in time between the samples on either side of the vertex.
        let al_at = ts.le(sm.t1).select(
            between(sm.t0, sm.al0, sm.t1, sm.al1, ts),
            between(sm.t1, sm.al1, t, alpha, ts),
        );
        p.alpha_at_max_qbar = up.select(al_at, p.alpha_at_max_qbar);
        // max |alpha| at its parabola's vertex (alpha's rate is not at hand in wind: the
        // aerodynamics see it against the air).
        let abs_alpha = alpha.abs();
        let (ok, ys, _) = parabola_peak(sm.t0, sm.aa0, sm.t1, sm.aa1, t, abs_alpha);
        let up = m.and(ok).and(ys.gt(p.max_abs_alpha));
        p.max_abs_alpha = up.select(ys, p.max_abs_alpha);
        sm.aa0 = m.select(sm.aa1, sm.aa0);
        sm.aa1 = m.select(abs_alpha, sm.aa1);
        // max |q| at the extremum of the step's cubic Hermite interpolant: q' is the state's
        // own rate, and q turns sharply in the pitch transients, where three samples miss.
        let q = x[6];
        let (ok, yq) = hermite_extremum(t - sm.t1, sm.q1, sm.dq1, q, dq_end);
        let up = m.and(ok).and(yq.abs().gt(p.max_abs_q));
        p.max_abs_q = up.select(yq.abs(), p.max_abs_q);
        sm.q1 = m.select(q, sm.q1);
        sm.dq1 = m.select(e.d[6], sm.dq1);
        sm.al0 = m.select(sm.al1, sm.al0);
        sm.al1 = m.select(alpha, sm.al1);
        sm.t0 = m.select(sm.t1, sm.t0);
        sm.qa0 = m.select(sm.qa1, sm.qa0);
        sm.qb0 = m.select(sm.qb1, sm.qb0);
        sm.t1 = m.select(t, sm.t1);
        sm.qa1 = m.select(qa, sm.qa1);
        sm.qb1 = m.select(e.qbar, sm.qb1);
        sm.h1 = m.select(h, sm.h1);
    }
    p.alpha_at_max_qbar = m
        .and(e.qbar.gt(p.max_qbar))
        .select(alpha, p.alpha_at_max_qbar);
    p.max_qbar = m.select(p.max_qbar.max(e.qbar), p.max_qbar);
    let up = m.and(qa.gt(p.max_qbar_alpha));
    p.t_max_qbar_alpha = up.select(t, p.t_max_qbar_alpha);
    p.h_max_qbar_alpha = up.select(x[0] - radius, p.h_max_qbar_alpha);
    p.max_qbar_alpha = m.select(p.max_qbar_alpha.max(qa), p.max_qbar_alpha);
    p.max_abs_alpha = m.select(p.max_abs_alpha.max(alpha.abs()), p.max_abs_alpha);
    p.max_abs_beta = m.select(p.max_abs_beta.max(e.beta.abs()), p.max_abs_beta);
    p.max_abs_beta_cmd = m.select(p.max_abs_beta_cmd.max(e.beta_cmd.abs()), p.max_abs_beta_cmd);
    p.max_abs_q = m.select(p.max_abs_q.max(x[6].abs()), p.max_abs_q);
    // The specific force (acceleration less gravity) along the body axis, from the rates of
    // eq. 2.1: along the velocity V' + g sin(gamma), across it V gamma' + (g - V^2 / r)
    // cos(gamma), the body axis at theta - gamma from the velocity. At its sample maximum
    // (it peaks at a stage's burnout, a step end, not between samples).
    let g = gravity_at(radius, g0, x[0]);
    let (sg, cg) = K::sin_cos(x[3]);
    let (sa, ca) = K::sin_cos(x[5] - x[3]);
    let along = e.d[2] + g * sg;
    let across = x[2] * e.d[3] + (g - x[2] * x[2] / x[0]) * cg;
    let axial = (along * ca + across * sa) / g0;
    let up = m.and(axial.gt(p.max_axial_accel_g));
    p.t_max_axial_accel = up.select(t, p.t_max_axial_accel);
    p.max_axial_accel_g = up.select(axial, p.max_axial_accel_g);
}

/// Whether the gimbal command crosses the limit inside the step (its ends on either side, the
/// crossing, linear in the command between them, more than KINK_TOL from both ends), and the
/// step to the crossing.
#[inline(always)]
pub(crate) fn kink_inside<R: Real>(limit: f64, b0: R, b1: R, h: R) -> (R::Mask, R) {
    let (s0, s1) = (b0.abs() - limit, b1.abs() - limit);
    let zero = R::splat(0.0);
    let (p0, p1) = (s0.ge(zero), s1.ge(zero));
    let across = p0.and(p1.not()).or(p1.and(p0.not()));
    let to = h * s0 / (s0 - s1);
    let tol = R::splat(step::KINK_TOL);
    (across.and(to.gt(tol)).and((h - to).gt(tol)), to)
}

/// Time within a step spent with the commanded gimbal beyond the limit, from the command at
/// the step's two ends (linear in between): the whole step, none of it, or the part on the
/// far side of the crossing.
#[inline(always)]
pub(crate) fn time_beyond<R: Real>(limit: R, b0: R, b1: R, h: R) -> R {
    let (s0, s1) = (b0.abs() - limit, b1.abs() - limit);
    let zero = R::splat(0.0);
    let (p0, p1) = (s0.ge(zero), s1.ge(zero));
    let into = h * s1 / (s1 - s0);
    let out = h * s0 / (s0 - s1);
    p0.select(p1.select(h, out), p1.select(into, zero))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A parabola's own samples give its vertex exactly; a sample that is not the largest of
    /// its neighbours, uneven spacings, a straight line and the not-yet-taken samples give
    /// none.
    #[test]
    fn the_peak_between_samples_is_the_parabolas_vertex() {
        let p = |t: f64| 5.0 - 2.0 * (t - 1.3) * (t - 1.3);
        let (ok, y, t) = parabola_peak(1.0, p(1.0), 1.2, p(1.2), 1.5, p(1.5));
        assert!(ok);
        assert!(
            (t - 1.3).abs() < 1e-12 && (y - 5.0).abs() < 1e-12,
            "{t} {y}"
        );
        assert!(
            !parabola_peak(1.0, p(1.0), 1.1, p(1.1), 1.2, p(1.2)).0,
            "still rising"
        );
        assert!(
            !parabola_peak(1.0, p(1.0), 1.28, p(1.28), 1.35, p(1.35)).0,
            "uneven"
        );
        assert!(!parabola_peak(0.0, 1.0, 1.0, 1.0, 2.0, 1.0).0, "flat");
        assert!(
            !parabola_peak(0.0, NO_SAMPLE, 0.0, NO_SAMPLE, 0.2, 3.0).0,
            "no samples yet"
        );
        assert!(
            !parabola_peak(0.0, NO_SAMPLE, 0.2, 3.0, 0.4, 2.0).0,
            "one sample yet"
        );
    }

    /// The Hermite interpolant of a cubic is the cubic: its extremum inside the step is found
    /// exactly, a maximum or a minimum, from either root of the derivative and where the
    /// cubic term vanishes (a parabola); a rate that keeps its sign, or no step, gives none.
    /// On a sine it is fourth order: halving the step divides the error by about 16.
    #[test]
    fn the_extremum_inside_a_step_is_the_hermite_interpolants() {
        let hermite = |f: &dyn Fn(f64) -> f64, df: &dyn Fn(f64) -> f64, t0: f64, t1: f64| {
            hermite_extremum(t1 - t0, f(t0), df(t0), f(t1), df(t1))
        };
        // c(t) = (t - 1)^2 (t + 2) - 3: a minimum at t = 1 (-3), a maximum at t = -1 (1).
        let c = |t: f64| (t - 1.0) * (t - 1.0) * (t + 2.0) - 3.0;
        let dc = |t: f64| 3.0 * (t - 1.0) * (t + 1.0);
        for (t0, t1, want) in [(0.2, 1.7, -3.0), (-1.6, -0.3, 1.0), (0.9, 1.05, -3.0)] {
            let (ok, y) = hermite(&c, &dc, t0, t1);
            assert!(ok && (y - want).abs() < 1e-12, "[{t0}, {t1}]: {ok} {y}");
        }
        let p = |t: f64| 5.0 - 2.0 * (t - 1.3) * (t - 1.3);
        let dp = |t: f64| -4.0 * (t - 1.3);
        let (ok, y) = hermite(&p, &dp, 1.0, 1.5);
        assert!(ok && (y - 5.0).abs() < 1e-12, "parabola: {y}");
        assert!(!hermite(&p, &dp, 1.0, 1.2).0, "still rising");
        assert!(!hermite(&c, &dc, -0.5, 0.5).0, "falling throughout");
        assert!(!hermite(&p, &dp, 1.2, 1.2).0, "no step");
        let err = |h: f64| {
            let peak = std::f64::consts::FRAC_PI_2;
            let (ok, y) = hermite(&f64::sin, &f64::cos, peak - 0.3 * h, peak + 0.7 * h);
            assert!(ok);
            (y - 1.0).abs()
        };
        let ratio = err(0.4) / err(0.2);
        assert!((12.0..20.0).contains(&ratio), "order: {ratio}");
    }

    /// The gimbal command crossing its limit inside a step is a kink to end the step at; one
    /// within KINK_TOL of an end, or none, is not.
    #[test]
    fn a_crossing_of_the_gimbal_limit_inside_a_step_is_found() {
        let lim = 0.1;
        let (k, h) = kink_inside(lim, 0.08, 0.12, 0.2);
        assert!(k && (h - 0.1).abs() < 1e-12, "{h}");
        let (k, h) = kink_inside(lim, -0.12, -0.09, 0.2);
        assert!(
            k && (h - 0.2 * 2.0 / 3.0).abs() < 1e-12,
            "leaving the limit: {h}"
        );
        assert!(!kink_inside(lim, 0.05, 0.08, 0.2).0, "below throughout");
        assert!(!kink_inside(lim, 0.11, 0.12, 0.2).0, "beyond throughout");
        assert!(!kink_inside(lim, 0.0999999, 0.12, 0.2).0, "at the start");
        assert!(!kink_inside(f64::INFINITY, 0.0, 1.0, 0.2).0, "no limit");
    }
}
