//! The lane engine's loop: R::N runs fly in lockstep, one per lane of the number R (L<W>: one
//! per SIMD lane), each with its own step length, stage, law and events. Ordinary steps (no
//! event, no end; accepted or rejected) are planned and completed for all lanes at once by the
//! step rules of ordinary.rs; a lane whose step is anything else goes to its run's `Flight`,
//! which plans or completes that step exactly as the scalar path (`sim::fly`) does, evaluating
//! its run alone in lane 0 of R1 (L<1>: the same arithmetic as its lane). A lane whose run ends
//! takes the next run of its task at once, so runs of different lengths (stiff runs take more
//! steps) keep the lanes full. A run's numbers do not depend on its lane, its neighbours, the
//! lane count, the thread count or how a campaign is chunked or sharded (tests/lanes.rs).

use super::closed_loop::{self, ClosedLoop, Eval, RunIn};
use super::flight::{self, Flight};
use super::ordinary::{self, Attempt, Events, Ordinary};
use super::peaks::{Peaks, Samples};
use super::run::{RunParams, RunResult, SimSettings};
use super::scalar::OneRun;
use crate::guidance::schedule::{Cursor, Schedule};
use crate::model::{Stage, Vehicle};
use crate::num::{Kernels, Lanes, Mask};

/// What every run of a task shares.
#[derive(Clone, Copy)]
pub(crate) struct Task<'a> {
    pub m: &'a ClosedLoop,
    pub sched: &'a Schedule,
    pub nominal: &'a Vehicle,
    pub s: &'a SimSettings,
}

/// A run in a lane.
struct Occupant {
    /// Index in the task's batch.
    index: usize,
    veh: Vehicle,
    flight: Flight<'static>,
    /// The stage its lane's inputs were last set for.
    in_lane: Option<Stage>,
}

/// What the engine keeps in registers for every lane: its run's ordinary part, the evaluation
/// at its state (the next step's k1) and its events.
struct Hot<R: Lanes> {
    o: Ordinary<R>,
    k1: Eval<R>,
    ev: Events<R>,
}

impl<R: Lanes> Hot<R> {
    /// Lane `j` takes its flight's state.
    #[inline]
    fn put(&mut self, j: usize, f: &Flight) {
        self.o.set_lane(j, &f.o);
        self.k1.set_lane(j, &f.k1);
        self.ev.set_lane(j, &f.ev);
    }

    /// Lane `j`'s flight takes the state flown in the registers, with the attempt planned
    /// there (ordinary: step `h`, law `sw`).
    #[inline]
    fn give(&self, j: usize, f: &mut Flight, h: R, sw: R::Mask, cut: R::Mask) {
        f.set_ordinary(
            &self.o.lane(j),
            &self.k1.lane(j),
            h.lane(j),
            R::mask_lane(sw, j),
            R::mask_lane(cut, j),
        );
    }
}

/// Start the task's next run in an empty lane: false when there is none left.
fn occupy<R1: Lanes, K: Kernels<R1>>(
    slot: &mut Option<Occupant>,
    next: &mut usize,
    task: &Task,
    params: &[RunParams],
) -> bool {
    if *next == params.len() {
        return false;
    }
    let p = &params[*next];
    let veh = p.vehicle(task.nominal);
    let mut one = OneRun::<R1, K>::new(task.m, &veh);
    let flight = Flight::start(p, &veh, &task.sched.separations, task.s, &mut one, None);
    *slot = Some(Occupant {
        index: *next,
        veh,
        flight,
        in_lane: None,
    });
    *next += 1;
    true
}

