//! One closed-loop run as the engines see it: its inputs (RunParams), the settings of its
//! integration (SimSettings), how it ended (Status) and its outputs (RunResult, HistoryRow),
//! and the few facts every engine derives from them (event times, the target).

use super::peaks::Peaks;
use super::separation::{AtSeparation, MAX_SEPARATIONS};
use super::step::{StepControl, StepMode};
use crate::guidance::law::LawOptions;
use crate::model::definition::GIMBAL_LIMIT_DEG;
use crate::model::{OrbitElements, Stage, Vehicle, VehicleDef};
use serde::{Deserialize, Serialize};

/// Everything one run can vary (the same set the GPU and campaigns use).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunParams {
    /// Initial state: radius \[m\], speed \[m/s\], flight-path angle \[rad\], pitch \[rad\],
    /// pitch rate \[rad/s\], mass \[kg\].
    pub r0: f64,
    pub v0: f64,
    pub gamma0: f64,
    pub theta0: f64,
    pub q0: f64,
    pub m0: f64,
    /// The true vehicle (scales against the nominal the gains were built for).
    pub iyy_scale: f64,
    pub cl_scale: f64,
    pub cd_scale: f64,
    pub cm_scale: f64,
    pub density_scale: f64,
    pub thrust_scale: f64,
    pub exhaust_velocity_scale: f64,
    pub alpha_constraint: bool,
    /// The run's wind dispersion (of the campaign's SimSettings::wind profile).
    pub wind: crate::model::wind::WindRun,
}

impl Default for RunParams {
    /// The paper's nominal run (initial state of paper 2.1, nominal vehicle, no constraint).
    fn default() -> Self {
        RunParams::nominal(VehicleDef::als())
    }
}

impl RunParams {
    /// The nominal run of the vehicle `def`: its hand-over state, every scale 1.
    pub fn nominal(def: &VehicleDef) -> Self {
        let x = def.initial_state();
        RunParams {
            r0: x[0],
            v0: x[2],
            gamma0: x[3],
            theta0: x[5],
            q0: x[6],
            m0: x[4],
            iyy_scale: 1.0,
            cl_scale: 1.0,
            cd_scale: 1.0,
            cm_scale: 1.0,
            density_scale: 1.0,
            thrust_scale: 1.0,
            exhaust_velocity_scale: 1.0,
            alpha_constraint: false,
            wind: crate::model::wind::WindRun::default(),
        }
    }
}

impl RunParams {
    /// Set C_L, C_D and C_M from their own factors and one tied aerodynamic factor on all
    /// three (the spec's aero_scale, `simulate --aero-scale`).
    pub(crate) fn set_aero(&mut self, cl: f64, cd: f64, cm: f64, aero: f64) {
        self.cl_scale = cl * aero;
        self.cd_scale = cd * aero;
        self.cm_scale = cm * aero;
    }

    /// The vehicle this run flies.
    pub fn vehicle(&self, nominal: &Vehicle) -> Vehicle {
        Vehicle {
            def: nominal.def,
            iyy_scale: nominal.iyy_scale * self.iyy_scale,
            cl_scale: nominal.cl_scale * self.cl_scale,
            cd_scale: nominal.cd_scale * self.cd_scale,
            cm_scale: nominal.cm_scale * self.cm_scale,
            density_scale: nominal.density_scale * self.density_scale,
            moment_arm: nominal.moment_arm,
            thrust_scale: nominal.thrust_scale * self.thrust_scale,
            exhaust_velocity_scale: nominal.exhaust_velocity_scale * self.exhaust_velocity_scale,
            wind: self.wind,
        }
    }
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Hash)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Reached a = a_f.
    Ok,
    /// No orbit by the time limit.
    TimeLimit,
    /// Fell below the surface.
    Crashed,
    /// The gimbal command exceeded the limit for longer than allowed.
    GimbalSaturated,
    /// A state became NaN or infinite (at the smallest step the control allows).
    NonFinite,
    /// The step control could not meet its error bound: at its smallest step, or within its
    /// step budget (StepControl::min_step, max_steps). The numbers of such a run are not
    /// trustworthy; no "ok" run is in this state.
    StepUnresolved,
    /// Not flown: a dispersed input fell outside its physical domain (negative density, a
    /// mass below the staging mass...; campaign::spec::domain).
    InvalidInput,
    /// The last stage burnt down to its burnout mass (the vehicle file's) before the orbit.
    PropellantExhausted,
    /// The flight left the stage's aerodynamic table (Mach or alpha beyond its knots) at a
    /// dynamic pressure at or above the table's `clamp_below_qbar_pa` (model::aero_table).
    OutOfTable,
}

