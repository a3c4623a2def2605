//! Running a campaign: reference and schedule from a cache keyed by everything they depend
//! on, chunks of runs on the chosen backend, one Parquet part per chunk written under a
//! temporary name and renamed when complete (a kill loses at most the chunk in flight),
//! `--resume` to finish, `--shard I/N` for a deterministic slice (chunk c belongs to shard
//! c mod N, so the shards' parts together are exactly the unsharded campaign's).

use super::sampling::{deviations, run_params};
use super::spec::{Spec, SpecError, PARAMETERS};
use crate::guidance::inner::Variant;
use crate::guidance::schedule::Schedule;
use crate::guidance::{build, ScheduleOptions};
use crate::model::constants::{APOGEE_TARGET, PERIGEE_TARGET, RE};
use crate::model::Vehicle;
use crate::ocp::{Problem, Reference, SolveSettings};
use crate::output::{Column, Table};
use crate::sim::backend::{self, Backend, BackendChoice};
use crate::sim::{RunResult, SimSettings};
use std::path::{Path, PathBuf};

/// Options from the command line.
#[derive(Clone, Debug, Default)]
pub struct CampaignOptions {
    pub backend: Option<BackendChoice>,
    pub runs: Option<usize>,
    pub out: Option<PathBuf>,
    pub shard: Option<(usize, usize)>,
    pub resume: bool,
    /// Show a progress bar (when stderr is a terminal).
    pub progress: bool,
    /// Stop after this many chunks (tests use it to stand for a kill).
    pub max_chunks: Option<usize>,
    /// Where reference/schedule caches live (default: <out>/../.cache).
    pub cache: Option<PathBuf>,
}

