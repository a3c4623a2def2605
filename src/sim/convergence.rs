//! Step convergence: a batch of runs flown with fixed steps halved until two successive answers
//! agree, and how far another answer (the step control's) lies from it, run by run, in the
//! quantities users read (`ascentmc bench --accuracy`, docs/performance.md).

use super::backend::{Backend, BackendError};
use super::run::{RunParams, RunResult, SimSettings, Status};
use super::StepMode;
use crate::guidance::schedule::Schedule;
use crate::model::Vehicle;
use serde::Serialize;

/// How a quantity's difference is bounded.
#[derive(Clone, Copy, Debug, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bound {
    /// |a - b| <= the bound, in the quantity's unit.
    Absolute(f64),
    /// |a - b| <= the bound x |b|.
    Relative(f64),
}

impl Bound {
    /// The difference in units of the bound (<= 1: within it).
    fn ratio(self, a: f64, b: f64) -> f64 {
        let d = (a - b).abs();
        match self {
            Bound::Absolute(e) => d / e,
            Bound::Relative(e) => d / (e * b.abs()),
        }
    }
}

/// A quantity of a run and the accuracy asked of it (issue 23's bounds).
pub struct Quantity {
    pub name: &'static str,
    pub value: fn(&RunResult) -> f64,
    pub bound: Bound,
}

/// The quantities compared and their bounds: m_f within 0.01 kg, perigee and apogee within
/// 1 m, t_f within 1 ms, alpha at staging within 1e-4 deg, max qbar and max qbar |alpha|
/// within 0.05%; max |alpha| and max |q| (located inside steps like the other peaks) within
/// 0.05% too.
pub const QUANTITIES: [Quantity; 9] = [
    Quantity {
        name: "m_f_kg",
        value: |r| r.m_f,
        bound: Bound::Absolute(0.01),
    },
    Quantity {
        name: "perigee_m",
        value: |r| r.perigee_alt,
        bound: Bound::Absolute(1.0),
    },
    Quantity {
        name: "apogee_m",
        value: |r| r.apogee_alt,
        bound: Bound::Absolute(1.0),
    },
    Quantity {
        name: "t_f_s",
        value: |r| r.t_f,
        bound: Bound::Absolute(1e-3),
    },
    Quantity {
        name: "alpha_at_staging_deg",
        value: |r| r.alpha_at_staging().to_degrees(),
        bound: Bound::Absolute(1e-4),
    },
    Quantity {
        name: "max_qbar_pa",
        value: |r| r.peaks.max_qbar,
        bound: Bound::Relative(5e-4),
    },
    Quantity {
        name: "max_qbar_alpha_pa_deg",
        value: |r| r.peaks.max_qbar_alpha.to_degrees(),
        bound: Bound::Relative(5e-4),
    },
    Quantity {
        name: "max_abs_alpha_deg",
        value: |r| r.peaks.max_abs_alpha.to_degrees(),
        bound: Bound::Relative(5e-4),
    },
    Quantity {
        name: "max_abs_q_degps",
        value: |r| r.peaks.max_abs_q.to_degrees(),
        bound: Bound::Relative(5e-4),
    },
];

/// The worst difference of one quantity over a batch.
#[derive(Clone, Debug, Serialize)]
pub struct Worst {
    pub quantity: &'static str,
    pub bound: Bound,
    /// The largest |a - b| over the runs both flew to "ok" (NaN on one side only counts as
    /// infinite; NaN on both, as for a one-stage vehicle's staging, as none).
    pub max_abs_diff: f64,
    /// The same in units of the bound (<= 1: within it).
    pub max_ratio: f64,
    /// The run (index in the batch) where it occurs.
    pub run: Option<usize>,
}

/// How far the answer `a` lies from `b`, run by run.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub runs: usize,
    /// Runs whose status differs.
    pub status_differs: Vec<usize>,
    pub worst: Vec<Worst>,
}

impl Comparison {
    /// Same status everywhere and every quantity within its bound scaled by `factor`.
    pub fn within(&self, factor: f64) -> bool {
        self.status_differs.is_empty() && self.worst.iter().all(|w| w.max_ratio <= factor)
    }
}

/// Compare `a` against `b` (the same runs, in order).
pub fn compare(a: &[RunResult], b: &[RunResult]) -> Comparison {
    assert_eq!(a.len(), b.len(), "the same runs");
    let status_differs = (0..a.len())
        .filter(|&i| a[i].status != b[i].status)
        .collect();
    let worst = QUANTITIES
        .iter()
        .map(|q| {
            let mut w = Worst {
                quantity: q.name,
                bound: q.bound,
                max_abs_diff: 0.0,
                max_ratio: 0.0,
                run: None,
            };
            for (i, (ra, rb)) in a.iter().zip(b).enumerate() {
                if ra.status != Status::Ok || rb.status != Status::Ok {
                    continue;
                }
                let (va, vb) = ((q.value)(ra), (q.value)(rb));
                let (d, r) = match (va.is_nan(), vb.is_nan()) {
                    (true, true) => continue,
                    (false, false) => ((va - vb).abs(), q.bound.ratio(va, vb)),
                    _ => (f64::INFINITY, f64::INFINITY),
                };
                if r > w.max_ratio || (w.run.is_none() && r >= w.max_ratio) {
                    w.max_ratio = r;
                    w.max_abs_diff = d;
                    w.run = Some(i);
                }
            }
            w
        })
        .collect();
    Comparison {
        runs: a.len(),
        status_differs,
        worst,
    }
}

