//! One run's flight as a step machine (the closed loop of sim/mod.rs, paper ch. 7), and the
//! step rules written once over the numbers of crate::num.
//!
//! `plan` says which RK4 step to attempt next in every lane (its length under step control,
//! whether it meets an event or the run's step budget) and `complete` accepts or rejects it,
//! advances the run and keeps its maxima: one run (R = f64) or W runs in lockstep (R = L<W>,
//! each lane with its own step), the same rules. What only some runs meet now and then (the
//! alpha switch, staging, the end at a = a_f by secant, failures) is the `Flight` of that run,
//! one run at a time: the scalar path (`sim::fly`) flies every step through it, the lane
//! engine (`sim::engine`) hands a lane to it for those steps only. Both fly the same logic;
//! they differ only in how many runs share an evaluation and in its transcendental kernels.

use super::closed_loop::Eval;
use super::run::{event_times, HistoryRow, RunParams, RunResult, SimSettings, Status};
use super::step::{
    self, error_norm, step_factor, StepControl, StepMode, EVENT_TOL, MIN_STEP_REL, SWITCH_TOL,
};
use crate::model::definition::Planet;
use crate::model::{orbit, OrbitElements, Stage, Vehicle, VehicleDef, MAX_STAGES};
use crate::num::{lane_struct, Lanes, Mask, Real};

/// Where a run ends: the target semi-major axis a_f \[m\], about the planet it flies over
/// (below whose radius it has crashed), with the mass below which the last stage has burnt
/// all its propellant.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Goal {
    pub a_f: f64,
    pub planet: Planet,
    /// The last stage's burnout mass \[kg\]; -inf where the file gives none.
    pub m_empty: f64,
    /// The vehicle's own time limit \[s\]: `BURN_TIME_LIMIT` times its burn from the hand-over
    /// to the last stage's burnout (0 where the last stage gives no burnout mass).
    pub t_burn_limit: f64,
}

/// A run is given this many times its vehicle's whole burn before it is cut (status
/// time_limit), where that is longer than the settings' t_max: a run cannot burn longer than
/// its propellant at its thrust (the dispersed thrust is within a few percent), so only a run
/// that never ends meets it.
pub(crate) const BURN_TIME_LIMIT: f64 = 1.25;

impl Goal {
    /// The target orbit of the vehicle `def`.
    pub fn of(def: &VehicleDef) -> Goal {
        Goal {
            a_f: def.target_orbit().a,
            planet: def.planet,
            m_empty: def.empty_mass(),
            t_burn_limit: def.burn_time().map_or(0.0, |t| BURN_TIME_LIMIT * t),
        }
    }

    /// The time limit of a run under `s`: the larger of the settings' t_max and the vehicle's
    /// own (`t_burn_limit`).
    pub fn time_limit(&self, s: &SimSettings) -> f64 {
        s.t_max.max(self.t_burn_limit)
    }
}

/// How a flight evaluates the law and the vehicle for its events (its run alone).
pub(crate) trait Evaluator {
    /// The law and the equations of motion at `x`, with what the bookkeeping reads.
    fn eval(&mut self, stage: Stage, x: &[f64; 7], switch: bool) -> Eval<f64>;
    /// One RK4 step from `x` with known derivative `k1`: the new state and k4.
    fn rk4(
        &mut self,
        stage: Stage,
        x: &[f64; 7],
        k1: &[f64; 7],
        switch: bool,
        h: f64,
    ) -> ([f64; 7], [f64; 7]);
}

lane_struct! {
    /// What an ordinary step (no event, no end) changes in a run: the state, the time, the
    /// error control's proposal, the counters and the maxima. The lane engine keeps it in
    /// registers between events.
    pub(crate) struct Ordinary<R> {
        pub x: [R; 7],
        pub t: R,
        /// The step the error control proposes next \[s\].
        pub h_ctrl: R,
        /// Accepted and rejected steps (integers, exact in f64).
        pub steps: R,
        pub rejected: R,
        /// Right-hand-side evaluations (the law and the equations of motion at one state),
        /// every one the run asked for: four per step attempt, one at lift-off, one after each
        /// event, four per secant iteration at the end.
        pub rhs: R,
        /// Largest error norm of an accepted step.
        pub max_err: R,
        /// Time with the command beyond the gimbal limit \[s\].
        pub sat: R,
        pub max_qbar: R,
        pub alpha_at_max_qbar: R,
        pub max_qbar_alpha: R,
        pub t_max_qbar_alpha: R,
        pub h_max_qbar_alpha: R,
        pub max_abs_alpha: R,
        pub max_abs_beta: R,
        pub max_abs_beta_cmd: R,
        pub max_abs_q: R,
        /// The last two samples of qbar |alpha| and qbar with their times, and the altitude at
        /// the last (StepControl::dense_peaks; NO_SAMPLE at time 0 before there are two).
        pub pk_t0: R,
        pub pk_t1: R,
        pub pk_qa0: R,
        pub pk_qa1: R,
        pub pk_h1: R,
        pub pk_qb0: R,
        pub pk_qb1: R,
        /// alpha at the last two samples (for alpha at max qbar at the parabola's vertex).
        pub pk_al0: R,
        pub pk_al1: R,
        /// |alpha| at the last two samples (max |alpha| at its parabola's vertex; NO_SAMPLE
        /// before there are two).
        pub pk_aa0: R,
        pub pk_aa1: R,
        /// q and its rate q' at the last sample, the rate under the law of the step ahead (max
        /// |q| at the extremum of the step's cubic Hermite interpolant).
        pub pk_q1: R,
        pub pk_dq1: R,
    }
}

