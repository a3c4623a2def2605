//! The closed loop's right-hand side over W lanes: the combined law (guidance::law, paper 7.1),
//! the forces (model::vehicle, Appendix A) and the equations of motion (dynamics, eq. 2.1),
//! with the step control's pitch-mode bound (sim/step.rs). A transcription of the scalar model
//! operation for operation, in the same order, so that with the `Libm` kernels it reproduces
//! `sim::eval` bit for bit (tested below); the engine flies it with the `Poly` kernels.

use super::math::Kernels;
use super::simd::{L, M};
use crate::guidance::law::LawOptions;
use crate::guidance::schedule::{Schedule, FIELDS};
use crate::model::constants::*;
use crate::model::wind::{WindProfile, WindRun};
use crate::model::{Stage, Vehicle};
use crate::sim::SimSettings;
use std::f64::consts::PI;

/// Values per schedule row (FIELDS, padded).
const ROW: usize = 16;

/// What every lane shares: the schedule as rows, the law's settings, the wind profile.
pub(crate) struct LaneModel {
    /// Node rows, stage 1 then stage 2, FIELDS order (mass first), ROW values each.
    rows: Vec<f64>,
    /// Per stage (index 0: stage 1, 1: stage 2): first row, node count, first mass, span of
    /// mass (first - last).
    stages: [(usize, usize, f64, f64); 2],
    tau_p: f64,
    gimbal_limit: f64,
    law: LawOptions,
    wind: WindProfile,
    /// Any run may meet wind (the profile is not still air).
    pub windy: bool,
}

impl LaneModel {
    pub fn new(sched: &Schedule, s: &SimSettings) -> Self {
        let mut rows = Vec::new();
        let mut stages = [(0, 0, 0.0, 0.0); 2];
        for (k, st) in [Stage::One, Stage::Two].into_iter().enumerate() {
            let Some(ss) = sched.stage(st) else { continue };
            let n = ss.len();
            stages[k] = (
                rows.len() / ROW,
                n,
                ss.mass()[0],
                ss.mass()[0] - ss.mass()[n - 1],
            );
            for i in 0..n {
                let mut r = [0.0; ROW];
                for (f, v) in r.iter_mut().enumerate().take(FIELDS.len()) {
                    *v = ss.columns[f][i];
                }
                rows.extend_from_slice(&r);
            }
        }
        LaneModel {
            rows,
            stages,
            tau_p: sched.tau_p,
            gimbal_limit: s.gimbal_limit,
            law: s.law,
            wind: s.wind,
            windy: !s.wind.is_still(),
        }
    }
}

/// What each lane's run brings: its vehicle in its current stage, its schedule stage, its law.
#[derive(Clone, Copy)]
pub(crate) struct LaneIn<const W: usize> {
    pub iyy_scale: L<W>,
    pub cl_scale: L<W>,
    /// Stage drag factor x C_D scale.
    pub cd_factor: L<W>,
    pub cm_scale: L<W>,
    pub cm_abs: L<W>,
    pub density_scale: L<W>,
    pub tvac: L<W>,
    pub engines: L<W>,
    pub mass_flow: L<W>,
    pub arm: L<W>,
    /// The schedule stage: first row, last interval (n - 2), first mass, mass span, n - 1.
    pub first_row: L<W>,
    pub last_interval: L<W>,
    pub m_first: L<W>,
    pub m_span: L<W>,
    pub intervals: L<W>,
    /// The commanded pitch is gamma (alpha constraint active).
    pub switch: M<W>,
    /// The run meets no wind at all (its gust shift is zero in a still profile).
    pub still: [bool; W],
    pub wind: [WindRun; W],
}

impl<const W: usize> LaneIn<W> {
    /// All lanes empty (any values: lanes without a run are evaluated and ignored).
    pub fn new(m: &LaneModel) -> Self {
        let one = L::splat(1.0);
        let (row, n, m0, span) = m.stages[1];
        LaneIn {
            iyy_scale: one,
            cl_scale: one,
            cd_factor: one,
            cm_scale: one,
            cm_abs: one,
            density_scale: one,
            tvac: one,
            engines: one,
            mass_flow: one,
            arm: one,
            first_row: L::splat(row as f64),
            last_interval: L::splat((n - 2) as f64),
            m_first: L::splat(m0),
            m_span: L::splat(span),
            intervals: L::splat((n - 1) as f64),
            switch: M::splat(false),
            still: [true; W],
            wind: [WindRun::default(); W],
        }
    }

