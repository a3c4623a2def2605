//! Re-flying one run of a campaign folder from what the folder records: the spec and vehicle
//! its parts carry, the seed (run i depends on (seed, i) alone), the sweep point, the schedule
//! (from the cache, keyed as the campaign's) and the engine that flew it (the manifest's
//! arithmetic: the lane engine, the scalar path or the GPU). The row comes back with the
//! recorded one beside it, column by column, so that "bit for bit" is checked, not assumed;
//! the time history is the scalar path's flight of the same inputs.

use super::cache::{default_cache_dir, reference_and_schedule};
use super::manifest::{part_path, point_dir, point_label, verify_part, Manifest};
use super::parts::parts_spec;
use super::parts::{fly_chunk, part_table, Provenance};
use crate::backend::Backend;
use crate::campaign::definition::inputs::Deviations;
use crate::campaign::definition::sampling;
use crate::campaign::definition::spec::Spec;
use crate::guidance::schedule::Schedule;
use crate::model::Vehicle;
use crate::output::{Column, Table};
use crate::sim::{RunParams, RunResult, SimSettings};
use std::path::{Path, PathBuf};

/// Which engine re-flies the run (`rerun --backend`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RerunEngine {
    /// The one the folder's manifest names (bit for bit).
    #[default]
    Recorded,
    /// The CPU's lane engine, whatever flew the run (a GPU campaign on a machine without one:
    /// within the GPU parity bounds, not bit for bit).
    Cpu,
}

/// One run flown again.
pub struct Rerun {
    /// The campaign (or sweep point) folder the run belongs to.
    pub folder: PathBuf,
    pub run_id: usize,
    /// The part that holds the recorded row.
    pub part: PathBuf,
    /// The row flown now (the part's columns).
    pub row: Table,
    /// Columns whose values differ, with both (empty: bit for bit).
    pub differences: Vec<(String, String, String)>,
    /// The engine that flew it now.
    pub engine: String,
    /// The time history (the scalar path's flight of the same inputs), where asked.
    pub history: Option<Table>,
    /// The history's final mass and perigee against the row's (the scalar path against the
    /// engine that flew the row): (m_f kg, perigee m).
    pub history_offset: Option<(f64, f64)>,
    /// What in the folder no longer matches its manifest (manifest::folder_drift).
    pub drift: Vec<String>,
}

