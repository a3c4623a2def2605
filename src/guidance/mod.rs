//! Guidance: the inner (singular perturbation) and outer (neighboring-optimal) gain
//! schedules built from the reference, and the feedback law that flies them.

pub mod inner;
pub mod law;
pub mod noc;
pub mod schedule;

use crate::ocp::reference::{Reference, Sample};
use inner::{gains_at, InnerError, InnerGains, OuterPoint, Variant};
use rayon::prelude::*;
use schedule::{Schedule, StageSchedule};
use serde::Serialize;

/// How to build a schedule.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ScheduleOptions {
    /// Inner-gain variant of the schedule (docs/model.md R6).
    pub variant: Variant,
    /// Iyy scale of the vehicle the inner gains are built for (epsilon studies).
    pub iyy_scale: f64,
    /// Mass nodes in each stage that separates (`nodes_stage1`) and in the last stage
    /// (`nodes_stage2`; the paper's two stages).
    pub nodes_stage1: usize,
    pub nodes_stage2: usize,
    /// Size of the Table 6.1 perturbations (0.01 = 1%).
    pub perturbation_fraction: f64,
}

impl Default for ScheduleOptions {
    fn default() -> Self {
        ScheduleOptions {
            variant: Variant::Paper,
            iyy_scale: 1.0,
            nodes_stage1: 104,
            nodes_stage2: 375,
            perturbation_fraction: 0.01,
        }
    }
}

