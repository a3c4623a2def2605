//! The Schedule: all the closed loop (CPU or GPU) needs. Per stage, a uniform mass grid with
//! the reference r, V, gamma, theta, beta and the eight gains (two inner, six
//! neighboring-optimal), interpolated linearly in mass and extrapolated beyond its ends.

use crate::model::Stage;
use crate::output::{Column, OutputError, Table};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Names of the per-node quantities, in table order (SI units, radians; inner gains
/// non-dimensional with q scaled by tau_p; outer gains per m, per m/s, per rad).
pub(crate) const FIELDS: [&str; 15] = [
    "mass_kg",
    "r_m",
    "v_mps",
    "gamma_rad",
    "theta_rad",
    "beta_rad",
    "k_btheta",
    "k_bq",
    "k_br",
    "k_bv",
    "k_bgamma",
    "k_thetar",
    "k_thetav",
    "k_thetagamma",
    "q_ref_radps",
];

/// One stage of the schedule, nodes in flight order (mass decreasing).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageSchedule {
    pub stage: Stage,
    /// Columns by FIELDS index; every column has the same length.
    pub columns: Vec<Vec<f64>>,
}

/// The interpolated values at one mass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ScheduleValues {
    pub r: f64,
    pub v: f64,
    pub gamma: f64,
    pub theta: f64,
    pub beta: f64,
    pub k_btheta: f64,
    pub k_bq: f64,
    pub k_br: f64,
    pub k_bv: f64,
    pub k_bgamma: f64,
    pub k_thetar: f64,
    pub k_thetav: f64,
    pub k_thetagamma: f64,
    /// The reference's inertial pitch rate q = theta' - V cos(gamma) / r \[rad/s\] (used only
    /// with the pitch-rate reference; the paper flies q_ref = 0).
    pub q_ref: f64,
}

/// The whole schedule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    pub stages: Vec<StageSchedule>,
    /// Pitch time scale tau_p \[s\] of the inner gains (q is scaled by it).
    pub tau_p: f64,
    /// How it was built (variant, Iyy scale, perturbations, blow-up rule...), as JSON text.
    pub build_info: String,
    /// The staging of the problem the schedule was built for: stage 1 separates at this mass
    /// \[kg\] and drops `dropped_mass` \[kg\] (paper 2.1; ocp::Problem). The closed loop, CPU
    /// and GPU, takes its staging from here: one source.
    pub stage_mass: f64,
    pub dropped_mass: f64,
}

/// Where mass `m` falls among nodes of decreasing mass: the interval index i (clamped to the
/// first and last interval, so that values beyond the ends extrapolate linearly) and the
/// weight w of node i + 1. `uniform` says the nodes are evenly spaced (the index is then direct
/// instead of searched). The one place the closed loop's and the schedule builder's linear
/// interpolation in mass is written.
#[inline]
pub(crate) fn mass_interval(ms: &[f64], m: f64, uniform: bool) -> (usize, f64) {
    let n = ms.len();
    let i = if uniform {
        let u = (ms[0] - m) / (ms[0] - ms[n - 1]) * (n - 1) as f64;
        if u.is_nan() {
            0
        } else {
            (u.floor().max(0.0) as usize).min(n - 2)
        }
    } else {
        ms.partition_point(|&x| x > m).saturating_sub(1).min(n - 2)
    };
    (i, (m - ms[i]) / (ms[i + 1] - ms[i]))
}

/// Linear interpolation in mass over nodes of decreasing mass, extrapolated beyond the ends.
pub(crate) fn linear_in_mass(ms: &[f64], val: &[f64], m: f64) -> f64 {
    let (i, w) = mass_interval(ms, m, false);
    val[i] + w * (val[i + 1] - val[i])
}

impl StageSchedule {
    pub fn len(&self) -> usize {
        self.columns[0].len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn mass(&self) -> &[f64] {
        &self.columns[0]
    }

    /// Linear interpolation in mass, linear extrapolation beyond the ends.
    /// (Every stage holds at least two nodes, `Schedule::validate`.)
    #[inline(always)]
    pub fn at(&self, m: f64) -> ScheduleValues {
        let ms = self.mass();
        let n = ms.len();
        debug_assert!(
            n >= 2,
            "a schedule stage needs two nodes (Schedule::validate)"
        );
        // Nodes are uniform in mass, decreasing: the interval index is direct.
        let (i, w) = mass_interval(ms, m, true);
        let c = |k: usize| self.columns[k][i] + w * (self.columns[k][i + 1] - self.columns[k][i]);
        ScheduleValues {
            r: c(1),
            v: c(2),
            gamma: c(3),
            theta: c(4),
            beta: c(5),
            k_btheta: c(6),
            k_bq: c(7),
            k_br: c(8),
            k_bv: c(9),
            k_bgamma: c(10),
            k_thetar: c(11),
            k_thetav: c(12),
            k_thetagamma: c(13),
            q_ref: c(14),
        }
    }
}

impl Schedule {
    /// What the closed loop (CPU and shader) relies on: stage 2 present, every stage with at
    /// least two nodes of strictly decreasing, finite mass and columns of one length.
    pub fn validate(&self) -> Result<(), String> {
        if self.stage(Stage::Two).is_none() {
            return Err("the schedule has no stage 2".into());
        }
        for s in &self.stages {
            let n = s.len();
            if s.columns.len() != FIELDS.len() || s.columns.iter().any(|c| c.len() != n) {
                return Err(format!(
                    "stage {}: columns of unequal length",
                    s.stage.number()
                ));
            }
            if n < 2 {
                return Err(format!(
                    "stage {}: {n} node(s); interpolation in mass needs at least 2",
                    s.stage.number()
                ));
            }
            if s.mass().windows(2).any(|w| !(w[1] < w[0]))
                || s.mass().iter().any(|m| !m.is_finite())
            {
                return Err(format!(
                    "stage {}: node masses must be finite and strictly decreasing",
                    s.stage.number()
                ));
            }
        }
        Ok(())
    }

