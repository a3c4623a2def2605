//! Running a campaign: reference and schedule from a cache keyed by everything they depend
//! on, chunks of runs on the chosen backend, one Parquet part per chunk written under a
//! temporary name and renamed when complete, on its own thread while the next chunk flies (a
//! kill loses at most the chunk in flight and the part being written),
//! `--resume` to finish, `--shard I/N` for a deterministic slice (chunk c belongs to shard
//! c mod N, so the shards' parts together are exactly the unsharded campaign's).

use super::cache::{default_cache_dir, reference_and_schedules};
use super::error::{io, CampaignError};
use super::lock;
use super::manifest::{
    part_path, point_dir, point_label, shard_chunks, verify_part, Manifest, PartRecord, MANIFEST,
};
use super::parts::{fly_chunk, part_table, Provenance};
use super::progress::{Progress, Watch};
use crate::backend::{self, Backend, BackendChoice};
use crate::campaign::definition::inputs::Deviations;
use crate::campaign::definition::sampling;
use crate::campaign::definition::spec::Spec;
use crate::guidance::schedule::Schedule;
use crate::model::Vehicle;
use crate::output::Table;
use crate::sim::SimSettings;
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
    /// Watched from another thread (the Python package): runs done, and a stop asked for
    /// between chunks (the folder is left as a kill leaves it, finished by `resume`).
    pub watch: Option<std::sync::Arc<Watch>>,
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
    /// Stopped before its end (`max_chunks`, or a stop asked through `watch`).
    pub stopped: bool,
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

/// Run the campaign of the spec file `spec_path`.
pub fn run(spec_path: &Path, opts: &CampaignOptions) -> Result<CampaignOutcome, CampaignError> {
    run_spec(Spec::load(spec_path)?, spec_path, opts)
}

/// Run the campaign of spec text that was not read from a file (the Python package's TOML
/// strings and dicts): `origin` names it in errors and provenance, and its folder is where a
/// relative `vehicle = "..."` is looked for.
pub fn run_text(
    text: &str,
    origin: &Path,
    opts: &CampaignOptions,
) -> Result<CampaignOutcome, CampaignError> {
    run_spec(
        Spec::parse(text, &origin.display().to_string())?,
        origin,
        opts,
    )
}

/// Run the campaign of a parsed spec (`spec_path` names it in the parts' provenance).
pub fn run_spec(
    spec: Spec,
    spec_path: &Path,
    opts: &CampaignOptions,
) -> Result<CampaignOutcome, CampaignError> {
    let t0 = std::time::Instant::now();
    let spec = with_options(spec, spec_path, opts)?;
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
    // An epsilon study also flies each point's nominal with the gains kept at eps_b.
    let mut scales: Vec<f64> = points.iter().map(|(p, _)| p.unwrap_or(1.0)).collect();
    let kept_at = match scales.iter().position(|k| *k == 1.0) {
        Some(i) => i,
        None => {
            scales.push(1.0);
            scales.len() - 1
        }
    };
    let mut schedules = reference_and_schedules(&cache, spec.vehicle, spec.variant, &scales)?;
    let kept_gains = spec.study.is_some().then(|| schedules[kept_at].0.clone());
    schedules.truncate(points.len());
    let keys: Vec<String> = schedules.iter().map(|s| s.2.clone()).collect();
    let manifest = Manifest::new(&spec, (&be.name(), &be.results_mode()), &keys);
    let _lock =
        lock::acquire(&out, opts.shard, &mut |m| eprintln!("{m}")).map_err(CampaignError::Usage)?;
    let manifest = join(&out, manifest, &points, opts)?;
    super::manifest::write_input_copies(&out, &spec)?;
    if spec.study.is_some() {
        // The eps -> 0 limit the study's closed loops are drawn against.
        if let Some(t) = super::cache::cached_reduced_optimum(&cache, &keys[0]) {
            t.write_parquet(&out.join(super::cache::REDUCED_OPTIMUM))?;
        }
    }
    let n_chunks = manifest.chunks();
    // The runs this process does, over every sweep point.
    let total = my_runs(&spec, opts, n_chunks) * points.len();
    let job = Job {
        spec: &spec,
        spec_path,
        manifest: &manifest,
        be: be.as_ref(),
        settings: spec.sim_settings(),
        nominal: Vehicle::of(spec.vehicle),
        n_chunks,
        opts,
        kept_gains,
        progress: Progress::new(opts.progress, &spec.name, total),
    };
    if let Some(w) = &opts.watch {
        w.set_total(total);
    }
    let mut tally = Tally::default();
    for ((point, dir), (schedule, m_f_ref, key)) in points.iter().zip(&schedules) {
        let histories = job.record_point(*point, dir, schedule, *m_f_ref, key)?;
        // The histories are encoded and written on a thread of their own while the chunks fly
        // (one thread's work that would otherwise leave the other cores idle); a flight's
        // error comes first, then the histories'.
        let (flown, written) = std::thread::scope(|sc| {
            let writer = histories.map(|(path, t)| sc.spawn(move || t.write_parquet(&path)));
            let flown = job.fly_point(*point, dir, schedule, key, &mut tally);
            let written = writer.map(|w| w.join().expect("the histories writer panicked"));
            (flown, written)
        });
        let flown = flown?;
        written.transpose()?;
        if !flown {
            tally.stopped = true;
            break;
        }
    }
    job.progress.finish();
    let complete = !tally.stopped
        && points.iter().all(|(_, d)| {
            super::manifest::present_parts(&d.join("runs"), n_chunks)
                .is_ok_and(|p| p.parts.len() == n_chunks)
        });
    Ok(CampaignOutcome {
        out,
        chunks_run: tally.ran,
        chunks_skipped: tally.skipped,
        chunks_repaired: tally.repaired,
        complete,
        backend: be.name(),
        seconds: t0.elapsed().as_secs_f64(),
        stopped: tally.stopped,
    })
}

