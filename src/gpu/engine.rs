//! The GPU closed-loop engine (shaders/closed_loop.wgsl): buffers, the pipeline built once,
//! batching to the adapter's limits, the integration split over several dispatches, readback.
//!
//! Buffers are flat arrays of the shader's real type R (f64 or f32); the position of every
//! quantity in them is defined once, here, and handed to the shader as generated constants.

use super::context::{GpuContext, GpuError};
use super::prelude;
use crate::guidance::schedule::Schedule;
use crate::model::{OrbitElements, Vehicle};
use crate::sim::peaks::{Peaks, Samples};
use crate::sim::separation::{AtSeparation, MAX_SEPARATIONS};
use crate::sim::{RunParams, RunResult, SimSettings, Status};
use bytemuck::{Pod, Zeroable};
use std::fmt::Write;
use wgpu::util::DeviceExt;

/// How the shader holds its state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Precision {
    /// f64 state and arithmetic, f32 transcendentals (adapters with SHADER_F64).
    F64,
    /// f32 throughout, state and time in exact deviation form (anchor + deviation).
    F32Compensated,
}

impl Precision {
    pub(crate) fn describe(self) -> &'static str {
        match self {
            Precision::F64 => "f64 state and arithmetic, f32 transcendentals",
            Precision::F32Compensated => "f32, state in exact deviation form (anchor + deviation)",
        }
    }
}

/// The shader's uniform `Dispatch` (shaders/closed_loop.wgsl): four u32, 16 bytes. `total` is
/// the batch's run count, the stride of the structure-of-arrays state and parameters.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct DispatchGpu {
    pub count: u32,
    pub steps: u32,
    pub first: u32,
    pub total: u32,
}

/// Globals: one batch's settings and nominal vehicle.
pub(crate) const GLOBALS: [&str; 95] = [
    "G_DT",
    "G_T_MAX",
    "G_GIMBAL_LIMIT",
    "G_SAT_ALLOWANCE",
    "G_TAU_P",
    "G_A_F",
    "G_PITCH_RATE_REF",
    "G_ATTITUDE_LIMIT",
    "G_CL",
    "G_CD",
    "G_CM",
    "G_DENSITY",
    "G_MOMENT_ARM",
    "G_TVAC",
    "G_EV",
    "G_IYY",
    "G_SCHED_OFF1",
    "G_SCHED_N1",
    "G_SCHED_OFF2",
    "G_SCHED_N2",
    "G_SCHED_OFF3",
    "G_SCHED_N3",
    "G_STEP_ADAPTIVE",
    "G_STIFF",
    "G_RTOL",
    "G_ATOL_0",
    "G_ATOL_1",
    "G_ATOL_2",
    "G_ATOL_3",
    "G_ATOL_4",
    "G_ATOL_5",
    "G_ATOL_6",
    "G_MIN_STEP",
    "G_MAX_STEPS",
    "G_LAND_ON_NODES",
    "G_GIMBAL_KINKS",
    "G_DENSE_PEAKS",
    // The separations: how many, then each one's burnout and dropped mass (shader:
    // G_SEP1_MASS + 2 (stage - 1) and G_SEP1_DROPPED + 2 (stage - 1)).
    "G_N_SEP",
    "G_SEP1_MASS",
    "G_SEP1_DROPPED",
    "G_SEP2_MASS",
    "G_SEP2_DROPPED",
    "G_WIND_N",
    "G_WIND_OFF",
    "G_JET_PEAK",
    "G_JET_ALT",
    "G_JET_FWHM",
    "G_GUST_AMP",
    "G_GUST_ALT",
    "G_GUST_THICK",
    // The planet, then each stage's data in prelude::STAGE_FIELDS order (contiguous: the
    // shader's stage_data reads G_S1_ENGINES + (stage - 1) SD_N + field).
    "G_RE",
    "G_G0",
    "G_MU",
    "G_M_EMPTY",
    "G_ATM_N",
    "G_ATM_OFF",
    "G_S1_ENGINES",
    "G_S1_DRAG_FACTOR",
    "G_S1_S_REF",
    "G_S1_CBAR",
    "G_S1_EXIT_AREA",
    "G_S1_IYY_PER_MASS",
    "G_S1_IYY_B",
    "G_S1_TVAC",
    "G_S1_EXHAUST_VELOCITY",
    "G_S1_CM_SLOPE_PER_MACH",
    "G_S1_CM_SLOPE_0",
    "G_S1_AERO_OFF",
    "G_S1_IYY_OFF",
    "G_S2_ENGINES",
    "G_S2_DRAG_FACTOR",
    "G_S2_S_REF",
    "G_S2_CBAR",
    "G_S2_EXIT_AREA",
    "G_S2_IYY_PER_MASS",
    "G_S2_IYY_B",
    "G_S2_TVAC",
    "G_S2_EXHAUST_VELOCITY",
    "G_S2_CM_SLOPE_PER_MACH",
    "G_S2_CM_SLOPE_0",
    "G_S2_AERO_OFF",
    "G_S2_IYY_OFF",
    "G_S3_ENGINES",
    "G_S3_DRAG_FACTOR",
    "G_S3_S_REF",
    "G_S3_CBAR",
    "G_S3_EXIT_AREA",
    "G_S3_IYY_PER_MASS",
    "G_S3_IYY_B",
    "G_S3_TVAC",
    "G_S3_EXHAUST_VELOCITY",
    "G_S3_CM_SLOPE_PER_MACH",
    "G_S3_CM_SLOPE_0",
    "G_S3_AERO_OFF",
    "G_S3_IYY_OFF",
];

