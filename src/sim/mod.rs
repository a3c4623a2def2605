//! Closed-loop flight on the CPU (paper ch. 7): the 7-state vehicle (eq. 2.1) flown by the
//! combined law (guidance::law) with fixed-step RK4, events handled exactly: staging and the
//! alpha switch at their mass thresholds (a step lands on each: the mass flow is constant),
//! the end where a reaches a_f (located within the last step by secant iteration on the step
//! length). This is the CPU fallback of every campaign and the yardstick of the GPU path.

pub mod backend;
pub mod check;

use crate::dynamics::full_rhs_with_forces;
use crate::guidance::law::{command, LawOptions};
use crate::guidance::schedule::Schedule;
use crate::model::constants::{ALPHA_SWITCH_FRACTION, RE};
use crate::model::{initial_state, orbit, OrbitElements, Stage, Vehicle};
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
        }
    }
}

impl RunParams {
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
    /// A state became NaN or infinite.
    NonFinite,
}

impl Status {
    pub fn code(self) -> u32 {
        match self {
            Status::Ok => 0,
            Status::TimeLimit => 1,
            Status::Crashed => 2,
            Status::GimbalSaturated => 3,
            Status::NonFinite => 4,
        }
    }
    pub fn from_code(c: u32) -> Status {
        match c {
            0 => Status::Ok,
            1 => Status::TimeLimit,
            2 => Status::Crashed,
            3 => Status::GimbalSaturated,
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
        }
    }
}

/// Settings of the closed-loop integration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimSettings {
    /// RK4 step \[s\]. 0.2 s: halving it changes perigee and apogee by < 1 m and m_f by
    /// < 0.2 kg on the paper's cases, Iyy / 10 included (tests/closed_loop.rs).
    pub dt: f64,
    /// No orbit by this time: status time_limit \[s\].
    pub t_max: f64,
    /// Gimbal command limit \[rad\]; the command is clamped there.
    pub gimbal_limit: f64,
    /// Total time the command may sit at the limit before the run is flagged \[s\].
    pub saturation_allowance: f64,
    /// Fraction of the stage-1 propellant (m0 - m_s) burnt when the alpha constraint switches
    /// the commanded pitch to gamma (paper 7.4, MODEL.md: 0.95).
    #[serde(default = "default_switch_fraction")]
    pub alpha_switch_fraction: f64,
    pub law: LawOptions,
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
    pub max_abs_alpha: f64,
    pub max_abs_beta: f64,
    pub max_abs_q: f64,
    pub alpha_at_staging: f64,
    pub q_at_staging: f64,
    pub t_stage: f64,
    pub saturated_time: f64,
}

/// One row of a run's time history.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct HistoryRow {
    pub t: f64,
    pub stage: u8,
    pub x: [f64; 7],
    pub alpha: f64,
    pub beta: f64,
    pub theta_cmd: f64,
    pub qbar: f64,
    pub a: f64,
    pub e: f64,
}

/// The vehicle's state derivative under the law, with the (clamped) gimbal and theta_cmd.
#[inline]
pub(crate) fn closed_loop_rhs(veh: &Vehicle, sched: &Schedule, stage: Stage, x: &[f64; 7], switch: bool, s: &SimSettings) -> ([f64; 7], f64, f64) {
    let (d, beta, theta_cmd, _) = closed_loop_rhs_with_qbar(veh, sched, stage, x, switch, s);
    (d, beta, theta_cmd)
}

/// `closed_loop_rhs`, also returning the dynamic pressure it used.
#[inline]
fn closed_loop_rhs_with_qbar(veh: &Vehicle, sched: &Schedule, stage: Stage, x: &[f64; 7], switch: bool, s: &SimSettings) -> ([f64; 7], f64, f64, f64) {
    let c = command(sched, stage, x, switch, &s.law);
    let beta = c.beta.clamp(-s.gimbal_limit, s.gimbal_limit);
    let (d, f) = full_rhs_with_forces(veh, stage, x, beta);
    (d, beta, c.theta_cmd, f.qbar)
}

