//! Step control (src/sim/step.rs, docs/model.md R10): every run is right or flagged. For the Iyy
//! scales of an epsilon study, with the nominal's gains and with gains rebuilt for that
//! inertia, with and without the alpha constraint, `simulate`'s default settings (at the default
//! largest step, 2 s, and at 1.5, 1 and 0.5 s) either give
//! "ok" within issue 23's bounds of the step-converged answer in every quantity it bounds (m_f
//! 0.01 kg, perigee and apogee 1 m, t_f 1 ms, alpha at staging 1e-4 deg, max qbar and max qbar
//! |alpha| 0.05%: sim::convergence::QUANTITIES), or the converged answer's non-ok status; the
//! GPU gives
//! the same statuses and numbers; a campaign with Iyy spread over x0.05..x10 has no silent
//! outliers on either backend; a step budget ends a run that asks for too many steps. The grid's
//! work against precision (`scripts/work_precision.py --grid`) is measured here too (ignored).

mod common;

use ascentmc::guidance::{build, rebuild_for_iyy, GainBuild, ScheduleOptions};
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use ascentmc::sim::convergence::{compare, AGREEMENT};
use ascentmc::sim::{fly, fly_batch, RunParams, RunResult, SimSettings, Status, StepMode};
use std::sync::OnceLock;

/// Issue 23's bounds on m_f \[kg\] and on perigee and apogee \[m\] against the step-converged
/// answer (the converged answer settles in these whatever the runs' status; the grid's "ok" runs
/// are held to every bound of sim::convergence::QUANTITIES). Measured (machine E, the default
/// settings, with the slow loop's node rule, step::NODE_DAMPING): the worst "ok" run in m_f is
/// Iyy x 1 with the constraint, 0.0026 kg (0.26 of the bound), in the orbit Iyy x 100 with
/// rebuilt gains, 0.02 m (before the node rule that run was 0.008 kg off, 0.78 of the bound,
/// by two errors of opposite sign); the worst of every quantity is max |q| at Iyy x 0.3 with
/// rebuilt gains, 0.91 of its bound; alpha at staging 0.15 (Iyy x 30 with the nominal's gains
/// was 3.4 before the slow loop's approach rule, step.rs).
const M_F_BOUND: f64 = 0.01;
const ORBIT_BOUND: f64 = 1.0;

const IYY_SCALES: [f64; 9] = [0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0];

/// The largest steps the grid is held at \[s\]: the default first.
const LARGEST_STEPS: [f64; 4] = [2.0, 1.5, 1.0, 0.5];

fn setup() -> &'static (Reference, GainBuild, Vec<GainBuild>) {
    static S: OnceLock<(Reference, GainBuild, Vec<GainBuild>)> = OnceLock::new();
    S.get_or_init(|| {
        let r =
            Reference::solve(&Problem::default(), &SolveSettings::default()).expect("reference");
        let g = build(&r, &ScheduleOptions::default()).expect("schedule");
        let rebuilt = IYY_SCALES
            .iter()
            .map(|k| rebuild_for_iyy(&r, &g, *k).expect("rebuilt gains"))
            .collect();
        (r, g, rebuilt)
    })
}

