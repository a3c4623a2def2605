//! One run's flight, its events one run at a time (the closed loop of sim/mod.rs, paper ch.
//! 7): what only some runs meet now and then (the alpha switch, staging, the end at a = a_f by
//! secant, failures) is the `Flight` of that run. The scalar path (`sim::fly`) flies every step
//! through it, the lane engine (`sim::engine`) hands a lane to it for those steps only. The
//! ordinary steps between events are `ordinary.rs`'s, the maxima and the time beyond the
//! gimbal limit `maxima.rs`'s; both fly the same logic for one run or W in lockstep.

use super::closed_loop::Eval;
use super::maxima::record;
use super::ordinary::{
    advance, complete, count, plan, reaches, reaches_orbit, Attempt, Events, Ordinary, ATTEMPT_RHS,
};
use super::peaks::{Peaks, Samples};
use super::run::{event_times, HistoryRow, RunParams, RunResult, SimSettings, Status};
use super::separation::{at_separation, AtSeparation, MAX_SEPARATIONS};
use super::step::{self, StepMode, SWITCH_TOL};
use crate::model::definition::Planet;
use crate::model::{orbit, OrbitElements, Stage, Vehicle, VehicleDef, MAX_STAGES};
use crate::num::Libm;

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

pub(crate) const SECANT_ITERATIONS: u32 = 30;
/// The secant stops when the step length moves less than this \[s\]...
pub(crate) const SECANT_STEP_TOL: f64 = 1e-6;
/// ... or a is within this of a_f \[m\].
pub(crate) const SECANT_AXIS_TOL: f64 = 1e-6;
/// Right-hand-side evaluations of one secant iteration: an RK4 step from the known k1.
pub(crate) const SECANT_RHS: f64 = 3.0;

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
    /// The record at each separation reached (sim::separation).
    at_separations: [AtSeparation<f64>; MAX_SEPARATIONS],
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
                peaks: Peaks::START,
                samples: Samples::START,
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
            at_separations: [AtSeparation::NONE; MAX_SEPARATIONS],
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
        let o = &mut self.o;
        let planet = &self.goal.planet;
        record::<f64, Libm>(
            &mut o.peaks,
            &mut o.samples,
            true,
            o.t,
            &o.x,
            &self.k1,
            dq_end,
            (planet.radius, planet.g0),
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
        let (take, retry) = complete::<f64, Libm>(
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
            self.o.rhs += SECANT_RHS;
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

    /// Staging (paper 2.1): the separation's record is taken (sim::separation), the dropped
    /// mass leaves, the next stage burns under the law without the alpha switch. The next
    /// separation, if any, is at the next stage's burnout mass, reached at a known time (its
    /// mass flow is constant).
    fn stage_off(&mut self, ev: &mut impl Evaluator) {
        let k = self.stage.index();
        self.at_separations[k] =
            at_separation(self.o.t, &self.o.x, &self.k1, self.goal.planet.radius);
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
            peaks: o.peaks,
            separations: self.at_separations,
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
