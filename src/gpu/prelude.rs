//! The WGSL prelude: every constant of the model's kinds (Appendix A's atmosphere and
//! aerodynamics) and of the step rules the shaders use, generated from Rust so that no number
//! is typed twice. Constants are emitted as WGSL abstract floats, so a shader may use them in
//! f32 or f64 expressions at full precision. The vehicle itself (planet, stages) reaches the
//! shaders through buffers (`stage_values`, the closed loop's globals), not constants.

use crate::model::constants::*;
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
    let mut v: Vec<(String, f64)> = vec![
        ("GAMMA_AIR".into(), GAMMA_AIR),
        ("SOUND_A0".into(), SOUND_A0),
        ("SOUND_HOLD_KM".into(), SOUND_HOLD_KM),
        ("CL_0".into(), CL_0),
        ("CL_M".into(), CL_M),
        ("CDK_M".into(), CDK_M),
        ("CDK_0".into(), CDK_0),
        ("CM2_MACH0".into(), CM2_MACH0),
        ("CM2_M1".into(), CM2_M1),
        ("CM2_M2".into(), CM2_M2),
        ("CM2_WN".into(), CM2_WN),
        ("PI".into(), std::f64::consts::PI),
        ("JET_SHAPE".into(), crate::model::wind::JET_SHAPE),
    ];
    // The step rules' constants (sim::step, sim::flight) and the status codes (sim::Status).
    {
        use crate::sim::flight::{ATTEMPT_RHS, PEAK_SPACING, SECANT_AXIS_TOL, SECANT_STEP_TOL};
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
    let arrays: [(&str, &[f64]); 6] = [
        ("SOUND_C", &SOUND_C),
        ("RHO_A", &RHO_A),
        ("RHO_B", &RHO_B),
        ("CD0_D", &CD0_D),
        ("CM1_P", &CM1_P),
        ("CM2_E", &CM2_E),
    ];
    // The speed-of-sound polynomial re-expanded about the middle of its range (a Taylor
    // shift of the same polynomial, computed here in f64): in f32 the monomial form loses
    // ~1.5 digits to cancellation at 100-160 km; the shifted form does not.
    v.push(("SOUND_SHIFT_KM".into(), SOUND_SHIFT_KM));
    for (k, d) in shifted_sound_coefficients().iter().enumerate() {
        v.push((format!("SOUND_S_{k}"), *d));
    }
    for (name, vals) in arrays {
        for (i, x) in vals.iter().enumerate() {
            v.push((format!("{name}_{i}"), *x));
        }
    }
    v
}

/// Centre of the shifted speed-of-sound expansion \[km\].
pub(crate) const SOUND_SHIFT_KM: f64 = 80.0;

/// Coefficients d_k of a(h)/a0 = sum d_k (h - SOUND_SHIFT_KM)^k, from Appendix A's c_i:
/// d_k = sum_{i >= k} c_i C(i, k) h_c^(i-k).
pub(crate) fn shifted_sound_coefficients() -> [f64; 7] {
    let mut d = [0.0; 7];
    for (k, dk) in d.iter_mut().enumerate() {
        for (i, ci) in SOUND_C.iter().enumerate().skip(k) {
            *dk += ci * binomial(i, k) * SOUND_SHIFT_KM.powi((i - k) as i32);
        }
    }
    d
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, j| acc * (n - j) as f64 / (j + 1) as f64)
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
    let _ = writeln!(
        s,
        "const AERO_CELL = {}u;",
        crate::model::aero_table::CELL_VALUES - 5
    );
    s
}

/// The shared model functions (shaders/model.wgsl), after the prelude.
pub(crate) const MODEL_WGSL: &str = include_str!("../../shaders/model.wgsl");

/// Prelude + `alias R = f32;` + model functions + a kernel's own source (the f32 kernels).
pub fn with_model(kernel: &str) -> String {
    format!("{}\nalias R = f32;\n{}\n{}", wgsl(), MODEL_WGSL, kernel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shifted_sound_polynomial_is_the_same_polynomial() {
        for i in 0..=32 {
            let h = i as f64 * 5.0;
            let direct: f64 = SOUND_C
                .iter()
                .enumerate()
                .map(|(k, c)| c * h.powi(k as i32))
                .sum();
            let x = h - SOUND_SHIFT_KM;
            let shifted: f64 = shifted_sound_coefficients()
                .iter()
                .enumerate()
                .map(|(k, d)| d * x.powi(k as i32))
                .sum();
            assert!(
                (direct - shifted).abs() < 1e-12,
                "h={h}: {direct} vs {shifted}"
            );
        }
    }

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
