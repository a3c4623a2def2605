//! What a campaign records beside its parts for the report: the nominal closed loop (no
//! dispersion) and the time histories of its first runs, resampled on a 1 s grid, from which
//! the report draws dispersed envelopes. Both are flown on the CPU and depend on the spec
//! alone, so every shard may write them (atomically, with identical content).

use crate::campaign::definition::inputs::{self, run_params};
use crate::campaign::definition::sampling;
use crate::campaign::definition::spec::Spec;
use crate::guidance::schedule::Schedule;
use crate::model::Vehicle;
use crate::output::{Column, Table};
use crate::sim::separation;
use crate::sim::{fly, RunResult, SimSettings};
use rayon::prelude::*;

/// The file of the recorded histories in a campaign (or sweep point) folder.
pub(crate) const HISTORIES: &str = "histories.parquet";

/// The columns `only` of the histories recorded in `dir`, if they are this campaign's (the
/// file's campaign id).
fn read_columns(dir: &std::path::Path, campaign_id: &str, only: &[&str]) -> Option<Table> {
    let h = Table::read_parquet_columns(&dir.join(HISTORIES), Some(only)).ok()?;
    (h.meta_value("campaign_id") == Some(campaign_id)).then_some(h)
}

/// The histories recorded in `dir`, if they are this campaign's: the columns the report draws
/// (run_id, t_s and HISTORY_COLUMNS).
pub(crate) fn read(dir: &std::path::Path, campaign_id: &str) -> Option<Table> {
    let mut drawn = vec!["run_id", "t_s"];
    drawn.extend(HISTORY_COLUMNS);
    read_columns(dir, campaign_id, &drawn)
}

/// Whether `dir` holds this campaign's histories (their metadata read, no column).
pub(crate) fn recorded(dir: &std::path::Path, campaign_id: &str) -> bool {
    read_columns(dir, campaign_id, &[]).is_some()
}

/// The grid of the recorded histories \[s\].
pub(crate) const GRID_S: f64 = 1.0;

/// The file of an epsilon study point's nominal closed loop, its whole history.
pub(crate) const NOMINAL_HISTORY: &str = "nominal_history.parquet";

/// The nominal run's parameters: every deviation zero, the spec's alpha constraint, the sweep
/// point's Iyy.
pub(crate) fn nominal_params(spec: &Spec, iyy_point: Option<f64>) -> crate::sim::RunParams {
    let mut p = run_params(spec.vehicle, &[0.0; inputs::N], spec.alpha_constraint);
    p.iyy_scale *= iyy_point.unwrap_or(1.0);
    p
}

/// The nominal closed loop under (schedule, vehicle, settings), its history kept in `history`
/// where given.
pub(crate) fn nominal_run(
    spec: &Spec,
    (schedule, nominal, settings): (&Schedule, &Vehicle, &SimSettings),
    iyy_point: Option<f64>,
    history: Option<&mut Vec<crate::sim::HistoryRow>>,
) -> RunResult {
    let p = nominal_params(spec, iyy_point);
    fly(schedule, nominal, &p, settings, history)
}

/// What campaign.json says of a nominal closed loop (`re`: the planet's radius) (null, not
/// NaN, where a quantity does not exist).
pub(crate) fn nominal_json(nom: &RunResult, re: f64) -> serde_json::Value {
    let mut v = serde_json::json!({
        "status": nom.status.name(),
        "m_f_kg": nom.m_f,
        "perigee_km": nom.perigee_alt / 1e3,
        "apogee_km": nom.apogee_alt / 1e3,
        "e": nom.e,
        "t_f_s": nom.t_f,
        "h_f_km": (nom.x_f[0] - re) / 1e3,
        "v_f_mps": nom.x_f[2],
        "gamma_f_deg": nom.x_f[3].to_degrees(),
        "t_stage_s": nom.t_stage,
        "max_qbar_pa": nom.peaks.max_qbar,
        "max_qbar_alpha_pa_deg": nom.peaks.max_qbar_alpha.to_degrees(),
        "alpha_at_staging_deg": nom.alpha_at_staging().to_degrees(),
        "max_abs_q_degps": nom.peaks.max_abs_q.to_degrees(),
        "gimbal_saturated_s": nom.saturated_time,
    });
    // Each separation's record by its columns (sim::separation).
    for (k, out) in separation::columns() {
        v[out.columns[k]] = serde_json::json!(out.column_value(&nom.separations[k]));
    }
    v
}

/// The rows of a run's history table (`simulate --history`'s columns) at each GRID_S and at
/// the end: every number linear between the recorded steps, the stage that of the step before.
/// Returns (time, row index before, weight of the row after).
fn grid(ts: &[f64]) -> Vec<(usize, f64)> {
    let mut out = Vec::new();
    let Some(&last) = ts.last() else {
        return out;
    };
    let mut j = 0;
    let mut k = 0u32;
    loop {
        let t = f64::from(k) * GRID_S;
        if t > last {
            break;
        }
        while j + 1 < ts.len() && ts[j + 1] < t {
            j += 1;
        }
        let (a, b) = (ts[j], ts[(j + 1).min(ts.len() - 1)]);
        let w = if b > a { (t - a) / (b - a) } else { 0.0 };
        out.push((j, w.clamp(0.0, 1.0)));
        k += 1;
    }
    out.push((ts.len() - 1, 0.0));
    out
}

