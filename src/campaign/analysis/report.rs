//! `ascentmc report DIR`: statistics and figures from a campaign's Parquet parts (shards'
//! parts read as one table), and for an epsilon sweep a table across the sweep.

use super::page::page;
use super::statistics::{analyze_folder, ok_values, Analysis};
use crate::campaign::execution::manifest::{present_parts, verify_part, Manifest};
use crate::campaign::execution::rerun::Reflight;
use crate::output::{write_atomic, write_atomic_all};
use crate::output::{Column, Table};
use crate::report::document::Document;
use crate::report::figure::Figure;
use crate::report::stats::summarize;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn p_is_single(points: &[Option<f64>]) -> bool {
    points.len() == 1 && points[0].is_none()
}

/// All parts of a campaign folder as one table, rows in run order.
pub fn read_runs(dir: &Path) -> Result<Table, String> {
    let runs = dir.join("runs");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&runs)
        .map_err(|e| format!("{}: {e}", runs.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().map(|x| x == "parquet").unwrap_or(false))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!("{}: no runs/part-*.parquet", dir.display()));
    }
    let mut all = Table::default();
    for f in &files {
        append(
            &mut all,
            Table::read_parquet(f).map_err(|e| e.to_string())?,
            f,
        )?;
    }
    // Sort rows by run_id (parts may come from several shards).
    let ids = all.f64("run_id").ok_or("no run_id column")?;
    let mut order: Vec<usize> = (0..ids.len()).collect();
    order.sort_by(|a, b| ids[*a].partial_cmp(&ids[*b]).unwrap());
    for (_, c) in all.columns.iter_mut() {
        match c {
            Column::F64(v) => *v = order.iter().map(|&i| v[i]).collect(),
            Column::I64(v) => *v = order.iter().map(|&i| v[i]).collect(),
            Column::Str(v) => *v = order.iter().map(|&i| v[i].clone()).collect(),
            Column::Bool(v) => *v = order.iter().map(|&i| v[i]).collect(),
        }
    }
    Ok(all)
}

/// The verified runs of one campaign folder (a sweep point's, or the campaign's own): every
/// part of the manifest's chunks checked against its record, no part file the manifest does
/// not know. Missing parts are an error unless `partial`; the table back with the number of
/// runs it holds.
pub fn verified_runs(
    dir: &Path,
    m: &Manifest,
    label: &str,
    partial: bool,
) -> Result<(Table, usize), String> {
    let runs = dir.join("runs");
    let n = m.chunks();
    // One listing of runs/: the cost is the parts there, not the chunks planned.
    let present = present_parts(&runs, n)?;
    let parts = present.parts;
    if let Some(f) = present.foreign.first() {
        return Err(format!(
            "{}: not one of this campaign's {n} parts (a copy, or another \
            campaign's): remove it",
            f.display()
        ));
    }
    // Read and verified in parallel, appended in chunk order (the first bad part in that order
    // is the one named).
    let parts_in_order: Vec<(&usize, &PathBuf)> = parts.iter().collect();
    let verified: Vec<Result<Table, String>> = parts_in_order
        .par_iter()
        .map(|&(&c, path)| verify_part(path, m, label, c))
        .collect();
    let mut all = Table::default();
    for ((_, path), t) in parts_in_order.into_iter().zip(verified) {
        let t = t.map_err(|why| {
            format!(
                "{}: {why}: delete it and \
            finish the campaign with `ascentmc campaign SPEC --out {} --resume`",
                path.display(),
                dir.display()
            )
        })?;
        append(&mut all, t, path)?;
    }
    let n_missing = n - parts.len();
    // The first few missing chunks, from the gaps between the parts present.
    let missing = (0..n).filter(|c| !parts.contains_key(c)).take(5);
    let have = all.rows();
    if n_missing > 0 && !partial {
        let list: Vec<String> = missing.map(|c| format!("part-{c:05}")).collect();
        return Err(format!(
            "{}: {have} of {} runs ({} of {n} parts missing: {}{}): finish it with `ascentmc \
                campaign SPEC --out {} --resume`, or pass --partial to use the runs that are there",
            dir.display(),
            m.runs(),
            n_missing,
            list.join(", "),
            if n_missing > 5 { ", ..." } else { "" },
            dir.display()
        ));
    }
    if have == 0 {
        return Err(format!("{}: no parts yet", dir.display()));
    }
    Ok((all, have))
}

fn append(all: &mut Table, t: Table, path: &Path) -> Result<(), String> {
    if all.columns.is_empty() {
        *all = t;
        return Ok(());
    }
    for ((name, col), (n2, c2)) in all.columns.iter_mut().zip(t.columns) {
        if *name != n2 {
            return Err(format!(
                "{}: column {n2} where {name} was expected",
                path.display()
            ));
        }
        match (col, c2) {
            (Column::F64(a), Column::F64(b)) => a.extend(b),
            (Column::I64(a), Column::I64(b)) => a.extend(b),
            (Column::Str(a), Column::Str(b)) => a.extend(b),
            (Column::Bool(a), Column::Bool(b)) => a.extend(b),
            _ => return Err(format!("{}: column {name} changed type", path.display())),
        }
    }
    Ok(())
}