/// The step-converged answer: fixed RK4 steps halved from 0.05 s until two in a row agree
/// within a tenth of issue 23's bounds (0.001 kg, 0.1 m, and every other quantity's where both
/// are "ok"); None when they never settle (down to 0.4 ms).
fn converged(g: &GainBuild, r: &Reference, p: &RunParams) -> Option<(RunResult, f64)> {
    let mut s = SimSettings::default();
    s.step.mode = StepMode::Fixed;
    s.step.max_steps = 5_000_000;
    // Plain RK4: no tolerance for the estimate to flag against (the refinement decides).
    s.step.atol = [f64::INFINITY; 7];
    let mut dt = 0.05;
    s.dt = dt;
    let mut prev = fly(&g.schedule, &r.problem.vehicle, p, &s, None);
    while dt > 4e-4 {
        dt /= 2.0;
        s.dt = dt;
        let next = fly(&g.schedule, &r.problem.vehicle, p, &s, None);
        // m_f and the orbit whatever the status (a run flagged at both steps can still be
        // unresolved), every quantity of issue 23 where both are "ok".
        let settled = next.status == prev.status
            && (next.m_f - prev.m_f).abs() < AGREEMENT * M_F_BOUND
            && (next.perigee_alt - prev.perigee_alt).abs() < AGREEMENT * ORBIT_BOUND
            && (next.apogee_alt - prev.apogee_alt).abs() < AGREEMENT * ORBIT_BOUND
            && compare(&[next], &[prev]).within(AGREEMENT);
        if settled {
            return Some((next, dt));
        }
        prev = next;
    }
    None
}

/// The grid's 36 runs: each Iyy scale with the nominal's gains and with gains rebuilt for it,
/// without and with the alpha constraint (the gains' name with each).
fn grid() -> Vec<(&'static str, &'static GainBuild, RunParams)> {
    let (_, g, rebuilt) = setup();
    let mut runs = Vec::new();
    for (k, &iyy) in IYY_SCALES.iter().enumerate() {
        for (gname, gains) in [("nominal gains", g), ("rebuilt gains", &rebuilt[k])] {
            for alpha in [false, true] {
                let p = RunParams {
                    iyy_scale: iyy,
                    alpha_constraint: alpha,
                    ..RunParams::default()
                };
                runs.push((gname, gains, p));
            }
        }
    }
    runs
}

#[test]
fn every_run_of_the_epsilon_grid_is_right_or_flagged() {
    let (r, _, _) = setup();
    assert_eq!(
        LARGEST_STEPS[0],
        SimSettings::default().dt,
        "the default first"
    );
    let mut flagged = 0;
    let mut beyond = vec![];
    let runs = grid();
    for &(gname, gains, p) in &runs {
        let (iyy, alpha) = (p.iyy_scale, p.alpha_constraint);
        let c = converged(gains, r, &p);
        // The default, and largest steps below it: a shorter step must not be less right (the
        // schedule's nodes crossed at 0.5, 1 and 1.5 s left one off-design run each beyond a
        // bound before the slow loop's node rule, step::NODE_DAMPING).
        for dt in LARGEST_STEPS {
            let s = SimSettings {
                dt,
                ..SimSettings::default()
            };
            let a = fly(&gains.schedule, &r.problem.vehicle, &p, &s, None);
            let line = format!(
                "Iyy x {iyy:<5} {gname}, alpha constraint {alpha:<5}, dt {dt:<3}: {:<16} m_f \
                    {:>10.2} kg, {:>6} steps ({} rejected)",
                a.status.name(),
                a.m_f,
                a.steps,
                a.rejected_steps
            );
            match &c {
                Some((c, dt)) => println!(
                    "{line}; converged ({} at dt {dt}) {:>10.2} kg: d m_f {:+.3} kg, d perigee \
                        {:+.2} m, d apogee {:+.2} m",
                    c.status.name(),
                    c.m_f,
                    a.m_f - c.m_f,
                    a.perigee_alt - c.perigee_alt,
                    a.apogee_alt - c.apogee_alt
                ),
                None => println!("{line}; fixed steps never settle"),
            }
            if a.status != Status::Ok {
                // Flagged: the converged answer (where fixed steps settle) says the same.
                if let Some((c, _)) = &c {
                    assert_eq!(
                        a.status, c.status,
                        "{line}: the converged run is {:?}",
                        c.status
                    );
                }
                flagged += 1;
                continue;
            }
            let (c, _) = c
                .as_ref()
                .unwrap_or_else(|| panic!("{line}: 'ok' where fixed steps never converge"));
            assert_eq!(
                c.status,
                Status::Ok,
                "{line}: 'ok' where the converged run is {:?}",
                c.status
            );
            let cmp = compare(&[a], std::slice::from_ref(c));
            let fr: Vec<String> = cmp
                .worst
                .iter()
                .map(|w| format!("{} {:.3}", w.quantity, w.max_ratio))
                .collect();
            println!("    of the bounds: {}", fr.join(", "));
            for w in &cmp.worst {
                if w.max_ratio > 1.0 {
                    beyond.push(format!(
                        "{line}: {} at {:.3} of its bound",
                        w.quantity, w.max_ratio
                    ));
                }
            }
        }
    }
    println!("{}", beyond.join("\n"));
    println!(
        "{flagged} of {} flights flagged non-ok",
        runs.len() * LARGEST_STEPS.len()
    );
    assert!(beyond.is_empty(), "beyond the bounds");
}

