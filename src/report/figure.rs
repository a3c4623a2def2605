//! A small SVG chart builder for the report's figures: lines (with markers and breaks),
//! scatter points, filled bands, error bars, histogram bars, labelled reference lines (targets,
//! tolerances, staging), ticks on 1-2-5 steps formatted to their own precision, and the legend
//! outside the plotting area so it never covers a curve. The result is one self-contained SVG
//! string, written to a file or inlined into report.html.

use std::fmt::Write;

/// The colour cycle (the Tableau 10 palette's first eight).
pub(crate) const COLORS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#7f7f7f",
];

/// One thing drawn in data coordinates.
#[derive(Clone, Debug)]
pub enum Layer {
    /// A polyline, broken at non-finite points; optional point markers and dashes.
    Line {
        name: String,
        points: Vec<(f64, f64)>,
        color: String,
        dashed: bool,
        markers: bool,
    },
    /// Scatter points.
    Points {
        name: String,
        points: Vec<(f64, f64)>,
        color: String,
        radius: f64,
    },
    /// A filled band between `lower` and `upper`, both sampled at the same x.
    Band {
        name: String,
        x: Vec<f64>,
        lower: Vec<f64>,
        upper: Vec<f64>,
        color: String,
    },
    /// Vertical error bars (x, low, high) with caps.
    ErrorBars {
        name: String,
        bars: Vec<(f64, f64, f64)>,
        color: String,
    },
    /// Histogram bars (x_left, x_right, height).
    Bars {
        name: String,
        bars: Vec<(f64, f64, f64)>,
        color: String,
    },
}

impl Layer {
    fn name(&self) -> &str {
        match self {
            Layer::Line { name, .. }
            | Layer::Points { name, .. }
            | Layer::Band { name, .. }
            | Layer::ErrorBars { name, .. }
            | Layer::Bars { name, .. } => name,
        }
    }
    fn color(&self) -> &str {
        match self {
            Layer::Line { color, .. }
            | Layer::Points { color, .. }
            | Layer::Band { color, .. }
            | Layer::ErrorBars { color, .. }
            | Layer::Bars { color, .. } => color,
        }
    }
    /// The layer with its coordinates mapped by `fx` and `fy`.
    fn mapped(&self, fx: &dyn Fn(f64) -> f64, fy: &dyn Fn(f64) -> f64) -> Layer {
        let pts = |p: &[(f64, f64)]| p.iter().map(|(x, y)| (fx(*x), fy(*y))).collect();
        let bars = |b: &[(f64, f64, f64)], xy: bool| {
            b.iter()
                .map(|(a, b, c)| {
                    if xy {
                        (fx(*a), fy(*b), fy(*c))
                    } else {
                        (fx(*a), fx(*b), fy(*c))
                    }
                })
                .collect()
        };
        let mut l = self.clone();
        match &mut l {
            Layer::Line { points, .. } | Layer::Points { points, .. } => *points = pts(points),
            Layer::Band {
                x, lower, upper, ..
            } => {
                *x = x.iter().map(|v| fx(*v)).collect();
                *lower = lower.iter().map(|v| fy(*v)).collect();
                *upper = upper.iter().map(|v| fy(*v)).collect();
            }
            Layer::ErrorBars { bars: b, .. } => *b = bars(b, true),
            Layer::Bars { bars: b, .. } => *b = bars(b, false),
        }
        l
    }
    fn extent(&self, xs: &mut Vec<f64>, ys: &mut Vec<f64>) {
        match self {
            Layer::Line { points, .. } | Layer::Points { points, .. } => {
                for (x, y) in points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
                    xs.push(*x);
                    ys.push(*y);
                }
            }
            Layer::Band {
                x, lower, upper, ..
            } => {
                xs.extend(x.iter().copied());
                ys.extend(lower.iter().chain(upper).copied());
            }
            Layer::ErrorBars { bars, .. } => {
                for (x, lo, hi) in bars {
                    xs.push(*x);
                    ys.extend([*lo, *hi]);
                }
            }
            Layer::Bars { bars, .. } => {
                for (a, b, h) in bars {
                    xs.extend([*a, *b]);
                    ys.extend([0.0, *h]);
                }
            }
        }
    }
}