/// Reads one packed parameter off a run.
pub type ParamGetter = fn(&RunParams) -> f64;

/// Per-run parameters: the one list that fixes both the buffer order (the host packs by it)
/// and the shader's index names (generated from it), so the two cannot drift.
pub(crate) const PARAMS: [(&str, ParamGetter); 18] = [
    ("P_R0", |p| p.r0),
    ("P_V0", |p| p.v0),
    ("P_GAMMA0", |p| p.gamma0),
    ("P_THETA0", |p| p.theta0),
    ("P_Q0", |p| p.q0),
    ("P_M0", |p| p.m0),
    ("P_IYY_SCALE", |p| p.iyy_scale),
    ("P_CL_SCALE", |p| p.cl_scale),
    ("P_CD_SCALE", |p| p.cd_scale),
    ("P_CM_SCALE", |p| p.cm_scale),
    ("P_DENSITY_SCALE", |p| p.density_scale),
    ("P_THRUST_SCALE", |p| p.thrust_scale),
    ("P_EXHAUST_VELOCITY_SCALE", |p| p.exhaust_velocity_scale),
    ("P_WIND_SCALE", |p| p.wind.scale),
    ("P_WIND_JET_ALT_SHIFT", |p| p.wind.jet_alt_shift_km),
    ("P_GUST_AMP_SHIFT", |p| p.wind.gust_amplitude_shift_mps),
    ("P_GUST_ALT_SHIFT", |p| p.wind.gust_alt_shift_km),
    ("P_ALPHA_CONSTRAINT", |p| {
        if p.alpha_constraint {
            1.0
        } else {
            0.0
        }
    }),
];

/// Per-run state kept by the step machine (x and its compensation are 7 wide); the maxima
/// follow it (`state_layout`).
const STEP_STATE: [(&str, usize); 16] = [
    ("S_X", 7),
    ("S_C", 7),
    ("S_T", 1),
    ("S_TC", 1),
    ("S_STAGE", 1),
    ("S_STATUS", 1),
    ("S_STARTED", 1),
    ("S_T_STAGE", 1),
    ("S_T_NEXT", 1),
    ("S_T_SWITCH", 1),
    ("S_SAT", 1),
    ("S_HCTRL", 1),
    ("S_STEPS", 1),
    ("S_REJECTED", 1),
    ("S_RHS", 1),
    ("S_MAX_ERR", 1),
];

/// The state buffer's name of a maximum (`S_<FIELD>`) or of a dense-peak sample
/// (`S_PK_<FIELD>`), fields of sim::peaks.
fn peak_slot(field: &str) -> String {
    format!("S_{}", field.to_uppercase())
}
fn sample_slot(field: &str) -> String {
    format!("S_PK_{}", field.to_uppercase())
}

