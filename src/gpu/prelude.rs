//! The WGSL prelude: every constant of the step rules and the status codes the shaders use,
//! generated from Rust so that no number is typed twice (the model's own constants are in
//! the generated model, gpu::codegen). Constants are emitted as WGSL abstract floats, so a
//! shader may use them in f32 or f64 expressions at full precision. The vehicle itself (planet, stages) reaches the
//! shaders through buffers (`stage_values`, the closed loop's globals), not constants.

use crate::model::definition::VehicleDef;
use crate::model::MAX_STAGES;
use std::fmt::Write;

/// The per-stage vehicle data the shaders read (`stage_data(stage, SD_...)`), in buffer order.
pub(crate) const STAGE_FIELDS: [&str; 13] = [
    "ENGINES",
    "DRAG_FACTOR",
    "S_REF",
    "CBAR",
    "EXIT_AREA",
    "IYY_PER_MASS",
    "IYY_B",
    "TVAC",
    "EXHAUST_VELOCITY",
    "CM_SLOPE_PER_MACH",
    "CM_SLOPE_0",
    "AERO_OFF",
    "IYY_OFF",
];

/// The rows of four that every stage's data fill (the model smoke kernel's uniform).
pub(crate) const SD_ROWS: usize = (MAX_STAGES * STAGE_FIELDS.len()).div_ceil(4);

/// Where the globals hold the vehicle's tables: `aero[i]` its aerodynamic table i, `inertia[i]`
/// its pitch-inertia table i (a stage on Appendix A's model or the linear Iyy fit reads -1).
#[derive(Default)]
pub(crate) struct TableOffsets {
    pub aero: Vec<f64>,
    pub inertia: Vec<f64>,
}

/// Every stage's data of `def`, stage 1 first, each in `STAGE_FIELDS` order: the block the
/// shaders' `stage_data(stage, k)` reads at (stage - 1) SD_N + k, with the tables at
/// `table_offsets`; MAX_STAGES slots, those past the vehicle's last stage holding a copy of it
/// (never flown, but valid numbers).
pub(crate) fn stages_values(def: &VehicleDef, table_offsets: &TableOffsets) -> Vec<f64> {
    let last = def.stages.len() - 1;
    (0..MAX_STAGES)
        .flat_map(|k| stage_values(def, k.min(last), table_offsets))
        .collect()
}

/// Stage `k`'s (0-based) data of `def` in `STAGE_FIELDS` order.
fn stage_values(def: &VehicleDef, k: usize, table_offsets: &TableOffsets) -> [f64; 13] {
    let s = def.stage(k);
    let (iyy_per_mass, iyy_b) = def.iyy_fit(k);
    let (cm_slope_per_mach, cm_slope_0) = crate::model::aero::stage_moment_slope_bound(def, k);
    [
        s.engines,
        s.drag_factor,
        s.s_ref,
        s.cbar,
        s.exit_area,
        iyy_per_mass,
        iyy_b,
        s.tvac,
        s.exhaust_velocity,
        cm_slope_per_mach,
        cm_slope_0,
        s.aero_table.map_or(-1.0, |i| table_offsets.aero[i]),
        def.iyy_table(k).map_or(-1.0, |i| table_offsets.inertia[i]),
    ]
}

