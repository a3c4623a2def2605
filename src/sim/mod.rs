//! Closed-loop flight on the CPU (paper ch. 7): the 7-state vehicle (eq. 2.1) flown by the
//! combined law (guidance::law) with RK4 under step control (step.rs: at most dt, bounded by
//! the run's own pitch-mode speed, error-checked on every step), events handled exactly:
//! staging and the alpha switch at their mass thresholds (a step lands on each: the mass flow
//! is constant), the end where a reaches a_f (located within the last step by secant
//! iteration on the step length). This is the CPU fallback of every campaign and the
//! yardstick of the GPU path.

pub mod backend;
pub mod check;
pub(crate) mod closed_loop;
pub(crate) mod engine;
pub(crate) mod flight;
pub mod history;
pub mod lanes;
pub mod step;

use crate::guidance::law::LawOptions;
use crate::guidance::schedule::{Cursor, Schedule};
use crate::model::constants::ALPHA_SWITCH_FRACTION;
use crate::model::{initial_state, orbit, OrbitElements, Stage, Vehicle};
use crate::num::{Kernels, Lanes, Libm};
use closed_loop::{ClosedLoop, Eval, RunIn};
use serde::{Deserialize, Serialize};
pub use step::{StepControl, StepMode};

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
        let x = initial_state();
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
        }
    }
}

/// Settings of the closed-loop integration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimSettings {
    /// Largest RK4 step \[s\] (the step control takes shorter ones where the pitch loop is
    /// fast or the error estimate asks; `StepMode::Fixed` takes exactly this). 0.2 s: halving
    /// it changes perigee and apogee by < 0.3 mm and m_f by < 0.3 g on the paper's cases
    /// (tests/closed_loop.rs).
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
    ALPHA_SWITCH_FRACTION
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            dt: 0.2,
            t_max: 700.0,
            gimbal_limit: 10f64.to_radians(),
            saturation_allowance: 1.0,
            alpha_switch_fraction: ALPHA_SWITCH_FRACTION,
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
    pub max_qbar: f64,
    /// Largest qbar |alpha| \[Pa rad\]: the aerodynamic load indicator (normal force per unit
    /// C_N_alpha and area) read first by loads engineers; alpha air-relative.
    pub max_qbar_alpha: f64,
    /// When and at what altitude above Re \[s, m\] it occurred.
    pub t_max_qbar_alpha: f64,
    pub h_max_qbar_alpha: f64,
    /// Angle of attack at the run's maximum dynamic pressure \[rad\] (the condition design
    /// winds are checked at).
    pub alpha_at_max_qbar: f64,
    pub max_abs_alpha: f64,
    /// Largest gimbal angle flown (at most the limit) \[rad\].
    pub max_abs_beta: f64,
    /// Largest gimbal angle commanded, before the limit \[rad\].
    pub max_abs_beta_cmd: f64,
    pub max_abs_q: f64,
    /// Angle of attack and pitch rate at staging; NaN for a run that ended before it.
    pub alpha_at_staging: f64,
    pub q_at_staging: f64,
    pub t_stage: f64,
    /// Time with the command beyond the gimbal limit \[s\] (crossings located within a step
    /// by linear interpolation of the command).
    pub saturated_time: f64,
    /// Accepted and rejected steps.
    pub steps: u32,
    pub rejected_steps: u32,
    /// Largest error norm of an accepted step (step.rs): <= 1 under step control; in fixed
    /// mode a value above 1 says the fixed step did not resolve the run.
    pub max_error_norm: f64,
}

