//! Statistics for reports: moments, percentiles, the Wilson interval, rank correlation.

/// Summary statistics of one quantity.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Summary {
    pub count: usize,
    pub mean: f64,
    pub sigma: f64,
    pub min: f64,
    pub max: f64,
    /// (percent, value) at 0.135, 2.275, 50, 97.725, 99.865 (the -3..+3 sigma points).
    pub percentiles: Vec<(f64, f64)>,
}

/// The percent points reported (the normal's -3, -2, 0, +2, +3 sigma).
pub(crate) const PERCENTS: [f64; 5] = [0.135, 2.275, 50.0, 97.725, 99.865];

/// Percentile by linear interpolation between order statistics (type 7).
pub(crate) fn percentile(sorted: &[f64], pct: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * pct / 100.0;
    let i = h.floor() as usize;
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + (h - i as f64) * (sorted[j] - sorted[i])
}

pub(crate) fn summarize(xs: &[f64]) -> Summary {
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = v.len();
    let mean = if n > 0 {
        v.iter().sum::<f64>() / n as f64
    } else {
        f64::NAN
    };
    let var = match n {
        0 => f64::NAN,
        1 => 0.0,
        _ => v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64,
    };
    Summary {
        count: n,
        mean,
        sigma: var.sqrt(),
        min: v.first().copied().unwrap_or(f64::NAN),
        max: v.last().copied().unwrap_or(f64::NAN),
        percentiles: PERCENTS.iter().map(|p| (*p, percentile(&v, *p))).collect(),
    }
}

/// Wilson score interval (95%, z = 1.96) for k successes in n trials.
pub(crate) fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959963984540054;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    ((c - h).max(0.0), (c + h).min(1.0))
}

/// Average ranks (ties share their mean rank).
pub fn ranks(x: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    // Ties are found by value below, so the sort need not keep their order.
    idx.sort_unstable_by(|&a, &b| x[a].partial_cmp(&x[b]).unwrap_or(std::cmp::Ordering::Equal));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for k in i..=j {
            r[idx[k]] = avg;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation from ranks already taken (`ranks`, once per column however
/// many pairs it enters): their Pearson correlation, 0 when either side is constant.
pub fn rank_correlation(rx: &[f64], ry: &[f64]) -> f64 {
    let n = rx.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for i in 0..rx.len() {
        sxy += (rx[i] - mx) * (ry[i] - my);
        sxx += (rx[i] - mx).powi(2);
        syy += (ry[i] - my).powi(2);
    }
    if sxx == 0.0 || syy == 0.0 {
        0.0
    } else {
        sxy / (sxx * syy).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_of_known_cases() {
        let (lo, hi) = wilson(50, 100);
        assert!(
            (lo - 0.4038).abs() < 1e-3 && (hi - 0.5962).abs() < 1e-3,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson(100, 100);
        assert!(hi == 1.0 && (lo - 0.9630).abs() < 1e-3);
    }

    #[test]
    fn percentiles_and_moments() {
        let v: Vec<f64> = (1..=101).map(|i| i as f64).collect();
        let s = summarize(&v);
        assert_eq!(s.percentiles[2].1, 51.0);
        assert!((s.mean - 51.0).abs() < 1e-12 && s.min == 1.0 && s.max == 101.0);
    }

    #[test]
    fn spearman_of_monotone_and_reversed() {
        let spearman = |x: &[f64], y: &[f64]| rank_correlation(&ranks(x), &ranks(y));
        let x: Vec<f64> = (0..50).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| v.powi(3)).collect();
        assert!((spearman(&x, &y) - 1.0).abs() < 1e-12);
        let z: Vec<f64> = x.iter().map(|v| -v).collect();
        assert!((spearman(&x, &z) + 1.0).abs() < 1e-12);
    }
}