/// The step-converged answer of a batch.
pub struct Converged {
    /// The fixed step of the answer kept \[s\] (the finer of the two that agreed).
    pub dt: f64,
    pub results: Vec<RunResult>,
    /// The two finest answers against each other: how converged it is.
    pub last_halving: Comparison,
    /// Whether they agreed within `AGREEMENT` of every bound (false: the finest step allowed
    /// was reached first).
    pub agreed: bool,
    /// Mean right-hand sides per run at `dt`.
    pub rhs_per_run: f64,
}

/// Two successive fixed-step answers agree when every quantity is within this fraction of
/// its bound on every run, with the same statuses.
pub const AGREEMENT: f64 = 0.1;

/// The fixed steps a step-converged answer tries: from `start` \[s\], halved at most
/// `halvings` times.
#[derive(Clone, Copy, Debug)]
pub struct Ladder {
    pub start: f64,
    pub halvings: u32,
}

/// Fly `params` with fixed steps down the ladder, halving until two successive answers agree
/// (AGREEMENT) or the ladder ends; the other settings as `s`.
pub fn step_converged(
    be: &dyn Backend,
    schedule: &Schedule,
    nominal: &Vehicle,
    params: &[RunParams],
    s: &SimSettings,
    ladder: Ladder,
    progress: &mut dyn FnMut(f64, &Comparison),
) -> Result<Converged, BackendError> {
    let Ladder { start, halvings } = ladder;
    let mut fixed = *s;
    fixed.step.mode = StepMode::Fixed;
    // A fixed step is its own check: the budget must hold every step of the finest.
    fixed.step.max_steps = u32::MAX;
    fixed.dt = start;
    let mut prev = be.run_batch(schedule, nominal, params, &fixed)?;
    let mut last = None;
    for _ in 0..halvings {
        fixed.dt *= 0.5;
        let next = be.run_batch(schedule, nominal, params, &fixed)?;
        let c = compare(&prev, &next);
        progress(fixed.dt, &c);
        let agreed = c.within(AGREEMENT);
        prev = next;
        last = Some(c);
        if agreed {
            break;
        }
    }
    let last_halving = last.unwrap_or_else(|| compare(&prev, &prev));
    let rhs_per_run =
        prev.iter().map(|r| r.rhs_evaluations as f64).sum::<f64>() / prev.len().max(1) as f64;
    Ok(Converged {
        dt: fixed.dt,
        agreed: halvings > 0 && last_halving.within(AGREEMENT),
        last_halving,
        results: prev,
        rhs_per_run,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::peaks::Peaks;

    fn ok(m_f: f64, alpha: f64) -> RunResult {
        let mut r = RunResult {
            m_f,
            perigee_alt: 148e3,
            apogee_alt: 277e3,
            t_f: 477.0,
            peaks: Peaks {
                max_qbar: 3e4,
                max_qbar_alpha: 1800.0,
                ..Peaks::START
            },
            ..RunResult::unfinished(100.0)
        };
        r.separations[0].alpha = alpha;
        r
    }

    #[test]
    fn the_worst_run_and_its_ratio_to_the_bound() {
        let b = vec![ok(100.0, 0.0), ok(200.0, 0.0), ok(300.0, f64::NAN)];
        let mut a = b.clone();
        a[1].m_f += 0.02; // twice the 0.01 kg bound
        a[2].peaks.max_qbar *= 1.0 + 1e-4; // a fifth of 0.05%
        let c = compare(&a, &b);
        let w = |n: &str| c.worst.iter().find(|w| w.quantity == n).unwrap().clone();
        assert_eq!(w("m_f_kg").run, Some(1));
        assert!((w("m_f_kg").max_ratio - 2.0).abs() < 1e-6);
        assert!((w("max_qbar_pa").max_ratio - 0.2).abs() < 1e-6);
        assert_eq!(w("perigee_m").max_ratio, 0.0);
        assert!(!c.within(1.0));
        assert!(c.within(2.0 + 1e-6));
    }

    #[test]
    fn a_status_or_a_nan_on_one_side_is_a_difference() {
        let b = vec![ok(100.0, 0.1), ok(200.0, 0.0)];
        let mut a = b.clone();
        a[0].separations[0].alpha = f64::NAN;
        let c = compare(&a, &b);
        let w = c
            .worst
            .iter()
            .find(|w| w.quantity == "alpha_at_staging_deg");
        assert_eq!(w.unwrap().max_ratio, f64::INFINITY);
        a[0].separations[0].alpha = 0.1;
        a[1].status = Status::Crashed;
        let c = compare(&a, &b);
        assert_eq!(c.status_differs, vec![1]);
        assert!(!c.within(1e9));
    }
}