impl Status {
    pub fn code(self) -> u32 {
        match self {
            Status::Ok => 0,
            Status::TimeLimit => 1,
            Status::Crashed => 2,
            Status::GimbalSaturated => 3,
            Status::NonFinite => 4,
            Status::StepUnresolved => 5,
            Status::InvalidInput => 6,
            Status::PropellantExhausted => 7,
            Status::OutOfTable => 8,
        }
    }
    pub(crate) fn from_code(c: u32) -> Status {
        match c {
            0 => Status::Ok,
            1 => Status::TimeLimit,
            2 => Status::Crashed,
            3 => Status::GimbalSaturated,
            5 => Status::StepUnresolved,
            6 => Status::InvalidInput,
            7 => Status::PropellantExhausted,
            8 => Status::OutOfTable,
            _ => Status::NonFinite,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::TimeLimit => "time_limit",
            Status::Crashed => "crashed",
            Status::GimbalSaturated => "gimbal_saturated",
            Status::NonFinite => "non_finite",
            Status::StepUnresolved => "step_unresolved",
            Status::InvalidInput => "invalid_input",
            Status::PropellantExhausted => "propellant_exhausted",
            Status::OutOfTable => "out_of_table",
        }
    }
}

/// Settings of the closed-loop integration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimSettings {
    /// Largest RK4 step \[s\] (the step control takes shorter ones where the pitch loop is
    /// fast, the error estimate asks, a node of the schedule or a gust is near;
    /// `StepMode::Fixed` takes exactly this). 2 s by default: the accuracy asked, not the cap,
    /// sets the steps (docs/performance.md, "Step economy").
    pub dt: f64,
    /// No orbit by this time: status time_limit \[s\].
    pub t_max: f64,
    /// Gimbal limit |beta| <= gimbal_limit \[rad\] (docs/model.md R9: the paper states none; 10 deg
    /// by default); the command is clamped there. `f64::INFINITY` for none.
    pub gimbal_limit: f64,
    /// Total time the command may sit at the limit before the run is flagged \[s\].
    pub saturation_allowance: f64,
    /// Fraction of the stage-1 propellant (m0 - m_s) burnt when the alpha constraint switches
    /// the commanded pitch to gamma (paper 7.4, docs/model.md: 0.95).
    #[serde(default = "default_switch_fraction")]
    pub alpha_switch_fraction: f64,
    pub law: LawOptions,
    /// How steps are chosen (step.rs).
    #[serde(default)]
    pub step: StepControl,
    /// The along-track wind profile the runs fly through (model::wind; still air by default).
    #[serde(default)]
    pub wind: crate::model::wind::WindProfile,
}

fn default_switch_fraction() -> f64 {
    VehicleDef::als().alpha_switch_fraction
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            dt: 2.0,
            t_max: 700.0,
            gimbal_limit: 10f64.to_radians(),
            saturation_allowance: 1.0,
            alpha_switch_fraction: VehicleDef::als().alpha_switch_fraction,
            law: LawOptions::default(),
            step: StepControl::default(),
            wind: crate::model::wind::WindProfile::default(),
        }
    }
}

/// One run's outputs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    pub status: Status,
    pub t_f: f64,
    pub m_f: f64,
    /// Terminal state (r, phi, V, gamma, m, theta, q).
    pub x_f: [f64; 7],
    pub a: f64,
    pub e: f64,
    pub perigee_alt: f64,
    pub apogee_alt: f64,
    /// The maxima (the registry's outputs, sim::peaks).
    #[serde(flatten)]
    pub peaks: Peaks<f64>,
    /// The record at each separation (sim::separation), the first first; NaN in every field
    /// of a separation the run did not reach (a one-stage vehicle has none).
    pub separations: [AtSeparation<f64>; MAX_SEPARATIONS],
    /// Time of the first separation \[s\] (NaN for a one-stage vehicle).
    pub t_stage: f64,
    /// Time with the command beyond the gimbal limit \[s\] (crossings located within a step
    /// by linear interpolation of the command).
    pub saturated_time: f64,
    /// Accepted and rejected steps.
    pub steps: u32,
    pub rejected_steps: u32,
    /// Right-hand-side evaluations the run took (sim::ordinary::Ordinary::rhs): the measure of
    /// its cost that does not depend on the machine.
    pub rhs_evaluations: u64,
    /// Largest error norm of an accepted step (step.rs): <= 1 under step control; in fixed
    /// mode a value above 1 says the fixed step did not resolve the run.
    pub max_error_norm: f64,
}

