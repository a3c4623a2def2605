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

use super::flight::{Attempt, Evaluator, Flight};
use super::{Eval, RunParams, RunResult, SimSettings};
use crate::guidance::schedule::Schedule;
use crate::model::{Stage, Vehicle};
use math::{Kernels, Poly};
use rhs::{LaneIn, LaneModel, SchedCache};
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
            Ok(v) => {
                let want = match v.trim() {
                    "8" => LaneWidth::X8,
                    "4" => LaneWidth::X4,
                    "2" => LaneWidth::X2,
                    other => return Err(format!("ASCENTMC_CPU_LANES={other}: expected 2, 4 or 8")),
                };
                if want.lanes() > best.lanes() {
                    return Err(format!(
                        "ASCENTMC_CPU_LANES={v}: this CPU runs at most {} lanes ({})",
                        best.lanes(),
                        best.isa()
                    ));
                }
                Ok(want)
            }
        }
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
    let mut out = vec![RunResult::unfinished(f64::NAN); params.len()];
    out.par_chunks_mut(RUNS_PER_TASK)
        .zip(params.par_chunks(RUNS_PER_TASK))
        .for_each(|(o, p)| fly_task(&model, sched, nominal, p, s, o, width));
    out
}

fn fly_task(
    model: &LaneModel,
    sched: &Schedule,
    nominal: &Vehicle,
    params: &[RunParams],
    s: &SimSettings,
    out: &mut [RunResult],
    width: LaneWidth,
) {
    match width {
        #[cfg(target_arch = "x86_64")]
        LaneWidth::X8 => {
            // SAFETY: X8 is chosen only where the CPU has these features (LaneWidth::detect,
            // from_env refuses a wider width than detected).
            unsafe { fly_task_avx512(model, sched, nominal, params, s, out) }
        }
        #[cfg(target_arch = "x86_64")]
        LaneWidth::X4 => {
            // SAFETY: as above, for AVX2 and FMA.
            unsafe { fly_task_avx2(model, sched, nominal, params, s, out) }
        }
        _ => fly_lanes::<2>(model, sched, nominal, params, s, out),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,fma")]
unsafe fn fly_task_avx512(
    model: &LaneModel,
    sched: &Schedule,
    nominal: &Vehicle,
    params: &[RunParams],
    s: &SimSettings,
    out: &mut [RunResult],
) {
    fly_lanes::<8>(model, sched, nominal, params, s, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn fly_task_avx2(
    model: &LaneModel,
    sched: &Schedule,
    nominal: &Vehicle,
    params: &[RunParams],
    s: &SimSettings,
    out: &mut [RunResult],
) {
    fly_lanes::<4>(model, sched, nominal, params, s, out)
}

/// One lane's run evaluated alone (the flight's event evaluations): the lane code at W = 1.
struct OneLane<'a> {
    model: &'a LaneModel,
    veh: Vehicle,
}

impl OneLane<'_> {
    #[inline(always)]
    fn at<const FULL: bool>(&mut self, stage: Stage, x: &[f64; 7], switch: bool) -> Eval {
        let mut lane = LaneIn::<1>::new(self.model);
        lane.set(0, self.model, &self.veh, stage, switch);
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
    /// The stage and law its lane's inputs were last set for.
    in_lane: Option<(Stage, bool)>,
}

/// Fly a task's runs in W lanes.
#[inline(always)]
fn fly_lanes<const W: usize>(
    model: &LaneModel,
    sched: &Schedule,
    nominal: &Vehicle,
    params: &[RunParams],
    s: &SimSettings,
    out: &mut [RunResult],
) {
    let mut lanes: [Option<Occupant>; W] = std::array::from_fn(|_| None);
    let mut lin = LaneIn::<W>::new(model);
    let mut next = 0;
    let mut x = [L::<W>::splat(0.0); 7];
    let mut k1 = [L::<W>::splat(0.0); 7];
    let mut h = L::<W>::splat(0.0);
    let mut cache = SchedCache::<W>::new();
    loop {
        // Plan each lane's next step; a lane whose run ended takes the next run.
        let mut active = 0;
        for (j, slot) in lanes.iter_mut().enumerate() {
            loop {
                if slot.is_none() {
                    if next == params.len() {
                        break;
                    }
                    let p = &params[next];
                    let veh = p.vehicle(nominal);
                    let mut one = OneLane { model, veh };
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
                        index: next,
                        veh,
                        flight,
                        in_lane: None,
                    });
                    next += 1;
                }
                let occ = slot.as_mut().expect("occupied");
                if occ.flight.plan(s) {
                    break;
                }
                let occ = slot.take().expect("occupied");
                out[occ.index] = occ.flight.finish(s);
            }
            if let Some(occ) = slot {
                let f = &occ.flight;
                if occ.in_lane != Some((f.stage, f.sw)) {
                    lin.set(j, model, &occ.veh, f.stage, f.sw);
                    occ.in_lane = Some((f.stage, f.sw));
                }
                for i in 0..7 {
                    x[i].0[j] = f.x[i];
                    k1[i].0[j] = f.k1.d[i];
                }
                h.0[j] = f.h;
                active += 1;
            }
        }
        if active == 0 {
            break;
        }
        // The step in every lane (integrate::rk4_step_from, operation for operation).
        let (xn, k4) = rk4_lanes::<W, Poly>(model, &lin, &mut cache, &x, &k1, h);
        let k5 = rhs::eval::<W, Poly, true>(model, &lin, &mut cache, &xn);
        // The step's error norm and the semi-major axes before and after, in every lane.
        let err = error_norm(&s.step, &x, &xn, &k4, &k5.d, h);
        let factor = step_factor(err);
        let a_now = semi_major_axis(x[0], x[2]);
        let a_next = semi_major_axis(xn[0], xn[2]);
        for (j, slot) in lanes.iter_mut().enumerate() {
            let Some(occ) = slot else { continue };
            let mut xj = [0.0; 7];
            for i in 0..7 {
                xj[i] = xn[i].0[j];
            }
            let finite = xj.iter().all(|v| v.is_finite());
            let at = Attempt {
                xn: xj,
                k5: finite.then(|| k5.lane(j)),
                err: if finite { err.0[j] } else { f64::NAN },
                factor: if finite { factor.0[j] } else { 0.2 },
                a_now: a_now.0[j],
                a_next: a_next.0[j],
            };
            let mut one = OneLane {
                model,
                veh: occ.veh,
            };
            if !occ.flight.complete(s, at, &mut one) {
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
