//! The campaign manifest (`<out>/manifest.json`), written before any run: everything that
//! decides a campaign's numbers (the spec's text and effective values after command-line
//! overrides, the backend and its precision, the build fingerprint, the schedules' cache
//! keys), and an id derived from them that every part records. `--resume`, a shard joining a
//! running campaign, and `report` compare against it field by field; each part carries its
//! own record (campaign id, chunk, run range, rows, content hash) in its Parquet metadata and
//! is verified against it before it counts.

use crate::campaign::definition::spec::{Sampling, Spec};
use crate::output::{fnv64, write_atomic, Table};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Manifest file name inside a campaign folder.
pub(crate) const MANIFEST: &str = "manifest.json";

/// What a campaign is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: u32,
    /// Hash of every field but `runs` (an extended Monte Carlo campaign keeps its id).
    pub campaign_id: String,
    /// The compared fields, by name.
    pub fields: BTreeMap<String, serde_json::Value>,
    /// Recorded, not compared: git revision, when and where it was first written.
    pub provenance: serde_json::Value,
}

impl Manifest {
    /// The manifest of `spec` (runs already overridden) on `backend` (name, mode) with the
    /// schedules' cache keys (one per sweep point).
    pub fn new(spec: &Spec, backend: (&str, &str), schedule_keys: &[String]) -> Manifest {
        let mut f = BTreeMap::new();
        let mut put = |k: &str, v: serde_json::Value| {
            f.insert(k.to_string(), v);
        };
        put("spec_name", spec.name.clone().into());
        put("spec", spec_values(&spec.text));
        put("runs", spec.runs.into());
        put("vehicle", spec.vehicle.name.clone().into());
        put("vehicle_hash", spec.vehicle.hash().into());
        put("seed", spec.seed.to_string().into());
        put(
            "sampling",
            serde_json::to_value(spec.sampling).unwrap_or_default(),
        );
        put("chunk", spec.chunk.into());
        put("alpha_constraint", spec.alpha_constraint.into());
        put("pitch_rate_reference", spec.pitch_rate_reference.into());
        if spec.unlimited_attitude {
            put("unlimited_attitude", true.into());
        }
        if spec.files.contains_key("wind.file") {
            // The table's numbers (not its comments or layout), as the vehicle's hash counts.
            let w = &spec.wind;
            let table = (&w.table_alt_km[..w.table_len], &w.table_mps[..w.table_len]);
            let json = serde_json::to_string(&table).unwrap_or_default();
            put(
                "wind_table_hash",
                format!("{:016x}", fnv64(json.as_bytes())).into(),
            );
        }
        put(
            "variant",
            serde_json::to_value(spec.variant).unwrap_or_default(),
        );
        put(
            "gimbal_limit_deg",
            crate::sim::gimbal_limit_json(spec.gimbal_limit),
        );
        put(
            "integration",
            serde_json::to_value(spec.integration).unwrap_or_default(),
        );
        put(
            "success",
            serde_json::to_value(spec.success).unwrap_or_default(),
        );
        put(
            "dispersions",
            serde_json::to_value(&spec.dispersions).unwrap_or_default(),
        );
        put(
            "sweep",
            serde_json::to_value(&spec.sweep).unwrap_or_default(),
        );
        if let Some(st) = &spec.study {
            put("study", serde_json::to_value(st).unwrap_or_default());
        }
        put(
            "cases",
            serde_json::to_value(&spec.cases).unwrap_or_default(),
        );
        put("backend", backend.0.into());
        put("backend_mode", backend.1.into());
        put(
            "build_fingerprint",
            crate::build_info::BUILD_FINGERPRINT.into(),
        );
        put(
            "schedule_cache_keys",
            serde_json::to_value(schedule_keys).unwrap_or_default(),
        );
        let id_src: BTreeMap<_, _> = f.iter().filter(|(k, _)| k.as_str() != "runs").collect();
        let campaign_id = format!(
            "{:016x}",
            fnv64(
                serde_json::to_string(&id_src)
                    .unwrap_or_default()
                    .as_bytes()
            )
        );
        Manifest {
            format: 1,
            campaign_id,
            fields: f,
            provenance: serde_json::json!({
                "git_revision": crate::build_info::GIT_REV,
                "ascentmc_version": crate::build_info::VERSION,
                "written": crate::output::rfc3339_utc(std::time::SystemTime::now()),
                "vehicle_file": spec.vehicle.file,
                "inputs": input_copies(spec)
                    .iter()
                    .map(|c| (c.path.clone(), serde_json::json!({
                        "from": c.from,
                        "fnv64": format!("{:016x}", fnv64(c.text.as_bytes())),
                    })))
                    .collect::<serde_json::Map<_, _>>(),
            }),
        }
    }

