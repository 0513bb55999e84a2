//! One heatmap (PNG and SVG): cells coloured by value, masked cells grey,
//! a colour bar, log axes where the sweep axis was log-spaced, the zero
//! contour (marching squares on the cell centres, by the `contour` crate)
//! where asked, labelled points, and an optional one-row strip above the
//! map (a design that has no value on the y axis, e.g. the linear hinge
//! over stop angles).

use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::colormap::{ColorMap, MASKED};

/// Colour of cells flagged as `edge` (e.g. no operating point inside the
/// scanned frequencies).
pub const EDGE: RGBColor = RGBColor(222, 200, 150);
use super::lines::tick_text;
use super::{ensure_fonts, PlotError, FONT};

/// One plotted axis.
#[derive(Clone, Debug)]
pub struct PlotAxis {
    /// "freq [Hz]".
    pub label: String,
    /// Cell-centre values (at least two).
    pub values: Vec<f64>,
    pub log: bool,
}

/// A labelled point drawn over the map (data coordinates).
#[derive(Clone, Debug)]
pub struct MapPoint {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

/// One extra row drawn above the map over the same x axis and colours.
#[derive(Clone, Debug)]
pub struct Strip {
    /// Row label ("linear hinge").
    pub label: String,
    /// One value per x cell.
    pub z: Vec<f64>,
    pub masked: Vec<bool>,
    /// Cells drawn in the [`EDGE`] colour (empty: none).
    pub edge: Vec<bool>,
    /// Points on the strip (their x).
    pub points: Vec<MapPoint>,
}

/// A 2-D field to draw.
#[derive(Clone, Debug, Default)]
pub struct Heatmap {
    pub title: String,
    /// A second, smaller title line (the fixed parameters, …; empty: none).
    pub subtitle: String,
    pub x: PlotAxis,
    pub y: PlotAxis,
    /// z[iy * nx + ix].
    pub z: Vec<f64>,
    /// Cells drawn grey (not ok); same layout as `z`.
    pub masked: Vec<bool>,
    /// Label of the colour bar, with unit.
    pub bar_label: String,
    /// Diverging colour map centred on zero (else sequential).
    pub diverging: bool,
    /// Draw the z = 0 contour.
    pub zero_contour: bool,
    /// Upper bound on the diverging map's limit |z| (colours saturate
    /// beyond it); None: the 95th percentile of |z|.
    pub limit: Option<f64>,
    /// Cells drawn in the [`EDGE`] colour, same layout as `z` (empty: none).
    pub edge: Vec<bool>,
    /// What the edge colour means ("L/D still rising at 300 Hz").
    pub edge_label: String,
    pub points: Vec<MapPoint>,
    pub strip: Option<Strip>,
    /// A line of text under the map (the colour scale's saturation, …).
    pub note: String,
    /// Cells hatched (an error bar above `hatch_label`'s threshold), same
    /// layout as `z` (empty: none).
    pub hatched: Vec<bool>,
    /// Cells drawn with a dot: the cells a refined sweep simulated
    /// (`plot --samples`), same layout as `z` (empty: none).
    pub samples: Vec<bool>,
    /// What hatching means ("error bar > 0.01").
    pub hatch_label: String,
    /// The field's unit as people write it (`µN·m`; empty when
    /// dimensionless), printed after the colour scale's numbers.
    pub unit: String,
    /// A categorical field (status codes): one colour per code and a
    /// legend instead of the colour bar (empty: a continuous field).
    pub categories: Vec<Category>,
}

/// One value of a categorical field: its code in `z`, its name, its colour.
#[derive(Clone, Debug, PartialEq)]
pub struct Category {
    pub code: f64,
    pub name: String,
    pub color: RGBColor,
}

/// Significant digits of the numbers in notes and on the colour bar.
pub const NOTE_DIGITS: usize = 4;

/// `v` with at most [`NOTE_DIGITS`] significant digits and `unit`
/// (`1.7e-5 µN·m`; `0`, never `-0`).
pub fn with_unit(v: f64, unit: &str) -> String {
    let n = crate::params::fmt_sig(v, NOTE_DIGITS);
    if unit.is_empty() {
        n
    } else {
        format!("{n} {unit}")
    }
}

impl Default for PlotAxis {
    fn default() -> PlotAxis {
        PlotAxis {
            label: String::new(),
            values: vec![0.0, 1.0],
            log: false,
        }
    }
}

/// Tick values 1, 2, 5 × 10ⁿ inside [lo, hi] (with 3 added when few fit),
/// as exact decimals so labels read "0.3", not "0.30000000000000004".
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let pick = |ms: &[u32]| -> Vec<f64> {
        let (d0, d1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let mut t = Vec::new();
        for d in d0..=d1 {
            for &m in ms {
                let v: f64 = format!("{m}e{d}").parse().expect("a number");
                if v >= lo && v <= hi {
                    t.push(v);
                }
            }
        }
        t
    };
    let t = pick(&[1, 2, 5]);
    if t.len() >= 4 {
        t
    } else {
        pick(&[1, 2, 3, 5, 7])
    }
}

/// SVG heatmaps keep at most this many cells per axis (the PNG keeps all):
/// a 416 × 401 map is otherwise a 15 MB file of rectangles.
pub const SVG_MAX_CELLS_PER_AXIS: usize = 120;

impl Heatmap {
    /// Every k-th cell (evenly spaced indices, ends kept) so that neither
    /// axis has more than `max` cells.
    pub fn decimated(&self, max: usize) -> Heatmap {
        let pick = |n: usize| -> Vec<usize> {
            if n <= max {
                (0..n).collect()
            } else {
                (0..max)
                    .map(|k| ((k * (n - 1)) as f64 / (max - 1) as f64).round() as usize)
                    .collect()
            }
        };
        let (nx, ny) = (self.x.values.len(), self.y.values.len());
        let (ix, iy) = (pick(nx), pick(ny));
        let mut z = Vec::with_capacity(ix.len() * iy.len());
        let mut masked = Vec::with_capacity(z.capacity());
        let mut edge = Vec::new();
        let mut hatched = Vec::new();
        let mut samples = Vec::new();
        for &j in &iy {
            for &i in &ix {
                z.push(self.z[j * nx + i]);
                masked.push(self.masked[j * nx + i]);
                if !self.edge.is_empty() {
                    edge.push(self.edge[j * nx + i]);
                }
                if !self.hatched.is_empty() {
                    hatched.push(self.hatched[j * nx + i]);
                }
                if !self.samples.is_empty() {
                    samples.push(self.samples[j * nx + i]);
                }
            }
        }
        let strip = self.strip.as_ref().map(|s| Strip {
            z: ix.iter().map(|&i| s.z[i]).collect(),
            masked: ix.iter().map(|&i| s.masked[i]).collect(),
            edge: if s.edge.is_empty() {
                Vec::new()
            } else {
                ix.iter().map(|&i| s.edge[i]).collect()
            },
            ..s.clone()
        });
        Heatmap {
            x: PlotAxis {
                values: ix.iter().map(|&i| self.x.values[i]).collect(),
                ..self.x.clone()
            },
            y: PlotAxis {
                values: iy.iter().map(|&j| self.y.values[j]).collect(),
                ..self.y.clone()
            },
            z,
            masked,
            edge,
            hatched,
            samples,
            strip,
            ..self.clone()
        }
    }
}

/// Cell edges around centres `v` (geometric midpoints on log axes).
pub fn cell_edges(v: &[f64], log: bool) -> Vec<f64> {
    let t: Vec<f64> = v.iter().map(|&x| if log { x.ln() } else { x }).collect();
    let n = t.len();
    let mut e = Vec::with_capacity(n + 1);
    e.push(t[0] - 0.5 * (t[1] - t[0]));
    for i in 0..n - 1 {
        e.push(0.5 * (t[i] + t[i + 1]));
    }
    e.push(t[n - 1] + 0.5 * (t[n - 1] - t[n - 2]));
    if log {
        e.iter_mut().for_each(|x| *x = x.exp());
    }
    e
}

/// Polylines of the z = 0 contour through the cell centres, in data
/// coordinates (log axes interpolated in log space). Marching squares by
/// the `contour` crate; pieces on the grid's border or touching a masked
/// or non-finite cell are cut out, so no line runs along a mask.
pub fn zero_contour(h: &Heatmap) -> Vec<Vec<(f64, f64)>> {
    let (nx, ny) = (h.x.values.len(), h.y.values.len());
    let bad = |k: usize| h.masked[k] || !h.z[k].is_finite();
    // Masked cells get a finite stand-in; every piece next to them is cut.
    let values: Vec<f64> = (0..nx * ny)
        .map(|k| if bad(k) { -1.0 } else { h.z[k] })
        .collect();
    let Ok(lines) = contour::ContourBuilder::new(nx, ny, true).lines(&values, &[0.0]) else {
        return Vec::new();
    };
    let t = |a: &PlotAxis, i: usize| {
        if a.log {
            a.values[i].ln()
        } else {
            a.values[i]
        }
    };
    // Pixel coordinates (cell (i, j) centred at (i + ½, j + ½)) → data, or
    // None when the point is not between two good cell centres.
    let to_data = |px: f64, py: f64| -> Option<(f64, f64)> {
        let (u, v) = (px - 0.5, py - 0.5);
        let on_row = (v - v.round()).abs() < 1e-9;
        let on_col = (u - u.round()).abs() < 1e-9;
        let (i0, j0, i1, j1) = if on_row {
            let j = v.round();
            (u.floor(), j, u.floor() + 1.0, j)
        } else if on_col {
            let i = u.round();
            (i, v.floor(), i, v.floor() + 1.0)
        } else {
            return None;
        };
        let inside = |i: f64, j: f64| i >= 0.0 && j >= 0.0 && i < nx as f64 && j < ny as f64;
        if !inside(i0, j0) || !inside(i1, j1) {
            return None;
        }
        let (i0, j0, i1, j1) = (i0 as usize, j0 as usize, i1 as usize, j1 as usize);
        if bad(j0 * nx + i0) || bad(j1 * nx + i1) {
            return None;
        }
        let lerp = |a: &PlotAxis, lo: usize, hi: usize, f: f64| {
            let x = if lo == hi {
                t(a, lo)
            } else {
                t(a, lo) + f * (t(a, hi) - t(a, lo))
            };
            if a.log {
                x.exp()
            } else {
                x
            }
        };
        Some((
            lerp(&h.x, i0, i1, u - i0 as f64),
            lerp(&h.y, j0, j1, v - j0 as f64),
        ))
    };
    // A square (lower-left cell (i, j)) with a bad corner carries no line.
    let square_ok = |a: (f64, f64), b: (f64, f64)| {
        let (u, v) = (0.5 * (a.0 + b.0) - 0.5, 0.5 * (a.1 + b.1) - 0.5);
        let (i, j) = (u.floor(), v.floor());
        if i < 0.0 || j < 0.0 || i + 1.0 >= nx as f64 || j + 1.0 >= ny as f64 {
            return false;
        }
        let (i, j) = (i as usize, j as usize);
        ![(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)]
            .iter()
            .any(|&(a, b)| bad(b * nx + a))
    };
    let mut out = Vec::new();
    for line in lines {
        for ls in line.geometry().0.iter() {
            let mut cur: Vec<(f64, f64)> = Vec::new();
            let mut prev: Option<(f64, f64)> = None;
            for c in ls.0.iter() {
                let here = (c.x, c.y);
                let p = to_data(c.x, c.y);
                let joined = match (prev, p) {
                    (Some(q), Some(_)) => square_ok(q, here),
                    _ => false,
                };
                if !joined && cur.len() >= 2 {
                    out.push(std::mem::take(&mut cur));
                }
                if !joined {
                    cur.clear();
                }
                match p {
                    Some(d) => {
                        cur.push(d);
                        prev = Some(here);
                    }
                    None => prev = None,
                }
            }
            if cur.len() >= 2 {
                out.push(cur);
            }
        }
    }
    out
}

/// The extent of an axis's cell centres (for tick labels' round-off).
fn span(a: &PlotAxis) -> f64 {
    let lo = a.values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = a.values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    hi - lo
}

fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

fn draw_cells<DB, X, Y>(
    area: &DrawingArea<DB, Shift>,
    xr: X,
    yr: Y,
    h: &Heatmap,
    map: &ColorMap,
) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (x_span, y_span) = (span(&h.x), span(&h.y));
    let mut chart = ChartBuilder::on(area)
        .caption(&h.title, (FONT, 20))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(75)
        .build_cartesian_2d(xr, yr)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&h.x.label)
        .y_desc(&h.y.label)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&|v| tick_text(*v, x_span))
        .y_label_formatter(&|v| tick_text(*v, y_span))
        .draw()
        .map_err(draw_err)?;
    let (nx, ny) = (h.x.values.len(), h.y.values.len());
    let xe = cell_edges(&h.x.values, h.x.log);
    let ye = cell_edges(&h.y.values, h.y.log);
    // One rectangle per run of equal colour along x.
    let colour = |k: usize| {
        if h.edge.get(k).copied().unwrap_or(false) {
            EDGE
        } else if h.masked[k] || !h.z[k].is_finite() {
            MASKED
        } else if !h.categories.is_empty() {
            h.categories
                .iter()
                .find(|c| c.code == h.z[k])
                .map_or(MASKED, |c| c.color)
        } else {
            map.color(h.z[k])
        }
    };
    let mut rects = Vec::new();
    for j in 0..ny {
        let mut i0 = 0;
        for i in 1..=nx {
            if i == nx || colour(j * nx + i) != colour(j * nx + i0) {
                let c = colour(j * nx + i0);
                rects.push(Rectangle::new(
                    [(xe[i0], ye[j]), (xe[i], ye[j + 1])],
                    c.filled(),
                ));
                i0 = i;
            }
        }
    }
    chart.draw_series(rects).map_err(draw_err)?;
    // Hatching: one diagonal per cell whose error bar is too large.
    let hatch = (0..ny)
        .flat_map(|j| (0..nx).map(move |i| (i, j)))
        .filter(|&(i, j)| h.hatched.get(j * nx + i).copied().unwrap_or(false))
        .map(|(i, j)| {
            PathElement::new(
                vec![(xe[i], ye[j]), (xe[i + 1], ye[j + 1])],
                BLACK.mix(0.6).stroke_width(1),
            )
        });
    chart.draw_series(hatch).map_err(draw_err)?;
    if h.zero_contour {
        chart
            .draw_series(
                zero_contour(h)
                    .into_iter()
                    .map(|s| PathElement::new(s, BLACK.stroke_width(2))),
            )
            .map_err(draw_err)?;
    }
    let (xs, ys) = (&h.x.values, &h.y.values);
    let dots = (0..ny)
        .flat_map(|j| (0..nx).map(move |i| (i, j)))
        .filter(|&(i, j)| h.samples.get(j * nx + i).copied().unwrap_or(false))
        .map(|(i, j)| Circle::new((xs[i], ys[j]), 2, BLACK.mix(0.7).filled()));
    chart.draw_series(dots).map_err(draw_err)?;
    draw_points(&mut chart, &h.points)?;
    Ok(())
}

