//! The lane engine: the default CPU backend. W runs fly in lockstep, one per SIMD lane
//! (W = 8 with AVX-512, 4 with AVX2, 2 otherwise, chosen at run time, so one binary serves
//! every x86-64 machine), each lane with its own step length, stage, law and events: the
//! right-hand side is evaluated for all W lanes at once (rhs.rs, with the branch-free kernels
//! of math.rs), and the step machine of sim/flight.rs, the same one `sim::fly` runs, plans and
//! completes each lane's step. A lane whose run ends takes the next run of its batch at once, so
//! runs of different lengths (stiff runs take more steps) keep the lanes full. Events that need
//! evaluations of their own (the alpha switch, staging, the end secant) evaluate that one lane
//! with the same lane code at W = 1, so a run's numbers do not depend on W, on its lane, on its
//! neighbours, on the thread count or on how a campaign is chunked or sharded (bit for bit on
//! one build and machine: tests/lanes.rs).
//!
//! The scalar path (`sim::fly`, libm transcendentals) stays the reference: the lane engine
//! agrees with it within micrometres in perigee and apogee and milligrams in m_f
//! (tests/lanes.rs), and with libm kernels in its place (math::Libm) reproduces it bit for bit.

pub(crate) mod math;
pub(crate) mod rhs;
pub(crate) mod simd;

use super::flight::{Attempt, Evaluator, Flight, Ordinary};
use super::{Eval, RunParams, RunResult, SimSettings};
use crate::guidance::schedule::Schedule;
use crate::model::constants::RE;
use crate::model::{Stage, Vehicle};
use math::{Kernels, Poly};
use rhs::{LaneEval, LaneIn, LaneModel, SchedCache};
use simd::{L, M};

/// How many runs fly side by side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum LaneWidth {
    /// 8 lanes: AVX-512 (F, DQ, VL).
    X8,
    /// 4 lanes: AVX2 and FMA.
    X4,
    /// 2 lanes: SSE2 (every x86-64) or the target's baseline.
    X2,
}

impl LaneWidth {
    /// The widest this machine runs.
    pub fn detect() -> LaneWidth {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f")
                && std::is_x86_feature_detected!("avx512dq")
                && std::is_x86_feature_detected!("avx512vl")
            {
                return LaneWidth::X8;
            }
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                return LaneWidth::X4;
            }
        }
        LaneWidth::X2
    }

    /// `ASCENTMC_CPU_LANES` (2, 4 or 8) where set and supported, else the widest.
    pub fn from_env() -> Result<LaneWidth, String> {
        let best = LaneWidth::detect();
        match std::env::var("ASCENTMC_CPU_LANES") {
            Err(_) => Ok(best),
            Ok(v) => LaneWidth::parse(&v, best),
        }
    }

    /// A requested width (`ASCENTMC_CPU_LANES`) on a CPU whose widest is `best`.
    pub(crate) fn parse(v: &str, best: LaneWidth) -> Result<LaneWidth, String> {
        let want = match v.trim() {
            "8" => LaneWidth::X8,
            "4" => LaneWidth::X4,
            "2" => LaneWidth::X2,
            other => return Err(format!("ASCENTMC_CPU_LANES={other}: expected 2, 4 or 8")),
        };
        if want.lanes() > best.lanes() {
            return Err(format!(
                "ASCENTMC_CPU_LANES={}: this CPU runs at most {} lanes ({})",
                v.trim(),
                best.lanes(),
                best.isa()
            ));
        }
        Ok(want)
    }

    pub fn lanes(self) -> usize {
        match self {
            LaneWidth::X8 => 8,
            LaneWidth::X4 => 4,
            LaneWidth::X2 => 2,
        }
    }

    /// The instruction set the width runs on.
    pub fn isa(self) -> &'static str {
        match self {
            LaneWidth::X8 => "avx512",
            LaneWidth::X4 => "avx2",
            LaneWidth::X2 => "sse2",
        }
    }
}

/// Runs per rayon task: enough that the lanes stay full while the task's last runs finish.
const RUNS_PER_TASK: usize = 128;