    pub fn runs(&self) -> usize {
        self.fields["runs"].as_u64().unwrap_or(0) as usize
    }

    pub fn chunk(&self) -> usize {
        self.fields["chunk"].as_u64().unwrap_or(1).max(1) as usize
    }

    /// The campaign's points: the sweep's Iyy scales, or one point (None) without a sweep.
    pub fn points(&self) -> Vec<Option<f64>> {
        let sweep: Vec<f64> = self.fields["sweep"]["iyy_scale"]
            .as_array()
            .map(|v| v.iter().filter_map(|x| x.as_f64()).collect())
            .unwrap_or_default();
        if sweep.is_empty() {
            vec![None]
        } else {
            sweep.into_iter().map(Some).collect()
        }
    }

    pub fn chunks(&self) -> usize {
        self.runs().div_ceil(self.chunk())
    }

    /// The fields in which `other` differs from `self`, each to the key that differs
    /// (`dispersions.v0_mps.sigma`): (key, ours, theirs). A key of the spec's own values is left
    /// out where the field read from it differs too (`spec.dispersions...` beside
    /// `dispersions...`).
    pub fn differences(&self, other: &Manifest) -> Vec<(String, String, String)> {
        let (a, b) = (
            serde_json::to_value(&self.fields).unwrap_or_default(),
            serde_json::to_value(&other.fields).unwrap_or_default(),
        );
        let mut all = Vec::new();
        leaf_differences("", Some(&a), Some(&b), &mut all);
        let read: Vec<String> = all
            .iter()
            .filter(|d| !d.0.starts_with("spec."))
            .map(|d| d.0.clone())
            .collect();
        all.into_iter()
            .filter(|d| match d.0.strip_prefix("spec.") {
                Some(k) => {
                    let top = k.split(['.', '[']).next().unwrap_or(k);
                    !read.iter().any(|r| r.split(['.', '[']).next() == Some(top))
                }
                None => true,
            })
            .collect()
    }

    /// The manifest of the campaign folder `dir`, or why `dir` is not one (naming the
    /// campaigns inside it, if any).
    pub fn require(dir: &Path) -> Result<Manifest, String> {
        Manifest::load(dir)?.ok_or_else(|| {
            let inside: Vec<String> = std::fs::read_dir(dir)
                .map(|rd| {
                    rd.flatten()
                        .filter(|e| e.path().join(MANIFEST).exists())
                        .map(|e| e.file_name().to_string_lossy().to_string())
                        .collect()
                })
                .unwrap_or_default();
            if inside.is_empty() {
                format!("{} is not a campaign folder (no {MANIFEST})", dir.display())
            } else {
                format!(
                    "{} is not a campaign folder (no {MANIFEST}); the campaigns in it: {}",
                    dir.display(),
                    inside.join(", ")
                )
            }
        })
    }

    pub fn path(dir: &Path) -> PathBuf {
        dir.join(MANIFEST)
    }

