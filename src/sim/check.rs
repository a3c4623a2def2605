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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::dp5_step;
    use crate::sim::step::DEFAULT_ATOL;
    use crate::sim::{fly, Status, StepMode};

    /// One DP5 step of `h` from `x` with known derivative `k1` (integrate::dp5_step): the new
    /// state, its derivative (first same as last) and the error norm against `atol`. Six
    /// right-hand sides.
    fn step(
        f: &mut impl FnMut(&[f64; 7]) -> [f64; 7],
        x: &[f64; 7],
        k1: &[f64; 7],
        h: f64,
        atol: &[f64; 7],
    ) -> ([f64; 7], [f64; 7], f64) {
        let (k, xn, e) = dp5_step(&mut |_t, x: &[f64; 7]| f(x), 0.0, x, k1, h);
        let mut err = 0.0f64;
        for i in 0..7 {
            err = err.max((e[i] / atol[i]).abs());
        }
        (xn, k[6], if err.is_finite() { err } else { f64::INFINITY })
    }

    /// A run flown by DP5 under the textbook controller (h x 0.9 err^-1/5 within 0.2..5, at
    /// most `dt`), the events at their exact times as `fly_adaptive` takes them, the end at
    /// a = a_f by secant on the last step: (m_f, perigee altitude, right-hand sides).
    fn fly_dp5(
        sched: &Schedule,
        nominal: &Vehicle,
        p: &RunParams,
        s: &SimSettings,
        atol: &[f64; 7],
        dt: f64,
    ) -> (f64, f64, u64) {
        let veh = p.vehicle(nominal);
        let m = ClosedLoop::new(sched, s, nominal.def);
        let planet = nominal.def.planet;
        let a_f = nominal.def.target_orbit().a;
        let rhs = std::cell::Cell::new(0u64);
        let (t_stage, t_switch) =
            event_times(&veh, p.m0, &sched.separations, s.alpha_switch_fraction);
        let mut x = [p.r0, 0.0, p.v0, p.gamma0, p.m0, p.theta0, p.q0];
        let mut h = dt;
        // (stage, switch, until): the segments between events; the last runs to the end.
        let mut segs = vec![];
        if p.alpha_constraint {
            segs.push((Stage::FIRST, false, t_switch));
            segs.push((Stage::FIRST, true, t_stage));
        } else {
            segs.push((Stage::FIRST, false, t_stage));
        }
        segs.push((Stage::FIRST.next(), false, f64::INFINITY));
        let mut t = 0.0;
        for (n, (stage, sw, until)) in segs.into_iter().enumerate() {
            if n > 0 && stage != Stage::FIRST {
                x[4] -= sched.separations[0][1];
            }
            let mut f = |x: &[f64; 7]| {
                rhs.set(rhs.get() + 1);
                closed_loop_rhs(&m, &veh, stage, x, sw)
            };
            let mut k1 = f(&x);
            loop {
                let last = until.is_infinite();
                let hh = h.min(dt).min(until - t);
                let (xn, k7, err) = step(&mut f, &x, &k1, hh, atol);
                let fac = (0.9 * err.powf(-0.2)).clamp(0.2, 5.0);
                if err > 1.0 {
                    h = hh * fac;
                    continue;
                }
                if last && orbit::semi_major_axis(planet.mu, xn[0], xn[2]) >= a_f {
                    // Secant on the step length for a = a_f.
                    let (mut h0, mut g0) =
                        (0.0, orbit::semi_major_axis(planet.mu, x[0], x[2]) - a_f);
                    let (mut h1, mut g1) =
                        (hh, orbit::semi_major_axis(planet.mu, xn[0], xn[2]) - a_f);
                    let mut xe = xn;
                    for _ in 0..30 {
                        let hm = (h1 - g1 * (h1 - h0) / (g1 - g0)).clamp(0.0, hh);
                        xe = step(&mut f, &x, &k1, hm, atol).0;
                        let gm = orbit::semi_major_axis(planet.mu, xe[0], xe[2]) - a_f;
                        (h0, g0, h1, g1) = (h1, g1, hm, gm);
                        if (h1 - h0).abs() < 1e-6 || gm.abs() < 1e-6 {
                            break;
                        }
                    }
                    let el = OrbitElements::from_state(&planet, xe[0], xe[2], xe[3]);
                    return (xe[4], el.perigee_alt, rhs.get());
                }
                t += hh;
                x = xn;
                k1 = k7;
                h = hh * fac;
                if !last && t >= until - 1e-12 {
                    break;
                }
            }
        }
        unreachable!("the last segment ends the run")
    }

    /// Work against precision of DP5 (FSAL, the textbook controller, no kink events, no rules)
    /// in the closed loop, next to the default RK4 step control, against the step-converged
    /// answer (fixed 0.005 s): issue 23 asked for the pair to be chosen by measurement
    /// (docs/performance.md, "Step economy"). A measurement, not a check:
    /// `cargo test --release --lib dp5_in_the_closed_loop -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn dp5_in_the_closed_loop() {
        let sched = crate::sim::lanes::tests_support::schedule();
        let nominal = Vehicle::default();
        for (name, p) in [
            ("nominal", RunParams::default()),
            (
                "nominal, alpha constraint",
                RunParams {
                    alpha_constraint: true,
                    ..RunParams::default()
                },
            ),
            (
                "Iyy x 30",
                RunParams {
                    iyy_scale: 30.0,
                    ..RunParams::default()
                },
            ),
            (
                "cd x 1.1, thrust x 0.99",
                RunParams {
                    cd_scale: 1.1,
                    thrust_scale: 0.99,
                    ..RunParams::default()
                },
            ),
        ] {
            let mut s = SimSettings::default();
            let rk4 = fly(&sched, &nominal, &p, &s, None);
            s.step.mode = StepMode::Fixed;
            s.dt = 0.005;
            s.step.max_steps = 5_000_000;
            let c = fly(&sched, &nominal, &p, &s, None);
            assert_eq!(c.status, Status::Ok, "{name}");
            let s = SimSettings::default();
            println!(
                "{name}: RK4 default {} rhs, d m_f {:+.4} kg, d perigee {:+.4} m",
                rk4.rhs_evaluations,
                rk4.m_f - c.m_f,
                rk4.perigee_alt - c.perigee_alt
            );
            for k in [1.0, 0.3, 0.1, 0.03, 0.01, 0.001] {
                for dt in [2.0, 5.0] {
                    let atol = DEFAULT_ATOL.map(|a| a * k);
                    let (mf, hp, n) = fly_dp5(&sched, &nominal, &p, &s, &atol, dt);
                    println!(
                        "  DP5 atol x {k:<6} dt {dt}: {n:>6} rhs, d m_f {:+.4} kg, d perigee {:+.4} m",
                        mf - c.m_f,
                        hp - c.perigee_alt
                    );
                }
            }
        }
    }
}