/// Every maximum, then every dense-peak sample, of the registry (sim::peaks) with its state
/// slot, in the state's order.
pub(crate) fn maxima_slots() -> &'static [(&'static str, String)] {
    static SLOTS: std::sync::OnceLock<Vec<(&'static str, String)>> = std::sync::OnceLock::new();
    SLOTS.get_or_init(|| {
        let peaks = Peaks::START
            .named()
            .into_iter()
            .map(|(f, _)| (f, peak_slot(f)));
        let samples = Samples::START
            .named()
            .into_iter()
            .map(|(f, _)| (f, sample_slot(f)));
        peaks.chain(samples).collect()
    })
}

/// Every separation's outputs of the registry (sim::separation) with its state slot
/// (`S_SEP<k>_<FIELD>`, k from 1): separation by separation, each in the registry's order.
pub(crate) fn separation_slots() -> &'static [[(&'static str, String); SEPARATION_FIELDS]] {
    static SLOTS: std::sync::OnceLock<Vec<[(&'static str, String); SEPARATION_FIELDS]>> =
        std::sync::OnceLock::new();
    SLOTS.get_or_init(|| {
        (1..=MAX_SEPARATIONS)
            .map(|k| {
                std::array::from_fn(|i| {
                    let f = AtSeparation::OUTPUTS[i].field;
                    (f, separation_slot(k, f))
                })
            })
            .collect()
    })
}

/// The fields of a separation's record.
pub(crate) const SEPARATION_FIELDS: usize = AtSeparation::OUTPUTS.len();

/// Per-run state: the step machine's, then the registry's maxima and samples, then each
/// separation's record, one slot each.
pub(crate) fn state_layout() -> &'static [(String, usize)] {
    static LAYOUT: std::sync::OnceLock<Vec<(String, usize)>> = std::sync::OnceLock::new();
    LAYOUT.get_or_init(|| {
        let step = STEP_STATE.iter().map(|(n, w)| (n.to_string(), *w));
        let maxima = maxima_slots().iter().map(|(_, slot)| (slot.clone(), 1));
        let seps = separation_slots()
            .iter()
            .flatten()
            .map(|(_, slot)| (slot.clone(), 1));
        step.chain(maxima).chain(seps).collect()
    })
}

/// The state buffer's name of separation `k`'s (from 1) output `field` (sim::separation).
fn separation_slot(k: usize, field: &str) -> String {
    format!("S_SEP{k}_{}", field.to_uppercase())
}

/// Each separation's record's offsets in a run's state, the first first.
fn separation_offsets() -> &'static [AtSeparation<usize>] {
    static OFFSETS: std::sync::OnceLock<Vec<AtSeparation<usize>>> = std::sync::OnceLock::new();
    OFFSETS.get_or_init(|| {
        (1..=MAX_SEPARATIONS)
            .map(|k| AtSeparation::from_fn(|f| offset(&separation_slot(k, f))))
            .collect()
    })
}

/// Each maximum's offset in a run's state.
fn peak_offsets() -> &'static Peaks<usize> {
    static OFFSETS: std::sync::OnceLock<Peaks<usize>> = std::sync::OnceLock::new();
    OFFSETS.get_or_init(|| Peaks::from_fn(|f| offset(&peak_slot(f))))
}

/// Gimbal limit handed to the shader for "none" (finite, so that no compiler's fast-math
/// meets an infinity).
const NO_GIMBAL_LIMIT: f64 = 1e30;

/// The time of an event a run never meets (a one-stage vehicle's staging, a switch it does
/// not fly, a separation after the last), finite for the same reason.
const NO_EVENT: f64 = 1e30;

fn offset(name: &str) -> usize {
    let mut o = 0;
    for (n, w) in state_layout() {
        if n == name {
            return o;
        }
        o += w;
    }
    panic!("no state field {name}")
}

/// Number of R values per run in the state buffer.
pub(crate) fn ns() -> usize {
    state_layout().iter().map(|s| s.1).sum()
}

fn gi(name: &str) -> usize {
    GLOBALS.iter().position(|n| *n == name).expect("global")
}

/// The index constants as WGSL.
pub(crate) fn layout_wgsl(precision: Precision, workgroup: u32) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "alias R = {};",
        if precision == Precision::F64 {
            "f64"
        } else {
            "f32"
        }
    );
    for (i, n) in GLOBALS.iter().enumerate() {
        let _ = writeln!(s, "const {n} = {i}u;");
    }
    let _ = writeln!(s, "const WORKGROUP_SIZE = {workgroup}u;");
    for (i, (n, _)) in PARAMS.iter().enumerate() {
        let _ = writeln!(s, "const {n} = {i}u;");
    }
    let _ = writeln!(s, "const NP = {}u;", PARAMS.len());
    for (n, _) in state_layout() {
        let _ = writeln!(s, "const {n} = {}u;", offset(n));
    }
    let _ = writeln!(s, "const NS = {}u;", ns());
    let _ = writeln!(s, "const NO_EVENT = {NO_EVENT:e};");
    let r_max = if precision == Precision::F64 {
        f64::MAX
    } else {
        f64::from(f32::MAX)
    };
    let _ = writeln!(s, "const R_MAX = R({r_max:e});");
    let anchored = precision == Precision::F32Compensated;
    let _ = writeln!(s, "const ANCHORED = {anchored};");
    let q: Vec<String> = ANCHOR_QUANTA
        .iter()
        .map(|e| format!("R({:e})", 2f64.powi(*e)))
        .collect();
    let _ = writeln!(s, "const QX = array<R, 7>({});", q.join(", "));
    let _ = writeln!(s, "const QT = R({:e});", 2f64.powi(ANCHOR_QUANTUM_T));
    s
}