/// Fly a task's runs in the lanes of R (events evaluated in R1, kernels K), results into
/// `out` in the order of `params`.
#[inline(always)]
pub(crate) fn fly_runs<R: Lanes, R1: Lanes, K: Kernels<R> + Kernels<R1>>(
    task: &Task,
    params: &[RunParams],
    out: &mut [RunResult],
) {
    let Task { m, s, .. } = *task;
    let goal = flight::Goal::of(m.def);
    let mut lanes: Vec<Option<Occupant>> = (0..R::N).map(|_| None).collect();
    let mut input = RunIn::<R>::new(m);
    let mut hot = Hot::<R> {
        o: Ordinary::splat(&Ordinary {
            x: [1.0; 7],
            t: 0.0,
            h_ctrl: 0.0,
            steps: 0.0,
            rejected: 0.0,
            rhs: 0.0,
            max_err: 0.0,
            sat: 0.0,
            peaks: Peaks::START,
            samples: Samples::START,
        }),
        k1: Eval::splat(&Eval {
            d: [0.0; 7],
            beta: 0.0,
            beta_cmd: 0.0,
            theta_cmd: 0.0,
            qbar: 0.0,
            alpha: 0.0,
            rho: 1.0,
            sigma: 1.0,
            to_node: f64::INFINITY,
            outside: 0.0,
        }),
        ev: Events::splat(&Events {
            t_switch: f64::INFINITY,
            t_stage: f64::INFINITY,
            last: 1.0,
            gust_r: f64::INFINITY,
        }),
    };
    let mut cursor = Cursor::<R>::new();
    let mut next = 0;
    loop {
        // The ordinary plan in every lane; lanes whose plan is not ordinary, and empty lanes,
        // plan on their flight.
        let plan = ordinary::plan(&hot.o, &hot.k1, &hot.ev, s, &goal);
        let (mut h, mut sw, mut special, mut cut) = (plan.h, plan.sw, plan.special(), plan.cut);
        let mut active = 0;
        for (j, slot) in lanes.iter_mut().enumerate() {
            if slot.is_none() || R::mask_lane(special, j) {
                let mut new_run = false;
                loop {
                    if slot.is_none() {
                        if !occupy::<R1, K>(slot, &mut next, task, params) {
                            break;
                        }
                        new_run = true;
                    }
                    let occ = slot.as_mut().expect("occupied");
                    if !new_run {
                        hot.give(j, &mut occ.flight, h, sw, cut);
                    }
                    if occ.flight.plan(s) {
                        hot.put(j, &occ.flight);
                        h.set_lane(j, occ.flight.h);
                        R::set_mask_lane(&mut sw, j, occ.flight.sw);
                        R::set_mask_lane(&mut cut, j, occ.flight.cut);
                        R::set_mask_lane(&mut special, j, true);
                        break;
                    }
                    let occ = slot.take().expect("occupied");
                    out[occ.index] = occ.flight.finish(s);
                }
            }
            if let Some(occ) = slot {
                let stage = occ.flight.stage;
                if occ.in_lane != Some(stage) {
                    input.set(j, m, &occ.veh, stage, false);
                    occ.in_lane = Some(stage);
                }
                active += 1;
            }
        }
        if active == 0 {
            break;
        }
        input.switch = sw;
        // The step in every lane, the evaluation at the new state, its error norm and axes.
        let (xn, k4) = closed_loop::rk4::<R, K>(m, &input, &mut cursor, &hot.o.x, &hot.k1.d, h);
        let k5 = closed_loop::eval::<R, K, true>(m, &input, &mut cursor, &xn);
        let at = Attempt::new(&s.step, goal.planet.mu, &hot.o.x, xn, &k4, k5, h);
        let (take, retry) = ordinary::complete::<R, K>(
            &mut hot.o,
            &mut hot.k1,
            special.not(),
            &at,
            h,
            cut,
            &hot.ev,
            s,
            &goal,
        );
        // Everything else completes on the lane's flight.
        let done = take.or(retry);
        for (j, slot) in lanes.iter_mut().enumerate() {
            let Some(occ) = slot else { continue };
            if R::mask_lane(done, j) {
                continue;
            }
            if !R::mask_lane(special, j) {
                hot.give(j, &mut occ.flight, h, sw, cut);
            }
            let mut one = OneRun::<R1, K>::new(m, &occ.veh);
            if occ.flight.complete(s, at.lane(j), &mut one) {
                hot.put(j, &occ.flight);
            } else {
                let occ = slot.take().expect("occupied");
                out[occ.index] = occ.flight.finish(s);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::simd::L;
    use crate::num::Libm;
    use crate::sim::{fly, RunParams, Status};

    /// The engine is the step rules and the closed loop instantiated for lanes: with libm in
    /// the lanes it flies every run exactly as the scalar path does, bit for bit in every
    /// result, over runs that reach orbit, stiff runs (Iyy x 0.05 under step control), runs
    /// that fail, fixed steps, the alpha constraint and wind, mixed in the same registers.
    #[test]
    fn with_libm_kernels_the_engine_is_the_scalar_path_bit_for_bit() {
        let sched = crate::sim::lanes::tests_support::schedule();
        let nominal = Vehicle::default();
        let mut runs = Vec::new();
        for k in 0..40 {
            let f = |a: f64| ((k as f64 + 0.5) * a).fract();
            let mut p = RunParams {
                alpha_constraint: k % 2 == 0,
                iyy_scale: [1.0, 0.05, 0.5, 2.0][k % 4],
                cd_scale: 0.9 + 0.2 * f(0.414),
                cm_scale: 0.8 + 0.4 * f(0.732),
                ..RunParams::default()
            };
            p.v0 *= 1.0 + 0.02 * (f(0.618) - 0.5);
            if k % 7 == 3 {
                p.thrust_scale = 0.6; // short of energy: does not reach orbit
            }
            if k % 5 == 1 {
                p.wind.gust_amplitude_shift_mps = 15.0;
                p.wind.gust_alt_shift_km = 2.0 * f(0.2);
            }
            runs.push(p);
        }
        for (mode, kinks) in [
            (crate::sim::StepMode::Adaptive, false),
            (crate::sim::StepMode::Fixed, false),
            (crate::sim::StepMode::Adaptive, true),
        ] {
            let mut s = SimSettings::default();
            s.step.mode = mode;
            if mode == crate::sim::StepMode::Fixed {
                // Fixed steps short enough for most runs to reach orbit.
                s.dt = 0.2;
            }
            // The kink events: steps that end at the gimbal limit's crossings and on the
            // schedule's nodes, planned in the registers and on the flights alike.
            s.step.gimbal_kinks = kinks;
            s.step.land_on_nodes = kinks;
            s.step.dense_peaks = kinks;
            s.wind.jet_peak_mps = 25.0;
            let m = ClosedLoop::new(&sched, &s, nominal.def);
            let task = Task {
                m: &m,
                sched: &sched,
                nominal: &nominal,
                s: &s,
            };
            let mut got = vec![RunResult::unfinished(f64::NAN); runs.len()];
            fly_runs::<L<4>, L<1>, Libm>(&task, &runs, &mut got);
            let mut statuses = std::collections::BTreeSet::new();
            for (i, p) in runs.iter().enumerate() {
                let want = fly(&sched, &nominal, p, &s, None);
                statuses.insert(want.status.name());
                let (a, b) = (
                    serde_json::to_string(&got[i]).unwrap(),
                    serde_json::to_string(&want).unwrap(),
                );
                assert_eq!(a, b, "run {i} in {mode:?}, kinks {kinks}");
                assert_eq!(got[i].m_f.to_bits(), want.m_f.to_bits(), "run {i}");
                assert_eq!(got[i].x_f.map(f64::to_bits), want.x_f.map(f64::to_bits));
            }
            assert!(statuses.contains(Status::Ok.name()), "{statuses:?}");
            assert!(statuses.len() >= 2, "failing runs in the set: {statuses:?}");
        }
    }
}
