//! The Schedule: all the closed loop (CPU or GPU) needs. Per stage, a uniform mass grid with
//! the reference r, V, gamma, theta, beta and the eight gains (two inner, six
//! neighboring-optimal), interpolated linearly in mass and extrapolated beyond its ends.

use crate::model::{Stage, MAX_STAGES};
use crate::num::{lane_struct, Lanes, Mask};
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

lane_struct! {
    /// The interpolated values at one mass (FIELDS after the mass), for one run or for lanes.
    pub struct ScheduleValues<R> {
        pub r: R,
        pub v: R,
        pub gamma: R,
        pub theta: R,
        pub beta: R,
        pub k_btheta: R,
        pub k_bq: R,
        pub k_br: R,
        pub k_bv: R,
        pub k_bgamma: R,
        pub k_thetar: R,
        pub k_thetav: R,
        pub k_thetagamma: R,
        /// The reference's inertial pitch rate q = theta' - V cos(gamma) / r \[rad/s\] (used
        /// only with the pitch-rate reference; the paper flies q_ref = 0).
        pub q_ref: R,
    }
}

/// The whole schedule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    pub stages: Vec<StageSchedule>,
    /// Pitch time scale tau_p \[s\] of the inner gains (q is scaled by it).
    pub tau_p: f64,
    /// How it was built (variant, Iyy scale, perturbations, blow-up rule...), as JSON text.
    pub build_info: String,
    /// The stagings of the vehicle the schedule was built for, in order: each stage but the
    /// last separates at its burnout mass \[kg\] and drops a mass \[kg\] (paper 2.1: 936 518
    /// and 98 582 kg; VehicleDef::separations). The closed loop, CPU and GPU, takes its
    /// staging from here: one source.
    pub separations: Vec<[f64; 2]>,
}

/// Where mass `m` falls among nodes of decreasing mass: the interval index i (clamped to the
/// first and last interval, so that values beyond the ends extrapolate linearly) and the
/// weight w of node i + 1 (the schedule builder's interpolation; the closed loop's is
/// `ScheduleRows::at`, direct on the uniform grid).
#[inline]
pub(crate) fn mass_interval(ms: &[f64], m: f64) -> (usize, f64) {
    let n = ms.len();
    let i = ms.partition_point(|&x| x > m).saturating_sub(1).min(n - 2);
    (i, (m - ms[i]) / (ms[i + 1] - ms[i]))
}

/// Linear interpolation in mass over nodes of decreasing mass, extrapolated beyond the ends.
pub(crate) fn linear_in_mass(ms: &[f64], val: &[f64], m: f64) -> f64 {
    let (i, w) = mass_interval(ms, m);
    val[i] + w * (val[i + 1] - val[i])
}

/// Values per row of `ScheduleRows` (FIELDS, padded).
const ROW: usize = 16;

/// Values after the mass in a row (FIELDS[1..]).
const VALUES: usize = 14;

/// The schedule as the closed loop reads it (CPU, one run or lanes): node rows, stage 1 then
/// stage 2, FIELDS order (mass first), ROW values each, so that a run's two nodes are two
/// contiguous rows.
#[derive(Clone, Debug)]
pub(crate) struct ScheduleRows {
    rows: Vec<f64>,
    /// Per stage (index 0: stage 1, ...).
    stages: [StageIndex<f64>; MAX_STAGES],
    /// Pitch time scale tau_p \[s\] of the inner gains.
    pub tau_p: f64,
}

lane_struct! {
    /// Where a run's stage lies in `ScheduleRows`: its first row, its last interval (n - 2),
    /// the mass at its first node, its mass span (first - last) and its interval count n - 1.
    /// Integers are held as f64 (exact), so that lanes compute their intervals lane-wise.
    pub(crate) struct StageIndex<R> {
        pub first_row: R,
        pub last_interval: R,
        pub m_first: R,
        pub m_span: R,
        pub intervals: R,
    }
}

/// Each lane's schedule interval as last read: its key (the offset of its first row), the mass
/// at its start and the mass step, the values at its start and their steps to the next node.
/// A run's mass moves by a fraction of an interval per step, so its rows are read again (and
/// blended into the registers) only when it enters another interval, about one evaluation in
/// twenty.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cursor<R> {
    key: R,
    m0: R,
    dm: R,
    lo: [R; VALUES],
    step: [R; VALUES],
}

