//! A tight adaptive integrator for checking the fixed-step closed loop: Dormand-Prince 5(4)
//! at rtol 1e-11 between the same events (alpha switch, staging), the end located by Newton
//! on a(t) = a_f with short adaptive integrations.

use super::closed_loop::ClosedLoop;
use super::run::{event_times, RunParams, SimSettings};
use super::scalar::closed_loop_rhs;
use crate::guidance::schedule::Schedule;
use crate::integrate::dopri5;
use crate::model::{orbit, OrbitElements, Stage, Vehicle};

/// (t_f, m_f, perigee altitude, apogee altitude) from the adaptive integration.
pub fn fly_adaptive(
    sched: &Schedule,
    nominal: &Vehicle,
    p: &RunParams,
    s: &SimSettings,
) -> (f64, f64, f64, f64) {
    let veh = p.vehicle(nominal);
    let m = ClosedLoop::new(sched, s, nominal.def);
    let planet = nominal.def.planet;
    let rhs = |stage: Stage, x: &[f64; 7], sw: bool| closed_loop_rhs(&m, &veh, stage, x, sw);
    let seps = &sched.separations;
    let (t_stage, t_switch) = event_times(&veh, p.m0, seps, s.alpha_switch_fraction);
    let atol = [1e-4, 1e-12, 1e-7, 1e-11, 1e-4, 1e-11, 1e-12];
    let mut x = [p.r0, 0.0, p.v0, p.gamma0, p.m0, p.theta0, p.q0];
    let seg = |t0: f64, t1: f64, x: [f64; 7], stage: Stage, sw: bool| {
        let mut f = |_t: f64, x: &[f64; 7]| rhs(stage, x, sw);
        dopri5(&mut f, t0, t1, &x, 1e-11, &atol)
    };
    // Every stage that separates, to its separation (the first with the alpha switch).
    let mut t = 0.0;
    let mut stage = Stage::FIRST;
    for (k, [burnout, dropped]) in seps.iter().enumerate() {
        let t_sep = if k == 0 {
            t_stage
        } else {
            t + (x[4] - burnout) / veh.mass_flow(stage)
        };
        if k == 0 && p.alpha_constraint {
            x = seg(t, t_switch, x, stage, false);
            x = seg(t_switch, t_sep, x, stage, true);
        } else {
            x = seg(t, t_sep, x, stage, false);
        }
        x[4] -= dropped;
        t = t_sep;
        stage = stage.next();
    }
    let a_f = nominal.def.target_orbit().a;
    // March in 5 s pieces until a passes a_f, then Newton on the time of the crossing.
    loop {
        let xn = seg(t, t + 5.0, x, stage, false);
        if orbit::semi_major_axis(planet.mu, xn[0], xn[2]) >= a_f || t > s.t_max {
            break;
        }
        x = xn;
        t += 5.0;
    }
    let mut h = 0.0;
    let mut xe = x;
    for _ in 0..20 {
        xe = seg(t, t + h, x, stage, false);
        let a = orbit::semi_major_axis(planet.mu, xe[0], xe[2]);
        let d = rhs(stage, &xe, false);
        // da/dt = 2 a^2 (V V' / mu + r' / r^2)
        let adot = 2.0 * a * a * (xe[2] * d[2] / planet.mu + d[0] / (xe[0] * xe[0]));
        let step = (a_f - a) / adot;
        h += step;
        if step.abs() < 1e-9 {
            break;
        }
    }
    let el = OrbitElements::from_state(&planet, xe[0], xe[2], xe[3]);
    (t + h, xe[4], el.perigee_alt, el.apogee_alt)
}
