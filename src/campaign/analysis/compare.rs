//! `ascentmc compare A B`: two campaigns side by side, the same statistics as their reports,
//! and the differences with their intervals (success rates: Newcombe's hybrid score interval
//! from the two Wilson intervals; means: Welch's normal interval), in compare.md and
//! compare.html.

use super::report::{verified_runs, write_document};
use super::statistics::{analyze_folder, ok_values, Analysis};
use crate::campaign::execution::manifest::Manifest;
use crate::output::Table;
use crate::report::document::Document;
use crate::report::figure::Figure;
use std::path::Path;

/// The difference of two proportions with its 95% interval (Newcombe 1998, method 10).
pub(crate) fn proportion_difference(a: (usize, usize), b: (usize, usize)) -> (f64, f64, f64) {
    let p = |k: usize, n: usize| k as f64 / n.max(1) as f64;
    let (pa, pb) = (p(a.0, a.1), p(b.0, b.1));
    let (la, ua) = crate::report::stats::wilson(a.0, a.1);
    let (lb, ub) = crate::report::stats::wilson(b.0, b.1);
    let d = pb - pa;
    (
        d,
        d - ((pb - lb).powi(2) + (ua - pa).powi(2)).sqrt(),
        d + ((ub - pb).powi(2) + (pa - la).powi(2)).sqrt(),
    )
}

/// B's mean minus A's with its 95% (normal, Welch) interval.
pub(crate) fn mean_difference(a: (f64, f64, usize), b: (f64, f64, usize)) -> (f64, f64, f64) {
    let d = b.0 - a.0;
    let se = (a.1 * a.1 / a.2.max(1) as f64 + b.1 * b.1 / b.2.max(1) as f64).sqrt();
    (d, d - 1.959963984540054 * se, d + 1.959963984540054 * se)
}

/// One campaign folder's analysis and runs (a single campaign, or one sweep point's folder).
fn load(dir: &Path) -> Result<(Analysis, Table), String> {
    let (m, point) = match Manifest::load(dir)? {
        Some(m) => {
            let points = m.points();
            if !(points.len() == 1 && points[0].is_none()) {
                return Err(format!(
                    "{} is an epsilon sweep: compare one of its point folders",
                    dir.display()
                ));
            }
            (m, None)
        }
        None => {
            // A sweep point's folder: the manifest is one level up.
            let parent = dir
                .parent()
                .ok_or_else(|| format!("{}: not a campaign folder", dir.display()))?;
            let m = Manifest::require(parent).map_err(|_| {
                format!(
                    "{}: not a campaign folder (no manifest.json here or above)",
                    dir.display()
                )
            })?;
            let p = m
                .points()
                .into_iter()
                .find(|p| crate::campaign::execution::manifest::point_dir(parent, *p) == dir)
                .ok_or_else(|| {
                    format!(
                        "{}: not one of {}'s folders",
                        dir.display(),
                        parent.display()
                    )
                })?;
            (m, p)
        }
    };
    let label = crate::campaign::execution::manifest::point_label(point);
    let (t, _) = verified_runs(dir, &m, &label, false)?;
    let title = dir
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    analyze_folder(dir, &t, &title).map(|a| (a, t))
}

fn ecdf(t: &Table, c: &str) -> Vec<(f64, f64)> {
    let mut v: Vec<f64> = ok_values(t, c)
        .into_iter()
        .filter(|x| x.is_finite())
        .collect();
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len().max(1) as f64;
    v.into_iter()
        .enumerate()
        .map(|(i, x)| (x, (i + 1) as f64 / n))
        .collect()
}

/// Where `compare A B` writes without `--out`: results/compare-A-vs-B (the folders' names).
pub fn default_out(a: &Path, b: &Path) -> std::path::PathBuf {
    let name = |p: &Path| {
        p.file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default()
    };
    Path::new("results").join(format!("compare-{}-vs-{}", name(a), name(b)))
}

