//! The reference trajectory: a converged solution of the reduced problem and its samples.
//! Sampling (sampling.rs), the summary and table (summary.rs) and the independent
//! re-integration (reintegration.rs) live beside it.

use super::problem::Problem;
use super::shooting::Shooting;
use super::start::{self, SolveSettings, StartError, StartLog};
use crate::model::Stage;
use nalgebra::DVector;
use serde::Serialize;

/// One output point of the reference (SI units and radians; costates normalised).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Sample {
    pub t: f64,
    pub stage: Stage,
    pub r: f64,
    pub phi: f64,
    pub v: f64,
    pub gamma: f64,
    pub m: f64,
    /// Costates (lambda_r, lambda_V, lambda_gamma, lambda_m), normalised units.
    pub lambda: [f64; 4],
    pub theta: f64,
    pub alpha: f64,
    pub beta: f64,
    pub lambda_q: f64,
    pub hamiltonian: f64,
    /// d^2 H / d theta^2 along the moment balance (Legendre-Clebsch: >= 0).
    pub h_theta_theta: f64,
    pub qbar: f64,
    pub mach: f64,
    pub thrust: f64,
    pub a: f64,
    pub e: f64,
    /// Time derivatives \[per s\] of (r, V, gamma, theta, beta) along the solution, for
    /// cubic Hermite interpolation (states from the equations of motion, controls by the
    /// chain rule through the optimality condition).
    pub rates: [f64; 5],
}

/// A solved reference.
#[derive(Clone, Debug)]
pub struct Reference {
    pub problem: Problem,
    pub settings: SolveSettings,
    pub shooting: Shooting,
    pub x: DVector<f64>,
    pub samples: Vec<Sample>,
    pub residual_norm: f64,
    pub newton_history: Vec<f64>,
    pub solve_seconds: f64,
    pub start_log: StartLog,
    /// LU factors of the shooting Jacobian at this solution (for chord warm re-solves).
    pub jacobian_lu: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
}

impl Reference {
    /// Solve from scratch (automatic start).
    pub fn solve(problem: &Problem, settings: &SolveSettings) -> Result<Self, StartError> {
        let t0 = std::time::Instant::now();
        let (sys, x, log, jac) = start::solve_from_scratch_with_jacobian(problem, settings)?;
        let mut r = Self::finish(sys, x, *settings, log.residual_history.clone(), log, t0);
        r.jacobian_lu = jac.map(|j| j.lu());
        Ok(r)
    }

    /// Re-solve a nearby problem warm-started from this solution.
    pub fn resolve(&self, problem: &Problem) -> Result<Self, StartError> {
        let t0 = std::time::Instant::now();
        let (sys, x) = start::resolve(
            problem,
            &self.shooting,
            &self.x,
            self.jacobian_lu.as_ref(),
            &self.settings.newton,
        )?;
        let hist = vec![sys.residual(&x).norm()];
        Ok(Self::finish(
            sys,
            x,
            self.settings,
            hist,
            StartLog::default(),
            t0,
        ))
    }

    fn finish(
        sys: Shooting,
        x: DVector<f64>,
        settings: SolveSettings,
        hist: Vec<f64>,
        log: StartLog,
        t0: std::time::Instant,
    ) -> Self {
        let residual_norm = sys.residual(&x).norm();
        let samples = super::sampling::sample(&sys, &x);
        Reference {
            problem: sys.problem,
            settings,
            shooting: sys,
            x,
            samples,
            residual_norm,
            newton_history: hist,
            solve_seconds: t0.elapsed().as_secs_f64(),
            start_log: log,
            jacobian_lu: None,
        }
    }

    /// Final sample.
    pub fn last(&self) -> &Sample {
        self.samples.last().expect("a reference has samples")
    }

    /// Index of the first stage-2 sample (staging is recorded on both sides), if any.
    pub fn stage2_index(&self) -> Option<usize> {
        if !self.problem.has_staging() {
            return None;
        }
        self.samples.iter().position(|s| s.stage == Stage::Two)
    }
}
