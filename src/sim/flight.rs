//! One run's flight as a step machine (the closed loop of sim/mod.rs, paper ch. 7): `plan` says
//! which RK4 step to attempt next (its length under step control, the event it lands on, the
//! law in force), the caller takes it, and `complete` accepts or rejects it, handles the events
//! (alpha switch, staging, the end at a = a_f by secant) and keeps the run's maxima. The caller
//! owns the step itself, so one machine serves the scalar path (`sim::fly`, one run at a time)
//! and the lane engine (`sim::lanes`, W runs in lockstep, each lane with its own step): both fly
//! exactly the same logic; they differ only in how the right-hand side is evaluated.

use super::step::{self, StepMode};
use super::{Eval, HistoryRow, RunParams, RunResult, SimSettings, Status};
use crate::model::constants::RE;
use crate::model::{orbit, OrbitElements, Stage, Vehicle};

/// How a flight evaluates the law and the vehicle (the scalar model, or one lane of the lane
/// engine's).
pub(crate) trait Evaluator {
    /// The law and the equations of motion at `x`, with what the bookkeeping reads.
    fn eval(&mut self, stage: Stage, x: &[f64; 7], switch: bool) -> Eval;
    /// The state derivative alone (an RK4 stage).
    fn rhs(&mut self, stage: Stage, x: &[f64; 7], switch: bool) -> [f64; 7];
}

/// One RK4 step from `x` whose derivative `k1` is known: the new state and the last stage k4.
pub(crate) fn rk4_with(
    ev: &mut impl Evaluator,
    stage: Stage,
    x: &[f64; 7],
    k1: &[f64; 7],
    switch: bool,
    h: f64,
) -> ([f64; 7], [f64; 7]) {
    let mut f = |_t: f64, y: &[f64; 7]| ev.rhs(stage, y, switch);
    crate::integrate::rk4_step_from(&mut f, 0.0, x, k1, h)
}

/// What a step attempt produced, as `Flight::complete` reads it: the new state, the evaluation
/// there under the step's law (None where the state is not finite), the step's error norm
/// (step::error_norm; NaN without the evaluation) with the step factor it implies
/// (step::step_factor), and the semi-major axis before and after.
pub(crate) struct Attempt {
    pub xn: [f64; 7],
    pub k5: Option<Eval>,
    pub err: f64,
    pub factor: f64,
    pub a_now: f64,
    pub a_next: f64,
}

impl Attempt {
    /// The attempt's figures from its new state and stages, one run at a time.
    pub fn new(
        ctl: &step::StepControl,
        x: &[f64; 7],
        xn: [f64; 7],
        k4: &[f64; 7],
        k5: Option<Eval>,
        h: f64,
    ) -> Self {
        let err = k5
            .map(|e| step::error_norm(ctl, x, &xn, k4, &e.d, h))
            .unwrap_or(f64::NAN);
        Attempt {
            err,
            factor: step::step_factor(err),
            a_now: orbit::semi_major_axis(x[0], x[2]),
            a_next: orbit::semi_major_axis(xn[0], xn[2]),
            xn,
            k5,
        }
    }
}

/// Which event a step lands on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Event {
    None,
    Switch,
    Staging,
}

/// What an ordinary step (no event, no end) changes in a flight: the state, the time, the
/// error control's proposal, the next step's k1, the counters and the maxima. The lane engine
/// keeps this in registers between events and hands it back to the flight (`set_ordinary`)
/// before anything else happens to the run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Ordinary {
    pub x: [f64; 7],
    pub t: f64,
    pub h_ctrl: f64,
    pub k1: Eval,
    pub steps: u32,
    pub rejected_steps: u32,
    pub max_error_norm: f64,
    pub saturated_time: f64,
    pub max_qbar: f64,
    pub alpha_at_max_qbar: f64,
    pub max_qbar_alpha: f64,
    pub t_max_qbar_alpha: f64,
    pub h_max_qbar_alpha: f64,
    pub max_abs_alpha: f64,
    pub max_abs_beta: f64,
    pub max_abs_beta_cmd: f64,
    pub max_abs_q: f64,
}

