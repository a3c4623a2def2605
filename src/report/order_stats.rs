//! Distribution-free statements from order statistics, as in Hanson & Beard, "Applying Monte
//! Carlo Simulation to Launch Vehicle Design and Requirements Verification",
//! NASA/TP-2010-216447: whether a requirement holds for a share P of cases with confidence C
//! given the failures seen in N runs, which order statistic bounds the P-quantile, how many
//! failures N allows, the N needed, and confidence intervals of quantiles. Everything follows
//! from the number of runs beyond the true quantile being Binomial(N, 1 - P).

/// ln of the Binomial(n, p) probability of exactly k.
fn ln_pmf(k: u64, n: u64, p: f64) -> f64 {
    let (k, nf) = (k as f64, n as f64);
    if p <= 0.0 {
        return if k == 0.0 { 0.0 } else { f64::NEG_INFINITY };
    }
    if p >= 1.0 {
        return if k == nf { 0.0 } else { f64::NEG_INFINITY };
    }
    libm::lgamma(nf + 1.0) - libm::lgamma(k + 1.0) - libm::lgamma(nf - k + 1.0)
        + k * p.ln()
        + (nf - k) * (-p).ln_1p()
}

/// A tail's terms stop being added once below this fraction of the sum so far (they only
/// shrink further out, geometrically).
const TAIL_CUTOFF: f64 = 1e-18;

/// P(X <= k) for X ~ Binomial(n, p), summed from the nearer tail (accurate in both tails).
/// The tail is summed outward from its largest term, k (or k + 1), each term from the last by
/// the ratio pmf(j - 1) / pmf(j) = j (1 - p) / ((n - j + 1) p) (or its inverse going up), until
/// the terms fall below TAIL_CUTOFF of the sum: a handful of square roots of n terms, one
/// lgamma for the first, where summing every term through lgamma cost a report of 10 000 runs
/// a third of its time.
pub(crate) fn binom_cdf(k: i64, n: u64, p: f64) -> f64 {
    if k < 0 {
        return 0.0;
    }
    let k = k as u64;
    if k >= n {
        return 1.0;
    }
    if p <= 0.0 {
        return 1.0;
    }
    if p >= 1.0 {
        return 0.0;
    }
    let nf = n as f64;
    let odds = p / (1.0 - p);
    // Below the mean the terms grow with j up to k; above it they shrink from k + 1 on.
    let (first, lower) = if (k as f64) <= nf * p {
        (k, true)
    } else {
        (k + 1, false)
    };
    let mut term = ln_pmf(first, n, p).exp();
    let mut sum = 0.0;
    let mut j = first;
    loop {
        sum += term;
        if term < sum * TAIL_CUTOFF {
            break;
        }
        if lower {
            if j == 0 {
                break;
            }
            term *= j as f64 / ((nf - j as f64 + 1.0) * odds);
            j -= 1;
        } else {
            if j == n {
                break;
            }
            term *= (nf - j as f64) * odds / (j as f64 + 1.0);
            j += 1;
        }
    }
    if lower {
        sum.min(1.0)
    } else {
        (1.0 - sum).max(0.0)
    }
}

/// The most failures `n` runs may show while still demonstrating "holds for a share `prob` of
/// cases with confidence `conf`": the largest f with P(Binomial(n, 1 - prob) <= f) <= 1 - conf;
/// None when even a run of n without failures does not demonstrate it.
pub fn allowed_failures(n: u64, prob: f64, conf: f64) -> Option<u64> {
    let q = 1.0 - prob;
    if binom_cdf(0, n, q) > 1.0 - conf {
        return None;
    }
    // The cdf grows with f: walk up from 0 (f stays near n q, small for the tails we verify).
    let mut f = 0u64;
    while f < n && binom_cdf(f as i64 + 1, n, q) <= 1.0 - conf {
        f += 1;
    }
    Some(f)
}

/// The fewest runs that demonstrate the requirement with no failure at all: the smallest n
/// with prob^n <= 1 - conf (1 705 for 99.865% / 90%).
pub(crate) fn runs_needed_without_failure(prob: f64, conf: f64) -> u64 {
    ((1.0 - conf).ln() / prob.ln()).ceil() as u64
}