    /// Put a run (its vehicle `veh`, in `stage`, law switched or not) in lane `j`.
    #[inline]
    pub fn set(&mut self, j: usize, m: &LaneModel, veh: &Vehicle, stage: Stage, switch: bool) {
        self.iyy_scale.0[j] = veh.iyy_scale;
        self.cl_scale.0[j] = veh.cl_scale;
        self.cd_factor.0[j] = stage.drag_factor() * veh.cd_scale;
        self.cm_scale.0[j] = veh.cm_scale;
        self.cm_abs.0[j] = veh.cm_scale.abs();
        self.density_scale.0[j] = veh.density_scale;
        self.tvac.0[j] = veh.tvac();
        self.engines.0[j] = stage.engines();
        self.mass_flow.0[j] = veh.mass_flow(stage);
        self.arm.0[j] = veh.moment_arm;
        let (row, n, m0, span) = m.stages[match stage {
            Stage::One => 0,
            Stage::Two => 1,
        }];
        self.first_row.0[j] = row as f64;
        self.last_interval.0[j] = (n - 2) as f64;
        self.m_first.0[j] = m0;
        self.m_span.0[j] = span;
        self.intervals.0[j] = (n - 1) as f64;
        self.switch.set(j, switch);
        self.still[j] = m.wind.is_still() && veh.wind.gust_amplitude_shift_mps == 0.0;
        self.wind[j] = veh.wind;
    }
}

/// One evaluation over the lanes (sim::Eval's fields).
#[derive(Clone, Copy)]
pub(crate) struct LaneEval<const W: usize> {
    pub d: [L<W>; 7],
    pub beta: L<W>,
    pub beta_cmd: L<W>,
    pub theta_cmd: L<W>,
    pub qbar: L<W>,
    pub alpha: L<W>,
    pub rho: L<W>,
}

impl<const W: usize> LaneEval<W> {
    /// Lane `j` as a scalar evaluation.
    #[inline(always)]
    pub fn lane(&self, j: usize) -> crate::sim::Eval {
        crate::sim::Eval {
            d: self.d.map(|v| v.0[j]),
            beta: self.beta.0[j],
            beta_cmd: self.beta_cmd.0[j],
            theta_cmd: self.theta_cmd.0[j],
            qbar: self.qbar.0[j],
            alpha: self.alpha.0[j],
            rho: self.rho.0[j],
        }
    }
}

/// Each lane's schedule interval, as last read: where its rows start, the mass at its start and
/// the mass step, the 14 values at its start and their steps to the next node. A lane's mass
/// moves by a fraction of an interval per step, so its rows are read again (and blended into
/// the registers) only when it enters another interval, about one evaluation in twenty.
#[derive(Clone, Copy)]
pub(crate) struct SchedCache<const W: usize> {
    /// The offset in LaneModel::rows of each lane's first row (NaN: none read yet).
    key: L<W>,
    m0: L<W>,
    dm: L<W>,
    lo: [L<W>; 14],
    step: [L<W>; 14],
}

impl<const W: usize> SchedCache<W> {
    /// Nothing read yet.
    pub fn new() -> Self {
        SchedCache {
            key: L::splat(f64::NAN),
            m0: L::splat(0.0),
            dm: L::splat(1.0),
            lo: [L::splat(0.0); 14],
            step: [L::splat(0.0); 14],
        }
    }
}