lane_struct! {
    /// A run's events as its steps see them.
    pub(crate) struct Events<R> {
        /// When the alpha switch takes over the commanded pitch \[s\]; +inf where none is
        /// ahead (no constraint, or staged).
        pub t_switch: R,
        /// The next staging \[s\]; +inf in the last stage.
        pub t_stage: R,
        /// 1 in the last stage (where the run ends at a = a_f), 0 before.
        pub last: R,
        /// The radius where the run's 1-cosine gust begins \[m\]; +inf where it has none.
        pub gust_r: R,
    }
}

/// What a step attempt produced: the new state, the evaluation there under the step's law,
/// whether the new state is finite, the step's error norm (step::error_norm; NaN where not
/// finite) with the step factor it implies (step::step_factor), and the semi-major axis
/// before and after.
#[derive(Clone, Copy)]
pub(crate) struct Attempt<R: Lanes> {
    pub xn: [R; 7],
    pub k5: Eval<R>,
    pub finite: R::Mask,
    pub err: R,
    pub factor: R,
    pub a_now: R,
    pub a_next: R,
}

impl<R: Lanes> Attempt<R> {
    /// The attempt's figures from its new state `xn`, its last stage `k4` and the evaluation
    /// `k5` at `xn`.
    #[inline(always)]
    pub fn new(
        ctl: &StepControl,
        mu: f64,
        x: &[R; 7],
        xn: [R; 7],
        k4: &[R; 7],
        k5: Eval<R>,
        h: R,
    ) -> Self {
        let mut finite = <R::Mask as Mask>::splat(true);
        for v in &xn {
            finite = finite.and(v.is_finite());
        }
        let err = finite.select(error_norm(ctl, x, &xn, k4, &k5.d, h), R::splat(f64::NAN));
        Attempt {
            xn,
            k5,
            finite,
            err,
            factor: step_factor(err),
            a_now: orbit::semi_major_axis(mu, x[0], x[2]),
            a_next: orbit::semi_major_axis(mu, xn[0], xn[2]),
        }
    }

    /// Lane `j` as one run's attempt.
    #[inline]
    pub fn lane(&self, j: usize) -> Attempt<f64> {
        Attempt {
            xn: self.xn.map(|v| v.lane(j)),
            k5: self.k5.lane(j),
            finite: R::mask_lane(self.finite, j),
            err: self.err.lane(j),
            factor: self.factor.lane(j),
            a_now: self.a_now.lane(j),
            a_next: self.a_next.lane(j),
        }
    }
}

/// The step an ordinary plan attempts in every lane, the law it flies, and what stops it
/// from being ordinary: the step budget spent, or the alpha switch or staging within reach.
pub(crate) struct Plan<R: Real> {
    pub h: R,
    /// The step was cut short to end on a schedule node (StepControl::land_on_nodes).
    pub cut: R::Mask,
    pub sw: R::Mask,
    pub budget: R::Mask,
    pub to_switch: R::Mask,
    pub to_staging: R::Mask,
}

impl<R: Real> Plan<R> {
    /// Lanes whose step is not ordinary: their flight plans it.
    #[inline(always)]
    pub fn special(&self) -> R::Mask {
        self.budget.or(self.to_switch).or(self.to_staging)
    }
}

/// A step of length `h` from `t` reaches the event at `t_event` (and so lands on it).
#[inline(always)]
fn reaches<R: Real>(t: R, h: R, t_event: R) -> R::Mask {
    (t + h).ge(t_event - EVENT_TOL)
}

/// The next step in every lane: at most dt; under step control also at most the error
/// control's proposal and stiffness_factor / rho (the pitch-mode bound at the run's state),
/// at least min_step (step.rs), short before a staging (before_staging) and through
/// a gust, and ending on the next schedule node where it would cross one (`land_on_nodes`, and
/// wherever the pitch loop damps slower than step::NODE_DAMPING).
/// `k1` is the evaluation at the run's state.
#[inline(always)]
pub(crate) fn plan<R: Lanes>(
    o: &Ordinary<R>,
    k1: &Eval<R>,
    ev: &Events<R>,
    s: &SimSettings,
    goal: &Goal,
) -> Plan<R> {
    let ctl = &s.step;
    let mut h = R::splat(s.dt);
    let mut cut = <R::Mask as Mask>::splat(false);
    if ctl.mode == StepMode::Adaptive {
        h = through_gust(
            o.x[0],
            k1.d[0],
            ev.gust_r,
            s.wind.gust_thickness_km * 1e3,
            before_staging(
                o.t,
                ev.t_stage,
                k1.sigma,
                before_the_end(goal, ev.last, &o.x, &k1.d, h),
            ),
        )
        .min(o.h_ctrl)
        .min(R::splat(ctl.stiffness_factor) / k1.rho)
        .max(R::splat(ctl.min_step));
        // On the next node where land_on_nodes asks and where the pitch loop damps slowly
        // (step::NODE_DAMPING).
        let land = if ctl.land_on_nodes {
            <R::Mask as Mask>::splat(true)
        } else {
            k1.sigma.lt(R::splat(step::NODE_DAMPING))
        };
        let (near, to_node) = to_the_node(k1.to_node, h);
        cut = land.and(near);
        h = land.select(to_node, h);
    }
    let t = o.t;
    Plan {
        h,
        cut,
        sw: t.ge(ev.t_switch - SWITCH_TOL),
        budget: (o.steps + o.rejected).ge(R::splat(f64::from(ctl.max_steps))),
        to_switch: t
            .lt(ev.t_switch - EVENT_TOL)
            .and(reaches(t, h, ev.t_switch)),
        to_staging: reaches(t, h, ev.t_stage),
    }
}

