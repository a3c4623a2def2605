//! `ascentmc report DIR`: statistics and figures from a campaign's Parquet parts (shards'
//! parts read as one table), and for an epsilon sweep a table across the sweep.

use super::manifest::{part_path, verify_part, Manifest};
use super::spec::PARAMETERS;
use crate::model::constants::{APOGEE_TARGET, PERIGEE_TARGET};
use crate::output::write_atomic;
use crate::output::{Column, Table};
use crate::report::plot::{bars, histogram, line_plot, scatter_with_ellipses, Series};
use crate::report::stats::{spearman, summarize, wilson, Summary, PERCENTS};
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
        }
    }
    Ok(all)
}

/// The statistics of one campaign folder.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CampaignSummary {
    pub count: usize,
    pub ok: usize,
    pub successes: usize,
    pub success_rate: f64,
    pub success_wilson_95: (f64, f64),
    pub status_counts: Vec<(String, usize)>,
    pub quantities: Vec<(String, Summary)>,
    /// Inputs ranked by |Spearman rho| with the perigee error.
    pub perigee_correlations: Vec<(String, f64)>,
    pub sweep_iyy_scale: f64,
}

const QUANTITIES: [(&str, &str); 6] = [
    ("perigee_km", "perigee [km]"),
    ("apogee_km", "apogee [km]"),
    ("m_f_kg", "m_f [kg]"),
    ("t_f_s", "t_f [s]"),
    ("alpha_at_staging_deg", "alpha at staging [deg]"),
    ("max_qbar_pa", "max qbar [Pa]"),
];

/// Statistics over the runs that reached orbit (status ok); success counts every run.
pub fn summarize_table(t: &Table) -> Result<CampaignSummary, String> {
    let status = match t.get("status") {
        Some(Column::Str(s)) => s.clone(),
        _ => return Err("no status column".into()),
    };
    let n = status.len();
    let ok_idx: Vec<usize> = (0..n).filter(|&i| status[i] == "ok").collect();
    let pick = |name: &str| -> Result<Vec<f64>, String> {
        let v = t.f64(name).ok_or(format!("no column {name}"))?;
        Ok(ok_idx.iter().map(|&i| v[i]).collect())
    };
    let success = t.f64("success").ok_or("no success column")?;
    let successes = success.iter().filter(|x| **x > 0.5).count();
    let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
    for s in &status {
        *counts.entry(s.clone()).or_default() += 1;
    }
    let mut quantities = Vec::new();
    for (q, _) in QUANTITIES {
        quantities.push((q.to_string(), summarize(&pick(q)?)));
    }
    let perigee_err: Vec<f64> = pick("perigee_km")?
        .iter()
        .map(|p| p - PERIGEE_TARGET / 1e3)
        .collect();
    let mut cors: Vec<(String, f64)> = PARAMETERS
        .iter()
        .filter_map(|(name, _, _)| {
            let x = pick(name).ok()?;
            let rho = spearman(&x, &perigee_err);
            (rho != 0.0).then(|| (name.to_string(), rho))
        })
        .collect();
    cors.sort_by(|a, b| b.1.abs().partial_cmp(&a.1.abs()).unwrap());
    let sweep = t
        .f64("sweep_iyy_scale")
        .and_then(|v| v.first().copied())
        .unwrap_or(1.0);
    Ok(CampaignSummary {
        count: n,
        ok: ok_idx.len(),
        successes,
        success_rate: successes as f64 / n.max(1) as f64,
        success_wilson_95: wilson(successes, n),
        status_counts: counts.into_iter().collect(),
        quantities,
        perigee_correlations: cors,
        sweep_iyy_scale: sweep,
    })
}