    pub fn stage(&self, stage: Stage) -> Option<&StageSchedule> {
        self.stages.iter().find(|s| s.stage == stage)
    }

    /// Values at mass `m` in `stage`.
    #[inline(always)]
    pub fn at(&self, stage: Stage, m: f64) -> ScheduleValues {
        self.stage(stage).expect("schedule has this stage").at(m)
    }

    /// As a table: one row per node, a `stage` column, metadata with tau_p and build info.
    pub fn table(&self) -> Table {
        let mut t = Table::default();
        t.push(
            "stage",
            Column::I64(
                self.stages
                    .iter()
                    .flat_map(|s| std::iter::repeat_n(s.stage.number() as i64, s.len()))
                    .collect(),
            ),
        );
        for (k, name) in FIELDS.iter().enumerate() {
            t.push_f64(
                name,
                self.stages
                    .iter()
                    .flat_map(|s| s.columns[k].iter().copied())
                    .collect(),
            );
        }
        t.meta("tau_p_s", format!("{:e}", self.tau_p));
        t.meta("tau_p_bits", format!("{}", self.tau_p.to_bits()));
        t.meta("stage_mass_bits", format!("{}", self.stage_mass.to_bits()));
        t.meta(
            "dropped_mass_bits",
            format!("{}", self.dropped_mass.to_bits()),
        );
        t.meta("build_info", self.build_info.clone());
        t.meta("ascentmc_version", env!("CARGO_PKG_VERSION"));
        t.meta(
            "interpolation",
            "linear in mass within a stage, linear extrapolation beyond its ends",
        );
        t
    }

    pub fn write_parquet(&self, path: &Path) -> Result<(), OutputError> {
        self.table().write_parquet(path)
    }

    /// Read a schedule written by `write_parquet` (bit-exact: f64 columns round-trip).
    pub fn read_parquet(path: &Path) -> Result<Schedule, OutputError> {
        let t = Table::read_parquet(path)?;
        let bad = |msg: &str| OutputError::Parquet {
            path: path.display().to_string(),
            msg: msg.to_string(),
        };
        let stage_col = t.f64("stage").ok_or_else(|| bad("no stage column"))?;
        let cols: Vec<Vec<f64>> = FIELDS
            .iter()
            .map(|f| t.f64(f).ok_or_else(|| bad(&format!("no column {f}"))))
            .collect::<Result<_, _>>()?;
        let mut stages = Vec::new();
        for (num, st) in [(1.0, Stage::One), (2.0, Stage::Two)] {
            let idx: Vec<usize> = (0..stage_col.len())
                .filter(|&i| stage_col[i] == num)
                .collect();
            if idx.is_empty() {
                continue;
            }
            stages.push(StageSchedule {
                stage: st,
                columns: cols
                    .iter()
                    .map(|c| idx.iter().map(|&i| c[i]).collect())
                    .collect(),
            });
        }
        let tau_p = t
            .meta_value("tau_p_bits")
            .and_then(|b| b.parse::<u64>().ok())
            .map(f64::from_bits)
            .ok_or_else(|| bad("no tau_p_bits metadata"))?;
        let bits = |k: &str| {
            t.meta_value(k)
                .and_then(|b| b.parse::<u64>().ok())
                .map(f64::from_bits)
                .ok_or_else(|| bad(&format!("no {k} metadata")))
        };
        let s = Schedule {
            stages,
            tau_p,
            build_info: t.meta_value("build_info").unwrap_or("").to_string(),
            stage_mass: bits("stage_mass_bits")?,
            dropped_mass: bits("dropped_mass_bits")?,
        };
        s.validate().map_err(|m| bad(&m))?;
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stage(stage: Stage, masses: &[f64]) -> StageSchedule {
        let mut columns = vec![vec![0.0; masses.len()]; FIELDS.len()];
        columns[0] = masses.to_vec();
        StageSchedule { stage, columns }
    }

    #[test]
    fn a_schedule_the_closed_loop_cannot_interpolate_is_refused() {
        let ok = Schedule {
            stages: vec![
                stage(Stage::One, &[3.0, 2.0]),
                stage(Stage::Two, &[2.0, 1.0]),
            ],
            tau_p: 6.0,
            build_info: String::new(),
            stage_mass: 2.5,
            dropped_mass: 0.5,
        };
        assert!(ok.validate().is_ok());
        let one_node = Schedule {
            stages: vec![stage(Stage::Two, &[2.0])],
            ..ok.clone()
        };
        assert!(one_node.validate().unwrap_err().contains("1 node"));
        let rising = Schedule {
            stages: vec![stage(Stage::Two, &[1.0, 2.0])],
            ..ok.clone()
        };
        assert!(rising
            .validate()
            .unwrap_err()
            .contains("strictly decreasing"));
        let no_stage2 = Schedule {
            stages: vec![stage(Stage::One, &[3.0, 2.0])],
            ..ok
        };
        assert!(no_stage2.validate().unwrap_err().contains("no stage 2"));
    }
}
