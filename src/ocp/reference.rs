//! The reference trajectory: a converged solution of the reduced problem and its samples.
//! The samples (samples.rs), the summary and table (summary.rs) and the independent
//! re-integration (reintegration.rs) live beside it.

use super::problem::Problem;
pub use super::samples::Sample;
use super::shooting::Shooting;
use super::start::{self, SolveSettings, StartError, StartLog};
use crate::model::Stage;
use nalgebra::DVector;

/// `settings` with Newton's deadline at their time limit from now (one solve's guard).
fn guarded(settings: &SolveSettings) -> SolveSettings {
    let mut g = *settings;
    g.newton.deadline = Some(super::newton::Deadline::after(settings.time_limit_s));
    g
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
        let r = Self::solve_extremal(problem, settings)?;
        let burnout = problem.vehicle.def.empty_mass();
        if r.last().m < burnout {
            return Err(StartError::Propellant {
                m_f: r.last().m,
                burnout,
            });
        }
        r.check_in_tables()?;
        Ok(r)
    }

    /// The converged extremal from scratch, before the checks of `solve` (the propellant
    /// and the tables): a step on the way to another optimum (`hand_over`) may burn past
    /// burnout or leave a table where the optimum does not.
    pub(crate) fn solve_extremal(
        problem: &Problem,
        settings: &SolveSettings,
    ) -> Result<Self, StartError> {
        let t0 = std::time::Instant::now();
        let guarded = guarded(settings);
        if let Some((layout, x)) = super::hand_over::seed(problem, settings) {
            let sys = Shooting::new(*problem, layout);
            let out = super::newton::solve(&sys, x, &guarded.newton);
            if out.converged {
                let log = StartLog {
                    residual_history: out.history,
                    ..StartLog::default()
                };
                return Ok(Self::started((sys, out.x, log, out.jacobian), settings, t0));
            }
        }
        let solved = start::solve_from_scratch_with_jacobian(problem, &guarded)?;
        Ok(Self::started(solved, settings, t0))
    }

    /// The automatic start's first attempt alone (`start::first_attempt`): the extremal where
    /// Newton from the flown guess converges on the full problem, without the continuation.
    pub(crate) fn first_attempt(problem: &Problem, settings: &SolveSettings) -> Option<Self> {
        let t0 = std::time::Instant::now();
        let solved = start::first_attempt(problem, &guarded(settings))?.ok()?;
        Some(Self::started(solved, settings, t0))
    }

    /// The reference of a started solve, with the LU factors of its Jacobian where Newton
    /// computed one.
    fn started(s: start::Started, settings: &SolveSettings, t0: std::time::Instant) -> Self {
        let (sys, x, log, jac) = s;
        let mut r = Self::finish(sys, x, *settings, log.residual_history.clone(), log, t0);
        r.jacobian_lu = jac.map(|j| j.lu());
        r
    }

    /// Every sample within its stage's aerodynamic table (or below the table's clamp floor of
    /// dynamic pressure): an optimum flown on clamped coefficients is not the vehicle's.
    fn check_in_tables(&self) -> Result<(), StartError> {
        let def = self.problem.vehicle.def;
        for s in &self.samples {
            let Some(tab) = def.aero_table(s.stage.index()) else {
                continue;
            };
            let alpha_deg = s.alpha.to_degrees();
            if !tab.contains(s.mach, alpha_deg) && s.qbar >= tab.clamp_below_qbar_pa {
                let ends = |k: &[f64]| (k[0], k[k.len() - 1]);
                return Err(StartError::OutOfTable {
                    stage: s.stage.number(),
                    t: s.t,
                    mach: s.mach,
                    alpha_deg,
                    qbar: s.qbar,
                    mach_range: ends(&tab.mach),
                    alpha_range: ends(&tab.alpha_deg),
                });
            }
        }
        Ok(())
    }

    /// Re-solve a nearby problem warm-started from this solution, within the solve's time
    /// limit from now.
    pub fn resolve(&self, problem: &Problem) -> Result<Self, StartError> {
        self.resolve_until(
            problem,
            super::newton::Deadline::after(self.settings.time_limit_s),
        )
    }

    /// `resolve`, stopping at `deadline` (the gains' re-solves share one).
    pub fn resolve_until(
        &self,
        problem: &Problem,
        deadline: super::newton::Deadline,
    ) -> Result<Self, StartError> {
        let t0 = std::time::Instant::now();
        let newton = super::newton::NewtonSettings {
            deadline: Some(deadline),
            ..self.settings.newton
        };
        let (sys, x) = start::resolve(
            problem,
            &self.shooting,
            &self.x,
            self.jacobian_lu.as_ref(),
            &newton,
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
        let samples = super::samples::sample(&sys, &x);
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

    /// Index of the first sample after the first separation (staging is recorded on both
    /// sides), if the reference crosses one.
    pub fn stage2_index(&self) -> Option<usize> {
        if !self.problem.has_staging() {
            return None;
        }
        let first = self.problem.start.stage;
        self.samples.iter().position(|s| s.stage != first)
    }

    /// The samples of `stage` (both sides of each separation are recorded: a stage's range
    /// starts at its own copy of the staging point); empty where the reference does not fly it.
    pub fn stage_range(&self, stage: Stage) -> std::ops::Range<usize> {
        let lo = self.samples.partition_point(|s| s.stage < stage);
        let hi = self.samples.partition_point(|s| s.stage <= stage);
        lo..hi
    }
}
