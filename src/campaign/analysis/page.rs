//! The report page of one campaign folder: the Analysis set out for a guidance engineer,
//! verdict first, with its figures (report.md + SVG files, and report.html with the same
//! content inline).

use super::statistics::{ok_values, separation_quantities, Analysis, QuantityStats};
use crate::campaign::execution::histories::{GRID_S, HISTORY_COLUMNS};
use crate::output::Table;
use crate::report::document::Document;
use crate::report::figure::{hbars, Figure};
use crate::report::plot::{covariance_ellipse, histogram};
use crate::report::stats::percentile;
use rayon::prelude::*;

/// A number with `d` decimals, "-" for NaN.
fn f(x: f64, d: usize) -> String {
    if x.is_finite() {
        format!("{x:.d$}")
    } else if x.is_nan() {
        "-".into()
    } else if x > 0.0 {
        "+inf".into()
    } else {
        "-inf".into()
    }
}

/// 1st, 2nd, 3rd, 4th, ... 11th, 12th, 13th, 21st.
fn ordinal(n: u64) -> String {
    let suffix = match (n % 10, n % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

/// Decimals that show a quantity's spread (three significant digits of its sigma).
fn decimals(q: &QuantityStats) -> usize {
    let s = q.sigma.abs();
    // No spread beyond round-off (a time no dispersion moves): three decimals.
    if !(s > 1e-9 * q.mean.abs()) || !s.is_finite() {
        return 3;
    }
    ((2.0 - s.log10().floor()).max(0.0) as usize).min(10)
}

/// At most this many points drawn in a scatter (every k-th run beyond it, statistics and
/// ellipses from all): a 10 000-point SVG is megabytes a browser redraws slowly.
pub const SCATTER_POINTS: usize = 2000;

/// The points a scatter draws, and a caption note when they are a subset.
fn thinned(pts: Vec<(f64, f64)>) -> (Vec<(f64, f64)>, String) {
    let n = pts.len();
    if n <= SCATTER_POINTS {
        return (pts, String::new());
    }
    let k = n.div_ceil(SCATTER_POINTS);
    (
        pts.into_iter().step_by(k).collect(),
        format!(" (every {k}th of {n} runs drawn)"),
    )
}

fn pct(p: f64) -> String {
    let s = format!("{:.3}", 100.0 * p);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s}%")
}

/// One quantity's envelope: (t, p0.135, median, p99.865) on the grid.
pub type Envelope = Vec<(f64, f64, f64, f64)>;

/// The time-history envelopes of every recorded quantity, kept while at least half the
/// recorded runs are still flying.
pub fn envelopes(h: &Table) -> Vec<(&'static str, Envelope)> {
    let (Some(ids), Some(ts)) = (h.f64("run_id"), h.f64("t_s")) else {
        return vec![];
    };
    let runs = {
        let mut u = ids.clone();
        u.dedup();
        u.len()
    };
    // One quantity per task, in HISTORY_COLUMNS order.
    HISTORY_COLUMNS
        .par_iter()
        .filter_map(|&name| Some((name, envelope(&ts, &h.f64(name)?, runs))))
        .collect()
}

/// The envelope of one quantity `v` over the recorded histories at times `ts` (`runs` of
/// them): on the grid, while at least half are still flying.
fn envelope(ts: &[f64], v: &[f64], runs: usize) -> Envelope {
    let mut by_k: Vec<Vec<f64>> = Vec::new();
    for i in 0..ts.len() {
        let k = (ts[i] / GRID_S).round();
        if (ts[i] - k * GRID_S).abs() > 1e-9 || !v[i].is_finite() {
            continue;
        }
        let k = k as usize;
        if by_k.len() <= k {
            by_k.resize(k + 1, vec![]);
        }
        by_k[k].push(v[i]);
    }
    let mut env = Vec::new();
    for (k, mut xs) in by_k.into_iter().enumerate() {
        if 2 * xs.len() < runs {
            break;
        }
        xs.sort_unstable_by(|a, b| a.total_cmp(b));
        env.push((
            k as f64 * GRID_S,
            percentile(&xs, 0.135),
            percentile(&xs, 50.0),
            percentile(&xs, 99.865),
        ));
    }
    env
}

const ENVELOPE_LABELS: [(&str, &str); 7] = [
    ("h_km", "h [km]"),
    ("v_mps", "V [m/s]"),
    ("gamma_deg", "gamma [deg]"),
    ("alpha_deg", "alpha [deg]"),
    ("beta_deg", "beta [deg]"),
    ("qbar_pa", "qbar [Pa]"),
    ("qbar_alpha_pa_deg", "qbar |alpha| [Pa deg]"),
];

/// The report of one folder as a Document (figures inside): its sections in order, verdict
/// first.
pub fn page(a: &Analysis, t: &Table, histories: Option<&Table>, note: &str) -> Document {
    let mut d = Document::default();
    heading(&mut d, a, note);
    verdict(&mut d, a);
    let st = Stats { a };
    if a.ok == 0 {
        // Every statistic below is of the runs that reached orbit: there are none to show.
        d.h(2, "No run reached orbit");
        d.p(format!(
            "None of the {} runs reached orbit, so this report has no orbit, insertion, \
            propellant, loads or driver statistics; the statuses are in the verdict above, and \
            any run flies again with its history by `ascentmc rerun`.",
            a.runs
        ));
    } else {
        orbit(&mut d, a, t, &st);
        insertion(&mut d, a, t, &st);
        propellant(&mut d, a, t, &st);
        control_and_loads(&mut d, a, t, &st);
        drivers_section(&mut d, a, t);
    }
    envelopes_section(&mut d, a, histories);
    inputs_section(&mut d, a);
    d
}

/// The title, the folder's note and the provenance line.
fn heading(d: &mut Document, a: &Analysis, note: &str) {
    let p = |k: &str| a.provenance.get(k).cloned().unwrap_or_else(|| "?".into());
    d.h(1, format!("Campaign report: {}", a.title));
    if !note.is_empty() {
        d.p(note.trim());
    }
    let chosen = a
        .chosen_flight_path_deg
        .map(|g| {
            format!(
                "; hand-over flight-path angle {} deg, chosen by the optimum",
                crate::output::human((g * 1e3).round() / 1e3)
            )
        })
        .unwrap_or_default();
    d.p(format!(
        "Vehicle: {}; target orbit {:.3} x {:.3} km{chosen}.",
        p("vehicle"),
        a.target.perigee_alt / 1e3,
        a.target.apogee_alt / 1e3
    ));
    d.p(format!("Aerodynamics: {}.", p("aerodynamics")));
    d.p(format!(
        "Backend: {} on {} ({}); integrator: {}; gimbal limit {} deg; seed {}; sampling {}; \
            ascentmc {} (git {}).",
        p("backend"),
        p("adapter"),
        p("precision"),
        p("integrator"),
        p("gimbal_limit_deg"),
        p("seed"),
        p("sampling"),
        p("version"),
        p("revision")
    ));
}

/// The verdict on every requirement by order statistics, and the run counts.
fn verdict(d: &mut Document, a: &Analysis) {
    // Verdict.
    let (prob, conf) = (pct(a.probability), pct(a.confidence));
    d.h(2, "Verdict");
    d.p(format!(
        "Each requirement is checked for at least {prob} of cases with {conf} confidence by order \
            statistics (Hanson & Beard, NASA/TP-2010-216447): with {} runs it is demonstrated \
            when no more than the allowed number of runs fail, and the bound is the order \
            statistic that bounds the {prob} quantile with {conf} confidence (k-th largest). A \
            run that did not reach orbit fails every requirement.",
        a.runs
    ));
    let mut rows = Vec::new();
    for r in &a.requirements {
        let v = &r.verification;
        let allowed = v
            .allowed_failures
            .map(|x| x.to_string())
            .unwrap_or_else(|| "none: too few runs".into());
        let (bound, margin) = if r.unit.is_empty() || v.bounding_rank.is_none() {
            ("-".to_string(), "-".to_string())
        } else {
            (
                format!(
                    "{} {} ({} largest)",
                    f(v.bound, 4),
                    r.unit,
                    ordinal(v.bounding_rank.unwrap_or(0))
                ),
                format!("{} {}", f(v.margin, 4), r.unit),
            )
        };
        let needed = if v.met {
            "-".to_string()
        } else if v.allowed_failures.is_none() && v.failures == 0 {
            format!("{} without failure", v.runs_needed_without_failure)
        } else {
            match v.runs_needed_at_rate {
                Some(n) => format!(
                    "{n} at this failure rate ({} without failure)",
                    v.runs_needed_without_failure
                ),
                None => format!(
                    "never at this failure rate ({} without failure)",
                    v.runs_needed_without_failure
                ),
            }
        };
        rows.push(vec![
            r.name.clone(),
            r.statement.clone(),
            format!("**{}**", v.word()),
            v.failures.to_string(),
            allowed,
            bound,
            margin,
            needed,
        ]);
    }
    d.table(
        &[
            "requirement",
            "statement",
            "verdict",
            "failures",
            "allowed failures",
            "bound",
            "margin",
            "runs needed",
        ],
        rows,
    );
    d.p(format!(
        "Runs: {}; reached orbit: {}; success (orbit within the spec's tolerances): {} = {:.2}% \
            (95% Wilson interval {:.2}% to {:.2}%). Status counts: {}.",
        a.runs,
        a.ok,
        a.successes,
        100.0 * a.success_rate,
        100.0 * a.success_ci95.0,
        100.0 * a.success_ci95.1,
        a.status_counts
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
}

/// The headline statistics tables of a folder: one row per quantity.
struct Stats<'a> {
    a: &'a Analysis,
}

impl Stats<'_> {
    /// The table of the quantities `cols` (the confidence of its quantile intervals in its
    /// header).
    fn table(&self, d: &mut Document, cols: &[&str]) {
        let conf = pct(self.a.confidence);
        let header: Vec<String> = [
            "quantity (runs that reached orbit)",
            "target",
            "mean",
            "sigma",
            "p0.135 [90% CI]",
            "p99.865 [90% CI]",
            "worst run",
            "margin",
        ]
        .iter()
        .map(|h| h.replace("90%", &conf))
        .collect();
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        d.table(&header, self.rows(cols));
        self.rerun_commands(d, cols);
    }

    /// The command that flies each quantity's worst run again with its time history.
    fn rerun_commands(&self, d: &mut Document, cols: &[&str]) {
        let folder = if self.a.folder.is_empty() {
            "DIR"
        } else {
            &self.a.folder
        };
        let cmds: Vec<String> = cols
            .iter()
            .filter_map(|c| self.a.quantity(c))
            .filter(|q| q.worst_run >= 0)
            .map(|q| {
                let recorded = match self.a.worst_histories.get(&q.worst_run) {
                    Some(Ok(file)) => format!("history in `{file}`; "),
                    Some(Err(why)) => format!("not recorded: {why}; "),
                    None => String::new(),
                };
                format!(
                    "run {0} ({1}): {recorded}`ascentmc rerun {folder} {0} --history \
                    run-{0}.parquet`",
                    q.worst_run, q.label
                )
            })
            .collect();
        if !cmds.is_empty() {
            d.p(format!(
                "Worst runs, their time histories recorded with this report, and the command \
                that flies each again, checked bit for bit against its row: {}.",
                cmds.join("; ")
            ));
        }
    }

    /// The rows of the quantities `cols` that some run has (a one-stage vehicle has no
    /// staging: no alpha-at-staging row).
    fn rows(&self, cols: &[&str]) -> Vec<Vec<String>> {
        let a = self.a;
        cols.iter()
            .filter_map(|c| a.quantity(c))
            .filter(|q| q.count > 0)
            .map(|q| {
                let k = decimals(q);
                vec![
                    q.label.clone(),
                    q.target.map(|x| f(x, k)).unwrap_or("-".into()),
                    f(q.mean, k),
                    f(q.sigma, k),
                    format!(
                        "{} [{}, {}]",
                        f(q.p_low, k),
                        f(q.p_low_ci.0, k),
                        f(q.p_low_ci.1, k)
                    ),
                    format!(
                        "{} [{}, {}]",
                        f(q.p_high, k),
                        f(q.p_high_ci.0, k),
                        f(q.p_high_ci.1, k)
                    ),
                    if q.worst_run >= 0 {
                        format!("{} (run {})", f(q.worst, k), q.worst_run)
                    } else {
                        "-".into()
                    },
                    q.margin
                        .map(|m| {
                            format!(
                                "{} (tolerance +-{})",
                                f(m, k),
                                q.tolerance.unwrap_or(f64::NAN)
                            )
                        })
                        .unwrap_or("-".into()),
                ]
            })
            .collect()
    }
}

/// The orbit: perigee, apogee and eccentricity, the perigee miss and eccentricity figures.
fn orbit(d: &mut Document, a: &Analysis, t: &Table, st: &Stats) {
    d.h(2, "Orbit");
    d.p(
        "Every run ends on the target semi-major axis (the cutoff condition), so perigee and \
        apogee move together: the orbit miss is one-dimensional, in eccentricity, and perigee + \
        apogee is the same in every run. The miss comes from the insertion state (next section).",
    );
    st.table(d, &["perigee_km", "apogee_km", "e"]);
    if let Some(q) = a.quantity("perigee_km") {
        let tol = q.tolerance.unwrap_or(f64::NAN);
        let miss: Vec<f64> = ok_values(t, "perigee_km")
            .iter()
            .map(|x| (x - a.target.perigee_alt / 1e3) * 1e3)
            .collect();
        let mut fig = histogram("Perigee miss", "perigee - target [m]", &miss, 50)
            .vline(0.0, "target", false);
        if (q.max - q.min) * 1e3 > 0.2 * tol * 1e3 {
            fig = fig
                .vline(-tol * 1e3, "-tolerance", true)
                .vline(tol * 1e3, "+tolerance", true);
        }
        d.p(format!(
            "Perigee bias {:+.1} m, sigma {:.1} m; the tolerance is +-{tol} km{}.",
            (q.mean - a.target.perigee_alt / 1e3) * 1e3,
            q.sigma * 1e3,
            if (q.max - q.min) * 1e3 > 0.2 * tol * 1e3 {
                " (dashed lines)"
            } else {
                ", far outside this plot: every run is within a fraction of it"
            }
        ));
        d.figure(
            "perigee_miss.svg",
            "Perigee miss (runs that reached orbit), target at 0",
            fig.svg(),
        );
    }
    let e = ok_values(t, "e");
    let mut fe = histogram("Eccentricity at cutoff", "e [-]", &e, 50);
    let target_e = a.target.e;
    fe = fe.vline(target_e, "target", false);
    d.figure(
        "eccentricity.svg",
        "Eccentricity at cutoff with the target orbit's",
        fe.svg(),
    );
}

/// The insertion state at cutoff and its (V, gamma) ellipses.
fn insertion(d: &mut Document, a: &Analysis, t: &Table, st: &Stats) {
    // Insertion state.
    d.h(2, "Insertion state at cutoff");
    d.p(
        "Altitude, speed and flight-path angle when the target semi-major axis is reached; (V, \
        gamma) sets the eccentricity, so its ellipse is the one that matters.",
    );
    st.table(d, &["h_f_km", "v_f_mps", "gamma_f_deg", "t_f_s"]);
    let (v, g) = (ok_values(t, "v_f_mps"), ok_values(t, "gamma_f_deg"));
    let pts: Vec<(f64, f64)> = v.iter().copied().zip(g.iter().copied()).collect();
    let (shown, thin_note) = thinned(pts.clone());
    let mut fig = Figure::new("Insertion (V, gamma) at cutoff", "V [m/s]", "gamma [deg]")
        .points("runs", shown, 1.8);
    for k in [1.0, 2.0, 3.0] {
        fig = fig.line(&format!("{k:.0} sigma"), covariance_ellipse(&pts, k));
    }
    if let (Some(nv), Some(ng)) = (a.nominal_value("v_f_mps"), a.nominal_value("gamma_f_deg")) {
        fig = fig.vline(nv, "nominal", true).hline(ng, "nominal", true);
    }
    fig.height = 560.0;
    d.figure(
        "insertion_v_gamma.svg",
        &format!(
            "Insertion speed and flight-path angle with 1/2/3-sigma ellipses (of all runs); \
             dashed: the nominal closed loop{thin_note}"
        ),
        fig.svg(),
    );
}

/// Propellant at cutoff against the nominal closed loop and the point-mass optimum.
fn propellant(d: &mut Document, a: &Analysis, t: &Table, st: &Stats) {
    // Propellant.
    d.h(2, "Propellant");
    st.table(d, &["m_f_kg"]);
    let mf = ok_values(t, "m_f_kg");
    let mut fm = histogram("Mass at cutoff", "m_f [kg]", &mf, 50);
    let mut lines = Vec::new();
    if let Some(q) = a.quantity("m_f_kg") {
        if let Some(n) = a.nominal_value("m_f_kg") {
            fm = fm.vline(n, "nominal closed loop", true);
            lines.push(format!(
                "Deficit against the nominal closed loop ({:.1} kg): mean {:.1} kg, at the p0.135 \
                    quantile {:.1} kg, worst run {:.1} kg.",
                n,
                n - q.mean,
                n - q.p_low,
                n - q.worst
            ));
        }
        if let Some(pm) = a.m_f_point_mass_kg {
            fm = fm.vline(pm, "point-mass optimum", false);
            lines.push(format!(
                "Against the point-mass optimum ({pm:.1} kg): mean {:.1} kg, at the p0.135 \
                    quantile {:.1} kg (the 7-state loop flies the vehicle's pitch dynamics the \
                    optimum ignores).",
                pm - q.mean,
                pm - q.p_low
            ));
        }
    }
    if !lines.is_empty() {
        d.list(lines);
    }
    d.figure(
        "m_f.svg",
        "Mass at cutoff against the nominal closed loop and the point-mass optimum",
        fm.svg(),
    );
}

/// Control and loads: the gimbal, pitch rate, angle of attack, qbar |alpha| and the axial
/// acceleration.
fn control_and_loads(d: &mut Document, a: &Analysis, t: &Table, st: &Stats) {
    // Control and loads.
    d.h(2, "Control and loads");
    // NaN where a run has no staging.
    let al: Vec<f64> = ok_values(t, "alpha_at_staging_deg")
        .into_iter()
        .filter(|x| x.is_finite())
        .collect();
    d.p(format!(
        "{:.1}% of runs command the gimbal to its limit at some point (time at the limit below). \
         Loads are read as a loads engineer reads them first: qbar |alpha| (the normal-force \
         indicator, alpha against the air-relative velocity), where and when it peaks, alpha \
         at max qbar (where design winds are checked), and the largest axial acceleration (the \
         thrust less the axial drag per unit mass, in g: the vehicle's axial load){}.",
        100.0 * a.saturated_share,
        if al.is_empty() {
            "; the vehicle has one stage, so there is no staging"
        } else {
            "; the angle of attack at staging is the paper's alpha = 0 constraint"
        }
    ));
    st.table(
        d,
        &[
            "max_abs_beta_deg",
            "gimbal_saturated_s",
            "max_abs_q_degps",
            "max_abs_alpha_deg",
            "max_qbar_pa",
            "alpha_at_max_qbar_deg",
            "max_qbar_alpha_pa_deg",
            "max_qbar_alpha_h_km",
            "max_qbar_alpha_t_s",
            "max_axial_accel_g",
            "max_axial_accel_t_s",
        ],
    );
    if !al.is_empty() {
        separations(d, st);
    }
    let qa = ok_values(t, "max_qbar_alpha_pa_deg");
    let mut fq = histogram(
        "Largest qbar |alpha| of each run",
        "max qbar |alpha| [Pa deg]",
        &qa,
        50,
    );
    if let Some(n) = a.nominal_value("max_qbar_alpha_pa_deg") {
        fq = fq.vline(n, "nominal", true);
    }
    if let Some(r) = a.requirements.iter().find(|r| r.name == "aerodynamic load") {
        let lim: f64 = r
            .statement
            .split("<= ")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or(f64::NAN);
        fq = fq.vline(lim, "limit", false);
    }
    d.figure(
        "max_qbar_alpha.svg",
        "Aerodynamic load indicator qbar |alpha|, largest per run",
        fq.svg(),
    );
    if !al.is_empty() {
        let fa = histogram("Angle of attack at staging", "alpha(t_s) [deg]", &al, 50).vline(
            0.0,
            "constraint alpha = 0",
            false,
        );
        d.figure(
            "alpha_at_staging.svg",
            "Angle of attack at staging",
            fa.svg(),
        );
    }
}

/// The state at each separation the vehicle has (sim::separation): a row for each quantity
/// some run has, separation by separation.
fn separations(d: &mut Document, st: &Stats) {
    d.h(3, "At each separation");
    d.p(
        "The time, altitude, speed, dynamic pressure, angle of attack (the paper's alpha = 0 \
        constraint holds at the first separation) and pitch rate as each separation begins, \
        before the spent stage leaves.",
    );
    let cols: Vec<&str> = separation_quantities().iter().map(|q| q.column).collect();
    st.table(d, &cols);
}

/// The drivers of each headline output, with their bars and the two strongest scatters.
fn drivers_section(d: &mut Document, a: &Analysis, t: &Table) {
    // Drivers.
    d.h(2, "Drivers");
    d.p(
        "For each output, every dispersed input with its Spearman rank correlation and its \
        standardized regression coefficient (SRC) in a linear fit on all inputs at once; SRC^2 is \
        the share of the output's variance the input explains when inputs are independent, and \
        the shares add up to the fit's R^2.",
    );
    for dr in &a.drivers {
        let label = a
            .quantity(&dr.output)
            .map(|q| q.label.clone())
            .unwrap_or(dr.output.clone());
        d.h(3, format!("{label}: R^2 = {}", f(dr.r_squared, 3)));
        d.table(
            &["input", "Spearman rho", "SRC", "variance share"],
            dr.drivers
                .iter()
                .map(|x| {
                    vec![
                        x.input.clone(),
                        format!("{:+.3}", x.spearman),
                        format!("{:+.3}", x.src),
                        format!("{:.1}%", 100.0 * x.variance_share),
                    ]
                })
                .collect(),
        );
        let labels: Vec<String> = dr.drivers.iter().map(|x| x.input.clone()).collect();
        let rho: Vec<f64> = dr.drivers.iter().map(|x| x.spearman).collect();
        let src: Vec<f64> = dr.drivers.iter().map(|x| x.src).collect();
        d.figure(
            &format!("drivers_{}.svg", dr.output),
            &format!("What drives {label}"),
            hbars(
                &format!("Drivers of {label}"),
                "correlation / coefficient [-]",
                &labels,
                &[("Spearman rho", rho), ("SRC", src)],
            ),
        );
        let y = ok_values(t, &dr.output);
        for x in dr.drivers.iter().take(2) {
            let xs = ok_values(t, &x.input);
            let unit = crate::campaign::definition::inputs::INPUTS
                .iter()
                .find(|i| i.column == x.input)
                .map(|i| i.column_unit)
                .unwrap_or("-");
            let (shown, thin_note) = thinned(xs.into_iter().zip(y.iter().copied()).collect());
            let fig = Figure::new(
                &format!("{label} against {}", x.input),
                &format!("{} [{unit}]", x.input),
                &label,
            )
            .points("", shown, 1.8);
            d.figure(
                &format!("scatter_{}_{}.svg", dr.output, x.input),
                &format!(
                    "{label} against its driver {} (rho {:+.2}){thin_note}",
                    x.input, x.spearman
                ),
                fig.svg(),
            );
        }
    }
}

/// The dispersed time-history envelopes of the recorded runs.
fn envelopes_section(d: &mut Document, a: &Analysis, histories: Option<&Table>) {
    // Envelopes.
    d.h(2, "Dispersed time histories");
    match histories {
        Some(h) => {
            let n = {
                let mut u = h.f64("run_id").unwrap_or_default();
                u.dedup();
                u.len()
            };
            d.p(format!(
                "Median and 0.135% / 99.865% band over time of the first {n} runs, flown \
                again on the CPU with histories (spec `[report] histories`); with {n} runs the \
                band's edges are close to the sample's extremes. The band stops when fewer than \
                half the runs are still flying."
            ));
            let t_stage = a.nominal_value("t_stage_s");
            for (name, env) in envelopes(h) {
                let label = ENVELOPE_LABELS
                    .iter()
                    .find(|l| l.0 == name)
                    .map(|l| l.1)
                    .unwrap_or(name);
                let ts: Vec<f64> = env.iter().map(|e| e.0).collect();
                let mut fig = Figure::new(&format!("Envelope: {label}"), "t [s]", label)
                    .band(
                        "0.135% - 99.865%",
                        ts.clone(),
                        env.iter().map(|e| e.1).collect(),
                        env.iter().map(|e| e.3).collect(),
                    )
                    .line("median", env.iter().map(|e| (e.0, e.2)).collect());
                if let Some(ts) = t_stage {
                    fig = fig.vline(ts, "staging (nominal)", true);
                }
                d.figure(
                    &format!("envelope_{name}.svg"),
                    &format!("Dispersed envelope of {label}"),
                    fig.svg(),
                );
            }
        }
        None => d.p("No histories were recorded (spec `[report] histories = 0`)."),
    }
}

/// The inputs as realized: each dispersion and the values flown.
fn inputs_section(d: &mut Document, a: &Analysis) {
    // Inputs.
    d.h(2, "Inputs");
    d.p(
        "The spec states each dispersion as a deviation from nominal; the runs table records what \
        was flown (initial state absolute, scales as factors, 1 = nominal).",
    );
    d.table(
        &[
            "spec key (deviation)",
            "distribution",
            "column (as flown)",
            "meaning",
            "mean",
            "sigma",
            "min",
            "max",
        ],
        a.inputs
            .iter()
            .map(|i| {
                let unit = if i.unit == "factor" {
                    String::new()
                } else {
                    format!(" {}", i.unit)
                };
                let k = if i.sigma > 0.0 {
                    ((3.0 - i.sigma.log10().floor()).max(0.0) as usize).min(10)
                } else {
                    3
                };
                vec![
                    i.spec_key.clone(),
                    i.distribution.clone(),
                    format!("{} [{}]", i.column, i.unit),
                    i.meaning.clone(),
                    format!("{}{unit}", f(i.mean, k)),
                    format!("{}{unit}", f(i.sigma, k)),
                    format!("{}{unit}", f(i.min, k)),
                    format!("{}{unit}", f(i.max, k)),
                ]
            })
            .collect(),
    );
}