/// A run in flight.
pub(crate) struct Flight<'h> {
    a_f: f64,
    t_stage: f64,
    t_switch: f64,
    alpha_constraint: bool,
    dropped_mass: f64,
    adaptive: bool,
    /// State, time and stage after the last accepted step.
    pub x: [f64; 7],
    pub t: f64,
    pub stage: Stage,
    /// The evaluation at `x` under the law now in force (the next step's k1).
    pub k1: Eval,
    /// The step the error control proposes next.
    h_ctrl: f64,
    pub res: RunResult,
    /// The attempt `plan` set up: its length, the event it lands on, the law (alpha switch).
    pub h: f64,
    event: Event,
    pub sw: bool,
    history: Option<&'h mut Vec<HistoryRow>>,
}

impl<'h> Flight<'h> {
    /// A run at lift-off: its event times, the first evaluation, the first record.
    pub fn start(
        p: &RunParams,
        veh: &Vehicle,
        stage_mass: f64,
        dropped_mass: f64,
        s: &SimSettings,
        ev: &mut impl Evaluator,
        history: Option<&'h mut Vec<HistoryRow>>,
    ) -> Self {
        let (t_stage, t_switch) =
            super::event_times(veh, p.m0, stage_mass, s.alpha_switch_fraction);
        let x = [p.r0, 0.0, p.v0, p.gamma0, p.m0, p.theta0, p.q0];
        let k1 = ev.eval(Stage::One, &x, false);
        let mut f = Flight {
            a_f: super::target_a(),
            t_stage,
            t_switch,
            alpha_constraint: p.alpha_constraint,
            dropped_mass,
            adaptive: s.step.mode == StepMode::Adaptive,
            x,
            t: 0.0,
            stage: Stage::One,
            k1,
            h_ctrl: s.dt,
            res: RunResult::unfinished(t_stage),
            h: s.dt,
            event: Event::None,
            sw: false,
            history,
        };
        f.record_k1();
        f
    }

    /// Staging and alpha-switch times, and whether the run flies the alpha constraint.
    pub fn events(&self) -> (f64, f64, bool) {
        (self.t_stage, self.t_switch, self.alpha_constraint)
    }

    /// The ordinary part of the flight (see `Ordinary`).
    pub fn ordinary(&self) -> Ordinary {
        let r = &self.res;
        Ordinary {
            x: self.x,
            t: self.t,
            h_ctrl: self.h_ctrl,
            k1: self.k1,
            steps: r.steps,
            rejected_steps: r.rejected_steps,
            max_error_norm: r.max_error_norm,
            saturated_time: r.saturated_time,
            max_qbar: r.max_qbar,
            alpha_at_max_qbar: r.alpha_at_max_qbar,
            max_qbar_alpha: r.max_qbar_alpha,
            t_max_qbar_alpha: r.t_max_qbar_alpha,
            h_max_qbar_alpha: r.h_max_qbar_alpha,
            max_abs_alpha: r.max_abs_alpha,
            max_abs_beta: r.max_abs_beta,
            max_abs_beta_cmd: r.max_abs_beta_cmd,
            max_abs_q: r.max_abs_q,
        }
    }

    /// Take back the ordinary part flown elsewhere, with the attempt planned there (an
    /// ordinary one: step `h`, no event, law `sw`).
    pub fn set_ordinary(&mut self, o: &Ordinary, h: f64, sw: bool) {
        self.x = o.x;
        self.t = o.t;
        self.h_ctrl = o.h_ctrl;
        self.k1 = o.k1;
        let r = &mut self.res;
        r.steps = o.steps;
        r.rejected_steps = o.rejected_steps;
        r.max_error_norm = o.max_error_norm;
        r.saturated_time = o.saturated_time;
        r.max_qbar = o.max_qbar;
        r.alpha_at_max_qbar = o.alpha_at_max_qbar;
        r.max_qbar_alpha = o.max_qbar_alpha;
        r.t_max_qbar_alpha = o.t_max_qbar_alpha;
        r.h_max_qbar_alpha = o.h_max_qbar_alpha;
        r.max_abs_alpha = o.max_abs_alpha;
        r.max_abs_beta = o.max_abs_beta;
        r.max_abs_beta_cmd = o.max_abs_beta_cmd;
        r.max_abs_q = o.max_abs_q;
        self.h = h;
        self.event = Event::None;
        self.sw = sw;
    }

