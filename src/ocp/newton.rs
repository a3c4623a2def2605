//! Damped Newton's method with an exact Jacobian and a backtracking line search on |F|.

use super::shooting::Shooting;
use nalgebra::{DMatrix, DVector};

/// Settings of the root finder.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct NewtonSettings {
    /// Converged when |F|_2 <= tol (normalised units).
    pub tol: f64,
    pub max_iter: usize,
    /// Give up when |F| has not halved over this many iterations (0: never). The automatic
    /// start sets it on its first attempt, which has a fallback (the continuation): from a
    /// start that good, damped Newton halves |F| every iteration or two, and a stall means the
    /// start is too far.
    pub stall_window: usize,
    /// The wall-clock guard: past it, the solve stops unconverged, saying so (set by each
    /// solve from its time limit; None: no guard).
    #[serde(skip)]
    pub deadline: Option<Deadline>,
}

/// A solve's wall-clock guard: when it ends and the limit it came from.
#[derive(Clone, Copy, Debug)]
pub struct Deadline {
    pub at: std::time::Instant,
    pub limit_s: f64,
}

impl Deadline {
    /// A guard `limit_s` from now.
    pub fn after(limit_s: f64) -> Deadline {
        Deadline {
            at: std::time::Instant::now()
                + std::time::Duration::from_secs_f64(limit_s.clamp(0.0, 1e9)),
            limit_s,
        }
    }

    /// Why a solve stopped, where the guard has passed.
    pub fn passed(self) -> Option<String> {
        (std::time::Instant::now() > self.at).then(|| {
            format!(
                "stopped by the wall-clock guard: the solve's time limit of {} s passed",
                crate::output::human(self.limit_s)
            )
        })
    }
}

/// Why `settings`' guard stopped a solve, if it has passed.
pub(crate) fn guard_passed(settings: &NewtonSettings) -> Option<String> {
    settings.deadline.and_then(Deadline::passed)
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            tol: 1e-11,
            max_iter: 40,
            stall_window: 0,
            deadline: None,
        }
    }
}

/// The result of one Newton solve: the last iterate, |F| at every iteration, and whether it
/// converged.
#[derive(Clone, Debug)]
pub struct NewtonOutcome {
    pub x: DVector<f64>,
    /// The Jacobian at the returned iterate when it was computed there (converged case).
    pub jacobian: Option<DMatrix<f64>>,
    pub history: Vec<f64>,
    pub converged: bool,
    pub why: String,
}

/// Solve F(x) = 0 from `x0`.
pub fn solve(sys: &Shooting, x0: DVector<f64>, settings: &NewtonSettings) -> NewtonOutcome {
    let mut x = x0;
    let mut history = Vec::new();
    for _ in 0..settings.max_iter {
        if let Some(why) = guard_passed(settings) {
            return NewtonOutcome {
                x,
                jacobian: None,
                history,
                converged: false,
                why,
            };
        }
        let (f, j) = sys.residual_and_jacobian(&x);
        let norm = f.norm();
        history.push(norm);
        if !norm.is_finite() {
            return NewtonOutcome {
                x,
                jacobian: None,
                history,
                converged: false,
                why: "non-finite residual".into(),
            };
        }
        if norm <= settings.tol {
            return NewtonOutcome {
                x,
                jacobian: Some(j),
                history,
                converged: true,
                why: "converged".into(),
            };
        }
        // Far from quadratic convergence: |F| not halved in `stall_window` iterations.
        let (n, w) = (history.len(), settings.stall_window);
        if w > 0 && n > w && norm > 0.5 * history[n - 1 - w] {
            return NewtonOutcome {
                x,
                jacobian: None,
                history,
                converged: false,
                why: format!(
                    "stalled at |F| = {norm:.3e}: not halved in {w} iterations (tolerance \
                     {:.1e})",
                    settings.tol
                ),
            };
        }
        // A non-finite Jacobian would send the SVD fallback into an endless iteration.
        if !j.iter().all(|v| v.is_finite()) {
            return NewtonOutcome {
                x,
                jacobian: None,
                history,
                converged: false,
                why: "non-finite Jacobian".into(),
            };
        }
        let dx = match j.clone().lu().solve(&(-&f)) {
            Some(dx) if dx.iter().all(|v| v.is_finite()) => dx,
            _ => match j.svd(true, true).solve(&(-&f), 1e-14) {
                Ok(dx) => dx,
                Err(e) => {
                    return NewtonOutcome {
                        x,
                        jacobian: None,
                        history,
                        converged: false,
                        why: format!("singular Jacobian: {e}"),
                    }
                }
            },
        };
        let mut lambda = 1.0;
        let mut accepted = false;
        while lambda > 1e-6 {
            let xn = &x + &dx * lambda;
            let fn_ = sys.residual(&xn).norm();
            if fn_.is_finite() && fn_ < (1.0 - 1e-4 * lambda) * norm {
                x = xn;
                accepted = true;
                break;
            }
            lambda *= 0.5;
        }
        if !accepted {
            // Not converged, whatever |F| is: the tolerance is the contract.
            return NewtonOutcome {
                x,
                jacobian: None,
                history,
                converged: false,
                why: format!(
                    "line search failed at |F| = {norm:.3e} (tolerance {:.1e})",
                    settings.tol
                ),
            };
        }
    }
    let f = sys.residual(&x).norm();
    history.push(f);
    let converged = f <= settings.tol;
    NewtonOutcome {
        x,
        jacobian: None,
        history,
        converged,
        why: if converged {
            "converged".into()
        } else {
            "iteration limit".into()
        },
    }
}

/// Chord iterations for a warm re-solve: the Jacobian of a nearby solved problem, factored
/// once, with only residual evaluations per iteration. Stops (unconverged) as soon as an
/// iteration fails to halve |F|; the caller then falls back to Newton.
pub(crate) fn chord(
    sys: &Shooting,
    x0: DVector<f64>,
    lu: &nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    settings: &NewtonSettings,
) -> NewtonOutcome {
    let mut x = x0;
    let mut history = Vec::new();
    let mut f = sys.residual(&x);
    for _ in 0..settings.max_iter {
        let norm = f.norm();
        history.push(norm);
        if !norm.is_finite() || guard_passed(settings).is_some() {
            break;
        }
        if norm <= settings.tol {
            return NewtonOutcome {
                x,
                jacobian: None,
                history,
                converged: true,
                why: "converged (chord)".into(),
            };
        }
        let Some(dx) = lu.solve(&(-&f)) else { break };
        let xn = &x + dx;
        let fnew = sys.residual(&xn);
        if !(fnew.norm() < 0.5 * norm) {
            break;
        }
        x = xn;
        f = fnew;
    }
    NewtonOutcome {
        x,
        jacobian: None,
        history,
        converged: false,
        why: "chord iterations stalled".into(),
    }
}
