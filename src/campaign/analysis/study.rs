//! The report of an epsilon study (`[study]`, paper 7.5 and ch. 8's question): one row per
//! point (study.parquet), the order of each quantity in epsilon (report::order_fit), the
//! epsilon where the design stops meeting the spec's requirements, the nominal closed loops of
//! every point over the reduced optimum (Figs. 7.27-7.32 for the whole study), Table 7.4 for
//! the paper's vehicle, and two comparisons the paper did not make: the gains kept at eps_b,
//! and the pitch-rate reference switched.

use super::statistics::{ok_values, Analysis};
use crate::campaign::definition::spec::{Study, MIN_FIT_POINTS};
use crate::campaign::execution::manifest::Manifest;
use crate::output::{human, write_atomic, Column, Table};
use crate::report::document::Document;
use crate::report::figure::Figure;
use crate::report::order_fit::{fit, interval, OrderFit};
use crate::report::stats::{percentile, wilson};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// The study's table of points.
pub const STUDY_TABLE: &str = "study.parquet";

/// One point of the study: its named numbers, in the table's column order (NaN where a
/// quantity does not exist: written as null), and the requirements it fails.
pub struct Point {
    pub values: Vec<(&'static str, f64)>,
    pub failed: Vec<String>,
    /// The requirements its runs are too few to show, even without a failure.
    pub undemonstrated: Vec<String>,
}

impl Point {
    pub fn get(&self, name: &str) -> f64 {
        self.values
            .iter()
            .find(|(n, _)| *n == name)
            .map_or(f64::NAN, |(_, v)| *v)
    }
}

/// Mean and p-th percentile of `v` (NaN where empty).
fn mean_p(v: &[f64], p: f64) -> (f64, f64) {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    s.sort_by(f64::total_cmp);
    (s.iter().sum::<f64>() / s.len() as f64, percentile(&s, p))
}

/// A number of a nominal closed loop's record (campaign.json), NaN where null.
fn field(v: Option<&Value>, key: &str) -> f64 {
    v.and_then(|v| v[key].as_f64()).unwrap_or(f64::NAN)
}

/// The point of sweep point analysis `a` with its runs `t`.
fn point(a: &Analysis, t: &Table) -> Point {
    let (hp, ha) = (a.target.perigee_alt / 1e3, a.target.apogee_alt / 1e3);
    let m_f_ref = a.m_f_point_mass_kg.unwrap_or(f64::NAN);
    let ok = |c: &str| ok_values(t, c);
    let abs = |v: Vec<f64>| v.into_iter().map(f64::abs).collect::<Vec<_>>();
    let alpha = mean_p(&abs(ok("alpha_at_staging_deg")), 99.0);
    let (alpha_signed, _) = mean_p(&ok("alpha_at_staging_deg"), 50.0);
    let penalty: Vec<f64> = ok("m_f_kg").iter().map(|m| m_f_ref - m).collect();
    let penalty = mean_p(&penalty, 99.865);
    let miss = |c: &str, target: f64| {
        let v: Vec<f64> = ok(c).iter().map(|x| x - target).collect();
        let (mean, _) = mean_p(&v, 50.0);
        let (abs_mean, abs_p99) = mean_p(&abs(v), 99.0);
        (mean, abs_mean, abs_p99)
    };
    let (pm, pa, pp) = miss("perigee_km", hp);
    let (am, aa, ap) = miss("apogee_km", ha);
    let sat = mean_p(&ok("gimbal_saturated_s"), 100.0);
    let q = mean_p(&ok("max_abs_q_degps"), 99.0);
    let qa = mean_p(&ok("max_qbar_alpha_pa_deg"), 99.0);
    let (lo, hi) = wilson(a.successes, a.runs);
    let meta: Option<Value> = std::fs::read_to_string(Path::new(&a.folder).join("campaign.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok());
    // A nominal loop that did not end "ok" (saturated, crashed, ...) gives no numbers.
    let nominal = |which: Option<&str>| -> [f64; 6] {
        let v = meta
            .as_ref()
            .and_then(|m| match which {
                None => m.get("nominal_closed_loop"),
                Some(k) => m.get("study_nominals").and_then(|s| s.get(k)),
            })
            .filter(|v| v["status"] == "ok");
        [
            m_f_ref - field(v, "m_f_kg"),
            field(v, "alpha_at_staging_deg").abs(),
            field(v, "perigee_km") - hp,
            field(v, "apogee_km") - ha,
            field(v, "max_abs_q_degps"),
            field(v, "alpha_at_staging_deg"),
        ]
    };
    let [n_pen, n_al, n_hp, n_ha, n_q, n_alpha] = nominal(None);
    let [k_pen, k_al, k_hp, ..] = nominal(Some("gains_kept"));
    let [s_pen, s_al, s_hp, ..] = nominal(Some("pitch_rate_reference_switched"));
    let verdicts = |word: &str| -> Vec<String> {
        a.requirements
            .iter()
            .filter(|r| r.verification.word() == word)
            .map(|r| r.statement.clone())
            .collect()
    };
    let (failed, undemonstrated) = (verdicts("not met"), verdicts("not demonstrated"));
    let col = collapse_of(a, t);
    let cf = |f: &dyn Fn(&Collapse) -> f64| col.as_ref().map_or(f64::NAN, f);
    Point {
        values: vec![
            ("eps", a.sweep_iyy_scale.sqrt()),
            ("iyy_scale", a.sweep_iyy_scale),
            ("runs", a.runs as f64),
            ("successes", a.successes as f64),
            ("success_rate", a.success_rate),
            ("success_ci95_low", lo),
            ("success_ci95_high", hi),
            ("alpha_at_staging_mean_deg", alpha_signed),
            ("abs_alpha_at_staging_mean_deg", alpha.0),
            ("abs_alpha_at_staging_p99_deg", alpha.1),
            ("penalty_mean_kg", penalty.0),
            ("penalty_p99865_kg", penalty.1),
            ("perigee_miss_mean_km", pm),
            ("abs_perigee_miss_mean_km", pa),
            ("abs_perigee_miss_p99_km", pp),
            ("apogee_miss_mean_km", am),
            ("abs_apogee_miss_mean_km", aa),
            ("abs_apogee_miss_p99_km", ap),
            ("gimbal_saturated_mean_s", sat.0),
            ("gimbal_saturated_max_s", sat.1),
            ("max_abs_q_mean_degps", q.0),
            ("max_abs_q_p99_degps", q.1),
            ("max_qbar_alpha_mean_pa_deg", qa.0),
            ("max_qbar_alpha_p99_pa_deg", qa.1),
            ("nominal_penalty_kg", n_pen),
            ("nominal_alpha_at_staging_deg", n_alpha),
            ("nominal_abs_alpha_at_staging_deg", n_al),
            ("nominal_perigee_miss_km", n_hp),
            ("nominal_apogee_miss_km", n_ha),
            ("nominal_max_abs_q_degps", n_q),
            ("gains_kept_penalty_kg", k_pen),
            ("gains_kept_abs_alpha_at_staging_deg", k_al),
            ("gains_kept_perigee_miss_km", k_hp),
            ("switched_penalty_kg", s_pen),
            ("switched_abs_alpha_at_staging_deg", s_al),
            ("switched_perigee_miss_km", s_hp),
            ("collapse_arm_scale", cf(&|_| 1.0 / a.sweep_iyy_scale)),
            ("collapse_runs", cf(&|c| c.flown as f64)),
            ("collapse_ok_arm", cf(&|c| c.ok_arm as f64)),
            ("collapse_ok_iyy", cf(&|c| c.ok_iyy as f64)),
            ("collapse_paired", cf(&|c| c.paired as f64)),
            ("collapse_dm_f_kg_mean", cf(&|c| c.diffs[0].0)),
            ("collapse_dm_f_kg_ci95", cf(&|c| c.diffs[0].1)),
            ("collapse_dalpha_at_staging_deg_mean", cf(&|c| c.diffs[1].0)),
            ("collapse_dalpha_at_staging_deg_ci95", cf(&|c| c.diffs[1].1)),
            ("collapse_dperigee_km_mean", cf(&|c| c.diffs[2].0)),
            ("collapse_dperigee_km_ci95", cf(&|c| c.diffs[2].1)),
        ],
        failed,
        undemonstrated,
    }
}

/// The quantities whose order in epsilon the study fits: (column, name, unit). Signed, so
/// that a quantity that crosses zero is still one smooth expansion; the apogee miss is
/// minus the perigee miss (every run ends at a = a_f).
pub const FITTED: [(&str, &str, &str); 6] = [
    ("penalty_mean_kg", "penalty (mean)", "kg"),
    (
        "alpha_at_staging_mean_deg",
        "alpha at staging (mean)",
        "deg",
    ),
    ("perigee_miss_mean_km", "perigee miss (mean)", "km"),
    ("nominal_penalty_kg", "nominal penalty", "kg"),
    (
        "nominal_alpha_at_staging_deg",
        "nominal alpha at staging",
        "deg",
    ),
    ("nominal_perigee_miss_km", "nominal perigee miss", "km"),
];

/// The points an order fit uses: those at or below `fit_below` in eps, and at least the
/// lowest MIN_FIT_POINTS (points in increasing eps).
pub fn fit_points(eps: &[f64], fit_below: f64) -> usize {
    let below = eps
        .iter()
        .filter(|e| **e <= fit_below * (1.0 + 1e-9))
        .count();
    below.max(MIN_FIT_POINTS).min(eps.len())
}

/// The order fits of `FITTED` over the lowest `n` points.
pub fn fits(points: &[Point], n: usize) -> Vec<(&'static str, Option<OrderFit>)> {
    FITTED
        .iter()
        .map(|(c, _, _)| {
            let xy: Vec<(f64, f64)> = points[..n]
                .iter()
                .map(|p| (p.get("eps"), p.get(c)))
                .collect();
            (*c, fit(&xy))
        })
        .collect()
}

/// A number for the page: 4 significant digits as a person writes them, '-' where missing.
fn cell(v: f64) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    let r: f64 = format!("{v:.3e}").parse().unwrap_or(v);
    human(r)
}

/// The study's report of the campaign folder `dir`: its points' analyses and runs `rows`.
pub(crate) fn write_study(
    dir: &Path,
    m: &Manifest,
    rows: &[(Analysis, Table)],
    study: &Study,
) -> Result<(), String> {
    let name = m.fields["spec_name"]
        .as_str()
        .unwrap_or("study")
        .to_string();
    let mut points: Vec<Point> = rows.iter().map(|(a, t)| point(a, t)).collect();
    points.sort_by(|a, b| a.get("eps").total_cmp(&b.get("eps")));
    let eps: Vec<f64> = points.iter().map(|p| p.get("eps")).collect();
    let n_fit = fit_points(&eps, study.fit_below);
    let fitted = fits(&points, n_fit);
    let mut d = Document::default();
    d.h(1, format!("Epsilon study: {name}"));
    let vehicle = rows
        .first()
        .map(|r| r.0.vehicle.clone())
        .unwrap_or_default();
    d.p(format!(
        "{vehicle}: {} points of epsilon from {} to {} eps_b, each reached through the pitch \
        inertia (Iyy scales as eps^2) with the inner gains rebuilt for it and the same dispersed \
        draws flown at every point (common random numbers). The outer gains come from the \
        reduced (eps = 0) problem and are the same at every point. Each point's folder holds its \
        full report.",
        points.len(),
        cell(eps[0]),
        cell(eps[eps.len() - 1])
    ));
    summary_section(&mut d, &points, &fitted, n_fit);
    points_table(&mut d, &points);
    order_figures(&mut d, &points, &fitted);
    quantity_figures(&mut d, &points);
    overlay_figures(&mut d, dir, rows);
    comparisons(&mut d, &points);
    collapse_section(&mut d, &points);
    if let Some(t) = table_7_4(m, rows) {
        d.h(2, "Table 7.4 at its three points");
        d.p(
            "The nominal closed loop at Iyy / 10, Iyy and Iyy x 10 beside the paper's printed \
            values (the alpha constraint on, the inner gains rebuilt).",
        );
        d.table(
            &["case", "", "m_f kg", "perigee km", "apogee km", "t_f s"],
            t,
        );
    }
    super::report::write_document(dir, &d, &format!("Epsilon study: {name}"))?;
    write_table(dir, &points)?;
    let summary = json!({
        "campaign": name,
        "vehicle": vehicle,
        "fit_points": n_fit,
        "fit_below_eps": study.fit_below,
        "fits": fitted.iter().map(|(c, f)| (c.to_string(), json!(f))).collect::<BTreeMap<_, _>>(),
        "breaking": breaking(&points).map(|(e, why)| json!({"eps": e, "fails": why})),
        "points": points.iter().map(point_json).collect::<Vec<_>>(),
    });
    write_atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)
            .map_err(|e| e.to_string())?
            .as_bytes(),
    )
    .map_err(|e| e.to_string())
}