/// Deviation-form quanta (powers of two) of (r, phi, V, gamma, m, theta, q): each anchor is a
/// multiple of its quantum and stays below 2^24 quanta (r < 1.6e7 m, V < 8192 m/s,
/// m < 2.1e6 kg, angles < 2 rad, |q| < 1 rad/s), so every anchor update is exact in f32.
pub(crate) const ANCHOR_QUANTA: [i32; 7] = [0, -23, -11, -22, -3, -22, -24];
/// Quantum of the time anchor (t < 2048 s).
pub(crate) const ANCHOR_QUANTUM_T: i32 = -13;

/// The full shader source for a precision (default workgroup).
pub fn shader_source(precision: Precision) -> String {
    shader_source_with(precision, WORKGROUP)
}

/// The full shader source for a precision and workgroup size.
pub fn shader_source_with(precision: Precision, workgroup: u32) -> String {
    format!(
        "{}\n{}\n{}\n{}\n{}\n{}",
        prelude::wgsl(),
        layout_wgsl(precision, workgroup),
        prelude::MODEL_WGSL,
        super::codegen::model_wgsl(),
        super::codegen::closed_loop_wgsl(),
        include_str!("../../shaders/closed_loop.wgsl")
    )
}

/// The engine: a context and a pipeline built once.
pub struct GpuEngine {
    pub ctx: GpuContext,
    pub precision: Precision,
    pipeline: wgpu::ComputePipeline,
    /// RK4 steps per dispatch (keeps each dispatch short for desktop watchdogs).
    pub steps_per_dispatch: u32,
    /// Invocations per workgroup (ASCENTMC_GPU_WORKGROUP, default 64).
    pub workgroup: u32,
}

/// Default invocations per workgroup.
pub const WORKGROUP: u32 = 64;

/// The workgroup size ASCENTMC_GPU_WORKGROUP asks for: a power of two in 32..=1024 (default 64).
pub fn workgroup_from_env() -> Result<u32, GpuError> {
    match std::env::var("ASCENTMC_GPU_WORKGROUP") {
        Err(_) => Ok(WORKGROUP),
        Ok(v) => match v.trim().parse::<u32>() {
            Ok(w) if w.is_power_of_two() && (32..=1024).contains(&w) => Ok(w),
            _ => Err(GpuError::Shader {
                what: "closed_loop".into(),
                message: format!("ASCENTMC_GPU_WORKGROUP={v}: want a power of two in 32..=1024"),
            }),
        },
    }
}

impl GpuEngine {
    /// Build on `ctx`; f64 where the adapter offers it unless ASCENTMC_GPU_PRECISION=f32.
    pub fn new(ctx: GpuContext) -> Result<Self, GpuError> {
        let force32 = std::env::var("ASCENTMC_GPU_PRECISION")
            .map(|v| v == "f32")
            .unwrap_or(false);
        Self::with_precision(
            ctx,
            if force32 {
                Some(Precision::F32Compensated)
            } else {
                None
            },
        )
    }

    /// Build with a given precision (None: by adapter features). F64 on an adapter without
    /// SHADER_F64 falls back to F32Compensated.
    pub fn with_precision(ctx: GpuContext, want: Option<Precision>) -> Result<Self, GpuError> {
        Self::with_options(ctx, want, workgroup_from_env()?)
    }