/// What a campaign did.
#[derive(Clone, Debug)]
pub struct CampaignOutcome {
    pub out: PathBuf,
    pub chunks_run: usize,
    pub chunks_skipped: usize,
    pub complete: bool,
    pub backend: String,
    pub seconds: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    #[error("{0}")]
    Spec(#[from] SpecError),
    #[error("{0}")]
    Usage(String),
    #[error("{0}")]
    Backend(#[from] backend::BackendError),
    #[error("reference/schedule: {0}")]
    Guidance(#[from] crate::guidance::GuidanceError),
    #[error("output: {0}")]
    Output(#[from] crate::output::OutputError),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("report: {0}")]
    Report(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CampaignError + '_ {
    move |source| CampaignError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// FNV-1a 64-bit, for cache keys (stable across builds and platforms).
pub fn fnv64(data: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in data {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// Reference and schedule for (variant, gains Iyy scale), from the cache or solved and stored.
pub fn reference_and_schedule(
    cache: &Path,
    variant: Variant,
    iyy_scale: f64,
) -> Result<(Schedule, f64, String), CampaignError> {
    let problem = Problem::default();
    let settings = SolveSettings::default();
    let opts = ScheduleOptions {
        variant,
        iyy_scale,
        ..ScheduleOptions::default()
    };
    let key_src = serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"), "model": crate::gpu::prelude::wgsl(), "problem": problem, "settings": settings, "schedule": opts,
    })
    .to_string();
    let key = format!("{:016x}", fnv64(key_src.as_bytes()));
    let dir = cache.join(&key);
    let sched_path = dir.join("schedule.parquet");
    let meta_path = dir.join("reference.json");
    if let (Ok(s), Ok(m)) = (
        Schedule::read_parquet(&sched_path),
        std::fs::read_to_string(&meta_path),
    ) {
        let v: serde_json::Value = serde_json::from_str(&m).unwrap_or_default();
        if let Some(mf) = v["m_f_kg"].as_f64() {
            return Ok((s, mf, key));
        }
    }
    let r = Reference::solve(&problem, &settings).map_err(crate::guidance::GuidanceError::from)?;
    let g = build(&r, &opts)?;
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    g.schedule.write_parquet(&sched_path)?;
    let meta =
        serde_json::json!({"m_f_kg": r.last().m, "summary": r.summary(), "key_source": key_src});
    std::fs::write(
        &meta_path,
        serde_json::to_string_pretty(&meta).unwrap_or_default(),
    )
    .map_err(io(&meta_path))?;
    Ok((g.schedule, r.last().m, key))
}

/// The columns of a chunk's part.
pub fn part_table(
    spec: &Spec,
    first: usize,
    devs: &[[f64; PARAMETERS.len()]],
    res: &[RunResult],
    iyy_point: f64,
) -> Table {
    let mut t = Table::default();
    t.push(
        "run_id",
        Column::I64((first..first + res.len()).map(|i| i as i64).collect()),
    );
    t.push(
        "status",
        Column::Str(res.iter().map(|r| r.status.name().to_string()).collect()),
    );
    for (j, (name, _, _)) in PARAMETERS.iter().enumerate() {
        t.push_f64(name, devs.iter().map(|d| d[j]).collect());
    }
    let col = |f: &dyn Fn(&RunResult) -> f64| res.iter().map(f).collect::<Vec<f64>>();
    t.push_f64("sweep_iyy_scale", vec![iyy_point; res.len()]);
    t.push_f64("t_f_s", col(&|r| r.t_f));
    t.push_f64("m_f_kg", col(&|r| r.m_f));
    t.push_f64("perigee_km", col(&|r| r.perigee_alt / 1e3));
    t.push_f64("apogee_km", col(&|r| r.apogee_alt / 1e3));
    t.push_f64("a_re", col(&|r| r.a / RE));
    t.push_f64("e", col(&|r| r.e));
    t.push_f64("max_qbar_pa", col(&|r| r.max_qbar));
    t.push_f64("max_abs_alpha_deg", col(&|r| r.max_abs_alpha.to_degrees()));
    t.push_f64("max_abs_beta_deg", col(&|r| r.max_abs_beta.to_degrees()));
    t.push_f64("max_abs_q_degps", col(&|r| r.max_abs_q.to_degrees()));
    t.push_f64(
        "alpha_at_staging_deg",
        col(&|r| r.alpha_at_staging.to_degrees()),
    );
    t.push_f64("q_at_staging_degps", col(&|r| r.q_at_staging.to_degrees()));
    t.push_f64("t_stage_s", col(&|r| r.t_stage));
    t.push_f64("gimbal_saturated_s", col(&|r| r.saturated_time));
    t.push_f64(
        "max_abs_beta_cmd_deg",
        col(&|r| r.max_abs_beta_cmd.to_degrees()),
    );
    t.push(
        "steps",
        Column::I64(res.iter().map(|r| r.steps as i64).collect()),
    );
    t.push(
        "rejected_steps",
        Column::I64(res.iter().map(|r| r.rejected_steps as i64).collect()),
    );
    t.push_f64("max_error_norm", col(&|r| r.max_error_norm));
    let ok = |r: &RunResult| {
        r.status == crate::sim::Status::Ok
            && ((r.perigee_alt - PERIGEE_TARGET) / 1e3).abs() <= spec.success.perigee_tol_km
            && ((r.apogee_alt - APOGEE_TARGET) / 1e3).abs() <= spec.success.apogee_tol_km
    };
    t.push(
        "success",
        Column::I64(res.iter().map(|r| ok(r) as i64).collect()),
    );
    t
}

/// Run a campaign.
pub fn run(spec_path: &Path, opts: &CampaignOptions) -> Result<CampaignOutcome, CampaignError> {
    let t0 = std::time::Instant::now();
    let mut spec = Spec::load(spec_path)?;
    if let Some(n) = opts.runs {
        if n == 0 {
            return Err(CampaignError::Usage("--runs must be positive".into()));
        }
        if !spec.cases.is_empty() {
            return Err(CampaignError::Usage(format!(
                "{}: a spec of fixed [[case]] tables cannot take --runs",
                spec_path.display()
            )));
        }
        if spec.sampling == super::spec::Sampling::Sobol && n > 65_536 {
            return Err(CampaignError::Usage(
                "Sobol sampling supports at most 65 536 runs".into(),
            ));
        }
        spec.runs = n;
    }
    if let Some((i, n)) = opts.shard {
        if n == 0 || i >= n {
            return Err(CampaignError::Usage(format!(
                "--shard {i}/{n}: need 0 <= I < N"
            )));
        }
    }
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&spec.name));
    let cache = opts.cache.clone().unwrap_or_else(|| {
        out.parent()
            .map(|p| p.join(".cache"))
            .unwrap_or_else(|| PathBuf::from(".cache"))
    });
    let points: Vec<(Option<f64>, PathBuf)> = match &spec.sweep {
        Some(s) => s
            .iyy_scale
            .iter()
            .map(|k| (Some(*k), out.join(format!("iyy_{k}"))))
            .collect(),
        None => vec![(None, out.clone())],
    };
    // Refuse to mix with an earlier campaign's parts unless resuming.
    for (_, dir) in &points {
        let runs = dir.join("runs");
        let has_parts = std::fs::read_dir(&runs)
            .map(|d| {
                d.flatten()
                    .any(|e| e.file_name().to_string_lossy().ends_with(".parquet"))
            })
            .unwrap_or(false);
        if has_parts && !opts.resume {
            return Err(CampaignError::Usage(format!("{} already holds parts of a campaign: pass --resume to finish it, or choose another --out", runs.display())));
        }
    }
    let choice = opts.backend.unwrap_or(spec.backend);
    let be: Box<dyn Backend> = backend::open(choice, &mut |l| eprintln!("{l}"))?;
    let settings: SimSettings = spec.sim_settings();
    let nominal = Vehicle::default();
    let n_chunks = spec.runs.div_ceil(spec.chunk);
    let mine: Vec<usize> = (0..n_chunks)
        .filter(|c| opts.shard.map(|(i, n)| c % n == i).unwrap_or(true))
        .collect();
    let total = mine.len() * points.len();
    let bar = if opts.progress && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let b =
            indicatif::ProgressBar::new((total * spec.chunk).min(spec.runs * points.len()) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:40}] {pos}/{len} runs, {per_sec}, eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message(spec.name.clone());
        Some(b)
    } else {
        None
    };
    let (mut ran, mut skipped) = (0usize, 0usize);
    let mut stopped = false;
    for (point, dir) in &points {
        let gains_iyy = point.unwrap_or(1.0);
        let (schedule, m_f_ref, key) = reference_and_schedule(&cache, spec.variant, gains_iyy)?;
        let runs_dir = dir.join("runs");
        std::fs::create_dir_all(&runs_dir).map_err(io(&runs_dir))?;
        std::fs::write(dir.join("spec.toml"), &spec.text).map_err(io(dir))?;
        let meta = serde_json::json!({"m_f_point_mass_kg": m_f_ref, "schedule_cache_key": key, "sweep_iyy_scale": point});
        std::fs::write(dir.join("campaign.json"), meta.to_string()).map_err(io(dir))?;
        for &c in &mine {
            let path = runs_dir.join(format!("part-{c:05}.parquet"));
            if path.exists() {
                skipped += 1;
                if let Some(b) = &bar {
                    b.inc(spec.chunk as u64);
                }
                continue;
            }
            if opts.max_chunks.map(|m| ran >= m).unwrap_or(false) {
                stopped = true;
                break;
            }
            let first = c * spec.chunk;
            let last = (first + spec.chunk).min(spec.runs);
            let devs: Vec<[f64; PARAMETERS.len()]> =
                (first..last).map(|i| deviations(&spec, i)).collect();
            let mut params: Vec<_> = devs.iter().map(|d| run_params(&spec, d)).collect();
            if let Some(k) = point {
                for p in &mut params {
                    p.iyy_scale *= k;
                }
            }
            let res = be.run_batch(&schedule, &nominal, &params, &settings)?;
            let mut t = part_table(&spec, first, &devs, &res, point.unwrap_or(1.0));
            t.meta("spec", spec.text.clone());
            t.meta("spec_file", spec_path.display().to_string());
            t.meta("ascentmc_version", env!("CARGO_PKG_VERSION"));
            t.meta("git_revision", super::GIT_REV);
            t.meta("backend", be.name());
            t.meta("backend_mode", be.mode());
            t.meta("integrator", crate::sim::step::describe(&settings));
            t.meta(
                "gimbal_limit_deg",
                crate::sim::gimbal_limit_text(settings.gimbal_limit),
            );
            t.meta(
                "sim_settings",
                serde_json::to_string(&settings).unwrap_or_default(),
            );
            t.meta("seed", spec.seed.to_string());
            t.meta("sampling", format!("{:?}", spec.sampling).to_lowercase());
            t.meta("chunk", format!("{c} of {n_chunks} (runs {first}..{last})"));
            t.meta("schedule_cache_key", key.clone());
            t.meta(
                "inner_gain_variant",
                format!("{:?}", spec.variant).to_lowercase(),
            );
            t.meta("gains_iyy_scale", gains_iyy.to_string());
            t.write_parquet(&path)?;
            ran += 1;
            if let Some(b) = &bar {
                b.inc((last - first) as u64);
            }
        }
        if stopped {
            break;
        }
    }
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let complete = !stopped
        && points.iter().all(|(_, d)| {
            (0..n_chunks).all(|c| d.join("runs").join(format!("part-{c:05}.parquet")).exists())
        });
    if complete {
        crate::report::campaign::write_report(&out).map_err(CampaignError::Report)?;
    }
    Ok(CampaignOutcome {
        out,
        chunks_run: ran,
        chunks_skipped: skipped,
        complete,
        backend: be.name(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}
