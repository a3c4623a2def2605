//! The ascentmc command line (thin: the work is in the library).

use anyhow::{Context, Result};
use ascentmc::backend::BackendChoice;
use ascentmc::guidance::inner::Variant;
use ascentmc::guidance::{build, ScheduleOptions};
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "ascentmc",
    version,
    about = "Monte Carlo dispersion engine for booster ascent guidance with pitch dynamics"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve the reduced optimal ascent (the reference trajectory) from scratch.
    Reference {
        /// Output folder for summary.json and reference.parquet.
        #[arg(long, default_value = "results/reference")]
        out: PathBuf,
        /// RK4 step of the shooting arcs [s].
        #[arg(long, default_value_t = SolveSettings::default().dt)]
        dt: f64,
        /// Shooting arcs before staging.
        #[arg(long, default_value_t = SolveSettings::default().n1)]
        arcs1: usize,
        /// Shooting arcs after staging.
        #[arg(long, default_value_t = SolveSettings::default().n2)]
        arcs2: usize,
        /// Inner-gain variant of the schedule (docs/model.md R6): paper or consistent.
        #[arg(long, value_enum, default_value_t = Variant::Paper)]
        variant: Variant,
        /// Iyy scale the inner gains are built for (epsilon studies).
        #[arg(long, default_value_t = 1.0)]
        iyy_scale: f64,
        /// Skip the SVG figures.
        #[arg(long)]
        no_plots: bool,
        /// Print the summary as JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Fly one closed-loop run (7-state, combined feedback law) and print its terminal summary.
    #[command(allow_negative_numbers = true)]
    Simulate(SimulateArgs),
    /// Tables 4.1 and 7.1-7.4 flown again, next to the paper's printed values.
    Paper {
        /// Print {"rows": [...]} as JSON.
        #[arg(long)]
        json: bool,
        /// Write the comparison figures (SVG) into this folder.
        #[arg(long)]
        plots: Option<PathBuf>,
        /// Inner-gain variant (the paper's tables were flown with `paper`).
        #[arg(long, value_enum, default_value_t = Variant::Paper)]
        variant: Variant,
        /// Fraction of the stage-1 propellant burnt at the alpha switch (docs/model.md: 0.95).
        #[arg(long, default_value_t = ascentmc::model::constants::ALPHA_SWITCH_FRACTION)]
        alpha_switch_fraction: f64,
        /// Gimbal limit |beta| [deg], or "none" (docs/model.md R9).
        #[arg(long, default_value = "10", value_parser = parse_gimbal_limit)]
        gimbal_limit_deg: f64,
    },
    /// Closed-loop throughput: trajectories per second.
    Bench {
        /// Backend: auto, gpu or cpu.
        #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
        backend: BackendChoice,
        /// Number of dispersed runs.
        #[arg(long, default_value_t = 2000)]
        runs: usize,
        /// Fly the first --runs runs of this campaign spec instead of the built-in +-1% set.
        #[arg(long)]
        spec: Option<PathBuf>,
        /// Time the step control against fixed 0.2 s steps (the integrator before it),
        /// alternating A/B three times, and print both medians and their ratio.
        #[arg(long)]
        compare_step_modes: bool,
        /// Print the result as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Run a dispersion campaign from a spec (dispersions/*.toml).
    Campaign {
        /// The campaign spec.
        spec: PathBuf,
        /// Override the spec's backend.
        #[arg(long, value_enum)]
        backend: Option<BackendChoice>,
        /// Override the spec's number of runs.
        #[arg(long)]
        runs: Option<usize>,
        /// Output folder (default results/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only shard I of N (I/N, 0-based): chunk c belongs to shard c mod N; `slurm`:
        /// the shard of this Slurm array task (SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT).
        #[arg(long, value_parser = parse_shard_arg)]
        shard: Option<ShardArg>,
        /// Finish an interrupted campaign in --out (completed parts are kept).
        #[arg(long)]
        resume: bool,
        /// Do not write the report even if this process completes the campaign (a dependent
        /// job or a later `ascentmc report` does).
        #[arg(long)]
        no_report: bool,
    },
    /// Submit a campaign to Slurm: a job array of --tasks shards and a report job after it.
    Submit {
        /// The campaign spec.
        spec: PathBuf,
        /// Slurm is the scheduler (the only one supported).
        #[arg(long, required = true)]
        slurm: bool,
        /// Array tasks (shards).
        #[arg(long)]
        tasks: usize,
        /// Output folder on the shared filesystem (default results/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Slurm partition.
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per task (Slurm's format, e.g. 01:00:00).
        #[arg(long)]
        time: Option<String>,
        /// GPUs per task (asks for --gres=gpu:K).
        #[arg(long)]
        gpus_per_task: Option<usize>,
        /// CPUs per task (rayon is sized from it on the node) [default: 1].
        #[arg(long)]
        cpus_per_task: Option<usize>,
        /// Override the spec's backend on the nodes.
        #[arg(long, value_enum)]
        backend: Option<BackendChoice>,
        /// Submit the array held (start it with `scontrol release ID`).
        #[arg(long)]
        hold: bool,
        /// Print the scripts and the sbatch commands; submit and write nothing.
        #[arg(long)]
        dry_run: bool,
    },
    /// Statistics and plots from a campaign's Parquet parts.
    Report {
        /// The campaign output folder.
        dir: PathBuf,
        /// Report an unfinished campaign's runs so far (the report says how many of how many).
        #[arg(long)]
        partial: bool,
    },
    /// Two campaigns side by side: their statistics and the differences with intervals.
    Compare {
        /// Campaign folder A (a single campaign or one sweep point's folder).
        a: PathBuf,
        /// Campaign folder B.
        b: PathBuf,
        /// Output folder for compare.md, compare.html and figures [default: results/compare-A-vs-B].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Which chunks of a campaign folder are done, missing, damaged or in flight, per shard.
    Status {
        /// The campaign output folder.
        dir: PathBuf,
        /// Group the chunks by the shards of an N-way split (chunk c belongs to shard c mod N).
        #[arg(long, default_value_t = 1)]
        shards: usize,
        /// Print the chunk states as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print the GPU adapter wgpu finds (or why none).
    Adapter,
}

/// A gimbal limit in degrees (0 < limit <= 90) or "none"; returns radians (infinity for none).
fn parse_gimbal_limit(s: &str) -> std::result::Result<f64, String> {
    ascentmc::sim::parse_gimbal_limit_deg(s)
}

/// `--shard`: I/N, or `slurm` (from the job array's variables, read when the campaign starts).
#[derive(Clone, Copy, Debug)]
enum ShardArg {
    Fixed(usize, usize),
    Slurm,
}

fn parse_shard_arg(s: &str) -> std::result::Result<ShardArg, String> {
    if s.trim() == "slurm" {
        return Ok(ShardArg::Slurm);
    }
    parse_shard(s).map(|(i, n)| ShardArg::Fixed(i, n))
}

fn parse_shard(s: &str) -> std::result::Result<(usize, usize), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("--shard wants I/N, got '{s}'"))?;
    let i: usize = i
        .trim()
        .parse()
        .map_err(|_| format!("--shard: '{i}' is not a number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("--shard: '{n}' is not a number"))?;
    if n == 0 || i >= n {
        return Err(format!("--shard {i}/{n}: need 0 <= I < N"));
    }
    Ok((i, n))
}

#[derive(clap::Args)]
struct SimulateArgs {
    /// Initial altitude above Re [km] (default: the paper's 0.893 km).
    #[arg(long)]
    h0_km: Option<f64>,
    /// Initial speed [m/s].
    #[arg(long)]
    v0: Option<f64>,
    /// Initial flight-path angle [deg].
    #[arg(long)]
    gamma0_deg: Option<f64>,
    /// Initial pitch angle [deg] (default: gamma0, alpha0 = 0).
    #[arg(long)]
    theta0_deg: Option<f64>,
    /// Initial pitch rate [deg/s] (default: -V0 cos(gamma0)/r0, docs/model.md R8).
    #[arg(long)]
    q0_degps: Option<f64>,
    /// Initial mass [kg].
    #[arg(long)]
    m0: Option<f64>,
    /// True vehicle's Iyy against the nominal the gains were built for.
    #[arg(long, default_value_t = 1.0)]
    iyy_scale: f64,
    /// Rebuild the inner gains for this Iyy scale (epsilon studies; default: the nominal's).
    #[arg(long, default_value_t = 1.0)]
    gains_iyy_scale: f64,
    /// Factor on C_L of the true vehicle (1 = nominal; unlike the spec's cl_scale, a factor, not a deviation).
    #[arg(long, default_value_t = 1.0)]
    cl_scale: f64,
    /// Factor on C_D of the true vehicle (1 = nominal).
    #[arg(long, default_value_t = 1.0)]
    cd_scale: f64,
    /// Factor on C_M of the true vehicle (1 = nominal).
    #[arg(long, default_value_t = 1.0)]
    cm_scale: f64,
    /// One scale on C_L, C_D and C_M together (multiplies the three above).
    #[arg(long, default_value_t = 1.0)]
    aero_scale: f64,
    /// Factor on atmospheric density (1 = nominal, 0 = vacuum).
    #[arg(long, default_value_t = 1.0)]
    density_scale: f64,
    /// Factor on vacuum thrust (mass flow follows at fixed exhaust velocity).
    #[arg(long, default_value_t = 1.0)]
    thrust_scale: f64,
    /// Factor on the exhaust velocity (mass flow = N Tvac / c).
    #[arg(long, default_value_t = 1.0)]
    exhaust_velocity_scale: f64,
    /// Switch the commanded pitch to gamma at 95% of the stage-1 burn (alpha = 0 at staging).
    #[arg(long)]
    alpha_constraint: bool,
    /// Track the reference's pitch rate instead of q_ref = 0 (beyond the paper).
    #[arg(long)]
    pitch_rate_reference: bool,
    /// Diagnostic: fly without the neighboring-optimal (outer-loop) corrections.
    #[arg(long)]
    no_outer_loop: bool,
    /// Fraction of the stage-1 propellant burnt at the alpha switch (docs/model.md: 0.95).
    #[arg(long, default_value_t = ascentmc::model::constants::ALPHA_SWITCH_FRACTION)]
    alpha_switch_fraction: f64,
    /// Largest RK4 step [s] (the step control takes shorter ones where needed), 1e-3..2.
    #[arg(long, default_value_t = ascentmc::sim::SimSettings::default().dt)]
    dt: f64,
    /// Step control: adaptive (pitch-mode bound and error check) or fixed (exactly --dt).
    #[arg(long, value_enum, default_value_t = ascentmc::sim::StepMode::Adaptive)]
    step_mode: ascentmc::sim::StepMode,
    /// Step budget of the run: past it the run ends with status step_unresolved.
    #[arg(long, default_value_t = ascentmc::sim::StepControl::default().max_steps)]
    max_steps: u32,
    /// Gimbal limit |beta| [deg], or "none" (docs/model.md R9: the paper states none).
    #[arg(long, default_value = "10", value_parser = parse_gimbal_limit)]
    gimbal_limit_deg: f64,
    /// Inner-gain variant (docs/model.md R6): paper (printed B_beta) or consistent.
    #[arg(long, value_enum, default_value_t = Variant::Paper)]
    variant: Variant,
    /// Write the time history to this Parquet file.
    #[arg(long)]
    history: Option<PathBuf>,
    /// Print the terminal summary as JSON.
    #[arg(long)]
    json: bool,
}

fn main() {
    ascentmc::campaign::slurm::size_rayon_from_env();
    if let Err(e) = run() {
        eprintln!("error: {}", error_chain(&e));
        std::process::exit(1);
    }
}

/// The error and its causes, each said once ("a: b: c"; a cause whose text its parent already
/// holds is not repeated).
fn error_chain(e: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for c in e.chain() {
        let s = c.to_string();
        if parts.last().map(|p| p.contains(&s)).unwrap_or(false) {
            continue;
        }
        parts.push(s);
    }
    parts.join(": ")
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Reference {
            out,
            dt,
            arcs1,
            arcs2,
            variant,
            iyy_scale,
            no_plots,
            json,
        } => reference(out, dt, arcs1, arcs2, variant, iyy_scale, !no_plots, json),
        Command::Simulate(a) => simulate(a),
        Command::Paper {
            json,
            plots,
            variant,
            alpha_switch_fraction,
            gimbal_limit_deg,
        } => paper(
            json,
            plots,
            variant,
            alpha_switch_fraction,
            gimbal_limit_deg,
        ),
        Command::Bench {
            backend,
            runs,
            spec,
            compare_step_modes,
            json,
        } => bench(backend, runs, spec, compare_step_modes, json),
        Command::Campaign {
            spec,
            backend,
            runs,
            out,
            shard,
            resume,
            no_report,
        } => {
            let (shard, skip_report) = match shard {
                None => (None, no_report),
                Some(ShardArg::Fixed(i, n)) => (Some((i, n)), no_report),
                // An array task never writes the report: the dependent job does.
                Some(ShardArg::Slurm) => (
                    Some(
                        ascentmc::campaign::slurm::shard_from_env(&|k| std::env::var(k).ok())
                            .map_err(anyhow::Error::msg)?,
                    ),
                    true,
                ),
            };
            let opts = ascentmc::campaign::CampaignOptions {
                backend,
                runs,
                out,
                shard,
                resume,
                progress: true,
                skip_report,
                ..Default::default()
            };
            let o = ascentmc::campaign::run(&spec, &opts)?;
            println!(
                "campaign {}: {} chunks run ({} of them damaged parts run again), {} already there, on {} in {:.1} s{}",
                o.out.display(),
                o.chunks_run,
                o.chunks_repaired,
                o.chunks_skipped,
                o.backend,
                o.seconds,
                match (o.complete, skip_report, shard) {
                    (true, false, _) => format!(
                        "; report: {0}/report.html and {0}/report.md",
                        o.out.display()
                    ),
                    (true, true, _) => format!(
                        "; complete, the report is left to `ascentmc report {}`",
                        o.out.display()
                    ),
                    (false, _, Some((i, n))) => format!(
                        " (shard {i}/{n} done; the campaign is complete when every shard is: `ascentmc status {} --shards {n}`)",
                        o.out.display()
                    ),
                    (false, _, None) => " (incomplete: --resume to finish)".to_string(),
                }
            );
            if o.complete && !skip_report {
                // The verdict table and the success line.
                if let Ok(md) = std::fs::read_to_string(o.out.join("report.md")) {
                    let lines: Vec<&str> = md.lines().collect();
                    let from = lines.iter().position(|l| l.starts_with("| requirement"));
                    let to = lines.iter().position(|l| l.starts_with("## Orbit"));
                    if let (Some(a), Some(b)) = (from, to) {
                        for l in &lines[a..b] {
                            if !l.is_empty() {
                                println!("  {l}");
                            }
                        }
                    }
                }
            }
            Ok(())
        }
        Command::Submit {
            spec,
            slurm: _,
            tasks,
            out,
            partition,
            time,
            gpus_per_task,
            cpus_per_task,
            backend,
            hold,
            dry_run,
        } => submit(
            &spec,
            out,
            &ascentmc::campaign::slurm::SubmitOptions {
                tasks,
                partition,
                time,
                gpus_per_task,
                cpus_per_task,
                backend,
                hold,
            },
            dry_run,
        ),
        Command::Report { dir, partial } => {
            ascentmc::campaign::report::write_report(&dir, partial).map_err(anyhow::Error::msg)?;
            println!(
                "wrote {0}/report.md, {0}/report.html and {0}/summary.json",
                dir.display()
            );
            Ok(())
        }
        Command::Compare { a, b, out } => {
            let name = |p: &std::path::Path| {
                p.file_name()
                    .map(|s| s.to_string_lossy().to_string())
                    .unwrap_or_default()
            };
            let out = out.unwrap_or_else(|| {
                PathBuf::from("results").join(format!("compare-{}-vs-{}", name(&a), name(&b)))
            });
            ascentmc::campaign::compare::compare(&a, &b, &out).map_err(anyhow::Error::msg)?;
            println!("wrote {0}/compare.md and {0}/compare.html", out.display());
            Ok(())
        }
        Command::Status { dir, shards, json } => status(&dir, shards, json),
        Command::Adapter => match ascentmc::gpu::GpuContext::new() {
            Ok(ctx) => {
                println!("{}", ctx.adapter_line());
                Ok(())
            }
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(2);
            }
        },
    }
}

#[allow(clippy::too_many_arguments)]
fn reference(
    out: PathBuf,
    dt: f64,
    arcs1: usize,
    arcs2: usize,
    variant: Variant,
    iyy_scale: f64,
    plots: bool,
    json: bool,
) -> Result<()> {
    anyhow::ensure!(dt > 0.0 && dt <= 5.0, "--dt must be in (0, 5] s, got {dt}");
    anyhow::ensure!(
        arcs1 >= 1 && arcs2 >= 1,
        "--arcs1 and --arcs2 must be at least 1"
    );
    anyhow::ensure!(
        iyy_scale > 0.0 && iyy_scale.is_finite(),
        "--iyy-scale must be positive, got {iyy_scale}"
    );
    let settings = SolveSettings {
        dt,
        n1: arcs1,
        n2: arcs2,
        ..SolveSettings::default()
    };
    let r = Reference::solve(&Problem::default(), &settings)
        .context("solving the reference trajectory")?;
    let opts = ScheduleOptions {
        variant,
        iyy_scale,
        ..ScheduleOptions::default()
    };
    let g = build(&r, &opts).context("building the gain schedule")?;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let s = r.summary();
    let check = r.reintegration_check();
    let mut v = serde_json::to_value(&s)?;
    v["reintegration_check"] = serde_json::json!({
        "final_dr_m": check[0], "final_dv_mps": check[1], "final_dgamma_rad": check[2], "final_dm_kg": check[3],
        "method": "dimensional reduced equations, controls interpolated (cubic Hermite), Dormand-Prince 5(4) rtol 1e-11"
    });
    v["settings"] = serde_json::to_value(settings)?;
    v["start"] = serde_json::to_value(&r.start_log)?;
    let [pf, pb, cf, cb] = g.inner.headline();
    v["k_btheta_t0"] = pf.k_btheta.into();
    v["k_bq_t0"] = pf.k_bq.into();
    v["k_btheta_stage_bwd"] = pb.k_btheta.into();
    v["k_bq_stage_bwd"] = pb.k_bq.into();
    v["k_btheta_t0_consistent"] = cf.k_btheta.into();
    v["k_bq_t0_consistent"] = cf.k_bq.into();
    v["k_btheta_stage_bwd_consistent"] = cb.k_btheta.into();
    v["k_bq_stage_bwd_consistent"] = cb.k_bq.into();
    v["schedule_variant"] = serde_json::to_value(variant)?;
    v["schedule_iyy_scale"] = iyy_scale.into();
    v["schedule_build_seconds"] = g.seconds.into();
    v["tau_p_s"] = g.schedule.tau_p.into();
    v["noc_limited_from_mass_kg"] = serde_json::to_value(
        g.outer
            .iter()
            .map(|o| o.limited_from.map(|i| o.mass[i]))
            .collect::<Vec<_>>(),
    )?;
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&v)?)?;
    r.table().write_parquet(&out.join("reference.parquet"))?;
    g.schedule.write_parquet(&out.join("schedule.parquet"))?;
    let figures = if plots {
        let dir = out.join("plots");
        std::fs::create_dir_all(&dir)?;
        ascentmc::report::reference::write_figures(&dir, &r, &g).map_err(anyhow::Error::msg)?
    } else {
        vec![]
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let p = ascentmc::paper::TABLE_4_1.values;
    println!("reference trajectory (reduced optimal ascent, indirect multiple shooting)");
    println!(
        "  solved in {:.2} s, {} Newton iterations, |F| = {:.2e}",
        s.solve_seconds, s.newton_iterations, s.residual_norm
    );
    println!(
        "  |H(ts-) - H(ts+)| = {:.1e}, |H(tf)| = {:.1e}, min H_theta_theta = {:.3e}",
        s.h_jump_at_staging, s.h_final, s.legendre_clebsch_min
    );
    println!(
        "  staging at {:.4} s: h = {:.2} km, V = {:.1} m/s, gamma = {:.2} deg, alpha = {:.2} deg",
        s.t_stage_s, s.stage_altitude_km, s.stage_v_mps, s.stage_gamma_deg, s.stage_alpha_deg
    );
    println!(
        "  max gimbal {:.3} deg at t = {:.1} s; max qbar {:.0} Pa",
        s.max_gimbal_deg, s.max_gimbal_t_s, s.max_qbar_pa
    );
    println!(
        "  re-integration check: |dr| = {:.2e} m, |dV| = {:.2e} m/s, |dm| = {:.2e} kg",
        check[0], check[1], check[3]
    );
    println!();
    println!("  Table 4.1          paper        ours     difference");
    let row = |name: &str, paper: f64, ours: f64, fmt: &dyn Fn(f64) -> String| {
        println!(
            "  {:<10} {:>13} {:>13} {:>12}",
            name,
            fmt(paper),
            fmt(ours),
            fmt(ours - paper)
        );
    };
    row("a (Re)", p.a_re, s.a_re, &|x| format!("{x:.6}"));
    row("e", p.e, s.e, &|x| format!("{x:.5e}"));
    row("perigee km", p.perigee_km, s.perigee_km, &|x| {
        format!("{x:.3}")
    });
    row("apogee km", p.apogee_km, s.apogee_km, &|x| {
        format!("{x:.3}")
    });
    row("m_f kg", p.m_f_kg, s.m_f_kg, &|x| format!("{x:.1}"));
    row("t_f s", p.t_f_s, s.t_f_s, &|x| format!("{x:.3}"));
    println!();
    println!(
        "  inner gains (q scaled by tau_p = {:.3} s)   ours:paper  printed  ours:consistent",
        g.schedule.tau_p
    );
    println!(
        "  K_btheta(t0)                        {:>10.4} {:>8.4} {:>16.4}",
        pf.k_btheta, 1.1335, cf.k_btheta
    );
    println!(
        "  K_bq(t0)                            {:>10.4} {:>8.4} {:>16.4}",
        pf.k_bq, 0.2684, cf.k_bq
    );
    println!(
        "  K_btheta(ts-), backward-stable      {:>10.4} {:>8.4} {:>16.4}",
        pb.k_btheta, 1.0506, cb.k_btheta
    );
    println!(
        "  K_bq(ts-), backward-stable          {:>10.4} {:>8.4} {:>16.4}",
        pb.k_bq, -0.1980, cb.k_bq
    );
    println!(
        "  schedule ({:?} variant) built in {:.2} s from 8 re-solved Table 6.1 perturbations",
        variant, g.seconds
    );
    println!();
    println!(
        "  wrote {0}/summary.json, {0}/reference.parquet, {0}/schedule.parquet{1}",
        out.display(),
        if figures.is_empty() {
            String::new()
        } else {
            format!(" and {} figures in {}/plots", figures.len(), out.display())
        }
    );
    Ok(())
}

fn run_json(r: &ascentmc::sim::RunResult) -> serde_json::Value {
    use ascentmc::model::constants::RE;
    serde_json::json!({
        "status": r.status.name(),
        "t_f_s": r.t_f, "m_f_kg": r.m_f, "a_re": r.a / RE, "e": r.e,
        "perigee_km": r.perigee_alt / 1e3, "apogee_km": r.apogee_alt / 1e3,
        "t_stage_s": r.t_stage,
        "alpha_at_staging_deg": r.alpha_at_staging.to_degrees(), "q_at_staging_degps": r.q_at_staging.to_degrees(),
        "max_qbar_pa": r.max_qbar, "max_abs_alpha_deg": r.max_abs_alpha.to_degrees(),
        "max_abs_beta_deg": r.max_abs_beta.to_degrees(), "max_gimbal_deg": r.max_abs_beta.to_degrees(), "max_abs_q_degps": r.max_abs_q.to_degrees(),
        "gimbal_saturated_s": r.saturated_time, "max_abs_beta_cmd_deg": r.max_abs_beta_cmd.to_degrees(),
        "steps": r.steps, "rejected_steps": r.rejected_steps, "max_error_norm": r.max_error_norm,
        "terminal_state": {"r_m": r.x_f[0], "phi_rad": r.x_f[1], "v_mps": r.x_f[2], "gamma_deg": r.x_f[3].to_degrees(), "m_kg": r.x_f[4], "theta_deg": r.x_f[5].to_degrees(), "q_degps": r.x_f[6].to_degrees()},
    })
}

fn simulate(a: SimulateArgs) -> Result<()> {
    use ascentmc::model::constants::RE;
    use ascentmc::sim::{fly, RunParams, SimSettings};
    if let Err((what, why)) = ascentmc::sim::step::check_request(a.dt, a.max_steps) {
        let hint = if what == "dt" {
            " (the step control shortens steps where the dynamics ask; a smaller --dt only multiplies the work)"
        } else {
            ""
        };
        anyhow::bail!("--{} {why}{hint}", what.replace('_', "-"));
    }
    for (name, v) in [
        ("iyy-scale", a.iyy_scale),
        ("gains-iyy-scale", a.gains_iyy_scale),
        ("cl-scale", a.cl_scale),
        ("cd-scale", a.cd_scale),
        ("cm-scale", a.cm_scale),
        ("aero-scale", a.aero_scale),
        ("density-scale", a.density_scale),
        ("thrust-scale", a.thrust_scale),
        ("exhaust-velocity-scale", a.exhaust_velocity_scale),
    ] {
        anyhow::ensure!(
            v.is_finite() && v >= 0.0,
            "--{name} must be a finite, non-negative scale, got {v}"
        );
    }
    anyhow::ensure!(
        a.iyy_scale > 0.0
            && a.gains_iyy_scale > 0.0
            && a.thrust_scale > 0.0
            && a.exhaust_velocity_scale > 0.0,
        "Iyy, thrust and exhaust-velocity scales must be positive"
    );
    let mut p = RunParams::default();
    if let Some(h) = a.h0_km {
        p.r0 = RE + h * 1e3;
    }
    if let Some(v) = a.v0 {
        p.v0 = v;
    }
    if let Some(g) = a.gamma0_deg {
        p.gamma0 = g.to_radians();
    }
    p.theta0 = a.theta0_deg.map(f64::to_radians).unwrap_or(p.gamma0);
    p.q0 = a
        .q0_degps
        .map(f64::to_radians)
        .unwrap_or(-p.v0 * p.gamma0.cos() / p.r0);
    if let Some(m) = a.m0 {
        anyhow::ensure!(
            m > ascentmc::model::constants::M_STAGE_MINUS,
            "--m0 must exceed the staging mass 936 518 kg"
        );
        p.m0 = m;
    }
    p.iyy_scale = a.iyy_scale;
    p.set_aero(a.cl_scale, a.cd_scale, a.cm_scale, a.aero_scale);
    p.density_scale = a.density_scale;
    p.thrust_scale = a.thrust_scale;
    p.exhaust_velocity_scale = a.exhaust_velocity_scale;
    p.alpha_constraint = a.alpha_constraint;
    let mut s = SimSettings {
        dt: a.dt,
        gimbal_limit: a.gimbal_limit_deg,
        ..SimSettings::default()
    };
    s.step.mode = a.step_mode;
    s.step.max_steps = a.max_steps;
    s.law.pitch_rate_reference = a.pitch_rate_reference;
    s.law.no_outer_loop = a.no_outer_loop;
    anyhow::ensure!(
        a.alpha_switch_fraction > 0.0 && a.alpha_switch_fraction < 1.0,
        "--alpha-switch-fraction must be in (0, 1)"
    );
    s.alpha_switch_fraction = a.alpha_switch_fraction;
    let r = Reference::solve(&Problem::default(), &SolveSettings::default())
        .context("solving the reference trajectory")?;
    let g = build(
        &r,
        &ScheduleOptions {
            variant: a.variant,
            iyy_scale: a.gains_iyy_scale,
            ..ScheduleOptions::default()
        },
    )
    .context("building the gain schedule")?;
    let mut hist = Vec::new();
    let res = fly(
        &g.schedule,
        &r.problem.vehicle,
        &p,
        &s,
        a.history.as_ref().map(|_| &mut hist),
    );
    if let Some(path) = &a.history {
        ascentmc::sim::history::history_table(&hist, &p, &s)
            .write_parquet(path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let mut v = run_json(&res);
    v["point_mass_m_f_kg"] = r.last().m.into();
    v["gimbal_limit_deg"] = ascentmc::sim::gimbal_limit_json(s.gimbal_limit);
    v["integrator"] = ascentmc::sim::step::describe(&s).into();
    if a.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("closed-loop run: {} (RK4, {} steps of at most {} s, {} rejected, {:?} inner gains{}{})", res.status.name(), res.steps, a.dt, res.rejected_steps, a.variant, if a.alpha_constraint { ", alpha constraint" } else { "" }, if a.pitch_rate_reference { ", pitch-rate reference" } else { "" });
        println!(
            "  t_f = {:.3} s, m_f = {:.1} kg (point-mass optimum {:.1} kg)",
            res.t_f,
            res.m_f,
            r.last().m
        );
        println!(
            "  orbit: a = {:.6} Re, e = {:.5e}, perigee {:.3} km, apogee {:.3} km",
            res.a / RE,
            res.e,
            res.perigee_alt / 1e3,
            res.apogee_alt / 1e3
        );
        println!(
            "  staging at {:.3} s: alpha = {:.3} deg, q = {:.4} deg/s",
            res.t_stage,
            res.alpha_at_staging.to_degrees(),
            res.q_at_staging.to_degrees()
        );
        println!("  max qbar {:.0} Pa, max |alpha| {:.2} deg, max |beta| {:.2} deg (commanded {:.2} deg; limit {}), max |q| {:.3} deg/s", res.max_qbar, res.max_abs_alpha.to_degrees(), res.max_abs_beta.to_degrees(), res.max_abs_beta_cmd.to_degrees(), ascentmc::sim::gimbal_limit_text(s.gimbal_limit), res.max_abs_q.to_degrees());
        println!(
            "  gimbal at its limit for {:.3} s (allowed {:.1} s)",
            res.saturated_time, s.saturation_allowance
        );
        if let Some(path) = &a.history {
            println!("  history: {} ({} rows)", path.display(), hist.len());
        }
    }
    Ok(())
}

fn paper(
    json: bool,
    plots: Option<PathBuf>,
    variant: Variant,
    alpha_switch_fraction: f64,
    gimbal_limit: f64,
) -> Result<()> {
    anyhow::ensure!(
        alpha_switch_fraction > 0.0 && alpha_switch_fraction < 1.0,
        "--alpha-switch-fraction must be in (0, 1)"
    );
    let settings = ascentmc::sim::SimSettings {
        alpha_switch_fraction,
        gimbal_limit,
        ..ascentmc::sim::SimSettings::default()
    };
    let rep =
        ascentmc::studies::paper_tables(&settings, variant).context("flying the paper's cases")?;
    if let Some(dir) = &plots {
        std::fs::create_dir_all(dir)?;
        let files =
            ascentmc::report::paper_tables::write_figures(dir, &rep).map_err(anyhow::Error::msg)?;
        eprintln!("wrote {} figures to {}", files.len(), dir.display());
    }
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"rows": rep.rows, "dt_s": settings.dt, "variant": variant, "gimbal_limit_deg": ascentmc::sim::gimbal_limit_json(gimbal_limit), "integrator": ascentmc::sim::step::describe(&settings)})
            )?
        );
        return Ok(());
    }
    println!("paper tables, ours (RK4 steps <= {} s under step control, {:?} inner gains, alpha switch at {:.1}% of the stage-1 propellant, gimbal limit {}) vs printed; d = ours - paper", settings.dt, variant, 100.0 * alpha_switch_fraction, if gimbal_limit.is_finite() { format!("{} deg", ascentmc::sim::gimbal_limit_text(gimbal_limit)) } else { "none".into() });
    println!(
        "{:<5} {:<32} {:>10} {:>10} {:>7} {:>9} {:>9} {:>7} {:>9} {:>9} {:>7} {:>8} {:>5}",
        "table",
        "case",
        "m_f paper",
        "m_f ours",
        "d kg",
        "hp paper",
        "hp ours",
        "d km",
        "ha paper",
        "ha ours",
        "d km",
        "t_f ours",
        "dir"
    );
    for r in &rep.rows {
        println!("{:<5} {:<32} {:>10.0} {:>10.1} {:>+7.1} {:>9.3} {:>9.3} {:>+7.3} {:>9.3} {:>9.3} {:>+7.3} {:>8.3} {:>5}", r.table, r.case, r.paper.m_f_kg, r.ours.m_f_kg, r.diff.m_f_kg, r.paper.perigee_km, r.ours.perigee_km, r.diff.perigee_km, r.paper.apogee_km, r.ours.apogee_km, r.diff.apogee_km, r.ours.t_f_s, if r.direction_matches { "ok" } else { "NO" });
    }
    println!("(dir: \"ok\" where our m_f moves from our point-mass optimum in the same direction as the paper's moves from its own; \"NO\" where it does not.)");
    println!();
    println!("alpha at staging with the constraint on (paper Fig. 7.32: the smallest Iyy meets alpha = 0 best):");
    for r in rep.rows.iter().filter(|r| r.table == "7.4") {
        println!(
            "  {:<32} alpha(ts) = {:+.3} deg",
            r.case,
            r.alpha_at_staging_deg.unwrap_or(f64::NAN)
        );
    }
    Ok(())
}

