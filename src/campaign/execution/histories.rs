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
use crate::sim::{fly, HistoryRow, RunResult, SimSettings};
use rayon::prelude::*;

/// The file of the recorded histories in a campaign (or sweep point) folder.
pub(crate) const HISTORIES: &str = "histories.parquet";

/// The histories recorded in `dir`, if they are this campaign's (the file's campaign id).
pub(crate) fn read(dir: &std::path::Path, campaign_id: &str) -> Option<Table> {
    let h = Table::read_parquet(&dir.join(HISTORIES)).ok()?;
    (h.meta_value("campaign_id") == Some(campaign_id)).then_some(h)
}

/// The grid of the recorded histories \[s\].
pub(crate) const GRID_S: f64 = 1.0;

/// The nominal closed loop: every deviation zero, the spec's alpha constraint and settings.
pub(crate) fn nominal_run(
    spec: &Spec,
    schedule: &Schedule,
    nominal: &Vehicle,
    settings: &SimSettings,
    iyy_point: Option<f64>,
) -> RunResult {
    let mut p = run_params(spec.vehicle, &[0.0; inputs::N], spec.alpha_constraint);
    p.iyy_scale *= iyy_point.unwrap_or(1.0);
    fly(schedule, nominal, &p, settings, None)
}

/// The history's quantities, linear between the recorded steps at each GRID_S and at the end.
fn resample(h: &[HistoryRow], re: f64) -> Vec<(f64, [f64; 7])> {
    let q = |r: &HistoryRow| {
        [
            (r.x[0] - re) / 1e3,
            r.x[2],
            r.x[3].to_degrees(),
            r.alpha.to_degrees(),
            r.beta.to_degrees(),
            r.qbar,
            r.qbar * r.alpha.abs().to_degrees(),
        ]
    };
    let mut out = Vec::new();
    let Some(last) = h.last() else {
        return out;
    };
    let mut j = 0;
    let mut k = 0u32;
    loop {
        let t = f64::from(k) * GRID_S;
        if t > last.t {
            break;
        }
        while j + 1 < h.len() && h[j + 1].t < t {
            j += 1;
        }
        let (a, b) = (&h[j], &h[(j + 1).min(h.len() - 1)]);
        let w = if b.t > a.t {
            (t - a.t) / (b.t - a.t)
        } else {
            0.0
        };
        let (qa, qb) = (q(a), q(b));
        out.push((
            t,
            std::array::from_fn(|i| qa[i] + w.clamp(0.0, 1.0) * (qb[i] - qa[i])),
        ));
        k += 1;
    }
    out.push((last.t, q(last)));
    out
}

/// The columns of the histories table besides run_id and t_s.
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
/// resampled history (run_id, t_s, HISTORY_COLUMNS), rows in run order.
pub(crate) fn histories_table(
    spec: &Spec,
    schedule: &Schedule,
    nominal: &Vehicle,
    settings: &SimSettings,
    iyy_point: Option<f64>,
    n: usize,
) -> Table {
    let n = n.min(spec.runs);
    let per_run: Vec<Vec<(f64, [f64; 7])>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (d, mut p) = sampling::run(spec, i);
            if inputs::domain_violation(spec.vehicle, &d).is_some() {
                return vec![];
            }
            p.iyy_scale *= iyy_point.unwrap_or(1.0);
            let mut h = Vec::new();
            fly(schedule, nominal, &p, settings, Some(&mut h));
            resample(&h, spec.vehicle.planet.radius)
        })
        .collect();
    let mut t = Table::default();
    let ids = per_run
        .iter()
        .enumerate()
        .flat_map(|(i, r)| std::iter::repeat_n(i as i64, r.len()))
        .collect();
    t.push("run_id", Column::I64(ids));
    t.push_f64("t_s", per_run.iter().flatten().map(|(t, _)| *t).collect());
    for (j, name) in HISTORY_COLUMNS.iter().enumerate() {
        t.push_f64(name, per_run.iter().flatten().map(|(_, q)| q[j]).collect());
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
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
        let r = resample(&h, RE);
        let t: Vec<f64> = r.iter().map(|x| x.0).collect();
        assert_eq!(t, vec![0.0, 1.0, 2.0, 2.5]);
        for (t, q) in &r {
            assert!((q[0] - t).abs() < 1e-9, "h at {t}: {} km", q[0]);
        }
        assert!(resample(&[], RE).is_empty());
    }
}
