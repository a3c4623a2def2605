//! Neighboring-optimal outer-loop gains (paper ch. 6): the optimum re-solved from the eight
//! perturbed starts of Table 6.1, compared transversely (mass-to-staging in stage 1,
//! mass-to-go in stage 2) with the reference, and the gains
//! dbeta = K_br dr + K_bV dV + K_bgamma dgamma, dtheta = K_thetar dr + ... solved by least
//! squares at every mass node.
//!
//! Near the end the perturbed trajectories converge onto the same orbit, the differences
//! lose rank and the least-squares gains blow up. The rule that limits them: at each node,
//! the perturbation matrix (8 x 3, columns equilibrated to unit RMS) has an inverse condition
//! number kappa = s_min / s_max. From the first node (in flight order) at
//! which kappa falls below `KAPPA_FRACTION` times its median over the stage, every gain is
//! replaced by the linear extrapolation of the two nodes before it.

use crate::model::Stage;
use crate::ocp::reference::{Reference, Sample};
use nalgebra::{DMatrix, DVector};

/// The kappa threshold of the blow-up rule, relative to the stage median.
pub(crate) const KAPPA_FRACTION: f64 = 0.05;

/// The hold rule looks at the last `HOLD_SEARCH_TAUS` pitch time scales before the cutoff.
pub(crate) const HOLD_SEARCH_TAUS: f64 = 10.0;

/// Apply the hold rule to the last stage's gains (mass nodes in flight order, `dt` seconds
/// apart on the reference, pitch time scale `tau_p`). Neighboring-optimal gains grow without
/// bound as the time to go falls to zero (as 1 / t_go: e-fold in one t_go), while the pitch
/// loop cannot follow a command that changes faster than its own time scale. So:
/// - from the first node within `HOLD_SEARCH_TAUS` tau_p of the cutoff at which a gain's
///   magnitude, above its stage median, grows by more than a factor e over one tau_p
///   (d ln|K| / dt > 1 / tau_p), every gain is held at the node before (gain freezing; a
///   1 / t_go blow-up is met one tau_p before the cutoff);
/// - a last stage whose whole reference burn is shorter than tau_p has no outer gains (the
///   loop flies the reference attitude: there is no time for a correction to act).
///
/// Returns the first held node.
pub(crate) fn hold_near_cutoff(g: &mut StageGains, dt: f64, tau_p: f64) -> Option<usize> {
    let n = g.gains.len();
    if n == 0 {
        return None;
    }
    if dt * ((n - 1) as f64) < tau_p {
        g.gains.iter_mut().for_each(|k| *k = [0.0; 6]);
        return Some(0);
    }
    let median: [f64; 6] = std::array::from_fn(|c| {
        let mut v: Vec<f64> = g.gains.iter().map(|k| k[c].abs()).collect();
        v.sort_by(f64::total_cmp);
        v[n / 2]
    });
    // The blow-up is a near-cutoff growth: only nodes within HOLD_SEARCH_TAUS pitch time
    // scales of the cutoff are looked at (earlier, gains that cross zero grow fast in ratio
    // while they are small).
    let first = (1..n)
        .find(|&j| ((n - 1 - j) as f64) * dt < HOLD_SEARCH_TAUS * tau_p)
        .unwrap_or(n);
    let from = (first..n).find(|&j| {
        (0..6).any(|c| {
            let (a, b) = (g.gains[j - 1][c].abs(), g.gains[j][c].abs());
            b > a && b > median[c] && (b / a).ln() / dt > 1.0 / tau_p
        })
    })?;
    let held = g.gains[from - 1];
    for k in &mut g.gains[from..] {
        *k = held;
    }
    Some(from)
}

/// The perturbations of Table 6.1: signs of (+-1% altitude, +-1% V, +-1% gamma).
pub const TABLE_6_1: [(i8, i8, i8); 8] = [
    (1, 1, 1),
    (1, 1, -1),
    (1, -1, 1),
    (-1, 1, 1),
    (-1, -1, 1),
    (-1, 1, -1),
    (1, -1, -1),
    (-1, -1, -1),
];