/// Labelled points: a black-rimmed white star-like diamond and its text.
fn draw_points<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    points: &[MapPoint],
) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    for p in points {
        let diamond = vec![(0, -8), (8, 0), (0, 8), (-8, 0)];
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((p.x, p.y))
                    + Polygon::new(diamond.clone(), WHITE.filled())
                    + PathElement::new(
                        diamond
                            .iter()
                            .chain(diamond.first())
                            .copied()
                            .collect::<Vec<_>>(),
                        BLACK.stroke_width(2),
                    )
                    + Text::new(
                        p.label.clone(),
                        (11, -7),
                        (FONT, 15).into_font().color(&BLACK),
                    ),
            ))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// The one-row strip above the map: same x cells and colours.
fn draw_strip<DB, X>(
    area: &DrawingArea<DB, Shift>,
    xr: X,
    h: &Heatmap,
    s: &Strip,
    map: &ColorMap,
) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .margin_left(12)
        .margin_right(12)
        .margin_top(4)
        .x_label_area_size(0)
        .y_label_area_size(75)
        .build_cartesian_2d(xr, 0.0..1.0)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(0)
        .y_desc(&s.label)
        .axis_desc_style((FONT, 14))
        .draw()
        .map_err(draw_err)?;
    let xe = cell_edges(&h.x.values, h.x.log);
    let rects = (0..s.z.len()).map(|i| {
        let c = if s.edge.get(i).copied().unwrap_or(false) {
            EDGE
        } else if s.masked[i] || !s.z[i].is_finite() {
            MASKED
        } else {
            map.color(s.z[i])
        };
        Rectangle::new([(xe[i], 0.0), (xe[i + 1], 1.0)], c.filled())
    });
    chart.draw_series(rects).map_err(draw_err)?;
    // Zero crossings along the strip, as short vertical ticks.
    let mut ticks = Vec::new();
    for i in 0..s.z.len().saturating_sub(1) {
        let (a, b) = (s.z[i], s.z[i + 1]);
        if s.masked[i] || s.masked[i + 1] || !a.is_finite() || !b.is_finite() {
            continue;
        }
        if (a > 0.0) != (b > 0.0) {
            let f = a / (a - b);
            let (ta, tb) = if h.x.log {
                (h.x.values[i].ln(), h.x.values[i + 1].ln())
            } else {
                (h.x.values[i], h.x.values[i + 1])
            };
            let x = ta + f * (tb - ta);
            let x = if h.x.log { x.exp() } else { x };
            ticks.push(PathElement::new(
                vec![(x, 0.0), (x, 1.0)],
                BLACK.stroke_width(2),
            ));
        }
    }
    chart.draw_series(ticks).map_err(draw_err)?;
    let pts: Vec<MapPoint> = s
        .points
        .iter()
        .map(|p| MapPoint {
            y: 0.5,
            ..p.clone()
        })
        .collect();
    draw_points(&mut chart, &pts)?;
    Ok(())
}