fn point_json(p: &Point) -> Value {
    let mut o: serde_json::Map<String, Value> = p
        .values
        .iter()
        .map(|(k, v)| {
            (
                k.to_string(),
                if v.is_finite() { json!(v) } else { Value::Null },
            )
        })
        .collect();
    o.insert("failed_requirements".into(), json!(p.failed));
    o.insert(
        "undemonstrated_requirements".into(),
        json!(p.undemonstrated),
    );
    Value::Object(o)
}

/// study.parquet: one row per point, the columns of `Point::values` and the requirements
/// each fails.
fn write_table(dir: &Path, points: &[Point]) -> Result<(), String> {
    let mut t = Table::default();
    if let Some(first) = points.first() {
        for (k, _) in &first.values {
            t.push_f64(k, points.iter().map(|p| p.get(k)).collect());
        }
    }
    t.push(
        "failed_requirements",
        Column::Str(points.iter().map(|p| p.failed.join("; ")).collect()),
    );
    t.push(
        "undemonstrated_requirements",
        Column::Str(points.iter().map(|p| p.undemonstrated.join("; ")).collect()),
    );
    t.write_parquet(&dir.join(STUDY_TABLE))
        .map_err(|e| e.to_string())
}

/// The first point, in increasing eps, that fails a requirement, with what fails there.
fn breaking(points: &[Point]) -> Option<(f64, Vec<String>)> {
    points
        .iter()
        .find(|p| !p.failed.is_empty())
        .map(|p| (p.get("eps"), p.failed.clone()))
}

