//! Running a campaign: reference and schedule from a cache keyed by everything they depend
//! on, chunks of runs on the chosen backend, one Parquet part per chunk written under a
//! temporary name and renamed when complete (a kill loses at most the chunk in flight),
//! `--resume` to finish, `--shard I/N` for a deterministic slice (chunk c belongs to shard
//! c mod N, so the shards' parts together are exactly the unsharded campaign's).

use super::lock;
use super::manifest::{
    part_path, point_dir, point_label, shard_chunks, verify_part, Manifest, PartRecord, MANIFEST,
};
use crate::backend::{self, Backend, BackendChoice};
use crate::campaign::definition::inputs::{self, Deviations, INPUTS};
use crate::campaign::definition::sampling;
use crate::campaign::definition::spec::{Spec, SpecError};
use crate::guidance::inner::Variant;
use crate::guidance::schedule::Schedule;
use crate::guidance::{build, ScheduleOptions};
use crate::model::constants::{APOGEE_TARGET, PERIGEE_TARGET, RE};
use crate::model::Vehicle;
use crate::ocp::{Problem, Reference, SolveSettings};
use crate::output::{Column, Table};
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
    /// Where reference/schedule caches live (default: `default_cache_dir`).
    pub cache: Option<PathBuf>,
    /// Leave the report to a later `ascentmc report` (a Slurm array's dependent job) even when
    /// this process completes the campaign.
    pub skip_report: bool,
}

/// What a campaign did.
#[derive(Clone, Debug)]
pub struct CampaignOutcome {
    pub out: PathBuf,
    pub chunks_run: usize,
    pub chunks_skipped: usize,
    /// Parts found damaged (unreadable, truncated, altered, of another campaign) and run again.
    pub chunks_repaired: usize,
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
pub(crate) fn fnv64(data: &[u8]) -> u64 {
    crate::output::fnv64(data)
}

/// The default reference/schedule cache: $ASCENTMC_CACHE_DIR, else $XDG_CACHE_HOME/ascentmc,
/// else ~/.cache/ascentmc, else `<out>/.cache` (never a folder beside `--out`).
pub fn default_cache_dir(out: &Path) -> PathBuf {
    if let Some(d) = std::env::var_os("ASCENTMC_CACHE_DIR").filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME").filter(|d| !d.is_empty()) {
        return PathBuf::from(d).join("ascentmc");
    }
    if let Some(h) = std::env::var_os("HOME").filter(|d| !d.is_empty()) {
        return PathBuf::from(h).join(".cache").join("ascentmc");
    }
    out.join(".cache")
}

/// The cache key of a schedule: the build fingerprint (every source that decides the numbers),
/// the problem, the solver settings and the schedule options.
pub fn schedule_cache_key(variant: Variant, iyy_scale: f64) -> (String, String) {
    let opts = ScheduleOptions {
        variant,
        iyy_scale,
        ..ScheduleOptions::default()
    };
    let key_src = serde_json::json!({
        "build_fingerprint": crate::build_info::BUILD_FINGERPRINT, "problem": Problem::default(), "settings": SolveSettings::default(), "schedule": opts,
    })
    .to_string();
    (format!("{:016x}", fnv64(key_src.as_bytes())), key_src)
}