/// Which ends of the colour scale the cells shown go beyond (colours
/// saturate there): (below the lowest colour, above the highest).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Extend {
    pub low: bool,
    pub high: bool,
}

impl Extend {
    /// Of `visible` (NaN: not shown) against `map`'s range.
    pub fn of(visible: &[f64], map: &ColorMap) -> Extend {
        let finite = || visible.iter().copied().filter(|v| v.is_finite());
        Extend {
            low: finite().any(|v| v < map.lo),
            high: finite().any(|v| v > map.hi),
        }
    }
}

/// The colour bar, with a triangle in the end colour past each end the
/// cells go beyond (matplotlib's `extend` arrows).
fn draw_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    h: &Heatmap,
    map: &ColorMap,
    extend: Extend,
) -> Result<(), PlotError> {
    let mut chart = ChartBuilder::on(area)
        .margin_top(44)
        .margin_bottom(62)
        .margin_right(8)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, map.lo..map.hi)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(&h.bar_label)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .y_labels(9)
        .y_label_formatter(&|v| tick_text(*v, map.hi - map.lo))
        .draw()
        .map_err(draw_err)?;
    let n = 200;
    let step = (map.hi - map.lo) / n as f64;
    chart
        .draw_series((0..n).map(|k| {
            let lo = map.lo + k as f64 * step;
            Rectangle::new(
                [(0.0, lo), (1.0, lo + step)],
                map.color(lo + 0.5 * step).filled(),
            )
        }))
        .map_err(draw_err)?;
    let (px, _) = chart.plotting_area().get_pixel_range();
    let w = px.end - px.start;
    let arrow = |at: f64, dir: i32| {
        let tri = vec![(0, -dir), (w, -dir), (w / 2, -dir * 16)];
        EmptyElement::at((0.0, at))
            + Polygon::new(tri.clone(), map.color(at).filled())
            + PathElement::new(
                tri.iter().chain(tri.first()).copied().collect::<Vec<_>>(),
                BLACK.mix(0.5).stroke_width(1),
            )
    };
    if extend.high {
        chart
            .draw_series(std::iter::once(arrow(map.hi, 1)))
            .map_err(draw_err)?;
    }
    if extend.low {
        chart
            .draw_series(std::iter::once(arrow(map.lo, -1)))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// The legend of a categorical field: a swatch, the name and the number
/// of cells shown per category.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    h: &Heatmap,
) -> Result<(), PlotError> {
    area.draw(&Text::new(
        h.bar_label.clone(),
        (4, 44),
        (FONT, 15).into_font(),
    ))
    .map_err(draw_err)?;
    for (i, c) in h.categories.iter().enumerate() {
        let y = 72 + 26 * i as i32;
        let n = h.z.iter().filter(|&&z| z == c.code).count();
        area.draw(&Rectangle::new([(4, y), (22, y + 18)], c.color.filled()))
            .map_err(draw_err)?;
        area.draw(&Rectangle::new(
            [(4, y), (22, y + 18)],
            BLACK.stroke_width(1),
        ))
        .map_err(draw_err)?;
        area.draw(&Text::new(
            format!("{} ({n})", c.name),
            (28, y + 2),
            (FONT, 13).into_font(),
        ))
        .map_err(draw_err)?;
    }
    Ok(())
}

