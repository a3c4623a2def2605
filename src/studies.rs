//! The paper's studies end to end: solve the reference, build the gain schedules (nominal,
//! Iyy / 10 and Iyy x 10 for Table 7.4), fly the Table 7.x cases, and hand the results to
//! report::paper_tables to compare with the printed values.

use crate::guidance::inner::Variant;
use crate::guidance::{build, rebuild_for_iyy, GuidanceError, ScheduleOptions};
use crate::model::VehicleDef;
use crate::ocp::{Problem, Reference, SolveSettings};
use crate::report::paper_tables::{cases_for, tabulate, Flown, PaperReport};
use crate::sim::{fly, SimSettings};

/// Tables 4.1 and 7.1-7.4 flown again (`ascentmc paper`) with the vehicle `def` (the paper's
/// by default; another vehicle flies the same cases beside the paper's printed values). The
/// `paper` variant of the inner gains is the one the paper's tables were flown with.
pub fn paper_tables(
    settings: &SimSettings,
    variant: Variant,
    def: &'static VehicleDef,
) -> Result<PaperReport, GuidanceError> {
    let reference = Reference::solve(&Problem::of(def), &SolveSettings::default())?;
    let nominal = build(
        &reference,
        &ScheduleOptions {
            variant,
            ..ScheduleOptions::default()
        },
    )?;
    let builds = [
        (1.0, nominal.clone()),
        (0.1, rebuild_for_iyy(&reference, &nominal, 0.1)?),
        (10.0, rebuild_for_iyy(&reference, &nominal, 10.0)?),
    ];
    let vehicle = reference.problem.vehicle;
    // The paper's law as printed: a command step beyond the gimbal saturates it.
    let mut paper_law = *settings;
    paper_law.law.unlimited_attitude = true;
    let settings = &paper_law;
    let flown = cases_for(def)
        .into_iter()
        .map(|case| {
            let g = &builds
                .iter()
                .find(|(k, _)| *k == case.gains_iyy_scale)
                .expect("a schedule for every case")
                .1;
            let mut history = Vec::new();
            let result = fly(
                &g.schedule,
                &vehicle,
                &case.params,
                settings,
                Some(&mut history),
            );
            Flown {
                case,
                result,
                history,
            }
        })
        .collect();
    Ok(tabulate(reference, flown, settings))
}
