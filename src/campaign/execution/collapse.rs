//! The collapse check of an epsilon study: does the closed loop depend on epsilon alone? At
//! each point the study's first runs are flown again with the same draws, epsilon reached the
//! second way, through the thrust moment arm instead of the pitch inertia (eps ~ sqrt(Iyy /
//! (T l)): every stage's arm divided by (eps / eps_b)^2, the true Iyy kept), with the
//! reference, its perturbed optima and the gains solved again for that vehicle. The report
//! sets each run beside its Iyy-route twin (campaign::analysis::study).

use super::error::CampaignError;
use crate::campaign::definition::inputs::{self, run_params};
use crate::campaign::definition::sampling;
use crate::campaign::definition::spec::Spec;
use crate::guidance::ScheduleOptions;
use crate::model::{Vehicle, VehicleDef};
use crate::output::{Column, Table};
use crate::sim::{fly, SimSettings};
use rayon::prelude::*;

/// The file of a study point's moment-arm runs.
pub(crate) const COLLAPSE: &str = "collapse.parquet";

/// `def` with epsilon `k` eps_b reached through the thrust moment arm: every stage's arm
/// divided by k^2.
pub(crate) fn arm_route(def: &VehicleDef, k: f64) -> &'static VehicleDef {
    let mut d = def.clone();
    for st in &mut d.stages {
        st.moment_arm /= k * k;
    }
    VehicleDef::intern(d)
}

/// The first `n` runs of the study `spec` at the point of Iyy scale `iyy_point`, flown through
/// the moment-arm route under `settings` (the scalar path): run_id, status, m_f_kg,
/// alpha_at_staging_deg, perigee_km, apogee_km. A run whose draw leaves its domain is left out,
/// as the campaign leaves it unflown.
pub(crate) fn fly_arm_route(
    spec: &Spec,
    iyy_point: f64,
    n: usize,
    settings: &SimSettings,
) -> Result<Table, CampaignError> {
    let def = arm_route(spec.vehicle, iyy_point.sqrt());
    let named = super::cache::guidance_error(
        format!("{} (the collapse check's moment arm)", def.name),
        def,
    );
    let opts = ScheduleOptions {
        variant: spec.variant,
        ..ScheduleOptions::default()
    };
    let (_, g) = super::cache::solve_and_build(def, &opts, &named)?;
    let vehicle = Vehicle::of(def);
    let flown: Vec<(usize, crate::sim::RunResult)> = (0..n.min(spec.runs))
        .into_par_iter()
        .filter_map(|i| {
            let d = sampling::deviations(spec, i);
            if inputs::domain_violation(spec.vehicle, &d).is_some() {
                return None;
            }
            let p = run_params(def, &d, spec.alpha_constraint);
            Some((i, fly(&g.schedule, &vehicle, &p, settings, None)))
        })
        .collect();
    let mut t = Table::default();
    t.push(
        "run_id",
        Column::I64(flown.iter().map(|(i, _)| *i as i64).collect()),
    );
    t.push(
        "status",
        Column::Str(
            flown
                .iter()
                .map(|(_, r)| r.status.name().to_string())
                .collect(),
        ),
    );
    let col = |f: &dyn Fn(&crate::sim::RunResult) -> f64| flown.iter().map(|(_, r)| f(r)).collect();
    t.push_f64("m_f_kg", col(&|r| r.m_f));
    t.push_f64(
        "alpha_at_staging_deg",
        col(&|r| r.alpha_at_staging().to_degrees()),
    );
    t.push_f64("perigee_km", col(&|r| r.perigee_alt / 1e3));
    t.push_f64("apogee_km", col(&|r| r.apogee_alt / 1e3));
    Ok(t)
}
