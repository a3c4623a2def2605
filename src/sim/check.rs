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
    use crate::integrate::{pair_step, Pair, DORMAND_PRINCE, TSITOURAS};
    use crate::num::Libm;
    use crate::sim::convergence::compare;
    use crate::sim::flight::{Evaluator, Flight};
    use crate::sim::ordinary::Attempt;
    use crate::sim::run::{bench_params, RunResult};
    use crate::sim::scalar::{Counting, OneRun};
    use crate::sim::step::{
        scaled_norm, DEFAULT_ATOL, STEP_FACTOR_MAX, STEP_FACTOR_MIN, STEP_SAFETY,
    };
    use crate::sim::{fly, Status, StepMode};

    /// The step factor after a pair's step with error norm `err` (step::scaled_norm), the
    /// estimate being O(h^5): step::step_factor's safety and bounds with err^(-1/5).
    fn pair_factor(err: f64) -> f64 {
        if err.is_nan() {
            STEP_FACTOR_MIN
        } else if err == 0.0 {
            STEP_FACTOR_MAX
        } else {
            (STEP_SAFETY * err.powf(-0.2)).clamp(STEP_FACTOR_MIN, STEP_FACTOR_MAX)
        }
    }

    /// A run flown by the pair `pair` under the textbook controller (h x 0.9 err^-1/5 within
    /// 0.2..5, at most `dt`), the events at their exact times as `fly_adaptive` takes them,
    /// the end at a = a_f by secant on the last step; no kink events and none of the rules:
    /// (m_f, perigee altitude, right-hand sides).
    fn fly_bare(
        pair: &Pair,
        sched: &Schedule,
        nominal: &Vehicle,
        p: &RunParams,
        s: &SimSettings,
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
            let mut f = |_t: f64, x: &[f64; 7]| {
                rhs.set(rhs.get() + 1);
                closed_loop_rhs(&m, &veh, stage, x, sw)
            };
            let mut k1 = f(t, &x);
            // One step: the new state, its derivative (first same as last), the error norm.
            let step = |f: &mut dyn FnMut(f64, &[f64; 7]) -> [f64; 7],
                        x: &[f64; 7],
                        k1: &[f64; 7],
                        hh: f64| {
                let (k, xn, e) = pair_step(pair, &mut |t, x: &[f64; 7]| f(t, x), 0.0, x, k1, hh);
                let err = scaled_norm(&s.step, x, &xn, &e);
                (
                    xn,
                    k[6],
                    if err.is_nan() { f64::INFINITY } else { err },
                    pair_factor(err),
                )
            };
            loop {
                let last = until.is_infinite();
                let hh = h.min(dt).min(until - t);
                let (xn, k7, err, fac) = step(&mut f, &x, &k1, hh);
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
                        xe = step(&mut f, &x, &k1, hm).0;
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

    /// The attempt the flight `f` planned, flown by the pair (its last stage, at the new
    /// point, is the evaluation the bookkeeping reads and the next step's k1).
    fn pair_attempt(
        pair: &Pair,
        f: &Flight,
        ev: &mut impl Evaluator,
        s: &SimSettings,
        mu: f64,
    ) -> Attempt<f64> {
        let (stage, sw, x) = (f.stage, f.sw, f.o.x);
        let mut at_end = None;
        let mut g = |_t: f64, xs: &[f64; 7]| {
            let e = ev.eval(stage, xs, sw);
            at_end = Some(e);
            e.d
        };
        let (_, xn, e) = pair_step(pair, &mut g, 0.0, &x, &f.k1.d, f.h);
        let mut finite = true;
        for v in &xn {
            finite &= v.is_finite();
        }
        let err = if finite {
            scaled_norm(&s.step, &x, &xn, &e)
        } else {
            f64::NAN
        };
        Attempt {
            xn,
            k5: at_end.expect("seven stages"),
            finite,
            err,
            factor: pair_factor(err),
            a_now: orbit::semi_major_axis(mu, x[0], x[2]),
            a_next: orbit::semi_major_axis(mu, xn[0], xn[2]),
        }
    }

    /// A run flown by the flight's own step machine (flight.rs: its events, the gimbal kinks,
    /// the rules before staging, through a gust and at the end, the peaks between samples),
    /// each attempt by the pair instead of RK4; the end's secant stays RK4's (short steps
    /// from the last state). The result and the right-hand sides counted.
    fn fly_with_rules(
        pair: &Pair,
        sched: &Schedule,
        nominal: &Vehicle,
        p: &RunParams,
        s: &SimSettings,
    ) -> (RunResult, u64) {
        let m = ClosedLoop::new(sched, s, nominal.def);
        let veh = p.vehicle(nominal);
        let mut ev = Counting {
            inner: OneRun::<f64, Libm>::new(&m, &veh),
            n: 0,
        };
        let mu = nominal.def.planet.mu;
        let mut f = Flight::start(p, &veh, &sched.separations, s, &mut ev, None);
        while f.plan(s) {
            let at = pair_attempt(pair, &f, &mut ev, s, mu);
            if !f.complete(s, at, &mut ev) {
                break;
            }
        }
        (f.finish(s), ev.n)
    }

    /// The worst of `a` against the converged `c` as fractions of issue 23's bounds, in the
    /// order m_f, perigee, apogee, t_f, alpha at staging, max qbar, max qbar |alpha|.
    fn fractions(a: &[RunResult], c: &[RunResult]) -> String {
        let cmp = compare(a, c);
        assert!(cmp.status_differs.is_empty(), "statuses");
        cmp.worst
            .iter()
            .map(|w| format!("{:.3}", w.max_ratio))
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// Work against precision of the 5(4) pairs (Dormand-Prince, Tsitouras; first same as
    /// last, six right-hand sides a step) in the closed loop, next to the default RK4 step
    /// control, against the step-converged answer (fixed 0.005 s): issue 23 asked for the pair
    /// to be chosen by measurement (docs/performance.md, "Step economy"). Each pair flies two
    /// ways: bare (the textbook controller, exact events, no kink events, none of the rules)
    /// and in the flight's own step machine with every rule and the kink events. A
    /// measurement, not a check:
    /// `cargo test --release --lib pairs_in_the_closed_loop -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn pairs_in_the_closed_loop() {
        let sched = crate::sim::lanes::tests_support::schedule();
        let nominal = Vehicle::default();
        let pairs = [("DP5", &DORMAND_PRINCE), ("Tsit5", &TSITOURAS)];
        let mut converged = SimSettings::default();
        converged.step.mode = StepMode::Fixed;
        converged.dt = 0.005;
        converged.step.max_steps = 5_000_000;
        let tol = |k: f64| {
            let mut s = SimSettings::default();
            s.step.atol = DEFAULT_ATOL.map(|a| a * k);
            s
        };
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
            let s = SimSettings::default();
            let rk4 = fly(&sched, &nominal, &p, &s, None);
            let c = fly(&sched, &nominal, &p, &converged, None);
            assert_eq!(c.status, Status::Ok, "{name}");
            println!(
                "{name}: RK4 default {} rhs, d m_f {:+.4} kg, d perigee {:+.4} m, bounds {}",
                rk4.rhs_evaluations,
                rk4.m_f - c.m_f,
                rk4.perigee_alt - c.perigee_alt,
                fractions(&[rk4], &[c])
            );
            for (pn, pair) in pairs {
                for k in [1.0, 0.3, 0.1] {
                    for dt in [2.0, 5.0] {
                        let (mf, hp, n) = fly_bare(pair, &sched, &nominal, &p, &tol(k), dt);
                        println!(
                            "  {pn:<5} bare  atol x {k:<4} dt {dt}: {n:>6} rhs, d m_f {:+.4} kg, d perigee {:+.4} m",
                            mf - c.m_f,
                            hp - c.perigee_alt
                        );
                    }
                }
                for k in [1.0, 0.5, 0.3] {
                    for dt in [2.0, 5.0] {
                        let mut s = tol(k);
                        s.dt = dt;
                        let (r, n) = fly_with_rules(pair, &sched, &nominal, &p, &s);
                        println!(
                            "  {pn:<5} rules atol x {k:<4} dt {dt}: {n:>6} rhs, d m_f {:+.4} kg, d perigee {:+.4} m, bounds {}",
                            r.m_f - c.m_f,
                            r.perigee_alt - c.perigee_alt,
                            fractions(&[r], &[c])
                        );
                    }
                }
            }
        }
        // A sample of mildly dispersed runs (bench_params): mean right-hand sides and the worst
        // fraction of every bound.
        let runs = bench_params(nominal.def, 24);
        let conv: Vec<RunResult> = runs
            .iter()
            .map(|p| fly(&sched, &nominal, p, &converged, None))
            .collect();
        let s = SimSettings::default();
        let rk4: Vec<RunResult> = runs
            .iter()
            .map(|p| fly(&sched, &nominal, p, &s, None))
            .collect();
        let mean = |n: u64| n as f64 / runs.len() as f64;
        println!(
            "24 dispersed runs (bounds: m_f perigee apogee t_f alpha_st max_qbar max_qbar_alpha):\n  RK4 default: {:.0} rhs, bounds {}",
            mean(rk4.iter().map(|r| r.rhs_evaluations).sum()),
            fractions(&rk4, &conv)
        );
        for (pn, pair) in pairs {
            for k in [1.0, 0.5, 0.3] {
                for dt in [2.0, 5.0] {
                    let mut s = tol(k);
                    s.dt = dt;
                    let (res, n): (Vec<RunResult>, Vec<u64>) = runs
                        .iter()
                        .map(|p| fly_with_rules(pair, &sched, &nominal, p, &s))
                        .unzip();
                    println!(
                        "  {pn:<5} rules atol x {k:<4} dt {dt}: {:.0} rhs, bounds {}",
                        mean(n.iter().sum()),
                        fractions(&res, &conv)
                    );
                }
            }
        }
    }
}