/// The spec with the command line's --runs, and the shard checked.
fn with_options(
    mut spec: Spec,
    spec_path: &Path,
    opts: &CampaignOptions,
) -> Result<Spec, CampaignError> {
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
    Ok(spec)
}

/// The folder's manifest this process joins: `manifest` written where there is none; else the
/// one there, which must describe the same campaign (or the same one with more runs, to extend
/// it with --resume); without --resume only a shard with no parts yet may join.
fn join(
    out: &Path,
    mut manifest: Manifest,
    points: &[(Option<f64>, PathBuf)],
    opts: &CampaignOptions,
) -> Result<Manifest, CampaignError> {
    let existing = match Manifest::load(out).map_err(CampaignError::Usage)? {
        Some(m) => m,
        None => {
            if points.iter().any(|(_, d)| has_parts(d)) {
                return Err(CampaignError::Usage(format!(
                    "{} holds parts but no {MANIFEST}: not a \
                    campaign this version can check; choose another --out",
                    out.display()
                )));
            }
            if manifest.create(out).map_err(CampaignError::Usage)? {
                return Ok(manifest);
            }
            // Another shard wrote it between our look and our write.
            match Manifest::load(out).map_err(CampaignError::Usage)? {
                Some(m) => m,
                None => return Ok(manifest),
            }
        }
    };
    let old = existing;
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
        manifest.store(out).map_err(CampaignError::Usage)?;
    } else {
        manifest = old;
    }
    if !opts.resume {
        refuse_without_resume(out, &manifest, points, opts)?;
    }
    Ok(manifest)
}

/// A folder holding this campaign is joined without --resume only by a shard none of whose
/// parts is there yet.
fn refuse_without_resume(
    out: &Path,
    manifest: &Manifest,
    points: &[(Option<f64>, PathBuf)],
    opts: &CampaignOptions,
) -> Result<(), CampaignError> {
    let n_chunks = manifest.chunks();
    match opts.shard {
        None => Err(CampaignError::Usage(format!(
            "{} already holds this campaign: pass \
            --resume to finish it, or choose another --out",
            out.display()
        ))),
        Some((i, n)) => {
            // One listing per point (the cost is the parts there, not the chunks planned).
            let mine_present = points.iter().any(|(_, d)| {
                super::manifest::present_parts(&d.join("runs"), n_chunks)
                    .map(|p| p.parts.keys().any(|c| c % n == i))
                    .unwrap_or(false)
            });
            if mine_present {
                return Err(CampaignError::Usage(format!(
                    "shard {i}/{n} of {} already has parts: pass --resume to finish it",
                    out.display()
                )));
            }
            Ok(())
        }
    }
}