/// Steps that land on the next schedule node `tn` \[s\] ahead, for a step `h`: within
/// NODE_SPLIT steps of it, ceil(tn / h) equal steps (no sliver of a step is left before the
/// node); whether the step was shortened for the node, and the step.
#[inline(always)]
pub(crate) fn to_the_node<R: Real>(tn: R, h: R) -> (R::Mask, R) {
    let near = tn.lt(h * step::NODE_SPLIT);
    let n = (tn / h * (1.0 - step::SPLIT_ROUND)).floor() + 1.0;
    (near, near.select(tn / n, h))
}

/// A step `h` that starts within APPROACH_TIME of the staging at `t_stage` (from `t`) is held to
/// APPROACH_STEP (step.rs, "Kinks"): alpha at staging is read at the end of those steps. One
/// that starts within APPROACH_DAMPING / `sigma` of it (the pitch loop's least decay rate;
/// at most APPROACH_TIME_MAX, and that where the loop does not damp) is held to
/// APPROACH_FAR_STEP: a slow loop carries its errors to staging from further back.
#[inline(always)]
pub(crate) fn before_staging<R: Real>(t: R, t_stage: R, sigma: R, h: R) -> R {
    let to_go = t_stage - t;
    let undamped = sigma.le(R::splat(step::APPROACH_DAMPING / step::APPROACH_TIME_MAX));
    let window = undamped.select(
        R::splat(step::APPROACH_TIME_MAX),
        R::splat(step::APPROACH_DAMPING) / sigma,
    );
    let h = to_go
        .lt(window)
        .select(h.min(R::splat(step::APPROACH_FAR_STEP)), h);
    let near = to_go.lt(R::splat(step::APPROACH_TIME));
    near.select(h.min(R::splat(step::APPROACH_STEP)), h)
}

/// A step `h` that starts in the last stage (`last` 1) within END_TIME of the end at a = a_f, as
/// the orbit energy still to gain at its present rate puts it, is held to END_STEP (step.rs,
/// "The final stretch"). `x` the state, `d` its derivative. The rate grows towards the end
/// (the speed and the thrust acceleration both grow), so the estimate is never short of the
/// time left: the stretch begins no later than END_TIME before the end.
#[inline(always)]
pub(crate) fn before_the_end<R: Real>(goal: &Goal, last: R, x: &[R; 7], d: &[R; 7], h: R) -> R {
    let mu = goal.planet.mu;
    // Specific orbit energy V^2/2 - mu/r and its rate V V' + mu/r^2 r'.
    let energy = x[2] * x[2] * 0.5 - R::splat(mu) / x[0];
    let rate = x[2] * d[2] + R::splat(mu) / (x[0] * x[0]) * d[0];
    let to_gain = R::splat(-mu / (2.0 * goal.a_f)) - energy;
    let near = last
        .gt(R::splat(0.5))
        .and(to_gain.lt(rate * step::END_TIME));
    near.select(h.min(R::splat(step::END_STEP)), h)
}

/// A step that would reach the 1-cosine gust (model::wind), from radius `r` at the climb rate
/// `climb` \[m/s\], or that starts inside it (onset radius `gust_r`, thickness `thick` \[m\]) is
/// held to thick / (GUST_STEPS climb): its edges and its peak are crossed in steps short
/// enough to resolve them (the gust is short against the steps the error estimate allows
/// around it, and it shapes the peaks of qbar |alpha|).
#[inline(always)]
pub(crate) fn through_gust<R: Real>(r: R, climb: R, gust_r: R, thick: f64, h: R) -> R {
    let up = climb.max(R::splat(0.0));
    let near = (r + h * up).ge(gust_r).and(r.le(gust_r + thick));
    near.select(h.min(R::splat(thick / step::GUST_STEPS) / up), h)
}

/// The run reaches its orbit within the step: a crosses a_f in the last stage (a grows
/// monotonically under thrust).
#[inline(always)]
fn reaches_orbit<R: Real>(ev: &Events<R>, a_next: R, a_f: f64) -> R::Mask {
    ev.last
        .gt(R::splat(0.5))
        .and(a_next.is_finite())
        .and(a_next.gt(R::splat(0.0)))
        .and(a_next.ge(R::splat(a_f)))
}

/// Complete the attempted step `at` of length `h` in every lane: a step the error estimate
/// rejects is retried shorter (h x factor; at the smallest step it is the flight's); in the
/// lanes `ordinary` (no event), an accepted step that does not end the run is taken. A step
/// `cut` short at a node keeps the larger of the proposals (it says little about the next).
/// Returns (taken, retried); the other lanes' steps are their flights' to complete.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn complete<R: Lanes>(
    o: &mut Ordinary<R>,
    k1: &mut Eval<R>,
    ordinary: R::Mask,
    at: &Attempt<R>,
    h: R,
    cut: R::Mask,
    ev: &Events<R>,
    s: &SimSettings,
    goal: &Goal,
) -> (R::Mask, R::Mask) {
    let ctl = &s.step;
    let adaptive = ctl.mode == StepMode::Adaptive;
    let accepted = if adaptive {
        at.err.le(R::splat(1.0))
    } else {
        <R::Mask as Mask>::splat(true)
    };
    let ends = reaches_orbit(ev, at.a_next, goal.a_f)
        .or(at.xn[0].lt(R::splat(goal.planet.radius)))
        .or(at.xn[4].lt(R::splat(goal.m_empty)))
        .or(at.k5.outside.gt(R::splat(0.0)))
        .or((o.t + h).ge(R::splat(goal.time_limit(s))));
    // A step across the gimbal limit's kink is retried ending at the crossing.
    let (kink, h_kink) = if adaptive && ctl.gimbal_kinks {
        kink_inside(s.gimbal_limit, k1.beta_cmd, at.k5.beta_cmd, h)
    } else {
        (<R::Mask as Mask>::splat(false), h)
    };
    let accepted = accepted.and(kink.not());
    let take = ordinary.and(accepted).and(at.finite).and(ends.not());
    let retry = if adaptive {
        accepted
            .not()
            .and(h.gt(R::splat(ctl.min_step * (1.0 + MIN_STEP_REL))))
    } else {
        <R::Mask as Mask>::splat(false)
    };
    if adaptive {
        let proposal = h * at.factor;
        let proposal = take.and(cut).select(proposal.max(o.h_ctrl), proposal);
        let proposal = kink.select(proposal.min(h_kink), proposal);
        o.h_ctrl = take.or(retry).select(proposal, o.h_ctrl);
    }
    o.rejected = retry.select(o.rejected + 1.0, o.rejected);
    o.rhs = take.or(retry).select(o.rhs + ATTEMPT_RHS, o.rhs);
    count(o, take, at.err);
    advance(
        o,
        take,
        h,
        &at.xn,
        k1.beta_cmd,
        at.k5.beta_cmd,
        s.gimbal_limit,
    );
    *k1 = Eval::select(take, &at.k5, k1);
    record(o, take, k1, k1.d[6], goal.planet.radius, ctl.dense_peaks);
    (take, retry)
}

