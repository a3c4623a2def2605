//! The reference trajectory: a converged solution of the reduced problem, sampled for output,
//! with the checks that say it is one (residual, H conditions, Legendre-Clebsch, an
//! independent re-integration).

use super::hamiltonian::{controls, hamiltonian_at, rates};
use super::problem::Problem;
use super::shooting::Shooting;
use super::start::{self, SolveSettings, StartError, StartLog};
use crate::model::orbit::OrbitElements;
use crate::model::{constants::RE, scales, Stage};
use crate::output::{Column, Table};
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

/// Summary numbers of a reference (the CLI contract's keys).
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceSummary {
    pub t_f_s: f64,
    pub m_f_kg: f64,
    pub t_stage_s: f64,
    pub perigee_km: f64,
    pub apogee_km: f64,
    pub a_re: f64,
    pub e: f64,
    pub max_gimbal_deg: f64,
    pub max_gimbal_t_s: f64,
    pub max_qbar_pa: f64,
    pub residual_norm: f64,
    pub solve_seconds: f64,
    pub newton_iterations: usize,
    /// |H(t_s-) - H(t_s+)| and |H(t_f)|, normalised.
    pub h_jump_at_staging: f64,
    pub h_final: f64,
    /// Largest |H| anywhere on the path (H is constant, zero, on an optimal path).
    pub h_max_abs: f64,
    /// Smallest d^2 H / d theta^2 on the path and the largest violation (0 if none).
    pub legendre_clebsch_min: f64,
    pub legendre_clebsch_max_violation: f64,
    /// The unknowns: lambda_r, lambda_V, lambda_gamma, lambda_m at t0 (normalised), nu_10,
    /// nu_12, nu_13, t_f (normalised).
    pub lambda_r0: f64,
    pub lambda_v0: f64,
    pub lambda_gamma0: f64,
    pub lambda_m0: f64,
    pub nu10: f64,
    pub nu12: f64,
    pub nu13: f64,
    pub t_f_normalised: f64,
    /// Staging state.
    pub stage_altitude_km: f64,
    pub stage_v_mps: f64,
    pub stage_gamma_deg: f64,
    pub stage_alpha_deg: f64,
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
        let samples = sample(&sys, &x);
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

    pub fn summary(&self) -> ReferenceSummary {
        let last = self.last();
        let el = OrbitElements::from_state(last.r, last.v, last.gamma);
        let (imax, _) = self
            .samples
            .iter()
            .enumerate()
            .fold((0, -1.0), |acc, (i, s)| {
                if s.beta.abs() > acc.1 {
                    (i, s.beta.abs())
                } else {
                    acc
                }
            });
        let c = self.shooting.cols;
        let is = self.stage2_index();
        let (t_stage, h_jump, st) = match is {
            Some(i) => (
                self.samples[i].t,
                (self.samples[i - 1].hamiltonian - self.samples[i].hamiltonian).abs(),
                Some(self.samples[i - 1]),
            ),
            None => (f64::NAN, 0.0, None),
        };
        let lc_min = self
            .samples
            .iter()
            .map(|s| s.h_theta_theta)
            .fold(f64::INFINITY, f64::min);
        ReferenceSummary {
            t_f_s: last.t,
            m_f_kg: last.m,
            t_stage_s: t_stage,
            perigee_km: el.perigee_alt / 1e3,
            apogee_km: el.apogee_alt / 1e3,
            a_re: el.a / RE,
            e: el.e,
            max_gimbal_deg: self.samples[imax].beta.abs().to_degrees(),
            max_gimbal_t_s: self.samples[imax].t,
            max_qbar_pa: self.samples.iter().map(|s| s.qbar).fold(0.0, f64::max),
            residual_norm: self.residual_norm,
            solve_seconds: self.solve_seconds,
            newton_iterations: self.newton_history.len(),
            h_jump_at_staging: h_jump,
            h_final: last.hamiltonian.abs(),
            h_max_abs: self
                .samples
                .iter()
                .map(|s| s.hamiltonian.abs())
                .fold(0.0, f64::max),
            legendre_clebsch_min: lc_min,
            legendre_clebsch_max_violation: (-lc_min).max(0.0),
            lambda_r0: self.x[0],
            lambda_v0: self.x[1],
            lambda_gamma0: self.x[2],
            lambda_m0: self.x[3],
            nu10: c.nu10().map(|i| self.x[i]).unwrap_or(0.0),
            nu12: self.x[c.nu12()],
            nu13: self.x[c.nu13()],
            t_f_normalised: self.x[c.t_f()],
            stage_altitude_km: st.map(|s| (s.r - RE) / 1e3).unwrap_or(f64::NAN),
            stage_v_mps: st.map(|s| s.v).unwrap_or(f64::NAN),
            stage_gamma_deg: st.map(|s| s.gamma.to_degrees()).unwrap_or(f64::NAN),
            stage_alpha_deg: st.map(|s| s.alpha.to_degrees()).unwrap_or(f64::NAN),
        }
    }

    /// The sampled reference as a table (reference.parquet).
    pub fn table(&self) -> Table {
        let s = &self.samples;
        let col = |f: &dyn Fn(&Sample) -> f64| s.iter().map(f).collect::<Vec<f64>>();
        let mut t = Table::default();
        t.push_f64("t_s", col(&|x| x.t));
        t.push(
            "stage",
            Column::I64(s.iter().map(|x| x.stage.number() as i64).collect()),
        );
        t.push_f64("r_m", col(&|x| x.r));
        t.push_f64("h_km", col(&|x| (x.r - RE) / 1e3));
        t.push_f64("phi_rad", col(&|x| x.phi));
        t.push_f64("v_mps", col(&|x| x.v));
        t.push_f64("gamma_deg", col(&|x| x.gamma.to_degrees()));
        t.push_f64("m_kg", col(&|x| x.m));
        t.push_f64("lambda_r", col(&|x| x.lambda[0]));
        t.push_f64("lambda_v", col(&|x| x.lambda[1]));
        t.push_f64("lambda_gamma", col(&|x| x.lambda[2]));
        t.push_f64("lambda_m", col(&|x| x.lambda[3]));
        t.push_f64("theta_deg", col(&|x| x.theta.to_degrees()));
        t.push_f64("alpha_deg", col(&|x| x.alpha.to_degrees()));
        t.push_f64("beta_deg", col(&|x| x.beta.to_degrees()));
        t.push_f64("lambda_q", col(&|x| x.lambda_q));
        t.push_f64("hamiltonian", col(&|x| x.hamiltonian));
        t.push_f64("h_theta_theta", col(&|x| x.h_theta_theta));
        t.push_f64("qbar_pa", col(&|x| x.qbar));
        t.push_f64("mach", col(&|x| x.mach));
        t.push_f64("thrust_n", col(&|x| x.thrust));
        t.push_f64("a_re", col(&|x| x.a / RE));
        t.push_f64("e", col(&|x| x.e));
        t.meta("ascentmc_version", env!("CARGO_PKG_VERSION"));
        t.meta("units", "SI; angles in degrees where the column says _deg; costates normalised (Re, sqrt(Re g0), m_t, sqrt(Re/g0))");
        t.meta(
            "solver_settings",
            serde_json::to_string(&self.settings).unwrap_or_default(),
        );
        t.meta(
            "problem",
            serde_json::to_string(&self.problem).unwrap_or_default(),
        );
        t.meta("residual_norm", format!("{:e}", self.residual_norm));
        t.meta(
            "integrator",
            format!(
                "RK4, fixed steps per shooting arc, {:?}",
                self.shooting.layout.steps
            ),
        );
        t
    }

    /// Fly the solved controls open-loop with an independent integrator and code path: the
    /// dimensional reduced equations (dynamics::reduced_rhs), theta(t) and beta(t) interpolated
    /// (cubic Hermite) from the samples, adaptive Dormand-Prince 5(4) at rtol 1e-11. Returns the
    /// largest differences at the final time: (|dr| m, |dV| m/s, |dgamma| rad, |dm| kg).
    pub fn reintegration_check(&self) -> [f64; 4] {
        let x = self.reintegrated_final_state();
        let l = self.last();
        [
            (x[0] - l.r).abs(),
            (x[2] - l.v).abs(),
            (x[3] - l.gamma).abs(),
            (x[4] - l.m).abs(),
        ]
    }

    /// The final (r, phi, V, gamma, m) of the independent re-integration (see
    /// `reintegration_check`).
    pub fn reintegrated_final_state(&self) -> [f64; 5] {
        use crate::dynamics::reduced_rhs;
        let veh = self.problem.vehicle;
        let s = &self.samples;
        let is = self.stage2_index().unwrap_or(0);
        let segments: Vec<(usize, usize, Stage)> = if self.problem.has_staging() {
            vec![(0, is - 1, Stage::One), (is, s.len() - 1, Stage::Two)]
        } else {
            vec![(0, s.len() - 1, Stage::Two)]
        };
        let mut x = [s[0].r, s[0].phi, s[0].v, s[0].gamma, s[0].m];
        for (a, b, stage) in segments {
            if a != 0 {
                x[4] = s[a].m; // the staging mass drop
            }
            let ctrl = |t: f64| -> (f64, f64) {
                let i = match s[a..=b].binary_search_by(|p| p.t.partial_cmp(&t).unwrap()) {
                    Ok(i) => (a + i).min(b - 1),
                    Err(i) => (a + i).saturating_sub(1).clamp(a, b - 1),
                };
                let (p0, p1) = (&s[i], &s[i + 1]);
                let h = p1.t - p0.t;
                let u = ((t - p0.t) / h).clamp(0.0, 1.0);
                // Hermite with finite-difference slopes (Catmull-Rom), within the segment.
                let slope = |j: usize, f: &dyn Fn(&Sample) -> f64| {
                    let (l, r) = (j.max(a + 1) - 1, (j + 1).min(b));
                    (f(&s[r]) - f(&s[l])) / (s[r].t - s[l].t)
                };
                let herm = |f: &dyn Fn(&Sample) -> f64| {
                    crate::integrate::hermite(f(p0), slope(i, f), f(p1), slope(i + 1, f), h, u)
                };
                (herm(&|p| p.theta), herm(&|p| p.beta))
            };
            let mut f = |t: f64, x: &[f64; 5]| {
                let (th, be) = ctrl(t);
                reduced_rhs(&veh, stage, x, th, be)
            };
            x = crate::integrate::dopri5(
                &mut f,
                s[a].t,
                s[b].t,
                &x,
                1e-11,
                &[1e-6, 1e-12, 1e-9, 1e-12, 1e-6],
            );
        }
        x
    }
}