/// A history table resampled on the grid (its columns kept, in order).
fn resample(h: &Table) -> Table {
    let ts = h.f64("t_s").unwrap_or_default();
    let g = grid(&ts);
    let mut t = Table::default();
    for (name, c) in &h.columns {
        let col = match c {
            Column::F64(v) => Column::F64(
                g.iter()
                    .map(|&(j, w)| {
                        let b = v[(j + 1).min(v.len() - 1)];
                        if w == 0.0 {
                            v[j]
                        } else {
                            v[j] + w * (b - v[j])
                        }
                    })
                    .collect(),
            ),
            Column::I64(v) => Column::I64(g.iter().map(|&(j, _)| v[j]).collect()),
            Column::Str(v) => Column::Str(g.iter().map(|&(j, _)| v[j].clone()).collect()),
            Column::Bool(v) => Column::Bool(g.iter().map(|&(j, _)| v[j]).collect()),
        };
        t.push(name, col);
    }
    t
}

/// The quantities the report draws envelopes of (columns of the histories table).
pub(crate) const HISTORY_COLUMNS: [&str; 7] = [
    "h_km",
    "v_mps",
    "gamma_deg",
    "alpha_deg",
    "beta_deg",
    "qbar_pa",
    "qbar_alpha_pa_deg",
];

/// Fly the first `n` runs of the campaign again with histories; one table of every run's
/// history resampled on the grid: run_id, then the columns of `simulate --history` (and of
/// `rerun --history`), rows in run order.
pub(crate) fn histories_table(
    spec: &Spec,
    schedule: &Schedule,
    nominal: &Vehicle,
    settings: &SimSettings,
    iyy_point: Option<f64>,
    n: usize,
) -> Table {
    let n = n.min(spec.runs);
    let re = spec.vehicle.planet.radius;
    let per_run: Vec<Option<Table>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (d, mut p) = sampling::run(spec, i);
            if inputs::domain_violation(spec.vehicle, &d).is_some() {
                return None;
            }
            p.iyy_scale *= iyy_point.unwrap_or(1.0);
            let mut h = Vec::new();
            fly(schedule, nominal, &p, settings, Some(&mut h));
            Some(resample(&crate::sim::history::history_table(
                &h, &p, settings, re,
            )))
        })
        .collect();
    let mut t = Table::default();
    let ids = per_run
        .iter()
        .enumerate()
        .flat_map(|(i, r)| std::iter::repeat_n(i as i64, r.as_ref().map_or(0, |r| r.rows())))
        .collect();
    t.push("run_id", Column::I64(ids));
    let empty = crate::sim::RunParams::nominal(spec.vehicle);
    let names: Vec<String> = crate::sim::history::history_table(&[], &empty, settings, re)
        .columns
        .iter()
        .map(|(n, _)| n.clone())
        .collect();
    for name in &names {
        let parts: Vec<&Column> = per_run
            .iter()
            .flatten()
            .filter_map(|r| r.get(name))
            .collect();
        t.push(name, Column::concat(&parts, name));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::HistoryRow;
    const RE: f64 = 6_377_940.0;

    fn row(t: f64, h_m: f64) -> HistoryRow {
        let mut x = [0.0; 7];
        x[0] = RE + h_m;
        HistoryRow {
            t,
            stage: 1,
            x,
            alpha: 0.0,
            beta: 0.0,
            beta_cmd: 0.0,
            theta_cmd: 0.0,
            qbar: 0.0,
            a: 0.0,
            e: 0.0,
        }
    }

    #[test]
    fn resampling_is_linear_between_steps_and_keeps_the_end() {
        let h = [row(0.0, 0.0), row(0.4, 400.0), row(2.5, 2500.0)];
        let p = crate::sim::RunParams::nominal(crate::model::VehicleDef::als());
        let table = crate::sim::history::history_table(&h, &p, &SimSettings::default(), RE);
        let r = resample(&table);
        let t = r.f64("t_s").unwrap();
        assert_eq!(t, vec![0.0, 1.0, 2.0, 2.5]);
        let hk = r.f64("h_km").unwrap();
        for (t, h) in t.iter().zip(&hk) {
            assert!((h - t).abs() < 1e-9, "h at {t}: {h} km");
        }
        assert_eq!(r.columns.len(), table.columns.len(), "every column kept");
        assert_eq!(
            resample(&crate::sim::history::history_table(
                &[],
                &p,
                &SimSettings::default(),
                RE
            ))
            .rows(),
            0
        );
    }
}