/// A labelled reference line across the plot: a target, a tolerance, an event.
#[derive(Clone, Debug)]
pub struct RefLine {
    pub at: f64,
    pub label: String,
    pub color: String,
    pub dashed: bool,
}

/// A chart: title, axis labels with units, layers, reference lines.
#[derive(Clone, Debug)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub width: f64,
    pub height: f64,
    pub layers: Vec<Layer>,
    /// Vertical lines at x = at.
    pub x_lines: Vec<RefLine>,
    /// Horizontal lines at y = at.
    pub y_lines: Vec<RefLine>,
    /// Ticks on whole numbers only (counts).
    pub y_integer: bool,
    /// Fixed ranges instead of the data's.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic x and y axes (data and ranges given as they are; values <= 0 are not
    /// drawn on a log axis).
    pub log: (bool, bool),
    /// The coordinates are already log10 of the data: ticks are labelled with their powers.
    decades: (bool, bool),
}

impl Figure {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            width: 820.0,
            height: 480.0,
            layers: vec![],
            x_lines: vec![],
            y_lines: vec![],
            y_integer: false,
            x_range: None,
            y_range: None,
            log: (false, false),
            decades: (false, false),
        }
    }

    /// Logarithmic axes: x, y or both.
    pub(crate) fn log_axes(mut self, x: bool, y: bool) -> Self {
        self.log = (x, y);
        self
    }

    /// This figure in log10 coordinates on its log axes, the other axis as it is.
    fn logged(&self) -> Figure {
        let l = |on: bool| {
            move |v: f64| {
                if !on {
                    v
                } else if v > 0.0 {
                    v.log10()
                } else {
                    f64::NAN
                }
            }
        };
        let (fx, fy) = (l(self.log.0), l(self.log.1));
        let mut f = self.clone();
        f.layers = self.layers.iter().map(|la| la.mapped(&fx, &fy)).collect();
        for r in &mut f.x_lines {
            r.at = fx(r.at);
        }
        for r in &mut f.y_lines {
            r.at = fy(r.at);
        }
        f.x_range = self.x_range.map(|(a, b)| (fx(a), fx(b)));
        f.y_range = self.y_range.map(|(a, b)| (fy(a), fy(b)));
        f.decades = self.log;
        f.log = (false, false);
        f
    }

    /// The next colour of the cycle (by the number of layers so far).
    pub(crate) fn next_color(&self) -> String {
        COLORS[self.layers.len() % COLORS.len()].to_string()
    }

    /// A polyline layer in the next colour.
    fn polyline(
        mut self,
        name: &str,
        points: Vec<(f64, f64)>,
        dashed: bool,
        markers: bool,
    ) -> Self {
        let color = self.next_color();
        self.layers.push(Layer::Line {
            name: name.into(),
            points,
            color,
            dashed,
            markers,
        });
        self
    }

    pub fn line(self, name: &str, points: Vec<(f64, f64)>) -> Self {
        self.polyline(name, points, false, false)
    }

    /// A line with a marker at every point (few points, e.g. a sweep).
    pub(crate) fn line_markers(self, name: &str, points: Vec<(f64, f64)>) -> Self {
        self.polyline(name, points, false, true)
    }

    pub(crate) fn dashed(self, name: &str, points: Vec<(f64, f64)>) -> Self {
        self.polyline(name, points, true, false)
    }

    pub fn points(mut self, name: &str, points: Vec<(f64, f64)>, radius: f64) -> Self {
        let color = self.next_color();
        self.layers.push(Layer::Points {
            name: name.into(),
            points,
            color,
            radius,
        });
        self
    }

    pub(crate) fn band(
        mut self,
        name: &str,
        x: Vec<f64>,
        lower: Vec<f64>,
        upper: Vec<f64>,
    ) -> Self {
        let color = self.next_color();
        self.layers.push(Layer::Band {
            name: name.into(),
            x,
            lower,
            upper,
            color,
        });
        self
    }

    pub(crate) fn error_bars(mut self, name: &str, bars: Vec<(f64, f64, f64)>) -> Self {
        let color = self.next_color();
        self.layers.push(Layer::ErrorBars {
            name: name.into(),
            bars,
            color,
        });
        self
    }

    pub(crate) fn bars(mut self, name: &str, bars: Vec<(f64, f64, f64)>) -> Self {
        let color = self.next_color();
        self.layers.push(Layer::Bars {
            name: name.into(),
            bars,
            color,
        });
        self.y_integer = true;
        self
    }

    pub(crate) fn vline(mut self, at: f64, label: &str, dashed: bool) -> Self {
        self.x_lines.push(RefLine {
            at,
            label: label.into(),
            color: if dashed { "#555" } else { "#000" }.into(),
            dashed,
        });
        self
    }

    pub(crate) fn hline(mut self, at: f64, label: &str, dashed: bool) -> Self {
        self.y_lines.push(RefLine {
            at,
            label: label.into(),
            color: if dashed { "#555" } else { "#000" }.into(),
            dashed,
        });
        self
    }

    /// The SVG document: the frame (title, grid, ticks, axis labels), the layers and reference
    /// lines clipped to the plot, the legend outside it on the right.
    pub fn svg(&self) -> String {
        if self.log.0 || self.log.1 {
            return self.logged().svg();
        }
        let (mut xs, mut ys) = (vec![], vec![]);
        for l in &self.layers {
            l.extent(&mut xs, &mut ys);
        }
        xs.extend(self.x_lines.iter().map(|l| l.at));
        ys.extend(self.y_lines.iter().map(|l| l.at));
        let (x0, x1) = self.x_range.unwrap_or_else(|| padded(&xs, 0.02));
        let (y0, y1) = self.y_range.unwrap_or_else(|| padded(&ys, 0.05));
        let legend: Vec<&Layer> = self
            .layers
            .iter()
            .filter(|l| !l.name().is_empty())
            .collect();
        let legend_w = if legend.is_empty() {
            0.0
        } else {
            let chars = legend.iter().map(|l| l.name().len()).max().unwrap_or(0);
            (40.0 + 7.0 * chars as f64).min(260.0)
        };
        let (ml, mr, mt, mb) = (80.0, 20.0 + legend_w, 40.0, 55.0);
        let fr = Frame {
            ml,
            mt,
            pw: self.width - ml - mr,
            ph: self.height - mt - mb,
            x: (x0, x1),
            y: (y0, y1),
        };
        let mut s = String::new();
        self.draw_frame(&mut s, &fr);
        let _ = write!(
            s,
            r#"<clipPath id="plot"><rect x="{ml}" y="{mt}" width="{pw}" height="{ph}"/></clipPath><g clip-path="url(#plot)">"#,
            pw = fr.pw,
            ph = fr.ph
        );
        let (sx, sy) = (|x: f64| fr.sx(x), |y: f64| fr.sy(y));
        for l in &self.layers {
            draw_layer(&mut s, l, &sx, &sy);
        }
        self.draw_reference_lines(&mut s, &fr);
        s += "</g>";
        draw_legend(&mut s, &fr, &legend);
        s += "</svg>\n";
        s
    }

    /// The SVG header, title, grid with tick labels, plot box and axis labels.
    fn draw_frame(&self, s: &mut String, fr: &Frame) {
        let (ml, mt, pw, ph) = (fr.ml, fr.mt, fr.pw, fr.ph);
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#,
            w = self.width,
            h = self.height
        );
        let _ = write!(
            s,
            r#"<rect width="100%" height="100%" fill="white"/><text x="{}" y="24" font-size="15" text-anchor="middle">{}</text>"#,
            ml + pw / 2.0,
            esc(&self.title)
        );
        let (xt, xl) = axis_ticks(fr.x, 8, false, self.decades.0);
        let (yt, yl) = axis_ticks(fr.y, 6, self.y_integer, self.decades.1);
        for (t, label) in xt.iter().zip(&xl) {
            let x = fr.sx(*t);
            let _ = write!(
                s,
                r##"<line x1="{x:.1}" y1="{mt}" x2="{x:.1}" y2="{b}" stroke="#e5e5e5"/><text x="{x:.1}" y="{ty}" text-anchor="middle">{}</text>"##,
                label,
                b = mt + ph,
                ty = mt + ph + 16.0
            );
        }
        for (t, label) in yt.iter().zip(&yl) {
            let y = fr.sy(*t);
            let _ = write!(
                s,
                r##"<line x1="{ml}" y1="{y:.1}" x2="{r}" y2="{y:.1}" stroke="#e5e5e5"/><text x="{tx}" y="{ty:.1}" text-anchor="end">{}</text>"##,
                label,
                r = ml + pw,
                tx = ml - 6.0,
                ty = y + 4.0
            );
        }
        let _ = write!(
            s,
            r##"<rect x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="#333"/><text x="{cx}" y="{xy}" text-anchor="middle">{xl}</text><text transform="translate(16 {cy}) rotate(-90)" text-anchor="middle">{yl}</text>"##,
            cx = ml + pw / 2.0,
            xy = self.height - 12.0,
            cy = mt + ph / 2.0,
            xl = esc(&self.x_label),
            yl = esc(&self.y_label)
        );
    }

    /// The vertical and horizontal reference lines with their labels.
    fn draw_reference_lines(&self, s: &mut String, fr: &Frame) {
        let (ml, mt, pw, ph) = (fr.ml, fr.mt, fr.pw, fr.ph);
        for (i, l) in self.x_lines.iter().enumerate() {
            let x = fr.sx(l.at);
            let _ = write!(
                s,
                r#"<line x1="{x:.1}" y1="{mt}" x2="{x:.1}" y2="{b}" stroke="{c}" stroke-width="1.2"{d}/><text x="{tx:.1}" y="{ty}" fill="{c}" font-size="11">{}</text>"#,
                esc(&l.label),
                b = mt + ph,
                c = l.color,
                d = dash(l.dashed),
                tx = x + 3.0,
                // Staggered, so that the labels of close lines do not overprint.
                ty = mt + 12.0 + 13.0 * i as f64
            );
        }
        for l in &self.y_lines {
            let y = fr.sy(l.at);
            let _ = write!(
                s,
                r#"<line x1="{ml}" y1="{y:.1}" x2="{r}" y2="{y:.1}" stroke="{c}" stroke-width="1.2"{d}/><text x="{tx}" y="{ty:.1}" fill="{c}" font-size="11" text-anchor="end">{}</text>"#,
                esc(&l.label),
                r = ml + pw,
                c = l.color,
                d = dash(l.dashed),
                tx = ml + pw - 4.0,
                ty = y - 3.0
            );
        }
    }

    /// Write the SVG to `path` under a temporary name, then rename: a figure appears whole or
    /// not at all.
    pub fn write(&self, path: &std::path::Path) -> Result<(), String> {
        crate::output::write_atomic(path, self.svg().as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// Where a figure's plot lies in its SVG: margins left and top, plot width and height, the
/// data ranges it maps.
struct Frame {
    ml: f64,
    mt: f64,
    pw: f64,
    ph: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    fn sx(&self, x: f64) -> f64 {
        self.ml + (x - self.x.0) / (self.x.1 - self.x.0) * self.pw
    }
    fn sy(&self, y: f64) -> f64 {
        self.mt + self.ph - (y - self.y.0) / (self.y.1 - self.y.0) * self.ph
    }
}

/// The legend, outside the plot on the right: each named layer's mark and name.
fn draw_legend(s: &mut String, fr: &Frame, legend: &[&Layer]) {
    for (i, l) in legend.iter().enumerate() {
        let (lx, ly) = (fr.ml + fr.pw + 14.0, fr.mt + 10.0 + 20.0 * i as f64);
        let c = l.color();
        match l {
            Layer::Points { .. } => {
                let _ = write!(
                    s,
                    r#"<circle cx="{}" cy="{ly}" r="4" fill="{c}"/>"#,
                    lx + 10.0
                );
            }
            Layer::Band { .. } | Layer::Bars { .. } => {
                let _ = write!(
                    s,
                    r#"<rect x="{lx}" y="{}" width="20" height="10" fill="{c}" fill-opacity="0.35"/>"#,
                    ly - 5.0
                );
            }
            Layer::Line { dashed, .. } => {
                let _ = write!(
                    s,
                    r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{c}" stroke-width="2"{}/>"#,
                    lx + 20.0,
                    dash(*dashed)
                );
            }
            Layer::ErrorBars { .. } => {
                let _ = write!(
                    s,
                    r#"<line x1="{x}" y1="{}" x2="{x}" y2="{}" stroke="{c}" stroke-width="1.5"/>"#,
                    ly - 6.0,
                    ly + 6.0,
                    x = lx + 10.0
                );
            }
        }
        let _ = write!(
            s,
            r#"<text x="{}" y="{}">{}</text>"#,
            lx + 26.0,
            ly + 4.0,
            esc(l.name())
        );
    }
}

fn dash(d: bool) -> &'static str {
    if d {
        r#" stroke-dasharray="6 4""#
    } else {
        ""
    }
}

fn draw_layer(s: &mut String, l: &Layer, sx: &dyn Fn(f64) -> f64, sy: &dyn Fn(f64) -> f64) {
    match l {
        Layer::Line {
            points,
            color,
            dashed,
            markers,
            ..
        } => {
            let mut d = String::new();
            let mut pen_up = true;
            for (x, y) in points {
                if !(x.is_finite() && y.is_finite()) {
                    pen_up = true;
                    continue;
                }
                let _ = write!(
                    d,
                    "{}{:.2},{:.2} ",
                    if pen_up { "M" } else { "L" },
                    sx(*x),
                    sy(*y)
                );
                pen_up = false;
            }
            let _ = write!(
                s,
                r#"<path d="{d}" fill="none" stroke="{color}" stroke-width="2"{}/>"#,
                dash(*dashed)
            );
            if *markers {
                for (x, y) in points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
                    let _ = write!(
                        s,
                        r#"<circle cx="{:.2}" cy="{:.2}" r="4" fill="{color}"/>"#,
                        sx(*x),
                        sy(*y)
                    );
                }
            }
        }
        Layer::Points {
            points,
            color,
            radius,
            ..
        } => {
            let _ = write!(s, r#"<g fill="{color}" fill-opacity="0.5">"#);
            for (x, y) in points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
                let _ = write!(
                    s,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="{radius}"/>"#,
                    sx(*x),
                    sy(*y)
                );
            }
            s.push_str("</g>");
        }
        Layer::Band {
            x,
            lower,
            upper,
            color,
            ..
        } => {
            let mut d = String::new();
            let fwd = x.iter().zip(upper);
            let back = x.iter().zip(lower).rev();
            for (i, (a, b)) in fwd.chain(back).enumerate() {
                if a.is_finite() && b.is_finite() {
                    let _ = write!(
                        d,
                        "{}{:.2},{:.2} ",
                        if i == 0 { "M" } else { "L" },
                        sx(*a),
                        sy(*b)
                    );
                }
            }
            let _ = write!(
                s,
                r#"<path d="{d}Z" fill="{color}" fill-opacity="0.25" stroke="none"/>"#
            );
        }
        Layer::ErrorBars { bars, color, .. } => {
            for (x, lo, hi) in bars {
                let (px, a, b) = (sx(*x), sy(*lo), sy(*hi));
                let _ = write!(
                    s,
                    r#"<path d="M{px:.1},{a:.1} L{px:.1},{b:.1} M{l:.1},{a:.1} L{r:.1},{a:.1} M{l:.1},{b:.1} L{r:.1},{b:.1}" stroke="{color}" stroke-width="1.5" fill="none"/>"#,
                    l = px - 5.0,
                    r = px + 5.0
                );
            }
        }
        Layer::Bars { bars, color, .. } => {
            for (a, b, h) in bars {
                let (x0, x1, y0, y1) = (sx(*a), sx(*b), sy(0.0), sy(*h));
                let _ = write!(
                    s,
                    r#"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="{color}" fill-opacity="0.7" stroke="white" stroke-width="0.5"/>"#,
                    x0,
                    y1,
                    (x1 - x0).max(0.0),
                    (y0 - y1).max(0.0)
                );
            }
        }
    }
}