/// Right-hand-side evaluations of one step attempt: k2, k3, k4 and the derivative at the new
/// point (the error estimate's k5, the next k1).
pub(crate) const ATTEMPT_RHS: f64 = 4.0;

/// An accepted step in the lanes `m`: one more step, and its error norm in the largest.
#[inline(always)]
fn count<R: Real>(o: &mut Ordinary<R>, m: R::Mask, err: R) {
    o.max_err = m.and(err.is_finite()).select(o.max_err.max(err), o.max_err);
    o.steps = m.select(o.steps + 1.0, o.steps);
}

/// The run moves on by `h` to `xn` in the lanes `m`, the command going from `b0` to `b1`.
#[inline(always)]
fn advance<R: Real>(o: &mut Ordinary<R>, m: R::Mask, h: R, xn: &[R; 7], b0: R, b1: R, limit: f64) {
    o.sat = m.select(o.sat + time_beyond(limit, b0, b1, h), o.sat);
    o.t = m.select(o.t + h, o.t);
    for (x, v) in o.x.iter_mut().zip(xn) {
        *x = m.select(*v, *x);
    }
}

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

/// The maxima at the run's state and its evaluation `e` there, in the lanes `m`; with
/// `peaks` (StepControl::dense_peaks) a sample that was the largest of its neighbours gives
/// way to its parabola's vertex (and alpha at max qbar to alpha there, linear between the
/// samples beside it), and max |q| to the extremum of the step's cubic Hermite interpolant,
/// `dq_end` the rate q' at the step's end under the step's own law (`e.d[6]` but where the
/// step ends on a switch of the law).
#[inline(always)]
fn record<R: Lanes>(
    o: &mut Ordinary<R>,
    m: R::Mask,
    e: &Eval<R>,
    dq_end: R,
    radius: f64,
    peaks: bool,
) {
    let alpha = e.alpha;
    let qa = e.qbar * alpha.abs();
    if peaks {
        let h = o.x[0] - radius;
        let (ok, ys, ts) = parabola_peak(o.pk_t0, o.pk_qa0, o.pk_t1, o.pk_qa1, o.t, qa);
        let up = m.and(ok).and(ys.gt(o.max_qbar_alpha));
        o.max_qbar_alpha = up.select(ys, o.max_qbar_alpha);
        o.t_max_qbar_alpha = up.select(ts, o.t_max_qbar_alpha);
        let h_at = between(o.pk_t1, o.pk_h1, o.t, h, ts);
        o.h_max_qbar_alpha = up.select(h_at, o.h_max_qbar_alpha);
        let (ok, ys, ts) = parabola_peak(o.pk_t0, o.pk_qb0, o.pk_t1, o.pk_qb1, o.t, e.qbar);
        let up = m.and(ok).and(ys.gt(o.max_qbar));
        o.max_qbar = up.select(ys, o.max_qbar);
        // alpha at max qbar: linear in time between the samples on either side of the vertex.
        let al_at = ts.le(o.pk_t1).select(
            between(o.pk_t0, o.pk_al0, o.pk_t1, o.pk_al1, ts),
            between(o.pk_t1, o.pk_al1, o.t, alpha, ts),
        );
        o.alpha_at_max_qbar = up.select(al_at, o.alpha_at_max_qbar);
        // max |alpha| at its parabola's vertex (alpha's rate is not at hand in wind: the
        // aerodynamics see it against the air).
        let abs_alpha = alpha.abs();
        let (ok, ys, _) = parabola_peak(o.pk_t0, o.pk_aa0, o.pk_t1, o.pk_aa1, o.t, abs_alpha);
        let up = m.and(ok).and(ys.gt(o.max_abs_alpha));
        o.max_abs_alpha = up.select(ys, o.max_abs_alpha);
        o.pk_aa0 = m.select(o.pk_aa1, o.pk_aa0);
        o.pk_aa1 = m.select(abs_alpha, o.pk_aa1);
        // max |q| at the extremum of the step's cubic Hermite interpolant: q' is the state's
        // own rate, and q turns sharply in the pitch transients, where three samples miss.
        let q = o.x[6];
        let (ok, yq) = hermite_extremum(o.t - o.pk_t1, o.pk_q1, o.pk_dq1, q, dq_end);
        let up = m.and(ok).and(yq.abs().gt(o.max_abs_q));
        o.max_abs_q = up.select(yq.abs(), o.max_abs_q);
        o.pk_q1 = m.select(q, o.pk_q1);
        o.pk_dq1 = m.select(e.d[6], o.pk_dq1);
        o.pk_al0 = m.select(o.pk_al1, o.pk_al0);
        o.pk_al1 = m.select(alpha, o.pk_al1);
        o.pk_t0 = m.select(o.pk_t1, o.pk_t0);
        o.pk_qa0 = m.select(o.pk_qa1, o.pk_qa0);
        o.pk_qb0 = m.select(o.pk_qb1, o.pk_qb0);
        o.pk_t1 = m.select(o.t, o.pk_t1);
        o.pk_qa1 = m.select(qa, o.pk_qa1);
        o.pk_qb1 = m.select(e.qbar, o.pk_qb1);
        o.pk_h1 = m.select(h, o.pk_h1);
    }
    o.alpha_at_max_qbar = m
        .and(e.qbar.gt(o.max_qbar))
        .select(alpha, o.alpha_at_max_qbar);
    o.max_qbar = m.select(o.max_qbar.max(e.qbar), o.max_qbar);
    let up = m.and(qa.gt(o.max_qbar_alpha));
    o.t_max_qbar_alpha = up.select(o.t, o.t_max_qbar_alpha);
    o.h_max_qbar_alpha = up.select(o.x[0] - radius, o.h_max_qbar_alpha);
    o.max_qbar_alpha = m.select(o.max_qbar_alpha.max(qa), o.max_qbar_alpha);
    o.max_abs_alpha = m.select(o.max_abs_alpha.max(alpha.abs()), o.max_abs_alpha);
    o.max_abs_beta = m.select(o.max_abs_beta.max(e.beta.abs()), o.max_abs_beta);
    o.max_abs_beta_cmd = m.select(o.max_abs_beta_cmd.max(e.beta_cmd.abs()), o.max_abs_beta_cmd);
    o.max_abs_q = m.select(o.max_abs_q.max(o.x[6].abs()), o.max_abs_q);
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
pub(crate) fn time_beyond<R: Real>(limit: f64, b0: R, b1: R, h: R) -> R {
    let (s0, s1) = (b0.abs() - limit, b1.abs() - limit);
    let zero = R::splat(0.0);
    let (p0, p1) = (s0.ge(zero), s1.ge(zero));
    let into = h * s1 / (s1 - s0);
    let out = h * s0 / (s0 - s1);
    p0.select(p1.select(h, out), p1.select(into, zero))
}

/// Most secant iterations locating the end at a = a_f within the last step.
pub(crate) const SECANT_ITERATIONS: u32 = 30;
/// The secant stops when the step length moves less than this \[s\]...
pub(crate) const SECANT_STEP_TOL: f64 = 1e-6;
/// ... or a is within this of a_f \[m\].
pub(crate) const SECANT_AXIS_TOL: f64 = 1e-6;

/// Which event a step lands on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Event {
    None,
    Switch,
    Staging,
}