    /// Is the commanded pitch gamma at time `t` in `stage` (paper 7.4)?
    fn switch_active(&self, t: f64, stage: Stage) -> bool {
        self.alpha_constraint && stage == Stage::One && t >= self.t_switch - 1e-9
    }

    /// Bookkeeping at the current state from `self.k1`: maxima and history.
    fn record_k1(&mut self) {
        let e = self.k1;
        record(
            self.t,
            &self.x,
            self.stage,
            &e,
            &mut self.res,
            &mut self.history,
        );
    }

    /// Set up the next attempt (`h`, `sw`, the event); false when the run has ended (its step
    /// budget spent).
    pub fn plan(&mut self, s: &SimSettings) -> bool {
        let ctl = &s.step;
        if self.res.steps + self.res.rejected_steps >= ctl.max_steps {
            self.res.status = Status::StepUnresolved;
            return false;
        }
        let (t, stage) = (self.t, self.stage);
        let mut h = s.dt;
        if self.adaptive {
            h = h
                .min(self.h_ctrl)
                .min(ctl.stiffness_factor / self.k1.rho)
                .max(ctl.min_step);
        }
        // Next event time in this stage (staging, alpha switch), so a step lands on it.
        let mut event = Event::None;
        if stage == Stage::One {
            if self.alpha_constraint && t < self.t_switch - 1e-12 && t + h >= self.t_switch - 1e-12
            {
                h = self.t_switch - t;
                event = Event::Switch;
            }
            if t + h >= self.t_stage - 1e-12 {
                h = self.t_stage - t;
                event = Event::Staging;
            }
        }
        self.h = h;
        self.event = event;
        self.sw = self.switch_active(t, stage);
        true
    }

    /// Take the attempted step's outcome (`Attempt`). The error estimate on every step steers
    /// the adaptive mode and, in fixed mode, says (max_error_norm > 1) where the fixed step did
    /// not resolve the dynamics. Returns false when the run has ended.
    pub fn complete(&mut self, s: &SimSettings, at: Attempt, ev: &mut impl Evaluator) -> bool {
        let ctl = &s.step;
        let (h, x) = (self.h, self.x);
        let Attempt {
            xn,
            k5,
            err,
            factor,
            a_now,
            a_next,
        } = at;
        let finite = k5.is_some();
        if self.adaptive {
            // NaN is not <= 1: rejected.
            if !(err <= 1.0) {
                if h <= ctl.min_step * (1.0 + 1e-9) {
                    self.res.status = if finite {
                        Status::StepUnresolved
                    } else {
                        Status::NonFinite
                    };
                    return false;
                }
                self.res.rejected_steps += 1;
                self.h_ctrl = h * factor;
                return true;
            }
            let proposal = h * factor;
            // A step cut short by an event says little about the next one.
            self.h_ctrl = if self.event == Event::None {
                proposal
            } else {
                self.h_ctrl.max(proposal)
            };
        }
        if err.is_finite() {
            self.res.max_error_norm = self.res.max_error_norm.max(err);
        }
        let Some(k5) = k5 else {
            self.res.status = Status::NonFinite;
            return false;
        };
        self.res.steps += 1;
        let stage = self.stage;
        // The end: a crosses a_f during this step (a grows monotonically under thrust).
        if stage == Stage::Two && a_next.is_finite() && a_next > 0.0 && a_next >= self.a_f {
            // Secant on the step length for a(h*) = a_f.
            let a_f = self.a_f;
            let (mut h0, mut f0) = (0.0, a_now - a_f);
            let (mut h1, mut f1) = (h, a_next - a_f);
            let mut xe = xn;
            for _ in 0..30 {
                let hm = if (f1 - f0).abs() > 0.0 {
                    h1 - f1 * (h1 - h0) / (f1 - f0)
                } else {
                    0.5 * (h0 + h1)
                };
                let hm = hm.clamp(0.0, h);
                xe = rk4_with(ev, stage, &x, &self.k1.d, false, hm).0;
                let fm = orbit::semi_major_axis(xe[0], xe[2]) - a_f;
                h0 = h1;
                f0 = f1;
                h1 = hm;
                f1 = fm;
                if (h1 - h0).abs() < 1e-6 || fm.abs() < 1e-6 {
                    break;
                }
            }
            let e = ev.eval(stage, &xe, false);
            self.res.saturated_time +=
                time_beyond(s.gimbal_limit, self.k1.beta_cmd, e.beta_cmd, h1);
            self.t += h1;
            self.x = xe;
            self.k1 = e;
            self.record_k1();
            return false;
        }
        self.res.saturated_time += time_beyond(s.gimbal_limit, self.k1.beta_cmd, k5.beta_cmd, h);
        self.t += h;
        self.x = xn;
        if self.x[0] < RE {
            self.res.status = Status::Crashed;
            return false;
        }
        self.k1 = match self.event {
            Event::None => k5,
            _ => ev.eval(stage, &self.x, self.switch_active(self.t, stage)),
        };
        self.record_k1();
        if self.event == Event::Staging {
            self.res.alpha_at_staging = self.k1.alpha;
            self.res.q_at_staging = self.x[6];
            self.x[4] -= self.dropped_mass;
            self.stage = Stage::Two;
            self.k1 = ev.eval(Stage::Two, &self.x, false);
            self.record_k1();
        }
        if self.t >= s.t_max {
            self.res.status = Status::TimeLimit;
            return false;
        }
        true
    }