/// Values of a trajectory at one mass: (r, V, gamma, theta, beta).
pub type Point = [f64; 5];

/// Cubic Hermite interpolation of a stage's samples in mass (linear extrapolation outside).
/// Samples of one stage are in flight order (mass decreasing), m' = -mdot constant.
pub fn at_mass(samples: &[Sample], m: f64) -> Point {
    let n = samples.len();
    let val = |s: &Sample| [s.r, s.v, s.gamma, s.theta, s.beta];
    let mdot = (samples[n - 1].m - samples[0].m) / (samples[n - 1].t - samples[0].t); // negative
                                                                                      // d/dm = (d/dt) / mdot
    let der = |s: &Sample| s.rates.map(|x| x / mdot);
    if m >= samples[0].m {
        let (v, d) = (val(&samples[0]), der(&samples[0]));
        return std::array::from_fn(|k| v[k] + d[k] * (m - samples[0].m));
    }
    if m <= samples[n - 1].m {
        let (v, d) = (val(&samples[n - 1]), der(&samples[n - 1]));
        return std::array::from_fn(|k| v[k] + d[k] * (m - samples[n - 1].m));
    }
    let i = samples
        .partition_point(|s| s.m > m)
        .saturating_sub(1)
        .min(n - 2);
    let (a, b) = (&samples[i], &samples[i + 1]);
    let h = b.m - a.m;
    let u = (m - a.m) / h;
    let (va, vb, da, db) = (val(a), val(b), der(a), der(b));
    std::array::from_fn(|k| crate::integrate::hermite(va[k], da[k], vb[k], db[k], h, u))
}

/// The samples of one stage of a reference (staging recorded on both sides).
pub fn stage_samples(r: &Reference, stage: Stage) -> &[Sample] {
    &r.samples[r.stage_range(stage)]
}

/// Outer gains on one stage's mass grid.
#[derive(Clone, Debug)]
pub struct StageGains {
    pub stage: Stage,
    /// Reference mass at each node (flight order).
    pub mass: Vec<f64>,
    /// [K_br, K_bV, K_bgamma, K_thetar, K_thetaV, K_thetagamma] at each node.
    pub gains: Vec<[f64; 6]>,
    /// Inverse condition number of the scaled perturbation matrix at each node.
    pub kappa: Vec<f64>,
    /// First node replaced by extrapolation (None if none were).
    pub limited_from: Option<usize>,
    /// First node held by the hold rule near cutoff (None if none were).
    pub held_from: Option<usize>,
}

/// Least-squares gains at one node from the perturbation differences.
fn node_gains(dx: &[[f64; 3]], du: &[[f64; 2]]) -> ([f64; 6], f64) {
    let n = dx.len();
    // Columns equilibrated (unit RMS) so that kappa measures collinearity, not units.
    let scale: [f64; 3] = std::array::from_fn(|j| {
        (dx.iter().map(|d| d[j] * d[j]).sum::<f64>() / n as f64)
            .sqrt()
            .max(1e-300)
    });
    let x = DMatrix::from_fn(n, 3, |i, j| dx[i][j] / scale[j]);
    // A non-finite difference would send the SVD into an endless iteration: no gains here
    // (kappa NaN counts as ill-conditioned, so the blow-up rule extrapolates over the node).
    if !(x.iter().all(|v| v.is_finite()) && du.iter().flatten().all(|v| v.is_finite())) {
        return ([0.0; 6], f64::NAN);
    }
    let svd = x.clone().svd(true, true);
    let s = &svd.singular_values;
    let kappa = s.min() / s.max();
    let mut g = [0.0; 6];
    for c in 0..2 {
        let y = DVector::from_fn(n, |i, _| du[i][c]);
        let k = svd.solve(&y, 0.0).unwrap_or_else(|_| DVector::zeros(3));
        for j in 0..3 {
            g[3 * c + j] = k[j] / scale[j];
        }
    }
    (g, kappa)
}