/// The campaign's manifest, the root folder and the sweep point of `dir` (a campaign folder,
/// or one sweep point's folder of a sweep).
fn locate(dir: &Path) -> Result<(Manifest, PathBuf, Option<f64>), String> {
    if let Some(m) = Manifest::load(dir)? {
        let points = m.points();
        return match points.as_slice() {
            [p] => Ok((m, dir.to_path_buf(), *p)),
            _ => Err(format!(
                "{} is an epsilon sweep: give the point's folder ({})",
                dir.display(),
                points
                    .iter()
                    .map(|p| point_dir(dir, *p).display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        };
    }
    let root = dir
        .parent()
        .filter(|r| r.join(super::manifest::MANIFEST).exists())
        .ok_or_else(|| {
            format!(
                "{}: not a campaign folder (no manifest.json)",
                dir.display()
            )
        })?;
    let m = Manifest::require(root)?;
    let p = m
        .points()
        .into_iter()
        .find(|p| point_dir(root, *p) == dir)
        .ok_or_else(|| format!("{}: not one of {}'s folders", dir.display(), root.display()))?;
    Ok((m, root.to_path_buf(), p))
}

/// The backend the manifest's arithmetic names (or the CPU's lane engine where asked).
fn engine_of(m: &Manifest, engine: RerunEngine) -> Result<Box<dyn Backend>, String> {
    let mode = match engine {
        RerunEngine::Cpu => "f64 lane engine",
        _ => m.fields["backend_mode"].as_str().unwrap_or(""),
    };
    crate::backend::open_for_results(mode).map_err(|e| {
        format!(
            "{}: --backend cpu flies it on the CPU (within the GPU parity bounds, not bit for \
            bit)",
            e.message
        )
    })
}

/// A cell as text (a number as its shortest round-trip decimal: two that differ print
/// differently).
fn cell(c: &Column, i: usize) -> String {
    match c {
        Column::F64(v) => format!("{:?}", v[i]),
        Column::I64(v) => v[i].to_string(),
        Column::Str(v) => v[i].clone(),
        Column::Bool(v) => v[i].to_string(),
    }
}

/// Equal bit for bit (NaN equal to the same NaN).
fn same(a: &Column, i: usize, b: &Column, j: usize) -> bool {
    match (a, b) {
        (Column::F64(x), Column::F64(y)) => x[i].to_bits() == y[j].to_bits(),
        (Column::I64(x), Column::I64(y)) => x[i] == y[j],
        (Column::Str(x), Column::Str(y)) => x[i] == y[j],
        (Column::Bool(x), Column::Bool(y)) => x[i] == y[j],
        _ => false,
    }
}

/// What flying a campaign's runs again takes, from what its (verified) parts carry: the spec
/// and vehicle, with the campaign's number of runs (the manifest's: a `--runs` override is not
/// in the spec's text, and a Latin hypercube or Sobol design's run i depends on it), the sweep
/// point, the schedule from the cache (the one the parts were flown with, or an error naming
/// `flown_in`) and the settings. Made once for many runs (the report's worst runs).
pub(crate) struct Reflight {
    pub spec: Spec,
    pub point: Option<f64>,
    pub schedule: Schedule,
    pub nominal: Vehicle,
    pub settings: SimSettings,
}

impl Reflight {
    /// From the parts `t` of the campaign of `runs` runs whose root folder is `root`, at sweep
    /// point `point`.
    pub(crate) fn of(
        (root, point): (&Path, Option<f64>),
        t: &Table,
        runs: usize,
        flown_in: &Path,
    ) -> Result<Self, String> {
        let mut spec = parts_spec(t)?;
        spec.set_runs(runs)
            .map_err(|e| format!("{}: the campaign's {runs} runs: {e}", flown_in.display()))?;
        let cache = default_cache_dir(root);
        let (schedule, _, key) =
            reference_and_schedule(&cache, spec.vehicle, spec.variant, point.unwrap_or(1.0))
                .map_err(|e| e.to_string())?;
        if t.meta_value("schedule_cache_key") != Some(key.as_str()) {
            return Err(format!(
                "{} was flown with the schedule {:?}; this build makes {key:?} (another build of \
                ascentmc): rerun it with the build that flew it",
                flown_in.display(),
                t.meta_value("schedule_cache_key").unwrap_or("")
            ));
        }
        Ok(Reflight {
            nominal: Vehicle::of(spec.vehicle),
            settings: spec.sim_settings(),
            spec,
            point,
            schedule,
        })
    }

    /// Run `run_id`'s deviations and parameters (the sweep point's Iyy included).
    pub(crate) fn inputs(&self, run_id: usize) -> (Deviations, RunParams) {
        let (dev, mut params) = sampling::run(&self.spec, run_id);
        if let Some(k) = self.point {
            params.iyy_scale *= k;
        }
        (dev, params)
    }

    /// Run `run_id` flown on the scalar path with its time history (`rerun --history`'s table,
    /// naming `folder` in its metadata).
    pub(crate) fn history(&self, run_id: usize, folder: &Path) -> (RunResult, Table) {
        let (_, params) = self.inputs(run_id);
        let mut h = Vec::new();
        let (spec, settings) = (&self.spec, &self.settings);
        let r = crate::sim::fly(
            &self.schedule,
            &self.nominal,
            &params,
            settings,
            Some(&mut h),
        );
        let re = spec.vehicle.planet.radius;
        let mut table = crate::sim::history::history_table(&h, &params, settings, re);
        table.meta("campaign", spec.name.clone());
        table.meta("run_id", run_id.to_string());
        table.meta("campaign_folder", folder.display().to_string());
        (r, table)
    }
}

/// Fly run `run_id` of the campaign folder `dir` again; its history too where `history`.
pub fn rerun(
    dir: &Path,
    run_id: usize,
    engine: RerunEngine,
    history: bool,
) -> Result<Rerun, String> {
    let (m, root, point) = locate(dir)?;
    let folder = point_dir(&root, point);
    if run_id >= m.runs() {
        return Err(match m.runs() {
            0 => format!("run {run_id}: {} has no runs", folder.display()),
            n => format!(
                "run {run_id}: {} has runs 0 to {} ({n} runs)",
                folder.display(),
                n - 1
            ),
        });
    }
    let chunk = m.fields["chunk"]
        .as_u64()
        .ok_or("the manifest has no chunk size")? as usize;
    let c = run_id / chunk;
    let part = part_path(&folder.join("runs"), c);
    if !part.exists() {
        return Err(format!(
            "run {run_id} is in chunk {c}, whose part {} is not there yet (finish the campaign \
            with --resume)",
            part.display()
        ));
    }
    let t = verify_part(&part, &m, &point_label(point), c)
        .map_err(|why| format!("{}: {why}", part.display()))?;
    let again = Reflight::of((&root, point), &t, m.runs(), &part)?;
    let be = engine_of(&m, engine)?;
    let (spec, settings) = (&again.spec, &again.settings);
    let (dev, params) = again.inputs(run_id);
    let res = fly_chunk(
        be.as_ref(),
        &again.schedule,
        &again.nominal,
        settings,
        &[params],
        &[dev],
    )
    .map_err(|e| e.to_string())?;
    let adapter = be.adapter();
    let prov = Provenance {
        campaign: &spec.name,
        backend: be.kind(),
        adapter: &adapter,
    };
    let row = part_table(spec, run_id, &[dev], &res, point.unwrap_or(1.0), &prov);
    let i = run_id - c * chunk;
    let mut differences = Vec::new();
    for (name, now) in &row.columns {
        match t.get(name) {
            Some(was) if same(now, 0, was, i) => {}
            Some(was) => differences.push((name.clone(), cell(was, i), cell(now, 0))),
            None => differences.push((name.clone(), "(no column)".into(), cell(now, 0))),
        }
    }
    let (history, history_offset) = if history {
        let (r, table) = again.history(run_id, &folder);
        (
            Some(table),
            Some((r.m_f - res[0].m_f, r.perigee_alt - res[0].perigee_alt)),
        )
    } else {
        (None, None)
    };
    Ok(Rerun {
        folder,
        run_id,
        part,
        row,
        differences,
        engine: format!("{} ({})", be.name(), be.mode()),
        history,
        history_offset,
        drift: super::manifest::folder_drift(&root, &m),
    })
}

impl Rerun {
    /// The row as JSON: the part's column names and values, with what the rerun checked.
    pub fn json(&self) -> serde_json::Value {
        let row = self.row.row_json(0);
        serde_json::json!({
            "folder": self.folder,
            "run_id": self.run_id,
            "part": self.part,
            "engine": self.engine,
            "bit_for_bit": self.differences.is_empty(),
            "differences": self.differences.iter().map(|(k, a, b)| serde_json::json!({
                "column": k, "recorded": a, "now": b})).collect::<Vec<_>>(),
            "row": row,
            "history_rows": self.history.as_ref().map(|h| h.rows()),
            "history_minus_row": self.history_offset.map(|(m, p)| serde_json::json!({
                "m_f_kg": m, "perigee_m": p})),
            "folder_drift": self.drift,
        })
    }
}