impl RunResult {
    /// A run about to start: no terminal values, no maxima yet.
    pub fn unfinished(t_stage: f64) -> Self {
        RunResult {
            status: Status::Ok,
            t_f: f64::NAN,
            m_f: f64::NAN,
            x_f: [f64::NAN; 7],
            a: f64::NAN,
            e: f64::NAN,
            perigee_alt: f64::NAN,
            apogee_alt: f64::NAN,
            max_qbar: 0.0,
            max_qbar_alpha: 0.0,
            t_max_qbar_alpha: f64::NAN,
            h_max_qbar_alpha: f64::NAN,
            alpha_at_max_qbar: f64::NAN,
            max_abs_alpha: 0.0,
            max_abs_beta: 0.0,
            max_abs_beta_cmd: 0.0,
            max_abs_q: 0.0,
            alpha_at_staging: f64::NAN,
            q_at_staging: f64::NAN,
            t_stage,
            saturated_time: 0.0,
            steps: 0,
            rejected_steps: 0,
            max_error_norm: 0.0,
        }
    }

    /// A run whose inputs lie outside their physical domain: not flown, nothing to report.
    pub fn invalid_input(
        veh: Vehicle,
        m0: f64,
        stage_mass: f64,
        alpha_switch_fraction: f64,
    ) -> Self {
        let t_stage = if veh.mass_flow(Stage::One) > 0.0 {
            event_times(&veh, m0, stage_mass, alpha_switch_fraction).0
        } else {
            f64::NAN
        };
        RunResult {
            status: Status::InvalidInput,
            max_qbar: f64::NAN,
            max_qbar_alpha: f64::NAN,
            t_max_qbar_alpha: f64::NAN,
            h_max_qbar_alpha: f64::NAN,
            alpha_at_max_qbar: f64::NAN,
            max_abs_alpha: f64::NAN,
            max_abs_beta: f64::NAN,
            max_abs_beta_cmd: f64::NAN,
            max_abs_q: f64::NAN,
            saturated_time: f64::NAN,
            max_error_norm: f64::NAN,
            ..RunResult::unfinished(t_stage)
        }
    }

    /// Fill in the terminal values from the final time and state.
    pub fn finish(&mut self, t: f64, x: &[f64; 7]) {
        let el = OrbitElements::from_state(x[0], x[2], x[3]);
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

/// One run evaluated alone, in lane 0 of the number R1 with the kernels K: f64 with libm (the
/// scalar path), or L<1> with the lane kernels (a lane engine's run at its events, which then
/// sees exactly the evaluation its lane would). Its inputs are kept while its stage and law
/// stay, its schedule cursor across evaluations.
pub(crate) struct OneRun<'a, R1: Lanes, K> {
    m: &'a ClosedLoop,
    veh: &'a Vehicle,
    input: Option<((Stage, bool), RunIn<R1>)>,
    cursor: Cursor<R1>,
    _kernels: std::marker::PhantomData<K>,
}

impl<'a, R1: Lanes, K: Kernels<R1>> OneRun<'a, R1, K> {
    pub fn new(m: &'a ClosedLoop, veh: &'a Vehicle) -> Self {
        OneRun {
            m,
            veh,
            input: None,
            cursor: Cursor::new(),
            _kernels: std::marker::PhantomData,
        }
    }

    /// The run's inputs in `stage` under the law `switch`.
    #[inline]
    fn input(&mut self, stage: Stage, switch: bool) -> RunIn<R1> {
        match self.input {
            Some((key, p)) if key == (stage, switch) => p,
            _ => {
                let p = RunIn::one(self.m, self.veh, stage, switch);
                self.input = Some(((stage, switch), p));
                p
            }
        }
    }
}

impl<R1: Lanes, K: Kernels<R1>> flight::Evaluator for OneRun<'_, R1, K> {
    #[inline]
    fn eval(&mut self, stage: Stage, x: &[f64; 7], switch: bool) -> Eval<f64> {
        let p = self.input(stage, switch);
        let xl = x.map(R1::splat);
        closed_loop::eval::<R1, K, true>(self.m, &p, &mut self.cursor, &xl).lane(0)
    }
    #[inline]
    fn rk4(
        &mut self,
        stage: Stage,
        x: &[f64; 7],
        k1: &[f64; 7],
        switch: bool,
        h: f64,
    ) -> ([f64; 7], [f64; 7]) {
        let p = self.input(stage, switch);
        let (xn, k4) = closed_loop::rk4::<R1, K>(
            self.m,
            &p,
            &mut self.cursor,
            &x.map(R1::splat),
            &k1.map(R1::splat),
            R1::splat(h),
        );
        (xn.map(|v| v.lane(0)), k4.map(|v| v.lane(0)))
    }
}

