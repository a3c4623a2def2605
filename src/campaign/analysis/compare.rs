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

/// One campaign folder's analysis, runs and manifest (a single campaign, or one sweep point's
/// folder); with `partial`, the runs done so far.
fn load(dir: &Path, partial: bool) -> Result<(Analysis, Table, Manifest), String> {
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
    let (t, _) = verified_runs(dir, &m, &label, partial)?;
    let title = dir
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    analyze_folder(dir, &t, &title).map(|a| (a, t, m))
}

/// `x` with as many decimals as its `scale` asks for four significant digits of it (a
/// quantity whose spread is 1e-5 shows 1e-8, one whose spread is 1000 shows none).
fn by_scale(x: f64, scale: f64, sign: bool) -> String {
    // A value one side does not have (no run on orbit, no such separation).
    if !x.is_finite() {
        return "-".into();
    }
    let s = if scale.is_finite() && scale > 0.0 {
        scale
    } else if x != 0.0 {
        x.abs()
    } else {
        1.0
    };
    let decimals = (3.0 - s.log10().floor()).clamp(0.0, 15.0) as usize;
    if sign {
        format!("{x:+.decimals$}")
    } else {
        format!("{x:.decimals$}")
    }
}

/// The unit in a quantity's label ("perigee [km]" -> "km"; "" where it has none).
fn unit_of(label: &str) -> &str {
    label
        .rsplit_once('[')
        .and_then(|(_, u)| u.strip_suffix(']'))
        .unwrap_or("")
}

fn ecdf(t: &Table, c: &str) -> Vec<(f64, f64)> {
    let mut v: Vec<f64> = ok_values(t, c)
        .into_iter()
        .filter(|x| x.is_finite())
        .collect();
    v.sort_unstable_by(|a, b| a.total_cmp(b));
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
/// `partial`: campaigns not finished are compared on the runs they have (said at the top).
pub fn compare(a_dir: &Path, b_dir: &Path, out: &Path, partial: bool) -> Result<Document, String> {
    let (a, ta, ma) = load(a_dir, partial)?;
    let (b, tb, mb) = load(b_dir, partial)?;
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
    for (x, t, m) in [("A", &ta, &ma), ("B", &tb, &mb)] {
        if t.rows() < m.runs() {
            d.p(format!(
                "**Partial: {x} has {} of {} runs** (not finished; its numbers describe the \
                runs done so far).",
                t.rows(),
                m.runs()
            ));
        }
    }
    spec_differences(&mut d, &ma, &mb);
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

/// What differs between the two campaigns' manifests (the specs' values, the vehicle, the
/// engine, the build), key by key; the campaign ids and run counts aside.
fn spec_differences(d: &mut Document, a: &Manifest, b: &Manifest) {
    d.h(2, "How the campaigns differ");
    let rows: Vec<Vec<String>> = a
        .differences(b)
        .into_iter()
        .filter(|(k, _, _)| !["campaign_id", "created", "written"].contains(&k.as_str()))
        .map(|(k, x, y)| vec![format!("`{k}`"), x, y])
        .collect();
    if rows.is_empty() {
        d.p("The two manifests agree on every key: the same spec, vehicle, engine and build.");
    } else {
        d.table(&["key", "A", "B"], rows);
    }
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
                let margin = if v.margin.is_finite() {
                    format!(
                        "margin {} {}",
                        by_scale(v.margin, v.margin.abs() / 100.0, true),
                        r.unit
                    )
                    .trim_end()
                    .to_string()
                } else {
                    "no margin: too few runs to bound it".to_string()
                };
                format!(
                    "{} ({} failures, {} allowed; {margin})",
                    v.word(),
                    v.failures,
                    v.allowed_failures
                        .map(|f| f.to_string())
                        .unwrap_or("none".into()),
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
        // What neither has (a separation the vehicles do not have) has no row.
        if qa.count == 0 && qb.count == 0 {
            continue;
        }
        let (dm, lo, hi) =
            mean_difference((qa.mean, qa.sigma, qa.count), (qb.mean, qb.sigma, qb.count));
        // Each quantity by its own scale: four digits of its spread.
        let scale = qa.sigma.max(qb.sigma);
        let g = |x: f64| by_scale(x, scale, false);
        let sg = |x: f64| by_scale(x, scale, true);
        rows.push(vec![
            qa.label.clone(),
            g(qa.mean),
            g(qb.mean),
            format!("{} [{}, {}] {}", sg(dm), sg(lo), sg(hi), unit_of(&qa.label)),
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
    fn numbers_are_shown_by_their_scale() {
        assert_eq!(by_scale(0.0098309, 1.2e-5, false), "0.00983090");
        assert_eq!(by_scale(2.4e-7, 1.2e-5, true), "+0.00000024");
        assert_eq!(by_scale(149921.74, 1500.0, false), "149922");
        assert_eq!(by_scale(148.1937, 0.0091, true), "+148.193700");
        assert_eq!(by_scale(f64::NAN, 1.0, true), "-");
        assert_eq!(unit_of("perigee [km]"), "km");
        assert_eq!(unit_of("e"), "");
    }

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
