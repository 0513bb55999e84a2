//! Line charts in panels (PNG and SVG), for the paper's figures.

use std::path::{Path, PathBuf};

type BackendCoord = (i32, i32);
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::{ensure_fonts, PlotError, FONT};

/// A qualitative palette (Tableau 10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// How a curve's line is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Dash {
    #[default]
    Solid,
    Dashed,
    Dotted,
    /// Markers only, no line.
    None,
}

/// The symbol at each point of a curve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Marker {
    #[default]
    None,
    Circle,
    Triangle,
    Square,
    Cross,
}

/// One curve. NaN points break the line.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
    pub dash: Dash,
    pub marker: Marker,
    /// Line width in pixels.
    pub width: u32,
    /// Error bars: the half-width at each point, same length as `points`
    /// (empty: none; NaN: no bar at that point).
    pub err: Vec<f64>,
}

impl Default for Series {
    fn default() -> Series {
        Series {
            name: String::new(),
            points: Vec::new(),
            color: PALETTE[0],
            dash: Dash::Solid,
            marker: Marker::None,
            width: 2,
            err: Vec::new(),
        }
    }
}

impl Series {
    /// The (x, y − e, y + e) of every finite point with a finite error bar.
    pub fn bars(&self) -> Vec<(f64, f64, f64)> {
        self.points
            .iter()
            .zip(&self.err)
            .filter(|((x, y), e)| x.is_finite() && y.is_finite() && e.is_finite())
            .map(|(&(x, y), &e)| (x, y - e.abs(), y + e.abs()))
            .collect()
    }
}

/// A vertical marker line.
#[derive(Clone, Debug)]
pub struct VLine {
    pub x: f64,
    /// Legend text (empty: no legend entry).
    pub label: String,
    pub color: RGBColor,
    pub dash: Dash,
}

impl VLine {
    /// A grey dotted line.
    pub fn new(x: f64, label: impl Into<String>) -> VLine {
        VLine {
            x,
            label: label.into(),
            color: RGBColor(120, 120, 120),
            dash: Dash::Dotted,
        }
    }
}

/// A labelled point (a star) drawn over the curves.
#[derive(Clone, Debug)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

/// Where a panel's legend sits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Legend {
    #[default]
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

/// One panel: axes, labels, curves, optional vertical marker lines.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Legend corner (default upper right).
    pub legend: Legend,
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Draw y = 0.
    pub zero_line: bool,
    /// Vertical marker lines.
    pub vlines: Vec<VLine>,
    /// Labelled points.
    pub points: Vec<Point>,
    /// Fixed y range (else the data's, padded).
    pub y_range: Option<(f64, f64)>,
    /// A logarithmic x axis (points at x ≤ 0 are not drawn).
    pub x_log: bool,
    /// Named x ticks (a categorical axis): when not empty, the x axis is
    /// labelled only at these x, with these names, and spans them ± 0.5.
    pub x_ticks: Vec<(f64, String)>,
}

/// A tick label on an axis that spans `span`: at most 6 significant
/// digits and no spurious `.0` (`80`, `0.3`, `1e-5`); a tick within
/// round-off of zero is `0`.
pub fn tick_text(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span.abs() {
        "0".to_string()
    } else {
        crate::params::fmt_sig(v, 6)
    }
}

/// The x tick label at `v`: the named tick there (none between named
/// ticks) or the number.
fn x_tick(p: &Panel, v: f64, span: f64) -> String {
    if p.x_ticks.is_empty() {
        return tick_text(v, span);
    }
    p.x_ticks
        .iter()
        .find(|t| (t.0 - v).abs() <= 1e-9 * span.abs().max(1.0))
        .map_or_else(String::new, |t| t.1.clone())
}

fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

