//! `ascentmc bench`: closed-loop trajectories per second.

use crate::backend::BackendChoice;
use crate::guidance::{build, ScheduleOptions};
use crate::ocp::{Problem, Reference, SolveSettings};
use anyhow::{Context, Result};
use std::path::PathBuf;

/// What `bench` measures beyond its default (trajectories per second under the settings).
#[derive(Clone, Copy, Debug, Default)]
pub struct Mode {
    /// Step control against fixed steps of the same largest length (`--compare-step-modes`).
    pub compare_step_modes: bool,
    /// Exactly this fixed step \[s\] (`--fixed-dt`).
    pub fixed_dt: Option<f64>,
    /// Accuracy against the step-converged answer (`--accuracy`).
    pub accuracy: bool,
}

pub fn bench(
    vehicle: Option<PathBuf>,
    choice: BackendChoice,
    runs: usize,
    spec: Option<PathBuf>,
    mode: Mode,
    json: bool,
) -> Result<()> {
    use crate::sim::SimSettings;
    let Mode {
        compare_step_modes: compare,
        fixed_dt,
        accuracy,
    } = mode;
    anyhow::ensure!(runs > 0, "--runs must be positive");
    if let Some(dt) = fixed_dt {
        anyhow::ensure!(
            !compare,
            "--fixed-dt and --compare-step-modes: the comparison flies both modes itself"
        );
        if let Err((_, why)) = crate::sim::step::check_request(dt, 1) {
            anyhow::bail!("--fixed-dt {why}");
        }
    }
    let sp = spec
        .as_deref()
        .map(crate::campaign::definition::spec::Spec::load)
        .transpose()?;
    anyhow::ensure!(
        sp.is_none() || vehicle.is_none(),
        "--vehicle and --spec: the spec names its vehicle (`vehicle = \"...\"`)"
    );
    let def = match &sp {
        Some(s) => s.vehicle,
        None => crate::commands::vehicle(vehicle.as_deref())?,
    };
    let be = crate::backend::open(choice, &mut |l| eprintln!("{l}"))?;
    eprintln!("bench: solving the reference and gains of {}", def.name);
    let r = Reference::solve(&Problem::of(def), &SolveSettings::default())
        .with_context(|| format!("solving the reference trajectory of {}", def.name))?;
    let g = build(&r, &ScheduleOptions::default())?;
    let mut settings = SimSettings {
        alpha_switch_fraction: def.alpha_switch_fraction,
        gimbal_limit: def.gimbal_limit_deg.to_radians(),
        saturation_allowance: def.saturation_allowance_s,
        ..SimSettings::default()
    };
    let params = match &sp {
        Some(sp) => {
            settings = sp.sim_settings();
            (0..runs)
                .map(|i| crate::campaign::definition::sampling::run(sp, i).1)
                .collect::<Vec<_>>()
        }
        None => crate::sim::bench_params(def, runs),
    };
    if let Some(dt) = fixed_dt {
        settings.dt = dt;
        settings.step.mode = crate::sim::StepMode::Fixed;
    }
    // Warm-up: a small batch (shader compilation on first dispatch, thread pools).
    be.run_batch(
        &g.schedule,
        &r.problem.vehicle,
        &params[..runs.min(64)],
        &settings,
    )?;
    let timer = Timer {
        schedule: &g.schedule,
        vehicle: &r.problem.vehicle,
        params: &params,
    };
    let is_cpu = be.kind() == "cpu";
    let what = spec
        .as_ref()
        .map(|p| format!("the first {runs} runs of {}", p.display()))
        .unwrap_or_else(|| format!("{runs} dispersed closed-loop runs"));
    if compare {
        return compare_step_modes(&timer, be.as_ref(), &settings, &what, spec.as_ref(), json);
    }
    if accuracy {
        return accuracy_against_converged(&timer, be.as_ref(), &settings, &what, json);
    }
    let (all, ns_all, rhs_per_run) = timer.time(be.as_ref(), None, &settings)?;
    let one = if is_cpu {
        Some(timer.time(be.as_ref(), Some(1), &settings)?)
    } else {
        None
    };
    // The CPU backend also times the scalar reference path on the same runs.
    let scalar = if is_cpu && choice != BackendChoice::CpuScalar {
        let sc = crate::backend::CpuBackend::scalar();
        Some((
            timer.time(&sc, None, &settings)?,
            timer.time(&sc, Some(1), &settings)?,
        ))
    } else {
        None
    };
    let v = serde_json::json!({
        "backend": be.kind(), "adapter": be.adapter(), "precision": be.mode(), "runs": runs, "dt_s": settings.dt, "spec": spec,
        "step_mode": settings.step.mode, "rhs_evaluations_per_run": rhs_per_run,
        "trajectories_per_second": all, "trajectories_per_second_one_core": one.map(|o| o.0), "threads": rayon::current_num_threads(),
        "ns_per_rhs_all_cores": ns_all, "ns_per_rhs_one_core": one.map(|o| o.1),
        "scalar_trajectories_per_second": scalar.map(|s| s.0 .0),
        "scalar_trajectories_per_second_one_core": scalar.map(|s| s.1 .0),
        "scalar_ns_per_rhs_all_cores": scalar.map(|s| s.0 .1),
        "scalar_ns_per_rhs_one_core": scalar.map(|s| s.1 .1),
        "speedup_over_scalar": scalar.map(|s| all / s.0 .0),
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let steps = match settings.step.mode {
            crate::sim::StepMode::Adaptive => {
                format!("RK4 steps <= {} s under step control", settings.dt)
            }
            crate::sim::StepMode::Fixed => format!("fixed RK4 steps of {} s", settings.dt),
        };
        println!(
            "{} ({}), {what}, {steps}: {:.0} trajectories/s, {rhs_per_run:.0} right-hand sides \
             per run, {:.1} ns per right-hand side{}",
            be.name(),
            be.mode(),
            all,
            ns_all,
            one.map(|o| format!(
                " ({:.0} trajectories/s, {:.1} ns per right-hand side on one core)",
                o.0, o.1
            ))
            .unwrap_or_default()
        );
        if let Some(((sa, sna, _), (so, sno, _))) = scalar {
            println!(
                "scalar reference path on the same runs: {sa:.0} trajectories/s, {sna:.1} ns per \
                 right-hand side ({so:.0} trajectories/s, {sno:.1} ns on one core): the lane \
                 engine is {:.2}x the scalar path",
                all / sa
            );
        }
    }
    Ok(())
}

/// The runs a benchmark flies, and how it times a backend on them.
struct Timer<'a> {
    schedule: &'a crate::guidance::schedule::Schedule,
    vehicle: &'a crate::model::Vehicle,
    params: &'a [crate::sim::RunParams],
}