/// A run in flight.
pub(crate) struct Flight<'h> {
    goal: Goal,
    /// The first separation's time \[s\] (the `t_stage` output; +inf for one stage).
    t_stage: f64,
    /// The vehicle's separations (burnout and dropped mass \[kg\]), the first `n_sep` of them.
    separations: [[f64; 2]; MAX_STAGES - 1],
    n_sep: usize,
    /// Each stage's mass flow \[kg/s\] on this run's vehicle.
    mass_flows: [f64; MAX_STAGES],
    adaptive: bool,
    /// StepControl::dense_peaks.
    dense_peaks: bool,
    pub stage: Stage,
    /// State, time, counters and maxima after the last accepted step.
    pub o: Ordinary<f64>,
    /// The evaluation at `o.x` under the law now in force (the next step's k1).
    pub k1: Eval<f64>,
    pub ev: Events<f64>,
    status: Status,
    alpha_at_staging: f64,
    q_at_staging: f64,
    /// The attempt `plan` set up: its length, the event it lands on, the law (alpha switch).
    pub h: f64,
    event: Event,
    pub sw: bool,
    /// The attempt was cut short to end on a schedule node.
    pub cut: bool,
    history: Option<&'h mut Vec<HistoryRow>>,
}

impl<'h> Flight<'h> {
    /// A run at lift-off: its event times, the first evaluation, the first record.
    pub fn start(
        p: &RunParams,
        veh: &Vehicle,
        separations: &[[f64; 2]],
        s: &SimSettings,
        ev: &mut impl Evaluator,
        history: Option<&'h mut Vec<HistoryRow>>,
    ) -> Self {
        let (t_stage, t_switch) = event_times(veh, p.m0, separations, s.alpha_switch_fraction);
        let x = [p.r0, 0.0, p.v0, p.gamma0, p.m0, p.theta0, p.q0];
        let k1 = ev.eval(Stage::FIRST, &x, false);
        let n_sep = separations.len();
        let mut seps = [[0.0; 2]; MAX_STAGES - 1];
        seps[..n_sep].copy_from_slice(separations);
        let mut mass_flows = [0.0; MAX_STAGES];
        for (k, m) in mass_flows.iter_mut().enumerate().take(n_sep + 1) {
            *m = veh.mass_flow(Stage::at(k));
        }
        let mut f = Flight {
            goal: Goal::of(veh.def),
            t_stage,
            separations: seps,
            n_sep,
            mass_flows,
            adaptive: s.step.mode == StepMode::Adaptive,
            dense_peaks: s.step.dense_peaks,
            stage: Stage::FIRST,
            o: Ordinary {
                x,
                t: 0.0,
                h_ctrl: s.dt,
                steps: 0.0,
                rejected: 0.0,
                // The evaluation at lift-off.
                rhs: 1.0,
                max_err: 0.0,
                sat: 0.0,
                max_qbar: 0.0,
                alpha_at_max_qbar: f64::NAN,
                max_qbar_alpha: 0.0,
                t_max_qbar_alpha: f64::NAN,
                h_max_qbar_alpha: f64::NAN,
                max_abs_alpha: 0.0,
                max_abs_beta: 0.0,
                max_abs_beta_cmd: 0.0,
                max_abs_q: 0.0,
                pk_t0: 0.0,
                pk_t1: 0.0,
                pk_qa0: NO_SAMPLE,
                pk_qa1: NO_SAMPLE,
                pk_h1: 0.0,
                pk_qb0: NO_SAMPLE,
                pk_qb1: NO_SAMPLE,
                pk_al0: 0.0,
                pk_al1: 0.0,
                pk_aa0: NO_SAMPLE,
                pk_aa1: NO_SAMPLE,
                pk_q1: 0.0,
                pk_dq1: 0.0,
            },
            k1,
            ev: Events {
                t_switch: if p.alpha_constraint {
                    t_switch
                } else {
                    f64::INFINITY
                },
                t_stage,
                last: if n_sep == 0 { 1.0 } else { 0.0 },
                gust_r: s.wind.gust_onset_radius(&p.wind, veh.def.planet.radius),
            },
            status: Status::Ok,
            alpha_at_staging: f64::NAN,
            q_at_staging: f64::NAN,
            h: s.dt,
            event: Event::None,
            sw: false,
            cut: false,
            history,
        };
        f.record_k1(f.k1.d[6]);
        f
    }

