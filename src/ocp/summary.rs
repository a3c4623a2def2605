//! The reference's summary: the numbers of Table 4.1 and the checks that say the solution is
//! one (residual, H conditions, Legendre-Clebsch), and its Parquet table.

use super::reference::{Reference, Sample};
use crate::model::orbit::OrbitElements;
use crate::output::{Column, Table};
use serde::Serialize;

/// Summary numbers of a reference (the CLI contract's keys).
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceSummary {
    pub t_f_s: f64,
    pub m_f_kg: f64,
    /// Time of the first separation \[s\] (None for one stage).
    pub t_stage_s: Option<f64>,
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
    /// the true anomaly of insertion on the target orbit \[deg\], t_f (normalised).
    pub lambda_r0: f64,
    pub lambda_v0: f64,
    pub lambda_gamma0: f64,
    pub lambda_m0: f64,
    pub nu10: Option<f64>,
    pub insertion_anomaly_deg: f64,
    pub t_f_normalised: f64,
    /// The state at the first separation (None for one stage).
    pub stage_altitude_km: Option<f64>,
    pub stage_v_mps: Option<f64>,
    pub stage_gamma_deg: Option<f64>,
    pub stage_alpha_deg: Option<f64>,
}

impl Reference {
    pub fn summary(&self) -> ReferenceSummary {
        let re = self.problem.vehicle.def.planet.radius;
        let last = self.last();
        let el =
            OrbitElements::from_state(&self.problem.vehicle.def.planet, last.r, last.v, last.gamma);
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
        // lambda(t0) as the first arc starts (with a free gamma(t0), x[2] is gamma).
        let lambda0 = self.shooting.arc_starts(&self.x)[0].0;
        let is = self.stage2_index();
        let (t_stage, st) = match is {
            Some(i) => (Some(self.samples[i].t), Some(self.samples[i - 1])),
            None => (None, None),
        };
        // The jump of H across every separation (both sides are recorded).
        let h_jump = self
            .samples
            .windows(2)
            .filter(|w| w[0].stage != w[1].stage)
            .map(|w| (w[0].hamiltonian - w[1].hamiltonian).abs())
            .fold(0.0, f64::max);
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
            a_re: el.a / re,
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
            lambda_r0: lambda0[4],
            lambda_v0: lambda0[5],
            lambda_gamma0: lambda0[6],
            lambda_m0: lambda0[7],
            nu10: (c.stagings > 0).then(|| self.x[c.nu_staging(0)]),
            insertion_anomaly_deg: self.x[c.anomaly()].to_degrees(),
            t_f_normalised: self.x[c.t_f()],
            stage_altitude_km: st.map(|s| (s.r - re) / 1e3),
            stage_v_mps: st.map(|s| s.v),
            stage_gamma_deg: st.map(|s| s.gamma.to_degrees()),
            stage_alpha_deg: st.map(|s| s.alpha.to_degrees()),
        }
    }

    /// The sampled reference as a table (reference.parquet).
    pub fn table(&self) -> Table {
        let re = self.problem.vehicle.def.planet.radius;
        let s = &self.samples;
        let col = |f: &dyn Fn(&Sample) -> f64| s.iter().map(f).collect::<Vec<f64>>();
        let mut t = Table::default();
        t.push_f64("t_s", col(&|x| x.t));
        t.push(
            "stage",
            Column::I64(s.iter().map(|x| x.stage.number() as i64).collect()),
        );
        t.push_f64("r_m", col(&|x| x.r));
        t.push_f64("h_km", col(&|x| (x.r - re) / 1e3));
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
        t.push_f64("a_re", col(&|x| x.a / re));
        t.push_f64("e", col(&|x| x.e));
        t.meta("ascentmc_version", crate::build_info::VERSION);
        t.meta(
            "units",
            "SI; angles in degrees where the column says _deg; costates normalised \
            (Re, sqrt(Re g0), m_t, sqrt(Re/g0))",
        );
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
}
