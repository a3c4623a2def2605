//! A chunk's part: its runs flown (those whose inputs leave their physical domain are not) and
//! the table written for them, every column and the metadata that says where it came from.

use super::error::CampaignError;
use crate::backend::Backend;
use crate::campaign::definition::inputs::{self, Deviations, INPUTS};
use crate::campaign::definition::spec::Spec;
use crate::guidance::schedule::Schedule;
use crate::model::Vehicle;
use crate::output::{Column, Table};
use crate::sim::peaks::Peaks;
use crate::sim::separation;
use crate::sim::{RunResult, SimSettings};

/// Where a part's rows come from: the campaign (spec name) and the engine that flew them.
pub struct Provenance<'a> {
    pub campaign: &'a str,
    /// "cpu" or "gpu".
    pub backend: &'a str,
    /// The GPU adapter's name, or "rayon" on the CPU.
    pub adapter: &'a str,
}

/// The columns of a chunk's part: identity and outcome, the inputs as flown (inputs::INPUTS),
/// the orbit, the insertion state at cutoff, control and loads, the integrator's counts.
pub(crate) fn part_table(
    spec: &Spec,
    first: usize,
    devs: &[Deviations],
    res: &[RunResult],
    iyy_point: f64,
    prov: &Provenance,
) -> Table {
    let n = res.len();
    let mut t = Table::default();
    t.push(
        "run_id",
        Column::I64((first..first + n).map(|i| i as i64).collect()),
    );
    t.push("campaign", Column::Str(vec![prov.campaign.to_string(); n]));
    t.push(
        "status",
        Column::Str(res.iter().map(|r| r.status.name().to_string()).collect()),
    );
    let ok = |r: &RunResult| {
        r.status == crate::sim::Status::Ok
            && ((r.perigee_alt - spec.vehicle.target.perigee_alt) / 1e3).abs()
                <= spec.success.perigee_tol_km
            && ((r.apogee_alt - spec.vehicle.target.apogee_alt) / 1e3).abs()
                <= spec.success.apogee_tol_km
    };
    t.push("success", Column::Bool(res.iter().map(ok).collect()));
    let flown: Vec<[f64; inputs::N]> = devs
        .iter()
        .map(|d| {
            inputs::flown(
                spec.vehicle,
                d,
                &inputs::run_params(spec.vehicle, d, spec.alpha_constraint),
            )
        })
        .collect();
    for (j, input) in INPUTS.iter().enumerate() {
        t.push_f64(input.column, flown.iter().map(|d| d[j]).collect());
    }
    let col = |f: &dyn Fn(&RunResult) -> f64| res.iter().map(f).collect::<Vec<f64>>();
    t.push_f64("sweep_iyy_scale", vec![iyy_point; n]);
    t.push_f64("t_f_s", col(&|r| r.t_f));
    t.push_f64("m_f_kg", col(&|r| r.m_f));
    t.push_f64("perigee_km", col(&|r| r.perigee_alt / 1e3));
    t.push_f64("apogee_km", col(&|r| r.apogee_alt / 1e3));
    let re = spec.vehicle.planet.radius;
    t.push_f64("a_re", col(&|r| r.a / re));
    t.push_f64("e", col(&|r| r.e));
    t.push_f64("h_f_km", col(&|r| (r.x_f[0] - re) / 1e3));
    t.push_f64("v_f_mps", col(&|r| r.x_f[2]));
    t.push_f64("gamma_f_deg", col(&|r| r.x_f[3].to_degrees()));
    // The maxima, as the registry declares them (sim::peaks).
    for out in Peaks::OUTPUTS {
        t.push_f64(
            out.column,
            col(&|r| out.conversion.of((out.value)(&r.peaks))),
        );
    }
    t.push_f64(
        "alpha_at_staging_deg",
        col(&|r| r.alpha_at_staging().to_degrees()),
    );
    t.push_f64(
        "q_at_staging_degps",
        col(&|r| r.q_at_staging().to_degrees()),
    );
    t.push_f64("t_stage_s", col(&|r| r.t_stage));
    // Each separation's record, as the registry declares it (sim::separation).
    for (k, out) in separation::columns() {
        t.push_f64(
            out.columns[k],
            col(&|r| out.column_value(&r.separations[k])),
        );
    }
    t.push_f64("gimbal_saturated_s", col(&|r| r.saturated_time));
    t.push(
        "steps",
        Column::I64(res.iter().map(|r| r.steps as i64).collect()),
    );
    t.push(
        "rejected_steps",
        Column::I64(res.iter().map(|r| r.rejected_steps as i64).collect()),
    );
    t.push(
        "rhs_evaluations",
        Column::I64(res.iter().map(|r| r.rhs_evaluations as i64).collect()),
    );
    t.push_f64("max_error_norm", col(&|r| r.max_error_norm));
    t.push("backend", Column::Str(vec![prov.backend.to_string(); n]));
    t.push("adapter", Column::Str(vec![prov.adapter.to_string(); n]));
    t
}

