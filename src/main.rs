//! The ascentmc command line (thin: the work is in the library).

use anyhow::Result;
use ascentmc::backend::BackendChoice;
use ascentmc::campaign::execution::rerun::RerunEngine;
use ascentmc::commands;
use ascentmc::guidance::inner::Variant;
use ascentmc::ocp::SolveSettings;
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
        /// The vehicle and mission file (docs/vehicle.md; default: the paper's,
        /// vehicles/als.toml).
        #[arg(long)]
        vehicle: Option<PathBuf>,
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
    Simulate(commands::simulate::SimulateArgs),
    /// Tables 4.1 and 7.1-7.4 flown again, next to the paper's printed values.
    Paper {
        /// Fly the paper's cases with this vehicle file (docs/vehicle.md; default: the
        /// paper's, vehicles/als.toml); the printed values stay the paper's.
        #[arg(long)]
        vehicle: Option<PathBuf>,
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
        #[arg(long, default_value_t = ascentmc::model::VehicleDef::als().alpha_switch_fraction)]
        alpha_switch_fraction: f64,
        /// Gimbal limit |beta| [deg], or "none" (docs/model.md R9).
        #[arg(long, default_value = "10", value_parser = commands::simulate::parse_gimbal_limit)]
        gimbal_limit_deg: f64,
    },
    /// Closed-loop throughput: trajectories per second.
    Bench {
        /// The vehicle and mission file (docs/vehicle.md; default: the paper's,
        /// vehicles/als.toml; with --spec, the spec's).
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// Backend: auto, gpu, cpu (the lane engine) or cpu-scalar (the reference path).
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
        /// Fly exactly this step on every step [s] (fixed mode: no step control, no retry), as
        /// the numba peer does with 0.2: the same work, step for step.
        #[arg(long, value_name = "S")]
        fixed_dt: Option<f64>,
        /// Measure accuracy, not speed: the runs flown as set (step control by default)
        /// against their step-converged answer (fixed steps from 0.02 s halved until two agree
        /// within a tenth of every bound), run by run: the worst difference in m_f, perigee,
        /// apogee, t_f, alpha at staging, max qbar and max qbar |alpha|, and right-hand sides
        /// per run.
        #[arg(long, conflicts_with_all = ["compare_step_modes"])]
        accuracy: bool,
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
        #[arg(long, allow_hyphen_values = true, value_parser = parse_runs)]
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
        /// Output folder on the shared filesystem (default results/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        opts: ascentmc::commands::submit::SubmitArgs,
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
        /// Compare campaigns not finished on the runs they have (said at the top).
        #[arg(long)]
        partial: bool,
    },
    /// Fly one run of a campaign folder again from what the folder records (spec, vehicle,
    /// seed, sweep point, engine), check it against its recorded row column by column, and
    /// write its time history. Exit code 0: bit for bit; 4: some column differs.
    Rerun {
        /// The campaign folder (a sweep's point folder for a sweep).
        dir: PathBuf,
        /// The run's run_id.
        run_id: usize,
        /// Write the run's time history to this Parquet file (the columns of `simulate
        /// --history`).
        #[arg(long)]
        history: Option<PathBuf>,
        /// recorded: the engine that flew the campaign (bit for bit); cpu: the CPU's lane
        /// engine whatever flew it (a GPU campaign on a machine without one).
        #[arg(long, value_enum, default_value_t = RerunEngine::Recorded)]
        backend: RerunEngine,
        /// Print the row and the check as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Which chunks of a campaign folder are done, missing, damaged or in flight, per shard.
    /// Exit code 0: every chunk done; 4: some missing or in flight; 3: some damaged; 1: no
    /// campaign folder; 2: a usage error.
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
    /// Sample a vehicle's aerodynamics over a Mach x alpha grid: the `[aerodynamics]` table
    /// block of a vehicle file (docs/vehicle.md), printed.
    #[command(allow_negative_numbers = true)]
    AeroTable {
        /// The vehicle file whose aerodynamics are sampled (default: the paper's).
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// Its stage (1 or 2).
        #[arg(long, default_value_t = 1)]
        stage: usize,
        /// Mach knots: comma-separated values and start:step:stop ranges.
        #[arg(long, value_parser = commands::aero_table::parse_knots)]
        mach: commands::aero_table::Knots,
        /// Angle-of-attack knots [deg], as --mach.
        #[arg(long, value_parser = commands::aero_table::parse_knots)]
        alpha_deg: commands::aero_table::Knots,
    },
    /// Make a seeded family of generated vehicles (src/family.rs) and fly each through the
    /// chain: reference and gains, the nominal closed loop and a dispersion campaign.
    Family {
        /// The family's seed (vehicle i of a seed is always the same vehicle).
        #[arg(long, default_value_t = 20261224)]
        seed: u64,
        /// How many vehicles.
        #[arg(long, default_value_t = 200)]
        count: u64,
        /// The first vehicle's index.
        #[arg(long, default_value_t = 0)]
        first: u64,
        /// Where the vehicle files, specs and the table (family.md, family.jsonl) go.
        #[arg(long, default_value = "results/family")]
        out: PathBuf,
        /// Runs in each vehicle's campaign (0: reference and gains only).
        #[arg(long, default_value_t = 1000)]
        runs: usize,
    },
    /// Fuzz the input readers and the chain behind them: seeded mutants of the shipped vehicle
    /// files, specs and a wind table, each answered as the commands answer it (exit 3 on a
    /// panic, a hang or an accepted input whose change was ignored).
    Fuzz(commands::fuzz::FuzzArgs),
    /// Print the GPU adapter wgpu finds (or why none).
    Adapter {
        /// Print the adapter and its limits as JSON.
        #[arg(long)]
        json: bool,
    },
}