    /// Take back the ordinary part flown elsewhere, with the attempt planned there (an
    /// ordinary one: step `h`, no event, law `sw`, cut short at a node or not).
    pub fn set_ordinary(&mut self, o: &Ordinary<f64>, k1: &Eval<f64>, h: f64, sw: bool, cut: bool) {
        self.o = *o;
        self.k1 = *k1;
        self.h = h;
        self.event = Event::None;
        self.sw = sw;
        self.cut = cut;
    }

    /// Bookkeeping at the current state from `self.k1`: maxima and history; `dq_end` the rate
    /// q' here under the law of the step that ended here (record).
    fn record_k1(&mut self, dq_end: f64) {
        record(
            &mut self.o,
            true,
            &self.k1,
            dq_end,
            self.goal.planet.radius,
            self.dense_peaks,
        );
        self.push_history();
    }

    /// The history row of the current state (where a history is kept).
    fn push_history(&mut self) {
        let Some(h) = self.history.as_deref_mut() else {
            return;
        };
        let (x, e) = (&self.o.x, &self.k1);
        let el = OrbitElements::from_state(&self.goal.planet, x[0], x[2], x[3]);
        h.push(HistoryRow {
            t: self.o.t,
            stage: self.stage.number(),
            x: *x,
            alpha: e.alpha,
            beta: e.beta,
            beta_cmd: e.beta_cmd,
            theta_cmd: e.theta_cmd,
            qbar: e.qbar,
            a: el.a,
            e: el.e,
        });
    }

    /// Set up the next attempt (`h`, `sw`, the event it lands on); false when the run has
    /// ended (its step budget spent).
    pub fn plan(&mut self, s: &SimSettings) -> bool {
        let p = plan(&self.o, &self.k1, &self.ev, s, &self.goal);
        if p.budget {
            self.status = Status::StepUnresolved;
            return false;
        }
        let t = self.o.t;
        let (mut h, mut event) = (p.h, Event::None);
        if p.to_switch {
            h = self.ev.t_switch - t;
            event = Event::Switch;
        }
        if reaches(t, h, self.ev.t_stage) {
            h = self.ev.t_stage - t;
            event = Event::Staging;
        }
        self.h = h;
        self.event = event;
        self.sw = p.sw;
        self.cut = p.cut && event == Event::None;
        true
    }

    /// Take the attempted step's outcome (`Attempt`). The error estimate on every step steers
    /// the adaptive mode and, in fixed mode, says (max_error_norm > 1) where the fixed step did
    /// not resolve the dynamics. Returns false when the run has ended.
    pub fn complete(&mut self, s: &SimSettings, at: Attempt<f64>, ev: &mut impl Evaluator) -> bool {
        let h = self.h;
        let ordinary = self.event == Event::None;
        let (take, retry) = complete(
            &mut self.o,
            &mut self.k1,
            ordinary,
            &at,
            h,
            self.cut,
            &self.ev,
            s,
            &self.goal,
        );
        if take {
            self.push_history();
        }
        if take || retry {
            return true;
        }
        self.o.rhs += ATTEMPT_RHS;
        // What is left: a rejection at the smallest step, an accepted step that lands on an
        // event, ends the run or is not finite.
        if self.adaptive {
            // NaN is not <= 1: rejected.
            if !(at.err <= 1.0) {
                self.status = if at.finite {
                    Status::StepUnresolved
                } else {
                    Status::NonFinite
                };
                return false;
            }
            let proposal = h * at.factor;
            // A step cut short by an event says little about the next one.
            self.o.h_ctrl = if ordinary && !self.cut {
                proposal
            } else {
                self.o.h_ctrl.max(proposal)
            };
        }
        if !at.finite {
            self.status = Status::NonFinite;
            return false;
        }
        count(&mut self.o, true, at.err);
        if reaches_orbit(&self.ev, at.a_next, self.goal.a_f) {
            self.end_at_orbit(s, &at, ev);
            return false;
        }
        let b0 = self.k1.beta_cmd;
        advance(
            &mut self.o,
            true,
            h,
            &at.xn,
            b0,
            at.k5.beta_cmd,
            s.gimbal_limit,
        );
        if self.o.x[0] < self.goal.planet.radius {
            self.status = Status::Crashed;
            return false;
        }
        if self.o.x[4] < self.goal.m_empty {
            self.status = Status::PropellantExhausted;
            return false;
        }
        self.k1 = match self.event {
            Event::None => at.k5,
            _ => {
                self.o.rhs += 1.0;
                ev.eval(
                    self.stage,
                    &self.o.x,
                    self.o.t >= self.ev.t_switch - SWITCH_TOL,
                )
            }
        };
        self.record_k1(at.k5.d[6]);
        if self.event == Event::Staging {
            self.stage_off(ev);
        }
        if self.k1.outside > 0.0 {
            self.status = Status::OutOfTable;
            return false;
        }
        if self.o.t >= self.goal.time_limit(s) {
            self.status = Status::TimeLimit;
            return false;
        }
        true
    }