fn markdown(name: &str, s: &CampaignSummary, meta: &Table) -> String {
    let mut md = format!("# Campaign report: {name}\n\n");
    let m = |k: &str| meta.meta_value(k).unwrap_or("?").to_string();
    md += &format!(
        "Backend: {} ({}); integrator: {}; seed {}; sampling {}; ascentmc {} (git {}).\n\n",
        m("backend"),
        m("backend_mode"),
        m("integrator"),
        m("seed"),
        m("sampling"),
        m("ascentmc_version"),
        m("git_revision")
    );
    md += &format!(
        "Runs: {}; reached orbit: {}; success (orbit within the spec's perigee/apogee tolerances): {} = {:.2}% (95% Wilson interval {:.2}% to {:.2}%).\n\n",
        s.count,
        s.ok,
        s.successes,
        100.0 * s.success_rate,
        100.0 * s.success_wilson_95.0,
        100.0 * s.success_wilson_95.1
    );
    md += "Status counts: ";
    md += &s
        .status_counts
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect::<Vec<_>>()
        .join(", ");
    md += "\n\n| quantity (runs that reached orbit) | mean | sigma | min | max |";
    for p in PERCENTS {
        md += &format!(" p{p} |");
    }
    md += "\n|---|---|---|---|---|---|---|---|---|---|\n";
    for (q, v) in &s.quantities {
        md += &format!(
            "| {q} | {:.4} | {:.4} | {:.4} | {:.4} |",
            v.mean, v.sigma, v.min, v.max
        );
        for (_, x) in &v.percentiles {
            md += &format!(" {x:.4} |");
        }
        md += "\n";
    }
    md += &format!(
        "\nTarget orbit: perigee {:.3} km, apogee {:.3} km.\n\n",
        PERIGEE_TARGET / 1e3,
        APOGEE_TARGET / 1e3
    );
    md += "Inputs most correlated with the perigee error (Spearman rank correlation):\n\n| input | rho |\n|---|---|\n";
    for (k, r) in s.perigee_correlations.iter().take(8) {
        md += &format!("| {k} | {r:+.3} |\n");
    }
    md += "\nFigures: `perigee_apogee.svg` (with 1/2/3-sigma ellipses), `hist_*.svg`, `cdf_m_f.svg`, `perigee_correlations.svg`.\n";
    md
}

/// Report one campaign folder: summary.json, report.md and figures. Returns the statistics
/// and the table they came from.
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
    for e in std::fs::read_dir(&runs)
        .map_err(|e| format!("{}: {e}", runs.display()))?
        .flatten()
    {
        let name = e.file_name().to_string_lossy().to_string();
        if !name.ends_with(".parquet") {
            continue;
        }
        let idx = name
            .strip_prefix("part-")
            .and_then(|r| r.strip_suffix(".parquet"))
            .and_then(|k| k.parse::<usize>().ok());
        if !matches!(idx, Some(c) if c < n && name == format!("part-{c:05}.parquet")) {
            return Err(format!("{}: not one of this campaign's {n} parts (a copy, or another campaign's): remove it", e.path().display()));
        }
    }
    let mut all = Table::default();
    let mut missing = Vec::new();
    for c in 0..n {
        let path = part_path(&runs, c);
        if !path.exists() {
            missing.push(c);
            continue;
        }
        let t = verify_part(&path, m, label, c).map_err(|why| format!("{}: {why}: delete it and finish the campaign with `ascentmc campaign SPEC --out {} --resume`", path.display(), dir.display()))?;
        append(&mut all, t, &path)?;
    }
    let have = all.rows();
    if !missing.is_empty() && !partial {
        let list: Vec<String> = missing
            .iter()
            .take(5)
            .map(|c| format!("part-{c:05}"))
            .collect();
        return Err(format!(
            "{}: {have} of {} runs ({} of {n} parts missing: {}{}): finish it with `ascentmc campaign SPEC --out {} --resume`, or pass --partial to report what is there",
            dir.display(),
            m.runs(),
            missing.len(),
            list.join(", "),
            if missing.len() > 5 { ", ..." } else { "" },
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
            _ => return Err(format!("{}: column {name} changed type", path.display())),
        }
    }
    Ok(())
}

