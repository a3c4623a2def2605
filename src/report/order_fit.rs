//! The order of a quantity in epsilon (paper ch. 8's question, in numbers): a fit of
//! y(eps) = y0 + C eps^p + D eps^(p+1) to the points of an epsilon study: y0 is the
//! quantity's limit as eps -> 0, p its order, and the next term of the expansion (one order
//! higher) keeps the curvature of the points away from eps = 0 out of p. Each has its 95%
//! interval.
//!
//! For a fixed p the model is linear in (y0, C, D), so the fit is a one-dimensional search of
//! the residual over p (variable projection), and the intervals come from the linearised
//! covariance s^2 (J'J)^-1 with s^2 = RSS / (n - 4) and Student's t at n - 4 degrees of
//! freedom.

use nalgebra::{DMatrix, DVector, Matrix4, Vector4};

/// The search range of the order p: below it a quantity does not tend to a limit in any
/// useful sense, above it its departure is invisible at the points of a study.
pub const ORDER_RANGE: (f64, f64) = (0.05, 8.0);

/// The parameters fitted (y0, C, D, p): a fit takes one point more.
pub const PARAMETERS: usize = 4;

/// A fitted y0 + C eps^p + D eps^(p+1).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct OrderFit {
    /// y0, the limit as eps -> 0, with its 95% interval (None where the points leave no
    /// degree of freedom, or the fit is singular).
    pub limit: f64,
    pub limit_ci95: Option<(f64, f64)>,
    /// C and D, with the half-width of C's 95% interval.
    pub coefficient: f64,
    pub coefficient_half_width: Option<f64>,
    pub next_coefficient: f64,
    /// p, the order in eps, with its 95% interval.
    pub order: f64,
    pub order_ci95: Option<(f64, f64)>,
    /// The points fitted and their lowest and highest eps.
    pub points: usize,
    pub eps_range: (f64, f64),
    /// The root-mean-square residual.
    pub rms_residual: f64,
    /// The best p is at an end of ORDER_RANGE: the order is not resolved by these points.
    pub at_bound: bool,
}

/// Student's t at the two-sided 95% level with `dof` degrees of freedom.
pub fn t_975(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match dof {
        0 => f64::INFINITY,
        1..=30 => T[dof - 1],
        // Within 0.002 of the exact value beyond 30.
        _ => 1.959964 + 2.4 / dof as f64,
    }
}

/// The least-squares (y0, C, D) at order p and its residual sum of squares.
fn linear_at(x: &[f64], y: &[f64], p: f64) -> ([f64; 3], f64) {
    let a = DMatrix::from_fn(x.len(), 3, |i, j| match j {
        0 => 1.0,
        1 => x[i].powf(p),
        _ => x[i].powf(p + 1.0),
    });
    let b = DVector::from_column_slice(y);
    let sol = a
        .clone()
        .svd(true, true)
        .solve(&b, 1e-13)
        .unwrap_or_else(|_| DVector::zeros(3));
    let rss = (a * &sol - b).norm_squared();
    ([sol[0], sol[1], sol[2]], rss)
}

/// Fit y0 + C eps^p + D eps^(p+1) to the points (eps, y): at least PARAMETERS + 1 points
/// with eps > 0 and y finite, at two or more distinct eps; None otherwise.
pub fn fit(points: &[(f64, f64)]) -> Option<OrderFit> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| *x > 0.0 && x.is_finite() && y.is_finite())
        .collect();
    let n = pts.len();
    let (x, y): (Vec<f64>, Vec<f64>) = pts.iter().copied().unzip();
    let (lo_x, hi_x) = x
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), v| (l.min(*v), h.max(*v)));
    if n <= PARAMETERS || hi_x <= lo_x {
        return None;
    }
    let f = fit_over(&x, &y, ORDER_RANGE.0)?;
    // C indistinguishable from zero: the leading term is D's, eps^(p+1), and the expansion
    // starts higher. Fitted again above it.
    let negligible = |f: &OrderFit| {
        let h = f.coefficient_half_width.unwrap_or(0.0);
        f.coefficient.abs() <= h.max(1e-9 * (f.coefficient.abs() + f.next_coefficient.abs()))
    };
    if negligible(&f) && f.order + 0.5 < ORDER_RANGE.1 {
        if let Some(g) = fit_over(&x, &y, f.order + 0.5) {
            if !negligible(&g) {
                return Some(g);
            }
        }
    }
    Some(f)
}