/// Fly a batch on the lane engine at `width` (rayon across tasks), results in input order.
pub fn fly_batch_lanes(
    sched: &Schedule,
    nominal: &Vehicle,
    params: &[RunParams],
    s: &SimSettings,
    width: LaneWidth,
) -> Vec<RunResult> {
    use rayon::prelude::*;
    let model = LaneModel::new(sched, s);
    let task = Task {
        model: &model,
        sched,
        nominal,
        s,
    };
    let mut out = vec![RunResult::unfinished(f64::NAN); params.len()];
    out.par_chunks_mut(RUNS_PER_TASK)
        .zip(params.par_chunks(RUNS_PER_TASK))
        .for_each(|(o, p)| fly_task(&task, p, o, width));
    out
}

/// What every run of a batch shares.
#[derive(Clone, Copy)]
struct Task<'a> {
    model: &'a LaneModel,
    sched: &'a Schedule,
    nominal: &'a Vehicle,
    s: &'a SimSettings,
}

fn fly_task(task: &Task, params: &[RunParams], out: &mut [RunResult], width: LaneWidth) {
    match width {
        #[cfg(target_arch = "x86_64")]
        LaneWidth::X8 => {
            // SAFETY: X8 is chosen only where the CPU has these features (LaneWidth::detect,
            // from_env refuses a wider width than detected).
            unsafe { fly_task_avx512(task, params, out) }
        }
        #[cfg(target_arch = "x86_64")]
        LaneWidth::X4 => {
            // SAFETY: as above, for AVX2 and FMA.
            unsafe { fly_task_avx2(task, params, out) }
        }
        _ => fly_lanes::<2>(task, params, out),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,fma")]
unsafe fn fly_task_avx512(task: &Task, params: &[RunParams], out: &mut [RunResult]) {
    fly_lanes::<8>(task, params, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn fly_task_avx2(task: &Task, params: &[RunParams], out: &mut [RunResult]) {
    fly_lanes::<4>(task, params, out)
}

/// One lane's run evaluated alone (the flight's event evaluations): the lane code at W = 1.
struct OneLane<'a> {
    model: &'a LaneModel,
    veh: &'a Vehicle,
}

impl OneLane<'_> {
    #[inline(always)]
    fn at<const FULL: bool>(&mut self, stage: Stage, x: &[f64; 7], switch: bool) -> Eval {
        let mut lane = LaneIn::<1>::new(self.model);
        lane.set(0, self.model, self.veh, stage, switch);
        let xl = x.map(|v| L([v]));
        rhs::eval::<1, Poly, FULL>(self.model, &lane, &mut SchedCache::new(), &xl).lane(0)
    }
}

impl Evaluator for OneLane<'_> {
    fn eval(&mut self, stage: Stage, x: &[f64; 7], switch: bool) -> Eval {
        self.at::<true>(stage, x, switch)
    }
    fn rhs(&mut self, stage: Stage, x: &[f64; 7], switch: bool) -> [f64; 7] {
        self.at::<false>(stage, x, switch).d
    }
}

/// A run in a lane.
struct Occupant {
    /// Index in the task's batch.
    index: usize,
    veh: Vehicle,
    flight: Flight<'static>,
    /// The stage its lane's inputs were last set for.
    in_lane: Option<Stage>,
}

/// The ordinary part of every lane's flight (flight::Ordinary) in registers, and each run's
/// event constants: what the engine updates itself on an ordinary step.
struct Hot<const W: usize> {
    x: [L<W>; 7],
    t: L<W>,
    h_ctrl: L<W>,
    k1: LaneEval<W>,
    steps: L<W>,
    rejected: L<W>,
    max_err: L<W>,
    sat: L<W>,
    max_qbar: L<W>,
    alpha_at_max_qbar: L<W>,
    max_qbar_alpha: L<W>,
    t_max_qbar_alpha: L<W>,
    h_max_qbar_alpha: L<W>,
    max_abs_alpha: L<W>,
    max_abs_beta: L<W>,
    max_abs_beta_cmd: L<W>,
    max_abs_q: L<W>,
    stage_one: M<W>,
    constrained: M<W>,
    t_stage: L<W>,
    t_switch: L<W>,
}

impl<const W: usize> Hot<W> {
    fn new() -> Self {
        let z = L::splat(0.0);
        let e = LaneEval {
            d: [z; 7],
            beta: z,
            beta_cmd: z,
            theta_cmd: z,
            qbar: z,
            alpha: z,
            rho: L::splat(1.0),
        };
        Hot {
            x: [L::splat(1.0); 7],
            t: z,
            h_ctrl: z,
            k1: e,
            steps: z,
            rejected: z,
            max_err: z,
            sat: z,
            max_qbar: z,
            alpha_at_max_qbar: z,
            max_qbar_alpha: z,
            t_max_qbar_alpha: z,
            h_max_qbar_alpha: z,
            max_abs_alpha: z,
            max_abs_beta: z,
            max_abs_beta_cmd: z,
            max_abs_q: z,
            stage_one: M::splat(true),
            constrained: M::splat(false),
            t_stage: z,
            t_switch: z,
        }
    }

    /// Lane `j` takes the flight's ordinary part and event constants.
    fn put(&mut self, j: usize, f: &Flight) {
        let o = f.ordinary();
        for i in 0..7 {
            self.x[i].0[j] = o.x[i];
            self.k1.d[i].0[j] = o.k1.d[i];
        }
        self.t.0[j] = o.t;
        self.h_ctrl.0[j] = o.h_ctrl;
        self.k1.beta.0[j] = o.k1.beta;
        self.k1.beta_cmd.0[j] = o.k1.beta_cmd;
        self.k1.theta_cmd.0[j] = o.k1.theta_cmd;
        self.k1.qbar.0[j] = o.k1.qbar;
        self.k1.alpha.0[j] = o.k1.alpha;
        self.k1.rho.0[j] = o.k1.rho;
        self.steps.0[j] = f64::from(o.steps);
        self.rejected.0[j] = f64::from(o.rejected_steps);
        self.max_err.0[j] = o.max_error_norm;
        self.sat.0[j] = o.saturated_time;
        self.max_qbar.0[j] = o.max_qbar;
        self.alpha_at_max_qbar.0[j] = o.alpha_at_max_qbar;
        self.max_qbar_alpha.0[j] = o.max_qbar_alpha;
        self.t_max_qbar_alpha.0[j] = o.t_max_qbar_alpha;
        self.h_max_qbar_alpha.0[j] = o.h_max_qbar_alpha;
        self.max_abs_alpha.0[j] = o.max_abs_alpha;
        self.max_abs_beta.0[j] = o.max_abs_beta;
        self.max_abs_beta_cmd.0[j] = o.max_abs_beta_cmd;
        self.max_abs_q.0[j] = o.max_abs_q;
        let (t_stage, t_switch, constrained) = f.events();
        self.stage_one.set(j, f.stage == Stage::One);
        self.constrained.set(j, constrained);
        self.t_stage.0[j] = t_stage;
        self.t_switch.0[j] = t_switch;
    }

    /// Lane `j`'s ordinary part.
    fn get(&self, j: usize) -> Ordinary {
        Ordinary {
            x: self.x.map(|v| v.0[j]),
            t: self.t.0[j],
            h_ctrl: self.h_ctrl.0[j],
            k1: self.k1.lane(j),
            steps: self.steps.0[j] as u32,
            rejected_steps: self.rejected.0[j] as u32,
            max_error_norm: self.max_err.0[j],
            saturated_time: self.sat.0[j],
            max_qbar: self.max_qbar.0[j],
            alpha_at_max_qbar: self.alpha_at_max_qbar.0[j],
            max_qbar_alpha: self.max_qbar_alpha.0[j],
            t_max_qbar_alpha: self.t_max_qbar_alpha.0[j],
            h_max_qbar_alpha: self.h_max_qbar_alpha.0[j],
            max_abs_alpha: self.max_abs_alpha.0[j],
            max_abs_beta: self.max_abs_beta.0[j],
            max_abs_beta_cmd: self.max_abs_beta_cmd.0[j],
            max_abs_q: self.max_abs_q.0[j],
        }
    }

    /// flight::record in the lanes of `m`: the maxima at the new state `x` and its evaluation.
    #[inline(always)]
    fn record(&mut self, m: M<W>, t: L<W>, x: &[L<W>; 7], e: &LaneEval<W>) {
        let alpha = e.alpha;
        let qa = e.qbar * alpha.abs();
        self.alpha_at_max_qbar = m
            .and(e.qbar.gt(self.max_qbar))
            .select(alpha, self.alpha_at_max_qbar);
        self.max_qbar = m.select(self.max_qbar.max(e.qbar), self.max_qbar);
        let up = m.and(qa.gt(self.max_qbar_alpha));
        self.t_max_qbar_alpha = up.select(t, self.t_max_qbar_alpha);
        self.h_max_qbar_alpha = up.select(x[0] - RE, self.h_max_qbar_alpha);
        self.max_qbar_alpha = m.select(self.max_qbar_alpha.max(qa), self.max_qbar_alpha);
        self.max_abs_alpha = m.select(self.max_abs_alpha.max(alpha.abs()), self.max_abs_alpha);
        self.max_abs_beta = m.select(self.max_abs_beta.max(e.beta.abs()), self.max_abs_beta);
        self.max_abs_beta_cmd = m.select(
            self.max_abs_beta_cmd.max(e.beta_cmd.abs()),
            self.max_abs_beta_cmd,
        );
        self.max_abs_q = m.select(self.max_abs_q.max(x[6].abs()), self.max_abs_q);
    }
}

/// flight::time_beyond in every lane.
#[inline(always)]
fn time_beyond<const W: usize>(limit: f64, b0: L<W>, b1: L<W>, h: L<W>) -> L<W> {
    let (s0, s1) = (b0.abs() - limit, b1.abs() - limit);
    let zero = L::splat(0.0);
    let (p0, p1) = (s0.ge(zero), s1.ge(zero));
    let into = h * s1 / (s1 - s0);
    let out = h * s0 / (s0 - s1);
    p0.select(p1.select(h, out), p1.select(into, zero))
}

/// Start the batch's next run in an empty lane: false when there is none left.
fn occupy(
    slot: &mut Option<Occupant>,
    next: &mut usize,
    task: &Task,
    params: &[RunParams],
) -> bool {
    let Task {
        model,
        sched,
        nominal,
        s,
    } = *task;
    if *next == params.len() {
        return false;
    }
    let p = &params[*next];
    let veh = p.vehicle(nominal);
    let mut one = OneLane { model, veh: &veh };
    let flight = Flight::start(
        p,
        &veh,
        sched.stage_mass,
        sched.dropped_mass,
        s,
        &mut one,
        None,
    );
    *slot = Some(Occupant {
        index: *next,
        veh,
        flight,
        in_lane: None,
    });
    *next += 1;
    true
}

/// Fly a task's runs in W lanes. Ordinary steps (no event, no end, accepted or rejected) are
/// planned and completed in the registers (`Hot`, with the flight's own rules transcribed
/// lane-wise); a lane whose step is anything else hands its ordinary part back to its flight
/// (flight::Flight), which plans or completes that step exactly as `sim::fly` does.
#[inline(always)]
fn fly_lanes<const W: usize>(task: &Task, params: &[RunParams], out: &mut [RunResult]) {
    let Task { model, s, .. } = *task;
    let ctl = &s.step;
    let adaptive = ctl.mode == super::StepMode::Adaptive;
    let a_f = super::target_a();
    let mut lanes: [Option<Occupant>; W] = std::array::from_fn(|_| None);
    let mut lin = LaneIn::<W>::new(model);
    let mut hot = Hot::<W>::new();
    let mut cache = SchedCache::<W>::new();
    let mut next = 0;
    loop {
        // The ordinary plan in every lane (Flight::plan).
        let mut h = L::splat(s.dt);
        if adaptive {
            h = h
                .min(hot.h_ctrl)
                .min(L::splat(ctl.stiffness_factor) / hot.k1.rho)
                .max(L::splat(ctl.min_step));
        }
        let t_end = hot.t + h;
        let budget = (hot.steps + hot.rejected).ge(L::splat(f64::from(ctl.max_steps)));
        let to_switch = hot.stage_one.and(hot.constrained).and(
            hot.t
                .lt(hot.t_switch - 1e-12)
                .and(t_end.ge(hot.t_switch - 1e-12)),
        );
        let to_staging = hot.stage_one.and(t_end.ge(hot.t_stage - 1e-12));
        let mut special = budget.or(to_switch).or(to_staging);
        let mut sw = hot
            .constrained
            .and(hot.stage_one)
            .and(hot.t.ge(hot.t_switch - 1e-9));
        // Lanes whose plan is not ordinary, and empty lanes, plan on their flight.
        let mut active = 0;
        for (j, slot) in lanes.iter_mut().enumerate() {
            if slot.is_none() || special.get(j) {
                let mut new_run = false;
                loop {
                    if slot.is_none() {
                        if !occupy(slot, &mut next, task, params) {
                            break;
                        }
                        new_run = true;
                    }
                    let occ = slot.as_mut().expect("occupied");
                    if !new_run {
                        occ.flight.set_ordinary(&hot.get(j), h.0[j], sw.get(j));
                    }
                    if occ.flight.plan(s) {
                        hot.put(j, &occ.flight);
                        h.0[j] = occ.flight.h;
                        sw.set(j, occ.flight.sw);
                        special.set(j, true);
                        break;
                    }
                    let occ = slot.take().expect("occupied");
                    out[occ.index] = occ.flight.finish(s);
                }
            }
            if let Some(occ) = slot {
                let stage = occ.flight.stage;
                if occ.in_lane != Some(stage) {
                    lin.set(j, model, &occ.veh, stage, false);
                    occ.in_lane = Some(stage);
                }
                active += 1;
            }
        }
        if active == 0 {
            break;
        }
        lin.switch = sw;
        // The step in every lane (integrate::rk4_step_from, operation for operation), the
        // evaluation at the new state, the error norm and the semi-major axes.
        let (xn, k4) = rk4_lanes::<W, Poly>(model, &lin, &mut cache, &hot.x, &hot.k1.d, h);
        let k5 = rhs::eval::<W, Poly, true>(model, &lin, &mut cache, &xn);
        let mut finite = M::splat(true);
        for v in &xn {
            finite = finite.and(v.is_finite());
        }
        let err = finite.select(
            error_norm(ctl, &hot.x, &xn, &k4, &k5.d, h),
            L::splat(f64::NAN),
        );
        let factor = finite.select(step_factor(err), L::splat(0.2));
        let a_now = semi_major_axis(hot.x[0], hot.x[2]);
        let a_next = semi_major_axis(xn[0], xn[2]);
        // Ordinary completions (Flight::complete without events or an end).
        let ordinary = special.not();
        let accepted = if adaptive {
            err.le(L::splat(1.0))
        } else {
            M::splat(true)
        };
        let t_new = hot.t + h;
        let ends = hot
            .stage_one
            .not()
            .and(a_next.is_finite())
            .and(a_next.gt(L::splat(0.0)))
            .and(a_next.ge(L::splat(a_f)))
            .or(xn[0].lt(L::splat(RE)))
            .or(t_new.ge(L::splat(s.t_max)));
        let take = ordinary.and(accepted).and(finite).and(ends.not());
        let retry = if adaptive {
            ordinary
                .and(accepted.not())
                .and(h.gt(L::splat(ctl.min_step * (1.0 + 1e-9))))
        } else {
            M::splat(false)
        };
        if adaptive {
            hot.h_ctrl = take.or(retry).select(h * factor, hot.h_ctrl);
        }
        hot.rejected = retry.select(hot.rejected + 1.0, hot.rejected);
        hot.max_err = take
            .and(err.is_finite())
            .select(hot.max_err.max(err), hot.max_err);
        hot.steps = take.select(hot.steps + 1.0, hot.steps);
        hot.sat = take.select(
            hot.sat + time_beyond(s.gimbal_limit, hot.k1.beta_cmd, k5.beta_cmd, h),
            hot.sat,
        );
        hot.t = take.select(t_new, hot.t);
        for (hx, v) in hot.x.iter_mut().zip(&xn) {
            *hx = take.select(*v, *hx);
        }
        for (hd, v) in hot.k1.d.iter_mut().zip(&k5.d) {
            *hd = take.select(*v, *hd);
        }
        hot.k1.beta = take.select(k5.beta, hot.k1.beta);
        hot.k1.beta_cmd = take.select(k5.beta_cmd, hot.k1.beta_cmd);
        hot.k1.theta_cmd = take.select(k5.theta_cmd, hot.k1.theta_cmd);
        hot.k1.qbar = take.select(k5.qbar, hot.k1.qbar);
        hot.k1.alpha = take.select(k5.alpha, hot.k1.alpha);
        hot.k1.rho = take.select(k5.rho, hot.k1.rho);
        let (t, x) = (hot.t, hot.x);
        hot.record(take, t, &x, &k5);
        // Everything else completes on the lane's flight.
        let done = take.or(retry);
        for (j, slot) in lanes.iter_mut().enumerate() {
            let Some(occ) = slot else { continue };
            if done.get(j) {
                continue;
            }
            let Occupant { veh, flight, .. } = occ;
            if !special.get(j) {
                flight.set_ordinary(&hot.get(j), h.0[j], sw.get(j));
            }
            let fin = finite.get(j);
            let at = Attempt {
                xn: xn.map(|v| v.0[j]),
                k5: fin.then(|| k5.lane(j)),
                err: err.0[j],
                factor: factor.0[j],
                a_now: a_now.0[j],
                a_next: a_next.0[j],
            };
            let mut one = OneLane { model, veh };
            if flight.complete(s, at, &mut one) {
                hot.put(j, flight);
            } else {
                let occ = slot.take().expect("occupied");
                out[occ.index] = occ.flight.finish(s);
            }
        }
    }
}

/// step::error_norm in every lane: max_i |h/6 (k4_i - k5_i)| / (atol_i + rtol max(|x_i|,
/// |xn_i|)), NaN where any component's estimate is NaN.
#[inline(always)]
fn error_norm<const W: usize>(
    c: &super::step::StepControl,
    x: &[L<W>; 7],
    xn: &[L<W>; 7],
    k4: &[L<W>; 7],
    k5: &[L<W>; 7],
    h: L<W>,
) -> L<W> {
    let h6 = h / 6.0;
    let mut err = L::splat(0.0);
    let mut bad = M::splat(false);
    for i in 0..7 {
        let e = (h6 * (k4[i] - k5[i])).abs();
        bad = bad.or(e.is_nan());
        let sc = if c.rtol == 0.0 {
            L::splat(c.atol[i])
        } else {
            c.atol[i] + c.rtol * x[i].abs().max(xn[i].abs())
        };
        err = err.max(e / sc);
    }
    bad.select(L::splat(f64::NAN), err)
}

/// step::step_factor in every lane: 0.9 err^(-1/4) within [0.2, 5]; 0.2 for NaN, 5 for 0.
#[inline(always)]
fn step_factor<const W: usize>(err: L<W>) -> L<W> {
    let f = (L::splat(0.9) / err.sqrt().sqrt()).clamp(0.2, 5.0);
    let f = err.eq(L::splat(0.0)).select(L::splat(5.0), f);
    err.is_nan().select(L::splat(0.2), f)
}

/// orbit::semi_major_axis in every lane: (2/r - V^2/mu)^-1.
#[inline(always)]
fn semi_major_axis<const W: usize>(r: L<W>, v: L<W>) -> L<W> {
    (r.recip() * 2.0 - v * v / crate::model::constants::MU).recip()
}

/// x + a k, lane by lane (integrate::axpy).
#[inline(always)]
fn axpy<const W: usize>(x: &[L<W>; 7], k: &[L<W>; 7], a: L<W>) -> [L<W>; 7] {
    let mut o = *x;
    for i in 0..7 {
        o[i] = x[i] + k[i] * a;
    }
    o
}

/// RK4 from `x` with known first stage `k1` and per-lane step `h`: the new state and k4.
#[inline(always)]
fn rk4_lanes<const W: usize, K: Kernels>(
    model: &LaneModel,
    lin: &LaneIn<W>,
    cache: &mut SchedCache<W>,
    x: &[L<W>; 7],
    k1: &[L<W>; 7],
    h: L<W>,
) -> ([L<W>; 7], [L<W>; 7]) {
    let hh = h * 0.5;
    let k2 = rhs::eval::<W, K, false>(model, lin, cache, &axpy(x, k1, hh)).d;
    let k3 = rhs::eval::<W, K, false>(model, lin, cache, &axpy(x, &k2, hh)).d;
    let k4 = rhs::eval::<W, K, false>(model, lin, cache, &axpy(x, &k3, h)).d;
    let h6 = h / 6.0;
    let mut out = *x;
    for i in 0..7 {
        out[i] = x[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * h6;
    }
    (out, k4)
}

#[cfg(test)]
pub(crate) mod tests_support {
    use crate::guidance::schedule::Schedule;
    use std::sync::OnceLock;

    /// The nominal gain schedule (solved once per test binary).
    pub fn schedule() -> Schedule {
        static S: OnceLock<Schedule> = OnceLock::new();
        S.get_or_init(|| {
            let r = crate::ocp::Reference::solve(
                &crate::ocp::Problem::default(),
                &crate::ocp::SolveSettings::default(),
            )
            .expect("reference");
            crate::guidance::build(&r, &crate::guidance::ScheduleOptions::default())
                .expect("gains")
                .schedule
        })
        .clone()
    }
}

#[cfg(test)]
mod width {
    use super::LaneWidth;

    #[test]
    fn a_requested_width_is_checked_against_the_cpu() {
        assert_eq!(LaneWidth::parse(" 4", LaneWidth::X8), Ok(LaneWidth::X4));
        assert_eq!(LaneWidth::parse("2", LaneWidth::X2), Ok(LaneWidth::X2));
        let e = LaneWidth::parse("8", LaneWidth::X4).unwrap_err();
        assert!(e.contains("at most 4 lanes (avx2)"), "{e}");
        let e = LaneWidth::parse("16", LaneWidth::X8).unwrap_err();
        assert!(e.contains("expected 2, 4 or 8"), "{e}");
    }
}

/// The lane right-hand side alone, for the README's breakdown (`cargo test --release --lib
/// time_the_lane_rhs -- --ignored --nocapture`; a timing, never a pass/fail).
#[cfg(test)]
mod timing {
    use super::*;

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512vl")]
    unsafe fn evals8(m: &LaneModel, lin: &LaneIn<8>, x: &[L<8>; 7], n: usize) -> f64 {
        let mut acc = L::<8>::splat(0.0);
        let mut y = *x;
        let mut c = SchedCache::new();
        for _ in 0..n {
            let e = rhs::eval::<8, Poly, false>(m, lin, &mut c, &y);
            acc = acc + e.d[2];
            y[4] = y[4] - 0.01;
        }
        acc.0.iter().sum()
    }

    #[test]
    #[ignore]
    fn time_the_lane_rhs() {
        let sched = tests_support::schedule();
        let s = SimSettings::default();
        let m = LaneModel::new(&sched, &s);
        let mut lin = LaneIn::<8>::new(&m);
        for j in 0..8 {
            lin.set(j, &m, &Vehicle::default(), Stage::One, false);
        }
        let x0 = crate::model::initial_state();
        let mut x = [L::<8>::splat(0.0); 7];
        for i in 0..7 {
            for j in 0..8 {
                x[i].0[j] = x0[i] * (1.0 + 1e-3 * j as f64);
            }
        }
        x[0] = x[0] + 2e4;
        x[2] = x[2] + 500.0;
        let n = 3_000_000;
        let t = std::time::Instant::now();
        let r = unsafe { evals8(&m, &lin, &x, n) };
        let dt = t.elapsed().as_secs_f64();
        eprintln!(
            "lane rhs: {:.2} ns per lane-evaluation ({r})",
            dt * 1e9 / (n as f64 * 8.0)
        );
    }
}
