//! The ordinary step, written once over the numbers of crate::num: `plan` says which RK4 step
//! to attempt next in every lane (its length under step control, whether it meets an event or
//! the run's step budget) and `complete` accepts or rejects it, advances the run and keeps its
//! maxima: one run (R = f64) or W runs in lockstep (R = L<W>, each lane with its own step), the
//! same rules. A step that meets an event is its run's `Flight`'s (flight.rs).

use super::closed_loop::Eval;
use super::flight::Goal;
use super::maxima::{kink_inside, record, time_beyond};
use super::peaks::{Peaks, Samples};
use super::run::SimSettings;
use super::step::{
    self, error_norm, step_factor, StepControl, StepMode, EVENT_TOL, MIN_STEP_REL, SWITCH_TOL,
};
use crate::model::orbit;
use crate::num::{lane_struct, Kernels, Lanes, Mask, Real};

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
        /// The maxima (the registry's outputs, peaks.rs) and the dense peaks' last samples.
        pub peaks: Peaks<R>,
        pub samples: Samples<R>,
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
pub(crate) fn reaches<R: Real>(t: R, h: R, t_event: R) -> R::Mask {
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
        (h, cut) = controlled_step(h, o, k1, ev, &StepRules::of(s, goal));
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

/// The numbers the step rules read besides the run's own (StepControl, the wind, the goal), as
/// numbers of the engine: the GPU's come from its globals.
pub(crate) struct StepRules<R: Real> {
    pub stiffness_factor: R,
    pub min_step: R,
    /// The gust's thickness \[m\].
    pub gust_thickness: R,
    /// StepControl::land_on_nodes.
    pub land_on_nodes: R::Mask,
    /// The goal's planet's mu \[m^3/s^2\] and target semi-major axis \[m\].
    pub mu: R,
    pub a_f: R,
}

impl<R: Real> StepRules<R> {
    /// A run's rules under the settings `s` to the goal `goal`.
    #[inline(always)]
    pub fn of(s: &SimSettings, goal: &Goal) -> Self {
        StepRules {
            stiffness_factor: R::splat(s.step.stiffness_factor),
            min_step: R::splat(s.step.min_step),
            gust_thickness: R::splat(s.wind.gust_thickness_km * 1e3),
            land_on_nodes: <R::Mask as Mask>::splat(s.step.land_on_nodes),
            mu: R::splat(goal.planet.mu),
            a_f: R::splat(goal.a_f),
        }
    }
}

/// The step under step control from the longest `h` (dt) at the run's state `o` with the
/// evaluation `k1` there and its events `ev`: short through a gust, before a staging and at
/// the end, at most the error control's proposal and stiffness_factor / rho, at least
/// min_step, and ending on the next schedule node where it would cross one (`land_on_nodes`,
/// and wherever the pitch loop damps slower than step::NODE_DAMPING). Returns the step and
/// whether it was cut short for the node. The GPU's `controlled_step` is generated from it.
#[inline(always)]
pub(crate) fn controlled_step<R: Real>(
    h: R,
    o: &Ordinary<R>,
    k1: &Eval<R>,
    ev: &Events<R>,
    c: &StepRules<R>,
) -> (R, R::Mask) {
    let h = through_gust(
        o.x[0],
        k1.d[0],
        ev.gust_r,
        c.gust_thickness,
        before_staging(
            o.t,
            ev.t_stage,
            k1.sigma,
            before_the_end((c.mu, c.a_f), ev.last, &o.x, &k1.d, h),
        ),
    )
    .min(o.h_ctrl)
    .min(c.stiffness_factor / k1.rho)
    .max(c.min_step);
    // On the next node where land_on_nodes asks and where the pitch loop damps slowly
    // (step::NODE_DAMPING).
    let land = c
        .land_on_nodes
        .or(k1.sigma.lt(R::splat(step::NODE_DAMPING)));
    let (near, to_node) = to_the_node(k1.to_node, h);
    (land.select(to_node, h), land.and(near))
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
pub(crate) fn before_the_end<R: Real>(
    (mu, a_f): (R, R),
    last: R,
    x: &[R; 7],
    d: &[R; 7],
    h: R,
) -> R {
    // Specific orbit energy V^2/2 - mu/r and its rate V V' + mu/r^2 r'.
    let energy = x[2] * x[2] * 0.5 - mu / x[0];
    let rate = x[2] * d[2] + mu / (x[0] * x[0]) * d[0];
    let to_gain = -mu / (a_f * 2.0) - energy;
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
pub(crate) fn through_gust<R: Real>(r: R, climb: R, gust_r: R, thick: R, h: R) -> R {
    let up = climb.max(R::splat(0.0));
    let near = (r + h * up).ge(gust_r).and(r.le(gust_r + thick));
    near.select(h.min(thick / step::GUST_STEPS / up), h)
}

/// The run reaches its orbit within the step: a crosses a_f in the last stage (a grows
/// monotonically under thrust).
#[inline(always)]
pub(crate) fn reaches_orbit<R: Real>(ev: &Events<R>, a_next: R, a_f: f64) -> R::Mask {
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
pub(crate) fn complete<R: Lanes, K: Kernels<R>>(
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
    record::<R, K>(
        &mut o.peaks,
        &mut o.samples,
        take,
        o.t,
        &o.x,
        k1,
        k1.d[6],
        (R::splat(goal.planet.radius), R::splat(goal.planet.g0)),
        ctl.dense_peaks,
    );
    (take, retry)
}

/// Right-hand-side evaluations of one step attempt: k2, k3, k4 and the derivative at the new
/// point (the error estimate's k5, the next k1).
pub(crate) const ATTEMPT_RHS: f64 = 4.0;

/// An accepted step in the lanes `m`: one more step, and its error norm in the largest.
#[inline(always)]
pub(crate) fn count<R: Real>(o: &mut Ordinary<R>, m: R::Mask, err: R) {
    o.max_err = m.and(err.is_finite()).select(o.max_err.max(err), o.max_err);
    o.steps = m.select(o.steps + 1.0, o.steps);
}

/// The run moves on by `h` to `xn` in the lanes `m`, the command going from `b0` to `b1`.
#[inline(always)]
pub(crate) fn advance<R: Real>(
    o: &mut Ordinary<R>,
    m: R::Mask,
    h: R,
    xn: &[R; 7],
    b0: R,
    b1: R,
    limit: f64,
) {
    o.sat = m.select(o.sat + time_beyond(R::splat(limit), b0, b1, h), o.sat);
    o.t = m.select(o.t + h, o.t);
    for (x, v) in o.x.iter_mut().zip(xn) {
        *x = m.select(*v, *x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let mu = g0 * radius * radius;
        let r = radius + 150e3;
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
            let h = before_the_end((mu, r), last, &x, &d, 2.0);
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
}