impl<R: Lanes> Cursor<R> {
    /// Nothing read yet (NaN keys match no row).
    pub fn new() -> Self {
        Cursor {
            key: R::splat(f64::NAN),
            m0: R::splat(0.0),
            dm: R::splat(1.0),
            lo: [R::splat(0.0); VALUES],
            step: [R::splat(0.0); VALUES],
        }
    }
}

/// A node within this fraction of an interval below the mass is behind it, not ahead (a step
/// that landed on a node, give or take round-off, does not take a sliver of a step to it).
pub(crate) const NODE_TOL: f64 = 1e-4;

impl<R: Lanes> StageIndex<R> {
    /// The mass of the next interior node below `mass` in each lane \[kg\] (where the law's
    /// linear interpolation changes slope; the end nodes are not kinks, the law extrapolates
    /// the end intervals), -inf where none is ahead: node k = floor(u + NODE_TOL) + 1 (at
    /// least 1) of u = (m_first - m) / span x (n - 1), at m_first - span k / (n - 1), while
    /// k <= n - 2.
    #[inline(always)]
    pub fn next_node(&self, mass: R) -> R {
        let u = (self.m_first - mass) / self.m_span * self.intervals;
        let k = (u + NODE_TOL).floor().max(R::splat(0.0)) + 1.0;
        let m = self.m_first - self.m_span * (k / self.intervals);
        k.le(self.last_interval)
            .select(m, R::splat(f64::NEG_INFINITY))
    }
}

impl ScheduleRows {
    pub fn new(sched: &Schedule) -> Self {
        let mut rows = Vec::new();
        let mut stages = [StageIndex {
            first_row: 0.0,
            last_interval: 0.0,
            m_first: f64::NAN,
            m_span: f64::NAN,
            intervals: 0.0,
        }; MAX_STAGES];
        for ss in &sched.stages {
            let k = ss.stage.index();
            let n = ss.len();
            let m = ss.mass();
            stages[k] = StageIndex {
                first_row: (rows.len() / ROW) as f64,
                last_interval: n.saturating_sub(2) as f64,
                m_first: m[0],
                m_span: m[0] - m[n - 1],
                intervals: n.saturating_sub(1) as f64,
            };
            for i in 0..n {
                let mut r = [0.0; ROW];
                for (f, v) in r.iter_mut().enumerate().take(FIELDS.len()) {
                    *v = ss.columns[f][i];
                }
                rows.extend_from_slice(&r);
            }
        }
        ScheduleRows {
            rows,
            stages,
            tau_p: sched.tau_p,
        }
    }

    /// Where `stage` lies in the rows.
    pub fn stage_index(&self, stage: Stage) -> StageIndex<f64> {
        self.stages[stage.index()]
    }

    /// The schedule at each lane's mass: linear in mass, extrapolated beyond the ends
    /// (`StageIndex::interval`, `blend`).
    #[inline(always)]
    pub fn at<R: Lanes>(
        &self,
        ix: &StageIndex<R>,
        c: &mut Cursor<R>,
        mass: R,
    ) -> ScheduleValues<R> {
        let at = (ix.first_row + ix.interval(mass)) * ROW as f64;
        let stale = at.eq(c.key).not();
        if stale.any() {
            let lane_index = R::from_fn(|j| j as f64);
            for j in 0..R::N {
                if !R::mask_lane(stale, j) {
                    continue;
                }
                // Blend the lane's new values in register-wide (a scalar store into a vector
                // that is then loaded whole would stall the load on every refresh).
                let k = at.lane(j) as usize;
                let cell = cell(&self.rows[k..k + ROW], &self.rows[k + ROW..k + 2 * ROW]);
                let lane = lane_index.eq(R::splat(j as f64));
                c.m0 = lane.select(R::splat(cell[0]), c.m0);
                c.dm = lane.select(R::splat(cell[1]), c.dm);
                for f in 0..VALUES {
                    c.lo[f] = lane.select(R::splat(cell[2 + f]), c.lo[f]);
                    c.step[f] = lane.select(R::splat(cell[2 + VALUES + f]), c.step[f]);
                }
            }
            c.key = at;
        }
        blend(mass, c.m0, c.dm, &c.lo, &c.step)
    }
}

