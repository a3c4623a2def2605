//! Sampling: run i of a campaign gets its parameters from (seed, i) alone (and, for Latin
//! hypercube, the number of runs), on any backend and any shard: every draw is a counter-based
//! hash of (seed, run, parameter, draw), never a shared generator's state.

use super::inputs::{Deviations, INPUTS};
pub(crate) use super::normal::{norm_cdf, norm_inv};
use super::spec::{Dist, Sampling, Spec};
use crate::sim::RunParams;

/// Run i of the spec: its deviations and the run they give.
pub fn run(spec: &Spec, i: usize) -> (Deviations, RunParams) {
    let dev = deviations(spec, i);
    let p = super::inputs::run_params(spec.vehicle, &dev, spec.alpha_constraint);
    (dev, p)
}

/// SplitMix64 finaliser: a bijective 64-bit mix.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

/// A uniform in (0, 1) from (seed, run, parameter, draw), 53 bits.
pub fn uniform(seed: u64, run: u64, param: u64, draw: u64) -> f64 {
    let h = mix(mix(mix(mix(seed ^ 0x9e3779b97f4a7c15).wrapping_add(run))
        .wrapping_add(param.wrapping_mul(0x632be59bd9b4e019)))
    .wrapping_add(draw));
    ((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// A bijection of [0, n) keyed by (seed, param): a 4-round Feistel network on the enclosing
/// power of four, cycle-walked into range (Latin hypercube strata without shared state).
fn permute(i: u64, n: u64, seed: u64, param: u64) -> u64 {
    let bits = (64 - (n.max(2) - 1).leading_zeros()).div_ceil(2).max(1);
    let mask = (1u64 << bits) - 1;
    let mut x = i;
    loop {
        let (mut l, mut r) = (x >> bits, x & mask);
        for round in 0..4u64 {
            let f = mix(r ^ mix(seed ^ param.wrapping_mul(0x9e37) ^ round.wrapping_mul(0x51ed27)))
                & mask;
            let nl = r;
            r = l ^ f;
            l = nl;
        }
        x = (l << bits) | r;
        if x < n {
            return x;
        }
    }
}

/// The uniform that drives parameter j of run i under the spec's design (first draw).
fn design_uniform(spec: &Spec, i: u64, j: u64) -> f64 {
    match spec.sampling {
        Sampling::Mc => uniform(spec.seed, i, j, 0),
        Sampling::Lhs => {
            let n = spec.runs as u64;
            (permute(i, n, spec.seed, j) as f64 + uniform(spec.seed, i, j, 0)) / n as f64
        }
        Sampling::Sobol => {
            // The scramble seed is 32 bits: all 64 bits of the spec's seed are mixed into it.
            let m = mix(spec.seed);
            let u = sobol_burley::sample(i as u32, j as u32, (m ^ (m >> 32)) as u32) as f64;
            u.clamp(2f64.powi(-25), 1.0 - 2f64.powi(-25))
        }
    }
}

/// Deviation of parameter j for run i.
fn deviation(spec: &Spec, i: u64, j: u64, d: &Dist) -> f64 {
    let u = design_uniform(spec, i, j);
    match *d {
        Dist::Fixed { value } => value,
        Dist::Uniform { lo, hi } => lo + u * (hi - lo),
        Dist::Normal { sigma } => sigma * norm_inv(u),
        // Every design: the truncated distribution's inverse CDF (constant time however far
        // in a tail the interval lies; strata of LHS and Sobol survive).
        Dist::TruncatedNormal { sigma, lo, hi } => truncated_normal(sigma, lo, hi, u),
    }
}

/// The inverse CDF of N(0, sigma) truncated to [lo, hi] at u, accurate in either tail (an
/// interval in the upper tail is drawn through the survival function).
pub fn truncated_normal(sigma: f64, lo: f64, hi: f64, u: f64) -> f64 {
    let (a, b) = (lo / sigma, hi / sigma);
    let x = if a >= 0.0 {
        let (qa, qb) = (norm_cdf(-a), norm_cdf(-b));
        -norm_inv(qa - u * (qa - qb))
    } else {
        let (pa, pb) = (norm_cdf(a), norm_cdf(b));
        norm_inv(pa + u * (pb - pa))
    };
    (sigma * x).clamp(lo, hi)
}

/// The deviations of run i, in registry order (0 where not dispersed).
pub fn deviations(spec: &Spec, i: usize) -> Deviations {
    if !spec.cases.is_empty() {
        let c = &spec.cases[i];
        return std::array::from_fn(|j| c.values.get(INPUTS[j].key).copied().unwrap_or(0.0));
    }
    std::array::from_fn(|j| match spec.dispersions.get(INPUTS[j].key) {
        Some(d) => deviation(spec, i as u64, j as u64, d),
        None => 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_normal_inverts_the_cdf() {
        for k in 1..1000 {
            let p = k as f64 / 1000.0;
            assert!((norm_cdf(norm_inv(p)) - p).abs() < 1e-14, "p = {p}");
        }
        assert!((norm_inv(0.97725) - 2.0).abs() < 1e-4);
    }

    #[test]
    fn permutation_is_a_bijection() {
        for n in [1u64, 2, 7, 100, 1000, 4096] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let j = permute(i, n, 42, 3) as usize;
                assert!(!seen[j]);
                seen[j] = true;
            }
        }
    }

    #[test]
    fn uniforms_are_uniform_enough() {
        let n = 100_000;
        let mean: f64 = (0..n).map(|i| uniform(7, i, 0, 0)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.005, "{mean}");
    }
}
