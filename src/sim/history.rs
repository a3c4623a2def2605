//! A run's time history as a table (`simulate --history`).

use super::run::{gimbal_limit_text, HistoryRow, RunParams, SimSettings};
use crate::output::{Column, Table};

/// The time history of one closed-loop run as a table (`ascentmc simulate --history`);
/// altitudes above the planet radius `re` \[m\].
pub(crate) fn history_table(h: &[HistoryRow], p: &RunParams, s: &SimSettings, re: f64) -> Table {
    let col = |f: &dyn Fn(&HistoryRow) -> f64| h.iter().map(f).collect::<Vec<f64>>();
    let mut t = Table::default();
    t.push_f64("t_s", col(&|r| r.t));
    t.push(
        "stage",
        Column::I64(h.iter().map(|r| r.stage as i64).collect()),
    );
    t.push_f64("r_m", col(&|r| r.x[0]));
    t.push_f64("h_km", col(&|r| (r.x[0] - re) / 1e3));
    t.push_f64("phi_rad", col(&|r| r.x[1]));
    t.push_f64("v_mps", col(&|r| r.x[2]));
    t.push_f64("gamma_deg", col(&|r| r.x[3].to_degrees()));
    t.push_f64("m_kg", col(&|r| r.x[4]));
    t.push_f64("theta_deg", col(&|r| r.x[5].to_degrees()));
    t.push_f64("q_degps", col(&|r| r.x[6].to_degrees()));
    t.push_f64("alpha_deg", col(&|r| r.alpha.to_degrees()));
    t.push_f64("beta_deg", col(&|r| r.beta.to_degrees()));
    t.push_f64("beta_cmd_deg", col(&|r| r.beta_cmd.to_degrees()));
    t.push_f64("theta_cmd_deg", col(&|r| r.theta_cmd.to_degrees()));
    t.push_f64("qbar_pa", col(&|r| r.qbar));
    t.push_f64(
        "qbar_alpha_pa_deg",
        col(&|r| r.qbar * r.alpha.abs().to_degrees()),
    );
    t.push_f64("a_re", col(&|r| r.a / re));
    t.push_f64("e", col(&|r| r.e));
    t.meta("run_params", serde_json::to_string(p).unwrap_or_default());
    t.meta("sim_settings", serde_json::to_string(s).unwrap_or_default());
    t.meta("integrator", super::run::describe(s));
    t.meta("gimbal_limit_deg", gimbal_limit_text(s.gimbal_limit));
    t.meta("ascentmc_version", crate::build_info::VERSION);
    t
}
