//! A table's knots (the aerodynamic, atmosphere and pitch-inertia tables): the interval of a
//! value among them (the last knot at or below it, within the first and last intervals outside
//! the knots, found through uniform buckets rather than a search), and the Fritsch-Carlson
//! slopes at them for a C1 cubic Hermite interpolant.

use crate::num::Real;

/// Uniform buckets over a table's knots, each no wider than half the narrowest interval: the
/// interval of a value is its bucket's first interval or the next (no search).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct KnotIndex {
    x0: f64,
    inv_width: f64,
    /// The interval holding each bucket's start.
    first: Vec<u32>,
}

impl KnotIndex {
    pub(crate) fn of(k: &[f64]) -> KnotIndex {
        let narrowest = k
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        let width = 0.5 * narrowest;
        let n = (((k[k.len() - 1] - k[0]) / width).ceil() as usize).clamp(1, 1 << 20);
        let width = (k[k.len() - 1] - k[0]) / n as f64;
        let mut first = Vec::with_capacity(n);
        let mut i = 0;
        for b in 0..n {
            let x = k[0] + b as f64 * width;
            while i + 2 < k.len() && k[i + 1] <= x {
                i += 1;
            }
            first.push(i as u32);
        }
        KnotIndex {
            x0: k[0],
            inv_width: 1.0 / width,
            first,
        }
    }

    /// The interval of `x` among the knots `k` (the last knot <= x, within [0, n - 2]: the
    /// first or last interval outside the knots; the first for NaN).
    #[inline]
    pub(crate) fn interval(&self, k: &[f64], x: f64) -> usize {
        let b = (((x - self.x0) * self.inv_width).max(0.0) as usize).min(self.first.len() - 1);
        let mut i = self.first[b] as usize;
        while i + 2 < k.len() && k[i + 1] <= x {
            i += 1;
        }
        i
    }
}

/// `x` held to the cell [lo, hi]: `x` itself inside, ends included (so a dual number keeps its
/// derivatives there, at the knots too), the nearer end outside.
#[inline(always)]
pub(crate) fn held_to<R: Real>(x: R, lo: R, hi: R) -> R {
    R::select(x.lt(lo), lo, R::select(x.gt(hi), hi, x))
}

/// The cubic Hermite basis at `t` in [0, 1]: the weights (b00, b10, b01, b11) of the start
/// value, start slope x width, end value and end slope x width.
#[inline(always)]
pub(crate) fn hermite_weights<R: Real>(t: R) -> [R; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        t3 * 2.0 - t2 * 3.0 + 1.0,
        t3 - t2 * 2.0 + t,
        t2 * 3.0 - t3 * 2.0,
        t3 - t2,
    ]
}

/// The Hermite cubic b00 y0 + b10 w m0 + b01 y1 + b11 w m1 from its weights `b` (a function,
/// not a closure: the lane engine's target-feature code inlines only what is marked so).
#[inline(always)]
pub(crate) fn hermite<R: Real>(b: &[R; 4], y0: R, m0: R, y1: R, m1: R) -> R {
    b[0] * y0 + b[1] * m0 + b[2] * y1 + b[3] * m1
}

/// A table's number as a number of the model (a constant of a dual number, a value per lane).
/// (A function, not a closure: the lane engine's target-feature code inlines only what is
/// marked so.)
#[inline(always)]
pub(crate) fn lift<R: Real>(x: R::Value) -> R {
    R::splat(0.0).add_value(x)
}

/// Fritsch-Carlson slopes of y over x: C1, no overshoot where the data are monotone.
pub(crate) fn monotone_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let d: Vec<f64> = (0..n - 1)
        .map(|i| (y[i + 1] - y[i]) / (x[i + 1] - x[i]))
        .collect();
    let mut m = vec![0.0; n];
    m[0] = d[0];
    m[n - 1] = d[n - 2];
    for i in 1..n - 1 {
        m[i] = if d[i - 1] * d[i] <= 0.0 {
            0.0
        } else {
            let (w1, w2) = (
                2.0 * (x[i + 1] - x[i]) + (x[i] - x[i - 1]),
                (x[i + 1] - x[i]) + 2.0 * (x[i] - x[i - 1]),
            );
            (w1 + w2) / (w1 / d[i - 1] + w2 / d[i])
        };
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The index finds the interval a search finds, on and between uneven knots and outside.
    #[test]
    fn buckets_find_the_searched_interval() {
        let k = [0.0, 0.05, 0.1, 1.3713, 1.4, 3.0, 3.1, 32.0];
        let b = KnotIndex::of(&k);
        let search = |x: f64| match k.partition_point(|v| *v <= x) {
            0 => 0,
            p => (p - 1).min(k.len() - 2),
        };
        let mut xs: Vec<f64> = (0..4000).map(|i| -1.0 + i as f64 * 0.0091).collect();
        xs.extend(k);
        xs.extend([1e9, -1e9, f64::NAN]);
        for x in xs {
            assert_eq!(b.interval(&k, x), search(x), "x = {x}");
        }
    }
}
