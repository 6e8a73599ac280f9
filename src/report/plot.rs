//! Small SVG line/point plots (plotters, SVG backend only, so the same file is written on
//! every machine with no system font library), all in one style:
//!
//! - colours from the Okabe–Ito palette, which stays distinguishable under the common colour
//!   vision deficiencies (its yellow is left out: it does not show on white);
//! - a marker wherever a point is data (the shape cycles too, so series differ by more than
//!   colour), lines only for curves and fits; fits dashed over their curve, markers on top;
//! - real logarithmic axes (ticks at the values, not log10 of them);
//! - the legend in its own panel right of the axes, so it never covers data;
//! - a caption line under the title for what a reader needs to judge the figure (the run's
//!   resolution a, N and τ), light major grid lines only, optional vertical markers (the
//!   stop of the shear) and labels beside points (which setting a point is).

use plotters::coord::combinators::{BindKeyPoints, LogCoord, WithKeyPoints};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The Okabe–Ito colours used, in order (blue, vermillion, bluish green, reddish purple,
/// orange, sky blue, black).
pub(crate) const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// A marker shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// A filled circle.
    Circle,
    /// A filled square.
    Square,
    /// A filled triangle, point up.
    Triangle,
    /// A filled diamond.
    Diamond,
    /// A cross (×).
    Cross,
}

/// The shapes given in turn to series that do not choose one.
pub(crate) const MARKERS: [Marker; 5] = [
    Marker::Circle,
    Marker::Square,
    Marker::Triangle,
    Marker::Diamond,
    Marker::Cross,
];

/// How one series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Style {
    /// A curve (a time series, a fit): no markers.
    Line,
    /// Data points: markers only.
    Points,
    /// Data points joined by a line.
    LinePoints,
}

/// One named curve of (x, y) pairs.
#[derive(Clone, Debug)]
pub struct Series {
    pub(crate) name: String,
    pub(crate) points: Vec<(f64, f64)>,
    pub(crate) style: Style,
    /// Index into [`PALETTE`]; `None`: the series' position.
    pub(crate) color: Option<usize>,
    /// `None`: the next shape of `MARKERS` (for series with markers).
    pub marker: Option<Marker>,
    /// A dashed line, drawn over the solid curves (fits, references).
    pub(crate) dashed: bool,
    /// A label beside each point (same order as `points`; may be shorter).
    pub(crate) labels: Vec<String>,
}

impl Series {
    fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Self {
            name: name.into(),
            points,
            style,
            color: None,
            marker: None,
            dashed: false,
            labels: Vec::new(),
        }
    }
    /// A curve without markers.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Style::Line)
    }
    /// Data points.
    pub fn points(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Style::Points)
    }
    /// Data points joined by a line.
    pub(crate) fn line_points(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Style::LinePoints)
    }
    /// A fit or model curve: dashed.
    pub fn fit(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Style::Line).dashed()
    }
    pub(crate) fn color(mut self, i: usize) -> Self {
        self.color = Some(i);
        self
    }
    pub(crate) fn marker(mut self, m: Marker) -> Self {
        self.marker = Some(m);
        self
    }
    pub(crate) fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
    pub(crate) fn labels(mut self, l: Vec<String>) -> Self {
        self.labels = l;
        self
    }
}

/// Axis scaling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Scale {
    Linear,
    /// A logarithmic axis (non-positive values are left out).
    Log10,
}

/// A plot description: title, caption, axis labels and scales, and the series.
#[derive(Clone, Debug)]
pub struct Plot {
    pub(crate) title: String,
    /// A second line under the title (e.g. the resolution a, N, τ).
    pub(crate) caption: Option<String>,
    pub(crate) x_label: String,
    pub(crate) y_label: String,
    pub(crate) x_scale: Scale,
    pub(crate) y_scale: Scale,
    /// The x range shown; `None`: the data's.
    pub(crate) x_range: Option<(f64, f64)>,
    /// Dashed vertical lines with a label (e.g. the stop of the shear).
    pub(crate) vlines: Vec<(f64, String)>,
    pub(crate) series: Vec<Series>,
}

/// `a = 5, N = 1280, τ = 1.5`: the resolution of a run as the figures' captions give it.
pub fn resolution(radius: f64, triangles: u64, tau: f64) -> String {
    format!("a = {radius}, N = {triangles} triangles, τ = {tau}")
}