/// Work against precision on the grid (docs/performance.md, drawn by `scripts/work_precision.py
/// --grid`): the grid flown at each `[integration]` table of ASCENTMC_WORK_PRECISION (a JSON
/// list of {"label": ..., "integration": {...}}, the keys of a spec's table), one line
/// `WORK_PRECISION {json}` each: the right-hand sides per run (mean and median over the 36)
/// and, against the step-converged answer, the worst difference of every quantity over the
/// runs "ok" in both with the runs whose status differs (sim::convergence::compare). Runs whose
/// fixed steps never settle are left out of the comparison (and counted).
#[test]
#[ignore = "a measurement: scripts/work_precision.py --grid"]
fn work_against_precision_on_the_grid() {
    use ascentmc::campaign::definition::spec::Integration;
    use rayon::prelude::*;
    #[derive(serde::Deserialize)]
    struct Table {
        label: String,
        integration: Integration,
    }
    let tables: Vec<Table> = serde_json::from_str(
        &std::env::var("ASCENTMC_WORK_PRECISION")
            .expect("ASCENTMC_WORK_PRECISION: the [integration] tables to fly, as JSON"),
    )
    .expect("ASCENTMC_WORK_PRECISION: a JSON list of {\"label\", \"integration\"}");
    let (r, _, _) = setup();
    let runs = grid();
    let names: Vec<String> = runs
        .iter()
        .map(|(gname, _, p)| {
            format!(
                "Iyy x {}, {gname}, alpha constraint {}",
                p.iyy_scale, p.alpha_constraint
            )
        })
        .collect();
    let fly_all = |s: &SimSettings| -> Vec<RunResult> {
        runs.par_iter()
            .map(|(_, gains, p)| fly(&gains.schedule, &r.problem.vehicle, p, s, None))
            .collect()
    };
    let truth: Vec<Option<RunResult>> = runs
        .par_iter()
        .map(|(_, gains, p)| converged(gains, r, p).map(|(c, _)| c))
        .collect();
    let settled: Vec<usize> = (0..runs.len()).filter(|&i| truth[i].is_some()).collect();
    let truth: Vec<RunResult> = settled.iter().filter_map(|&i| truth[i]).collect();
    for t in &tables {
        let mut s = SimSettings::default();
        t.integration.apply(&mut s);
        let ours = fly_all(&s);
        let mut rhs: Vec<f64> = ours.iter().map(|o| o.rhs_evaluations as f64).collect();
        rhs.sort_by(f64::total_cmp);
        let mean = rhs.iter().sum::<f64>() / rhs.len() as f64;
        let median = 0.5 * (rhs[rhs.len() / 2 - 1] + rhs[rhs.len() / 2]);
        let kept: Vec<RunResult> = settled.iter().map(|&i| ours[i]).collect();
        let cmp = compare(&kept, &truth);
        // Each quantity's worst run by name.
        let worst: serde_json::Map<String, serde_json::Value> = cmp
            .worst
            .iter()
            .filter_map(|w| {
                Some((
                    w.quantity.to_string(),
                    names[settled[w.run?]].clone().into(),
                ))
            })
            .collect();
        let line = serde_json::json!({
            "label": t.label,
            "dt": t.integration.dt,
            "runs": runs.len(),
            "rhs_evaluations_per_run": mean,
            "rhs_evaluations_median": median,
            "never_settle": (0..runs.len())
                .filter(|i| !settled.contains(i))
                .map(|i| names[i].clone())
                .collect::<Vec<_>>(),
            "status_differs": cmp.status_differs.iter().map(|&i| names[settled[i]].clone()).collect::<Vec<_>>(),
            "worst_run": worst,
            "against_converged": cmp,
        });
        println!("WORK_PRECISION {line}");
    }
}