/// Reference and schedule for (variant, gains Iyy scale), from the cache or solved and stored.
/// A cache entry is a folder written under a temporary name and renamed into place, so
/// concurrent shards never see half an entry; the first rename wins and the others use it.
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
    let (key, key_src) = schedule_cache_key(variant, iyy_scale);
    let dir = cache.join(&key);
    let read = |dir: &Path| -> Option<(Schedule, f64)> {
        let s = Schedule::read_parquet(&dir.join("schedule.parquet")).ok()?;
        let m = std::fs::read_to_string(dir.join("reference.json")).ok()?;
        let v: serde_json::Value = serde_json::from_str(&m).ok()?;
        (v["key_source"].as_str() == Some(key_src.as_str())).then_some(())?;
        Some((s, v["m_f_kg"].as_f64()?))
    };
    if let Some((s, mf)) = read(&dir) {
        return Ok((s, mf, key));
    }
    let r = Reference::solve(&problem, &settings).map_err(crate::guidance::GuidanceError::from)?;
    let g = build(&r, &opts)?;
    std::fs::create_dir_all(cache).map_err(io(cache))?;
    let tmp = crate::output::temp_path(&dir);
    std::fs::create_dir_all(&tmp).map_err(io(&tmp))?;
    let meta =
        serde_json::json!({"m_f_kg": r.last().m, "summary": r.summary(), "key_source": key_src});
    let written = g
        .schedule
        .write_parquet(&tmp.join("schedule.parquet"))
        .map_err(CampaignError::from)
        .and_then(|_| {
            crate::output::write_atomic(
                &tmp.join("reference.json"),
                serde_json::to_string_pretty(&meta)
                    .unwrap_or_default()
                    .as_bytes(),
            )
            .map_err(CampaignError::from)
        });
    if let Err(e) = written {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if std::fs::rename(&tmp, &dir).is_err() {
        // Another process stored the same entry first (or a damaged one is in the way).
        let _ = std::fs::remove_dir_all(&tmp);
        if read(&dir).is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    Ok((g.schedule, r.last().m, key))
}

/// Where a part's rows come from: the campaign (spec name) and the engine that flew them.
pub struct Provenance<'a> {
    pub campaign: &'a str,
    /// "cpu" or "gpu".
    pub backend: &'a str,
    /// The GPU adapter's name, or "rayon" on the CPU.
    pub adapter: &'a str,
}

/// The columns of a chunk's part: identity and outcome, the inputs as flown (inputs::INPUTS),
/// the orbit, the insertion state at cutoff, control and loads, the integrator's counts.
pub(crate) fn part_table(
    spec: &Spec,
    first: usize,
    devs: &[Deviations],
    res: &[RunResult],
    iyy_point: f64,
    prov: &Provenance,
) -> Table {
    let n = res.len();
    let mut t = Table::default();
    t.push(
        "run_id",
        Column::I64((first..first + n).map(|i| i as i64).collect()),
    );
    t.push("campaign", Column::Str(vec![prov.campaign.to_string(); n]));
    t.push(
        "status",
        Column::Str(res.iter().map(|r| r.status.name().to_string()).collect()),
    );
    let ok = |r: &RunResult| {
        r.status == crate::sim::Status::Ok
            && ((r.perigee_alt - PERIGEE_TARGET) / 1e3).abs() <= spec.success.perigee_tol_km
            && ((r.apogee_alt - APOGEE_TARGET) / 1e3).abs() <= spec.success.apogee_tol_km
    };
    t.push("success", Column::Bool(res.iter().map(ok).collect()));
    let flown: Vec<[f64; inputs::N]> = devs
        .iter()
        .map(|d| inputs::flown(d, &inputs::run_params(d, spec.alpha_constraint)))
        .collect();
    for (j, input) in INPUTS.iter().enumerate() {
        t.push_f64(input.column, flown.iter().map(|d| d[j]).collect());
    }
    let col = |f: &dyn Fn(&RunResult) -> f64| res.iter().map(f).collect::<Vec<f64>>();
    t.push_f64("sweep_iyy_scale", vec![iyy_point; n]);
    t.push_f64("t_f_s", col(&|r| r.t_f));
    t.push_f64("m_f_kg", col(&|r| r.m_f));
    t.push_f64("perigee_km", col(&|r| r.perigee_alt / 1e3));
    t.push_f64("apogee_km", col(&|r| r.apogee_alt / 1e3));
    t.push_f64("a_re", col(&|r| r.a / RE));
    t.push_f64("e", col(&|r| r.e));
    t.push_f64("h_f_km", col(&|r| (r.x_f[0] - RE) / 1e3));
    t.push_f64("v_f_mps", col(&|r| r.x_f[2]));
    t.push_f64("gamma_f_deg", col(&|r| r.x_f[3].to_degrees()));
    t.push_f64("max_qbar_pa", col(&|r| r.max_qbar));
    t.push_f64(
        "max_qbar_alpha_pa_deg",
        col(&|r| r.max_qbar_alpha.to_degrees()),
    );
    t.push_f64("max_qbar_alpha_t_s", col(&|r| r.t_max_qbar_alpha));
    t.push_f64("max_qbar_alpha_h_km", col(&|r| r.h_max_qbar_alpha / 1e3));
    t.push_f64(
        "alpha_at_max_qbar_deg",
        col(&|r| r.alpha_at_max_qbar.to_degrees()),
    );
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
    t.push("backend", Column::Str(vec![prov.backend.to_string(); n]));
    t.push("adapter", Column::Str(vec![prov.adapter.to_string(); n]));
    t
}

