//! The closed loop's right-hand side (paper ch. 7), written once over the numbers of
//! crate::num: the combined law (guidance::law, paper 7.1) with the gimbal limit (docs/model.md
//! R9), the airflow in the run's wind (model::wind), the 7-state equations of motion
//! (dynamics, eq. 2.1) and the step control's pitch-mode bound (step.rs). One run is R = f64
//! with the platform's libm (the scalar path, `sim::fly`); W runs are R = L<W> with the lane
//! kernels (the lane engine); with libm in the lanes, lane j is the one-run evaluation bit for
//! bit.

use super::run::SimSettings;
use super::step;
use crate::dynamics::full_rates;
use crate::guidance::law::{command, LawOptions};
use crate::guidance::schedule::{Cursor, Schedule, ScheduleRows, StageIndex};
use crate::model::vehicle::iyy;
use crate::model::wind::{airflow, Air, WindProfile, WindRun};
use crate::model::{aero, Forces, Stage, StageVehicle, Vehicle, VehicleDef};
use crate::num::{lane_struct, Kernels, Lanes, Mask, Real};

/// What every run of a batch shares: the schedule as rows, the law's settings, the gimbal
/// limit, the wind profile, the vehicle's definition.
pub(crate) struct ClosedLoop {
    pub rows: ScheduleRows,
    /// The vehicle every run flies (its file; dispersions scale it per run).
    pub def: &'static VehicleDef,
    gimbal_limit: f64,
    law: LawOptions,
    wind: WindProfile,
    /// Any run may meet wind (the profile is not still air).
    windy: bool,
    /// Under step control steps may land on the schedule's nodes (StepControl::land_on_nodes,
    /// or a slowly damped loop: step::NODE_DAMPING): only then is the time to the next node
    /// worked out.
    node_times: bool,
}

impl ClosedLoop {
    pub fn new(sched: &Schedule, s: &SimSettings, def: &'static VehicleDef) -> Self {
        ClosedLoop {
            rows: ScheduleRows::new(sched),
            def,
            gimbal_limit: s.gimbal_limit,
            law: s.law,
            wind: s.wind,
            windy: !s.wind.is_still(),
            node_times: s.step.mode == super::StepMode::Adaptive,
        }
    }
}

/// What each run brings to its lane: its vehicle in its current stage, where that stage lies
/// in the schedule, its law (alpha switch), and its wind.
#[derive(Clone, Copy)]
pub(crate) struct RunIn<R: Lanes> {
    pub veh: StageVehicle<R>,
    pub ix: StageIndex<R>,
    /// The commanded pitch is gamma (the alpha constraint is active).
    pub switch: R::Mask,
    /// The run meets no wind at all (its gust shift is zero in a still profile).
    still: R::Mask,
    wind: R::Array<WindRun>,
}

impl<R: Lanes> RunIn<R> {
    /// Every lane empty (any values: lanes without a run are evaluated and ignored).
    pub fn new(m: &ClosedLoop) -> Self {
        let last = m.def.last_stage();
        let v = Vehicle::of(m.def).in_stage(last);
        RunIn {
            veh: StageVehicle::splat(&v),
            ix: StageIndex::splat(&m.rows.stage_index(last)),
            switch: <R::Mask as Mask>::splat(false),
            still: <R::Mask as Mask>::splat(true),
            wind: R::array(WindRun::default()),
        }
    }

    /// Lane `j` takes a run: its vehicle `veh` in `stage`, with the law switched or not.
    #[inline]
    pub fn set(&mut self, j: usize, m: &ClosedLoop, veh: &Vehicle, stage: Stage, switch: bool) {
        self.veh.set_lane(j, &veh.in_stage(stage));
        self.ix.set_lane(j, &m.rows.stage_index(stage));
        R::set_mask_lane(&mut self.switch, j, switch);
        let still = m.wind.is_still() && veh.wind.gust_amplitude_shift_mps == 0.0;
        R::set_mask_lane(&mut self.still, j, still);
        R::array_mut(&mut self.wind)[j] = veh.wind;
    }

    /// One run alone: lane 0 of a one-lane input.
    pub fn one(m: &ClosedLoop, veh: &Vehicle, stage: Stage, switch: bool) -> Self {
        let mut p = RunIn::new(m);
        p.set(0, m, veh, stage, switch);
        p
    }
}

lane_struct! {
    /// The law and the vehicle at one state: the derivative and what the bookkeeping and the
    /// step control read from the same evaluation.
    pub(crate) struct Eval<R> {
        pub d: [R; 7],
        /// Gimbal angle flown (the command clamped at the limit) \[rad\].
        pub beta: R,
        /// The commanded gimbal angle before the clamp \[rad\].
        pub beta_cmd: R,
        pub theta_cmd: R,
        pub qbar: R,
        /// The angle of attack the aerodynamics saw \[rad\]: theta - gamma in still air,
        /// against the air-relative velocity in wind.
        pub alpha: R,
        /// Pitch-mode speed bound rho \[1/s\] (step::pitch_mode); 0 where not asked for.
        pub rho: R,
        /// The pitch loop's least decay rate sigma \[1/s\] (step::pitch_mode); 0 where not
        /// asked for.
        pub sigma: R,
        /// Time to the schedule's next interior node \[s\] (where the law's slope in mass
        /// changes: StageIndex::next_node, reached at the constant mass flow); +inf where
        /// none is ahead or not asked for.
        pub to_node: R,
        /// 1 where the aerodynamics were outside the stage's table (Forces::outside), else 0.
        pub outside: R,
    }
}