fn bench(
    choice: BackendChoice,
    runs: usize,
    spec: Option<PathBuf>,
    compare: bool,
    json: bool,
) -> Result<()> {
    use ascentmc::sim::{SimSettings, StepMode};
    anyhow::ensure!(runs > 0, "--runs must be positive");
    let be = ascentmc::backend::open(choice, &mut |l| eprintln!("{l}"))?;
    let r = Reference::solve(&Problem::default(), &SolveSettings::default())
        .context("solving the reference trajectory")?;
    let g = build(&r, &ScheduleOptions::default())?;
    let mut settings = SimSettings::default();
    let params = match &spec {
        Some(path) => {
            let sp = ascentmc::campaign::spec::Spec::load(path)?;
            settings = sp.sim_settings();
            (0..runs)
                .map(|i| {
                    ascentmc::campaign::sampling::run_params(
                        &sp,
                        &ascentmc::campaign::sampling::deviations(&sp, i),
                    )
                })
                .collect::<Vec<_>>()
        }
        None => ascentmc::sim::bench_params(runs),
    };
    // Warm-up: a small batch (shader compilation on first dispatch, thread pools).
    be.run_batch(
        &g.schedule,
        &r.problem.vehicle,
        &params[..runs.min(64)],
        &settings,
    )?;
    let time = |threads: Option<usize>, s: &SimSettings| -> Result<f64> {
        let t = std::time::Instant::now();
        let res = match threads {
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()?
                .install(|| be.run_batch(&g.schedule, &r.problem.vehicle, &params, s))?,
            None => be.run_batch(&g.schedule, &r.problem.vehicle, &params, s)?,
        };
        let dt = t.elapsed().as_secs_f64();
        anyhow::ensure!(res.len() == runs, "batch returned {} results", res.len());
        Ok(runs as f64 / dt)
    };
    let is_cpu = be.kind() == "cpu";
    let what = spec
        .as_ref()
        .map(|p| format!("the first {runs} runs of {}", p.display()))
        .unwrap_or_else(|| format!("{runs} dispersed closed-loop runs"));
    if compare {
        let mut fixed = settings;
        fixed.step.mode = StepMode::Fixed;
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for _ in 0..3 {
            a.push(time(None, &settings)?);
            b.push(time(None, &fixed)?);
        }
        let (ma, mb) = (median(&mut a), median(&mut b));
        let v = serde_json::json!({
            "backend": be.kind(), "adapter": be.name(), "precision": be.mode(), "runs": runs, "spec": spec, "dt_s": settings.dt,
            "adaptive_trajectories_per_second": a, "fixed_trajectories_per_second": b,
            "adaptive_median": ma, "fixed_median": mb, "ratio_adaptive_over_fixed": ma / mb,
        });
        if json {
            println!("{}", serde_json::to_string_pretty(&v)?);
        } else {
            println!("{} ({}), {what}: step control {:.0} trajectories/s, fixed {} s steps {:.0} trajectories/s (medians of 3, alternating): ratio {:.3}", be.name(), be.mode(), ma, settings.dt, mb, ma / mb);
        }
        return Ok(());
    }
    let all = time(None, &settings)?;
    let one = if is_cpu {
        Some(time(Some(1), &settings)?)
    } else {
        None
    };
    let v = serde_json::json!({
        "backend": be.kind(), "adapter": be.name(), "precision": be.mode(), "runs": runs, "dt_s": settings.dt, "spec": spec,
        "trajectories_per_second": all, "trajectories_per_second_one_core": one, "threads": rayon::current_num_threads(),
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{} ({}), {what}, RK4 steps <= {} s under step control: {:.0} trajectories/s{}",
            be.name(),
            be.mode(),
            settings.dt,
            all,
            one.map(|o| format!(" ({o:.0} on one core)"))
                .unwrap_or_default()
        );
    }
    Ok(())
}