    /// Build with a given precision and workgroup size (a power of two in 32..=1024 that the
    /// adapter allows).
    pub fn with_options(
        ctx: GpuContext,
        want: Option<Precision>,
        workgroup: u32,
    ) -> Result<Self, GpuError> {
        if !(workgroup.is_power_of_two() && (32..=1024).contains(&workgroup)) {
            return Err(GpuError::Shader {
                what: "closed_loop".into(),
                message: format!("workgroup of {workgroup}: want a power of two in 32..=1024"),
            });
        }
        let precision = match want {
            Some(Precision::F32Compensated) => Precision::F32Compensated,
            _ if ctx.shader_f64 => Precision::F64,
            _ => Precision::F32Compensated,
        };
        if workgroup > ctx.limits.max_compute_invocations_per_workgroup
            || workgroup > ctx.limits.max_compute_workgroup_size_x
        {
            return Err(GpuError::Shader {
                what: "closed_loop".into(),
                message: format!(
                    "workgroup of {workgroup}: the adapter allows at most {} invocations",
                    ctx.limits
                        .max_compute_invocations_per_workgroup
                        .min(ctx.limits.max_compute_workgroup_size_x)
                ),
            });
        }
        let pipeline = ctx.compute_pipeline(
            "closed_loop",
            &shader_source_with(precision, workgroup),
            "main",
        )?;
        Ok(GpuEngine {
            ctx,
            precision,
            pipeline,
            steps_per_dispatch: 400,
            workgroup,
        })
    }

    /// Open the default adapter and build.
    pub fn open() -> Result<Self, GpuError> {
        Self::new(GpuContext::new()?)
    }

    fn to_bytes(&self, v: &[f64]) -> Vec<u8> {
        match self.precision {
            Precision::F64 => bytemuck::cast_slice(v).to_vec(),
            Precision::F32Compensated => {
                let f: Vec<f32> = v.iter().map(|x| *x as f32).collect();
                bytemuck::cast_slice(&f).to_vec()
            }
        }
    }

    fn real_size(&self) -> usize {
        if self.precision == Precision::F64 {
            8
        } else {
            4
        }
    }

    /// Runs per batch that fit the adapter's storage binding limit and dispatch limit.
    pub(crate) fn max_batch(&self) -> usize {
        let lim = self
            .ctx
            .limits
            .max_storage_buffer_binding_size
            .min(self.ctx.limits.max_buffer_size) as usize;
        let per_run = ns().max(PARAMS.len()) * self.real_size();
        let by_mem = (lim / per_run).max(1);
        let by_groups =
            self.ctx.limits.max_compute_workgroups_per_dimension as usize * self.workgroup as usize;
        by_mem.min(by_groups).min(1 << 20)
    }

    /// Fly `params` against `schedule`.
    pub fn run_batch(
        &self,
        schedule: &Schedule,
        nominal: &Vehicle,
        params: &[RunParams],
        s: &SimSettings,
    ) -> Result<Vec<RunResult>, GpuError> {
        schedule.validate().map_err(GpuError::Input)?;
        if s.law.no_outer_loop {
            return Err(GpuError::Readback(
                "the no-outer-loop diagnostic runs on the CPU only".into(),
            ));
        }
        let mut out = Vec::with_capacity(params.len());
        for chunk in params.chunks(self.max_batch()) {
            out.extend(self.run_chunk(schedule, nominal, chunk, s)?);
        }
        Ok(out)
    }