    /// The end: a reaches a_f within the step just taken. Secant on the step length for
    /// a(h*) = a_f, then the state there.
    fn end_at_orbit(&mut self, s: &SimSettings, at: &Attempt<f64>, ev: &mut impl Evaluator) {
        let (a_f, h, x, stage) = (self.goal.a_f, self.h, self.o.x, self.stage);
        let (mut h0, mut f0) = (0.0, at.a_now - a_f);
        let (mut h1, mut f1) = (h, at.a_next - a_f);
        let mut xe = at.xn;
        for _ in 0..SECANT_ITERATIONS {
            let hm = if (f1 - f0).abs() > 0.0 {
                h1 - f1 * (h1 - h0) / (f1 - f0)
            } else {
                0.5 * (h0 + h1)
            };
            let hm = hm.clamp(0.0, h);
            xe = ev.rk4(stage, &x, &self.k1.d, false, hm).0;
            self.o.rhs += 3.0;
            let fm = orbit::semi_major_axis(self.goal.planet.mu, xe[0], xe[2]) - a_f;
            h0 = h1;
            f0 = f1;
            h1 = hm;
            f1 = fm;
            if (h1 - h0).abs() < SECANT_STEP_TOL || fm.abs() < SECANT_AXIS_TOL {
                break;
            }
        }
        let e = ev.eval(stage, &xe, false);
        self.o.rhs += 1.0;
        let b0 = self.k1.beta_cmd;
        advance(&mut self.o, true, h1, &xe, b0, e.beta_cmd, s.gimbal_limit);
        self.k1 = e;
        self.record_k1(self.k1.d[6]);
    }

    /// Staging (paper 2.1): the dropped mass leaves, the next stage burns under the law without
    /// the alpha switch; alpha and q are recorded at the first separation (where the alpha
    /// constraint holds, paper 7.4). The next separation, if any, is at the next stage's
    /// burnout mass, reached at a known time (its mass flow is constant).
    fn stage_off(&mut self, ev: &mut impl Evaluator) {
        let k = self.stage.index();
        if k == 0 {
            self.alpha_at_staging = self.k1.alpha;
            self.q_at_staging = self.o.x[6];
        }
        self.o.x[4] -= self.separations[k][1];
        self.stage = self.stage.next();
        let next = self.stage.index();
        self.ev = if next < self.n_sep {
            Events {
                t_switch: f64::INFINITY,
                t_stage: self.o.t
                    + (self.o.x[4] - self.separations[next][0]) / self.mass_flows[next],
                last: 0.0,
                gust_r: self.ev.gust_r,
            }
        } else {
            Events {
                t_switch: f64::INFINITY,
                t_stage: f64::INFINITY,
                last: 1.0,
                gust_r: self.ev.gust_r,
            }
        };
        self.k1 = ev.eval(self.stage, &self.o.x, false);
        self.o.rhs += 1.0;
        self.record_k1(self.k1.d[6]);
    }

    /// The run's result once `plan` or `complete` said it ended.
    pub fn finish(self, s: &SimSettings) -> RunResult {
        let o = &self.o;
        let mut status = self.status;
        if status == Status::Ok && o.x[4] < self.goal.m_empty {
            status = Status::PropellantExhausted;
        }
        if status == Status::Ok && o.sat > s.saturation_allowance {
            status = Status::GimbalSaturated;
        }
        // A fixed step that broke the error bound anywhere is not "ok" either.
        if status == Status::Ok && !self.adaptive && o.max_err > 1.0 {
            status = Status::StepUnresolved;
        }
        let mut res = RunResult {
            status,
            max_qbar: o.max_qbar,
            max_qbar_alpha: o.max_qbar_alpha,
            t_max_qbar_alpha: o.t_max_qbar_alpha,
            h_max_qbar_alpha: o.h_max_qbar_alpha,
            alpha_at_max_qbar: o.alpha_at_max_qbar,
            max_abs_alpha: o.max_abs_alpha,
            max_abs_beta: o.max_abs_beta,
            max_abs_beta_cmd: o.max_abs_beta_cmd,
            max_abs_q: o.max_abs_q,
            alpha_at_staging: self.alpha_at_staging,
            q_at_staging: self.q_at_staging,
            saturated_time: o.sat,
            steps: o.steps as u32,
            rejected_steps: o.rejected as u32,
            rhs_evaluations: o.rhs as u64,
            max_error_norm: o.max_err,
            ..RunResult::unfinished(self.t_stage)
        };
        res.finish(&self.goal.planet, o.t, &o.x);
        res
    }
}