/// Fly one chunk: runs whose deviations leave their physical domain are not flown (status
/// invalid_input), the rest go to the backend in one batch; results in input order.
pub fn fly_chunk(
    be: &dyn Backend,
    schedule: &Schedule,
    nominal: &Vehicle,
    settings: &SimSettings,
    params: &[crate::sim::RunParams],
    devs: &[Deviations],
) -> Result<Vec<RunResult>, CampaignError> {
    let valid: Vec<bool> = devs
        .iter()
        .map(|d| inputs::domain_violation(d).is_none())
        .collect();
    let fly: Vec<_> = params
        .iter()
        .zip(&valid)
        .filter(|(_, v)| **v)
        .map(|(p, _)| *p)
        .collect();
    let flown = be.run_batch(schedule, nominal, &fly, settings)?;
    if flown.len() != fly.len() {
        return Err(CampaignError::Usage(format!(
            "{}: {} results for {} runs",
            be.name(),
            flown.len(),
            fly.len()
        )));
    }
    let mut flown = flown.into_iter();
    Ok(params
        .iter()
        .zip(&valid)
        .map(|(p, v)| match v {
            true => flown.next().expect("one result per flown run (checked)"),
            false => RunResult::invalid_input(
                p.vehicle(nominal),
                p.m0,
                schedule.stage_mass,
                settings.alpha_switch_fraction,
            ),
        })
        .collect())
}