/// The range of the finite values, padded by `pad` of the span each side; a unit frame for
/// no data and a unit span around a single value (or values that differ only in their last
/// bits: a span below SPAN_RESOLUTION of their magnitude).
pub fn padded(v: &[f64], pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &x in v.iter().filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if one_value(lo, hi) {
        let w = if lo == 0.0 { 0.5 } else { 0.05 * lo.abs() };
        return (lo - w, hi + w);
    }
    let p = pad * (hi - lo);
    (lo - p, hi + p)
}

/// A span of values below this fraction of their magnitude is taken as one value: its ticks
/// would be closer than f64 resolves (k step rounds to the same number for neighbouring k).
const SPAN_RESOLUTION: f64 = 1e-12;

/// [lo, hi] holds one value: empty, or narrower than SPAN_RESOLUTION of its magnitude (NaN
/// included).
fn one_value(lo: f64, hi: f64) -> bool {
    !(hi - lo > SPAN_RESOLUTION * lo.abs().max(hi.abs()))
}

/// An axis's tick positions and labels over `range`: 1-2-5 steps, or on a log axis (`decades`:
/// the coordinates are log10 of the values) the powers of ten and, where few decades are
/// shown, their 2 and 5 multiples, labelled with the values.
fn axis_ticks(
    range: (f64, f64),
    target: usize,
    integer: bool,
    decades: bool,
) -> (Vec<f64>, Vec<String>) {
    if !decades {
        let t = ticks(range.0, range.1, target, integer);
        let labels = t.iter().map(|v| tick_label(*v, &t)).collect();
        return (t, labels);
    }
    let (lo, hi) = range;
    if !(lo.is_finite() && hi.is_finite()) || hi - lo > 300.0 {
        return (vec![], vec![]);
    }
    let multiples: &[f64] = if hi - lo <= 2.5 {
        &[1.0, 2.0, 5.0]
    } else {
        &[1.0]
    };
    let mut at = Vec::new();
    for k in (lo.floor() as i32)..=(hi.ceil() as i32) {
        for m in multiples {
            let v = m * 10f64.powi(k);
            let x = v.log10();
            if x >= lo - 1e-9 && x <= hi + 1e-9 {
                at.push((x, v));
            }
        }
    }
    let labels = at.iter().map(|(_, v)| crate::output::human(*v)).collect();
    (at.into_iter().map(|(x, _)| x).collect(), labels)
}