/// The epsilon grid flown on the GPU (f64 state where the adapter has it) gives the CPU's
/// statuses and, for runs that reach orbit, its numbers within the parity tolerances of
/// tests/gpu_parity.rs.
#[test]
fn the_gpu_flies_the_epsilon_grid_like_the_cpu() {
    let Some(ctx) = common::gpu_context() else {
        return;
    };
    let eng = ascentmc::gpu::engine::GpuEngine::new(ctx).expect("engine");
    let f64_mode = eng.precision == ascentmc::gpu::engine::Precision::F64;
    let (r, g, rebuilt) = setup();
    let s = SimSettings::default();
    let mut n = 0;
    for (k, &iyy) in IYY_SCALES.iter().enumerate() {
        for gains in [g, &rebuilt[k]] {
            let params: Vec<RunParams> = [false, true]
                .iter()
                .map(|&a| RunParams {
                    iyy_scale: iyy,
                    alpha_constraint: a,
                    ..RunParams::default()
                })
                .collect();
            let cpu = fly_batch(&gains.schedule, &r.problem.vehicle, &params, &s);
            let gpu = eng
                .run_batch(&gains.schedule, &r.problem.vehicle, &params, &s)
                .expect("GPU batch");
            for (p, (a, b)) in params.iter().zip(cpu.iter().zip(&gpu)) {
                assert_eq!(
                    a.status, b.status,
                    "Iyy x {iyy}, alpha {}: cpu {:?}, gpu {:?}",
                    p.alpha_constraint, a.status, b.status
                );
                n += 1;
                if a.status != Status::Ok {
                    continue;
                }
                let (tol_m, tol_kg) = if f64_mode { (8e-3, 0.01) } else { (15.0, 1.2) };
                let (dp, da, dm) = (
                    (a.perigee_alt - b.perigee_alt).abs(),
                    (a.apogee_alt - b.apogee_alt).abs(),
                    (a.m_f - b.m_f).abs(),
                );
                println!(
                    "Iyy x {iyy:<5} alpha {:<5}: {:>6} / {:>6} steps, |d perigee| {dp:.2e} m, \
                    |d apogee| {da:.2e} m, |d m_f| {dm:.2e} kg",
                    p.alpha_constraint, a.steps, b.steps
                );
                assert!(
                    dp <= tol_m && da <= tol_m && dm <= tol_kg,
                    "Iyy x {iyy}: {dp} m, {da} m, {dm} kg"
                );
            }
        }
    }
    assert_eq!(n, 36);
}