    fn globals(
        &self,
        schedule: &Schedule,
        nominal: &Vehicle,
        s: &SimSettings,
    ) -> (Vec<f64>, Vec<f64>) {
        let mut sched = Vec::new();
        let mut g = vec![0.0; GLOBALS.len()];
        // Each stage's node masses, then its intervals' cells as the CPU's cursor reads them
        // (guidance::schedule::StageSchedule::cells; the shader reads G_SCHED_OFF1 + 2 (stage
        // - 1) and G_SCHED_N1 + 2 (stage - 1)).
        for st in &schedule.stages {
            let k = st.stage.index();
            let (off, n) = (sched.len(), st.len());
            sched.extend_from_slice(st.mass());
            sched.extend(st.cells().flatten());
            g[gi("G_SCHED_OFF1") + 2 * k] = off as f64;
            g[gi("G_SCHED_N1") + 2 * k] = n as f64;
        }
        g[gi("G_DT")] = s.dt;
        g[gi("G_T_MAX")] = crate::sim::flight::Goal::of(nominal.def).time_limit(s);
        g[gi("G_GIMBAL_LIMIT")] = if s.gimbal_limit.is_finite() {
            s.gimbal_limit
        } else {
            NO_GIMBAL_LIMIT
        };
        g[gi("G_SAT_ALLOWANCE")] = s.saturation_allowance;
        g[gi("G_TAU_P")] = schedule.tau_p;
        g[gi("G_A_F")] = nominal.def.target_orbit().a;
        let planet = &nominal.def.planet;
        g[gi("G_RE")] = planet.radius;
        g[gi("G_G0")] = planet.g0;
        g[gi("G_MU")] = planet.mu;
        // No burnout mass: a mass no run reaches (the buffer holds finite numbers).
        g[gi("G_M_EMPTY")] = nominal.def.empty_mass().max(-1e30);
        g[gi("G_PITCH_RATE_REF")] = if s.law.pitch_rate_reference { 1.0 } else { 0.0 };
        g[gi("G_ATTITUDE_LIMIT")] = if s.law.unlimited_attitude {
            NO_GIMBAL_LIMIT
        } else {
            g[gi("G_GIMBAL_LIMIT")]
        };
        g[gi("G_CL")] = nominal.cl_scale;
        g[gi("G_CD")] = nominal.cd_scale;
        g[gi("G_CM")] = nominal.cm_scale;
        g[gi("G_DENSITY")] = nominal.density_scale;
        g[gi("G_MOMENT_ARM")] = nominal.moment_arm;
        g[gi("G_TVAC")] = nominal.thrust_scale;
        g[gi("G_EV")] = nominal.exhaust_velocity_scale;
        g[gi("G_IYY")] = nominal.iyy_scale;
        let c = &s.step;
        g[gi("G_STEP_ADAPTIVE")] = if c.mode == crate::sim::StepMode::Adaptive {
            1.0
        } else {
            0.0
        };
        g[gi("G_STIFF")] = c.stiffness_factor;
        g[gi("G_RTOL")] = c.rtol;
        for (i, a) in c.atol.iter().enumerate() {
            g[gi("G_ATOL_0") + i] = *a;
        }
        g[gi("G_MIN_STEP")] = c.min_step;
        g[gi("G_N_SEP")] = schedule.separations.len() as f64;
        for (k, [mass, dropped]) in schedule.separations.iter().enumerate() {
            g[gi("G_SEP1_MASS") + 2 * k] = *mass;
            g[gi("G_SEP1_DROPPED") + 2 * k] = *dropped;
        }
        g[gi("G_MAX_STEPS")] = c.max_steps as f64;
        g[gi("G_LAND_ON_NODES")] = if c.land_on_nodes { 1.0 } else { 0.0 };
        g[gi("G_GIMBAL_KINKS")] = if c.gimbal_kinks { 1.0 } else { 0.0 };
        g[gi("G_DENSE_PEAKS")] = if c.dense_peaks { 1.0 } else { 0.0 };
        // The wind profile: its scalars, and the table appended after the named globals.
        let w = &s.wind;
        g[gi("G_JET_PEAK")] = w.jet_peak_mps;
        g[gi("G_JET_ALT")] = w.jet_alt_km;
        g[gi("G_JET_FWHM")] = w.jet_fwhm_km;
        g[gi("G_GUST_AMP")] = w.gust_amplitude_mps;
        g[gi("G_GUST_ALT")] = w.gust_alt_km;
        g[gi("G_GUST_THICK")] = w.gust_thickness_km;
        // The vehicle's tables, each as its knots and then its cells as the Rust table lays
        // them out (the numbers the shaders' cell readers hand to the generated lookups): the
        // atmosphere's (model::atmosphere_table), if it has one; the aerodynamic tables
        // (model::aero_table: Mach and alpha knot counts, then the knots); the pitch-inertia
        // tables (model::pitch_inertia: the knot count, then the masses); then every stage's
        // data, which say where their tables are.
        if let Some(t) = nominal.def.atmosphere.table() {
            g[gi("G_ATM_N")] = t.h_km.len() as f64;
            g[gi("G_ATM_OFF")] = g.len() as f64;
            g.extend_from_slice(&t.h_km);
            g.extend(t.cells().flatten());
        }
        let mut table_offsets = super::prelude::TableOffsets::default();
        for t in &nominal.def.aero.tables {
            table_offsets.aero.push(g.len() as f64);
            g.extend([t.mach.len() as f64, t.alpha_deg.len() as f64]);
            g.extend_from_slice(&t.mach);
            g.extend_from_slice(&t.alpha_deg);
            g.extend(t.cells().flatten().copied());
        }
        for t in &nominal.def.inertia.tables {
            table_offsets.inertia.push(g.len() as f64);
            g.push(t.mass_kg.len() as f64);
            g.extend_from_slice(&t.mass_kg);
            g.extend(t.cells().flatten());
        }
        let block = super::prelude::stages_values(nominal.def, &table_offsets);
        let first = gi("G_S1_ENGINES");
        g[first..first + block.len()].copy_from_slice(&block);
        g[gi("G_WIND_N")] = w.table_len as f64;
        g[gi("G_WIND_OFF")] = g.len() as f64;
        g.extend_from_slice(&w.table_alt_km[..w.table_len]);
        g.extend_from_slice(&w.table_mps[..w.table_len]);
        (g, sched)
    }