const WIDTH: u32 = 960;
const HEIGHT: u32 = 600;
const LEGEND_WIDTH: u32 = 250;

/// The ticks of a logarithmic axis over [a, b]: the decades when there are three or more,
/// else 1-2-5 of each decade, else 1-9, else (an axis within a factor of a few) evenly spaced
/// round values, so a narrow log axis still has labelled ticks.
pub(crate) fn log_ticks(a: f64, b: f64) -> Vec<f64> {
    let (d0, d1) = (a.log10().floor() as i32, b.log10().ceil() as i32);
    for mults in [
        &[1.0][..],
        &[1.0, 2.0, 5.0],
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
    ] {
        let t: Vec<f64> = (d0..=d1)
            .flat_map(|d| mults.iter().map(move |m| m * 10f64.powi(d)))
            .filter(|&v| v >= a && v <= b)
            .collect();
        if t.len() >= 3 {
            return t;
        }
    }
    let raw = (b - a) / 4.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|&st| st >= raw)
        .unwrap_or(10.0 * mag);
    let mut t = Vec::new();
    let mut v = (a / step).ceil() * step;
    while v <= b {
        t.push(v);
        v += step;
    }
    t
}

fn log_axis(a: f64, b: f64) -> WithKeyPoints<LogCoord<f64>> {
    (a..b).log_scale().with_key_points(log_ticks(a, b))
}

/// A tick label: up to four significant digits without trailing zeros, powers of ten for
/// very large or small values.
pub(crate) fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.0e}");
    }
    let digits = (3 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Splits a legend entry into lines of at most `n` characters at spaces.
fn wrap(s: &str, n: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for w in s.split(' ') {
        let cur = lines.last_mut().unwrap();
        if !cur.is_empty() && cur.chars().count() + 1 + w.chars().count() > n {
            lines.push(w.to_string());
        } else {
            if !cur.is_empty() {
                cur.push(' ');
            }
            cur.push_str(w);
        }
    }
    lines
}

fn draw_marker<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    at: CT::From,
    m: Marker,
    c: RGBColor,
) -> Result<(), String>
where
    CT::From: Clone,
{
    let fill = c.filled();
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("{e:?}");
    match m {
        Marker::Circle => area.draw(&(EmptyElement::at(at) + Circle::new((0, 0), 4, fill))),
        Marker::Square => {
            area.draw(&(EmptyElement::at(at) + Rectangle::new([(-4, -4), (4, 4)], fill)))
        }
        Marker::Triangle => {
            area.draw(&(EmptyElement::at(at) + TriangleMarker::new((0, 0), 6, fill)))
        }
        Marker::Diamond => area.draw(
            &(EmptyElement::at(at) + Polygon::new(vec![(0, -6), (5, 0), (0, 6), (-5, 0)], fill)),
        ),
        Marker::Cross => {
            area.draw(&(EmptyElement::at(at) + Cross::new((0, 0), 4, c.stroke_width(2))))
        }
    }
    .map_err(e)
}

/// One series resolved for drawing.
struct Drawn<'a> {
    pts: Vec<(f64, f64)>,
    s: &'a Series,
    color: RGBColor,
    marker: Option<Marker>,
}