impl Timer<'_> {
    /// Trajectories per second, wall nanoseconds per right-hand-side evaluation and the mean
    /// evaluations per run on `b` (`threads` rayon threads, all by default), the evaluations
    /// as each run counts them (`RunResult::rhs_evaluations`).
    fn time(
        &self,
        b: &dyn crate::sim::backend::Backend,
        threads: Option<usize>,
        s: &crate::sim::SimSettings,
    ) -> Result<(f64, f64, f64)> {
        let runs = self.params.len();
        eprintln!(
            "bench: flying {runs} runs on {} ({}){}",
            b.kind(),
            b.mode(),
            threads.map_or(String::new(), |n| format!(", timed on {n} thread(s)"))
        );
        let t = std::time::Instant::now();
        let res = match threads {
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()?
                .install(|| b.run_batch(self.schedule, self.vehicle, self.params, s))?,
            None => b.run_batch(self.schedule, self.vehicle, self.params, s)?,
        };
        let dt = t.elapsed().as_secs_f64();
        anyhow::ensure!(res.len() == runs, "batch returned {} results", res.len());
        let evals: f64 = res.iter().map(|r| r.rhs_evaluations as f64).sum();
        Ok((
            runs as f64 / dt,
            dt * 1e9 / evals.max(1.0),
            evals / runs as f64,
        ))
    }
}

/// The step control against fixed steps of the same largest length, alternating A/B three
/// times: both medians and their ratio.
fn compare_step_modes(
    timer: &Timer,
    be: &dyn crate::sim::backend::Backend,
    settings: &crate::sim::SimSettings,
    what: &str,
    spec: Option<&PathBuf>,
    json: bool,
) -> Result<()> {
    use crate::sim::StepMode;
    let runs = timer.params.len();
    let mut fixed = *settings;
    fixed.step.mode = StepMode::Fixed;
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        a.push(timer.time(be, None, settings)?.0);
        b.push(timer.time(be, None, &fixed)?.0);
    }
    let (ma, mb) = (median(&mut a), median(&mut b));
    let v = serde_json::json!({
        "backend": be.kind(), "adapter": be.adapter(), "precision": be.mode(), "runs": runs, "spec": spec, "dt_s": settings.dt,
        "adaptive_trajectories_per_second": a, "fixed_trajectories_per_second": b,
        "adaptive_median": ma, "fixed_median": mb, "ratio_adaptive_over_fixed": ma / mb,
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{} ({}), {what}: step control {:.0} trajectories/s, fixed {} s steps {:.0} \
            trajectories/s (medians of 3, alternating): ratio {:.3}",
            be.name(),
            be.mode(),
            ma,
            settings.dt,
            mb,
            ma / mb
        );
    }
    Ok(())
}

