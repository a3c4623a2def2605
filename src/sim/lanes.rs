//! The lane engine: the default CPU backend. W runs fly in lockstep, one per SIMD lane
//! (W = 8 with AVX-512, 4 with AVX2, 2 otherwise, chosen at run time, so one binary serves
//! every x86-64 machine): the closed loop of closed_loop.rs and the step rules of ordinary.rs
//! over `L<W>` with the lane kernels (num::kernels::Poly), flown by the loop of engine.rs.
//! This module picks the width and spreads a batch over rayon tasks.
//!
//! The scalar path (`sim::fly`, libm transcendentals) stays the reference: the lane engine
//! agrees with it within micrometres in perigee and apogee and a nanogram in m_f
//! (tests/lanes.rs), and with libm kernels in its lanes reproduces it bit for bit (engine.rs).

use super::closed_loop::ClosedLoop;
use super::engine::{fly_runs, Task};
use super::run::{RunParams, RunResult, SimSettings};
use crate::guidance::schedule::Schedule;
use crate::model::Vehicle;
use crate::num::simd::L;
use crate::num::Poly;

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
    let m = ClosedLoop::new(sched, s, nominal.def);
    let task = Task {
        m: &m,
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
        _ => fly_runs::<L<2>, L<1>, Poly>(task, params, out),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,fma")]
unsafe fn fly_task_avx512(task: &Task, params: &[RunParams], out: &mut [RunResult]) {
    fly_runs::<L<8>, L<1>, Poly>(task, params, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn fly_task_avx2(task: &Task, params: &[RunParams], out: &mut [RunResult]) {
    fly_runs::<L<4>, L<1>, Poly>(task, params, out)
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

/// The lane right-hand side alone, for the docs' breakdown (`cargo test --release --lib
/// time_the_lane_rhs -- --ignored --nocapture`; a timing, never a pass/fail).
#[cfg(test)]
mod timing {
    use super::*;
    use crate::guidance::schedule::Cursor;
    use crate::model::Stage;
    use crate::sim::closed_loop::{eval, RunIn};

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,fma")]
    unsafe fn evals8(m: &ClosedLoop, lin: &RunIn<L<8>>, x: &[L<8>; 7], n: usize) -> f64 {
        let mut acc = L::<8>::splat(0.0);
        let mut y = *x;
        let mut c = Cursor::new();
        for _ in 0..n {
            let e = eval::<L<8>, Poly, false>(m, lin, &mut c, &y);
            acc = acc + e.d[2];
            y[4] = y[4] - 0.01;
        }
        acc.0.iter().sum()
    }

    #[test]
    #[ignore]
    fn time_the_lane_rhs() {
        if LaneWidth::detect() != LaneWidth::X8 {
            eprintln!("lane rhs: this CPU has no AVX-512; nothing timed");
            return;
        }
        let sched = tests_support::schedule();
        let s = SimSettings::default();
        let m = ClosedLoop::new(&sched, &s, crate::model::VehicleDef::als());
        let mut lin = RunIn::<L<8>>::new(&m);
        for j in 0..8 {
            lin.set(j, &m, &Vehicle::default(), Stage::FIRST, false);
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
        // SAFETY: AVX-512 checked above.
        let r = unsafe { evals8(&m, &lin, &x, n) };
        let dt = t.elapsed().as_secs_f64();
        eprintln!(
            "lane rhs: {:.2} ns per lane-evaluation ({r})",
            dt * 1e9 / (n as f64 * 8.0)
        );
    }
}