    fn run_chunk(
        &self,
        schedule: &Schedule,
        nominal: &Vehicle,
        params: &[RunParams],
        s: &SimSettings,
    ) -> Result<Vec<RunResult>, GpuError> {
        let dev = &self.ctx.device;
        let n = params.len();
        let (g, sched) = self.globals(schedule, nominal, s);
        let (pv, sv) = initial_state(schedule, nominal, params, s);
        let nsv = ns();
        let storage = |label: &str, data: &[f64], rw: bool| {
            let usage = if rw {
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC
            } else {
                wgpu::BufferUsages::STORAGE
            };
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: &self.to_bytes(data),
                usage,
            })
        };
        // Parameters and state uploaded field by field (structure of arrays: field f of run i
        // at f * n + i).
        let buffers = Buffers {
            globals: storage("globals", &g, false),
            schedule: storage("schedule", &sched, false),
            params: storage("params", &transpose(&pv, n, PARAMS.len()), false),
            state: storage("state", &transpose(&sv, n, nsv), true),
            counter: dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some("active"),
                size: 4,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
        };
        self.dispatch_until_done(&buffers, n, s)?;
        let raw = match self.precision {
            Precision::F64 => self.ctx.read_buffer::<f64>(&buffers.state, n * nsv)?,
            Precision::F32Compensated => self
                .ctx
                .read_buffer::<f32>(&buffers.state, n * nsv)?
                .into_iter()
                .map(f64::from)
                .collect(),
        };
        let raw = transpose(&raw, nsv, n);
        Ok((0..n)
            .map(|i| result_from_state(&nominal.def.planet, &raw[i * nsv..(i + 1) * nsv]))
            .collect())
    }

    /// Dispatch the closed loop over `n` runs in rounds until none is flying: the first round
    /// covers t_max at dt (the nominal's step count), each later one 4 more dispatches; the
    /// counter, cleared before a round's last dispatch, then holds the runs still flying. Every
    /// run ends within its step budget, so the rounds end; the cap is a second guard.
    fn dispatch_until_done(&self, b: &Buffers, n: usize, s: &SimSettings) -> Result<(), GpuError> {
        let dev = &self.ctx.device;
        let disp = DispatchGpu {
            count: n as u32,
            steps: self.steps_per_dispatch,
            first: 0,
            total: n as u32,
        };
        let ubuf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("dispatch"),
            contents: bytemuck::bytes_of(&disp),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let entries: Vec<wgpu::BindGroupEntry> = [
            &ubuf,
            &b.globals,
            &b.schedule,
            &b.params,
            &b.state,
            &b.counter,
        ]
        .iter()
        .enumerate()
        .map(|(i, buf)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: buf.as_entire_binding(),
        })
        .collect();
        let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("closed_loop"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        let groups = (n as u32).div_ceil(self.workgroup);
        let spd = self.steps_per_dispatch;
        let first_round = ((s.t_max / s.dt).ceil() as u32 + 8).div_ceil(spd);
        let cap = first_round + s.step.max_steps.div_ceil(spd) + 2;
        let mut done = 0u32;
        let mut round = first_round;
        loop {
            let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("closed_loop"),
            });
            for k in 0..round {
                if k + 1 == round {
                    enc.clear_buffer(&b.counter, 0, None);
                }
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("closed_loop"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &bind, &[]);
                pass.dispatch_workgroups(groups, 1, 1);
            }
            self.ctx.queue.submit([enc.finish()]);
            done += round;
            let flying = self.ctx.read_buffer::<u32>(&b.counter, 1)?[0];
            if flying == 0 || done >= cap {
                return Ok(());
            }
            round = 4;
        }
    }
}