/// Fly one chunk: runs whose deviations leave their physical domain are not flown (status
/// invalid_input), the rest go to the backend in one batch; results in input order.
pub fn fly_chunk(
    be: &dyn Backend,
    schedule: &Schedule,
    nominal: &Vehicle,
    settings: &SimSettings,
    params: &[crate::sim::RunParams],
    devs: &[Deviations],
) -> Result<Vec<RunResult>, CampaignError> {
    let valid: Vec<bool> = devs
        .iter()
        .map(|d| inputs::domain_violation(nominal.def, d).is_none())
        .collect();
    let fly: Vec<_> = params
        .iter()
        .zip(&valid)
        .filter(|(_, v)| **v)
        .map(|(p, _)| *p)
        .collect();
    let flown = be.run_batch(schedule, nominal, &fly, settings)?;
    if flown.len() != fly.len() {
        return Err(CampaignError::Usage(format!(
            "{}: {} results for {} runs",
            be.name(),
            flown.len(),
            fly.len()
        )));
    }
    let mut flown = flown.into_iter();
    Ok(params
        .iter()
        .zip(&valid)
        .map(|(p, v)| match v {
            true => flown.next().expect("one result per flown run (checked)"),
            false => RunResult::invalid_input(
                p.vehicle(nominal),
                p.m0,
                &schedule.separations,
                settings.alpha_switch_fraction,
            ),
        })
        .collect())
}

/// The spec the parts `t` were flown from, with the vehicle they carry (the folder's runs, not
/// whatever the spec's vehicle file holds now).
pub fn parts_spec(t: &Table) -> Result<Spec, String> {
    let spec_text = t.meta_value("spec").ok_or("the parts carry no spec")?;
    // Parts written before vehicle files flew the paper's vehicle.
    let vehicle = match t.meta_value("vehicle") {
        Some(v) => Some(crate::ocp::hand_over::choose_named(
            crate::model::VehicleDef::intern(
                crate::model::VehicleDef::parse(v, "the parts' vehicle")
                    .map_err(|e| e.to_string())?,
            ),
        )?),
        None => None,
    };
    match t.meta_value(super::manifest::NAMED_FILES_KEY) {
        Some(j) => {
            let files = serde_json::from_str(j)
                .map_err(|e| format!("the parts' named files are not readable ({e})"))?;
            Spec::parse_recorded(spec_text, "the parts' spec", vehicle, &files)
        }
        // Parts written before the named files were kept: a file the spec names is looked
        // for beside the spec the campaign started from.
        None => {
            let origin = t.meta_value("spec_file").unwrap_or("the parts' spec");
            match vehicle {
                Some(v) => Spec::parse_with_vehicle(spec_text, origin, v),
                None => Spec::parse(spec_text, origin),
            }
        }
    }
    .map_err(|e| e.to_string())
}