/// The schedule at each lane's mass (Schedule::at: linear in mass, extrapolated beyond the
/// ends; the interval index direct on the uniform grid; node i + w (node i+1 - node i)). Returns
/// the 14 values after mass in FIELDS order (r, V, gamma, theta, beta, k_btheta, k_bq, k_br,
/// k_bv, k_bgamma, k_thetar, k_thetav, k_thetagamma, q_ref).
#[inline(always)]
fn schedule_at<const W: usize>(
    m: &LaneModel,
    p: &LaneIn<W>,
    c: &mut SchedCache<W>,
    mass: L<W>,
) -> [L<W>; 14] {
    let u = (p.m_first - mass) / p.m_span * p.intervals;
    let uf = u.floor();
    // The interval (Schedule::at: 0 for NaN, else floor(u) within [0, n - 2]) and its first
    // value in the rows, lane-wise, in f64 (exact for these integers).
    let zero = L::splat(0.0);
    let i = u.is_nan().select(zero, uf.max(zero).min(p.last_interval));
    let at = (p.first_row + i) * ROW as f64;
    let stale = at.eq(c.key).not();
    if stale.any() {
        let mut idx = [0.0; W];
        for (i, v) in idx.iter_mut().enumerate() {
            *v = i as f64;
        }
        let lane_index = L(idx);
        for j in 0..W {
            if !stale.get(j) {
                continue;
            }
            // Blend the lane's new values in register-wide (a scalar store into a vector
            // that is then loaded whole would stall the load on every refresh).
            let k = at.0[j] as usize;
            let r0 = &m.rows[k..k + ROW];
            let r1 = &m.rows[k + ROW..k + 2 * ROW];
            let lane = lane_index.eq(L::splat(j as f64));
            c.m0 = lane.select(L::splat(r0[0]), c.m0);
            c.dm = lane.select(L::splat(r1[0] - r0[0]), c.dm);
            for f in 0..14 {
                c.lo[f] = lane.select(L::splat(r0[f + 1]), c.lo[f]);
                c.step[f] = lane.select(L::splat(r1[f + 1] - r0[f + 1]), c.step[f]);
            }
        }
        c.key = at;
    }
    let w = (mass - c.m0) / c.dm;
    let mut v = [L::splat(0.0); 14];
    for (f, vf) in v.iter_mut().enumerate() {
        *vf = c.lo[f] + w * c.step[f];
    }
    v
}

/// Spectral radius of [[0, 1], [a, -b]] (step::pair_spectral_radius).
#[inline(always)]
fn pair_radius<const W: usize>(a: L<W>, b: L<W>) -> L<W> {
    let disc = b * 0.25 * b + a;
    disc.ge(L::splat(0.0))
        .select(b.abs() * 0.5 + disc.sqrt(), (-a).sqrt())
}

