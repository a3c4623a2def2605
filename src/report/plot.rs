//! SVG line plots (plotters), for the figures people would rather look at than read.

use plotters::prelude::*;
use std::path::Path;

/// One named series of (x, y) points; `gap_above` breaks the line where consecutive x jump
/// by more than that (e.g. the mass jump at staging).
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    pub fn new(name: &str, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.to_string(),
            points,
        }
    }
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Draw `series` as lines into an SVG at `path`. Segments are split where consecutive x
/// differ by more than `gap` (None: never).
/// Move a figure drawn under a temporary name into place (figures appear whole or not at all).
fn finish_svg(tmp: &Path, path: &Path) -> Result<(), String> {
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        format!("{}: {e}", path.display())
    })
}

pub fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    gap: Option<f64>,
) -> Result<(), String> {
    let finite = |v: f64| v.is_finite();
    let pts = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| finite(p.0) && finite(p.1));
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in pts {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    // No finite data (e.g. every run failed): a unit frame rather than an infinite one.
    if !x0.is_finite() || !x1.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if !y0.is_finite() || !y1.is_finite() {
        (y0, y1) = (0.0, 1.0);
    }
    if !(x0 < x1) {
        x1 = x0 + 1.0;
    }
    if !(y0 < y1) {
        y0 -= 0.5;
        y1 += 0.5;
    }
    let pad = 0.05 * (y1 - y0);
    let tmp = crate::output::temp_path(path);
    let root = SVGBackend::new(&tmp, (800, 500)).into_drawing_area();
    let e = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(|x| e(&x))?;
    for (k, s) in series.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let mut segments: Vec<Vec<(f64, f64)>> = vec![vec![]];
        for w in s.points.iter().filter(|p| finite(p.0) && finite(p.1)) {
            let cur = segments.last_mut().unwrap();
            if let (Some(g), Some(last)) = (gap, cur.last()) {
                if (w.0 - last.0).abs() > g {
                    segments.push(vec![]);
                }
            }
            segments.last_mut().unwrap().push(*w);
        }
        for (j, seg) in segments.into_iter().enumerate() {
            let drawn = chart
                .draw_series(LineSeries::new(seg, color.stroke_width(2)))
                .map_err(|x| e(&x))?;
            if j == 0 {
                drawn.label(s.name.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            }
        }
    }
    if series.len() > 1 {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    drop(root);
    finish_svg(&tmp, path)
}

fn bounds(xs: &[f64]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &x in xs.iter().filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        // No finite data (e.g. every run failed): a unit frame.
        return (0.0, 1.0);
    }
    if !(lo < hi) {
        (lo - 0.5, hi + 0.5)
    } else {
        let p = 0.05 * (hi - lo);
        (lo - p, hi + p)
    }
}

/// Scatter of (x, y) with the 1-, 2- and 3-sigma ellipses of their covariance.
pub fn scatter_with_ellipses(
    path: &Path,
    title: &str,
    xl: &str,
    yl: &str,
    pts: &[(f64, f64)],
) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let n = pts.len().max(1) as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in pts {
        sxx += (p.0 - mx).powi(2) / n;
        syy += (p.1 - my).powi(2) / n;
        sxy += (p.0 - mx) * (p.1 - my) / n;
    }
    // Eigen-decomposition of the 2x2 covariance.
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(0.0));
    let ang = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let ellipse = |k: f64| -> Vec<(f64, f64)> {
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
    };
    let mut xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
    let mut ys: Vec<f64> = pts.iter().map(|p| p.1).collect();
    for p in ellipse(3.0) {
        xs.push(p.0);
        ys.push(p.1);
    }
    let (x0, x1) = bounds(&xs);
    let (y0, y1) = bounds(&ys);
    let tmp = crate::output::temp_path(path);
    let root = SVGBackend::new(&tmp, (800, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc(xl)
        .y_desc(yl)
        .draw()
        .map_err(|x| e(&x))?;
    chart
        .draw_series(
            pts.iter()
                .map(|p| Circle::new(*p, 2, COLORS[0].mix(0.5).filled())),
        )
        .map_err(|x| e(&x))?;
    for (k, c) in [(1.0, COLORS[2]), (2.0, COLORS[4]), (3.0, COLORS[1])] {
        chart
            .draw_series(LineSeries::new(ellipse(k), c.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(format!("{k:.0} sigma"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    drop(root);
    finish_svg(&tmp, path)
}

/// Histogram of `xs` with `bins` bins.
pub fn histogram(
    path: &Path,
    title: &str,
    xl: &str,
    xs: &[f64],
    bins: usize,
) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    let (lo, hi) = bounds(&v);
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    for x in &v {
        counts[(((x - lo) / w) as usize).min(bins - 1)] += 1;
    }
    let top = *counts.iter().max().unwrap_or(&1) as f64 * 1.08;
    let tmp = crate::output::temp_path(path);
    let root = SVGBackend::new(&tmp, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(lo..hi, 0.0..top.max(1.0))
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc(xl)
        .y_desc("runs")
        .draw()
        .map_err(|x| e(&x))?;
    chart
        .draw_series(counts.iter().enumerate().map(|(i, c)| {
            Rectangle::new(
                [
                    (lo + i as f64 * w, 0.0),
                    (lo + (i + 1) as f64 * w, *c as f64),
                ],
                COLORS[0].mix(0.7).filled(),
            )
        }))
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    drop(root);
    finish_svg(&tmp, path)
}

/// Horizontal bars of (label, value) (e.g. rank correlations), values in [-1, 1].
pub fn bars(path: &Path, title: &str, xl: &str, items: &[(String, f64)]) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let n = items.len().max(1) as i32;
    let tmp = crate::output::temp_path(path);
    let root = SVGBackend::new(&tmp, (800, 120 + 40 * n as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(200)
        .build_cartesian_2d(-1.0..1.0, (0..n).into_segmented())
        .map_err(|x| e(&x))?;
    let labels: Vec<String> = items.iter().map(|i| i.0.clone()).collect();
    chart
        .configure_mesh()
        .x_desc(xl)
        .y_labels(n as usize)
        .y_label_formatter(&|y| match y {
            SegmentValue::CenterOf(i) | SegmentValue::Exact(i) => {
                labels.get(*i as usize).cloned().unwrap_or_default()
            }
            SegmentValue::Last => String::new(),
        })
        .draw()
        .map_err(|x| e(&x))?;
    chart
        .draw_series(items.iter().enumerate().map(|(i, (_, v))| {
            let i = i as i32;
            Rectangle::new(
                [
                    (0.0, SegmentValue::Exact(i)),
                    (*v, SegmentValue::Exact(i + 1)),
                ],
                if *v >= 0.0 {
                    COLORS[0].filled()
                } else {
                    COLORS[1].filled()
                },
            )
        }))
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    drop(root);
    finish_svg(&tmp, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plots_of_no_data_are_drawn_not_hung() {
        let dir = std::env::temp_dir().join(format!("ascentmc-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        histogram(&dir.join("h.svg"), "empty", "x", &[], 10).unwrap();
        histogram(&dir.join("h1.svg"), "one value", "x", &[3.0, 3.0], 10).unwrap();
        scatter_with_ellipses(&dir.join("s.svg"), "empty", "x", "y", &[]).unwrap();
        line_plot(
            &dir.join("l.svg"),
            "empty",
            "x",
            "y",
            &[Series::new("nothing", vec![(f64::NAN, 1.0)])],
            None,
        )
        .unwrap();
        bars(&dir.join("b.svg"), "empty", "x", &[]).unwrap();
        std::fs::remove_dir_all(&dir).ok();
    }
}