/// Apply the blow-up rule to a stage (see the module doc). Returns the first limited node.
pub(crate) fn limit_blow_up(gains: &mut [[f64; 6]], kappa: &[f64]) -> Option<usize> {
    let n = kappa.len();
    if n < 4 {
        return None;
    }
    let mut sorted = kappa.to_vec();
    // NaN (a perturbation matrix that could not be measured) counts as ill-conditioned.
    let kappa: Vec<f64> = kappa
        .iter()
        .map(|k| if k.is_nan() { 0.0 } else { *k })
        .collect();
    sorted.iter_mut().for_each(|k| {
        if k.is_nan() {
            *k = 0.0
        }
    });
    sorted.sort_by(f64::total_cmp);
    let median = sorted[n / 2];
    let from = (2..n).find(|&i| kappa[i] < KAPPA_FRACTION * median)?;
    let (a, b) = (gains[from - 2], gains[from - 1]);
    for (k, g) in gains.iter_mut().enumerate().skip(from) {
        let steps = (k - (from - 1)) as f64;
        *g = std::array::from_fn(|j| b[j] + steps * (b[j] - a[j]));
    }
    Some(from)
}

/// Outer gains for one stage from the reference and its perturbed re-solves, at the
/// reference masses `nodes` (flight order).
pub(crate) fn stage_gains(
    reference: &Reference,
    perturbed: &[Reference],
    stage: Stage,
    nodes: &[f64],
) -> StageGains {
    let rs = stage_samples(reference, stage);
    let m_f_ref = reference.last().m;
    let last = reference.problem.last_stage();
    let mut gains = Vec::with_capacity(nodes.len());
    let mut kappa = Vec::with_capacity(nodes.len());
    for &m in nodes {
        let p0 = at_mass(rs, m);
        let mut dx = Vec::new();
        let mut du = Vec::new();
        for q in perturbed {
            let qs = stage_samples(q, stage);
            // Transverse comparison: a stage that separates at equal mass-to-staging (equal
            // mass: every trajectory stages at the same mass), the last at equal mass-to-go.
            let mq = if stage == last {
                q.last().m + (m - m_f_ref)
            } else {
                m
            };
            let p = at_mass(qs, mq);
            dx.push([p[0] - p0[0], p[1] - p0[1], p[2] - p0[2]]);
            du.push([p[4] - p0[4], p[3] - p0[3]]);
        }
        let (g, k) = node_gains(&dx, &du);
        gains.push(g);
        kappa.push(k);
    }
    let limited_from = limit_blow_up(&mut gains, &kappa);
    StageGains {
        stage,
        mass: nodes.to_vec(),
        gains,
        kappa,
        limited_from,
        held_from: None,
    }
}