/// The notes under the map: masked, edge and hatched cells counted, the
/// caller's note (the colour-scale line comes last, from [`scale_note`]).
fn cell_notes(h: &Heatmap) -> Vec<String> {
    let is_edge = |k: usize| h.edge.get(k).copied().unwrap_or(false);
    let n_edge = (0..h.z.len()).filter(|&k| is_edge(k)).count();
    let n_masked = (0..h.z.len())
        .filter(|&k| h.masked[k] && !is_edge(k))
        .count();
    let mut notes = Vec::new();
    if n_masked > 0 {
        notes.push(format!("grey: not ok ({n_masked} cells)"));
    }
    if n_edge > 0 {
        notes.push(format!("beige: {} ({n_edge} cells)", h.edge_label));
    }
    let n_hatched = h.hatched.iter().filter(|&&x| x).count();
    if n_hatched > 0 {
        notes.push(format!("hatched: {} ({n_hatched} cells)", h.hatch_label));
    }
    if !h.note.is_empty() {
        notes.push(h.note.clone());
    }
    notes
}

/// The colour map of the cells shown (map and strip, masked cells left
/// out), whether `h.limit` capped a diverging one, and which ends the
/// cells go beyond.
/// The values of the cells shown (map and strip; NaN where masked).
fn visible(h: &Heatmap) -> Vec<f64> {
    let strip_vals = h.strip.iter().flat_map(|s| {
        s.z.iter()
            .zip(&s.masked)
            .map(|(&v, &m)| if m { f64::NAN } else { v })
    });
    h.z.iter()
        .zip(&h.masked)
        .map(|(&v, &m)| if m { f64::NAN } else { v })
        .chain(strip_vals)
        .collect()
}