/// Write a Document's figures, then report.md and report.html, into `dir` (the pages appear
/// once their figures are there).
pub(crate) fn write_document(dir: &Path, d: &Document, title: &str) -> Result<(), String> {
    let figures: Vec<(PathBuf, &[u8])> = d
        .figures()
        .into_iter()
        .map(|(f, svg)| (dir.join(f), svg.as_bytes()))
        .collect();
    write_atomic_all(&figures).map_err(|e| e.to_string())?;
    let (md, html) = (d.markdown(), d.html(title));
    write_atomic_all(&[
        (dir.join("report.md"), md.as_bytes()),
        (dir.join("report.html"), html.as_bytes()),
    ])
    .map_err(|e| e.to_string())
}

/// Statistics, report.md, report.html, summary.json and figures of one campaign folder from
/// its verified runs `t`: the folder of sweep point `point` (None: the campaign's own) of the
/// campaign in `root`.
pub(crate) fn report_folder(
    (root, point, dir): (&Path, Option<f64>, &Path),
    t: Table,
    m: &Manifest,
    title: &str,
    note: &str,
) -> Result<(Analysis, Table), String> {
    let mut a = analyze_folder(dir, &t, title)?;
    // The worst runs flown again while the recorded histories are read.
    let (worst, h) = rayon::join(
        || worst_histories((root, point, dir), (&t, m.runs()), &a),
        || crate::campaign::execution::histories::read(dir, &m.campaign_id),
    );
    a.worst_histories = worst;
    let doc = page(&a, &t, h.as_ref(), note);
    write_document(dir, &doc, &format!("Campaign report: {title}"))?;
    write_atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&a.flat())
            .map_err(|e| e.to_string())?
            .as_bytes(),
    )
    .map_err(|e| e.to_string())?;
    Ok((a, t))
}

/// The worst run of each quantity flown again with its time history (the scalar path's flight,
/// as `ascentmc rerun --history` gives it, from the folder's verified runs `t` of a campaign of
/// `runs` runs), written to `histories/run-N.parquet` in `dir`.
fn worst_histories(
    (root, point, dir): (&Path, Option<f64>, &Path),
    (t, runs): (&Table, usize),
    a: &Analysis,
) -> BTreeMap<i64, Result<String, String>> {
    let mut ids: Vec<i64> = a
        .quantities
        .iter()
        .map(|q| q.worst_run)
        .filter(|r| *r >= 0)
        .collect();
    ids.sort_unstable();
    ids.dedup();
    // The spec, schedule and settings once for every run.
    let again = Reflight::of((root, point), t, runs, &dir.join("runs"));
    // Each run flown on its own task (the files differ).
    ids.into_par_iter()
        .map(|id| {
            let file = format!("histories/run-{id}.parquet");
            let written = again.as_ref().map_err(Clone::clone).and_then(|again| {
                let (_, h) = again.history(id as usize, dir);
                let path = dir.join(&file);
                if let Some(p) = path.parent() {
                    std::fs::create_dir_all(p).map_err(|e| format!("{}: {e}", p.display()))?;
                }
                h.write_parquet(&path).map_err(|e| e.to_string())?;
                Ok(file)
            });
            (id, written)
        })
        .collect()
}

/// Remove the report files of `dir` (report.md, report.html, summary.json) that describe runs
/// the folder can no longer verify; the names of those removed.
fn remove_stale_report(dir: &Path) -> Vec<String> {
    ["report.md", "report.html", "summary.json"]
        .iter()
        .filter(|f| std::fs::remove_file(dir.join(f)).is_ok())
        .map(|f| dir.join(f).display().to_string())
        .collect()
}