    /// The run's result once `plan` or `complete` said it ended.
    pub fn finish(mut self, s: &SimSettings) -> RunResult {
        let res = &mut self.res;
        if res.status == Status::Ok && res.saturated_time > s.saturation_allowance {
            res.status = Status::GimbalSaturated;
        }
        // A fixed step that broke the error bound anywhere is not "ok" either.
        if res.status == Status::Ok && !self.adaptive && res.max_error_norm > 1.0 {
            res.status = Status::StepUnresolved;
        }
        res.finish(self.t, &self.x);
        self.res
    }
}

/// Bookkeeping at a state from its evaluation: maxima and history.
fn record(
    t: f64,
    x: &[f64; 7],
    stage: Stage,
    e: &Eval,
    res: &mut RunResult,
    hist: &mut Option<&mut Vec<HistoryRow>>,
) {
    let alpha = e.alpha;
    if e.qbar > res.max_qbar {
        res.alpha_at_max_qbar = alpha;
    }
    res.max_qbar = res.max_qbar.max(e.qbar);
    if e.qbar * alpha.abs() > res.max_qbar_alpha {
        res.t_max_qbar_alpha = t;
        res.h_max_qbar_alpha = x[0] - RE;
    }
    res.max_qbar_alpha = res.max_qbar_alpha.max(e.qbar * alpha.abs());
    res.max_abs_alpha = res.max_abs_alpha.max(alpha.abs());
    res.max_abs_beta = res.max_abs_beta.max(e.beta.abs());
    res.max_abs_beta_cmd = res.max_abs_beta_cmd.max(e.beta_cmd.abs());
    res.max_abs_q = res.max_abs_q.max(x[6].abs());
    if let Some(h) = hist.as_deref_mut() {
        let el = OrbitElements::from_state(x[0], x[2], x[3]);
        h.push(HistoryRow {
            t,
            stage: stage.number(),
            x: *x,
            alpha,
            beta: e.beta,
            beta_cmd: e.beta_cmd,
            theta_cmd: e.theta_cmd,
            qbar: e.qbar,
            a: el.a,
            e: el.e,
        });
    }
}

/// Time within a step spent with the commanded gimbal beyond the limit, from the command at
/// the step's two ends (linear in between): the whole step, none of it, or the part on the
/// far side of the crossing.
#[inline]
pub(crate) fn time_beyond(limit: f64, b0: f64, b1: f64, h: f64) -> f64 {
    let (s0, s1) = (b0.abs() - limit, b1.abs() - limit);
    match (s0 >= 0.0, s1 >= 0.0) {
        (true, true) => h,
        (false, false) => 0.0,
        (true, false) => h * s0 / (s0 - s1),
        (false, true) => h * s1 / (s1 - s0),
    }
}