/// The fit with the order searched from `p_min` to ORDER_RANGE's end.
fn fit_over(x: &[f64], y: &[f64], p_min: f64) -> Option<OrderFit> {
    let n = x.len();
    let (lo_x, hi_x) = x
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), v| (l.min(*v), h.max(*v)));
    let rss = |p: f64| linear_at(x, y, p).1;
    // A grid in ln p brackets the smallest residual, then golden sections close on it.
    let (lo, hi) = (p_min.ln(), ORDER_RANGE.1.ln());
    const GRID: usize = 400;
    let at = |k: usize| (lo + (hi - lo) * k as f64 / GRID as f64).exp();
    let residuals: Vec<f64> = (0..=GRID).map(|k| rss(at(k))).collect();
    let best = (0..=GRID)
        .min_by(|a, b| residuals[*a].total_cmp(&residuals[*b]))
        .unwrap_or(0);
    let (mut a, mut b) = (at(best.saturating_sub(1)), at((best + 1).min(GRID)));
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..100 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if rss(c) < rss(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let p = 0.5 * (a + b);
    let ([y0, c, dd], rss_p) = linear_at(x, y, p);
    let dof = n - PARAMETERS;
    // J'J of the model's derivatives in (y0, C, D, p).
    let mut jtj = Matrix4::zeros();
    for xi in x {
        let (u, w) = (xi.powf(p), xi.powf(p + 1.0));
        let j = Vector4::new(1.0, u, w, (c * u + dd * w) * xi.ln());
        jtj += j * j.transpose();
    }
    let s2 = rss_p / dof as f64;
    let cov = jtj.try_inverse().map(|m| m * s2);
    let t = t_975(dof);
    let half = |k: usize| {
        cov.and_then(|m| {
            let h = t * m[(k, k)].max(0.0).sqrt();
            h.is_finite().then_some(h)
        })
    };
    let ci = |k: usize, v: f64| half(k).map(|h| (v - h, v + h));
    Some(OrderFit {
        limit: y0,
        limit_ci95: ci(0, y0),
        coefficient: c,
        coefficient_half_width: half(1),
        next_coefficient: dd,
        order: p,
        order_ci95: ci(3, p),
        points: n,
        eps_range: (lo_x, hi_x),
        rms_residual: (rss_p / n as f64).sqrt(),
        at_bound: (best == 0 && p_min == ORDER_RANGE.0) || best == GRID,
    })
}