fn fit_colors(h: &Heatmap) -> (ColorMap, bool, Extend) {
    let visible = visible(h);
    let mut map = ColorMap::fit(&visible, h.diverging);
    let mut capped = false;
    if let (true, Some(l)) = (h.diverging, h.limit) {
        if l > 0.0 && l < map.hi {
            (map.lo, map.hi) = (-l, l);
            capped = true;
        }
    }
    let extend = Extend::of(&visible, &map);
    (map, capped, extend)
}

/// The note that says what the colours span.
fn scale_note(h: &Heatmap, map: &ColorMap, capped: bool) -> String {
    if !h.categories.is_empty() {
        "Colours: one per category (legend at the right; cells shown in brackets).".to_string()
    } else if h.diverging {
        format!(
            "Colour scale ±{} ({}); colours saturate beyond it.",
            with_unit(map.hi, &h.unit),
            if capped {
                "the cap"
            } else {
                "95th percentile of |value|"
            }
        )
    } else {
        format!(
            "Colour scale {} to {} (full range of the cells shown).",
            with_unit(map.lo, ""),
            with_unit(map.hi, &h.unit)
        )
    }
}

/// The data range of an axis: from its first cell's edge to its last's.
fn axis_range(a: &PlotAxis) -> std::ops::Range<f64> {
    let e = cell_edges(&a.values, a.log);
    let lo = e.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = e.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    lo..hi
}