impl Plot {
    /// An empty plot with linear axes.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            caption: None,
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            x_range: None,
            vlines: Vec::new(),
            series: Vec::new(),
        }
    }
    /// Both axes logarithmic (base 10).
    pub fn log_log(mut self) -> Self {
        self.x_scale = Scale::Log10;
        self.y_scale = Scale::Log10;
        self
    }
    /// Adds a series, drawn after those already added.
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
    pub(crate) fn caption(mut self, c: impl Into<String>) -> Self {
        self.caption = Some(c.into());
        self
    }
    pub(crate) fn x_range(mut self, x0: f64, x1: f64) -> Self {
        self.x_range = Some((x0, x1));
        self
    }
    pub(crate) fn vline(mut self, x: f64, label: impl Into<String>) -> Self {
        self.vlines.push((x, label.into()));
        self
    }

    /// Writes the plot as an SVG file, creating the parent folder.
    pub fn write_svg(&self, path: &Path) -> Result<(), String> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        let ok = |v: f64, s: Scale| v.is_finite() && (s == Scale::Linear || v > 0.0);
        let in_x = |x: f64| self.x_range.is_none_or(|(a, b)| x >= a && x <= b);
        let mut next_marker = 0;
        let data: Vec<Drawn> = self
            .series
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let pts = s
                    .points
                    .iter()
                    .copied()
                    .filter(|&(x, y)| ok(x, self.x_scale) && ok(y, self.y_scale) && in_x(x))
                    .collect();
                let marker = match s.style {
                    Style::Line => None,
                    _ => Some(s.marker.unwrap_or_else(|| {
                        next_marker += 1;
                        MARKERS[(next_marker - 1) % MARKERS.len()]
                    })),
                };
                Drawn {
                    pts,
                    s,
                    color: PALETTE[s.color.unwrap_or(i) % PALETTE.len()],
                    marker,
                }
            })
            .collect();
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for d in &data {
            for &(x, y) in &d.pts {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (1.0, 10.0, 1.0, 10.0);
        }
        if let Some((a, b)) = self.x_range {
            (x0, x1) = (a, b);
        }
        let pad = |a: f64, b: f64, s: Scale, exact: bool| match s {
            Scale::Log10 => {
                let (a, b) = if b > a { (a, b) } else { (a / 2.0, a * 2.0) };
                let f = (b / a).powf(0.05);
                (a / f, b * f)
            }
            Scale::Linear if exact && b > a => (a, b),
            Scale::Linear => {
                let d = if b > a {
                    (b - a) * 0.05
                } else {
                    a.abs().max(1.0) * 0.05
                };
                (a - d, b + d)
            }
        };
        let (x0, x1) = pad(x0, x1, self.x_scale, self.x_range.is_some());
        let (y0, y1) = pad(y0, y1, self.y_scale, false);

        let root = SVGBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
        let err = |e: DrawingAreaErrorKind<_>| format!("plot {}: {e:?}", path.display());
        root.fill(&WHITE).map_err(err)?;
        let head = if self.caption.is_some() { 62 } else { 40 };
        let (top, body) = root.split_vertically(head);
        top.draw_text(
            &self.title,
            &("sans-serif", 20).into_font().color(&BLACK),
            (14, 8),
        )
        .map_err(err)?;
        if let Some(c) = &self.caption {
            top.draw_text(
                c,
                &("sans-serif", 15).into_font().color(&BLACK.mix(0.8)),
                (14, 36),
            )
            .map_err(err)?;
        }
        let (chart_area, legend) = body.split_horizontally(WIDTH - LEGEND_WIDTH);
        let ys = (y0, y1);
        let res = match (self.x_scale, self.y_scale) {
            (Scale::Linear, Scale::Linear) => self.draw(&chart_area, x0..x1, y0..y1, &data, ys),
            (Scale::Log10, Scale::Linear) => {
                self.draw(&chart_area, log_axis(x0, x1), y0..y1, &data, ys)
            }
            (Scale::Linear, Scale::Log10) => {
                self.draw(&chart_area, x0..x1, log_axis(y0, y1), &data, ys)
            }
            (Scale::Log10, Scale::Log10) => {
                self.draw(&chart_area, log_axis(x0, x1), log_axis(y0, y1), &data, ys)
            }
        };
        res.map_err(|e| format!("plot {}: {e}", path.display()))?;
        self.draw_legend(&legend, &data)
            .map_err(|e| format!("plot {}: {e}", path.display()))?;
        root.present().map_err(err)?;
        Ok(())
    }

    fn draw<X, Y>(
        &self,
        area: &DrawingArea<SVGBackend, Shift>,
        xr: X,
        yr: Y,
        data: &[Drawn],
        (y0, y1): (f64, f64),
    ) -> Result<(), String>
    where
        X: AsRangedCoord<Value = f64>,
        Y: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let e = |e: DrawingAreaErrorKind<_>| format!("{e:?}");
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(xr, yr)
            .map_err(e)?;
        chart
            .configure_mesh()
            .bold_line_style(BLACK.mix(0.12))
            .light_line_style(TRANSPARENT)
            .axis_desc_style(("sans-serif", 16))
            .label_style(("sans-serif", 13))
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .draw()
            .map_err(e)?;
        let grey = BLACK.mix(0.55);
        for (x, label) in &self.vlines {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(*x, y0), (*x, y1)],
                    6,
                    4,
                    grey.stroke_width(1),
                ))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((*x, y1))
                        + Text::new(label.clone(), (5, 4), ("sans-serif", 13).into_font()),
                ))
                .map_err(e)?;
        }
        // Solid curves first, then the dashed ones (fits: the curve under a fit shows through
        // its gaps), then markers and labels on top.
        for d in data
            .iter()
            .filter(|d| !d.s.dashed && d.s.style != Style::Points)
        {
            let w = if d.s.style == Style::Line { 2 } else { 1 };
            chart
                .draw_series(LineSeries::new(d.pts.clone(), d.color.stroke_width(w)))
                .map_err(e)?;
        }
        for d in data
            .iter()
            .filter(|d| d.s.dashed && d.s.style != Style::Points)
        {
            chart
                .draw_series(DashedLineSeries::new(
                    d.pts.clone(),
                    8,
                    6,
                    d.color.stroke_width(2),
                ))
                .map_err(e)?;
        }
        let plot = chart.plotting_area();
        for d in data {
            if let Some(m) = d.marker {
                for &p in &d.pts {
                    draw_marker(plot, p, m, d.color)?;
                }
            }
            for (p, l) in d.s.points.iter().zip(&d.s.labels) {
                if d.pts.contains(p) && !l.is_empty() {
                    plot.draw(
                        &(EmptyElement::at(*p)
                            + Text::new(
                                l.clone(),
                                (6, -16),
                                ("sans-serif", 11).into_font().color(&d.color),
                            )),
                    )
                    .map_err(e)?;
                }
            }
        }
        Ok(())
    }

    fn draw_legend(
        &self,
        area: &DrawingArea<SVGBackend, Shift>,
        data: &[Drawn],
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<_>| format!("{e:?}");
        let font = ("sans-serif", 13).into_font().color(&BLACK);
        let mut y = 24;
        for d in data.iter().filter(|d| !d.s.name.is_empty()) {
            let c = d.color;
            if d.s.style != Style::Points {
                if d.s.dashed {
                    area.draw(&plotters::element::DashedPathElement::new(
                        vec![(8, y), (40, y)],
                        8,
                        5,
                        c.stroke_width(2),
                    ))
                    .map_err(e)?;
                } else {
                    area.draw(&PathElement::new(vec![(8, y), (40, y)], c.stroke_width(2)))
                        .map_err(e)?;
                }
            }
            if let Some(m) = d.marker {
                draw_marker(area, (24, y), m, c)?;
            }
            for (k, line) in wrap(&d.s.name, 26).iter().enumerate() {
                area.draw_text(line, &font, (48, y - 7 + 16 * k as i32))
                    .map_err(e)?;
                if k > 0 {
                    y += 16;
                }
            }
            y += 22;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legend_wraps_at_spaces_and_markers_cycle() {
        assert_eq!(
            wrap("fit eq. 4.1: k tau_s = 0.526", 12),
            vec!["fit eq. 4.1:", "k tau_s =", "0.526"]
        );
        let dir = crate::io::testutil::scratch("plot-style");
        let p = Plot::new("t", "x", "y")
            .caption(resolution(5.0, 1280, 1.5))
            .log_log()
            .vline(2.0, "stop")
            .with(
                Series::points("a", vec![(1.0, 1.0), (10.0, 0.1), (-1.0, 3.0)])
                    .labels(vec!["r = 1".into()]),
            )
            .with(Series::points("b", vec![(2.0, 2.0)]))
            .with(Series::fit("fit", vec![(1.0, 1.0), (10.0, 0.1)]));
        let f = dir.join("p.svg");
        p.write_svg(&f).unwrap();
        let svg = std::fs::read_to_string(&f).unwrap();
        assert!(svg.contains("a = 5, N = 1280 triangles, τ = 1.5"));
        assert!(svg.contains("r = 1"));
        // Series a: circles; b: squares (rect); Okabe–Ito blue and vermillion.
        assert!(svg.contains("<circle") && svg.contains("<rect"));
        assert!(
            svg.contains("#0072B2") && svg.contains("#D55E00"),
            "palette colours"
        );
        assert!(!svg.contains("log10"), "real log axes, not log10 labels");
        assert_eq!(
            log_ticks(5.0, 300.0),
            vec![5.0, 10.0, 20.0, 50.0, 100.0, 200.0]
        );
        assert!(log_ticks(0.016, 0.026).len() >= 3);
        assert_eq!(log_ticks(1e-4, 1.0).len(), 5);
        assert_eq!(
            (tick(100.0), tick(0.25), tick(0.001), tick(2e-5), tick(12.5)),
            (
                "100".into(),
                "0.25".into(),
                "0.001".into(),
                "2e-5".into(),
                "12.5".into()
            )
        );
    }
}
