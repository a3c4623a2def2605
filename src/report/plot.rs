//! The report's standard figures, drawn with `figure::Figure`: line plots of named series
//! (broken at jumps such as staging), scatter with covariance ellipses, histograms with
//! reference lines, and bars of correlations.

use super::figure::Figure;

/// One named series of (x, y) points.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Draw a marker at every point (for a few points, e.g. a sweep).
    pub markers: bool,
    /// Dashed (a reference drawn under a curve it may cover).
    pub dashed: bool,
}

impl Series {
    pub fn new(name: &str, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.to_string(),
            points,
            markers: false,
            dashed: false,
        }
    }
    pub(crate) fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// Break a polyline where consecutive x differ by more than `gap` (a NaN between).
fn with_breaks(points: &[(f64, f64)], gap: Option<f64>) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(points.len());
    for p in points {
        if let (Some(g), Some(last)) = (gap, out.last()) {
            let last: &(f64, f64) = last;
            if (p.0 - last.0).abs() > g {
                out.push((f64::NAN, f64::NAN));
            }
        }
        out.push(*p);
    }
    out
}

/// The figure of `series` as lines (a legend only when there is more than one), segments
/// split where consecutive x differ by more than `gap`.
pub(crate) fn line_figure(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    gap: Option<f64>,
) -> Figure {
    let mut f = Figure::new(title, x_label, y_label);
    let named = series.len() > 1;
    for s in series {
        let name = if named { s.name.as_str() } else { "" };
        let pts = with_breaks(&s.points, gap);
        f = if s.markers {
            f.line_markers(name, pts)
        } else if s.dashed {
            f.dashed(name, pts)
        } else {
            f.line(name, pts)
        };
    }
    f
}

/// The k-sigma ellipse of the points' covariance (121 points), empty for fewer than 2 points.
pub(crate) fn covariance_ellipse(pts: &[(f64, f64)], k: f64) -> Vec<(f64, f64)> {
    if pts.len() < 2 {
        return vec![];
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in pts {
        sxx += (p.0 - mx).powi(2) / (n - 1.0);
        syy += (p.1 - my).powi(2) / (n - 1.0);
        sxy += (p.0 - mx) * (p.1 - my) / (n - 1.0);
    }
    // Eigen-decomposition of the 2x2 covariance.
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(0.0));
    let ang = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    (0..=120)
        .map(|i| {
            let t = i as f64 / 120.0 * std::f64::consts::TAU;
            let (a, b) = (k * l1.sqrt() * t.cos(), k * l2.sqrt() * t.sin());
            (
                mx + a * ang.cos() - b * ang.sin(),
                my + a * ang.sin() + b * ang.cos(),
            )
        })
        .collect()
}

/// Histogram of the finite values of `xs` in `bins` bins (counts on whole-number ticks).
pub(crate) fn histogram(title: &str, xl: &str, xs: &[f64], bins: usize) -> Figure {
    let v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    let (lo, hi) = super::figure::padded(&v, 0.0);
    let w = (hi - lo) / bins.max(1) as f64;
    let mut counts = vec![0usize; bins.max(1)];
    for x in &v {
        counts[(((x - lo) / w) as usize).min(bins.max(1) - 1)] += 1;
    }
    let bars = counts
        .iter()
        .enumerate()
        .map(|(i, c)| (lo + i as f64 * w, lo + (i + 1) as f64 * w, *c as f64))
        .collect();
    Figure::new(title, xl, "runs").bars("", bars)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plots_of_no_data_are_drawn_not_hung() {
        for f in [
            histogram("empty", "x", &[], 10),
            histogram("one value", "x", &[3.0, 3.0], 10),
            line_figure(
                "empty",
                "x",
                "y",
                &[Series::new("nothing", vec![(f64::NAN, 1.0)])],
                None,
            ),
        ] {
            assert!(f.svg().ends_with("</svg>\n"));
        }
        assert!(crate::report::figure::hbars("empty", "x", &[], &[]).ends_with("</svg>\n"));
    }

    #[test]
    fn the_ellipse_of_a_known_covariance() {
        // Points (+-1, 0), (0, +-2): covariance diag(2/3, 8/3); the 1-sigma ellipse reaches
        // y = sqrt(8/3) at x = 0.
        let pts = [(1.0, 0.0), (-1.0, 0.0), (0.0, 2.0), (0.0, -2.0)];
        let e = covariance_ellipse(&pts, 1.0);
        let ymax = e.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        assert!((ymax - (8.0f64 / 3.0).sqrt()).abs() < 1e-9, "{ymax}");
    }
}