/// (name, value) of every constant the shaders see.
pub fn constants() -> Vec<(String, f64)> {
    // Appendix A's atmosphere and aerodynamics reach the shaders inside the generated model
    // (gpu::codegen), not as constants.
    let mut v: Vec<(String, f64)> = vec![("PI".into(), std::f64::consts::PI)];
    // The step rules' constants (sim::step, sim::flight) and the status codes (sim::Status).
    {
        use crate::sim::flight::{SECANT_AXIS_TOL, SECANT_RHS, SECANT_STEP_TOL};
        use crate::sim::maxima::PEAK_SPACING;
        use crate::sim::ordinary::ATTEMPT_RHS;
        use crate::sim::step::*;
        for (name, x) in [
            ("EVENT_TOL", EVENT_TOL),
            ("SWITCH_TOL", SWITCH_TOL),
            ("MIN_STEP_REL", MIN_STEP_REL),
            ("STEP_SAFETY", STEP_SAFETY),
            ("STEP_FACTOR_MIN", STEP_FACTOR_MIN),
            ("STEP_FACTOR_MAX", STEP_FACTOR_MAX),
            ("SECANT_STEP_TOL", SECANT_STEP_TOL),
            ("SECANT_AXIS_TOL", SECANT_AXIS_TOL),
            ("ATTEMPT_RHS", ATTEMPT_RHS),
            ("SECANT_RHS", SECANT_RHS),
            ("PEAK_SPACING", PEAK_SPACING),
            ("NODE_TOL", crate::guidance::schedule::NODE_TOL),
            ("KINK_TOL", KINK_TOL),
            ("GUST_STEPS", crate::sim::step::GUST_STEPS),
            ("APPROACH_TIME", crate::sim::step::APPROACH_TIME),
            ("APPROACH_STEP", crate::sim::step::APPROACH_STEP),
            ("APPROACH_DAMPING", crate::sim::step::APPROACH_DAMPING),
            ("APPROACH_FAR_STEP", crate::sim::step::APPROACH_FAR_STEP),
            ("APPROACH_TIME_MAX", crate::sim::step::APPROACH_TIME_MAX),
            ("END_TIME", crate::sim::step::END_TIME),
            ("END_STEP", crate::sim::step::END_STEP),
            ("NODE_SPLIT", crate::sim::step::NODE_SPLIT),
            ("NODE_DAMPING", crate::sim::step::NODE_DAMPING),
            ("SPLIT_ROUND", crate::sim::step::SPLIT_ROUND),
        ] {
            v.push((name.into(), x));
        }
        use crate::sim::Status;
        for st in [
            Status::Ok,
            Status::TimeLimit,
            Status::Crashed,
            Status::GimbalSaturated,
            Status::NonFinite,
            Status::StepUnresolved,
            Status::PropellantExhausted,
            Status::OutOfTable,
        ] {
            v.push((
                format!("STATUS_{}", st.name().to_uppercase()),
                f64::from(st.code()),
            ));
        }
    }
    v
}

/// WGSL source text of the prelude.
pub fn wgsl() -> String {
    let mut s = String::from(
        "// Generated by ascentmc::gpu::prelude from src/model/constants.rs and the step rules. Do not edit.\n",
    );
    for (name, x) in constants() {
        // `{:e}` prints the shortest representation that round-trips the f64.
        let _ = writeln!(s, "const {name} = {x:e};");
    }
    let _ = writeln!(
        s,
        "const SECANT_ITERATIONS = {}u;",
        crate::sim::flight::SECANT_ITERATIONS
    );
    for (i, name) in STAGE_FIELDS.iter().enumerate() {
        let _ = writeln!(s, "const SD_{name} = {i}u;");
    }
    let _ = writeln!(s, "const SD_N = {}u;", STAGE_FIELDS.len());
    let _ = writeln!(s, "const SD_ROWS = {SD_ROWS}u;");
    // A knot search halves a u32 count of knots: within 32 halvings it is down to one interval.
    let _ = writeln!(s, "const KNOT_HALVINGS = {}u;", u32::BITS);
    // The numbers of one cell of each kind of table (the shaders' cell readers step by them).
    for (name, n) in [
        ("AERO_CELL", crate::model::aero_table::CELL_VALUES),
        ("ATM_CELL", crate::model::atmosphere_table::CELL),
        ("IYY_CELL", crate::model::pitch_inertia::CELL),
        ("SCHED_CELL", crate::guidance::schedule::CELL),
    ] {
        let _ = writeln!(s, "const {name} = {n}u;");
    }
    s
}

/// The shared model functions (shaders/model.wgsl), after the prelude.
pub(crate) const MODEL_WGSL: &str = include_str!("../../shaders/model.wgsl");

/// Prelude + `alias R = f32;` + model functions (shaders/model.wgsl and the generated model)
/// + a kernel's own source (the f32 kernels).
pub fn with_model(kernel: &str) -> String {
    format!(
        "{}\nalias R = f32;\n{}\n{}\n{}",
        wgsl(),
        MODEL_WGSL,
        super::codegen::model_wgsl(),
        kernel
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The globals hold every stage's block where the shader reads it: G_S1_ENGINES, then
    /// every field of stage 1, of stage 2, ... in STAGE_FIELDS order, contiguous.
    #[test]
    fn the_stage_block_of_the_globals_is_in_stage_fields_order() {
        use crate::gpu::engine::GLOBALS;
        let first = GLOBALS.iter().position(|n| *n == "G_S1_ENGINES").unwrap();
        for k in 0..MAX_STAGES {
            for (i, f) in STAGE_FIELDS.iter().enumerate() {
                let at = first + k * STAGE_FIELDS.len() + i;
                assert_eq!(GLOBALS[at], format!("G_S{}_{f}", k + 1));
            }
        }
        assert_eq!(
            stages_values(crate::model::VehicleDef::als(), &TableOffsets::default()).len(),
            MAX_STAGES * STAGE_FIELDS.len()
        );
    }

    #[test]
    fn prelude_names_are_unique() {
        let c = constants();
        let mut names: Vec<_> = c.iter().map(|(n, _)| n.clone()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), c.len());
    }
}