fn bounds(p: &Panel) -> ((f64, f64), (f64, f64)) {
    let extra: Vec<(f64, f64)> = p.points.iter().map(|q| (q.x, q.y)).collect();
    let bar_ends: Vec<(f64, f64)> = p
        .series
        .iter()
        .flat_map(|s| s.bars())
        .flat_map(|(x, lo, hi)| [(x, lo), (x, hi)])
        .collect();
    let pts = p
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .chain(extra.iter())
        .chain(bar_ends.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite() && (!p.x_log || *x > 0.0));
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        return ((if p.x_log { 0.1 } else { 0.0 }, 1.0), (0.0, 1.0));
    }
    if p.zero_line {
        y0 = y0.min(0.0);
        y1 = y1.max(0.0);
    }
    let pad = |a: f64, b: f64, f: f64| {
        let d = if b > a {
            (b - a) * f
        } else {
            a.abs().max(1.0) * 0.1
        };
        (a - d, b + d)
    };
    let y = p.y_range.unwrap_or_else(|| pad(y0, y1, 0.06));
    let marked = !p.points.is_empty() || p.series.iter().any(|s| s.marker != Marker::None);
    let fx: f64 = if marked { 0.02 } else { 0.0 };
    let x = if !p.x_ticks.is_empty() {
        let xs = p.x_ticks.iter().map(|t| t.0);
        (
            xs.clone().fold(f64::INFINITY, f64::min) - 0.5,
            xs.fold(f64::NEG_INFINITY, f64::max) + 0.5,
        )
    } else if p.x_log {
        // Padded in log space; a single x gets a factor e^1.2 each side.
        let (a, b) = (x0.ln(), x1.ln());
        let (a, b) = if b > a {
            pad(a, b, fx.max(0.04))
        } else {
            (a - 1.2, b + 1.2)
        };
        (a.exp(), b.exp())
    } else {
        pad(x0, x1, fx)
    };
    (x, y)
}

/// The outline of a marker around (0, 0), in pixels (empty for none).
fn marker_shape(m: Marker) -> Vec<BackendCoord> {
    let ring = |n: usize, r: f64, phase: f64| -> Vec<BackendCoord> {
        (0..n)
            .map(|k| {
                let t = phase + std::f64::consts::TAU * k as f64 / n as f64;
                ((r * t.cos()).round() as i32, (r * t.sin()).round() as i32)
            })
            .collect()
    };
    match m {
        Marker::None => Vec::new(),
        Marker::Circle => ring(12, 3.5, 0.0),
        Marker::Triangle => ring(3, 5.5, -std::f64::consts::FRAC_PI_2),
        Marker::Square => vec![(-3, -3), (3, -3), (3, 3), (-3, 3)],
        Marker::Cross => vec![
            (-1, -5),
            (1, -5),
            (1, -1),
            (5, -1),
            (5, 1),
            (1, 1),
            (1, 5),
            (-1, 5),
            (-1, 1),
            (-5, 1),
            (-5, -1),
            (-1, -1),
        ],
    }
}

/// The marker's polygon and fill (an invisible dot for none).
fn marker_poly(m: Marker, c: RGBColor, dx: i32) -> (Vec<BackendCoord>, ShapeStyle) {
    let shape = marker_shape(m);
    if shape.is_empty() {
        (vec![(dx, 0)], c.mix(0.0).filled())
    } else {
        (
            shape.into_iter().map(|(x, y)| (x + dx, y)).collect(),
            c.filled(),
        )
    }
}

/// (dash length, gap) in pixels of a line style.
fn pattern(d: Dash) -> (u32, u32) {
    match d {
        Dash::Solid | Dash::None => (1000, 0),
        Dash::Dashed => (9, 6),
        Dash::Dotted => (2, 5),
    }
}

/// The pieces of a legend swatch: line style, dash pattern, marker.
struct Swatch {
    line: ShapeStyle,
    size: u32,
    gap: u32,
    poly: Vec<BackendCoord>,
    fill: ShapeStyle,
}