/// Report a campaign output folder (a single campaign or an epsilon sweep of several).
pub fn write_report(dir: &Path, partial: bool) -> Result<(), String> {
    let m = Manifest::require(dir)?;
    let name = m.fields["spec_name"]
        .as_str()
        .unwrap_or("campaign")
        .to_string();
    let points = m.points();
    let mut rows = Vec::new();
    for p in &points {
        let label = crate::campaign::execution::manifest::point_label(*p);
        let pdir = crate::campaign::execution::manifest::point_dir(dir, *p);
        let (t, have) = verified_runs(&pdir, &m, &label, partial).map_err(|e| {
            let mut gone = remove_stale_report(&pdir);
            if pdir != dir {
                gone.extend(remove_stale_report(dir));
            }
            if gone.is_empty() {
                e
            } else {
                format!(
                    "{e} (the report there was of runs this folder no longer holds as they \
                    were: {} removed)",
                    gone.join(", ")
                )
            }
        })?;
        let note = if have < m.runs() {
            format!(
                "**Partial: {have} of {} runs** (the campaign is not finished; these numbers \
                describe the runs done so far).",
                m.runs()
            )
        } else {
            String::new()
        };
        let title = if p.is_some() {
            format!("{name} ({label})")
        } else {
            name.clone()
        };
        rows.push(report_folder((dir, *p, &pdir), t, &m, &title, &note)?);
    }
    if p_is_single(&points) {
        return Ok(());
    }
    if let Some(study) = m.fields.get("study").filter(|v| !v.is_null()) {
        let study = serde_json::from_value(study.clone())
            .map_err(|e| format!("the manifest's study is not readable ({e})"))?;
        return super::study::write_study(dir, &m, &rows, &study);
    }
    // Sweep table ordered by Iyy scale.
    rows.sort_by(|a, b| a.0.sweep_iyy_scale.total_cmp(&b.0.sweep_iyy_scale));
    let mut d = Document::default();
    d.h(1, format!("Epsilon sweep: {name}"));
    d.p(
        "Each point flies the same dispersions with the true Iyy scaled and the inner gains \
        rebuilt for it (eps ~ sqrt(Iyy), paper Table 7.4). Each point's folder holds its full \
        report.",
    );
    let mut table = Vec::new();
    let mut alpha_pts = Vec::new();
    let mut alpha_bars = Vec::new();
    let mut sweep_json = Vec::new();
    for (s, t) in &rows {
        let a: Vec<f64> = ok_values(t, "alpha_at_staging_deg")
            .iter()
            .map(|x| x.abs())
            .collect();
        let abs_alpha = summarize(&a);
        let q = |c: &str| s.quantity(c).cloned();
        let (Some(mf), Some(hp), Some(al)) =
            (q("m_f_kg"), q("perigee_km"), q("alpha_at_staging_deg"))
        else {
            return Err("a sweep point without its statistics".into());
        };
        table.push(vec![
            format!("{}", s.sweep_iyy_scale),
            format!("{:.3}", s.sweep_iyy_scale.sqrt()),
            s.runs.to_string(),
            format!("{:.2}", 100.0 * s.success_rate),
            format!("{:.1}", mf.mean),
            format!("{:.3}", hp.mean),
            format!("{:.3}", hp.sigma),
            format!("{:.3}", abs_alpha.mean),
            format!("{:.3}", al.sigma),
            format!("{:.3}", abs_alpha.percentiles[4].1),
        ]);
        let x = s.sweep_iyy_scale.sqrt().ln();
        // 95% interval of the mean |alpha(ts)|.
        let half = 1.96 * abs_alpha.sigma / (abs_alpha.count.max(1) as f64).sqrt();
        alpha_pts.push((x, abs_alpha.mean));
        alpha_bars.push((x, abs_alpha.mean - half, abs_alpha.mean + half));
        let mut flat = s.flat();
        flat.insert(
            "mean_abs_alpha_at_staging_deg".into(),
            serde_json::json!(abs_alpha.mean),
        );
        sweep_json.push(flat);
    }
    d.table(
        &[
            "Iyy scale",
            "eps / eps_b",
            "runs",
            "success %",
            "m_f mean kg",
            "perigee mean km",
            "perigee sigma km",
            "mean |alpha(ts)| deg",
            "sigma alpha(ts) deg",
            "p99.865 |alpha(ts)| deg",
        ],
        table,
    );
    let best = rows
        .iter()
        .zip(&alpha_pts)
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .map(|(r, _)| r.0.sweep_iyy_scale)
        .unwrap_or(f64::NAN);
    d.p(format!(
        "Smallest mean |alpha at staging| at Iyy scale {best} (paper Fig. 7.32: the \
        smallest Iyy meets alpha = 0 best)."
    ));
    let fig = Figure::new(
        "Mean |alpha at staging| vs ln(eps / eps_b)",
        "ln(eps / eps_b) = ln(sqrt(Iyy scale)) [-]",
        "mean |alpha(ts)| [deg]",
    )
    .line_markers("mean |alpha(ts)|", alpha_pts)
    .error_bars("95% interval of the mean", alpha_bars);
    d.figure(
        "alpha_at_staging_vs_epsilon.svg",
        "Mean |alpha at staging| across the sweep, with the 95% interval of each mean",
        fig.svg(),
    );
    write_document(dir, &d, &format!("Epsilon sweep: {name}"))?;
    write_atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&serde_json::json!({
            "campaign": name,
            "best_alpha_at_staging_iyy_scale": best,
            "points": sweep_json,
        }))
        .map_err(|e| e.to_string())?
        .as_bytes(),
    )
    .map_err(|e| e.to_string())
}