/// The first fixed step of the step-converged answer \[s\] and the most halvings from it
/// (0.02 s down to 0.000625 s).
const CONVERGED_START_DT: f64 = 0.02;
const CONVERGED_HALVINGS: u32 = 5;

/// The runs as set against their step-converged answer (sim::convergence), quantity by
/// quantity: the worst difference, its run and its ratio to the bound.
fn accuracy_against_converged(
    timer: &Timer,
    be: &dyn crate::sim::backend::Backend,
    settings: &crate::sim::SimSettings,
    what: &str,
    json: bool,
) -> Result<()> {
    use crate::sim::convergence::{compare, step_converged, Bound, Ladder};
    let ours = be.run_batch(timer.schedule, timer.vehicle, timer.params, settings)?;
    let mean = |f: &dyn Fn(&crate::sim::RunResult) -> f64| {
        ours.iter().map(f).sum::<f64>() / ours.len().max(1) as f64
    };
    let rhs_ours = mean(&|r| r.rhs_evaluations as f64);
    let (steps_ours, rejected_ours) = (
        mean(&|r| f64::from(r.steps)),
        mean(&|r| f64::from(r.rejected_steps)),
    );
    eprintln!(
        "bench: step-converged answer of {what}: fixed steps from {CONVERGED_START_DT} s, \
         halved until two agree within a tenth of every bound"
    );
    let conv = step_converged(
        be,
        timer.schedule,
        timer.vehicle,
        timer.params,
        settings,
        Ladder {
            start: CONVERGED_START_DT,
            halvings: CONVERGED_HALVINGS,
        },
        &mut |dt, c| {
            let worst = c
                .worst
                .iter()
                .max_by(|a, b| a.max_ratio.total_cmp(&b.max_ratio))
                .map(|w| format!("{} at {:.3} of its bound", w.quantity, w.max_ratio))
                .unwrap_or_default();
            eprintln!(
                "bench:   {dt} s against {} s: {} status differences, worst {worst}",
                2.0 * dt,
                c.status_differs.len()
            );
        },
    )?;
    let c = compare(&ours, &conv.results);
    let mode = match settings.step.mode {
        crate::sim::StepMode::Adaptive => format!("step control, steps <= {} s", settings.dt),
        crate::sim::StepMode::Fixed => format!("fixed {} s steps", settings.dt),
    };
    let v = serde_json::json!({
        "backend": be.kind(), "adapter": be.adapter(), "precision": be.mode(), "runs": timer.params.len(),
        "flown": mode, "rhs_evaluations_per_run": rhs_ours,
        "steps_per_run": steps_ours, "rejected_steps_per_run": rejected_ours,
        "converged_dt_s": conv.dt, "converged_agreed": conv.agreed,
        "converged_rhs_evaluations_per_run": conv.rhs_per_run,
        "converged_last_halving": conv.last_halving,
        "against_converged": c, "within_bounds": c.within(1.0),
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "{} ({}), {what}, {mode}: {rhs_ours:.0} right-hand sides per run ({steps_ours:.1} \
         steps, {rejected_ours:.1} rejected); against the step-converged answer (fixed {} s, \
         {:.0} per run, {}):",
        be.name(),
        be.mode(),
        conv.dt,
        conv.rhs_per_run,
        if conv.agreed {
            "agreeing with its halving within a tenth of every bound"
        } else {
            "NOT converged: the finest step allowed reached first"
        }
    );
    println!(
        "  status: {} of {} runs differ",
        c.status_differs.len(),
        c.runs
    );
    for w in &c.worst {
        let bound = match w.bound {
            Bound::Absolute(e) => format!("{e}"),
            Bound::Relative(e) => format!("{}%", e * 100.0),
        };
        println!(
            "  {:<22} worst |diff| {:<12.4e} (bound {bound}, {:.3} of it{}){}",
            w.quantity,
            w.max_abs_diff,
            w.max_ratio,
            w.run.map(|i| format!(", run {i}")).unwrap_or_default(),
            if w.max_ratio <= 1.0 { "" } else { "  BEYOND" }
        );
    }
    Ok(())
}
