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
        Series { name: name.to_string(), points }
    }
}

const COLORS: [RGBColor; 6] = [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(148, 103, 189), RGBColor(255, 127, 14), RGBColor(23, 190, 207)];

/// Draw `series` as lines into an SVG at `path`. Segments are split where consecutive x
/// differ by more than `gap` (None: never).
pub fn line_plot(path: &Path, title: &str, x_label: &str, y_label: &str, series: &[Series], gap: Option<f64>) -> Result<(), String> {
    let finite = |v: f64| v.is_finite();
    let pts = series.iter().flat_map(|s| s.points.iter()).filter(|p| finite(p.0) && finite(p.1));
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for p in pts {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    if !(x0 < x1) {
        x1 = x0 + 1.0;
    }
    if !(y0 < y1) {
        y0 -= 0.5;
        y1 += 0.5;
    }
    let pad = 0.05 * (y1 - y0);
    let root = SVGBackend::new(path, (800, 500)).into_drawing_area();
    let e = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(|x| e(&x))?;
    chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw().map_err(|x| e(&x))?;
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
            let drawn = chart.draw_series(LineSeries::new(seg, color.stroke_width(2))).map_err(|x| e(&x))?;
            if j == 0 {
                drawn.label(s.name.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
            }
        }
    }
    if series.len() > 1 {
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}