/// Runs in this process's chunks (of one sweep point), counted without walking them (a
/// campaign may have 10^9 chunks): the chunk range's length and its last element are O(1).
fn my_runs(spec: &Spec, opts: &CampaignOptions, n_chunks: usize) -> usize {
    let mine = shard_chunks(opts.shard, n_chunks);
    let short = match mine.clone().next_back() {
        Some(last) if last == n_chunks - 1 => spec.chunk - (spec.runs - last * spec.chunk),
        _ => 0,
    };
    (mine.len() * spec.chunk).saturating_sub(short)
}

/// Chunks run, found complete, found damaged and run again; whether a --max-chunks stop came.
#[derive(Default)]
struct Tally {
    ran: usize,
    skipped: usize,
    repaired: usize,
    stopped: bool,
}

/// What every chunk of this process shares.
struct Job<'a> {
    spec: &'a Spec,
    spec_path: &'a Path,
    manifest: &'a Manifest,
    be: &'a dyn Backend,
    settings: SimSettings,
    nominal: Vehicle,
    n_chunks: usize,
    opts: &'a CampaignOptions,
    /// An epsilon study's schedule at eps_b, for each point's nominal with the gains kept.
    kept_gains: Option<Schedule>,
    progress: Progress,
}

impl Job<'_> {
    /// `n` runs done (flown here, or found complete): the progress and the watch told.
    fn advance(&self, n: usize, flown: bool) {
        if flown {
            self.progress.flown(n);
        } else {
            self.progress.found(n);
        }
        if let Some(w) = &self.opts.watch {
            w.add_done(n);
        }
    }

    /// This process's chunks.
    fn mine(&self) -> impl DoubleEndedIterator<Item = usize> + ExactSizeIterator {
        shard_chunks(self.opts.shard, self.n_chunks)
    }

    /// What a sweep point's folder records beside its parts: the spec, campaign.json (the
    /// point-mass optimum, the cache key, the nominal closed loop) and the histories flown (by
    /// the shard owning chunk 0, where they are not there already; they depend on the spec
    /// alone): the histories table with the path to write it to.
    fn record_point(
        &self,
        point: Option<f64>,
        dir: &Path,
        schedule: &Schedule,
        m_f_ref: f64,
        key: &str,
    ) -> Result<Option<(PathBuf, Table)>, CampaignError> {
        let (spec, settings, nominal) = (self.spec, &self.settings, &self.nominal);
        let runs_dir = dir.join("runs");
        std::fs::create_dir_all(&runs_dir).map_err(io(&runs_dir))?;
        remove_stale_temporaries(&runs_dir);
        remove_stale_temporaries(&dir.join(super::manifest::RECORDS));
        crate::output::write_atomic(&dir.join("spec.toml"), spec.text.as_bytes())?;
        let re = nominal.def.planet.radius;
        let mut history = Vec::new();
        let nom = super::histories::nominal_run(
            spec,
            (schedule, nominal, settings),
            point,
            spec.study.is_some().then_some(&mut history),
        );
        let mut meta = serde_json::json!({
            "m_f_point_mass_kg": m_f_ref,
            "schedule_cache_key": key,
            "sweep_iyy_scale": point,
            "campaign_id": self.manifest.campaign_id,
            "nominal_closed_loop": super::histories::nominal_json(&nom, re),
        });
        if let Some(kept) = &self.kept_gains {
            // The study's comparisons, each the nominal closed loop: the gains kept at eps_b
            // (an inertia error the gains were not redesigned for), and the pitch-rate
            // reference switched.
            let kept_run =
                super::histories::nominal_run(spec, (kept, nominal, settings), point, None);
            let mut switched = *settings;
            switched.law.pitch_rate_reference = !settings.law.pitch_rate_reference;
            let q_run =
                super::histories::nominal_run(spec, (schedule, nominal, &switched), point, None);
            meta["study_nominals"] = serde_json::json!({
                "gains_kept": super::histories::nominal_json(&kept_run, re),
                "pitch_rate_reference_switched": super::histories::nominal_json(&q_run, re),
                "pitch_rate_reference_switched_to": switched.law.pitch_rate_reference,
            });
            meta["collapse"] = self.collapse(dir, point.unwrap_or(1.0))?;
            let mut t = crate::sim::history::history_table(
                &history,
                &super::histories::nominal_params(spec, point),
                settings,
                re,
            );
            t.meta("campaign_id", self.manifest.campaign_id.clone());
            t.write_parquet(&dir.join(super::histories::NOMINAL_HISTORY))?;
        }
        crate::output::write_atomic(&dir.join("campaign.json"), meta.to_string().as_bytes())?;
        let hpath = dir.join(super::histories::HISTORIES);
        let fresh = super::histories::recorded(dir, &self.manifest.campaign_id);
        let owner = self.mine().next() == Some(0);
        if spec.report.histories > 0 && !fresh && owner {
            let mut t = super::histories::histories_table(
                spec,
                schedule,
                nominal,
                settings,
                point,
                spec.report.histories,
            );
            t.meta("campaign_id", self.manifest.campaign_id.clone());
            t.meta("campaign", spec.name.clone());
            return Ok(Some((hpath, t)));
        }
        Ok(None)
    }

    /// An epsilon study point's collapse check (super::collapse) written to its folder `dir`;
    /// what campaign.json says of it. A moment-arm vehicle that cannot be solved is said
    /// there, not a failure of the study.
    fn collapse(&self, dir: &Path, iyy_point: f64) -> Result<serde_json::Value, CampaignError> {
        let path = dir.join(super::collapse::COLLAPSE);
        let n = self.spec.study.as_ref().map_or(0, |s| s.collapse_runs);
        let _ = std::fs::remove_file(&path);
        if n == 0 {
            return Ok(serde_json::Value::Null);
        }
        let arm_scale = 1.0 / iyy_point;
        Ok(
            match super::collapse::fly_arm_route(self.spec, iyy_point, n, &self.settings) {
                Ok(t) => {
                    t.write_parquet(&path)?;
                    serde_json::json!({"arm_scale": arm_scale, "runs": t.rows()})
                }
                Err(e) => serde_json::json!({"arm_scale": arm_scale, "error": e.to_string()}),
            },
        )
    }

    /// Every chunk of this process at a sweep point: a part already there and verified is
    /// kept, a damaged one flown again, a missing one flown. Each part is encoded and written
    /// on a thread of its own while the next chunk flies (one thread's work that would leave
    /// the other cores idle), and waited for before the next part's write begins and before
    /// this returns: a kill loses at most the chunk in flight and the part being written. False
    /// where --max-chunks or the watch stopped it.
    fn fly_point(
        &self,
        point: Option<f64>,
        dir: &Path,
        schedule: &Schedule,
        key: &str,
        tally: &mut Tally,
    ) -> Result<bool, CampaignError> {
        std::thread::scope(|sc| {
            // The part being written, with its runs.
            let mut writing: Option<(std::thread::ScopedJoinHandle<_>, usize)> = None;
            // The part being written done: its runs counted (its error, if any).
            let written = |w: Option<(std::thread::ScopedJoinHandle<_>, usize)>| match w {
                Some((h, n)) => {
                    let r: Result<(), crate::output::OutputError> =
                        h.join().expect("a part's writer panicked");
                    r?;
                    self.advance(n, true);
                    Ok::<_, CampaignError>(())
                }
                None => Ok(()),
            };
            let spec = self.spec;
            let label = point_label(point);
            let runs_dir = dir.join("runs");
            for c in self.mine() {
                let path = part_path(&runs_dir, c);
                let (first, last) = (c * spec.chunk, ((c + 1) * spec.chunk).min(spec.runs));
                if path.exists() {
                    match verify_part(&path, self.manifest, &label, c) {
                        Ok(_) => {
                            tally.skipped += 1;
                            self.advance(last - first, false);
                            continue;
                        }
                        Err(why) => {
                            eprintln!(
                                "{} is damaged ({why}): running chunk {c} again",
                                path.display()
                            );
                            std::fs::remove_file(&path).map_err(io(&path))?;
                            super::manifest::remove_record(&path);
                            tally.repaired += 1;
                        }
                    }
                }
                let watch_stop = self.opts.watch.as_ref().is_some_and(|w| w.stop_asked());
                if watch_stop || self.opts.max_chunks.is_some_and(|m| tally.ran >= m) {
                    written(writing.take())?;
                    return Ok(false);
                }
                // A flight's error first, then the part before it's.
                let flown = self.fly_part(point, schedule, key, &label, c);
                let before = written(writing.take());
                let t = flown?;
                before?;
                writing = Some((
                    sc.spawn(move || super::manifest::write_part(&path, &t)),
                    last - first,
                ));
                tally.ran += 1;
            }
            written(writing.take())?;
            Ok(true)
        })
    }

    /// Chunk `c` at a sweep point flown, as its part's table with its metadata and record.
    fn fly_part(
        &self,
        point: Option<f64>,
        schedule: &Schedule,
        key: &str,
        label: &str,
        c: usize,
    ) -> Result<Table, CampaignError> {
        let (spec, be, settings) = (self.spec, self.be, &self.settings);
        let gains_iyy = point.unwrap_or(1.0);
        let (first, last) = (c * spec.chunk, ((c + 1) * spec.chunk).min(spec.runs));
        let (devs, mut params): (Vec<Deviations>, Vec<_>) =
            (first..last).map(|i| sampling::run(spec, i)).unzip();
        if let Some(k) = point {
            for p in &mut params {
                p.iyy_scale *= k;
            }
        }
        let res = fly_chunk(be, schedule, &self.nominal, settings, &params, &devs)?;
        let adapter = be.adapter();
        let prov = Provenance {
            campaign: &spec.name,
            backend: be.kind(),
            adapter: &adapter,
        };
        let mut t = part_table(spec, first, &devs, &res, gains_iyy, &prov);
        t.meta("spec", spec.text_for_parts());
        t.meta("spec_file", self.spec_path.display().to_string());
        t.meta("vehicle", spec.vehicle.text.clone());
        t.meta("vehicle_file", spec.vehicle.file.clone());
        if !spec.files.is_empty() {
            t.meta(
                super::manifest::NAMED_FILES_KEY,
                serde_json::to_string(&spec.files).unwrap_or_default(),
            );
        }
        t.meta("ascentmc_version", crate::build_info::VERSION);
        t.meta("git_revision", crate::build_info::GIT_REV);
        t.meta("build_fingerprint", crate::build_info::BUILD_FINGERPRINT);
        t.meta("backend", be.kind());
        t.meta("adapter", adapter.clone());
        t.meta("backend_mode", be.mode());
        t.meta("integrator", crate::sim::run::describe(settings));
        t.meta(
            "gimbal_limit_deg",
            crate::sim::gimbal_limit_text(settings.gimbal_limit),
        );
        t.meta(
            "sim_settings",
            serde_json::to_string(settings).unwrap_or_default(),
        );
        t.meta("seed", spec.seed.to_string());
        t.meta("sampling", format!("{:?}", spec.sampling).to_lowercase());
        t.meta(
            "chunk",
            format!("{c} of {} (runs {first}..{last})", self.n_chunks),
        );
        t.meta("schedule_cache_key", key.to_string());
        t.meta(
            "inner_gain_variant",
            format!("{:?}", spec.variant).to_lowercase(),
        );
        t.meta("gains_iyy_scale", gains_iyy.to_string());
        PartRecord {
            campaign_id: self.manifest.campaign_id.clone(),
            point: label.to_string(),
            chunk: c,
            first_run: first,
            rows: last - first,
            content_hash: String::new(),
        }
        .stamp(&mut t);
        Ok(t)
    }
}