/// `v` to `sig` significant digits, as a person writes it.
fn sig(v: f64, sig: i32) -> String {
    if !v.is_finite() {
        return "null".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    let decimals = (sig - 1 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

/// An interval "lo to hi", both ends to the same decimals: the fewest that give the end
/// nearer zero 2 significant digits and tell the ends apart (up to 4 more).
pub fn interval(lo: f64, hi: f64) -> String {
    if !(lo.is_finite() && hi.is_finite()) {
        return format!("{} to {}", sig(lo, 2), sig(hi, 2));
    }
    let small = match (lo.abs(), hi.abs()) {
        (a, b) if a > 0.0 && b > 0.0 => a.min(b),
        (a, b) => a.max(b),
    };
    let mag = if small > 0.0 {
        small.log10().floor() as i32
    } else {
        0
    };
    let first = (1 - mag).max(0) as usize;
    let mut d = first;
    while d < first + 4 && format!("{lo:.d$}") == format!("{hi:.d$}") {
        d += 1;
    }
    format!("{lo:.d$} to {hi:.d$}")
}

impl OrderFit {
    /// The fit in words: "penalty = 147.5 kg - 42.8 kg eps^0.993 + 18.7 kg eps^1.99 (p
    /// 0.97-1.0)", eps in units of the vehicle's own.
    pub fn describe(&self, name: &str, unit: &str) -> String {
        let u = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        let term = |c: f64, p: f64| {
            let sign = if c < 0.0 { '-' } else { '+' };
            format!("{sign} {}{u} eps^{}", sig(c.abs(), 3), sig(p, 3))
        };
        let p = match self.order_ci95 {
            Some((lo, hi)) => format!(" (p {})", interval(lo, hi)),
            None => " (p without an interval)".into(),
        };
        let bound = if self.at_bound {
            ", not resolved: at the end of the searched orders"
        } else {
            ""
        };
        format!(
            "{name} = {}{u} {} {}{p}{bound}",
            sig(self.limit, 4),
            term(self.coefficient, self.order),
            term(self.next_coefficient, self.order + 1.0),
        )
    }

    /// Whether another fit of the same quantity (from other points) agrees with this one: the
    /// difference of the limits, and of the orders, within the 95% interval of a difference
    /// (the half-widths added in quadrature). False where either has no interval.
    pub fn agrees(&self, o: &OrderFit) -> bool {
        let within = |a: f64, b: f64, ca: Option<(f64, f64)>, cb: Option<(f64, f64)>| match (ca, cb)
        {
            (Some(ca), Some(cb)) => {
                let h = ((0.5 * (ca.1 - ca.0)).powi(2) + (0.5 * (cb.1 - cb.0)).powi(2)).sqrt();
                (a - b).abs() <= h
            }
            _ => false,
        };
        within(self.limit, o.limit, self.limit_ci95, o.limit_ci95)
            && within(self.order, o.order, self.order_ci95, o.order_ci95)
    }

    /// Whether `v` lies in the interval of the limit (or equals the limit without one).
    pub fn limit_holds(&self, v: f64) -> bool {
        self.limit_ci95
            .map_or(v == self.limit, |(lo, hi)| (lo..=hi).contains(&v))
    }

    /// Whether `v` lies in the interval of the order.
    pub fn order_holds(&self, v: f64) -> bool {
        self.order_ci95
            .map_or(v == self.order, |(lo, hi)| (lo..=hi).contains(&v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eps(n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| 0.1 * 10f64.powf(k as f64 / (n - 1) as f64))
            .collect()
    }

    #[test]
    fn an_exact_expansion_is_recovered() {
        for (y0, c, d, p) in [
            (147.5, -42.8, 18.7, 1.0),
            (0.0, 3.0, 0.0, 2.0),
            (-5.0, 0.4, -0.1, 0.5),
        ] {
            let pts: Vec<(f64, f64)> = eps(9)
                .iter()
                .map(|x| (*x, y0 + c * x.powf(p) + d * x.powf(p + 1.0)))
                .collect();
            let f = fit(&pts).unwrap();
            assert!((f.limit - y0).abs() < 1e-5 * (1.0 + y0.abs()), "{f:?}");
            assert!((f.order - p).abs() < 1e-4, "{f:?}");
            assert!((f.coefficient - c).abs() < 1e-4 * c.abs(), "{f:?}");
            assert!(!f.at_bound);
        }
    }

    #[test]
    fn noisy_points_give_intervals_that_hold_the_truth() {
        // A fixed, zero-mean wobble of 0.5% of the departure.
        let pts: Vec<(f64, f64)> = eps(13)
            .iter()
            .enumerate()
            .map(|(k, x)| {
                let w = if k % 2 == 0 { 1.0 } else { -1.0 };
                (*x, 10.0 + 2.0 * x * (1.0 + 0.005 * w) - 0.5 * x * x)
            })
            .collect();
        let f = fit(&pts).unwrap();
        let (lo, hi) = f.order_ci95.unwrap();
        assert!(lo < 1.0 && 1.0 < hi, "{f:?}");
        assert!(f.limit_holds(10.0), "{f:?}");
        assert!(!f.order_holds(1.3), "{f:?}");
        let mut other = f.clone();
        assert!(f.agrees(&other));
        other.order += 0.2;
        assert!(!f.agrees(&other), "an order 0.2 away is another order");
        other.order_ci95 = None;
        assert!(!f.agrees(&other), "no interval, no agreement");
        let text = f.describe("y", "kg");
        assert!(
            text.starts_with(
                "y = 9.989 kg + 1.94 kg eps^0.965 - 0.418 kg eps^1.96 (p 0.86 to 1.07)"
            ),
            "{text}"
        );
    }

    #[test]
    fn too_few_or_degenerate_points_give_no_fit() {
        assert!(fit(&[(0.1, 1.0), (0.2, 2.0), (0.3, 3.0), (0.4, 4.0)]).is_none());
        assert!(fit(&[(1.0, 1.0); 6]).is_none());
        assert!(fit(&[
            (0.0, 1.0),
            (-1.0, 2.0),
            (0.3, f64::NAN),
            (0.4, 1.0),
            (0.5, 1.0)
        ])
        .is_none());
        // Five points: one degree of freedom, an interval at t = 12.7.
        let f = fit(&[(0.1, 1.1), (0.2, 1.2), (0.4, 1.41), (0.8, 1.8), (1.0, 2.02)]).unwrap();
        assert!(f.order_ci95.is_some());
        assert_eq!(interval(0.9951, 1.003), "0.995 to 1.003");
        assert_eq!(interval(0.88, 1.02), "0.88 to 1.02");
        assert_eq!(interval(147.5, 147.6), "147.5 to 147.6");
    }

    #[test]
    fn student_t_matches_its_table_and_tends_to_the_normal() {
        assert_eq!(t_975(1), 12.706);
        assert_eq!(t_975(10), 2.228);
        assert!((t_975(60) - 2.000).abs() < 0.002);
        assert!((t_975(120) - 1.980).abs() < 0.002);
        assert!(t_975(0).is_infinite());
    }
}