/// `--shard`: I/N, or `slurm` (from the job array's variables, read when the campaign starts).
#[derive(Clone, Copy, Debug)]
enum ShardArg {
    Fixed(usize, usize),
    Slurm,
}

/// `--runs N`: a whole number of runs, at least one, said in words (a negative number reaches
/// here instead of being taken for a flag).
fn parse_runs(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<i128>() {
        Ok(n) if n >= 1 => {
            usize::try_from(n).map_err(|_| format!("{n} runs is more than this machine can count"))
        }
        Ok(n) => Err(format!("a campaign needs at least one run, got {n}")),
        Err(_) => Err(format!("a whole number of runs, got '{s}'")),
    }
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

fn main() {
    ascentmc::campaign::execution::slurm::size_rayon_from_env();
    if let Err(e) = run() {
        eprintln!("error: {}", ascentmc::commands::error_chain(&e));
        std::process::exit(1);
    }
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Reference {
            vehicle,
            out,
            dt,
            arcs1,
            arcs2,
            variant,
            iyy_scale,
            no_plots,
            json,
        } => commands::reference::reference(
            vehicle, out, dt, arcs1, arcs2, variant, iyy_scale, !no_plots, json,
        ),
        Command::Simulate(a) => {
            if !commands::simulate::simulate(a)? {
                // The status is printed above; a script acts on the code.
                std::process::exit(commands::simulate::NOT_OK_EXIT);
            }
            Ok(())
        }
        Command::Paper {
            vehicle,
            json,
            plots,
            variant,
            alpha_switch_fraction,
            gimbal_limit_deg,
        } => commands::paper::paper(
            vehicle.as_deref(),
            json,
            plots,
            variant,
            alpha_switch_fraction,
            gimbal_limit_deg,
        ),
        Command::Bench {
            vehicle,
            backend,
            runs,
            spec,
            compare_step_modes,
            fixed_dt,
            accuracy,
            json,
        } => commands::bench::bench(
            vehicle,
            backend,
            runs,
            spec,
            commands::bench::Mode {
                compare_step_modes,
                fixed_dt,
                accuracy,
            },
            json,
        ),
        Command::Campaign {
            spec,
            backend,
            runs,
            out,
            shard,
            resume,
            no_report,
        } => campaign(spec, backend, runs, out, shard, resume, no_report),
        Command::Submit {
            spec,
            slurm: _,
            out,
            opts,
            dry_run,
        } => commands::submit::submit(&spec, out, &opts.into(), dry_run),
        Command::Report { dir, partial } => report(&dir, partial),
        Command::Compare { a, b, out, partial } => {
            let out =
                out.unwrap_or_else(|| ascentmc::campaign::analysis::compare::default_out(&a, &b));
            ascentmc::campaign::analysis::compare::compare(&a, &b, &out, partial)
                .map_err(anyhow::Error::msg)?;
            println!("wrote {0}/compare.md and {0}/compare.html", out.display());
            Ok(())
        }
        Command::Rerun {
            dir,
            run_id,
            history,
            backend,
            json,
        } => {
            let same = commands::rerun::rerun(&dir, run_id, backend, history.as_deref(), json)?;
            if !same {
                std::process::exit(4);
            }
            Ok(())
        }
        Command::Fuzz(a) => {
            if !commands::fuzz::fuzz(&a)? {
                std::process::exit(commands::fuzz::FOUND_EXIT);
            }
            Ok(())
        }
        Command::Status { dir, shards, json } => {
            let found = commands::status::status(&dir, shards, json)?;
            if found != commands::status::Found::Complete {
                // Said on stdout above; the exit code lets a script or a job chain act on it.
                std::process::exit(found.exit_code());
            }
            Ok(())
        }
        Command::AeroTable {
            vehicle,
            stage,
            mach,
            alpha_deg,
        } => {
            let cmd: Vec<String> = std::env::args().collect();
            let cmd = format!("ascentmc {}", cmd[1..].join(" "));
            print!(
                "{}",
                commands::aero_table::aero_table(
                    vehicle.as_deref(),
                    stage,
                    &mach.0,
                    &alpha_deg.0,
                    &cmd
                )?
            );
            Ok(())
        }
        Command::Family {
            seed,
            count,
            first,
            out,
            runs,
        } => family(seed, count, first, out, runs),
        Command::Adapter { json } => adapter(json),
    }
}