impl<R: Lanes> Eval<R> {
    /// Lane-wise `if m { a } else { b }`, field by field.
    #[inline(always)]
    pub fn select(m: R::Mask, a: &Self, b: &Self) -> Self {
        let mut d = b.d;
        for (di, ai) in d.iter_mut().zip(&a.d) {
            *di = m.select(*ai, *di);
        }
        Eval {
            d,
            beta: m.select(a.beta, b.beta),
            beta_cmd: m.select(a.beta_cmd, b.beta_cmd),
            theta_cmd: m.select(a.theta_cmd, b.theta_cmd),
            qbar: m.select(a.qbar, b.qbar),
            alpha: m.select(a.alpha, b.alpha),
            rho: m.select(a.rho, b.rho),
            sigma: m.select(a.sigma, b.sigma),
            to_node: m.select(a.to_node, b.to_node),
            outside: m.select(a.outside, b.outside),
        }
    }
}

/// The airflow at `x` in every lane: the profile's wind at each run's altitude, still air
/// exactly where the run meets none. `sc` = (sin, cos) of gamma.
#[inline(always)]
fn air_at<R: Lanes, K: Kernels<R>>(m: &ClosedLoop, p: &RunIn<R>, x: &[R; 7], sc: (R, R)) -> Air<R> {
    if !(m.windy || p.still.not().any()) {
        return Air::still(x[2]);
    }
    let h_km = (x[0] - m.def.planet.radius) * 1e-3;
    let runs = R::array_ref(&p.wind);
    let w = R::from_fn(|j| {
        if R::mask_lane(p.still, j) {
            0.0
        } else {
            m.wind.at(h_km.lane(j), &runs[j])
        }
    });
    airflow::<R, K>(x[2], sc.0, sc.1, w)
}

/// Evaluate the law and the vehicle at `x` in every lane. `FULL`: also the pitch-mode bound
/// (the evaluations the step control reads); the inner RK4 stages skip it.
#[inline(always)]
pub(crate) fn eval<R: Lanes, K: Kernels<R>, const FULL: bool>(
    m: &ClosedLoop,
    p: &RunIn<R>,
    cursor: &mut Cursor<R>,
    x: &[R; 7],
) -> Eval<R> {
    let c = command(&m.rows, &p.ix, cursor, x, p.switch, &m.law, m.gimbal_limit);
    let beta = c.beta.clamp(-m.gimbal_limit, m.gimbal_limit);
    let sc = K::sin_cos(x[3]);
    let air = air_at::<R, K>(m, p, x, sc);
    let (d, f) = full_rates::<R, R, K>(&p.veh, x, sc, beta, &air);
    let (rho, sigma, to_node) = if FULL {
        let (rho, sigma) = pitch_mode_at(&p.veh, &f, iyy(&p.veh, x[4]), c.k_theta, c.k_q);
        // The mass falls at -d[4] > 0: the node's time ahead (-inf node: +inf).
        let to_node = if m.node_times {
            (x[4] - p.ix.next_node(x[4])) / (-d[4]).max(R::splat(f64::MIN_POSITIVE))
        } else {
            R::splat(f64::INFINITY)
        };
        (rho, sigma, to_node)
    } else {
        (R::splat(0.0), R::splat(0.0), R::splat(f64::INFINITY))
    };
    Eval {
        d,
        beta,
        beta_cmd: c.beta,
        theta_cmd: c.theta_cmd,
        qbar: f.qbar,
        alpha: f.alpha,
        rho,
        sigma,
        to_node,
        outside: f.outside,
    }
}

/// The pitch loop's speed bound rho and least decay rate sigma (step::pitch_mode) of the
/// vehicle `v` at the forces `f`, with pitch inertia `iyy` and the law's gains `k_theta` and
/// `k_q`: M_alpha bounded by qbar S cbar |C_M scale| |dC_M/d(a_d)| (180 / pi).
#[inline(always)]
pub(crate) fn pitch_mode_at<R: Real>(
    v: &StageVehicle<R>,
    f: &Forces<R>,
    iyy: R,
    k_theta: R,
    k_q: R,
) -> (R, R) {
    let m_alpha = f.qbar
        * v.s_ref
        * v.cbar
        * v.cm_scale.abs()
        * aero::moment_slope_bound(v.cm_slope_per_mach, v.cm_slope_0, f.mach)
        * (180.0 / std::f64::consts::PI);
    step::pitch_mode(f.thrust, v.arm, iyy, m_alpha, k_theta, k_q)
}