    pub fn load(dir: &Path) -> Result<Option<Manifest>, String> {
        let p = Manifest::path(dir);
        match std::fs::read_to_string(&p) {
            Ok(t) => serde_json::from_str(&t)
                .map(Some)
                .map_err(|e| format!("{}: not a campaign manifest ({e})", p.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(format!("{}: {e}", p.display())),
        }
    }

    /// Write atomically (replacing any earlier one).
    pub(crate) fn store(&self, dir: &Path) -> Result<(), String> {
        let text = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        write_atomic(&Manifest::path(dir), text.as_bytes()).map_err(|e| e.to_string())
    }

    /// Write only if no manifest is there yet (atomic create: a temporary file hard-linked
    /// into place); false when another process wrote one first.
    pub(crate) fn create(&self, dir: &Path) -> Result<bool, String> {
        let text = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        let target = Manifest::path(dir);
        let tmp = crate::output::temp_path(&target);
        std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
        let r = std::fs::hard_link(&tmp, &target);
        let _ = std::fs::remove_file(&tmp);
        match r {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
            Err(e) => Err(format!("{}: {e}", target.display())),
        }
    }

    /// Whether raising `runs` from ours to `other`'s extends this campaign (Monte Carlo only:
    /// run i depends on (seed, i) alone; Latin hypercube and Sobol designs depend on the count).
    pub(crate) fn extension_allowed(&self, other: &Manifest) -> Result<(), String> {
        let (a, b) = (self.runs(), other.runs());
        if b < a {
            return Err(format!(
                "runs: the campaign has {a} runs; --resume cannot shrink it to {b} \
                (use another --out)"
            ));
        }
        let sampling: Sampling =
            serde_json::from_value(self.fields["sampling"].clone()).unwrap_or_default();
        if sampling != Sampling::Mc {
            return Err(format!(
                "runs: {a} -> {b}: only Monte Carlo campaigns can be extended \
                ({sampling:?} designs depend on the number of runs)"
            ));
        }
        if self.fields["cases"]
            .as_array()
            .map(|c| !c.is_empty())
            .unwrap_or(false)
        {
            return Err("runs: a campaign of fixed cases cannot be extended".into());
        }
        Ok(())
    }
}

/// The parts' metadata key of the files the spec names (key -> name and text, JSON).
pub(crate) const NAMED_FILES_KEY: &str = "named_files";

/// The folder of a campaign's copies of its input files, beside manifest.json.
pub const INPUTS: &str = "inputs";

/// A copy of an input file the campaign keeps in its folder.
pub(crate) struct InputCopy {
    /// Its path inside the campaign folder (`inputs/vehicle.toml`).
    pub path: String,
    /// Where it was read from, as the spec or the command named it.
    pub from: String,
    pub text: String,
}

/// The input files of `spec` as the campaign keeps them: the vehicle file and each file the
/// spec names (`wind.file`: `inputs/wind.csv`).
pub(crate) fn input_copies(spec: &Spec) -> Vec<InputCopy> {
    let mut v = vec![InputCopy {
        path: format!("{INPUTS}/vehicle.toml"),
        from: spec.vehicle.file.clone(),
        text: spec.vehicle.text.clone(),
    }];
    for (key, f) in &spec.files {
        let name = match key.as_str() {
            "wind.file" => "wind.csv".to_string(),
            other => other.replace('.', "_"),
        };
        v.push(InputCopy {
            path: format!("{INPUTS}/{name}"),
            from: f.name.clone(),
            text: f.text.clone(),
        });
    }
    v
}

/// Write the campaign's copies of its input files into `out/inputs/` (each atomically; a copy
/// changed on disk is put back as the campaign read it).
pub(crate) fn write_input_copies(
    out: &Path,
    spec: &Spec,
) -> Result<(), crate::output::OutputError> {
    let dir = out.join(INPUTS);
    std::fs::create_dir_all(&dir).map_err(|e| crate::output::OutputError::Io {
        path: dir.display().to_string(),
        source: e,
    })?;
    for c in input_copies(spec) {
        write_atomic(&out.join(&c.path), c.text.as_bytes())?;
    }
    Ok(())
}

/// What in the campaign folder `dir` no longer matches its manifest, a line each: a spec.toml
/// whose values differ (naming each differing key) and a copy in inputs/ whose bytes changed.
/// The results do not depend on them (the parts carry the spec and the files the runs read),
/// but a folder that says one thing and holds another misleads its reader.
pub fn folder_drift(dir: &Path, m: &Manifest) -> Vec<String> {
    let mut out = Vec::new();
    let mut specs = vec![dir.join("spec.toml")];
    for p in m.points().into_iter().filter(|p| p.is_some()) {
        specs.push(point_dir(dir, p).join("spec.toml"));
    }
    for path in specs {
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let shown = path
            .strip_prefix(dir)
            .unwrap_or(&path)
            .display()
            .to_string();
        let Ok(table) = text.parse::<toml::Table>() else {
            out.push(format!(
                "{shown} is no longer TOML; the campaign's spec is in its manifest and parts"
            ));
            continue;
        };
        let name = table
            .get("name")
            .and_then(|v| v.as_str())
            .map(str::to_string);
        let mut diffs = Vec::new();
        if let Some(n) = &name {
            if Some(n.as_str()) != m.fields["spec_name"].as_str() {
                diffs.push(format!(
                    "name is {n:?}, the campaign's {}",
                    m.fields["spec_name"]
                ));
            }
        }
        let mut found = Vec::new();
        leaf_differences(
            "",
            Some(&m.fields["spec"]),
            Some(&spec_values(&text)),
            &mut found,
        );
        for (k, ours, theirs) in found {
            diffs.push(format!("{k} is {theirs}, the campaign's {ours}"));
        }
        if !diffs.is_empty() {
            out.push(format!(
                "{shown} no longer matches the campaign in manifest.json: {} (the runs follow \
                the manifest)",
                diffs.join("; ")
            ));
        }
    }
    if let Some(inputs) = m.provenance["inputs"].as_object() {
        for (path, rec) in inputs {
            let want = rec["fnv64"].as_str().unwrap_or("");
            match std::fs::read(dir.join(path)) {
                Ok(bytes) => {
                    let got = format!("{:016x}", fnv64(&bytes));
                    if got != want {
                        out.push(format!(
                            "{path} was changed after the campaign copied it from {} (its bytes \
                            hash to {got}, the manifest records {want}); the runs flew the \
                            copy their parts carry",
                            rec["from"]
                        ));
                    }
                }
                Err(e) => out.push(format!(
                    "{path}: {e} (the campaign's copy of {}; its parts carry the text)",
                    rec["from"]
                )),
            }
        }
    }
    out
}

/// A part's record, as its Parquet metadata holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct PartRecord {
    pub campaign_id: String,
    pub point: String,
    pub chunk: usize,
    pub first_run: usize,
    pub rows: usize,
    pub content_hash: String,
}

impl PartRecord {
    /// Put the record into a part's metadata (content hash of the table as it is now).
    pub(crate) fn stamp(&self, t: &mut Table) {
        t.meta("campaign_id", self.campaign_id.clone());
        t.meta("sweep_point", self.point.clone());
        t.meta("part_chunk", self.chunk.to_string());
        t.meta("part_first_run", self.first_run.to_string());
        t.meta("part_rows", self.rows.to_string());
        t.meta(
            crate::output::CONTENT_HASH_KEY,
            format!("{:016x}", t.content_hash()),
        );
    }
}

/// The record of a part: the file's length and hash, written after the part itself (a part
/// without one was interrupted between the two and does not count). Kept in `records/` beside
/// `runs/`, so that `runs/` holds nothing but the parts and every reader takes it as a Parquet
/// dataset as it is (pyarrow, polars, DuckDB's `read_parquet('DIR/runs/*')`).
pub(crate) fn record_path(part: &Path) -> PathBuf {
    let name = part
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let runs = part.parent().unwrap_or(Path::new("."));
    runs.parent()
        .unwrap_or(Path::new("."))
        .join(RECORDS)
        .join(format!("{name}.record"))
}

/// The folder of the parts' records, beside `runs/`.
pub(crate) const RECORDS: &str = "records";

/// Where folders written before 0.x kept a part's record: hidden, inside `runs/` (read, never
/// written, so that their campaigns still resume and report).
fn legacy_record_path(part: &Path) -> PathBuf {
    let name = part
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    part.with_file_name(format!(".{name}.record"))
}

/// Remove a part's record, wherever it is kept.
pub(crate) fn remove_record(part: &Path) {
    let _ = std::fs::remove_file(record_path(part));
    let _ = std::fs::remove_file(legacy_record_path(part));
}

/// Write a part and then its record, each atomically.
pub(crate) fn write_part(path: &Path, t: &Table) -> Result<(), crate::output::OutputError> {
    let bytes = t.parquet_bytes(path)?;
    write_atomic(path, &bytes)?;
    let rec = serde_json::json!({"bytes": bytes.len(), "file_fnv64": format!("{:016x}", fnv64(&bytes)), "rows": t.rows()});
    let record = record_path(path);
    if let Some(dir) = record.parent() {
        std::fs::create_dir_all(dir).map_err(|e| crate::output::OutputError::Io {
            path: dir.display().to_string(),
            source: e,
        })?;
    }
    write_atomic(&record, rec.to_string().as_bytes())
}

/// The part file of chunk `c`.
pub(crate) fn part_path(runs_dir: &Path, c: usize) -> PathBuf {
    runs_dir.join(format!("part-{c:05}.parquet"))
}

/// Read and verify the part of chunk `c` of point `point` of campaign `m`: readable, its
/// record matching the manifest, the chunk's run range, its rows and its content hash. The
/// table back, or why it does not count.
pub(crate) fn verify_part(
    path: &Path,
    m: &Manifest,
    point: &str,
    c: usize,
) -> Result<Table, String> {
    let rec: Option<serde_json::Value> = std::fs::read_to_string(record_path(path))
        .or_else(|_| std::fs::read_to_string(legacy_record_path(path)))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let bytes = std::fs::read(path).map_err(|e| format!("unreadable ({e})"))?;
    let size_note = match &rec {
        Some(r) if r["bytes"].as_u64() != Some(bytes.len() as u64) => format!(
            "; {} bytes where its record says {} (truncated?)",
            bytes.len(),
            r["bytes"]
        ),
        _ => String::new(),
    };
    let t = Table::read_parquet(path).map_err(|e| format!("unreadable ({e}){size_note}"))?;
    let meta = |k: &str| t.meta_value(k).unwrap_or("").to_string();
    if meta("campaign_id") != m.campaign_id {
        return Err(format!(
            "belongs to another campaign (id {:?}, this one is {})",
            meta("campaign_id"),
            m.campaign_id
        ));
    }
    if meta("sweep_point") != point {
        return Err(format!(
            "belongs to sweep point {:?}, not {point:?}",
            meta("sweep_point")
        ));
    }
    let rec = rec.ok_or("it has no record beside it (its write was interrupted)")?;
    if !size_note.is_empty() {
        return Err(size_note.trim_start_matches("; ").to_string());
    }
    let got = format!("{:016x}", fnv64(&bytes));
    if rec["file_fnv64"].as_str() != Some(got.as_str()) {
        return Err(format!(
            "its bytes hash to {got}, its record says {} (altered on disk)",
            rec["file_fnv64"]
        ));
    }
    let first = c * m.chunk();
    let rows = m.chunk().min(m.runs().saturating_sub(first));
    if meta("part_chunk") != c.to_string() || meta("part_first_run") != first.to_string() {
        return Err(format!(
            "records chunk {} from run {}, expected chunk {c} from run {first}",
            meta("part_chunk"),
            meta("part_first_run")
        ));
    }
    if meta("part_rows") != rows.to_string() || t.rows() != rows {
        return Err(format!(
            "holds {} rows (record: {}), the chunk has {rows}",
            t.rows(),
            meta("part_rows")
        ));
    }
    let ids = t.f64("run_id").ok_or("no run_id column")?;
    if ids
        .iter()
        .enumerate()
        .any(|(k, id)| *id != (first + k) as f64)
    {
        return Err(format!(
            "its run_id column is not {first}..{}",
            first + rows
        ));
    }
    let want = meta(crate::output::CONTENT_HASH_KEY);
    let got = format!("{:016x}", t.content_hash());
    if want != got {
        return Err(format!("content hash {got} differs from its record {want}"));
    }
    Ok(t)
}

/// The chunks of shard I of N (chunk c belongs to shard c mod N; None: all of them), lazily.
pub(crate) fn shard_chunks(
    shard: Option<(usize, usize)>,
    n_chunks: usize,
) -> std::iter::StepBy<std::ops::Range<usize>> {
    let (first, stride) = shard.unwrap_or((0, 1));
    (first..n_chunks).step_by(stride)
}

/// The folder of a sweep point inside the campaign folder `out` (`out` itself without a sweep).
pub fn point_dir(out: &Path, point: Option<f64>) -> PathBuf {
    match point {
        Some(_) => out.join(point_label(point)),
        None => out.to_path_buf(),
    }
}

/// The sweep-point label of a point folder ("" for a campaign without a sweep).
pub fn point_label(point: Option<f64>) -> String {
    point.map(|k| format!("iyy_{k}")).unwrap_or_default()
}

/// The state of one chunk of a campaign folder (`ascentmc status`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum ChunkState {
    Done,
    Missing,
    /// A process that still runs is writing it (its temporary file is there).
    InFlight,
    Damaged {
        why: String,
    },
}