/// The fewest runs that demonstrate the requirement if failures keep occurring at `rate`:
/// None when the rate is at or above 1 - prob (no number of runs demonstrates it) or the
/// answer exceeds 10^9.
pub(crate) fn runs_needed_at_rate(rate: f64, prob: f64, conf: f64) -> Option<u64> {
    if !(rate < 1.0 - prob) {
        return None;
    }
    let ok = |n: u64| {
        allowed_failures(n, prob, conf)
            .map(|f| f as f64 >= (rate * n as f64).ceil())
            .unwrap_or(false)
    };
    let mut hi = runs_needed_without_failure(prob, conf).max(1);
    while !ok(hi) {
        hi *= 2;
        if hi > 1_000_000_000 {
            return None;
        }
    }
    // The condition is not quite monotone in n (f and rate n are integers); the doubling's
    // answer is refined by bisection to a good, if not always the least, n.
    let mut lo = hi / 2;
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if ok(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

/// A verified requirement "value <= limit" (or a two-sided miss |value - target| <= tol,
/// handed in as the miss) for a share `prob` with confidence `conf`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Verification {
    pub runs: u64,
    pub failures: u64,
    pub allowed_failures: Option<u64>,
    pub met: bool,
    /// 1-based rank from the top (k-th largest) of the order statistic that bounds the
    /// prob-quantile with confidence conf; None when n is too small.
    pub bounding_rank: Option<u64>,
    /// Its value: an upper bound of the prob-quantile with confidence conf.
    pub bound: f64,
    /// limit - bound (positive: margin left).
    pub margin: f64,
    /// Runs needed without failure, and at the failure rate seen (None: never).
    pub runs_needed_without_failure: u64,
    pub runs_needed_at_rate: Option<u64>,
}

impl Verification {
    /// The verdict in words: "met"; "not demonstrated" where there are too few runs to show
    /// the requirement even without a failure (`runs_needed_without_failure` says how many
    /// would); "not met" where there are enough runs and too many of them fail.
    pub fn word(&self) -> &'static str {
        match (self.met, self.allowed_failures) {
            (true, _) => "met",
            (false, None) => "not demonstrated",
            (false, Some(_)) => "not met",
        }
    }
}

/// Verify "x <= limit" over every run (a NaN, e.g. a run that never reached orbit, is a
/// failure and sorts as +infinity).
pub(crate) fn verify_upper(x: &[f64], limit: f64, prob: f64, conf: f64) -> Verification {
    let n = x.len() as u64;
    let mut v: Vec<f64> = x
        .iter()
        .map(|a| if a.is_nan() { f64::INFINITY } else { *a })
        .collect();
    v.sort_unstable_by(|a, b| a.total_cmp(b));
    let failures = v.iter().filter(|a| !(**a <= limit)).count() as u64;
    let allowed = allowed_failures(n, prob, conf);
    let rank = allowed.map(|f| f + 1);
    let bound = rank.map(|r| v[(n - r) as usize]).unwrap_or(f64::INFINITY);
    Verification {
        runs: n,
        failures,
        allowed_failures: allowed,
        met: allowed.map(|f| failures <= f).unwrap_or(false),
        bounding_rank: rank,
        bound,
        margin: limit - bound,
        runs_needed_without_failure: runs_needed_without_failure(prob, conf),
        runs_needed_at_rate: runs_needed_at_rate(failures as f64 / n.max(1) as f64, prob, conf),
    }
}