/// One RK4 step from `x`, whose derivative `k1` is known, with each lane's step `h`
/// (integrate::rk4_step_from): the new state and the last stage k4 (the error estimate reads
/// it, step.rs).
#[inline(always)]
pub(crate) fn rk4<R: Lanes, K: Kernels<R>>(
    m: &ClosedLoop,
    p: &RunIn<R>,
    cursor: &mut Cursor<R>,
    x: &[R; 7],
    k1: &[R; 7],
    h: R,
) -> ([R; 7], [R; 7]) {
    let mut f = Stages::<R, K> {
        m,
        p,
        cursor,
        _kernels: std::marker::PhantomData,
    };
    crate::integrate::rk4_step_from(&mut f, R::splat(0.0), x, k1, h)
}

/// The RK4 stages' right-hand side (the derivative alone, no pitch-mode bound).
struct Stages<'a, R: Lanes, K> {
    m: &'a ClosedLoop,
    p: &'a RunIn<R>,
    cursor: &'a mut Cursor<R>,
    _kernels: std::marker::PhantomData<K>,
}

impl<R: Lanes, K: Kernels<R>> crate::integrate::Rhs<R, R, 7> for Stages<'_, R, K> {
    #[inline(always)]
    fn at(&mut self, _t: R, y: &[R; 7]) -> [R; 7] {
        eval::<R, K, false>(self.m, self.p, self.cursor, y).d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::simd::L;
    use crate::num::{Libm, Poly};

    /// The right-hand side is instantiated right: at random states over the flight envelope,
    /// with and without the alpha switch and wind, lane j of a 4-lane evaluation with libm is
    /// the one-run (f64) evaluation bit for bit, whatever its neighbours; with the lane kernels
    /// it is within 5e-14 relative (measured 7.3e-15).
    #[test]
    fn lanes_with_libm_equal_one_run_bit_for_bit_and_poly_is_near() {
        let sched = crate::sim::lanes::tests_support::schedule();
        let mut s = SimSettings::default();
        let mut worst_poly = 0.0f64;
        for windy in [false, true] {
            if windy {
                s.wind.jet_peak_mps = 40.0;
                s.wind.gust_amplitude_mps = 8.0;
            }
            let m = ClosedLoop::new(&sched, &s, VehicleDef::als());
            let case = |k: usize| {
                let f = |a: f64| ((k as f64 + 0.5) * a).fract();
                let stage = Stage::at(k % 2);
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
                let gamma = 1.4 * f(0.7077) - 0.05;
                let x = [
                    VehicleDef::als().planet.radius + h,
                    0.01,
                    150.0 + 7000.0 * f(0.5772),
                    gamma,
                    if stage == Stage::FIRST {
                        1.0e6 + 5e5 * f(0.11)
                    } else {
                        2.0e5 + 4e5 * f(0.13)
                    },
                    gamma + 0.05 * (f(0.9) - 0.5),
                    0.01 * (f(0.37) - 0.5),
                ];
                (veh, stage, x, k.is_multiple_of(3))
            };
            for k in (0..400).step_by(4) {
                let mut lin = RunIn::<L<4>>::new(&m);
                let mut xl = [L::<4>::splat(0.0); 7];
                for j in 0..4 {
                    let (veh, stage, x, sw) = case(k + j);
                    lin.set(j, &m, &veh, stage, sw);
                    for i in 0..7 {
                        xl[i].0[j] = x[i];
                    }
                }
                let lanes = eval::<L<4>, Libm, true>(&m, &lin, &mut Cursor::new(), &xl);
                let poly = eval::<L<4>, Poly, true>(&m, &lin, &mut Cursor::new(), &xl);
                for j in 0..4 {
                    let (veh, stage, x, sw) = case(k + j);
                    let one = RunIn::<f64>::one(&m, &veh, stage, sw);
                    let want = eval::<f64, Libm, true>(&m, &one, &mut Cursor::new(), &x);
                    let got = lanes.lane(j);
                    assert_eq!(
                        serde_json::to_string(&got.d.map(f64::to_bits)).unwrap(),
                        serde_json::to_string(&want.d.map(f64::to_bits)).unwrap(),
                        "d at case {}",
                        k + j
                    );
                    for (a, b, n) in [
                        (got.beta, want.beta, "beta"),
                        (got.beta_cmd, want.beta_cmd, "beta_cmd"),
                        (got.theta_cmd, want.theta_cmd, "theta_cmd"),
                        (got.qbar, want.qbar, "qbar"),
                        (got.alpha, want.alpha, "alpha"),
                        (got.rho, want.rho, "rho"),
                    ] {
                        assert_eq!(a.to_bits(), b.to_bits(), "{n} at case {}", k + j);
                    }
                    let p = poly.lane(j);
                    for i in 0..7 {
                        let rel = (p.d[i] - want.d[i]).abs() / want.d[i].abs().max(1e-300);
                        worst_poly = worst_poly.max(rel);
                    }
                }
            }
        }
        assert!(worst_poly < 5e-14, "lane kernels: relative {worst_poly:e}");
        eprintln!("lane kernels against libm: worst relative {worst_poly:e}");
    }
}