/// One RK4 step from `x`, whose derivative `k1` the caller already has (it is the one the
/// step's bookkeeping computed at `x`).
#[allow(clippy::too_many_arguments)]
fn rk4(veh: &Vehicle, sched: &Schedule, stage: Stage, x: &[f64; 7], k1: &[f64; 7], switch: bool, s: &SimSettings, h: f64) -> [f64; 7] {
    let f = |x: &[f64; 7]| closed_loop_rhs(veh, sched, stage, x, switch, s).0;
    let k1 = *k1;
    let a = |k: &[f64; 7], c: f64| std::array::from_fn::<f64, 7, _>(|i| x[i] + c * k[i]);
    let k2 = f(&a(&k1, 0.5 * h));
    let k3 = f(&a(&k2, 0.5 * h));
    let k4 = f(&a(&k3, h));
    std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// The target semi-major axis the runs fly to.
pub fn target_a() -> f64 {
    orbit::target().a
}

/// Fly one run. `nominal` is the vehicle the schedule was built for; `history` collects
/// every step when given.
pub fn fly(sched: &Schedule, nominal: &Vehicle, p: &RunParams, s: &SimSettings, mut history: Option<&mut Vec<HistoryRow>>) -> RunResult {
    let veh = p.vehicle(nominal);
    let a_f = target_a();
    let stage_mass = crate::model::constants::M_STAGE_MINUS;
    let mdot1 = veh.mass_flow(Stage::One);
    let t_stage = (p.m0 - stage_mass) / mdot1;
    // 95% (by default) of the stage-1 propellant (m0 - m_s) burnt.
    let t_switch = s.alpha_switch_fraction * (p.m0 - stage_mass) / mdot1;
    let mut x = [p.r0, 0.0, p.v0, p.gamma0, p.m0, p.theta0, p.q0];
    let mut t = 0.0;
    let mut stage = Stage::One;
    let mut res = RunResult {
        status: Status::Ok,
        t_f: f64::NAN,
        m_f: f64::NAN,
        x_f: [f64::NAN; 7],
        a: f64::NAN,
        e: f64::NAN,
        perigee_alt: f64::NAN,
        apogee_alt: f64::NAN,
        max_qbar: 0.0,
        max_abs_alpha: 0.0,
        max_abs_beta: 0.0,
        max_abs_q: 0.0,
        alpha_at_staging: f64::NAN,
        q_at_staging: f64::NAN,
        t_stage,
        saturated_time: 0.0,
    };
    let switch_active = |t: f64, stage: Stage| p.alpha_constraint && stage == Stage::One && t >= t_switch - 1e-9;
    // Bookkeeping at a state: maxima and history. Returns the gimbal and the derivative at
    // that state, which is the next step's k1 (same stage, same switch state).
    let record = |t: f64, x: &[f64; 7], stage: Stage, res: &mut RunResult, hist: &mut Option<&mut Vec<HistoryRow>>| {
        let sw = switch_active(t, stage);
        let (d, beta, theta_cmd, qbar) = closed_loop_rhs_with_qbar(&veh, sched, stage, x, sw, s);
        let alpha = x[5] - x[3];
        res.max_qbar = res.max_qbar.max(qbar);
        res.max_abs_alpha = res.max_abs_alpha.max(alpha.abs());
        res.max_abs_beta = res.max_abs_beta.max(beta.abs());
        res.max_abs_q = res.max_abs_q.max(x[6].abs());
        if let Some(h) = hist.as_deref_mut() {
            let el = OrbitElements::from_state(x[0], x[2], x[3]);
            h.push(HistoryRow { t, stage: stage.number(), x: *x, alpha, beta, theta_cmd, qbar, a: el.a, e: el.e });
        }
        (beta, d)
    };
    let (_, mut k1) = record(t, &x, stage, &mut res, &mut history);
    loop {
        // Next event time in this stage (staging, alpha switch), so a step lands on it.
        let mut h = s.dt;
        let mut event = None;
        if stage == Stage::One {
            if p.alpha_constraint && t < t_switch - 1e-12 && t + h >= t_switch - 1e-12 {
                h = t_switch - t;
                event = Some("switch");
            }
            if t + h >= t_stage - 1e-12 {
                h = t_stage - t;
                event = Some("stage");
            }
        }
        let sw = switch_active(t, stage);
        let xn = rk4(&veh, sched, stage, &x, &k1, sw, s, h);
        if !xn.iter().all(|v| v.is_finite()) {
            res.status = Status::NonFinite;
            break;
        }
        // The end: a crosses a_f during this step (a grows monotonically under thrust).
        let a_now = orbit::semi_major_axis(x[0], x[2]);
        let a_next = orbit::semi_major_axis(xn[0], xn[2]);
        if stage == Stage::Two && a_next.is_finite() && a_next > 0.0 && a_next >= a_f {
            // Secant on the step length for a(h*) = a_f.
            let (mut h0, mut f0) = (0.0, a_now - a_f);
            let (mut h1, mut f1) = (h, a_next - a_f);
            let mut xe = xn;
            for _ in 0..30 {
                let hm = if (f1 - f0).abs() > 0.0 { h1 - f1 * (h1 - h0) / (f1 - f0) } else { 0.5 * (h0 + h1) };
                let hm = hm.clamp(0.0, h);
                xe = rk4(&veh, sched, stage, &x, &k1, false, s, hm);
                let fm = orbit::semi_major_axis(xe[0], xe[2]) - a_f;
                h0 = h1;
                f0 = f1;
                h1 = hm;
                f1 = fm;
                if (h1 - h0).abs() < 1e-6 || fm.abs() < 1e-6 {
                    break;
                }
            }
            t += h1;
            x = xe;
            record(t, &x, stage, &mut res, &mut history);
            break;
        }
        t += h;
        x = xn;
        if x[0] < RE {
            res.status = Status::Crashed;
            break;
        }
        let (beta, k) = record(t, &x, stage, &mut res, &mut history);
        k1 = k;
        if beta.abs() >= s.gimbal_limit - 1e-12 {
            res.saturated_time += h;
        }
        if event == Some("stage") {
            res.alpha_at_staging = x[5] - x[3];
            res.q_at_staging = x[6];
            x[4] -= crate::model::constants::M_DROPPED_AT_STAGING;
            stage = Stage::Two;
            k1 = record(t, &x, stage, &mut res, &mut history).1;
        }
        if t >= s.t_max {
            res.status = Status::TimeLimit;
            break;
        }
    }
    if res.status == Status::Ok && res.saturated_time > s.saturation_allowance {
        res.status = Status::GimbalSaturated;
    }
    let el = OrbitElements::from_state(x[0], x[2], x[3]);
    res.t_f = t;
    res.m_f = x[4];
    res.x_f = x;
    res.a = el.a;
    res.e = el.e;
    res.perigee_alt = el.perigee_alt;
    res.apogee_alt = el.apogee_alt;
    res
}

/// Fly a batch in parallel (rayon), results in input order.
pub fn fly_batch(sched: &Schedule, nominal: &Vehicle, params: &[RunParams], s: &SimSettings) -> Vec<RunResult> {
    use rayon::prelude::*;
    params.par_iter().map(|p| fly(sched, nominal, p, s, None)).collect()
}

/// A deterministic set of mildly dispersed runs for throughput benchmarks (not a campaign:
/// campaigns sample from their spec).
pub fn bench_params(n: usize) -> Vec<RunParams> {
    let base = RunParams::default();
    (0..n)
        .map(|i| {
            // A low-discrepancy walk over +-1% in V0, gamma0 and the aerodynamic scales.
            let u = |k: u32| ((i as f64 + 0.5) * [0.618_033_988_7, 0.414_213_562_4, 0.732_050_807_6, 0.236_067_977_5][k as usize]).fract() * 2.0 - 1.0;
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