/// The attempt `plan` set up, flown by the flight's own evaluator (the scalar path's loop).
pub(crate) fn attempt(
    f: &Flight,
    ev: &mut impl Evaluator,
    ctl: &step::StepControl,
) -> Attempt<f64> {
    let (xn, k4) = ev.rk4(f.stage, &f.o.x, &f.k1.d, f.sw, f.h);
    let k5 = ev.eval(f.stage, &xn, f.sw);
    Attempt::new(ctl, f.goal.planet.mu, &f.o.x, xn, &k4, k5, f.h)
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

    /// A node within NODE_SPLIT steps is reached in equal steps (one where it is within a
    /// step, two where it is 1.2 steps away); a whole number of steps is kept; a node farther
    /// away, or none (+inf), leaves the step alone.
    #[test]
    fn steps_land_on_the_next_node_in_equal_parts() {
        assert_eq!(to_the_node(0.3, 1.0), (true, 0.3));
        assert_eq!(to_the_node(1.2, 1.0), (true, 0.6));
        assert_eq!(to_the_node(3.0, 1.0), (true, 1.0));
        let (near, h) = to_the_node(3.0 * (1.0 + 1e-12), 1.0);
        assert!(near && (h - 1.0).abs() < 1e-11, "{h}");
        assert_eq!(to_the_node(3.5, 1.0), (true, 0.875));
        assert_eq!(to_the_node(4.5, 1.0), (false, 1.0));
        assert_eq!(to_the_node(f64::INFINITY, 1.0), (false, 1.0));
    }

    /// Steps into and through the gust are held to thickness / (GUST_STEPS climb rate); steps
    /// that stay below it, start above it, or fly where there is no gust are not.
    #[test]
    fn the_gust_is_crossed_in_short_steps() {
        let (gust_r, thick, climb) = (10_000.0, 1_000.0, 400.0);
        let cap = thick / step::GUST_STEPS / climb;
        let none = f64::INFINITY;
        // (radius, climb rate, onset, step asked, step taken, what)
        for (r, up, onset, h, want, what) in [
            (5_000.0, climb, gust_r, 1.0, 1.0, "far below"),
            (9_800.0, climb, gust_r, 1.0, cap, "reaching it"),
            (10_500.0, climb, gust_r, 1.0, cap, "inside"),
            (10_500.0, climb, gust_r, 0.01, 0.01, "already short"),
            (11_100.0, climb, gust_r, 1.0, 1.0, "above"),
            (10_500.0, climb, none, 1.0, 1.0, "no gust"),
            (10_500.0, -5.0, gust_r, 1.0, 1.0, "not climbing"),
        ] {
            assert_eq!(through_gust(r, up, onset, thick, h), want, "{what}");
        }
    }

    /// Steps in the last stage's final stretch (the energy still to gain within END_TIME at its
    /// present rate) are held to END_STEP; earlier, or in an earlier stage, they are not.
    #[test]
    fn the_final_stretch_is_flown_in_short_steps() {
        let (radius, g0) = (6.378e6, 9.81);
        let planet = crate::model::planet::Planet {
            radius,
            g0,
            mu: g0 * radius * radius,
        };
        let mu = planet.mu;
        let r = radius + 150e3;
        let goal = Goal {
            a_f: r,
            planet,
            m_empty: 0.0,
            t_burn_limit: 0.0,
        };
        // Level flight at r, accelerating at 30 m/s^2: the energy to gain is V_c dv for a
        // speed dv short of circular V_c, gained at V 30 per second.
        let v_c = (mu / r).sqrt();
        let d = [0.0, 0.0, 30.0, 0.0, -500.0, 0.0, 0.0];
        // (speed short of circular, last stage, the time left within END_TIME, what)
        for (dv, last, want_short, what) in [
            (3000.0, 1.0, false, "far from the end"),
            (1500.0, 1.0, true, "within the stretch"),
            (10.0, 1.0, true, "about to end"),
            (1500.0, 0.0, false, "an earlier stage"),
        ] {
            let v = v_c - dv;
            let t_left = (v_c * v_c - v * v) / 2.0 / (v * 30.0);
            if last == 1.0 {
                assert_eq!(
                    t_left < step::END_TIME,
                    want_short,
                    "{what}: {t_left} s left"
                );
            }
            let x = [r, 0.0, v, 0.0, 1e5, 0.0, 0.0];
            let h = before_the_end(&goal, last, &x, &d, 2.0);
            let want = if want_short { step::END_STEP } else { 2.0 };
            assert_eq!(h, want, "{what}: {t_left} s left");
        }
    }

    /// Before a staging: within APPROACH_TIME the short steps; a slowly damped loop's window
    /// reaches APPROACH_DAMPING / sigma back (at most APPROACH_TIME_MAX, that where the loop
    /// does not damp) in steps of APPROACH_FAR_STEP; a well damped loop's is APPROACH_TIME.
    #[test]
    fn a_slow_pitch_loop_approaches_staging_in_short_steps_from_further_back() {
        use step::{APPROACH_DAMPING, APPROACH_FAR_STEP, APPROACH_STEP, APPROACH_TIME_MAX};
        let t_stage = 150.0;
        // (sigma, time to staging, the step wanted, what)
        for (sigma, to_go, want, what) in [
            (1.6, 3.0, APPROACH_STEP, "a damped loop within 5 s"),
            (1.6, 8.0, 2.0, "a damped loop beyond 5 s"),
            (0.054, 3.0, APPROACH_STEP, "a slow loop within 5 s"),
            (
                0.054,
                40.0,
                APPROACH_FAR_STEP,
                "a slow loop within its window",
            ),
            (
                0.054,
                APPROACH_DAMPING / 0.054 + 1.0,
                2.0,
                "a slow loop beyond its window",
            ),
            (
                0.0,
                APPROACH_TIME_MAX - 1.0,
                APPROACH_FAR_STEP,
                "no damping, within the most",
            ),
            (
                -0.3,
                APPROACH_TIME_MAX + 1.0,
                2.0,
                "growing, beyond the most",
            ),
        ] {
            let h = before_staging(t_stage - to_go, t_stage, sigma, 2.0);
            assert_eq!(h, want, "{what}");
        }
        assert_eq!(
            before_staging(100.0, t_stage, 0.054, 0.3),
            0.3,
            "a shorter step stays"
        );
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