/// `ascentmc adapter`: the GPU adapter wgpu finds, or exit 2 saying why there is none.
fn adapter(json: bool) -> Result<()> {
    match ascentmc::gpu::GpuContext::new() {
        Ok(ctx) => {
            if json {
                println!("{}", ctx.adapter_json());
            } else {
                println!("{}", ctx.adapter_line());
            }
            Ok(())
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    }
}

/// `ascentmc campaign`: the shard (a Slurm array task's from its environment) and the run.
#[allow(clippy::too_many_arguments)]
fn campaign(
    spec: PathBuf,
    backend: Option<BackendChoice>,
    runs: Option<usize>,
    out: Option<PathBuf>,
    shard: Option<ShardArg>,
    resume: bool,
    no_report: bool,
) -> Result<()> {
    let (shard, skip_report) = match shard {
        None => (None, no_report),
        Some(ShardArg::Fixed(i, n)) => (Some((i, n)), no_report),
        // An array task never writes the report: the dependent job does.
        Some(ShardArg::Slurm) => (
            Some(
                ascentmc::campaign::execution::slurm::shard_from_env(&|k| std::env::var(k).ok())
                    .map_err(anyhow::Error::msg)?,
            ),
            true,
        ),
    };
    commands::campaign::campaign(
        &spec,
        ascentmc::campaign::CampaignOptions {
            backend,
            runs,
            out,
            shard,
            resume,
            progress: true,
            skip_report,
            ..Default::default()
        },
    )
}

/// `ascentmc report`: the report of a folder, and the drift of its files since it was flown.
fn report(dir: &std::path::Path, partial: bool) -> Result<()> {
    ascentmc::campaign::analysis::report::write_report(dir, partial).map_err(anyhow::Error::msg)?;
    if let Ok(m) = ascentmc::campaign::execution::manifest::Manifest::require(dir) {
        for d in ascentmc::campaign::execution::manifest::folder_drift(dir, &m) {
            eprintln!("warning: {d}");
        }
    }
    println!(
        "wrote {0}/report.md, {0}/report.html and {0}/summary.json",
        dir.display()
    );
    Ok(())
}

/// `ascentmc family`: the family flown, its summary line and where the table went.
fn family(seed: u64, count: u64, first: u64, out: PathBuf, runs: usize) -> Result<()> {
    let rows = commands::family::family(&commands::family::FamilyArgs {
        seed,
        count,
        first,
        out: out.clone(),
        runs,
    })?;
    println!(
        "{}",
        commands::family::table(&rows).lines().next().unwrap_or("")
    );
    println!("  wrote {0}/family.md and {0}/family.jsonl", out.display());
    Ok(())
}