/// Sample a converged shooting solution at every integration step of every arc (both sides
/// of staging), integrating phi alongside.
pub fn sample(sys: &Shooting, x: &DVector<f64>) -> Vec<Sample> {
    let (ls, vs, ts, ms) = (
        scales::LENGTH,
        scales::velocity(),
        scales::time(),
        scales::MASS,
    );
    let mut out = Vec::new();
    let mut t = 0.0;
    let mut phi = 0.0;
    let mut k_arc = 0;
    for (y0, ph, dur, steps) in sys.arc_starts(x) {
        let h = 1.0 / steps as f64;
        let mut y = y0;
        let f = |y: &[f64; 8]| rates(&ph, y).map(|v| v * dur);
        let phidot = |y: &[f64; 8]| dur * y[1] * y[2].cos() / y[0];
        let record = |y: &[f64; 8], t: f64, phi: f64, out: &mut Vec<Sample>| {
            let c = controls(&ph, y);
            let (r, v, m) = (y[0] * ls, y[1] * vs, y[3] * ms);
            let fo = ph.vehicle.forces(ph.stage, r, v, c.alpha);
            let el = OrbitElements::from_state(r, v, y[2]);
            // Directional derivative along the flow: y + eps y'.
            let yd0 = rates(&ph, y);
            let yd: [num_dual::Dual64; 8] =
                std::array::from_fn(|i| num_dual::Dual64::new(y[i], yd0[i]));
            let ad = super::hamiltonian::alpha_of(&ph, &yd);
            let zd = [yd[0], yd[1], yd[2], yd[3]];
            let (_, bd) = super::hamiltonian::normalised_rates(&ph, &zd, ad);
            let rates_si = [
                yd0[0] * ls / ts,
                yd0[1] * vs / ts,
                yd0[2] / ts,
                (yd0[2] + ad.eps) / ts,
                bd.eps / ts,
            ];
            out.push(Sample {
                rates: rates_si,
                t: t * ts,
                stage: ph.stage,
                r,
                phi,
                v,
                gamma: y[2],
                m,
                lambda: [y[4], y[5], y[6], y[7]],
                theta: y[2] + c.alpha,
                alpha: c.alpha,
                beta: c.beta,
                lambda_q: c.lambda_q,
                hamiltonian: hamiltonian_at(&ph, y),
                h_theta_theta: c.h_alpha_alpha,
                qbar: fo.qbar,
                mach: fo.mach,
                thrust: fo.thrust,
                a: el.a,
                e: el.e,
            });
        };
        record(&y, t, phi, &mut out);
        // The arc's state and costates with phi alongside (phi feeds nothing back).
        let mut g = |_t: f64, w: &[f64; 9]| {
            let y: [f64; 8] = std::array::from_fn(|i| w[i]);
            let d = f(&y);
            std::array::from_fn::<f64, 9, _>(|i| if i < 8 { d[i] } else { phidot(&y) })
        };
        for k in 0..steps {
            let w: [f64; 9] = std::array::from_fn(|i| if i < 8 { y[i] } else { phi });
            let wn = crate::integrate::rk4_step(&mut g, 0.0, &w, h);
            y = std::array::from_fn(|i| wn[i]);
            phi = wn[8];
            if k + 1 < steps {
                record(&y, t + dur * (k + 1) as f64 * h, phi, &mut out);
            }
        }
        t += dur;
        // An interior arc end is recorded by the next arc's start (its shooting node), except
        // at staging (the state before the jump) and at the final time.
        k_arc += 1;
        if k_arc == sys.layout.n1 || k_arc == sys.layout.arcs() {
            record(&y, t, phi, &mut out);
        }
    }
    out
}