/// A campaign with iyy_scale uniform over -0.95..+9 (Iyy x 0.05..x10, the nominal's gains),
/// on the CPU and on the GPU: every run either is flagged or agrees within 90 g and 3 cm with
/// the same run flown at half the step, half the pitch-mode bound and a tenth of the
/// tolerances; the two backends give the same statuses.
#[test]
fn a_campaign_over_a_wide_inertia_spread_has_no_silent_outliers() {
    use ascentmc::campaign::analysis::report::read_runs;
    use ascentmc::campaign::{run, CampaignOptions};
    let dir = std::env::temp_dir().join(format!("ascentmc-step-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("spec.toml");
    std::fs::write(
        &spec,
        "name = \"wide_iyy\"\nruns = 48\nseed = 5\nbackend = \"cpu\"\nalpha_constraint = \
            true\nchunk = 16\n[dispersions]\niyy_scale = { dist = \"uniform\", lo = -0.95, hi = \
            9.0 }\ncd_scale = { dist = \"normal\", sigma = 0.05 }\n",
    )
    .unwrap();
    let cache = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("schedule-cache");
    let gpu_ok = ascentmc::gpu::GpuContext::new().is_ok();
    if !gpu_ok && common::gpu_required() {
        panic!("ASCENTMC_REQUIRE_GPU=1 but no GPU");
    }
    let backends: Vec<ascentmc::backend::BackendChoice> = if gpu_ok {
        vec![
            ascentmc::backend::BackendChoice::Cpu,
            ascentmc::backend::BackendChoice::Gpu,
        ]
    } else {
        vec![ascentmc::backend::BackendChoice::Cpu]
    };
    let (r, g, _) = setup();
    let spec_v = ascentmc::campaign::Spec::load(&spec).unwrap();
    let params: Vec<RunParams> = (0..48)
        .map(|i| ascentmc::campaign::definition::sampling::run(&spec_v, i).1)
        .collect();
    let mut tight = spec_v.sim_settings();
    tight.dt /= 2.0;
    tight.step.stiffness_factor /= 2.0;
    for a in tight.step.atol.iter_mut() {
        *a /= 10.0;
    }
    let truth = fly_batch(&g.schedule, &r.problem.vehicle, &params, &tight);
    let mut statuses = Vec::new();
    for be in backends {
        let out = dir.join(format!("{be:?}"));
        let o = run(
            &spec,
            &CampaignOptions {
                out: Some(out.clone()),
                cache: Some(cache.clone()),
                backend: Some(be),
                ..Default::default()
            },
        )
        .expect("campaign");
        assert!(o.complete);
        let t = read_runs(&out).expect("parts");
        let (flagged, dm, dp) = against_the_tight_runs(&format!("{be:?}"), &t, &truth);
        println!(
            "{be:?}: {} runs, {flagged} flagged, the rest within {dm:.3e} kg and {dp:.3e} m of the \
             tight run",
            t.rows()
        );
        // Measured: 9.1e-3 kg and 1.34e-2 m on the CPU, 1.39e-2 kg and 1.36e-2 m on the GPU
        // (f32 transcendentals; 7.4e-3 and 1.19e-2 kg before the slow loop's approach rule,
        // step.rs); m_f held at about 6x. The orbit's bound was 6 mm (10x the
        // 0.53 mm of issue 23's first part) until the final stretch's rule (step.rs) moved the
        // worst run to 13.5 mm; against the step-converged answer that run is 10.4 mm off,
        // 0.010 of issue 23's 1 m (`bench --accuracy` on this spec). Held at about 2x.
        assert!(
            dm <= 0.09 && dp <= 0.03,
            "{be:?}: {dm} kg, {dp} m from the tight runs"
        );
        statuses.push(statuses_by_run(&t));
    }
    if statuses.len() == 2 {
        assert_eq!(
            statuses[0], statuses[1],
            "CPU and GPU campaigns give different statuses"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every "ok" run of a campaign table against the same run flown at tight settings: it must be
/// "ok" there too. Returns the number flagged (not "ok") and the worst |d m_f| (kg) and
/// |d perigee|, |d apogee| (m) of the rest.
fn against_the_tight_runs(
    be: &str,
    t: &ascentmc::output::Table,
    truth: &[ascentmc::sim::RunResult],
) -> (usize, f64, f64) {
    let st = statuses(t);
    let mf = t.f64("m_f_kg").unwrap();
    let hp = t.f64("perigee_km").unwrap();
    let ha = t.f64("apogee_km").unwrap();
    let iyy = t.f64("iyy_scale").unwrap();
    let id = t.f64("run_id").unwrap();
    let (mut flagged, mut dm, mut dp) = (0, 0.0f64, 0.0f64);
    for k in 0..st.len() {
        let i = id[k] as usize;
        let tr = &truth[i];
        if st[k] != "ok" {
            flagged += 1;
            continue;
        }
        assert_eq!(
            tr.status,
            Status::Ok,
            "{be} run {i} (Iyy x {:.3}): ok, but {:?} at the tight settings",
            1.0 + iyy[k],
            tr.status
        );
        dm = dm.max((mf[k] - tr.m_f).abs());
        dp = dp
            .max((hp[k] * 1e3 - tr.perigee_alt).abs())
            .max((ha[k] * 1e3 - tr.apogee_alt).abs());
    }
    (flagged, dm, dp)
}

fn statuses(t: &ascentmc::output::Table) -> Vec<String> {
    match t.get("status") {
        Some(ascentmc::output::Column::Str(v)) => v.clone(),
        _ => panic!("no status column"),
    }
}

/// (run id, status), sorted by run id.
fn statuses_by_run(t: &ascentmc::output::Table) -> Vec<(i64, String)> {
    let id = t.f64("run_id").unwrap();
    let mut by_id: Vec<(i64, String)> = id.iter().map(|x| *x as i64).zip(statuses(t)).collect();
    by_id.sort();
    by_id
}

#[test]
fn a_run_past_its_step_budget_ends_step_unresolved() {
    let (r, g, _) = setup();
    let mut s = SimSettings::default();
    s.step.max_steps = 500;
    let a = fly(
        &g.schedule,
        &r.problem.vehicle,
        &RunParams::default(),
        &s,
        None,
    );
    assert_eq!(a.status, Status::StepUnresolved);
    assert_eq!(a.steps + a.rejected_steps, 500);
    // A fixed step that cannot reach orbit within the budget is flagged the same way.
    s.step.mode = StepMode::Fixed;
    s.dt = 0.001;
    s.step.max_steps = 100_000;
    let b = fly(
        &g.schedule,
        &r.problem.vehicle,
        &RunParams::default(),
        &s,
        None,
    );
    assert_eq!(b.status, Status::StepUnresolved);
}

#[test]
fn the_fixed_step_that_was_silently_wrong_is_now_caught_by_the_estimate() {
    // Iyy x 0.1 with the nominal's gains, alpha constraint: fixed 0.1 s steps gave "ok" 600 kg
    // off (the report). The step control's estimate on that step is far above 1. The
    // paper's law, as R10's independent check flew it.
    let (r, g, _) = setup();
    let p = RunParams {
        iyy_scale: 0.1,
        alpha_constraint: true,
        ..RunParams::default()
    };
    let mut paper = SimSettings::default();
    paper.law.unlimited_attitude = true;
    let a = fly(&g.schedule, &r.problem.vehicle, &p, &paper, None);
    let mut fx = SimSettings { dt: 0.1, ..paper };
    fx.step.mode = StepMode::Fixed;
    let b = fly(&g.schedule, &r.problem.vehicle, &p, &fx, None);
    println!(
        "adaptive: {:?} {:.2} kg in {} steps ({} rejected); fixed 0.1 s: {:?} {:.2} kg, error norm \
            up to {:.1}",
        a.status, a.m_f, a.steps, a.rejected_steps, b.status, b.m_f, b.max_error_norm
    );
    assert_eq!(a.status, Status::Ok);
    // docs/model.md R10: the independent check converges to 149 816.58 kg.
    assert!((a.m_f - 149_816.58).abs() < 0.05, "{}", a.m_f);
    assert!(
        b.max_error_norm > 10.0,
        "the estimate must flag the fixed 0.1 s step ({})",
        b.max_error_norm
    );
    assert_eq!(
        b.status,
        Status::StepUnresolved,
        "a fixed step above the error bound is not 'ok'"
    );
    assert!(
        a.max_error_norm <= 1.0 && a.steps > 2 * 2400,
        "the step control takes shorter steps here ({} steps)",
        a.steps
    );
}
