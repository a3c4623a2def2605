//! The scalar path: one run at a time, f64 with the platform's libm, through the same closed
//! loop (closed_loop.rs) and step machine (ordinary.rs, flight.rs) as the lane engine: the reference every
//! engine is held to.

use super::closed_loop::{self, ClosedLoop, Eval, RunIn};
use super::flight;
use super::run::{HistoryRow, RunParams, RunResult, SimSettings};
use crate::guidance::schedule::{Cursor, Schedule};
use crate::model::{Stage, Vehicle};
use crate::num::{Kernels, Lanes, Libm};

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

/// Fly one run on the scalar path (f64, libm). `nominal` is the vehicle the schedule was built
/// for; `history` collects every accepted step when given.
pub fn fly(
    sched: &Schedule,
    nominal: &Vehicle,
    p: &RunParams,
    s: &SimSettings,
    history: Option<&mut Vec<HistoryRow>>,
) -> RunResult {
    fly_in(
        &ClosedLoop::new(sched, s, nominal.def),
        sched,
        nominal,
        p,
        s,
        history,
    )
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
    let mut f = flight::Flight::start(p, &veh, &sched.separations, s, &mut ev, history);
    while f.plan(s) {
        let at = flight::attempt(&f, &mut ev, &s.step);
        if !f.complete(s, at, &mut ev) {
            break;
        }
    }
    f.finish(s)
}

/// Fly a batch in parallel (rayon), results in input order.
pub fn fly_batch(
    sched: &Schedule,
    nominal: &Vehicle,
    params: &[RunParams],
    s: &SimSettings,
) -> Vec<RunResult> {
    use rayon::prelude::*;
    let m = ClosedLoop::new(sched, s, nominal.def);
    params
        .par_iter()
        .map(|p| fly_in(&m, sched, nominal, p, s, None))
        .collect()
}

/// An evaluator that counts what it is asked for: one right-hand side per `eval`, three per
/// `rk4` (k2, k3, k4; k1 is given). For tests and measurements that count a run's work.
#[cfg(test)]
pub(crate) struct Counting<E> {
    pub inner: E,
    pub n: u64,
}

#[cfg(test)]
impl<E: flight::Evaluator> flight::Evaluator for Counting<E> {
    fn eval(&mut self, stage: Stage, x: &[f64; 7], switch: bool) -> Eval<f64> {
        self.n += 1;
        self.inner.eval(stage, x, switch)
    }
    fn rk4(
        &mut self,
        stage: Stage,
        x: &[f64; 7],
        k1: &[f64; 7],
        switch: bool,
        h: f64,
    ) -> ([f64; 7], [f64; 7]) {
        self.n += 3;
        self.inner.rk4(stage, x, k1, switch, h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{RunParams, Status, StepMode};

    /// `rhs_evaluations` is every evaluation the run asked its evaluator for: runs that reach
    /// orbit (the secant at cutoff), with the alpha switch and staging, rejected steps (stiff),
    /// fixed steps, and runs that fail.
    #[test]
    fn rhs_evaluations_count_what_the_run_evaluated() {
        let sched = crate::sim::lanes::tests_support::schedule();
        let nominal = Vehicle::default();
        let mut statuses = std::collections::BTreeSet::new();
        for (mode, kinks) in [
            (StepMode::Adaptive, false),
            (StepMode::Fixed, false),
            (StepMode::Adaptive, true),
        ] {
            let mut s = SimSettings::default();
            s.step.mode = mode;
            s.step.gimbal_kinks = kinks;
            s.step.land_on_nodes = kinks;
            s.step.dense_peaks = kinks;
            let m = ClosedLoop::new(&sched, &s, nominal.def);
            for (k, iyy) in [1.0, 0.05, 2.0, 1.0].into_iter().enumerate() {
                let p = RunParams {
                    alpha_constraint: k % 2 == 0,
                    iyy_scale: iyy,
                    thrust_scale: if k == 3 { 0.6 } else { 1.0 },
                    ..RunParams::default()
                };
                let veh = p.vehicle(&nominal);
                let mut ev = Counting {
                    inner: OneRun::<f64, Libm>::new(&m, &veh),
                    n: 0,
                };
                let mut f = flight::Flight::start(&p, &veh, &sched.separations, &s, &mut ev, None);
                while f.plan(&s) {
                    let at = flight::attempt(&f, &mut ev, &s.step);
                    if !f.complete(&s, at, &mut ev) {
                        break;
                    }
                }
                let res = f.finish(&s);
                statuses.insert(res.status.name());
                assert_eq!(
                    res.rhs_evaluations, ev.n,
                    "{mode:?} (kinks {kinks}) run {k}: {:?}",
                    res.status
                );
                assert!(res.rhs_evaluations > 4 * u64::from(res.steps + res.rejected_steps));
                // The counted run is the run flown.
                let plain = fly(&sched, &nominal, &p, &s, None);
                assert_eq!(plain.m_f.to_bits(), res.m_f.to_bits());
                assert_eq!(plain.rhs_evaluations, res.rhs_evaluations);
            }
        }
        assert!(statuses.contains(Status::Ok.name()), "{statuses:?}");
        assert!(
            statuses.len() >= 2,
            "a failing run in the set: {statuses:?}"
        );
    }
}