fn summary_section(
    d: &mut Document,
    points: &[Point],
    fitted: &[(&str, Option<OrderFit>)],
    n_fit: usize,
) {
    d.h(2, "Summary");
    let mut items: Vec<String> = fitted
        .iter()
        .map(|(c, f)| {
            let (_, name, unit) = FITTED
                .iter()
                .find(|q| q.0 == *c)
                .expect("a fitted quantity");
            match f {
                Some(f) => {
                    let limit = match f.limit_ci95 {
                        Some((lo, hi)) => format!("limit {} {unit}", interval(lo, hi)),
                        None => "limit without an interval".into(),
                    };
                    format!("{} ({limit})", f.describe(name, unit))
                }
                None if points.iter().all(|p| !p.get(c).is_finite()) => {
                    format!("{name}: no point has one (no staging, or no run on orbit)")
                }
                None => format!("{name}: too few points with a value to fit"),
            }
        })
        .collect();
    items.insert(
        0,
        format!(
            "Orders fitted as y(eps) = y0 + C eps^p + D eps^(p+1) over the lowest {n_fit} \
            points (eps {} to {} eps_b), with 95% intervals:",
            cell(points[0].get("eps")),
            cell(points[n_fit - 1].get("eps"))
        ),
    );
    items.push(match breaking(points) {
        Some((e, why)) => format!(
            "The design stops meeting the spec's requirements at eps = {} eps_b (Iyy x {}): {}.",
            cell(e),
            cell(e * e),
            why.join("; ")
        ),
        None => "No point fails the spec's requirements.".into(),
    });
    if let Some(line) = collapse_summary(points) {
        items.push(line);
    }
    let few: Vec<String> = points
        .iter()
        .filter(|p| !p.undemonstrated.is_empty())
        .map(|p| cell(p.get("eps")))
        .collect();
    if !few.is_empty() {
        items.push(format!(
            "Too few runs to demonstrate every requirement, even without a failure, at eps = {} \
            eps_b (each point's report says how many runs would).",
            few.join(", ")
        ));
    }
    d.list(items);
}