/// The vehicle's state derivative under the law, one run (f64, libm): for checking the closed
/// loop's integration (sim::check).
pub(crate) fn closed_loop_rhs(
    m: &ClosedLoop,
    veh: &Vehicle,
    stage: Stage,
    x: &[f64; 7],
    switch: bool,
) -> [f64; 7] {
    let p = RunIn::<f64>::one(m, veh, stage, switch);
    closed_loop::eval::<f64, Libm, false>(m, &p, &mut Cursor::new(), x).d
}

/// The target semi-major axis the runs fly to.
pub(crate) fn target_a() -> f64 {
    orbit::target().a
}

/// Fly one run on the scalar path (f64, libm). `nominal` is the vehicle the schedule was built
/// for; `history` collects every accepted step when given.
pub fn fly(
    sched: &Schedule,
    nominal: &Vehicle,
    p: &RunParams,
    s: &SimSettings,
    history: Option<&mut Vec<HistoryRow>>,
) -> RunResult {
    fly_in(&ClosedLoop::new(sched, s), sched, nominal, p, s, history)
}

/// `fly` with the closed loop's shared part built.
fn fly_in(
    m: &ClosedLoop,
    sched: &Schedule,
    nominal: &Vehicle,
    p: &RunParams,
    s: &SimSettings,
    history: Option<&mut Vec<HistoryRow>>,
) -> RunResult {
    let veh = p.vehicle(nominal);
    let mut ev = OneRun::<f64, Libm>::new(m, &veh);
    let mut f = flight::Flight::start(
        p,
        &veh,
        sched.stage_mass,
        sched.dropped_mass,
        s,
        &mut ev,
        history,
    );
    while f.plan(s) {
        let at = flight::attempt(&f, &mut ev, &s.step);
        if !f.complete(s, at, &mut ev) {
            break;
        }
    }
    f.finish(s)
}

/// Staging and alpha-switch times \[s\] of a run: the stage-1 mass flow is constant, so the
/// staging mass (paper 2.1) and the switch point (a fraction of the stage-1 propellant burnt,
/// paper 7.4) are reached at known times.
pub(crate) fn event_times(
    veh: &Vehicle,
    m0: f64,
    stage_mass: f64,
    alpha_switch_fraction: f64,
) -> (f64, f64) {
    let burn = m0 - stage_mass;
    let mdot1 = veh.mass_flow(Stage::One);
    (burn / mdot1, alpha_switch_fraction * burn / mdot1)
}
/// The gimbal limit as outputs write it: degrees, or "none".
pub(crate) fn gimbal_limit_text(limit: f64) -> String {
    if limit.is_finite() {
        format!("{}", limit.to_degrees())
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
    if !(v > 0.0 && v <= 90.0) {
        return Err(format!(
            "gimbal limit: {v} deg is outside (0, 90] (use 'none' for no limit)"
        ));
    }
    Ok(v.to_radians())
}

/// Fly a batch in parallel (rayon), results in input order.
pub fn fly_batch(
    sched: &Schedule,
    nominal: &Vehicle,
    params: &[RunParams],
    s: &SimSettings,
) -> Vec<RunResult> {
    use rayon::prelude::*;
    let m = ClosedLoop::new(sched, s);
    params
        .par_iter()
        .map(|p| fly_in(&m, sched, nominal, p, s, None))
        .collect()
}

/// A deterministic set of mildly dispersed runs for throughput benchmarks (not a campaign:
/// campaigns sample from their spec).
pub(crate) fn bench_params(n: usize) -> Vec<RunParams> {
    let base = RunParams::default();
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