/// The numbers of one interval's cell: its first node's mass and the mass step to the next,
/// the values at its first node, and their steps to the next.
pub(crate) const CELL: usize = 2 + 2 * VALUES;

/// The cell of the interval from the node row `r0` to the next, `r1` (FIELDS order).
#[inline(always)]
fn cell(r0: &[f64], r1: &[f64]) -> [f64; CELL] {
    let mut c = [0.0; CELL];
    c[0] = r0[0];
    c[1] = r1[0] - r0[0];
    for f in 0..VALUES {
        c[2 + f] = r0[f + 1];
        c[2 + VALUES + f] = r1[f + 1] - r0[f + 1];
    }
    c
}

impl<R: crate::num::Real> StageIndex<R> {
    /// The interval of `mass`, direct on the uniform grid: u = (m_first - m) / span x (n - 1),
    /// interval floor(u) within [0, n - 2] (0 for NaN).
    #[inline(always)]
    pub fn interval(&self, mass: R) -> R {
        let u = (self.m_first - mass) / self.m_span * self.intervals;
        let zero = R::splat(0.0);
        u.is_nan()
            .select(zero, u.floor().max(zero).min(self.last_interval))
    }
}

/// The schedule's values at `mass` in the interval that starts at mass `m0` with the mass step
/// `dm` to the next node, the values `lo` there and their steps `step`: lo + w step, with
/// w = (mass - m0) / dm (extrapolated outside the interval).
#[inline(always)]
pub(crate) fn blend<R: crate::num::Real>(
    mass: R,
    m0: R,
    dm: R,
    lo: &[R; VALUES],
    step: &[R; VALUES],
) -> ScheduleValues<R> {
    let w = (mass - m0) / dm;
    // A loop, not a closure: inlined into the lane engine's target-feature entry points
    // (a closure compiled apart would call every vector instruction out of line).
    let mut v = [R::splat(0.0); VALUES];
    for (f, vf) in v.iter_mut().enumerate() {
        *vf = lo[f] + w * step[f];
    }
    ScheduleValues {
        r: v[0],
        v: v[1],
        gamma: v[2],
        theta: v[3],
        beta: v[4],
        k_btheta: v[5],
        k_bq: v[6],
        k_br: v[7],
        k_bv: v[8],
        k_bgamma: v[9],
        k_thetar: v[10],
        k_thetav: v[11],
        k_thetagamma: v[12],
        q_ref: v[13],
    }
}

/// The schedule's values at `mass` in the stage `ix`, its interval's cell read by value at
/// `table` (a number type whose lookups a kernel reads: the GPU's cells, `StageSchedule::
/// cells`, at the stage's offset and node count).
#[inline(always)]
pub(crate) fn values_in_cell<R: crate::num::Real>(
    ix: &StageIndex<R>,
    table: [R; 2],
    mass: R,
) -> ScheduleValues<R> {
    let c = R::gather_values(
        [table[0], table[1], ix.interval(mass)],
        |_| -> [f64; CELL] {
            panic!("the schedule's cells by value are a kernel's to read (StageSchedule::cells)")
        },
    );
    use crate::model::knots::lift;
    let lo: [R; VALUES] = std::array::from_fn(|f| lift(c[2 + f]));
    let step: [R; VALUES] = std::array::from_fn(|f| lift(c[2 + VALUES + f]));
    blend(mass, lift(c[0]), lift(c[1]), &lo, &step)
}

impl StageSchedule {
    /// Every interval's cell, in flight order (`CELL` numbers each, the cursor's numbers):
    /// the layout the shaders read.
    pub(crate) fn cells(&self) -> impl Iterator<Item = [f64; CELL]> + '_ {
        let row = |i: usize| -> [f64; FIELDS.len()] { std::array::from_fn(|f| self.columns[f][i]) };
        (0..self.len().saturating_sub(1)).map(move |i| cell(&row(i), &row(i + 1)))
    }

    pub fn len(&self) -> usize {
        self.columns[0].len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn mass(&self) -> &[f64] {
        &self.columns[0]
    }
}

impl Schedule {
    /// The stage that reaches orbit (the one after the last separation).
    pub fn last_stage(&self) -> Stage {
        Stage::at(self.separations.len())
    }

