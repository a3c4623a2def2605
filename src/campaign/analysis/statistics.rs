//! The numbers of one campaign's report, from its runs table alone (plus the nominal closed
//! loop the campaign recorded): the verdict on each requirement by order statistics, the
//! statistics of every headline output with quantile intervals and margins, the insertion
//! state, propellant, control and loads, the drivers of each output, and the inputs as
//! realized. The page (report_page.rs), summary.json and `compare` all read this one struct.

use crate::campaign::definition::inputs::INPUTS;
use crate::campaign::definition::spec::{Dist, Spec};
use crate::output::{Column, Table};
use crate::report::drivers::{drivers, Drivers, Input};
use crate::report::order_stats::{quantile_interval, verify_upper, Verification};
use crate::report::stats::{percentile, wilson};
use crate::sim::separation;
use rayon::prelude::*;
use serde_json::{json, Value};
use std::collections::BTreeMap;

/// A headline output: column, label with unit, target and tolerance where it has them.
#[derive(Clone, Copy, Debug)]
pub struct Quantity {
    pub column: &'static str,
    pub label: &'static str,
    /// What the requirement is on: distance from the target, the low side (m_f), or the value.
    pub worst: Worst,
}

/// Which end of a quantity is the bad one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Worst {
    FarFrom(f64),
    /// Far from the vehicle's target perigee or apogee (its file's `[target]`).
    FarFromPerigee,
    FarFromApogee,
    Low,
    High,
}

/// The quantities tabulated, in report order: orbit, propellant, insertion, control, loads.
pub(crate) const QUANTITIES: [Quantity; 20] = [
    Quantity {
        column: "perigee_km",
        label: "perigee [km]",
        worst: Worst::FarFromPerigee,
    },
    Quantity {
        column: "apogee_km",
        label: "apogee [km]",
        worst: Worst::FarFromApogee,
    },
    Quantity {
        column: "e",
        label: "eccentricity [-]",
        worst: Worst::FarFrom(f64::NAN),
    },
    Quantity {
        column: "m_f_kg",
        label: "m_f [kg]",
        worst: Worst::Low,
    },
    Quantity {
        column: "t_f_s",
        label: "t_f [s]",
        worst: Worst::High,
    },
    Quantity {
        column: "h_f_km",
        label: "h at cutoff [km]",
        worst: Worst::FarFrom(f64::NAN),
    },
    Quantity {
        column: "v_f_mps",
        label: "V at cutoff [m/s]",
        worst: Worst::FarFrom(f64::NAN),
    },
    Quantity {
        column: "gamma_f_deg",
        label: "gamma at cutoff [deg]",
        worst: Worst::FarFrom(f64::NAN),
    },
    Quantity {
        column: "max_abs_beta_deg",
        label: "max |beta| [deg]",
        worst: Worst::High,
    },
    Quantity {
        column: "gimbal_saturated_s",
        label: "time at the gimbal limit [s]",
        worst: Worst::High,
    },
    Quantity {
        column: "max_abs_q_degps",
        label: "max |q| [deg/s]",
        worst: Worst::High,
    },
    Quantity {
        column: "alpha_at_staging_deg",
        label: "alpha at staging [deg]",
        worst: Worst::FarFrom(0.0),
    },
    Quantity {
        column: "max_abs_alpha_deg",
        label: "max |alpha| [deg]",
        worst: Worst::High,
    },
    Quantity {
        column: "max_qbar_pa",
        label: "max qbar [Pa]",
        worst: Worst::High,
    },
    Quantity {
        column: "max_qbar_alpha_pa_deg",
        label: "max qbar |alpha| [Pa deg]",
        worst: Worst::High,
    },
    Quantity {
        column: "max_qbar_alpha_h_km",
        label: "altitude of max qbar |alpha| [km]",
        worst: Worst::FarFrom(f64::NAN),
    },
    Quantity {
        column: "max_qbar_alpha_t_s",
        label: "time of max qbar |alpha| [s]",
        worst: Worst::FarFrom(f64::NAN),
    },
    Quantity {
        column: "alpha_at_max_qbar_deg",
        label: "alpha at max qbar [deg]",
        worst: Worst::FarFrom(0.0),
    },
    Quantity {
        column: "max_axial_accel_g",
        label: "max axial acceleration [g]",
        worst: Worst::High,
    },
    Quantity {
        column: "max_axial_accel_t_s",
        label: "time of max axial acceleration [s]",
        worst: Worst::FarFrom(f64::NAN),
    },
];