/// The differences the collapse check reads as none whatever their intervals: below the step
/// control's accuracy of a run (10 g and 1 m, docs/validation.md) and 1e-4 deg of alpha, where
/// the two routes' engines (the scalar path's libm, the lane engine's polynomials) differ.
const COLLAPSE_RESOLUTION: [(&str, f64); 3] = [
    ("collapse_dm_f_kg", 0.01),
    ("collapse_dalpha_at_staging_deg", 1e-4),
    ("collapse_dperigee_km", 1e-3),
];

/// The collapse check in one line: the points where the moment-arm route flies the Iyy
/// route's closed loop within the 95% intervals (m_f, alpha at staging and perigee), and
/// those where it does not.
fn collapse_summary(points: &[Point]) -> Option<String> {
    let checked: Vec<&Point> = points
        .iter()
        .filter(|p| p.get("collapse_paired") >= 2.0)
        .collect();
    if checked.is_empty() {
        return None;
    }
    let same = |p: &Point| {
        COLLAPSE_RESOLUTION.iter().all(|(c, r)| {
            let m = p.get(&format!("{c}_mean")).abs();
            m <= p.get(&format!("{c}_ci95")).max(*r)
        })
    };
    let list = |want: bool| -> Vec<String> {
        checked
            .iter()
            .filter(|p| same(p) == want)
            .map(|p| cell(p.get("eps")))
            .collect()
    };
    let (same_at, differs_at) = (list(true), list(false));
    let head = "Collapse (epsilon through the thrust moment arm, the same draws)";
    Some(match (same_at.is_empty(), differs_at.is_empty()) {
        (_, true) => format!(
            "{head}: the closed loop is the Iyy route's within the 95% intervals at every \
            point checked."
        ),
        (true, false) => format!(
            "{head}: the closed loop differs from the Iyy route's at every point checked ({} \
            eps_b).",
            differs_at.join(", ")
        ),
        (false, false) => format!(
            "{head}: the closed loop is the Iyy route's within the 95% intervals at eps = {} \
            eps_b; it differs at {} eps_b.",
            same_at.join(", "),
            differs_at.join(", ")
        ),
    })
}