/// The strip, titled `title`, over x as the map draws it.
fn draw_titled_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    h: &Heatmap,
    s: &Strip,
    map: &ColorMap,
) -> Result<(), PlotError> {
    let xr = axis_range(&h.x);
    let area = area.margin(8, 0, 0, 0);
    let titled = if title.is_empty() {
        area
    } else {
        area.titled(title, (FONT, 20)).map_err(draw_err)?
    };
    if h.x.log {
        let xt = log_ticks(xr.start, xr.end);
        draw_strip(&titled, xr.log_scale().with_key_points(xt), h, s, map)
    } else {
        draw_strip(&titled, xr, h, s, map)
    }
}

/// The cells on linear or log axes as `h` asks.
fn draw_cells_on_axes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    h: &Heatmap,
    map: &ColorMap,
) -> Result<(), PlotError> {
    let (xr, yr) = (axis_range(&h.x), axis_range(&h.y));
    match (h.x.log, h.y.log) {
        (false, false) => draw_cells(area, xr, yr, h, map),
        (true, false) => {
            let xt = log_ticks(xr.start, xr.end);
            draw_cells(area, xr.log_scale().with_key_points(xt), yr, h, map)
        }
        (false, true) => {
            let yt = log_ticks(yr.start, yr.end);
            draw_cells(area, xr, yr.log_scale().with_key_points(yt), h, map)
        }
        (true, true) => {
            let (xt, yt) = (log_ticks(xr.start, xr.end), log_ticks(yr.start, yr.end));
            draw_cells(
                area,
                xr.log_scale().with_key_points(xt),
                yr.log_scale().with_key_points(yt),
                h,
                map,
            )
        }
    }
}

/// Height in pixels of the title band drawn when a heatmap has a subtitle.
const HEAD_H: u32 = 52;

/// The title and subtitle, centred in `head`.
fn draw_head<DB: DrawingBackend>(
    head: &DrawingArea<DB, Shift>,
    h: &Heatmap,
) -> Result<(), PlotError> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let centre = Pos::new(HPos::Center, VPos::Top);
    let x = head.dim_in_pixel().0 as i32 / 2;
    head.draw(&Text::new(
        h.title.clone(),
        (x, 6),
        (FONT, 20).into_font().color(&BLACK).pos(centre),
    ))
    .map_err(draw_err)?;
    head.draw(&Text::new(
        h.subtitle.clone(),
        (x, 32),
        (FONT, 14)
            .into_font()
            .color(&RGBColor(60, 60, 60))
            .pos(centre),
    ))
    .map_err(draw_err)
}

