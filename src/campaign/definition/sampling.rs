//! Sampling: run i of a campaign gets its parameters from (seed, i) alone (and, for Latin
//! hypercube, the number of runs), on any backend and any shard: every draw is a counter-based
//! hash of (seed, run, parameter, draw), never a shared generator's state.

pub(crate) use super::normal::{norm_cdf, norm_inv};
use super::spec::{Dist, Sampling, Spec, PARAMETERS};
use crate::model::constants::RE;
use crate::sim::RunParams;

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

/// The first parameter whose deviation lies outside its physical domain (spec::domain), or
/// None: such a run is not flown (status invalid_input).
pub fn domain_violation(dev: &[f64; PARAMETERS.len()]) -> Option<&'static str> {
    (0..PARAMETERS.len())
        .find(|&j| {
            let (lo, hi) = super::spec::domain(j);
            !(lo..=hi).contains(&dev[j])
        })
        .map(|j| PARAMETERS[j].0)
}

/// The deviations of run i, in PARAMETERS order (0 where not dispersed).
pub fn deviations(spec: &Spec, i: usize) -> [f64; PARAMETERS.len()] {
    if !spec.cases.is_empty() {
        let c = &spec.cases[i];
        return std::array::from_fn(|j| c.values.get(PARAMETERS[j].0).copied().unwrap_or(0.0));
    }
    std::array::from_fn(|j| match spec.dispersions.get(PARAMETERS[j].0) {
        Some(d) => deviation(spec, i as u64, j as u64, d),
        None => 0.0,
    })
}

/// How each input is recorded in a part, PARAMETERS order: (column, unit, meaning). The spec
/// states dispersions as deviations from nominal; a part records what was flown: the initial
/// state as absolute values and every scale as a factor (1 = nominal), the words `simulate`
/// uses (`--h0-km`, `--cd-scale 1.05`).
pub(crate) const RECORDED: [(&str, &str, &str); PARAMETERS.len()] = [
    ("h0_m", "m", "initial altitude above Re"),
    ("v0_mps", "m/s", "initial speed"),
    ("gamma0_deg", "deg", "initial flight-path angle"),
    (
        "alpha0_deg",
        "deg",
        "initial angle of attack, theta0 - gamma0",
    ),
    ("q0_degps", "deg/s", "initial pitch rate"),
    ("m0_kg", "kg", "initial mass"),
    ("iyy_scale", "factor", "pitch inertia of the true vehicle"),
    ("cl_scale", "factor", "C_L (before the tied aero_scale)"),
    ("cd_scale", "factor", "C_D (before the tied aero_scale)"),
    ("cm_scale", "factor", "C_M (before the tied aero_scale)"),
    ("aero_scale", "factor", "C_L, C_D and C_M together"),
    ("density_scale", "factor", "atmospheric density"),
    (
        "thrust_scale",
        "factor",
        "vacuum thrust (mass flow follows)",
    ),
    ("exhaust_velocity_scale", "factor", "exhaust velocity (Isp)"),
    ("wind_scale", "factor", "the wind table and jet"),
    (
        "wind_peak_alt_shift_km",
        "km",
        "shift of the jet's peak altitude",
    ),
    (
        "gust_amplitude_shift_mps",
        "m/s",
        "added to the gust's amplitude",
    ),
    (
        "gust_alt_shift_km",
        "km",
        "shift of the gust's onset altitude",
    ),
];

/// The recorded value of each input of a run (RECORDED's order), from its deviations and the
/// parameters they give.
pub fn recorded(dev: &[f64; PARAMETERS.len()], p: &RunParams) -> [f64; PARAMETERS.len()] {
    std::array::from_fn(|j| match j {
        0 => p.r0 - RE,
        1 => p.v0,
        2 => p.gamma0.to_degrees(),
        3 => dev[3],
        4 => p.q0.to_degrees(),
        5 => p.m0,
        15..=17 => dev[j],
        _ => 1.0 + dev[j],
    })
}

/// RunParams from deviations (see PARAMETERS for each one's meaning).
pub fn run_params(spec: &Spec, dev: &[f64; PARAMETERS.len()]) -> RunParams {
    let b = RunParams::default();
    let mut p = b;
    p.r0 = RE + (b.r0 - RE) + dev[0];
    p.v0 = b.v0 + dev[1];
    p.gamma0 = b.gamma0 + dev[2].to_radians();
    p.theta0 = p.gamma0 + dev[3].to_radians();
    p.q0 = -p.v0 * p.gamma0.cos() / p.r0 + dev[4].to_radians();
    p.m0 = b.m0 + dev[5];
    p.iyy_scale = 1.0 + dev[6];
    p.set_aero(1.0 + dev[7], 1.0 + dev[8], 1.0 + dev[9], 1.0 + dev[10]);
    p.density_scale = 1.0 + dev[11];
    p.thrust_scale = 1.0 + dev[12];
    p.exhaust_velocity_scale = 1.0 + dev[13];
    p.wind = crate::model::wind::WindRun {
        scale: 1.0 + dev[14],
        jet_alt_shift_km: dev[15],
        gust_amplitude_shift_mps: dev[16],
        gust_alt_shift_km: dev[17],
    };
    p.alpha_constraint = spec.alpha_constraint;
    p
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