/// The columns of the page's table: (column, header).
const PAGE_COLUMNS: [(&str, &str); 12] = [
    ("eps", "eps / eps_b"),
    ("iyy_scale", "Iyy scale"),
    ("success_rate", "success"),
    ("abs_alpha_at_staging_mean_deg", "mean |alpha(ts)| deg"),
    ("abs_alpha_at_staging_p99_deg", "p99 |alpha(ts)| deg"),
    ("penalty_mean_kg", "penalty mean kg"),
    ("penalty_p99865_kg", "penalty at m_f p0.135 kg"),
    ("abs_perigee_miss_mean_km", "mean |perigee miss| km"),
    ("abs_apogee_miss_mean_km", "mean |apogee miss| km"),
    ("gimbal_saturated_mean_s", "gimbal limit mean s"),
    ("max_abs_q_p99_degps", "p99 max |q| deg/s"),
    ("max_qbar_alpha_p99_pa_deg", "p99 max qbar|alpha| Pa deg"),
];

fn points_table(d: &mut Document, points: &[Point]) {
    d.h(2, "Points");
    let header: Vec<&str> = PAGE_COLUMNS.iter().map(|c| c.1).collect();
    let rows = points
        .iter()
        .map(|p| {
            PAGE_COLUMNS
                .iter()
                .map(|(c, _)| {
                    if *c == "success_rate" {
                        format!(
                            "{}% ({}-{})",
                            cell(100.0 * p.get(c)),
                            cell(100.0 * p.get("success_ci95_low")),
                            cell(100.0 * p.get("success_ci95_high"))
                        )
                    } else {
                        cell(p.get(c))
                    }
                })
                .collect()
        })
        .collect();
    d.table(&header, rows);
    d.p(
        "Success with its 95% Wilson interval; the penalty is m_f of the reduced optimum less \
        m_f flown, over the runs that reached orbit (its tail includes the dispersed lift-off \
        mass); misses against the target orbit. Every run ends at the target's semi-major \
        axis, so the apogee miss is minus the perigee miss.",
    );
}

/// log-log figures of each fitted quantity's departure |y - y0| from its limit, with the fit.
fn order_figures(d: &mut Document, points: &[Point], fitted: &[(&str, Option<OrderFit>)]) {
    for (c, f) in fitted {
        let Some(f) = f else { continue };
        let (_, name, unit) = FITTED
            .iter()
            .find(|q| q.0 == *c)
            .expect("a fitted quantity");
        let dep: Vec<(f64, f64)> = points
            .iter()
            .map(|p| (p.get("eps"), (p.get(c) - f.limit).abs()))
            .collect();
        let line: Vec<(f64, f64)> = points
            .iter()
            .map(|p| {
                let e = p.get("eps");
                let departure =
                    f.coefficient * e.powf(f.order) + f.next_coefficient * e.powf(f.order + 1.0);
                (e, departure.abs())
            })
            .collect();
        let fig = Figure::new(
            &format!("{name}: departure from its eps -> 0 limit"),
            "eps / eps_b",
            &format!("|y - y0| [{unit}]"),
        )
        .log_axes(true, true)
        .points("points", dep, 4.0)
        .dashed("the fit", line)
        .vline(f.eps_range.1, "highest point fitted", true);
        d.figure(
            &format!("study_order_{c}.svg"),
            &f.describe(name, unit),
            fig.svg(),
        );
    }
}