/// Draw `h` on `root` in the colours `(map, capped, extend)` of
/// [`fit_colors`]; the caller presents the canvas.
fn draw_all<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    h: &Heatmap,
    (map, capped, extend): (ColorMap, bool, Extend),
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(draw_err)?;
    let mut notes = cell_notes(h);
    notes.push(scale_note(h, &map, capped));
    let (w, hgt) = root.dim_in_pixel();
    let notes_h = 20 * notes.len() as u32 + 8;
    let (body, notes_area) = root.split_vertically(hgt - notes_h);
    // With a subtitle, both title lines get a band of their own; else the
    // strip (or the map) carries the title.
    let body = if h.subtitle.is_empty() {
        body
    } else {
        let (head, rest) = body.split_vertically(HEAD_H);
        draw_head(&head, h)?;
        rest
    };
    let strip_title = if h.subtitle.is_empty() {
        h.title.clone()
    } else {
        String::new()
    };
    let untitled;
    let h = if h.strip.is_some() || !h.subtitle.is_empty() {
        untitled = Heatmap {
            title: String::new(),
            ..h.clone()
        };
        &untitled
    } else {
        h
    };
    let (main, bar) = body.split_horizontally(w.saturating_sub(130));
    let main = match &h.strip {
        Some(s) => {
            let (strip_area, rest) = main.split_vertically(100);
            draw_titled_strip(&strip_area, &strip_title, h, s, &map)?;
            rest
        }
        None => main,
    };
    draw_cells_on_axes(&main, h, &map)?;
    if h.categories.is_empty() {
        draw_bar(&bar, h, &map, extend)?;
    } else {
        draw_legend(&bar, h)?;
    }
    for (i, n) in notes.iter().enumerate() {
        notes_area
            .draw(&Text::new(
                n.clone(),
                (14, 20 * i as i32),
                (FONT, 14).into_font().color(&RGBColor(70, 70, 70)),
            ))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// Draw `h` to `base.png` and `base.svg` (900 × 680 px; the SVG at most
/// [`SVG_MAX_CELLS_PER_AXIS`] cells per axis); returns both paths.
pub fn render(h: &Heatmap, base: &Path) -> Result<Vec<PathBuf>, PlotError> {
    render_row(std::slice::from_ref(h), base)
}

/// Draw `maps` side by side (each 900 px wide) on one colour scale, fitted
/// to the cells of all of them, to `base.png` and `base.svg`: panels to
/// compare (the same field under two models).
pub fn render_row(maps: &[Heatmap], base: &Path) -> Result<Vec<PathBuf>, PlotError> {
    ensure_fonts();
    assert!(!maps.is_empty(), "a row of no maps");
    for h in maps {
        assert!(h.x.values.len() >= 2 && h.y.values.len() >= 2);
        assert_eq!(h.z.len(), h.x.values.len() * h.y.values.len());
    }
    let strip = maps.iter().any(|h| h.strip.is_some());
    let size = (900 * maps.len() as u32, 700 + if strip { 100 } else { 0 });
    let z: Vec<f64> = maps.iter().flat_map(visible).collect();
    let joint = Heatmap {
        masked: vec![false; z.len()],
        z,
        strip: None,
        ..maps[0].clone()
    };
    let (map, capped, _) = fit_colors(&joint);
    let colors = |h: &Heatmap| (map, capped, Extend::of(&visible(h), &map));
    let mut rgb = super::rgb_buffer(size);
    draw_row(
        BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area(),
        maps,
        &colors,
    )?;
    let small: Vec<Heatmap> = maps
        .iter()
        .map(|h| h.decimated(SVG_MAX_CELLS_PER_AXIS))
        .collect();
    let mut svg = String::new();
    draw_row(
        SVGBackend::with_string(&mut svg, size).into_drawing_area(),
        &small,
        &colors,
    )?;
    super::save_figure(base, size, &rgb, &svg)
}

/// Each of `maps` in its column of `root`, then the canvas presented.
fn draw_row<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    maps: &[Heatmap],
    colors: &dyn Fn(&Heatmap) -> (ColorMap, bool, Extend),
) -> Result<(), PlotError> {
    for (area, h) in root.split_evenly((1, maps.len())).iter().zip(maps) {
        draw_all(area, h, colors(h))?;
    }
    root.present().map_err(draw_err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_are_midpoints() {
        assert_eq!(
            cell_edges(&[1.0, 2.0, 4.0], false),
            vec![0.5, 1.5, 3.0, 5.0]
        );
        let e = cell_edges(&[1.0, 10.0, 100.0], true);
        assert!((e[1] - 10f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn decimation_keeps_the_ends() {
        let n = 1000;
        let h = Heatmap {
            title: String::new(),
            x: PlotAxis {
                label: String::new(),
                values: (0..n).map(|i| i as f64).collect(),
                log: false,
            },
            y: PlotAxis {
                label: String::new(),
                values: vec![0.0, 1.0],
                log: false,
            },
            z: (0..2 * n).map(|k| k as f64).collect(),
            masked: vec![false; 2 * n],
            bar_label: String::new(),
            diverging: false,
            zero_contour: false,
            limit: None,
            ..Heatmap::default()
        };
        let d = h.decimated(160);
        assert_eq!(d.x.values.len(), 160);
        assert_eq!((d.x.values[0], d.x.values[159]), (0.0, 999.0));
        assert_eq!(d.z[160], 1000.0);
        assert_eq!(d.y.values.len(), 2);
    }

    #[test]
    fn log_ticks_are_round() {
        assert_eq!(log_ticks(0.28, 10.5), vec![0.5, 1.0, 2.0, 5.0, 10.0]);
        assert_eq!(log_ticks(0.25, 0.8), vec![0.3, 0.5, 0.7]);
    }

    fn plane(nx: usize, ny: usize, log_x: bool) -> Heatmap {
        // z = x − 1.5 on x ∈ {0..nx}: the zero crosses at x = 1.5 in every row.
        Heatmap {
            x: PlotAxis {
                label: String::new(),
                values: (0..nx)
                    .map(|i| {
                        if log_x {
                            10f64.powi(i as i32)
                        } else {
                            i as f64
                        }
                    })
                    .collect(),
                log: log_x,
            },
            y: PlotAxis {
                label: String::new(),
                values: (0..ny).map(|j| j as f64).collect(),
                log: false,
            },
            z: (0..ny)
                .flat_map(|_| (0..nx).map(|i| i as f64 - 1.5))
                .collect(),
            masked: vec![false; nx * ny],
            diverging: true,
            zero_contour: true,
            ..Heatmap::default()
        }
    }

    #[test]
    fn contour_of_a_plane_is_one_line_across_the_rows() {
        let h = plane(4, 3, false);
        let lines = zero_contour(&h);
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert!(
            lines[0].iter().all(|p| (p.0 - 1.5).abs() < 1e-12),
            "{lines:?}"
        );
        let ys: Vec<f64> = lines[0].iter().map(|p| p.1).collect();
        let (lo, hi) = ys
            .iter()
            .fold((f64::MAX, f64::MIN), |a, &y| (a.0.min(y), a.1.max(y)));
        assert_eq!((lo, hi), (0.0, 2.0));
    }

    #[test]
    fn contour_on_a_log_axis_is_interpolated_in_log_space() {
        // Cells at 1, 10, 100, 1000; the zero between 10 and 100 halfway
        // in log: √1000 ≈ 31.6.
        let h = plane(4, 3, true);
        let lines = zero_contour(&h);
        assert!(
            lines
                .iter()
                .flatten()
                .all(|p| (p.0 - 1000f64.sqrt()).abs() < 1e-9),
            "{lines:?}"
        );
    }

    #[test]
    fn masked_cells_cut_the_contour() {
        // Mask the cell right of the crossing in the middle row: the
        // squares around it carry no line, so what is left lies in no
        // square that touches it.
        let mut h = plane(4, 5, false);
        h.masked[2 * 4 + 2] = true;
        let lines = zero_contour(&h);
        let pts: Vec<(f64, f64)> = lines.iter().flatten().copied().collect();
        assert!(!pts.is_empty());
        assert!(pts.iter().all(|p| (p.0 - 1.5).abs() < 1e-12));
        assert!(pts.iter().all(|p| p.1 <= 1.0 || p.1 >= 3.0), "{lines:?}");
        // NaN behaves as masked.
        let mut h = plane(4, 5, false);
        h.z[2 * 4 + 1] = f64::NAN;
        assert!(zero_contour(&h)
            .iter()
            .flatten()
            .all(|p| p.1 <= 1.0 || p.1 >= 3.0));
    }
}