/// The outputs whose drivers are reported.
pub(crate) const DRIVEN: [&str; 5] = [
    "perigee_km",
    "apogee_km",
    "e",
    "m_f_kg",
    "max_qbar_alpha_pa_deg",
];

/// Statistics of one quantity over the runs that reached orbit.
#[derive(Clone, Debug, serde::Serialize)]
pub struct QuantityStats {
    pub column: String,
    pub label: String,
    pub count: usize,
    pub mean: f64,
    pub sigma: f64,
    pub min: f64,
    pub max: f64,
    /// 0.135% and 99.865% quantiles and their two-sided intervals at the report's confidence.
    pub p_low: f64,
    pub p_low_ci: (f64, f64),
    pub p_high: f64,
    pub p_high_ci: (f64, f64),
    pub median: f64,
    /// The worst run's value and id (farthest from the target, lowest m_f, or highest).
    pub worst: f64,
    pub worst_run: i64,
    /// Target and tolerance where the spec states one; the margin: tolerance - worst miss
    /// (or worst - limit for a floor).
    pub target: Option<f64>,
    pub tolerance: Option<f64>,
    pub margin: Option<f64>,
}

/// One requirement's verdict.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Requirement {
    pub name: String,
    /// The requirement in words, e.g. "|perigee - 148.164 km| <= 2 km".
    pub statement: String,
    /// Unit of the bound and margin.
    pub unit: String,
    pub verification: Verification,
}

/// A dispersed input as specified and as realized.
#[derive(Clone, Debug, serde::Serialize)]
pub struct InputStats {
    pub spec_key: String,
    pub distribution: String,
    pub column: String,
    pub unit: String,
    pub meaning: String,
    pub mean: f64,
    pub sigma: f64,
    pub min: f64,
    pub max: f64,
}

/// Everything one campaign folder's report says.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Analysis {
    pub title: String,
    /// The folder the runs were read from (empty where they were not read from one): the
    /// report's `ascentmc rerun` commands name it.
    pub folder: String,
    pub provenance: BTreeMap<String, String>,
    pub runs: usize,
    pub ok: usize,
    pub successes: usize,
    pub success_rate: f64,
    pub success_ci95: (f64, f64),
    pub status_counts: Vec<(String, usize)>,
    pub probability: f64,
    pub confidence: f64,
    pub requirements: Vec<Requirement>,
    pub quantities: Vec<QuantityStats>,
    /// Share of all runs whose command reached the gimbal limit.
    pub saturated_share: f64,
    /// The nominal closed loop (campaign.json) and the point-mass optimum's m_f.
    pub nominal: Option<Value>,
    pub m_f_point_mass_kg: Option<f64>,
    pub drivers: Vec<Drivers>,
    pub inputs: Vec<InputStats>,
    pub sweep_iyy_scale: f64,
    /// The vehicle flown (its file's name) and its target orbit.
    pub vehicle: String,
    pub target: crate::model::OrbitElements,
    /// The hand-over flight-path angle \[deg\] where the optimum chose it
    /// (`flight_path_deg = "optimal"`).
    pub chosen_flight_path_deg: Option<f64>,
    /// The time histories of the worst runs, recorded with the report: run id -> the file,
    /// relative to the folder (or why it could not be flown again).
    pub worst_histories: BTreeMap<i64, Result<String, String>>,
}

/// A distribution in words (of the deviation, in the spec's unit).
pub(crate) fn describe_dist(d: &Dist, unit: &str) -> String {
    let u = if unit == "-" {
        String::new()
    } else {
        format!(" {unit}")
    };
    match *d {
        Dist::Normal { sigma } => format!("normal, sigma {sigma}{u}"),
        Dist::TruncatedNormal { sigma, lo, hi } => {
            format!("truncated normal, sigma {sigma}{u}, in [{lo}, {hi}]")
        }
        Dist::Uniform { lo, hi } => format!("uniform in [{lo}, {hi}]{u}"),
        Dist::Fixed { value } => format!("fixed at {value}{u}"),
    }
}

/// A column's values over the runs that reached orbit (status ok), in run order; empty when the
/// table lacks the column.
pub(crate) fn ok_values(t: &Table, c: &str) -> Vec<f64> {
    let status = match t.get("status") {
        Some(Column::Str(s)) => s.as_slice(),
        _ => &[],
    };
    t.get(c)
        .and_then(|x| x.as_f64())
        .unwrap_or_default()
        .into_iter()
        .zip(status)
        .filter(|(_, s)| *s == "ok")
        .map(|(x, _)| x)
        .collect()
}