/// The chunk states of one sweep point, kept for the chunks that have a file (a part, or the
/// temporary of one in flight): the others are missing. Its size is the parts present, not
/// the chunks planned (a campaign may plan 10^9 chunks).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointStates {
    /// The point's label ("" without a sweep).
    pub label: String,
    /// Chunks planned.
    pub chunks: usize,
    /// The state of each chunk that is not missing.
    pub found: std::collections::BTreeMap<usize, ChunkState>,
    /// Parquet files in runs/ that are none of this campaign's parts (another campaign's, a
    /// copy, a chunk past the end): report refuses the folder while they are there.
    pub foreign: Vec<PathBuf>,
}

impl PointStates {
    /// The state of chunk `c`.
    pub fn state(&self, c: usize) -> ChunkState {
        self.found.get(&c).cloned().unwrap_or(ChunkState::Missing)
    }

    /// (done, missing, in flight, damaged) among the chunks of shard I of N (None: all).
    pub fn counts(&self, shard: Option<(usize, usize)>) -> (usize, usize, usize, usize) {
        let mine = |c: &usize| shard.is_none_or(|(i, n)| c % n == i);
        let count = |f: &dyn Fn(&ChunkState) -> bool| {
            self.found.iter().filter(|(c, s)| mine(c) && f(s)).count()
        };
        let (done, flight, damaged) = (
            count(&|s| *s == ChunkState::Done),
            count(&|s| *s == ChunkState::InFlight),
            count(&|s| matches!(s, ChunkState::Damaged { .. })),
        );
        let planned = shard_chunks(shard, self.chunks).len();
        (done, planned - done - flight - damaged, flight, damaged)
    }