/// The buffers of one chunk (bindings 1 to 5 of the shader; 0 is the dispatch uniform).
struct Buffers {
    globals: wgpu::Buffer,
    schedule: wgpu::Buffer,
    params: wgpu::Buffer,
    state: wgpu::Buffer,
    counter: wgpu::Buffer,
}

/// Every run's packed parameters (PARAMS order) and its state at lift-off (STATE layout), run
/// by run.
fn initial_state(
    schedule: &Schedule,
    nominal: &Vehicle,
    params: &[RunParams],
    s: &SimSettings,
) -> (Vec<f64>, Vec<f64>) {
    let n = params.len();
    let mut pv = Vec::with_capacity(n * PARAMS.len());
    let nsv = ns();
    let mut sv = vec![0.0; n * nsv];
    // The maxima's and samples' values before the first sample, at their offsets.
    let start_values = Peaks::START
        .named()
        .into_iter()
        .chain(Samples::START.named());
    let maxima_start: Vec<(usize, f64)> = maxima_slots()
        .iter()
        .zip(start_values)
        .map(|((_, slot), (_, v))| (offset(slot), v))
        .collect();
    let separation_start: Vec<usize> = separation_offsets()
        .iter()
        .flat_map(|s| s.named().into_iter().map(|(_, o)| o))
        .collect();
    for (i, p) in params.iter().enumerate() {
        pv.extend(PARAMS.iter().map(|(_, get)| get(p)));
        let (t_stage, t_switch) = crate::sim::run::event_times(
            &p.vehicle(nominal),
            p.m0,
            &schedule.separations,
            s.alpha_switch_fraction,
        );
        // No separation (one stage) or no switch: a time no run reaches (the buffer holds
        // finite numbers).
        let (t_stage, t_switch) = (t_stage.min(NO_EVENT), t_switch.min(NO_EVENT));
        let b = i * nsv;
        let x = [p.r0, 0.0, p.v0, p.gamma0, p.m0, p.theta0, p.q0];
        sv[b + offset("S_X")..b + offset("S_X") + 7].copy_from_slice(&x);
        sv[b + offset("S_STAGE")] = 1.0;
        sv[b + offset("S_STATUS")] = -1.0;
        sv[b + offset("S_T_STAGE")] = t_stage;
        sv[b + offset("S_T_NEXT")] = t_stage;
        sv[b + offset("S_T_SWITCH")] = t_switch;
        // A separation the run does not reach reports NaN, as on the CPU.
        for o in &separation_start {
            sv[b + o] = f64::NAN;
        }
        for (o, v) in &maxima_start {
            sv[b + o] = *v;
        }
    }
    (pv, sv)
}

/// `rows` x `cols` row-major to `cols` x `rows` row-major (run-major to field-major and back).
fn transpose(v: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    let mut out = vec![0.0; v.len()];
    for r in 0..rows {
        for c in 0..cols {
            out[c * rows + r] = v[r * cols + c];
        }
    }
    out
}

fn result_from_state(planet: &crate::model::definition::Planet, st: &[f64]) -> RunResult {
    let o = |n: &str| st[offset(n)];
    let xo = offset("S_X");
    let co = offset("S_C");
    // The value is anchor + deviation (the deviation is 0 in f64 mode).
    let x: [f64; 7] = std::array::from_fn(|i| st[xo + i] + st[co + i]);
    let status = if o("S_STATUS") < 0.0 {
        Status::TimeLimit
    } else {
        Status::from_code(o("S_STATUS") as u32)
    };
    let el = OrbitElements::from_state(planet, x[0], x[2], x[3]);
    RunResult {
        status,
        t_f: o("S_T") + o("S_TC"),
        m_f: x[4],
        x_f: x,
        a: el.a,
        e: el.e,
        perigee_alt: el.perigee_alt,
        apogee_alt: el.apogee_alt,
        peaks: peak_offsets().map_fields(|o| st[o]),
        separations: std::array::from_fn(|k| separation_offsets()[k].map_fields(|o| st[o])),
        // A one-stage vehicle never separates: NaN, as on the CPU.
        t_stage: if o("S_T_STAGE") < NO_EVENT * 0.5 {
            o("S_T_STAGE")
        } else {
            f64::NAN
        },
        saturated_time: o("S_SAT"),
        steps: o("S_STEPS") as u32,
        rejected_steps: o("S_REJECTED") as u32,
        rhs_evaluations: o("S_RHS") as u64,
        max_error_norm: o("S_MAX_ERR"),
    }
}