impl Swatch {
    fn new(c: RGBColor, dash: Dash, marker: Marker, width: u32) -> Swatch {
        let (size, gap) = pattern(dash);
        let line = if dash == Dash::None {
            c.mix(0.0).stroke_width(width)
        } else {
            c.stroke_width(width)
        };
        let (poly, fill) = marker_poly(marker, c, 12);
        Swatch {
            line,
            size,
            gap,
            poly,
            fill,
        }
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> Result<(), PlotError> {
    let ((x0, x1), y) = bounds(p);
    if p.x_log {
        let ticks = super::heatmap::log_ticks(x0, x1);
        draw_panel_on(area, p, (x0..x1).log_scale().with_key_points(ticks), y)
    } else {
        draw_panel_on(area, p, x0..x1, y)
    }
}

type Chart<'a, DB, X> =
    ChartContext<'a, DB, Cartesian2d<X, plotters::coord::types::RangedCoordf64>>;

/// The panel on the x axis `xr` (linear or log) and y range `(y0, y1)`.
fn draw_panel_on<DB, X>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    xr: X,
    (y0, y1): (f64, f64),
) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT, 18))
        .margin(10)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(xr, y0..y1)
        .map_err(draw_err)?;
    let xs = chart.x_range();
    let x_span = xs.end - xs.start;
    chart
        .configure_mesh()
        .x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .light_line_style(RGBColor(238, 238, 238))
        .x_label_formatter(&|v| x_tick(p, *v, x_span))
        .y_label_formatter(&|v| tick_text(*v, y1 - y0))
        .draw()
        .map_err(draw_err)?;
    let (x0, x1) = (xs.start, xs.end);
    if p.zero_line {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x0, 0.0), (x1, 0.0)],
                BLACK.stroke_width(1),
            )))
            .map_err(draw_err)?;
    }
    draw_vlines(&mut chart, &p.vlines, (y0, y1))?;
    for s in &p.series {
        draw_series(&mut chart, s, p.x_log)?;
    }
    for q in &p.points {
        let star = RGBColor(0, 0, 0);
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((q.x, q.y))
                    + TriangleMarker::new((0, 0), 8, star.filled())
                    + Text::new(q.label.clone(), (8, -18), (FONT, 13).into_font()),
            ))
            .map_err(draw_err)?;
    }
    if p.series.iter().any(|s| !s.name.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .label_font((FONT, 13))
            .position(match p.legend {
                Legend::UpperRight => SeriesLabelPosition::UpperRight,
                Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
                Legend::LowerRight => SeriesLabelPosition::LowerRight,
                Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
            })
            .draw()
            .map_err(draw_err)?;
    }
    Ok(())
}

/// Vertical marker lines over the whole y range, with legend entries.
fn draw_vlines<'a, DB, X>(
    chart: &mut Chart<'a, DB, X>,
    vlines: &[VLine],
    (y0, y1): (f64, f64),
) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64>,
{
    for v in vlines {
        let style = v.color.stroke_width(2);
        let pts = vec![(v.x, y0), (v.x, y1)];
        let anno = match v.dash {
            Dash::Dashed => chart.draw_series(DashedLineSeries::new(pts, 8, 6, style)),
            Dash::Dotted => chart.draw_series(DashedLineSeries::new(pts, 2, 4, style)),
            _ => chart.draw_series(LineSeries::new(pts, style)),
        }
        .map_err(draw_err)?;
        if !v.label.is_empty() {
            let sw = Swatch::new(v.color, v.dash, Marker::None, 2);
            anno.label(v.label.clone()).legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + DashedPathElement::new(vec![(0, 0), (24, 0)], sw.size, sw.gap, sw.line)
                    + Polygon::new(sw.poly.clone(), sw.fill)
            });
        }
    }
    Ok(())
}