/// The analysis of a campaign folder's runs `t`: the spec the parts carry and the nominal
/// closed loop of the folder's campaign.json (`report`, `compare`).
pub(crate) fn analyze_folder(
    dir: &std::path::Path,
    t: &Table,
    title: &str,
) -> Result<Analysis, String> {
    let spec = crate::campaign::execution::parts::parts_spec(t)?;
    let meta: Option<Value> = std::fs::read_to_string(dir.join("campaign.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok());
    let mut a = analyze(t, &spec, meta.as_ref(), title)?;
    a.folder = dir.display().to_string();
    Ok(a)
}

/// The quantities of each separation (sim::separation's registry), separation by
/// separation: its time, altitude, speed and pitch rate two-sided about their mean, qbar
/// high, alpha far from 0 (the paper's alpha = 0 constraint at the first).
pub(crate) fn separation_quantities() -> &'static [Quantity] {
    static Q: std::sync::OnceLock<Vec<Quantity>> = std::sync::OnceLock::new();
    Q.get_or_init(|| {
        separation::columns()
            .map(|(k, o)| Quantity {
                column: o.columns[k],
                label: o.labels[k],
                worst: match o.field {
                    "t" | "h" | "v" | "q" => Worst::FarFrom(f64::NAN),
                    "qbar" => Worst::High,
                    "alpha" => Worst::FarFrom(0.0),
                    other => panic!("no worst side for the separation output {other}"),
                },
            })
            .collect()
    })
}

fn column(t: &Table, name: &str) -> Result<Vec<f64>, String> {
    t.get(name).and_then(|c| c.as_f64()).ok_or_else(|| {
        format!("no column {name} (a part of an older version? run the campaign again)")
    })
}

fn mean_sigma(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / n;
    let s = if v.len() > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (m, s)
}

/// Statistics of `values` (one per run, NaN where the run has none), for the runs in `rows`.
fn quantity_stats(
    q: &Quantity,
    values: &[f64],
    ids: &[f64],
    rows: &[usize],
    conf: f64,
    tol: Option<f64>,
    target_km: (f64, f64),
) -> QuantityStats {
    let picked: Vec<(f64, i64)> = rows
        .iter()
        .map(|&i| (values[i], ids[i] as i64))
        .filter(|(v, _)| v.is_finite())
        .collect();
    let mut v: Vec<f64> = picked.iter().map(|p| p.0).collect();
    v.sort_unstable_by(|a, b| a.total_cmp(b));
    let (mean, sigma) = mean_sigma(&v);
    let (lo_p, hi_p) = (0.00135, 0.99865);
    let worst_is = match q.worst {
        Worst::FarFromPerigee => Worst::FarFrom(target_km.0),
        Worst::FarFromApogee => Worst::FarFrom(target_km.1),
        w => w,
    };
    let target = match worst_is {
        Worst::FarFrom(t) if t.is_finite() => Some(t),
        _ => None,
    };
    let badness = |x: f64| match worst_is {
        Worst::FarFrom(t) if t.is_finite() => (x - t).abs(),
        Worst::FarFrom(_) | Worst::FarFromPerigee | Worst::FarFromApogee => (x - mean).abs(),
        Worst::Low => -x,
        Worst::High => x,
    };
    let worst = picked
        .iter()
        .max_by(|a, b| badness(a.0).total_cmp(&badness(b.0)))
        .copied()
        .unwrap_or((f64::NAN, -1));
    let margin = match (target, tol) {
        (Some(t), Some(tol)) => Some(tol - (worst.0 - t).abs()),
        _ => None,
    };
    QuantityStats {
        column: q.column.into(),
        label: q.label.into(),
        count: v.len(),
        mean,
        sigma,
        min: v.first().copied().unwrap_or(f64::NAN),
        max: v.last().copied().unwrap_or(f64::NAN),
        p_low: percentile(&v, 100.0 * lo_p),
        p_low_ci: quantile_interval(&v, lo_p, conf),
        p_high: percentile(&v, 100.0 * hi_p),
        p_high_ci: quantile_interval(&v, hi_p, conf),
        median: percentile(&v, 50.0),
        worst: worst.0,
        worst_run: worst.1,
        target,
        tolerance: tol,
        margin,
    }
}

/// The analysis of one folder's runs. `spec` is the campaign's spec (its requirements and
/// dispersions), `meta` the campaign.json beside the runs (nominal closed loop), `title` the
/// report's title.
pub(crate) fn analyze(
    t: &Table,
    spec: &Spec,
    meta: Option<&Value>,
    title: &str,
) -> Result<Analysis, String> {
    let status = match t.get("status") {
        Some(Column::Str(s)) => s.clone(),
        _ => return Err("no status column".into()),
    };
    let success =
        match t.get("success") {
            Some(Column::Bool(b)) => b.clone(),
            _ => return Err(
                "no boolean success column (a part of an older version? run the campaign again)"
                    .into(),
            ),
        };
    let n = status.len();
    let ids = column(t, "run_id")?;
    let ok: Vec<usize> = (0..n).filter(|&i| status[i] == "ok").collect();
    let successes = success.iter().filter(|s| **s).count();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for s in &status {
        *counts.entry(s.clone()).or_default() += 1;
    }
    let r = &spec.report;
    let (prob, conf) = (r.probability, r.confidence);
    let tol = |c: &str| tolerance(spec, c);
    let mut cols: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for q in QUANTITIES {
        cols.insert(q.column, column(t, q.column)?);
    }
    // A part written before the separation columns has none: no separation rows.
    for q in separation_quantities() {
        let c = column(t, q.column).unwrap_or_else(|_| vec![f64::NAN; n]);
        cols.insert(q.column, c);
    }
    let tg = &spec.vehicle.target;
    let target_km = (tg.perigee_alt / 1e3, tg.apogee_alt / 1e3);
    // One quantity per task (their sorts are most of a report's time), in QUANTITIES order,
    // then the separations'.
    let all: Vec<&Quantity> = QUANTITIES.iter().chain(separation_quantities()).collect();
    let quantities: Vec<QuantityStats> = all
        .par_iter()
        .map(|q| {
            quantity_stats(
                q,
                &cols[q.column],
                &ids,
                &ok,
                conf,
                tol(q.column),
                target_km,
            )
        })
        .collect();
    let requirements = requirements(spec, &status, &cols);
    let sat = column(t, "gimbal_saturated_s")?;
    let saturated_share = sat.iter().filter(|s| **s > 0.0).count() as f64 / n.max(1) as f64;
    let driver_list = input_drivers(t, spec, &ok, &cols);
    let inputs = input_stats(t, spec)?;
    let provenance = provenance(t, spec);
    let sweep = t
        .f64("sweep_iyy_scale")
        .and_then(|v| v.first().copied())
        .unwrap_or(1.0);
    Ok(Analysis {
        folder: String::new(),
        title: title.into(),
        provenance,
        runs: n,
        ok: ok.len(),
        successes,
        success_rate: successes as f64 / n.max(1) as f64,
        success_ci95: wilson(successes, n),
        status_counts: counts.into_iter().collect(),
        probability: prob,
        confidence: conf,
        requirements,
        quantities,
        saturated_share,
        nominal: meta.and_then(|m| m.get("nominal_closed_loop").cloned()),
        m_f_point_mass_kg: meta.and_then(|m| m.get("m_f_point_mass_kg")?.as_f64()),
        drivers: driver_list,
        inputs,
        sweep_iyy_scale: sweep,
        vehicle: spec.vehicle.name.clone(),
        target: spec.vehicle.target_orbit(),
        chosen_flight_path_deg: (spec.vehicle.initial.flight_path
            == crate::model::definition::FlightPath::Chosen)
            .then_some(spec.vehicle.initial.flight_path_deg),
        worst_histories: BTreeMap::new(),
    })
}

/// The spec's tolerance on a column (perigee and apogee) \[km\].
fn tolerance(spec: &Spec, column: &str) -> Option<f64> {
    match column {
        "perigee_km" => Some(spec.success.perigee_tol_km),
        "apogee_km" => Some(spec.success.apogee_tol_km),
        _ => None,
    }
}

/// Every requirement's verdict over all runs (a run that did not reach orbit fails each):
/// reached orbit, the perigee and apogee tolerances, and the spec's optional propellant and
/// load requirements.
fn requirements(
    spec: &Spec,
    status: &[String],
    cols: &BTreeMap<&str, Vec<f64>>,
) -> Vec<Requirement> {
    let n = status.len();
    let r = &spec.report;
    let (prob, conf) = (r.probability, r.confidence);
    let tol = |c: &str| tolerance(spec, c);
    let reached = |i: usize| status[i] == "ok";
    let over_all = |c: &str, f: &dyn Fn(f64) -> f64| -> Vec<f64> {
        (0..n)
            .map(|i| if reached(i) { f(cols[c][i]) } else { f64::NAN })
            .collect()
    };
    let mut requirements = vec![Requirement {
        name: "reached orbit".into(),
        statement: "status ok (no crash, saturation, time limit or unresolved step)".into(),
        unit: String::new(),
        verification: verify_upper(
            &(0..n)
                .map(|i| if reached(i) { 0.0 } else { 1.0 })
                .collect::<Vec<_>>(),
            0.5,
            prob,
            conf,
        ),
    }];
    let tg = &spec.vehicle.target;
    for (c, name, target) in [
        ("perigee_km", "perigee", tg.perigee_alt / 1e3),
        ("apogee_km", "apogee", tg.apogee_alt / 1e3),
    ] {
        let tol = tol(c).unwrap_or(f64::NAN);
        requirements.push(Requirement {
            name: format!("{name} miss"),
            statement: format!("|{name} - {target:.3} km| <= {tol} km"),
            unit: "km".into(),
            verification: verify_upper(&over_all(c, &|x| (x - target).abs()), tol, prob, conf),
        });
    }
    if let Some(min) = r.m_f_min_kg {
        // m_f >= min as -m_f <= -min; bound and margin turned back to m_f's sign below.
        let mut v = verify_upper(&over_all("m_f_kg", &|x| -x), -min, prob, conf);
        v.bound = -v.bound;
        requirements.push(Requirement {
            name: "propellant reserve".into(),
            statement: format!("m_f >= {min} kg"),
            unit: "kg".into(),
            verification: v,
        });
    }
    if let Some(lim) = r.max_qbar_alpha_pa_deg {
        requirements.push(Requirement {
            name: "aerodynamic load".into(),
            statement: format!("max qbar |alpha| <= {lim} Pa deg"),
            unit: "Pa deg".into(),
            verification: verify_upper(&over_all("max_qbar_alpha_pa_deg", &|x| x), lim, prob, conf),
        });
    }
    requirements
}

/// The drivers of each headline output over the runs that reached orbit: the inputs the spec
/// disperses, against each output (an undispersed input may still vary as flown, q0 follows
/// V0 and gamma0, and would share their influence).
fn input_drivers(
    t: &Table,
    spec: &Spec,
    ok: &[usize],
    cols: &BTreeMap<&str, Vec<f64>>,
) -> Vec<Drivers> {
    // Each input ranked once, on its own task, for every output.
    let inputs_cols: Vec<Input> = INPUTS
        .par_iter()
        .filter(|input| spec.dispersions.contains_key(input.key))
        .filter_map(|input| {
            let v = column(t, input.column).ok()?;
            Some(Input::new(input.column, ok.iter().map(|&i| v[i]).collect()))
        })
        .collect();
    // One output per task, in DRIVEN order.
    DRIVEN
        .par_iter()
        .map(|out| {
            let y: Vec<f64> = ok.iter().map(|&i| cols[out][i]).collect();
            drivers(out, &y, &inputs_cols)
        })
        .collect()
}

/// Each dispersed input as realized: its distribution and the statistics of the values flown.
fn input_stats(t: &Table, spec: &Spec) -> Result<Vec<InputStats>, String> {
    let mut inputs = Vec::new();
    for input in &INPUTS {
        let Some(d) = spec.dispersions.get(input.key) else {
            continue;
        };
        let v = column(t, input.column)?;
        let (mean, sigma) = mean_sigma(&v);
        inputs.push(InputStats {
            spec_key: input.key.to_string(),
            distribution: describe_dist(d, input.unit),
            column: input.column.into(),
            unit: input.column_unit.into(),
            meaning: input.column_meaning.into(),
            mean,
            sigma,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        });
    }
    Ok(inputs)
}

/// Where the folder's numbers came from, from its parts' metadata.
fn provenance(t: &Table, spec: &Spec) -> BTreeMap<String, String> {
    let m = |k: &str| t.meta_value(k).unwrap_or("?").to_string();
    let mut provenance = BTreeMap::new();
    provenance.insert("campaign".into(), spec.name.clone());
    provenance.insert(
        "vehicle".into(),
        format!(
            "{} ({}, hash {})",
            spec.vehicle.name,
            t.meta_value("vehicle_file").unwrap_or("vehicles/als.toml"),
            spec.vehicle.hash()
        ),
    );
    provenance.insert("aerodynamics".into(), spec.vehicle.aero_description());
    for (k, key) in [
        ("seed", "seed"),
        ("sampling", "sampling"),
        ("version", "ascentmc_version"),
        ("revision", "git_revision"),
        ("backend", "backend"),
        ("adapter", "adapter"),
        ("precision", "backend_mode"),
        ("integrator", "integrator"),
        ("gimbal_limit_deg", "gimbal_limit_deg"),
    ] {
        provenance.insert(k.into(), m(key));
    }
    provenance
}

impl Analysis {
    pub(crate) fn quantity(&self, column: &str) -> Option<&QuantityStats> {
        self.quantities.iter().find(|q| q.column == column)
    }

    /// The nominal closed loop's value of a column, if recorded.
    pub(crate) fn nominal_value(&self, column: &str) -> Option<f64> {
        self.nominal.as_ref()?.get(column)?.as_f64()
    }

    /// summary.json: flat keys (`perigee_km.mean`, `verdict.perigee_miss.met`, ...) with the
    /// provenance at the top level.
    pub fn flat(&self) -> BTreeMap<String, Value> {
        let mut f = BTreeMap::new();
        for (k, v) in &self.provenance {
            f.insert(k.clone(), json!(v));
        }
        f.insert("title".into(), json!(self.title));
        f.insert("runs".into(), json!(self.runs));
        f.insert("reached_orbit".into(), json!(self.ok));
        f.insert("successes".into(), json!(self.successes));
        f.insert("success_rate".into(), json!(self.success_rate));
        f.insert("success_rate_ci95_low".into(), json!(self.success_ci95.0));
        f.insert("success_rate_ci95_high".into(), json!(self.success_ci95.1));
        f.insert("probability".into(), json!(self.probability));
        f.insert("confidence".into(), json!(self.confidence));
        f.insert("sweep_iyy_scale".into(), json!(self.sweep_iyy_scale));
        f.insert("gimbal_saturated_share".into(), json!(self.saturated_share));
        for (s, c) in &self.status_counts {
            f.insert(format!("status.{s}"), json!(c));
        }
        for r in &self.requirements {
            let k = format!("verdict.{}", r.name.replace(' ', "_"));
            let v = &r.verification;
            f.insert(format!("{k}.met"), json!(v.met));
            f.insert(format!("{k}.verdict"), json!(v.word()));
            f.insert(format!("{k}.failures"), json!(v.failures));
            f.insert(format!("{k}.allowed_failures"), json!(v.allowed_failures));
            f.insert(format!("{k}.bound"), num(v.bound));
            f.insert(format!("{k}.margin"), num(v.margin));
            f.insert(
                format!("{k}.runs_needed_without_failure"),
                json!(v.runs_needed_without_failure),
            );
        }
        for q in &self.quantities {
            let k = &q.column;
            for (name, x) in [
                ("mean", q.mean),
                ("sigma", q.sigma),
                ("min", q.min),
                ("max", q.max),
                ("median", q.median),
                ("p0_135", q.p_low),
                ("p0_135_ci_low", q.p_low_ci.0),
                ("p0_135_ci_high", q.p_low_ci.1),
                ("p99_865", q.p_high),
                ("p99_865_ci_low", q.p_high_ci.0),
                ("p99_865_ci_high", q.p_high_ci.1),
                ("worst", q.worst),
            ] {
                f.insert(format!("{k}.{name}"), num(x));
            }
            f.insert(
                format!("{k}.worst_run"),
                if q.worst_run >= 0 {
                    json!(q.worst_run)
                } else {
                    Value::Null
                },
            );
            if let Some(m) = q.margin {
                f.insert(format!("{k}.margin"), num(m));
            }
        }
        for d in &self.drivers {
            f.insert(format!("drivers.{}.r_squared", d.output), num(d.r_squared));
            for x in &d.drivers {
                f.insert(
                    format!("drivers.{}.{}.spearman", d.output, x.input),
                    num(x.spearman),
                );
                f.insert(format!("drivers.{}.{}.src", d.output, x.input), num(x.src));
            }
        }
        if let Some(m) = self.m_f_point_mass_kg {
            f.insert("m_f_point_mass_kg".into(), num(m));
        }
        if let Some(m) = self.nominal_value("m_f_kg") {
            f.insert("m_f_nominal_closed_loop_kg".into(), num(m));
        }
        f
    }
}

/// A number for JSON: null for NaN and infinities (JSON has neither).
fn num(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}