/// Evaluate the law and the vehicle at `x` in every lane. `FULL`: also the pitch-mode bound
/// (the evaluations the step control reads); the RK4 stages skip it.
#[inline(always)]
pub(crate) fn eval<const W: usize, K: Kernels, const FULL: bool>(
    m: &LaneModel,
    p: &LaneIn<W>,
    cache: &mut SchedCache<W>,
    x: &[L<W>; 7],
) -> LaneEval<W> {
    let (r, v, gamma, mass, theta, q) = (x[0], x[2], x[3], x[4], x[5], x[6]);
    // The law (guidance::law::command).
    let s = schedule_at(m, p, cache, mass);
    let (dr, dv, dg) = if m.law.no_outer_loop {
        (L::splat(0.0), L::splat(0.0), L::splat(0.0))
    } else {
        (r - s[0], v - s[1], gamma - s[2])
    };
    let theta_cmd = p
        .switch
        .select(gamma, s[3] + s[10] * dr + s[11] * dv + s[12] * dg);
    let q_ref = if m.law.pitch_rate_reference {
        s[13]
    } else {
        L::splat(0.0)
    };
    let k_q = s[6] * m.tau_p;
    let beta_cmd =
        s[4] + s[7] * dr + s[8] * dv + s[9] * dg + s[5] * (theta - theta_cmd) + k_q * (q - q_ref);
    let beta = beta_cmd.clamp(-m.gimbal_limit, m.gimbal_limit);
    // The airflow (model::wind::airflow).
    let h_km = (r - RE) * 1e-3;
    let (sg, cg) = K::sin_cos(gamma);
    let (speed, delta, cos_d, sin_d) = if m.windy || !p.still.iter().all(|s| *s) {
        let mut w = L::splat(0.0);
        for j in 0..W {
            if !p.still[j] {
                w.0[j] = m.wind.at(h_km.0[j], &p.wind[j]);
            }
        }
        let ua = v - w * cg;
        let wa = w * sg;
        let va = (ua * ua + wa * wa).sqrt();
        let calm = w.eq(L::splat(0.0));
        let none = calm.or(va.gt(L::splat(1e-9)).not());
        (
            calm.select(v, va),
            none.select(L::splat(0.0), K::atan2(wa, ua)),
            none.select(L::splat(1.0), ua / va),
            none.select(L::splat(0.0), wa / va),
        )
    } else {
        (v, L::splat(0.0), L::splat(1.0), L::splat(0.0))
    };
    let alpha = theta - gamma;
    let alpha_aero = alpha - delta;
    // The forces (Vehicle::forces, Atmosphere::at, aero).
    let hs = h_km
        .gt(L::splat(SOUND_HOLD_KM))
        .select(L::splat(SOUND_HOLD_KM), h_km);
    let mut a = L::splat(SOUND_C[6]);
    for i in (0..6).rev() {
        a = a * hs + SOUND_C[i];
    }
    let sound = a * SOUND_A0;
    let poly = h_km * (RHO_A[0] + h_km * (RHO_A[1] + h_km * (RHO_A[2] + h_km * RHO_A[3])));
    let alpha2 = -poly;
    let alpha1 = -h_km * RHO_B[1] - RHO_B[0] + K::exp(alpha2) * RHO_B[0];
    let density_atm = K::exp(alpha1) * RHO_B[2];
    let pressure_atm = density_atm * sound * sound / GAMMA_AIR;
    let density = density_atm * p.density_scale;
    let pressure = pressure_atm * p.density_scale;
    let mach = speed / sound;
    let qbar = density * speed * speed * 0.5;
    let a_d = alpha_aero * (180.0 / PI);
    let cl = (mach * CL_M + CL_0) * a_d * p.cl_scale;
    let d = CD0_D;
    let zs = K::atan((mach - d[4]) * d[3]) * d[2] + d[1];
    let dm = mach - d[7];
    let bump = K::exp(dm * dm * d[6]) * d[5] + 1.0;
    let cd0 = zs * bump + d[0];
    let kk = mach * CDK_M + CDK_0;
    let cd = (cd0 + kk * a_d * a_d) * p.cd_factor;
    let pp = CM1_P;
    let cm1 = mach * a_d * pp[0] + a_d * pp[1] + mach * pp[2] + pp[3];
    let dmc = mach - CM2_MACH0;
    let width = -K::atan(dmc * CM2_M2) * (2.0 / PI) + CM2_M1;
    let cm2 = (a_d * CM2_E[0] + CM2_E[1]) * K::exp(-(dmc * dmc) * width / CM2_WN);
    let cm = (cm1 + cm2) * p.cm_scale;
    let qs = qbar * S_REF;
    let thrust = (-pressure * EXIT_AREA_PER_ENGINE + p.tvac) * p.engines;
    let lift = qs * cl;
    let drag = qs * cd;
    let moment = qs * cm * CBAR;
    // The equations of motion (dynamics::slow_rates_in, full_rhs_with_forces).
    let gx = r.recip() * RE;
    let g = gx * gx * G0;
    let ab = alpha + beta;
    let (sab, cab) = K::sin_cos(ab);
    let along = -drag * cos_d - lift * sin_d;
    let perp = lift * cos_d - drag * sin_d;
    let r_dot = v * sg;
    let phi_dot = v * cg / r;
    let v_dot = (thrust * cab + along) / mass - g * sg;
    let gamma_dot = (thrust * sab + perp) / (mass * v) + (v / r - g / v) * cg;
    let m_dot = -p.mass_flow;
    let theta_dot = q + phi_dot;
    let iyy = (mass * (IYY_A / M_T) + IYY_B) * p.iyy_scale;
    let q_dot = (moment - thrust * p.arm * K::sin(beta)) / iyy;
    // The pitch-mode bound (sim::eval, step::pitch_mode_rate).
    let rho = if FULL {
        let (per_mach, constant) = crate::model::aero::moment_slope_bound_coefficients();
        let m_alpha =
            qbar * S_REF * CBAR * p.cm_abs * (mach.abs() * per_mach + constant) * (180.0 / PI);
        let tl = thrust.abs() * p.arm;
        let b = tl * k_q / iyy;
        let a_lo = (-m_alpha - tl * s[5]) / iyy;
        let a_hi = (m_alpha - tl * s[5]) / iyy;
        pair_radius(a_lo, b).max(pair_radius(a_hi, b))
    } else {
        L::splat(0.0)
    };
    LaneEval {
        d: [r_dot, phi_dot, v_dot, gamma_dot, m_dot, theta_dot, q_dot],
        beta,
        beta_cmd,
        theta_cmd,
        qbar,
        alpha: alpha_aero,
        rho,
    }
}