    /// What the closed loop (CPU and shader) relies on: at most MAX_STAGES stages, the last
    /// present, every stage with at least two nodes of strictly decreasing, finite mass and
    /// columns of one length, stages in burning order.
    pub fn validate(&self) -> Result<(), String> {
        if self.separations.len() >= MAX_STAGES {
            return Err(format!(
                "{} separations: at most {MAX_STAGES} stages are flown",
                self.separations.len()
            ));
        }
        let last = self.last_stage();
        if self.stage(last).is_none() {
            return Err(format!("the schedule has no stage {}", last.number()));
        }
        if self.stages.windows(2).any(|w| w[1].stage <= w[0].stage)
            || self.stages.iter().any(|s| s.stage > last)
        {
            return Err("stages out of burning order".into());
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

    /// Values at mass `m` in `stage` (as the closed loop interpolates them; builds the rows
    /// on every call: for inspection, not for flight).
    pub fn at(&self, stage: Stage, m: f64) -> ScheduleValues<f64> {
        let rows = ScheduleRows::new(self);
        rows.at(&rows.stage_index(stage), &mut Cursor::new(), m)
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
        t.meta(
            "separations_bits",
            self.separations
                .iter()
                .map(|[m, d]| format!("{},{}", m.to_bits(), d.to_bits()))
                .collect::<Vec<_>>()
                .join(";"),
        );
        t.meta("build_info", self.build_info.clone());
        t.meta("ascentmc_version", crate::build_info::VERSION);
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
        for st in (0..MAX_STAGES).map(Stage::at) {
            let idx: Vec<usize> = (0..stage_col.len())
                .filter(|&i| stage_col[i] == st.number() as f64)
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
        let separations = match t.meta_value("separations_bits") {
            Some(text) => text
                .split(';')
                .filter(|p| !p.is_empty())
                .map(|p| {
                    let v: Vec<f64> = p
                        .split(',')
                        .filter_map(|b| b.parse::<u64>().ok())
                        .map(f64::from_bits)
                        .collect();
                    <[f64; 2]>::try_from(v).map_err(|_| bad("bad separations_bits metadata"))
                })
                .collect::<Result<Vec<_>, _>>()?,
            // Written before vehicles had more than two stages: one separation.
            None => vec![[bits("stage_mass_bits")?, bits("dropped_mass_bits")?]],
        };
        let s = Schedule {
            stages,
            tau_p,
            build_info: t.meta_value("build_info").unwrap_or("").to_string(),
            separations,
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
                stage(Stage::FIRST, &[3.0, 2.0]),
                stage(Stage::at(1), &[2.0, 1.0]),
            ],
            tau_p: 6.0,
            build_info: String::new(),
            separations: vec![[2.5, 0.5]],
        };
        assert!(ok.validate().is_ok());
        let one_node = Schedule {
            stages: vec![stage(Stage::at(1), &[2.0])],
            ..ok.clone()
        };
        assert!(one_node.validate().unwrap_err().contains("1 node"));
        let rising = Schedule {
            stages: vec![stage(Stage::at(1), &[1.0, 2.0])],
            ..ok.clone()
        };
        assert!(rising
            .validate()
            .unwrap_err()
            .contains("strictly decreasing"));
        let no_stage2 = Schedule {
            stages: vec![stage(Stage::FIRST, &[3.0, 2.0])],
            ..ok.clone()
        };
        assert!(no_stage2.validate().unwrap_err().contains("no stage 2"));
        let three = Schedule {
            stages: vec![
                stage(Stage::FIRST, &[5.0, 4.0]),
                stage(Stage::at(1), &[3.0, 2.0]),
                stage(Stage::at(2), &[1.5, 1.0]),
            ],
            separations: vec![[4.0, 0.5], [2.0, 0.3]],
            ..ok.clone()
        };
        assert!(three.validate().is_ok());
        let one = Schedule {
            stages: vec![stage(Stage::FIRST, &[3.0, 2.0])],
            separations: vec![],
            ..ok.clone()
        };
        assert!(one.validate().is_ok());
        let disordered = Schedule {
            stages: vec![
                stage(Stage::at(1), &[3.0, 2.0]),
                stage(Stage::FIRST, &[5.0, 4.0]),
            ],
            ..ok
        };
        assert!(disordered.validate().unwrap_err().contains("burning order"));
    }
}