/// Why a schedule could not be built.
#[derive(Debug, thiserror::Error)]
pub enum GuidanceError {
    #[error("inner gains at t = {t:.3} s (stage {stage}): {source}")]
    Inner {
        t: f64,
        stage: u8,
        source: InnerError,
    },
    #[error("re-solve of Table 6.1 perturbation {index}: {source}")]
    Perturbed {
        index: usize,
        source: crate::ocp::start::StartError,
    },
    #[error("reference trajectory: {0}")]
    Reference(#[from] crate::ocp::start::StartError),
    #[error("schedule: {0}")]
    Schedule(String),
}

/// Inner gains along the reference, both variants, both layers.
#[derive(Clone, Debug, Serialize)]
pub struct InnerHistory {
    pub t: Vec<f64>,
    pub mass: Vec<f64>,
    pub stage: Vec<u8>,
    pub paper_fwd: Vec<InnerGains>,
    pub paper_bwd: Vec<InnerGains>,
    pub consistent_fwd: Vec<InnerGains>,
    pub consistent_bwd: Vec<InnerGains>,
}

/// Everything a schedule build produced.
#[derive(Clone, Debug)]
pub struct GainBuild {
    pub schedule: Schedule,
    pub inner: InnerHistory,
    pub outer: Vec<noc::StageGains>,
    pub perturbed: Vec<Reference>,
    pub options: ScheduleOptions,
    pub seconds: f64,
}

/// The outer point of a reference sample.
pub fn outer_point(s: &Sample) -> OuterPoint {
    OuterPoint {
        stage: s.stage,
        r: s.r,
        v: s.v,
        gamma: s.gamma,
        m: s.m,
        lambda: s.lambda,
        theta: s.theta,
        beta: s.beta,
        lambda_q: s.lambda_q,
    }
}

/// Inner gains at every sample of `reference` for a vehicle with `iyy_scale`.
pub(crate) fn inner_history(
    reference: &Reference,
    iyy_scale: f64,
) -> Result<InnerHistory, GuidanceError> {
    let mut veh = reference.problem.vehicle;
    veh.iyy_scale = iyy_scale;
    let rows: Vec<_> = reference
        .samples
        .par_iter()
        .map(|s| {
            let p = outer_point(s);
            let err = |e| GuidanceError::Inner {
                t: s.t,
                stage: s.stage.number(),
                source: e,
            };
            let (pf, pb) = gains_at(&veh, &p, Variant::Paper).map_err(err)?;
            let (cf, cb) = gains_at(&veh, &p, Variant::Consistent).map_err(err)?;
            Ok((pf, pb, cf, cb))
        })
        .collect::<Result<Vec<_>, GuidanceError>>()?;
    Ok(InnerHistory {
        t: reference.samples.iter().map(|s| s.t).collect(),
        mass: reference.samples.iter().map(|s| s.m).collect(),
        stage: reference.samples.iter().map(|s| s.stage.number()).collect(),
        paper_fwd: rows.iter().map(|r| r.0).collect(),
        paper_bwd: rows.iter().map(|r| r.1).collect(),
        consistent_fwd: rows.iter().map(|r| r.2).collect(),
        consistent_bwd: rows.iter().map(|r| r.3).collect(),
    })
}

use schedule::linear_in_mass;

/// Uniform mass grid from `hi` down to `lo` with `n` nodes.
fn grid(hi: f64, lo: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| hi + (lo - hi) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Build the schedule: inner gains, the eight re-solves, outer gains, reference values.
pub fn build(reference: &Reference, opts: &ScheduleOptions) -> Result<GainBuild, GuidanceError> {
    let t0 = std::time::Instant::now();
    let problems = noc::perturbed_problems(reference, opts.perturbation_fraction);
    // One wall-clock guard for the eight re-solves together: the solve's time limit.
    let deadline = crate::ocp::newton::Deadline::after(reference.settings.time_limit_s);
    let perturbed = problems
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            reference
                .resolve_until(p, deadline)
                .map_err(|e| GuidanceError::Perturbed {
                    index: i + 1,
                    source: e,
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    build_from(reference, opts, perturbed, t0)
}

/// The same schedule with its inner gains rebuilt for another Iyy scale: only the inner
/// gains depend on Iyy (eq. 5.6), so the eight re-solved optima of `base` are reused.
pub fn rebuild_for_iyy(
    reference: &Reference,
    base: &GainBuild,
    iyy_scale: f64,
) -> Result<GainBuild, GuidanceError> {
    let opts = ScheduleOptions {
        iyy_scale,
        ..base.options
    };
    build_from(
        reference,
        &opts,
        base.perturbed.clone(),
        std::time::Instant::now(),
    )
}

/// Assemble a schedule from the reference and its re-solved perturbations.
fn build_from(
    reference: &Reference,
    opts: &ScheduleOptions,
    perturbed: Vec<Reference>,
    t0: std::time::Instant,
) -> Result<GainBuild, GuidanceError> {
    let inner = inner_history(reference, opts.iyy_scale)?;
    let p = &reference.problem;
    let mut stages = Vec::new();
    let mut outer = Vec::new();
    let last = p.last_stage();
    let veh = reference.problem.vehicle;
    let sc = veh.scales();
    let tau_p = sc.tau_p(sc.iyy_ref, veh.moment_arm);
    for st in p.flown_stages() {
        let ss = noc::stage_samples(reference, st);
        let (hi, lo) = (ss[0].m, ss[ss.len() - 1].m);
        // The nodes of every stage that separates, then the last's.
        let n = if st == last {
            opts.nodes_stage2
        } else {
            opts.nodes_stage1
        };
        let nodes = grid(hi, lo, n);
        let mut og = noc::stage_gains(reference, &perturbed, st, &nodes);
        if st == last && n > 1 {
            let dt = (nodes[0] - nodes[1]) / veh.mass_flow(st);
            og.held_from = noc::hold_near_cutoff(&mut og, dt, tau_p);
        }
        // Inner gains of the chosen variant, forward-stable (the closed loop flies those).
        let idx: Vec<usize> = (0..inner.t.len())
            .filter(|&i| inner.stage[i] == st.number())
            .collect();
        let masses: Vec<f64> = idx.iter().map(|&i| inner.mass[i]).collect();
        let fwd = match opts.variant {
            Variant::Paper => &inner.paper_fwd,
            Variant::Consistent => &inner.consistent_fwd,
        };
        let kt: Vec<f64> = idx.iter().map(|&i| fwd[i].k_btheta).collect();
        let kq: Vec<f64> = idx.iter().map(|&i| fwd[i].k_bq).collect();
        let ss_mass: Vec<f64> = ss.iter().map(|s| s.m).collect();
        let ss_qref: Vec<f64> = ss
            .iter()
            .map(|s| s.rates[3] - s.v * s.gamma.cos() / s.r)
            .collect();
        let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(n); schedule::FIELDS.len()];
        for (j, &m) in nodes.iter().enumerate() {
            let v = noc::at_mass(ss, m);
            let g = og.gains[j];
            let q_ref = linear_in_mass(&ss_mass, &ss_qref, m);
            let row = [
                m,
                v[0],
                v[1],
                v[2],
                v[3],
                v[4],
                linear_in_mass(&masses, &kt, m),
                linear_in_mass(&masses, &kq, m),
                g[0],
                g[1],
                g[2],
                g[3],
                g[4],
                g[5],
                q_ref,
            ];
            for (c, x) in row.iter().enumerate() {
                cols[c].push(*x);
            }
        }
        stages.push(StageSchedule {
            stage: st,
            columns: cols,
        });
        outer.push(og);
    }
    let info = serde_json::json!({
        "options": opts,
        "inner_gains": "forward-stable, eq. 5.8, stable eigen-pair of eq. 5.6 at every reference \
            sample, linear in mass",
        "outer_gains": "least squares over the 8 re-solved Table 6.1 perturbations at each mass \
            node, transverse comparison (stage 1 mass-to-staging, stage 2 mass-to-go)",
        "blow_up_rule": format!("from the first node where kappa = s_min/s_max of the scaled \
            perturbation matrix < {} x its stage median, gains extrapolated linearly from the two \
            nodes before", noc::KAPPA_FRACTION),
        "limited_from_mass_kg": outer.iter().map(|o| o.limited_from.map(|i| o.mass[i])).collect::<Vec<_>>(),
        "hold_rule": format!("in the last stage, from the first node where a gain above its \
            stage median grows by more than e in one tau_p = {tau_p:.3} s, gains held at the node \
            before; none where the stage's reference burn is shorter than tau_p"),
        "held_from_mass_kg": outer.iter().map(|o| o.held_from.map(|i| o.mass[i])).collect::<Vec<_>>(),
        "reference_m_f_kg": reference.last().m,
        "perturbed_m_f_kg": perturbed.iter().map(|r| r.last().m).collect::<Vec<_>>(),
    });
    let schedule = Schedule {
        stages,
        tau_p,
        build_info: info.to_string(),
        separations: p.vehicle.def.separations(),
    };
    schedule.validate().map_err(GuidanceError::Schedule)?;
    Ok(GainBuild {
        schedule,
        inner,
        outer,
        perturbed,
        options: *opts,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

impl InnerHistory {
    /// (paper forward at t0, paper backward at t_s-, consistent forward at t0, consistent
    /// backward at t_s-) for the summary.
    pub fn headline(&self) -> [InnerGains; 4] {
        let is = self
            .stage
            .iter()
            .position(|&s| s != self.stage[0])
            .map(|i| i - 1)
            .unwrap_or(0);
        [
            self.paper_fwd[0],
            self.paper_bwd[is],
            self.consistent_fwd[0],
            self.consistent_bwd[is],
        ]
    }
}