/// Each quantity against eps (log eps axis).
fn quantity_figures(d: &mut Document, points: &[Point]) {
    let series =
        |c: &str| -> Vec<(f64, f64)> { points.iter().map(|p| (p.get("eps"), p.get(c))).collect() };
    let bars: Vec<(f64, f64, f64)> = points
        .iter()
        .map(|p| {
            (
                p.get("eps"),
                100.0 * p.get("success_ci95_low"),
                100.0 * p.get("success_ci95_high"),
            )
        })
        .collect();
    let pct: Vec<(f64, f64)> = series("success_rate")
        .into_iter()
        .map(|(e, v)| (e, 100.0 * v))
        .collect();
    let figs: Vec<(&str, &str, &str, Figure)> = vec![
        (
            "study_success.svg",
            "Success rate against epsilon, with its 95% Wilson interval",
            "",
            Figure::new("Success rate", "eps / eps_b", "success [%]")
                .line_markers("success", pct)
                .error_bars("95% interval", bars),
        ),
        (
            "study_alpha_at_staging.svg",
            "|alpha at staging| against epsilon",
            "",
            Figure::new("|alpha at staging|", "eps / eps_b", "|alpha(ts)| [deg]")
                .line_markers("mean", series("abs_alpha_at_staging_mean_deg"))
                .line_markers("p99", series("abs_alpha_at_staging_p99_deg"))
                .dashed("nominal", series("nominal_abs_alpha_at_staging_deg")),
        ),
        (
            "study_penalty.svg",
            "Propellant penalty against the reduced optimum (its tail, which the dispersed \
            lift-off mass sets, is in the table)",
            "",
            Figure::new("Penalty m_f,ref - m_f", "eps / eps_b", "penalty [kg]")
                .line_markers("mean", series("penalty_mean_kg"))
                .dashed("nominal", series("nominal_penalty_kg"))
                .dashed(
                    "nominal, gains kept at eps_b",
                    series("gains_kept_penalty_kg"),
                ),
        ),
        (
            "study_orbit_miss.svg",
            "Orbit miss against epsilon",
            "",
            Figure::new("Orbit miss", "eps / eps_b", "|miss| [km]")
                .line_markers("perigee mean", series("abs_perigee_miss_mean_km"))
                .line_markers("perigee p99", series("abs_perigee_miss_p99_km"))
                .line_markers("apogee mean", series("abs_apogee_miss_mean_km"))
                .line_markers("apogee p99", series("abs_apogee_miss_p99_km")),
        ),
        (
            "study_gimbal_limit.svg",
            "Time at the gimbal limit against epsilon",
            "",
            Figure::new("Time at the gimbal limit", "eps / eps_b", "time [s]")
                .line_markers("mean", series("gimbal_saturated_mean_s"))
                .line_markers("max", series("gimbal_saturated_max_s")),
        ),
        (
            "study_max_q.svg",
            "Largest pitch rate against epsilon",
            "",
            Figure::new("max |q|", "eps / eps_b", "max |q| [deg/s]")
                .line_markers("mean", series("max_abs_q_mean_degps"))
                .line_markers("p99", series("max_abs_q_p99_degps")),
        ),
        (
            "study_max_qbar_alpha.svg",
            "Largest qbar |alpha| against epsilon",
            "",
            Figure::new(
                "max qbar |alpha|",
                "eps / eps_b",
                "max qbar |alpha| [Pa deg]",
            )
            .line_markers("mean", series("max_qbar_alpha_mean_pa_deg"))
            .line_markers("p99", series("max_qbar_alpha_p99_pa_deg")),
        ),
    ];
    d.h(2, "Against epsilon");
    for (file, caption, _, fig) in figs {
        d.figure(file, caption, fig.log_axes(true, false).svg());
    }
}

/// The nominal closed loop of every point against time, over the reduced optimum.
fn overlay_figures(d: &mut Document, dir: &Path, rows: &[(Analysis, Table)]) {
    let mut loops: Vec<(f64, Table)> = rows
        .iter()
        .filter_map(|(a, _)| {
            let t = Table::read_parquet(
                &Path::new(&a.folder).join(crate::campaign::execution::histories::NOMINAL_HISTORY),
            )
            .ok()?;
            Some((a.sweep_iyy_scale.sqrt(), t))
        })
        .collect();
    if loops.is_empty() {
        return;
    }
    loops.sort_by(|a, b| a.0.total_cmp(&b.0));
    let reduced =
        Table::read_parquet(&dir.join(crate::campaign::execution::cache::REDUCED_OPTIMUM)).ok();
    d.h(2, "Nominal closed loops (Figs. 7.27-7.32)");
    for (col, what, unit) in [
        ("h_km", "altitude h", "km"),
        ("gamma_deg", "flight-path angle gamma", "deg"),
        ("theta_deg", "pitch angle theta", "deg"),
        ("q_degps", "pitch rate q", "deg/s"),
        ("beta_deg", "gimbal beta", "deg"),
        ("alpha_deg", "angle of attack alpha", "deg"),
    ] {
        let mut fig = Figure::new(
            &format!("Nominal {what} at every epsilon"),
            "t [s]",
            &format!("{col} [{unit}]"),
        );
        for (e, t) in &loops {
            if let (Some(ts), Some(v)) = (t.f64("t_s"), t.f64(col)) {
                fig = fig.line(
                    &format!("eps {}", cell(*e)),
                    ts.into_iter().zip(v).collect(),
                );
            }
        }
        if let Some(r) = &reduced {
            if let (Some(ts), Some(v)) = (r.f64("t_s"), r.f64(col)) {
                fig = fig.dashed("reduced optimum", ts.into_iter().zip(v).collect());
            }
        }
        d.figure(
            &format!("study_nominal_{col}.svg"),
            &format!("The nominal {what} of every point, the reduced optimum dashed"),
            fig.svg(),
        );
    }
}