/// Tick positions on a 1-2-5 step inside [lo, hi], about `target` of them; `lo` alone where
/// the span is empty, not finite, or below SPAN_RESOLUTION of the values.
pub(crate) fn ticks(lo: f64, hi: f64, target: usize, integer: bool) -> Vec<f64> {
    let raw = (hi - lo) / target.max(1) as f64;
    if !raw.is_finite() || one_value(lo, hi) {
        return vec![lo];
    }
    let mag = 10f64.powf(raw.log10().floor());
    let mut step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    if integer {
        step = step.max(1.0).round();
    }
    let first = (lo / step).ceil();
    let mut out = Vec::new();
    let mut k = first;
    while k * step <= hi + 1e-9 * step && out.len() < 100 {
        let v = k * step;
        // Snap values that are zero up to rounding, so no tick reads "-0.0".
        out.push(if v.abs() < 1e-9 * step { 0.0 } else { v });
        k += 1.0;
    }
    out
}

/// A tick's label with as many decimals as the step needs; scientific notation for very small
/// or very large values.
pub(crate) fn tick_label(v: f64, all: &[f64]) -> String {
    let step = match all {
        [a, b, ..] if (b - a).abs() > 0.0 => (b - a).abs(),
        _ => v.abs().max(1.0),
    };
    let big = all.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if v == 0.0 {
        return "0".into();
    }
    if big >= 1e6 || (step < 1e-3 && big < 1e-2) {
        let digits = ((big / step).log10().floor() as usize).clamp(0, 6);
        return format!("{v:.digits$e}");
    }
    // At most the 17 decimals an f64 holds (a format precision beyond u16 panics).
    let decimals = if step >= 1.0 {
        0
    } else {
        ((-step.log10().floor()) as usize).min(17)
    };
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// Escape text for SVG/HTML.
pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Horizontal grouped bars: one row per label, one bar per series (e.g. rank correlation and
/// standardized regression coefficient), values in [-1, 1], with a legend and a gap between
/// rows.
pub(crate) fn hbars(
    title: &str,
    x_label: &str,
    labels: &[String],
    series: &[(&str, Vec<f64>)],
) -> String {
    let rows = labels.len().max(1) as f64;
    let k = series.len().max(1) as f64;
    let (ml, mr, mt, mb) = (190.0, 190.0, 40.0, 50.0);
    let row_h = 10.0 + 12.0 * k;
    let (w, h) = (820.0, mt + mb + rows * row_h);
    let pw = w - ml - mr;
    let sx = |x: f64| ml + (x + 1.0) / 2.0 * pw;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{}" y="24" font-size="15" text-anchor="middle">{}</text>"#,
        ml + pw / 2.0,
        esc(title)
    );
    let t = ticks(-1.0, 1.0, 8, false);
    for v in &t {
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" y1="{mt}" x2="{x:.1}" y2="{b}" stroke="{c}"/><text x="{x:.1}" y="{ty}" text-anchor="middle">{}</text>"##,
            tick_label(*v, &t),
            x = sx(*v),
            b = h - mb,
            c = if *v == 0.0 { "#333" } else { "#e5e5e5" },
            ty = h - mb + 16.0
        );
    }
    let _ = write!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        ml + pw / 2.0,
        h - 12.0,
        esc(x_label)
    );
    for (i, l) in labels.iter().enumerate() {
        let y0 = mt + i as f64 * row_h + 5.0;
        let _ = write!(
            s,
            r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#,
            ml - 8.0,
            y0 + 6.0 * k + 4.0,
            esc(l)
        );
        for (j, (_, vals)) in series.iter().enumerate() {
            let v = vals.get(i).copied().unwrap_or(0.0);
            let v = if v.is_finite() {
                v.clamp(-1.0, 1.0)
            } else {
                0.0
            };
            let (a, b) = (sx(v.min(0.0)), sx(v.max(0.0)));
            let _ = write!(
                s,
                r#"<rect x="{a:.1}" y="{:.1}" width="{:.1}" height="10" fill="{}"/>"#,
                y0 + 12.0 * j as f64,
                b - a,
                COLORS[j % COLORS.len()]
            );
        }
    }
    for (j, (name, _)) in series.iter().enumerate() {
        let (lx, ly) = (w - mr + 14.0, mt + 10.0 + 20.0 * j as f64);
        let _ = write!(
            s,
            r#"<rect x="{lx}" y="{}" width="16" height="10" fill="{}"/><text x="{}" y="{}">{}</text>"#,
            ly - 5.0,
            COLORS[j % COLORS.len()],
            lx + 22.0,
            ly + 4.0,
            esc(name)
        );
    }
    s += "</svg>\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_never_negative_zero() {
        let t = ticks(-1e-5, 1e-5, 6, false);
        assert!(t.contains(&0.0));
        let labels: Vec<String> = t.iter().map(|v| tick_label(*v, &t)).collect();
        assert!(labels
            .iter()
            .all(|l| !l.starts_with("-0") || l.contains('e')));
        // Distinct labels: a tiny range is not printed as "-0.0" / "0.0" everywhere.
        let mut u = labels.clone();
        u.dedup();
        assert_eq!(u.len(), labels.len(), "{labels:?}");
        let t = ticks(0.0, 2000.0, 6, true);
        assert_eq!(tick_label(t[1], &t), "500");
        let t = ticks(0.0, 3.0, 6, true);
        assert!(t.iter().all(|v| v.fract() == 0.0), "{t:?}");
    }

    #[test]
    fn values_that_differ_in_their_last_bits_get_one_tick_and_a_label() {
        // A column whose runs differ by an ulp (a report of a few runs): no ticks closer than
        // f64 resolves, and no label formatted with an impossible precision (it panicked).
        let x = 149_798.325_591_744_42_f64;
        let y = f64::from_bits(x.to_bits() + 3);
        let (lo, hi) = padded(&[x, y], 0.05);
        assert!(hi - lo > 1e3, "a frame around the one value: {lo} {hi}");
        assert_eq!(ticks(x, y, 6, false), vec![x]);
        assert_eq!(tick_label(x, &[x, x]), "149798");
        assert!(!tick_label(1e-3, &[1e-3, 1e-3 + 1e-300]).is_empty());
    }

    #[test]
    fn a_figure_is_one_svg_with_its_legend_outside() {
        let f = Figure::new("t <&>", "x [s]", "y [m]")
            .line(
                "a",
                vec![(0.0, 0.0), (1.0, 1.0), (f64::NAN, 2.0), (2.0, 3.0)],
            )
            .vline(1.5, "staging", true);
        let s = f.svg();
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert!(s.contains("t &lt;&amp;&gt;"));
        // The break at NaN starts a new subpath.
        assert!(s.matches(" M").count() + s.matches("\"M").count() >= 2);
        assert!(s.contains(">staging<"));
        // Empty figures still draw.
        assert!(Figure::new("e", "x", "y").svg().contains("</svg>"));
    }
}
