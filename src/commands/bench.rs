//! `ascentmc bench`: closed-loop trajectories per second.

use crate::backend::BackendChoice;
use crate::guidance::{build, ScheduleOptions};
use crate::ocp::{Problem, Reference, SolveSettings};
use anyhow::{Context, Result};
use std::path::PathBuf;

pub fn bench(
    vehicle: Option<PathBuf>,
    choice: BackendChoice,
    runs: usize,
    spec: Option<PathBuf>,
    compare: bool,
    json: bool,
) -> Result<()> {
    use crate::sim::SimSettings;
    anyhow::ensure!(runs > 0, "--runs must be positive");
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
        None => crate::model::VehicleDef::from_option(vehicle.as_deref())?,
    };
    let be = crate::backend::open(choice, &mut |l| eprintln!("{l}"))?;
    eprintln!("bench: solving the reference and gains of {}", def.name);
    let r = Reference::solve(&Problem::of(def), &SolveSettings::default())
        .with_context(|| format!("solving the reference trajectory of {}", def.name))?;
    let g = build(&r, &ScheduleOptions::default())?;
    let mut settings = SimSettings {
        alpha_switch_fraction: def.alpha_switch_fraction,
        gimbal_limit: def.gimbal_limit_deg.to_radians(),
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
    let (all, ns_all) = timer.time(be.as_ref(), None, &settings)?;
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
        println!(
            "{} ({}), {what}, RK4 steps <= {} s under step control: {:.0} trajectories/s, \
             {:.1} ns per right-hand side{}",
            be.name(),
            be.mode(),
            settings.dt,
            all,
            ns_all,
            one.map(|o| format!(
                " ({:.0} trajectories/s, {:.1} ns per right-hand side on one core)",
                o.0, o.1
            ))
            .unwrap_or_default()
        );
        if let Some(((sa, sna), (so, sno))) = scalar {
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
    /// Trajectories per second and wall nanoseconds per right-hand-side evaluation on `b`
    /// (`threads` rayon threads, all by default). Every step attempt, accepted or rejected,
    /// evaluates the law and the vehicle four times: k2, k3, k4 and the derivative at the new
    /// point that is the error estimate's k5 and the next k1.
    fn time(
        &self,
        b: &dyn crate::sim::backend::Backend,
        threads: Option<usize>,
        s: &crate::sim::SimSettings,
    ) -> Result<(f64, f64)> {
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
        let evals: f64 = res
            .iter()
            .map(|r| 4.0 * f64::from(r.steps + r.rejected_steps))
            .sum();
        Ok((runs as f64 / dt, dt * 1e9 / evals.max(1.0)))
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