/// A two-sided, distribution-free confidence interval of the p-quantile (p in (0, 1)) from
/// sorted data: order statistics X_(l) <= x_p <= X_(u) with probability >= conf, the tails
/// split evenly; NaN at an end the sample is too small to bound.
pub(crate) fn quantile_interval(sorted: &[f64], p: f64, conf: f64) -> (f64, f64) {
    let n = sorted.len() as u64;
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let tail = (1.0 - conf) / 2.0;
    // P(X_(l) <= x_p) = P(Binomial(n, p) >= l) = 1 - cdf(l - 1): largest l with cdf(l-1) <= tail.
    let mean = (n as f64 * p) as i64;
    let mut l = mean.clamp(0, n as i64);
    while l > 0 && binom_cdf(l - 1, n, p) > tail {
        l -= 1;
    }
    while l < n as i64 && binom_cdf(l, n, p) <= tail {
        l += 1;
    }
    // P(x_p <= X_(u)) = cdf(u - 1): smallest u with cdf(u - 1) >= 1 - tail.
    let mut u = mean.clamp(1, n as i64);
    while u > 1 && binom_cdf(u - 2, n, p) >= 1.0 - tail {
        u -= 1;
    }
    while u <= n as i64 && binom_cdf(u - 1, n, p) < 1.0 - tail {
        u += 1;
    }
    let lo = if l >= 1 {
        sorted[(l - 1) as usize]
    } else {
        f64::NAN
    };
    let hi = if u <= n as i64 {
        sorted[(u - 1) as usize]
    } else {
        f64::NAN
    };
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binomial_cdf_against_exact_sums() {
        // Against the sum of every term through lgamma, in both tails and far out in them
        // (each term through lgamma(n + 1) ~ 8e4 is itself good to ~1e-11).
        let direct = |k: u64, n: u64, p: f64| (0..=k).map(|j| ln_pmf(j, n, p).exp()).sum::<f64>();
        for (k, n, p) in [
            (3, 10_000, 1.0 - 0.99865),
            (25, 10_000, 1.0 - 0.99865),
            (4_900, 10_000, 0.5),
            (5_100, 10_000, 0.5),
            (9_990, 10_000, 0.999),
            (0, 2_000, 0.01),
        ] {
            let (a, b) = (binom_cdf(k as i64, n, p), direct(k, n, p).min(1.0));
            assert!(
                (a - b).abs() <= 1e-10 * b,
                "cdf({k}, {n}, {p}) = {a} against {b}"
            );
        }
        // Binomial(10, 0.3): P(X <= 2) = 0.3827827864 (tabulated).
        assert!((binom_cdf(2, 10, 0.3) - 0.3827827864).abs() < 1e-9);
        assert!((binom_cdf(7, 10, 0.3) - 0.9984096136).abs() < 1e-9);
        assert_eq!(binom_cdf(-1, 10, 0.3), 0.0);
        assert_eq!(binom_cdf(10, 10, 0.3), 1.0);
    }

    #[test]
    fn hanson_beard_numbers() {
        // 99.865% with 90% confidence: 1 705 runs without failure (0.99865^1705 = 0.0999).
        assert_eq!(runs_needed_without_failure(0.99865, 0.9), 1705);
        assert_eq!(allowed_failures(1704, 0.99865, 0.9), None);
        assert_eq!(allowed_failures(1705, 0.99865, 0.9), Some(0));
        // 10 000 runs: Binomial(10000, 0.00135) has mean 13.5; P(X <= 8) ~ 0.081 <= 0.1 <
        // P(X <= 9) ~ 0.14, so 8 failures are allowed.
        assert_eq!(allowed_failures(10_000, 0.99865, 0.9), Some(8));
        let x: Vec<f64> = (0..10_000).map(|i| i as f64).collect();
        let v = verify_upper(&x, 1e9, 0.99865, 0.9);
        assert_eq!(v.bounding_rank, Some(9));
        assert_eq!(v.bound, 9_991.0);
        assert!(v.met && v.failures == 0);
        // A failure rate above 1 - P can never be demonstrated.
        assert_eq!(runs_needed_at_rate(0.002, 0.99865, 0.9), None);
        let n = runs_needed_at_rate(0.0005, 0.99865, 0.9).unwrap();
        assert!(allowed_failures(n, 0.99865, 0.9).unwrap() as f64 >= (0.0005 * n as f64).ceil());
    }

    #[test]
    fn quantile_interval_covers_the_median_as_tabulated() {
        // n = 100, 95% for the median: the classical ranks are 40 and 61.
        let x: Vec<f64> = (1..=100).map(|i| i as f64).collect();
        let (lo, hi) = quantile_interval(&x, 0.5, 0.95);
        assert_eq!((lo, hi), (40.0, 61.0));
        // Too few runs to bound the 0.135% quantile from below.
        assert!(quantile_interval(&x, 0.00135, 0.9).0.is_nan());
    }
}