/// One curve: its finite runs (NaN breaks the line; x ≤ 0 too on a log
/// axis), markers, error bars with caps, and one legend entry.
fn draw_series<'a, DB, X>(
    chart: &mut Chart<'a, DB, X>,
    s: &Series,
    x_log: bool,
) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64>,
{
    let style = s.color.stroke_width(s.width);
    let drawable = |x: f64, y: f64| x.is_finite() && y.is_finite() && (!x_log || x > 0.0);
    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for &(x, y) in &s.points {
        if drawable(x, y) {
            runs.last_mut().expect("a run").push((x, y));
        } else if !runs.last().expect("a run").is_empty() {
            runs.push(Vec::new());
        }
    }
    let bars: Vec<(f64, f64, f64)> = s
        .bars()
        .into_iter()
        .filter(|&(x, lo, hi)| drawable(x, lo) && hi.is_finite())
        .collect();
    chart
        .draw_series(bars.iter().map(|&(x, lo, _)| {
            EmptyElement::at((x, lo))
                + PathElement::new(vec![(-4, 0), (4, 0)], s.color.stroke_width(1))
        }))
        .map_err(draw_err)?;
    chart
        .draw_series(bars.iter().map(|&(x, _, hi)| {
            EmptyElement::at((x, hi))
                + PathElement::new(vec![(-4, 0), (4, 0)], s.color.stroke_width(1))
        }))
        .map_err(draw_err)?;
    chart
        .draw_series(
            bars.iter().map(|&(x, lo, hi)| {
                PathElement::new(vec![(x, lo), (x, hi)], s.color.stroke_width(1))
            }),
        )
        .map_err(draw_err)?;
    let mut first = !s.name.is_empty();
    for run in runs.into_iter().filter(|r| !r.is_empty()) {
        let anno = match s.dash {
            Dash::Solid => chart.draw_series(LineSeries::new(run.clone(), style)),
            Dash::Dashed => chart.draw_series(DashedLineSeries::new(run.clone(), 9, 6, style)),
            Dash::Dotted => chart.draw_series(DashedLineSeries::new(run.clone(), 2, 5, style)),
            Dash::None => chart.draw_series(std::iter::empty::<PathElement<(f64, f64)>>()),
        }
        .map_err(draw_err)?;
        if first {
            let sw = Swatch::new(s.color, s.dash, s.marker, s.width);
            anno.label(s.name.clone()).legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + DashedPathElement::new(vec![(0, 0), (24, 0)], sw.size, sw.gap, sw.line)
                    + Polygon::new(sw.poly.clone(), sw.fill)
            });
            first = false;
        }
        if s.marker != Marker::None {
            let (poly, fill) = marker_poly(s.marker, s.color, 0);
            chart
                .draw_series(
                    run.iter()
                        .map(|&pt| EmptyElement::at(pt) + Polygon::new(poly.clone(), fill)),
                )
                .map_err(draw_err)?;
        }
    }
    Ok(())
}

/// Pixel height of one caption line.
const CAPTION_LINE: u32 = 19;

fn draw_all<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    panels: &[Panel],
    cols: usize,
    caption: &[String],
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(draw_err)?;
    let (_, h) = root.dim_in_pixel();
    let cap_h = if caption.is_empty() {
        0
    } else {
        CAPTION_LINE * caption.len() as u32 + 14
    };
    let (plots, cap) = root.split_vertically(h - cap_h);
    let rows = panels.len().div_ceil(cols);
    let areas = plots.split_evenly((rows, cols));
    for (a, p) in areas.iter().zip(panels) {
        draw_panel(a, p)?;
    }
    for (i, line) in caption.iter().enumerate() {
        cap.draw(&Text::new(
            line.clone(),
            (16, 4 + (i as u32 * CAPTION_LINE) as i32),
            (FONT, 14).into_font().color(&RGBColor(40, 40, 40)),
        ))
        .map_err(draw_err)?;
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

/// Draw `panels` in a grid `cols` wide to `base.png` and `base.svg`
/// (each panel 620 × 460 px); returns both paths.
pub fn render(panels: &[Panel], cols: usize, base: &Path) -> Result<Vec<PathBuf>, PlotError> {
    render_captioned(panels, cols, &[], base)
}

/// [`render`] with caption lines under the panels.
pub fn render_captioned(
    panels: &[Panel],
    cols: usize,
    caption: &[String],
    base: &Path,
) -> Result<Vec<PathBuf>, PlotError> {
    render_sized(panels, cols, caption, (620, 460), base)
}

/// [`render_captioned`] with each panel `panel` = (width, height) pixels.
pub fn render_sized(
    panels: &[Panel],
    cols: usize,
    caption: &[String],
    panel: (u32, u32),
    base: &Path,
) -> Result<Vec<PathBuf>, PlotError> {
    ensure_fonts();
    let rows = panels.len().div_ceil(cols) as u32;
    let cap_h = if caption.is_empty() {
        0
    } else {
        CAPTION_LINE * caption.len() as u32 + 14
    };
    let size = (panel.0 * cols as u32, panel.1 * rows + cap_h);
    let mut rgb = super::rgb_buffer(size);
    draw_all(
        BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area(),
        panels,
        cols,
        caption,
    )?;
    let mut svg = String::new();
    draw_all(
        SVGBackend::with_string(&mut svg, size).into_drawing_area(),
        panels,
        cols,
        caption,
    )?;
    super::save_figure(base, size, &rgb, &svg)
}