fn status(dir: &std::path::Path, shards: usize, json: bool) -> Result<()> {
    use ascentmc::campaign::manifest::{chunk_states, ChunkState};
    anyhow::ensure!(shards >= 1, "--shards must be at least 1");
    let (m, points) = chunk_states(dir).map_err(anyhow::Error::msg)?;
    if json {
        let v: Vec<serde_json::Value> = points
            .iter()
            .map(|(label, st)| serde_json::json!({"point": label, "chunks": st.iter().enumerate().map(|(c, s)| serde_json::json!({"chunk": c, "shard": c % shards, "state": s})).collect::<Vec<_>>()}))
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"campaign_id": m.campaign_id, "runs": m.runs(), "chunks": m.chunks(), "shards": shards, "points": v})
            )?
        );
        return Ok(());
    }
    println!(
        "{}: campaign {} ({} runs in {} chunks of {})",
        dir.display(),
        m.fields["spec_name"].as_str().unwrap_or("?"),
        m.runs(),
        m.chunks(),
        m.chunk()
    );
    let mut all_done = true;
    let mut unfinished: Vec<usize> = Vec::new();
    for (label, st) in &points {
        for shard in 0..shards {
            let mine: Vec<(usize, &ChunkState)> =
                ascentmc::campaign::manifest::shard_chunks(Some((shard, shards)), st.len())
                    .map(|c| (c, &st[c]))
                    .collect();
            let count = |f: &dyn Fn(&ChunkState) -> bool| mine.iter().filter(|(_, s)| f(s)).count();
            let (done, missing, flight, damaged) = (
                count(&|s| *s == ChunkState::Done),
                count(&|s| *s == ChunkState::Missing),
                count(&|s| *s == ChunkState::InFlight),
                count(&|s| matches!(s, ChunkState::Damaged { .. })),
            );
            all_done &= done == mine.len();
            if done < mine.len() && !unfinished.contains(&shard) {
                unfinished.push(shard);
            }
            let name = if label.is_empty() {
                String::new()
            } else {
                format!("{label} ")
            };
            let which = if shards > 1 {
                format!("shard {shard}/{shards}: ")
            } else {
                String::new()
            };
            println!("  {name}{which}{done} done, {missing} missing, {flight} in flight, {damaged} damaged");
            for (c, s) in &mine {
                if let ChunkState::Damaged { why } = s {
                    println!("    part-{c:05}: damaged ({why})");
                }
            }
        }
    }
    if !all_done {
        let script = dir.join("slurm").join("campaign.sbatch");
        if script.exists() && shards > 1 {
            let list: Vec<String> = unfinished.iter().map(|s| s.to_string()).collect();
            println!(
                "  finish with: sbatch --array={} {} --resume, then sbatch {}",
                list.join(","),
                script.display(),
                dir.join("slurm").join("report.sbatch").display()
            );
        } else {
            println!(
                "  finish with: ascentmc campaign SPEC --out {} --resume [--shard I/N]",
                dir.display()
            );
        }
    }
    Ok(())
}