/// Remove temporary files left in `dir` by processes that no longer run.
fn remove_stale_temporaries(dir: &Path) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        if let Some((_, pid)) = crate::output::temp_owner(&n) {
            if pid != std::process::id() && !crate::output::process_alive(pid) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Any part files in a folder's runs/?
fn has_parts(dir: &Path) -> bool {
    std::fs::read_dir(dir.join("runs"))
        .map(|d| {
            d.flatten()
                .any(|e| e.file_name().to_string_lossy().ends_with(".parquet"))
        })
        .unwrap_or(false)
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
        spec.set_runs(n)
            .map_err(|m| CampaignError::Usage(format!("--runs {n}: {m}")))?;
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
    let cache = opts
        .cache
        .clone()
        .unwrap_or_else(|| default_cache_dir(&out));
    let points: Vec<(Option<f64>, PathBuf)> = match &spec.sweep {
        Some(s) => s
            .iyy_scale
            .iter()
            .map(|k| (Some(*k), point_dir(&out, Some(*k))))
            .collect(),
        None => vec![(None, out.clone())],
    };
    let choice = opts.backend.unwrap_or(spec.backend);
    let be: Box<dyn Backend> = backend::open(choice, &mut |l| eprintln!("{l}"))?;
    // Every sweep point's schedule before anything is written: a point that cannot be built
    // stops the campaign with nothing on disk.
    let schedules = points
        .iter()
        .map(|(p, _)| reference_and_schedule(&cache, spec.variant, p.unwrap_or(1.0)))
        .collect::<Result<Vec<_>, _>>()?;
    let keys: Vec<String> = schedules.iter().map(|s| s.2.clone()).collect();
    let mut manifest = Manifest::new(&spec, (&be.name(), &be.results_mode()), &keys);
    let _lock =
        lock::acquire(&out, opts.shard, &mut |m| eprintln!("{m}")).map_err(CampaignError::Usage)?;
    let existing = match Manifest::load(&out).map_err(CampaignError::Usage)? {
        Some(m) => Some(m),
        None => {
            if points.iter().any(|(_, d)| has_parts(d)) {
                return Err(CampaignError::Usage(format!(
                    "{} holds parts but no {MANIFEST}: not a \
                    campaign this version can check; choose another --out",
                    out.display()
                )));
            }
            if manifest.create(&out).map_err(CampaignError::Usage)? {
                None
            } else {
                // Another shard wrote it between our look and our write.
                Manifest::load(&out).map_err(CampaignError::Usage)?
            }
        }
    };
    if let Some(old) = existing {
        let diffs = old.differences(&manifest);
        let only_runs = !diffs.is_empty() && diffs.iter().all(|d| d.0 == "runs");
        if !(diffs.is_empty() || only_runs && opts.resume) {
            let list: Vec<String> = diffs
                .iter()
                .map(|(k, a, b)| format!("{k}: {a} there, {b} now"))
                .collect();
            return Err(CampaignError::Usage(format!(
                "{} holds a campaign that differs from this one in {}: nothing was run (same spec \
                    and options to resume it, or choose another --out)",
                out.display(),
                list.join("; ")
            )));
        }
        if only_runs {
            old.extension_allowed(&manifest)
                .map_err(CampaignError::Usage)?;
            eprintln!(
                "extending {} from {} to {} runs (run i depends on (seed, i) alone)",
                out.display(),
                old.runs(),
                manifest.runs()
            );
            manifest.provenance = old.provenance.clone();
            manifest.store(&out).map_err(CampaignError::Usage)?;
        } else {
            manifest = old;
        }
        if !opts.resume {
            let n_chunks = manifest.chunks();
            match opts.shard {
                None => {
                    return Err(CampaignError::Usage(format!(
                        "{} already holds this campaign: pass \
                        --resume to finish it, or choose another --out",
                        out.display()
                    )));
                }
                Some((i, n)) => {
                    let mine_present = points.iter().any(|(_, d)| {
                        shard_chunks(opts.shard, n_chunks)
                            .any(|c| part_path(&d.join("runs"), c).exists())
                    });
                    if mine_present {
                        return Err(CampaignError::Usage(format!(
                            "shard {i}/{n} of {} already has parts: pass --resume to finish it",
                            out.display()
                        )));
                    }
                }
            }
        }
    }
    let settings: SimSettings = spec.sim_settings();
    let nominal = Vehicle::default();
    let n_chunks = manifest.chunks();
    let mine = || shard_chunks(opts.shard, n_chunks);
    // Runs in my chunks, counted without walking them (a campaign may have 10^9 chunks): the
    // chunk range's length and its last element are O(1).
    let short = match mine().next_back() {
        Some(last) if last == n_chunks - 1 => spec.chunk - (spec.runs - last * spec.chunk),
        _ => 0,
    };
    let my_runs = (mine().len() * spec.chunk).saturating_sub(short) * points.len();
    let bar = if opts.progress && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let b = indicatif::ProgressBar::new(my_runs as u64);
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
    let (mut ran, mut skipped, mut repaired) = (0usize, 0usize, 0usize);
    let mut stopped = false;
    for ((point, dir), (schedule, m_f_ref, key)) in points.iter().zip(&schedules) {
        let gains_iyy = point.unwrap_or(1.0);
        let label = point_label(*point);
        let runs_dir = dir.join("runs");
        std::fs::create_dir_all(&runs_dir).map_err(io(&runs_dir))?;
        remove_stale_temporaries(&runs_dir);
        crate::output::write_atomic(&dir.join("spec.toml"), spec.text.as_bytes())?;
        let nom = super::histories::nominal_run(&spec, schedule, &nominal, &settings, *point);
        let meta = serde_json::json!({
            "m_f_point_mass_kg": m_f_ref,
            "schedule_cache_key": key,
            "sweep_iyy_scale": point,
            "campaign_id": manifest.campaign_id,
            "nominal_closed_loop": {
                "status": nom.status.name(),
                "m_f_kg": nom.m_f,
                "perigee_km": nom.perigee_alt / 1e3,
                "apogee_km": nom.apogee_alt / 1e3,
                "e": nom.e,
                "t_f_s": nom.t_f,
                "h_f_km": (nom.x_f[0] - RE) / 1e3,
                "v_f_mps": nom.x_f[2],
                "gamma_f_deg": nom.x_f[3].to_degrees(),
                "t_stage_s": nom.t_stage,
                "max_qbar_pa": nom.max_qbar,
                "max_qbar_alpha_pa_deg": nom.max_qbar_alpha.to_degrees(),
            },
        });
        crate::output::write_atomic(&dir.join("campaign.json"), meta.to_string().as_bytes())?;
        let hpath = dir.join(super::histories::HISTORIES);
        let fresh = super::histories::read(dir, &manifest.campaign_id).is_some();
        // The shard that owns chunk 0 records them (they depend on the spec alone).
        let owner = mine().next() == Some(0);
        if spec.report.histories > 0 && !fresh && owner {
            let mut t = super::histories::histories_table(
                &spec,
                schedule,
                &nominal,
                &settings,
                *point,
                spec.report.histories,
            );
            t.meta("campaign_id", manifest.campaign_id.clone());
            t.meta("campaign", spec.name.clone());
            t.write_parquet(&hpath)?;
        }
        for c in mine() {
            let path = part_path(&runs_dir, c);
            let first = c * spec.chunk;
            let last = (first + spec.chunk).min(spec.runs);
            if path.exists() {
                match verify_part(&path, &manifest, &label, c) {
                    Ok(_) => {
                        skipped += 1;
                        if let Some(b) = &bar {
                            b.inc((last - first) as u64);
                        }
                        continue;
                    }
                    Err(why) => {
                        eprintln!(
                            "{} is damaged ({why}): running chunk {c} again",
                            path.display()
                        );
                        std::fs::remove_file(&path).map_err(io(&path))?;
                        let _ = std::fs::remove_file(super::manifest::record_path(&path));
                        repaired += 1;
                    }
                }
            }
            if opts.max_chunks.map(|m| ran >= m).unwrap_or(false) {
                stopped = true;
                break;
            }
            let (devs, mut params): (Vec<Deviations>, Vec<_>) =
                (first..last).map(|i| sampling::run(&spec, i)).unzip();
            if let Some(k) = point {
                for p in &mut params {
                    p.iyy_scale *= k;
                }
            }
            let res = fly_chunk(be.as_ref(), schedule, &nominal, &settings, &params, &devs)?;
            let adapter = if be.kind() == "cpu" {
                "rayon".to_string()
            } else {
                be.name()
            };
            let prov = Provenance {
                campaign: &spec.name,
                backend: be.kind(),
                adapter: &adapter,
            };
            let mut t = part_table(&spec, first, &devs, &res, gains_iyy, &prov);
            t.meta("spec", spec.text.clone());
            t.meta("spec_file", spec_path.display().to_string());
            t.meta("ascentmc_version", env!("CARGO_PKG_VERSION"));
            t.meta("git_revision", crate::build_info::GIT_REV);
            t.meta("build_fingerprint", crate::build_info::BUILD_FINGERPRINT);
            t.meta("backend", be.kind());
            t.meta("adapter", adapter.clone());
            t.meta("backend_mode", be.mode());
            t.meta("integrator", crate::sim::run::describe(&settings));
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
            PartRecord {
                campaign_id: manifest.campaign_id.clone(),
                point: label.clone(),
                chunk: c,
                first_run: first,
                rows: last - first,
                content_hash: String::new(),
            }
            .stamp(&mut t);
            super::manifest::write_part(&path, &t)?;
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
        && points
            .iter()
            .all(|(_, d)| (0..n_chunks).all(|c| part_path(&d.join("runs"), c).exists()));
    if complete && !opts.skip_report {
        crate::campaign::analysis::report::write_report(&out, false)
            .map_err(CampaignError::Report)?;
    }
    Ok(CampaignOutcome {
        out,
        chunks_run: ran,
        chunks_skipped: skipped,
        chunks_repaired: repaired,
        complete,
        backend: be.name(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}