/// Compare campaign folders `a` and `b`; compare.md, compare.html and figures into `out`.
pub fn compare(a_dir: &Path, b_dir: &Path, out: &Path) -> Result<Document, String> {
    let (a, ta) = load(a_dir)?;
    let (b, tb) = load(b_dir)?;
    let (an, bn) = (a_dir.display().to_string(), b_dir.display().to_string());
    let mut d = Document::default();
    d.h(1, format!("Comparison: A = {} vs B = {}", a.title, b.title));
    d.p(format!(
        "A: `{an}`; B: `{bn}`. Differences are B - A with 95% intervals (success rates: \
        Newcombe's hybrid score interval; means: Welch's normal interval)."
    ));
    let keys = [
        "campaign",
        "backend",
        "adapter",
        "precision",
        "seed",
        "sampling",
        "version",
        "revision",
    ];
    d.table(
        &["", "A", "B"],
        keys.iter()
            .map(|k| {
                vec![
                    k.to_string(),
                    a.provenance.get(*k).cloned().unwrap_or_default(),
                    b.provenance.get(*k).cloned().unwrap_or_default(),
                ]
            })
            .chain(std::iter::once(vec![
                "runs".into(),
                a.runs.to_string(),
                b.runs.to_string(),
            ]))
            .collect(),
    );
    verdicts(&mut d, &a, &b);
    statistics(&mut d, &a, &b);
    cdfs(&mut d, &ta, &tb);
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    // The report's writer names its page report.*; a comparison is compare.*.
    let tmp = out.join(".compare-page");
    std::fs::create_dir_all(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
    write_document(&tmp, &d, &format!("Comparison: {} vs {}", a.title, b.title))?;
    for entry in std::fs::read_dir(&tmp)
        .map_err(|e| e.to_string())?
        .flatten()
    {
        let name = entry
            .file_name()
            .to_string_lossy()
            .replace("report.", "compare.");
        std::fs::rename(entry.path(), out.join(name)).map_err(|e| e.to_string())?;
    }
    let _ = std::fs::remove_dir(&tmp);
    Ok(d)
}

/// Success rates with the difference's interval, and each requirement's verdict in both.
fn verdicts(d: &mut Document, a: &Analysis, b: &Analysis) {
    d.h(2, "Success and verdicts");
    let (dd, lo, hi) = proportion_difference((a.successes, a.runs), (b.successes, b.runs));
    d.p(format!(
        "Success: A {:.2}%, B {:.2}%; B - A = {:+.2} points [{:+.2}, {:+.2}].",
        100.0 * a.success_rate,
        100.0 * b.success_rate,
        100.0 * dd,
        100.0 * lo,
        100.0 * hi
    ));
    let verdict = |x: &Analysis, name: &str| {
        x.requirements
            .iter()
            .find(|r| r.name == name)
            .map(|r| {
                let v = &r.verification;
                format!(
                    "{} ({} failures, {} allowed; margin {:.4} {})",
                    v.word(),
                    v.failures,
                    v.allowed_failures
                        .map(|f| f.to_string())
                        .unwrap_or("none".into()),
                    v.margin,
                    r.unit
                )
            })
            .unwrap_or_else(|| "-".into())
    };
    let mut names: Vec<String> = a.requirements.iter().map(|r| r.name.clone()).collect();
    for r in &b.requirements {
        if !names.contains(&r.name) {
            names.push(r.name.clone());
        }
    }
    d.table(
        &["requirement", "A", "B"],
        names
            .iter()
            .map(|n| vec![n.clone(), verdict(a, n), verdict(b, n)])
            .collect(),
    );
}

/// Every headline quantity in both: means with the difference's interval, sigmas, quantiles.
fn statistics(d: &mut Document, a: &Analysis, b: &Analysis) {
    d.h(2, "Statistics");
    let mut rows = Vec::new();
    for qa in &a.quantities {
        let Some(qb) = b.quantity(&qa.column) else {
            continue;
        };
        let (dm, lo, hi) =
            mean_difference((qa.mean, qa.sigma, qa.count), (qb.mean, qb.sigma, qb.count));
        let g = |x: f64| format!("{x:.6}");
        rows.push(vec![
            qa.label.clone(),
            g(qa.mean),
            g(qb.mean),
            format!("{dm:+.6} [{lo:+.6}, {hi:+.6}]"),
            g(qa.sigma),
            g(qb.sigma),
            if qa.sigma > 0.0 {
                format!("{:.3}", qb.sigma / qa.sigma)
            } else {
                "-".into()
            },
            g(qa.p_high),
            g(qb.p_high),
        ]);
    }
    d.table(
        &[
            "quantity (runs that reached orbit)",
            "A mean",
            "B mean",
            "B - A [95%]",
            "A sigma",
            "B sigma",
            "sigma B/A",
            "A p99.865",
            "B p99.865",
        ],
        rows,
    );
}

/// Empirical CDFs of perigee, m_f and qbar |alpha| overlaid.
fn cdfs(d: &mut Document, ta: &Table, tb: &Table) {
    for (c, label) in [
        ("perigee_km", "perigee [km]"),
        ("m_f_kg", "m_f [kg]"),
        ("max_qbar_alpha_pa_deg", "max qbar |alpha| [Pa deg]"),
    ] {
        let fig = Figure::new(
            &format!("Empirical CDF of {label}"),
            label,
            "fraction of runs [-]",
        )
        .line("A", ecdf(ta, c))
        .dashed("B", ecdf(tb, c));
        d.figure(
            &format!("compare_cdf_{c}.svg"),
            &format!("{label}: A solid, B dashed"),
            fig.svg(),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_and_their_intervals() {
        // Newcombe's example 1: 56/70 vs 48/80 -> difference 0.2, interval [0.0524, 0.3339].
        let (d, lo, hi) = proportion_difference((48, 80), (56, 70));
        assert!((d - 0.2).abs() < 1e-12);
        assert!(
            (lo - 0.0524).abs() < 1e-3 && (hi - 0.3339).abs() < 1e-3,
            "{lo} {hi}"
        );
        let (d, lo, hi) = mean_difference((1.0, 2.0, 100), (2.0, 2.0, 100));
        assert!((d - 1.0).abs() < 1e-12 && (hi - lo - 2.0 * 1.96 * 0.2828427).abs() < 1e-4);
    }
}