/// The gains kept at eps_b, and the pitch-rate reference switched, against the study's own
/// nominal at each point.
fn comparisons(d: &mut Document, points: &[Point]) {
    d.h(2, "Gains rebuilt or kept; the pitch-rate reference");
    d.p(
        "The nominal closed loop at each point three ways: the study's (inner gains rebuilt for \
        the point's Iyy), with the gains kept at eps_b (an inertia error the gains were not \
        redesigned for), and with the pitch-rate reference switched (q_ref = 0 against the \
        reference's own pitch rate, the chapter-8 remedy).",
    );
    let rows = points
        .iter()
        .map(|p| {
            [
                "eps",
                "nominal_penalty_kg",
                "gains_kept_penalty_kg",
                "switched_penalty_kg",
                "nominal_abs_alpha_at_staging_deg",
                "gains_kept_abs_alpha_at_staging_deg",
                "switched_abs_alpha_at_staging_deg",
                "nominal_perigee_miss_km",
                "gains_kept_perigee_miss_km",
                "switched_perigee_miss_km",
            ]
            .iter()
            .map(|c| cell(p.get(c)))
            .collect()
        })
        .collect();
    d.table(
        &[
            "eps / eps_b",
            "penalty kg",
            "kept: penalty kg",
            "switched: penalty kg",
            "|alpha(ts)| deg",
            "kept: |alpha(ts)| deg",
            "switched: |alpha(ts)| deg",
            "perigee miss km",
            "kept: perigee miss km",
            "switched: perigee miss km",
        ],
        rows,
    );
}

/// Table 7.4's rows for the paper's vehicle at its three points (Iyy x 0.1, 1, 10) where the
/// study has them: the nominal closed loop beside the printed values.
fn table_7_4(m: &Manifest, rows: &[(Analysis, Table)]) -> Option<Vec<Vec<String>>> {
    let als = crate::model::VehicleDef::als();
    if m.fields["vehicle_hash"].as_str() != Some(als.hash().as_str()) {
        return None;
    }
    let printed = &crate::paper::TABLES_7[6..9];
    let mut out = Vec::new();
    for (k, row) in [0.1, 1.0, 10.0].iter().zip(printed) {
        let Some((a, _)) = rows.iter().find(|(a, _)| a.sweep_iyy_scale == *k) else {
            continue;
        };
        let n = a.nominal.as_ref();
        let p = row.values;
        out.push(vec![
            row.case.to_string(),
            "ours".into(),
            format!("{:.3}", field(n, "m_f_kg")),
            format!("{:.6}", field(n, "perigee_km")),
            format!("{:.6}", field(n, "apogee_km")),
            format!("{:.3}", field(n, "t_f_s")),
        ]);
        out.push(vec![
            String::new(),
            "paper".into(),
            human(p.m_f_kg),
            human(p.perigee_km),
            human(p.apogee_km),
            human(p.t_f_s),
        ]);
    }
    (!out.is_empty()).then_some(out)
}

/// A study point's collapse check: its moment-arm runs against their Iyy-route twins, paired
/// by run: the runs paired (ok on both routes), the runs flown each way with the share ok, and
/// the mean difference (arm - Iyy) of m_f, alpha at staging and perigee with the half-width
/// of its 95% interval.
struct Collapse {
    flown: usize,
    ok_arm: usize,
    ok_iyy: usize,
    paired: usize,
    diffs: [(f64, f64); 3],
}