    /// Every chunk done and nothing foreign.
    pub fn complete(&self) -> bool {
        self.foreign.is_empty() && self.counts(None).0 == self.chunks
    }
}

/// The files of a point's `runs/`, found by listing the folder once.
#[derive(Default)]
pub(crate) struct PresentParts {
    /// Chunk -> path of each part named as one of the campaign's chunks.
    pub parts: std::collections::BTreeMap<usize, PathBuf>,
    /// Every other Parquet file (foreign), sorted.
    pub foreign: Vec<PathBuf>,
    /// Chunks a live process is writing (its temporary `.part-NNNNN.parquet.PID.K.tmp`).
    pub in_flight: std::collections::BTreeSet<usize>,
}

/// The files of `runs` for a campaign of `n_chunks` chunks (a folder not there yet holds none).
pub(crate) fn present_parts(runs: &Path, n_chunks: usize) -> Result<PresentParts, String> {
    let mut found = PresentParts::default();
    let rd = match std::fs::read_dir(runs) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(found),
        Err(e) => return Err(format!("{}: {e}", runs.display())),
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if let Some((part, pid)) = crate::output::temp_owner(&name) {
            if let Some(c) = part_chunk(part).filter(|c| *c < n_chunks) {
                if crate::output::process_alive(pid) {
                    found.in_flight.insert(c);
                }
            }
            continue;
        }
        if !name.ends_with(".parquet") {
            continue;
        }
        match part_chunk(&name) {
            Some(c) if c < n_chunks => {
                found.parts.insert(c, e.path());
            }
            _ => found.foreign.push(e.path()),
        }
    }
    found.foreign.sort();
    Ok(found)
}