/// The perturbed starts of Table 6.1 for a reference problem, scaled by `fraction` (0.01).
pub(crate) fn perturbed_problems(reference: &Reference, fraction: f64) -> Vec<crate::ocp::Problem> {
    TABLE_6_1
        .iter()
        .map(|&(a, b, c)| {
            let mut p = reference.problem;
            let re = p.vehicle.def.planet.radius;
            let h0 = p.start.r - re;
            p.start.r = re + h0 * (1.0 + fraction * a as f64);
            p.start.v *= 1.0 + fraction * b as f64;
            p.start.gamma *= 1.0 + fraction * c as f64;
            p
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stage(gains: Vec<[f64; 6]>) -> StageGains {
        let n = gains.len();
        StageGains {
            stage: Stage::at(1),
            mass: (0..n).map(|i| 1000.0 - i as f64).collect(),
            kappa: vec![0.5; n],
            gains,
            limited_from: None,
            held_from: None,
        }
    }

    #[test]
    fn the_hold_rule_freezes_a_blow_up_one_tau_before_the_cutoff() {
        // Nodes 1 s apart, the last at the cutoff; one gain grows as 1 / t_go (t_go + 0.5 s
        // to keep it finite): it e-folds in one t_go, so with tau_p = 5 s the rule holds from
        // the first node where t_go + 0.5 < 5 s (node 196 of 201, t_go 4 s).
        let n = 201;
        let gains: Vec<[f64; 6]> = (0..n)
            .map(|j| {
                let t_go = (n - 1 - j) as f64;
                [1.0, 2.0, 3.0, 4.0, 5.0, -1.0 / (t_go + 0.5)]
            })
            .collect();
        let mut g = stage(gains.clone());
        let from = hold_near_cutoff(&mut g, 1.0, 5.0).expect("held");
        let t_go = (n - 1 - from) as f64;
        assert!((3.0..=5.0).contains(&t_go), "held from t_go {t_go}");
        for k in &g.gains[from..] {
            assert_eq!(*k, gains[from - 1]);
        }
        assert_eq!(&g.gains[..from], &gains[..from]);
    }

    #[test]
    fn the_hold_rule_leaves_gains_that_grow_slowly_alone() {
        // Linear growth (the kappa rule's extrapolation) and gains crossing zero early in the
        // stage: no node is held.
        let n = 201;
        let gains: Vec<[f64; 6]> = (0..n)
            .map(|j| {
                let x = j as f64;
                [1e-9 * (x - 20.0), -0.5 - 0.1 * x, 3.0, 4.0, 5.0, 6.0]
            })
            .collect();
        let mut g = stage(gains.clone());
        assert_eq!(hold_near_cutoff(&mut g, 1.0, 5.0), None);
        assert_eq!(g.gains, gains);
    }

    #[test]
    fn a_last_stage_shorter_than_tau_has_no_outer_gains() {
        let mut g = stage(vec![[1.0; 6]; 5]);
        assert_eq!(hold_near_cutoff(&mut g, 1.0, 5.0), Some(0));
        assert!(g.gains.iter().all(|k| *k == [0.0; 6]));
    }

    #[test]
    fn a_nan_conditioning_is_ill_conditioned_not_a_panic() {
        let mut gains: Vec<[f64; 6]> = (0..10).map(|i| [i as f64; 6]).collect();
        let mut kappa = vec![0.5; 10];
        kappa[7] = f64::NAN;
        assert_eq!(limit_blow_up(&mut gains, &kappa), Some(7));
    }

    #[test]
    fn blow_up_rule_extrapolates_from_the_first_ill_conditioned_node() {
        // Gains linear in the node index, then diverging where kappa collapses.
        let n = 20;
        let mut gains: Vec<[f64; 6]> = (0..n).map(|i| [i as f64; 6]).collect();
        let mut kappa = vec![0.5; n];
        for i in 15..n {
            kappa[i] = 1e-4;
            gains[i] = [1e6; 6];
        }
        let from = limit_blow_up(&mut gains, &kappa);
        assert_eq!(from, Some(15));
        for (i, g) in gains.iter().enumerate() {
            assert!((g[0] - i as f64).abs() < 1e-12, "node {i}: {}", g[0]);
        }
    }

    #[test]
    fn well_conditioned_stages_are_left_alone() {
        let mut gains: Vec<[f64; 6]> = (0..10).map(|i| [(i * i) as f64; 6]).collect();
        let before = gains.clone();
        let kappa: Vec<f64> = (0..10).map(|i| 0.3 + 0.01 * i as f64).collect();
        assert_eq!(limit_blow_up(&mut gains, &kappa), None);
        assert_eq!(gains, before);
    }

    #[test]
    fn least_squares_recovers_exact_linear_gains() {
        let k = [2.0e-4, -3.0e-3, 0.7, -1.0e-5, 4.0e-4, 0.2];
        let dirs = TABLE_6_1.map(|(a, b, c)| [8.9 * a as f64, 1.19 * b as f64, 0.0136 * c as f64]);
        let du: Vec<[f64; 2]> = dirs
            .iter()
            .map(|d| {
                [
                    k[0] * d[0] + k[1] * d[1] + k[2] * d[2],
                    k[3] * d[0] + k[4] * d[1] + k[5] * d[2],
                ]
            })
            .collect();
        let (g, kappa) = node_gains(&dirs, &du);
        assert!(
            (kappa - 1.0).abs() < 1e-12,
            "orthogonal design: kappa {kappa}"
        );
        for j in 0..6 {
            assert!(
                (g[j] - k[j]).abs() < 1e-12 * k[j].abs().max(1.0),
                "gain {j}: {} vs {}",
                g[j],
                k[j]
            );
        }
    }
}