impl RunResult {
    /// A run about to start: no terminal values, no maxima yet; its first separation at
    /// `t_stage` (+inf, written NaN: a one-stage vehicle never separates).
    pub fn unfinished(t_stage: f64) -> Self {
        let t_stage = if t_stage.is_finite() {
            t_stage
        } else {
            f64::NAN
        };
        RunResult {
            status: Status::Ok,
            t_f: f64::NAN,
            m_f: f64::NAN,
            x_f: [f64::NAN; 7],
            a: f64::NAN,
            e: f64::NAN,
            perigee_alt: f64::NAN,
            apogee_alt: f64::NAN,
            peaks: Peaks::START,
            separations: [AtSeparation::NONE; MAX_SEPARATIONS],
            t_stage,
            saturated_time: 0.0,
            steps: 0,
            rejected_steps: 0,
            rhs_evaluations: 0,
            max_error_norm: 0.0,
        }
    }

    /// A run whose inputs lie outside their physical domain: not flown, nothing to report.
    pub fn invalid_input(
        veh: Vehicle,
        m0: f64,
        separations: &[[f64; 2]],
        alpha_switch_fraction: f64,
    ) -> Self {
        let t_stage = if veh.mass_flow(Stage::FIRST) > 0.0 {
            event_times(&veh, m0, separations, alpha_switch_fraction).0
        } else {
            f64::NAN
        };
        RunResult {
            status: Status::InvalidInput,
            peaks: Peaks::START.map(|_| f64::NAN),
            saturated_time: f64::NAN,
            max_error_norm: f64::NAN,
            ..RunResult::unfinished(t_stage)
        }
    }

    /// Angle of attack at the first separation \[rad\], where the alpha constraint holds
    /// (paper 7.4); NaN where there is none.
    pub fn alpha_at_staging(&self) -> f64 {
        self.separations[0].alpha
    }

    /// Pitch rate at the first separation \[rad/s\]; NaN where there is none.
    pub fn q_at_staging(&self) -> f64 {
        self.separations[0].q
    }

    /// Fill in the terminal values from the final time and state.
    pub fn finish(&mut self, planet: &crate::model::definition::Planet, t: f64, x: &[f64; 7]) {
        let el = OrbitElements::from_state(planet, x[0], x[2], x[3]);
        self.t_f = t;
        self.m_f = x[4];
        self.x_f = *x;
        self.a = el.a;
        self.e = el.e;
        self.perigee_alt = el.perigee_alt;
        self.apogee_alt = el.apogee_alt;
    }
}

/// One row of a run's time history.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct HistoryRow {
    pub t: f64,
    pub stage: u8,
    pub x: [f64; 7],
    pub alpha: f64,
    pub beta: f64,
    /// Commanded gimbal angle before the limit \[rad\].
    pub beta_cmd: f64,
    pub theta_cmd: f64,
    pub qbar: f64,
    pub a: f64,
    pub e: f64,
}

/// First-staging and alpha-switch times \[s\] of a run: the first stage's mass flow is
/// constant, so its separation mass (paper 2.1) and the switch point (a fraction of its
/// propellant burnt, paper 7.4) are reached at known times. A one-stage vehicle has neither
/// (both +inf): the alpha constraint is a staging constraint.
pub(crate) fn event_times(
    veh: &Vehicle,
    m0: f64,
    separations: &[[f64; 2]],
    alpha_switch_fraction: f64,
) -> (f64, f64) {
    let Some([stage_mass, _]) = separations.first() else {
        return (f64::INFINITY, f64::INFINITY);
    };
    let burn = m0 - stage_mass;
    let mdot1 = veh.mass_flow(Stage::FIRST);
    (burn / mdot1, alpha_switch_fraction * burn / mdot1)
}