/// The chunk of a part file named `part-NNNNN.parquet` (as `part_path` names it).
fn part_chunk(name: &str) -> Option<usize> {
    let c = name
        .strip_prefix("part-")?
        .strip_suffix(".parquet")?
        .parse::<usize>()
        .ok()?;
    (name == format!("part-{c:05}.parquet")).then_some(c)
}

/// Every chunk's state, per sweep point, at the cost of the files present.
pub fn chunk_states(dir: &Path) -> Result<(Manifest, Vec<PointStates>), String> {
    let m = Manifest::require(dir)?;
    let mut out = Vec::new();
    for p in m.points() {
        let label = point_label(p);
        let runs = point_dir(dir, p).join("runs");
        let present = present_parts(&runs, m.chunks())?;
        let mut found: std::collections::BTreeMap<usize, ChunkState> = present
            .in_flight
            .iter()
            .map(|c| (*c, ChunkState::InFlight))
            .collect();
        // A part that is there counts as what it is, whatever is being written beside it.
        for (c, path) in &present.parts {
            let s = match verify_part(path, &m, &label, *c) {
                Ok(_) => ChunkState::Done,
                Err(why) => ChunkState::Damaged { why },
            };
            found.insert(*c, s);
        }
        out.push(PointStates {
            label,
            chunks: m.chunks(),
            found,
            foreign: present.foreign,
        });
    }
    Ok((m, out))
}