/// Statistics, report.md, summary.json and figures of one campaign folder from its runs.
pub fn report_folder(
    dir: &Path,
    t: Table,
    name: &str,
    note: &str,
) -> Result<(CampaignSummary, Table), String> {
    let s = summarize_table(&t)?;
    let name = name.to_string();
    write_atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&s)
            .map_err(|e| e.to_string())?
            .as_bytes(),
    )
    .map_err(|e| e.to_string())?;
    let md = markdown(&name, &s, &t).replacen("\n\n", &format!("\n\n{note}"), 1);
    write_atomic(&dir.join("report.md"), md.as_bytes()).map_err(|e| e.to_string())?;
    let status = match t.get("status") {
        Some(Column::Str(v)) => v.clone(),
        _ => vec![],
    };
    let okv = |c: &str| -> Vec<f64> {
        let v = t.f64(c).unwrap_or_default();
        v.iter()
            .zip(&status)
            .filter(|(_, s)| *s == "ok")
            .map(|(x, _)| *x)
            .collect()
    };
    let (hp, ha) = (okv("perigee_km"), okv("apogee_km"));
    let pts: Vec<(f64, f64)> = hp.iter().zip(&ha).map(|(a, b)| (*a, *b)).collect();
    scatter_with_ellipses(
        &dir.join("perigee_apogee.svg"),
        &format!("{name}: perigee vs apogee"),
        "perigee [km]",
        "apogee [km]",
        &pts,
    )?;
    for (q, label) in QUANTITIES {
        histogram(
            &dir.join(format!("hist_{q}.svg")),
            &format!("{name}: {label}"),
            label,
            &okv(q),
            40,
        )?;
    }
    let mut mf = okv("m_f_kg");
    mf.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = mf.len().max(1) as f64;
    let cdf: Vec<(f64, f64)> = mf
        .iter()
        .enumerate()
        .map(|(i, m)| (*m, (i + 1) as f64 / n))
        .collect();
    line_plot(
        &dir.join("cdf_m_f.svg"),
        &format!("{name}: empirical CDF of m_f"),
        "m_f [kg]",
        "fraction of runs",
        &[Series::new("m_f", cdf)],
        None,
    )?;
    let top: Vec<(String, f64)> = s.perigee_correlations.iter().take(8).cloned().collect();
    bars(
        &dir.join("perigee_correlations.svg"),
        &format!("{name}: inputs vs perigee error (Spearman rho)"),
        "rho",
        &top,
    )?;
    Ok((s, t))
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
        let label = super::manifest::point_label(*p);
        let pdir = super::manifest::point_dir(dir, *p);
        let (t, have) = verified_runs(&pdir, &m, &label, partial)?;
        let note = if have < m.runs() {
            format!("**Partial: {have} of {} runs** (the campaign is not finished; these numbers describe the runs done so far).\n\n", m.runs())
        } else {
            String::new()
        };
        let title = if p.is_some() {
            format!("{name} ({label})")
        } else {
            name.clone()
        };
        rows.push(report_folder(&pdir, t, &title, &note)?);
    }
    if p_is_single(&points) {
        return Ok(());
    }
    // Sweep table ordered by Iyy scale.
    rows.sort_by(|a, b| {
        a.0.sweep_iyy_scale
            .partial_cmp(&b.0.sweep_iyy_scale)
            .unwrap()
    });
    let q = |s: &CampaignSummary, name: &str| {
        s.quantities
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.clone())
            .unwrap()
    };
    let mut md = String::from("# Epsilon sweep\n\nEach point flies the same dispersions with the true Iyy scaled and the inner gains rebuilt for it (eps ~ sqrt(Iyy), paper Table 7.4).\n\n");
    md += "| Iyy scale | eps / eps_b | runs | success % | m_f mean kg | perigee mean km | perigee sigma km | mean |alpha(ts)| deg | sigma alpha(ts) deg | p99.865 |alpha(ts)| deg |\n|---|---|---|---|---|---|---|---|---|---|\n";
    let mut alpha_pts = Vec::new();
    let mut sweep_json = Vec::new();
    for (s, t) in &rows {
        let status = match t.get("status") {
            Some(Column::Str(v)) => v.clone(),
            _ => vec![],
        };
        let a: Vec<f64> = t
            .f64("alpha_at_staging_deg")
            .unwrap_or_default()
            .iter()
            .zip(&status)
            .filter(|(_, st)| *st == "ok")
            .map(|(x, _)| x.abs())
            .collect();
        let abs_alpha = summarize(&a);
        let (m, hp, al) = (
            q(s, "m_f_kg"),
            q(s, "perigee_km"),
            q(s, "alpha_at_staging_deg"),
        );
        md += &format!(
            "| {} | {:.3} | {} | {:.2} | {:.1} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |\n",
            s.sweep_iyy_scale,
            s.sweep_iyy_scale.sqrt(),
            s.count,
            100.0 * s.success_rate,
            m.mean,
            hp.mean,
            hp.sigma,
            abs_alpha.mean,
            al.sigma,
            abs_alpha.percentiles[4].1
        );
        alpha_pts.push((s.sweep_iyy_scale.sqrt().ln(), abs_alpha.mean));
        sweep_json.push(serde_json::json!({"iyy_scale": s.sweep_iyy_scale, "mean_abs_alpha_at_staging_deg": abs_alpha.mean, "summary": s}));
    }
    let best = rows
        .iter()
        .zip(&alpha_pts)
        .min_by(|a, b| a.1 .1.partial_cmp(&b.1 .1).unwrap())
        .map(|(r, _)| r.0.sweep_iyy_scale)
        .unwrap_or(f64::NAN);
    md += &format!("\nSmallest mean |alpha at staging| at Iyy scale {best} (paper Fig. 7.32: the smallest Iyy meets alpha = 0 best).\n");
    write_atomic(&dir.join("report.md"), md.as_bytes()).map_err(|e| e.to_string())?;
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(
            &serde_json::json!({"sweep": sweep_json, "best_alpha_at_staging_iyy_scale": best}),
        )
        .unwrap(),
    )
    .map_err(|e| e.to_string())?;
    line_plot(
        &dir.join("alpha_at_staging_vs_epsilon.svg"),
        "Mean |alpha at staging| vs ln(eps / eps_b)",
        "ln(eps / eps_b) = ln(sqrt(Iyy scale))",
        "mean |alpha(ts)| [deg]",
        &[Series::new("mean |alpha(ts)|", alpha_pts)],
        None,
    )?;
    Ok(())
}