fn collapse_of(a: &Analysis, t: &Table) -> Option<Collapse> {
    let c = Table::read_parquet(
        &Path::new(&a.folder).join(crate::campaign::execution::collapse::COLLAPSE),
    )
    .ok()?;
    let status = |t: &Table| match t.get("status") {
        Some(Column::Str(s)) => s.clone(),
        _ => vec![],
    };
    let (ids, cs) = (c.f64("run_id")?, status(&c));
    let (tid, ts) = (t.f64("run_id")?, status(t));
    let row: BTreeMap<i64, usize> = tid
        .iter()
        .enumerate()
        .map(|(k, i)| (*i as i64, k))
        .collect();
    let cols = ["m_f_kg", "alpha_at_staging_deg", "perigee_km"];
    let (cv, tv): (Vec<Vec<f64>>, Vec<Vec<f64>>) = cols
        .iter()
        .map(|k| (c.f64(k).unwrap_or_default(), t.f64(k).unwrap_or_default()))
        .unzip();
    let mut d: [Vec<f64>; 3] = Default::default();
    let (mut ok_arm, mut ok_iyy, mut flown) = (0, 0, 0);
    for (j, id) in ids.iter().enumerate() {
        let Some(&k) = row.get(&(*id as i64)) else {
            continue;
        };
        flown += 1;
        let (arm, iyy) = (cs[j] == "ok", ts[k] == "ok");
        ok_arm += usize::from(arm);
        ok_iyy += usize::from(iyy);
        if arm && iyy {
            for q in 0..3 {
                d[q].push(cv[q][j] - tv[q][k]);
            }
        }
    }
    let paired = d[0].len();
    let diff = |v: &[f64]| {
        let n = v.len();
        if n < 2 {
            return (f64::NAN, f64::NAN);
        }
        let m = v.iter().sum::<f64>() / n as f64;
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        (
            m,
            crate::report::order_fit::t_975(n - 1) * sd / (n as f64).sqrt(),
        )
    };
    Some(Collapse {
        flown,
        ok_arm,
        ok_iyy,
        paired,
        diffs: [diff(&d[0]), diff(&d[1]), diff(&d[2])],
    })
}

/// The collapse check: each point's moment-arm route beside its Iyy route, paired by run.
fn collapse_section(d: &mut Document, points: &[Point]) {
    if points.iter().all(|p| !p.get("collapse_paired").is_finite()) {
        return;
    }
    d.h(2, "Collapse: epsilon through the moment arm");
    d.p(
        "Does the closed loop depend on epsilon alone? Each point's first runs flown again with \
        the same draws, epsilon reached through the thrust moment arm instead of the pitch \
        inertia (every stage's arm divided by (eps / eps_b)^2, the true Iyy kept; the \
        reference, its perturbed optima and the gains solved again for that vehicle). The \
        differences are arm route less Iyy route over the runs on orbit both ways, with 95% \
        intervals. The arm also sets the gimbal angle that trims the aerodynamic moment (it \
        scales as 1 / l), which epsilon alone does not.",
    );
    let pm = |p: &Point, c: &str| {
        let (m, h) = (p.get(&format!("{c}_mean")), p.get(&format!("{c}_ci95")));
        if m.is_finite() {
            format!("{} +- {}", cell(m), cell(h))
        } else {
            "-".into()
        }
    };
    let rows = points
        .iter()
        .map(|p| {
            vec![
                cell(p.get("eps")),
                cell(p.get("collapse_arm_scale")),
                cell(p.get("collapse_runs")),
                format!(
                    "{} / {}",
                    cell(p.get("collapse_ok_arm")),
                    cell(p.get("collapse_ok_iyy"))
                ),
                pm(p, "collapse_dm_f_kg"),
                pm(p, "collapse_dalpha_at_staging_deg"),
                pm(p, "collapse_dperigee_km"),
            ]
        })
        .collect();
    d.table(
        &[
            "eps / eps_b",
            "arm scale",
            "runs",
            "on orbit: arm / Iyy",
            "d m_f kg",
            "d alpha(ts) deg",
            "d perigee km",
        ],
        rows,
    );
    type Series = (Vec<(f64, f64)>, Vec<(f64, f64, f64)>);
    let bars = |c: &str| -> Series {
        points
            .iter()
            .filter(|p| p.get(&format!("{c}_mean")).is_finite())
            .map(|p| {
                let (e, m, h) = (
                    p.get("eps"),
                    p.get(&format!("{c}_mean")),
                    p.get(&format!("{c}_ci95")),
                );
                ((e, m), (e, m - h, m + h))
            })
            .unzip()
    };
    let (mf, mf_bars) = bars("collapse_dm_f_kg");
    let fig = Figure::new(
        "Collapse: m_f, moment-arm route less Iyy route",
        "eps / eps_b",
        "d m_f [kg]",
    )
    .line_markers("mean difference", mf)
    .error_bars("95% interval", mf_bars)
    .hline(0.0, "epsilon alone", true)
    .log_axes(true, false);
    d.figure(
        "study_collapse_m_f.svg",
        "m_f of the moment-arm route less the Iyy route's at equal epsilon, paired by run",
        fig.svg(),
    );
}