/// The spec's values as JSON, for the manifest: what it says, not how (comments, layout and key
/// order do not count), less the keys recorded in fields of their own (`name`, `runs`) or by
/// content (`vehicle`: the file's place may change, its hash may not).
fn spec_values(text: &str) -> serde_json::Value {
    let mut v: toml::Table = toml::from_str(text).unwrap_or_default();
    for k in ["name", "runs", "vehicle"] {
        v.remove(k);
    }
    serde_json::to_value(v).unwrap_or_default()
}

/// Where `a` and `b` differ below `path`, leaf by leaf (objects by key, arrays of one length
/// by index; anything else whole), each value shown in at most 80 characters.
fn leaf_differences(
    path: &str,
    a: Option<&serde_json::Value>,
    b: Option<&serde_json::Value>,
    out: &mut Vec<(String, String, String)>,
) {
    use serde_json::Value;
    let join = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    match (a, b) {
        (Some(Value::Object(x)), Some(Value::Object(y))) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                leaf_differences(&join(k), x.get(k), y.get(k), out);
            }
        }
        (Some(Value::Array(x)), Some(Value::Array(y))) if x.len() == y.len() => {
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                leaf_differences(&format!("{path}[{i}]"), Some(p), Some(q), out);
            }
        }
        _ if a != b => {
            let show = |v: Option<&Value>| match v {
                None => "(absent)".to_string(),
                Some(v) => {
                    let s = v.to_string();
                    if s.chars().count() > 80 {
                        format!("{}...", s.chars().take(77).collect::<String>())
                    } else {
                        s
                    }
                }
            };
            out.push((path.to_string(), show(a), show(b)));
        }
        _ => {}
    }
}