/// `ascentmc submit`: validate the spec, write the array and report scripts into OUT/slurm/
/// and submit them (or print them with --dry-run).
fn submit(
    spec_path: &std::path::Path,
    out: Option<PathBuf>,
    o: &ascentmc::campaign::slurm::SubmitOptions,
    dry_run: bool,
) -> Result<()> {
    use ascentmc::campaign::slurm;
    let spec = ascentmc::campaign::Spec::load(spec_path)?;
    if o.tasks == 0 {
        anyhow::bail!("--tasks must be at least 1");
    }
    let chunks = spec.runs.div_ceil(spec.chunk);
    if o.tasks > chunks {
        anyhow::bail!(
            "--tasks {}: the campaign has {chunks} chunks of {} runs, so at most {chunks} tasks have work (lower --tasks or the spec's chunk)",
            o.tasks,
            spec.chunk
        );
    }
    let abs = |p: &std::path::Path| -> Result<PathBuf> {
        Ok(if p.is_absolute() {
            p.to_path_buf()
        } else {
            std::env::current_dir()?.join(p)
        })
    };
    let out = abs(&out.unwrap_or_else(|| PathBuf::from("results").join(&spec.name)))?;
    let spec_abs = abs(spec_path)?;
    let exe = std::env::current_exe()?;
    if dry_run {
        let (a, r) = slurm::scripts(&spec.name, &spec_abs, &out, &exe, o);
        println!("# {}/slurm/campaign.sbatch\n{a}", out.display());
        println!("# {}/slurm/report.sbatch\n{r}", out.display());
        println!(
            "# would run: sbatch --parsable{1} {0}/slurm/campaign.sbatch, then sbatch --parsable --dependency=afterany:ID {0}/slurm/report.sbatch",
            out.display(),
            if o.hold { " --hold" } else { "" }
        );
        return Ok(());
    }
    if ascentmc::campaign::manifest::Manifest::load(&out)
        .map_err(anyhow::Error::msg)?
        .is_some()
    {
        anyhow::bail!(
            "{} already holds a campaign: resubmit its unfinished tasks with `sbatch --array=I {}/slurm/campaign.sbatch --resume` (`ascentmc status {} --shards {}` lists them), or choose another --out",
            out.display(),
            out.display(),
            out.display(),
            o.tasks
        );
    }
    let s = slurm::submit(&spec.name, &spec_abs, &out, &exe, o).map_err(anyhow::Error::msg)?;
    println!(
        "submitted array job {} ({} tasks{}) and report job {} (runs after every task has ended)",
        s.array_job,
        o.tasks,
        if o.hold {
            ", held: scontrol release it"
        } else {
            ""
        },
        s.report_job
    );
    println!(
        "  scripts:  {} and {}",
        s.array_script.display(),
        s.report_script.display()
    );
    println!("  watch:    squeue -j {},{}", s.array_job, s.report_job);
    println!(
        "            sacct -j {},{} --format=JobID,State,Elapsed,ExitCode",
        s.array_job, s.report_job
    );
    println!(
        "  progress: ascentmc status {} --shards {}",
        out.display(),
        o.tasks
    );
    println!(
        "  a failed task I: sbatch --array=I {} --resume, then sbatch {}",
        s.array_script.display(),
        s.report_script.display()
    );
    println!("  logs:     {}/slurm/", out.display());
    Ok(())
}