#[cfg(test)]
mod tests {
    use super::super::math::{Libm, Poly};
    use super::*;

    /// Random-ish states over the flight envelope, with and without the switch and wind.
    #[test]
    fn with_libm_kernels_the_lane_evaluation_is_sim_eval_bit_for_bit() {
        let sched = crate::sim::lanes::tests_support::schedule();
        let mut s = SimSettings::default();
        for windy in [false, true] {
            if windy {
                s.wind.jet_peak_mps = 40.0;
                s.wind.gust_amplitude_mps = 8.0;
            }
            let m = LaneModel::new(&sched, &s);
            let mut worst_poly = 0.0f64;
            for k in 0..400 {
                let f = |a: f64| ((k as f64 + 0.5) * a).fract();
                let stage = if k % 2 == 0 { Stage::One } else { Stage::Two };
                let veh = Vehicle {
                    iyy_scale: 0.5 + f(0.618),
                    cd_scale: 0.9 + 0.2 * f(0.414),
                    cm_scale: 0.8 + 0.4 * f(0.732),
                    wind: WindRun {
                        scale: 2.0 * f(0.236) - 1.0,
                        gust_alt_shift_km: 5.0 * f(0.1),
                        ..Default::default()
                    },
                    ..Vehicle::default()
                };
                let h = 1e3 + 2e5 * f(0.3181);
                let x = [
                    RE + h,
                    0.01,
                    150.0 + 7000.0 * f(0.5772),
                    1.4 * f(0.7077) - 0.05,
                    if stage == Stage::One {
                        1.0e6 + 5e5 * f(0.11)
                    } else {
                        2.0e5 + 4e5 * f(0.13)
                    },
                    1.4 * f(0.7077) - 0.05 + 0.05 * (f(0.9) - 0.5),
                    0.01 * (f(0.37) - 0.5),
                ];
                let switch = k % 3 == 0;
                let mut lin = LaneIn::<1>::new(&m);
                lin.set(0, &m, &veh, stage, switch);
                let xl: [L<1>; 7] = std::array::from_fn(|i| L([x[i]]));
                let got = eval::<1, Libm, true>(&m, &lin, &mut SchedCache::new(), &xl).lane(0);
                let want = crate::sim::eval(&veh, &sched, stage, &x, switch, &s);
                for i in 0..7 {
                    assert_eq!(
                        got.d[i].to_bits(),
                        want.d[i].to_bits(),
                        "d[{i}] at case {k}"
                    );
                }
                for (a, b, n) in [
                    (got.beta, want.beta, "beta"),
                    (got.beta_cmd, want.beta_cmd, "beta_cmd"),
                    (got.theta_cmd, want.theta_cmd, "theta_cmd"),
                    (got.qbar, want.qbar, "qbar"),
                    (got.alpha, want.alpha, "alpha"),
                    (got.rho, want.rho, "rho"),
                ] {
                    assert_eq!(a.to_bits(), b.to_bits(), "{n} at case {k}: {a} vs {b}");
                }
                let poly = eval::<1, Poly, true>(&m, &lin, &mut SchedCache::new(), &xl).lane(0);
                for i in 0..7 {
                    let rel = (poly.d[i] - want.d[i]).abs() / want.d[i].abs().max(1e-300);
                    worst_poly = worst_poly.max(rel);
                }
            }
            assert!(worst_poly < 1e-12, "Poly kernels: relative {worst_poly:e}");
        }
    }
}