/// The gimbal limit as outputs write it: degrees, or "none".
pub(crate) fn gimbal_limit_text(limit: f64) -> String {
    if limit.is_finite() {
        crate::output::human(limit.to_degrees())
    } else {
        "none".into()
    }
}

/// The gimbal limit for JSON outputs: degrees, or the string "none".
pub(crate) fn gimbal_limit_json(limit: f64) -> serde_json::Value {
    if limit.is_finite() {
        limit.to_degrees().into()
    } else {
        "none".into()
    }
}

/// Parse a gimbal limit given in degrees (0 < limit <= 90) or "none"; radians back
/// (infinity for none).
pub(crate) fn parse_gimbal_limit_deg(s: &str) -> Result<f64, String> {
    let t = s.trim();
    if t.eq_ignore_ascii_case("none") {
        return Ok(f64::INFINITY);
    }
    let v: f64 = t
        .parse()
        .map_err(|_| format!("gimbal limit: '{s}' is neither a number of degrees nor 'none'"))?;
    let v = GIMBAL_LIMIT_DEG
        .check(v)
        .map_err(|m| format!("gimbal limit: {m}; 'none' for no limit"))?;
    Ok(v.to_radians())
}

/// A deterministic set of mildly dispersed runs for throughput benchmarks (not a campaign:
/// campaigns sample from their spec).
pub(crate) fn bench_params(def: &VehicleDef, n: usize) -> Vec<RunParams> {
    let base = RunParams::nominal(def);
    (0..n)
        .map(|i| {
            // A low-discrepancy walk over +-1% in V0, gamma0 and the aerodynamic scales.
            let u = |k: u32| {
                ((i as f64 + 0.5)
                    * [
                        0.618_033_988_7,
                        0.414_213_562_4,
                        0.732_050_807_6,
                        0.236_067_977_5,
                    ][k as usize])
                    .fract()
                    * 2.0
                    - 1.0
            };
            let mut p = base;
            p.v0 *= 1.0 + 0.01 * u(0);
            p.gamma0 *= 1.0 + 0.01 * u(1);
            p.theta0 = p.gamma0;
            p.q0 = -p.v0 * p.gamma0.cos() / p.r0;
            p.cd_scale = 1.0 + 0.05 * u(2);
            p.iyy_scale = 1.0 + 0.05 * u(3);
            p
        })
        .collect()
}

/// One line saying how a run was integrated, for outputs' metadata.
pub(crate) fn describe(s: &SimSettings) -> String {
    let c = &s.step;
    match c.mode {
        StepMode::Adaptive => format!(
            "RK4, step <= {} s and <= {} / rho (pitch-mode bound), embedded error estimate h/6 (k4 \
                - k5) <= atol {:?} + rtol {} |x| (rejected steps retried), min step {} s, budget \
                {} steps; staging and alpha switch on exact steps{}; steps end on the schedule's \
                nodes where sigma < {} /s; steps within {} s of a staging \
                <= {} s (within {} / sigma, the pitch loop's damping, at most {} s: <= {} s), \
                within {} s of the end <= {} s; a gust crossed in at least {} steps; peaks {}; end at a = a_f by secant",
            s.dt,
            c.stiffness_factor,
            c.atol,
            c.rtol,
            c.min_step,
            c.max_steps,
            match (c.gimbal_kinks, c.land_on_nodes) {
                (true, true) => "; steps end at the gimbal limit's crossings and on the schedule's nodes",
                (true, false) => "; steps end at the gimbal limit's crossings",
                (false, true) => "; steps end on the schedule's nodes",
                (false, false) => "",
            },
            super::step::NODE_DAMPING,
            super::step::APPROACH_TIME,
            super::step::APPROACH_STEP,
            super::step::APPROACH_DAMPING,
            super::step::APPROACH_TIME_MAX,
            super::step::APPROACH_FAR_STEP,
            super::step::END_TIME,
            super::step::END_STEP,
            super::step::GUST_STEPS,
            if c.dense_peaks {
                "inside steps (parabola; max |q| cubic Hermite)"
            } else {
                "at step ends"
            }
        ),
        StepMode::Fixed => format!(
            "RK4 fixed step {} s (no step control), budget {} steps; \
            staging and alpha switch on exact steps; end at a = a_f by secant",
            s.dt, c.max_steps
        ),
    }
}
