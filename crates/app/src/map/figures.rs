//! Figures of a map, as PNG and SVG: a top view (heat map on log axes, colour bar, minimum
//! marked) and an isometric 3-D surface. The font is embedded (DejaVu Sans, see
//! `assets/DejaVuSans-LICENSE.txt`), so no system fonts are needed.
//!
//! **Sizes.** A figure is laid out in units of 1/100 in: a top view is 900 × 700, that is
//! 9 × 7 in. The SVG counts one unit as one pixel. A PNG at `dpi` dots per inch draws every
//! length (its size, fonts, strokes, margins, markers) `dpi / 100` pixels per unit, so a PNG
//! at 300 dpi is the same figure as at 100 dpi with three times the pixels, and it records
//! its resolution (the PNG `pHYs` chunk) so that a word processor or LaTeX places it at 9 in.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use ridemap_engine::optimize::Grid;

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded file is a valid TrueType font; failure here is a build defect.
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("embedded font is not a valid TrueType file"));
    });
}

/// What one figure shows.
#[derive(Debug, Clone)]
pub struct Figure<'a> {
    /// Title line.
    pub title: String,
    /// Colour-bar / z-axis label, with units.
    pub label: String,
    /// The grid.
    pub grid: &'a Grid,
    /// Values in grid order (k_s slow).
    pub values: &'a [f64],
    /// Mark the minimum.
    pub mark_min: bool,
    /// Always colour on a linear scale (for signed quantities such as differences);
    /// otherwise positive values spanning decades get a log scale.
    pub linear: bool,
    /// Colour range `(lo, hi)`; by default, the values' own.
    pub range: Option<(f64, f64)>,
    /// The cells that meet the design's constraints, in grid order: the others are
    /// dimmed, the feasible region outlined, and its minimum marked (○).
    pub feasible: Option<&'a [bool]>,
    /// The axes' names and labels with units, `[(x), (y)]` ([`KS_CS`] for a map).
    pub axes: [(&'a str, &'a str); 2],
}

/// A map's axes.
pub const KS_CS: [(&str, &str); 2] = [("k_s", "k_s (N/m)"), ("c_s", "c_s (N·s/m)")];

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("could not draw {path}: {message}")]
pub struct FigureError {
    path: String,
    message: String,
}

fn err(path: &Path, e: impl std::fmt::Display) -> FigureError {
    FigureError { path: path.display().to_string(), message: e.to_string() }
}

pub use crate::map::config::{DEFAULT_DPI, DPI_RANGE};

/// Pixels per layout unit (1/100 in): `dpi / 100` for a PNG, 1 for an SVG.
#[derive(Debug, Clone, Copy)]
struct Scale(f64);

impl Scale {
    const SVG: Scale = Scale(1.0);

    fn of_dpi(dpi: u32) -> Self {
        Scale(f64::from(dpi) / f64::from(DEFAULT_DPI))
    }

    /// A length of `n` units, in whole pixels (at least 1 for a non-zero length).
    fn px(self, n: u32) -> u32 {
        match n {
            0 => 0,
            _ => ((f64::from(n) * self.0).round() as u32).max(1),
        }
    }

    /// A coordinate of `n` units, in pixels.
    fn at(self, n: i32) -> i32 {
        (f64::from(n) * self.0).round() as i32
    }

    /// A font of `n` units, in pixels.
    fn font(self, n: u32) -> f64 {
        f64::from(n) * self.0
    }

    fn size(self, (w, h): (u32, u32)) -> (u32, u32) {
        (self.px(w), self.px(h))
    }
}

/// Draws `size` units with `draw` into `<path>` as a PNG at `dpi`, its resolution recorded.
fn png_file(
    path: &Path,
    size: (u32, u32),
    dpi: u32,
    draw: impl for<'b> FnOnce(
        DrawingArea<BitMapBackend<'b>, Shift>,
        Scale,
    ) -> DrawResult<BitMapBackend<'b>>,
) -> Result<(), FigureError> {
    let scale = Scale::of_dpi(dpi);
    let (w, h) = scale.size(size);
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    draw(BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area(), scale)
        .map_err(|e| err(path, e))?;
    let file = std::fs::File::create(path).map_err(|e| err(path, e))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    // Figures are flat colour: per-row adaptive filters and strong compression make them
    // small (as the `image` crate wrote them before).
    encoder.set_compression(png::Compression::Default);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    // Dots per metre, as the chunk counts them.
    let ppm = (f64::from(dpi) / 0.0254).round() as u32;
    encoder.set_pixel_dims(Some(png::PixelDimensions {
        xppu: ppm,
        yppu: ppm,
        unit: png::Unit::Meter,
    }));
    let mut writer = encoder.write_header().map_err(|e| err(path, e))?;
    writer.write_image_data(&rgb).map_err(|e| err(path, e))?;
    writer.finish().map_err(|e| err(path, e))
}

/// Draws `size` units with `draw` into `<path>` as an SVG.
fn svg_file(
    path: &Path,
    size: (u32, u32),
    draw: impl for<'b> FnOnce(DrawingArea<SVGBackend<'b>, Shift>, Scale) -> DrawResult<SVGBackend<'b>>,
) -> Result<(), FigureError> {
    draw(SVGBackend::new(path, size).into_drawing_area(), Scale::SVG).map_err(|e| err(path, e))
}

/// Writes `<stem>.png` (at `dpi`) and `<stem>.svg` of the top view.
///
/// # Errors
/// [`FigureError`] naming the file.
pub fn heatmap(fig: &Figure, dir: &Path, stem: &str, dpi: u32) -> Result<(), FigureError> {
    register_font();
    let (png, svg) = paths(dir, stem);
    png_file(&png, SIZE, dpi, |a, s| draw_heatmap(a, fig, s))?;
    svg_file(&svg, SIZE, |a, s| draw_heatmap(a, fig, s))
}

/// Writes `<stem>.png` (at `dpi`) and `<stem>.svg` of the isometric surface.
///
/// # Errors
/// [`FigureError`] naming the file.
pub fn surface(fig: &Figure, dir: &Path, stem: &str, dpi: u32) -> Result<(), FigureError> {
    register_font();
    let (png, svg) = paths(dir, stem);
    png_file(&png, SIZE, dpi, |a, s| draw_surface(a, fig, s))?;
    svg_file(&svg, SIZE, |a, s| draw_surface(a, fig, s))
}

fn paths(dir: &Path, stem: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    (dir.join(format!("{stem}.png")), dir.join(format!("{stem}.svg")))
}

const SIZE: (u32, u32) = (900, 700);

/// Writes `<stem>.png` (at `dpi`) and `<stem>.svg` with the top views of `left` and
/// `right` side by side on one colour scale (the union of their ranges): the analytic map
/// beside the numerical one.
///
/// # Errors
/// [`FigureError`] naming the file.
pub fn side_by_side(
    left: &Figure,
    right: &Figure,
    dir: &Path,
    stem: &str,
    dpi: u32,
) -> Result<(), FigureError> {
    register_font();
    let (a, b) = (range(left.values), range(right.values));
    let shared = Some((a.0.min(b.0), a.1.max(b.1)));
    let (l, r) =
        (Figure { range: shared, ..left.clone() }, Figure { range: shared, ..right.clone() });
    let size = (2 * SIZE.0, SIZE.1);
    let (png, svg) = paths(dir, stem);
    png_file(&png, size, dpi, |root, s| {
        let (x, y) = root.split_horizontally(s.px(SIZE.0));
        draw_heatmap(x, &l, s)?;
        draw_heatmap(y, &r, s)?;
        root.present()
    })?;
    svg_file(&svg, size, |root, s| {
        let (x, y) = root.split_horizontally(s.px(SIZE.0));
        draw_heatmap(x, &l, s)?;
        draw_heatmap(y, &r, s)?;
        root.present()
    })
}

/// One panel of a line figure: its y label (with units), whether y is on a log axis, and
/// its lines `(name, points)`.
#[derive(Debug, Clone)]
pub struct Panel {
    /// The y-axis label, with units.
    pub label: String,
    /// A log y axis.
    pub log: bool,
    /// `(name, [(x, y)])` per line.
    pub lines: Vec<(String, Vec<(f64, f64)>)>,
}

/// Writes `<stem>.png` (at `dpi`) and `<stem>.svg`: `panels` stacked over one x axis
/// labelled `x`, one colour per line name, points marked.
///
/// # Errors
/// [`FigureError`] naming the file.
pub fn lines(
    title: &str,
    x: &str,
    panels: &[Panel],
    dir: &Path,
    stem: &str,
    dpi: u32,
) -> Result<(), FigureError> {
    register_font();
    let size = (SIZE.0, 260 * panels.len() as u32 + 60);
    let (png, svg) = paths(dir, stem);
    png_file(&png, size, dpi, |a, s| draw_lines(a, title, x, panels, s))?;
    svg_file(&svg, size, |a, s| draw_lines(a, title, x, panels, s))
}

/// Tick marks' length, units (plotters' 5 pixels).
const TICK: i32 = 5;

/// The axes' and grid lines' strokes at `s`, which plotters draws 1 pixel wide.
fn mesh_lines(s: Scale) -> (ShapeStyle, ShapeStyle, ShapeStyle) {
    let w = s.px(1);
    (BLACK.stroke_width(w), BLACK.mix(0.2).stroke_width(w), BLACK.mix(0.1).stroke_width(w))
}

fn draw_lines<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    panels: &[Panel],
    s: Scale,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (head, body) = root.split_vertically(s.px(50));
    head.draw(&Text::new(title.to_string(), (s.at(20), s.at(15)), (FAMILY, s.font(18))))?;
    let (axis, bold, light) = mesh_lines(s);
    let areas = body.split_evenly((panels.len(), 1));
    let palette = [BLUE, RED, GREEN, MAGENTA, BLACK, CYAN];
    for (area, panel) in areas.iter().zip(panels) {
        let xs = panel.lines.iter().flat_map(|(_, p)| p.iter().map(|q| q.0));
        let ys: Vec<f64> = panel
            .lines
            .iter()
            .flat_map(|(_, p)| p.iter().map(|q| q.1))
            .filter(|v| v.is_finite())
            .collect();
        let (x0, x1) = range(&xs.collect::<Vec<_>>());
        let (y0, y1) = range(&ys);
        let pad = 0.05 * (x1 - x0);
        let (x0, x1) = (x0 - pad, x1 + pad);
        let log = panel.log && y0 > 0.0;
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(x_label)
                    .y_desc(panel.label.as_str())
                    .label_style((FAMILY, s.font(13)))
                    .axis_style(axis)
                    .set_all_tick_mark_size(s.at(TICK))
                    .bold_line_style(bold)
                    .light_line_style(light)
                    // A log axis's minor lines at 2, 3, … 9 of each decade (plotters'
                    // default draws 99 a decade, a grey band).
                    .y_max_light_lines(if log { 1 } else { 10 })
                    // As the heat maps' axes: `10²`, `2·10³` on a log axis (1, 2 and 5 of
                    // each decade labelled: plotters puts a key point at every one of
                    // 1 … 9, and their labels crowd the decade's top), a true minus and
                    // `·10⁻³` on a linear one.
                    .y_label_formatter(&|v| match log {
                        true if crate::format::one_two_five(*v) => crate::format::power_of_ten(*v),
                        true => String::new(),
                        false => crate::format::tick(*v, 3),
                    })
                    .draw()?;
                let (stroke, dot, key) = (s.px(2), s.px(4), s.at(20));
                for (k, (name, points)) in panel.lines.iter().enumerate() {
                    let c = palette[k % palette.len()];
                    let pts: Vec<(f64, f64)> =
                        points.iter().copied().filter(|p| p.1.is_finite()).collect();
                    chart
                        .draw_series(LineSeries::new(pts.clone(), c.stroke_width(stroke)))?
                        .label(name.as_str())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + key, y)], c.stroke_width(stroke))
                        });
                    chart.draw_series(pts.into_iter().map(|p| Circle::new(p, dot, c.filled())))?;
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(axis)
                    .margin(s.px(10))
                    .legend_area_size(s.px(30))
                    .label_font((FAMILY, s.font(13)))
                    .draw()?;
            }};
        }
        let builder = |a| {
            let mut b = ChartBuilder::on(a);
            b.margin(s.px(10)).x_label_area_size(s.px(40)).y_label_area_size(s.px(80));
            b
        };
        if log {
            let (y0, y1) = (y0 / 1.2, y1 * 1.2);
            draw!(builder(area).build_cartesian_2d(x0..x1, (y0..y1).log_scale())?);
        } else {
            let pad = 0.08 * (y1 - y0);
            draw!(builder(area).build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?);
        }
    }
    root.present()?;
    Ok(())
}

/// Whether to colour (and stack) on a log scale: positive values spanning over a decade
/// and a half, where a linear scale would paint all but the extreme cells one colour.
fn log_scale(values: &[f64]) -> bool {
    let (lo, hi) = range(values);
    lo > 0.0 && hi / lo > 30.0
}

fn range(values: &[f64]) -> (f64, f64) {
    let lo = values.iter().copied().filter(|v| v.is_finite()).fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max);
    if lo < hi { (lo, hi) } else { (lo - 0.5, lo + 0.5) }
}

fn colour(t: f64) -> RGBColor {
    ViridisRGB::get_color(t.clamp(0.0, 1.0))
}

/// A diverging palette for signed values (ColorBrewer's RdBu, blue for negative, near-white
/// at the middle, red for positive), `t` in [0, 1] with zero at ½.
fn diverging(t: f64) -> RGBColor {
    const ANCHORS: [(u8, u8, u8); 5] =
        [(5, 113, 176), (146, 197, 222), (247, 247, 247), (244, 165, 130), (202, 0, 32)];
    let x = t.clamp(0.0, 1.0) * (ANCHORS.len() - 1) as f64;
    let i = (x.floor() as usize).min(ANCHORS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// How a figure colours its values: `(lo, hi, palette)`. Signed values drawn linearly
/// (differences) get the diverging palette on a range symmetric about zero, so that zero
/// is the neutral colour; everything else viridis on its range.
fn palette(fig: &Figure, lo: f64, hi: f64) -> (f64, f64, fn(f64) -> RGBColor) {
    if fig.linear && lo < 0.0 && hi > 0.0 {
        let m = lo.abs().max(hi);
        (-m, m, diverging)
    } else {
        (lo, hi, colour)
    }
}

/// The smallest finite value over the cells `admit` lets in: `(index, value)`.
fn minimum(fig: &Figure, admit: impl Fn(usize) -> bool) -> Option<(usize, f64)> {
    fig.values
        .iter()
        .enumerate()
        .filter(|&(i, v)| v.is_finite() && admit(i))
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, v)| (i, *v))
}

/// The feasible region's minimum, where the figure has one.
fn feasible_minimum(fig: &Figure) -> Option<(usize, f64)> {
    let f = fig.feasible?;
    minimum(fig, |i| f[i])
}

/// The title, and where the minimum lies when it is marked (× over every cell, ○ over the
/// feasible ones).
fn caption(fig: &Figure) -> String {
    let nc = fig.grid.cs.len();
    let at = |(idx, v): (usize, f64)| {
        format!(
            "{} at {} = {}, {} = {}",
            crate::format::sig(v, 4),
            fig.axes[0].0,
            crate::format::sig(fig.grid.ks.at(idx / nc), 3),
            fig.axes[1].0,
            crate::format::sig(fig.grid.cs.at(idx % nc), 3)
        )
    };
    if !fig.mark_min {
        return fig.title.clone();
    }
    let mut text = fig.title.clone();
    if let Some(m) = minimum(fig, |_| true) {
        text += &format!(" — × min {}", at(m));
    }
    match (fig.feasible, feasible_minimum(fig)) {
        (Some(_), Some(m)) => text += &format!("; ○ feasible min {}", at(m)),
        (Some(_), None) => text += "; no feasible cell",
        _ => {}
    }
    text
}

/// Cell edges on a log axis: geometric midpoints, extended half a step at the ends.
fn edges(centres: &[f64]) -> Vec<f64> {
    let n = centres.len();
    let mut e = Vec::with_capacity(n + 1);
    e.push(centres[0] * (centres[0] / centres[1]).sqrt());
    for i in 0..n - 1 {
        e.push((centres[i] * centres[i + 1]).sqrt());
    }
    e.push(centres[n - 1] * (centres[n - 1] / centres[n - 2]).sqrt());
    e
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw_heatmap<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    fig: &Figure,
    s: Scale,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (main, bar) = root.split_horizontally(s.px(740));
    let (ks, cs) = (fig.grid.ks.values(), fig.grid.cs.values());
    let (ke, ce) = (edges(&ks), edges(&cs));
    let (lo, hi) = fig.range.unwrap_or_else(|| range(fig.values));
    let (lo, hi, colour) = palette(fig, lo, hi);
    let log = !fig.linear && log_scale(&[lo, hi]);
    let t = |v: f64| if log { (v / lo).ln() / (hi / lo).ln() } else { (v - lo) / (hi - lo) };
    // A long caption (both minima) in a smaller font, so that it fits the plot's width.
    let text = caption(fig);
    let size = match text.chars().count() {
        0..=75 => 18,
        76..=95 => 15,
        _ => 12,
    };
    let m = s.at(10);
    let plot = titled(&main.margin(m, m, m, m), &text, (FAMILY, s.font(size)).into(), s)?;
    let mut chart = ChartBuilder::on(&plot)
        .x_label_area_size(s.px(50))
        .y_label_area_size(s.px(70))
        .build_cartesian_2d((ke[0]..ke[ks.len()]).log_scale(), (ce[0]..ce[cs.len()]).log_scale())?;
    let (axis, _, _) = mesh_lines(s);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(fig.axes[0].1)
        .y_desc(fig.axes[1].1)
        .label_style((FAMILY, s.font(14)))
        .axis_style(axis)
        .set_all_tick_mark_size(s.at(TICK))
        .x_label_formatter(&|v| crate::format::power_of_ten(*v))
        .y_label_formatter(&|v| crate::format::power_of_ten(*v))
        .draw()?;
    let nc = cs.len();
    chart.draw_series((0..ks.len()).flat_map(|i| (0..nc).map(move |j| (i, j))).map(|(i, j)| {
        let v = fig.values[i * nc + j];
        let fill = if v.is_finite() { colour(t(v)).filled() } else { WHITE.filled() };
        Rectangle::new([(ke[i], ce[j]), (ke[i + 1], ce[j + 1])], fill)
    }))?;
    if let Some(feasible) = fig.feasible {
        // Infeasible cells veiled, and the boundary between the regions drawn along the
        // cell edges.
        chart.draw_series((0..ks.len() * nc).filter(|&k| !feasible[k]).map(|k| {
            let (i, j) = (k / nc, k % nc);
            Rectangle::new([(ke[i], ce[j]), (ke[i + 1], ce[j + 1])], WHITE.mix(0.55).filled())
        }))?;
        let mut edges_drawn = Vec::new();
        for i in 0..ks.len() {
            for j in 0..nc {
                let here = feasible[i * nc + j];
                if i + 1 < ks.len() && here != feasible[(i + 1) * nc + j] {
                    edges_drawn.push(vec![(ke[i + 1], ce[j]), (ke[i + 1], ce[j + 1])]);
                }
                if j + 1 < nc && here != feasible[i * nc + j + 1] {
                    edges_drawn.push(vec![(ke[i], ce[j + 1]), (ke[i + 1], ce[j + 1])]);
                }
            }
        }
        chart.draw_series(
            edges_drawn.into_iter().map(|e| PathElement::new(e, BLACK.stroke_width(s.px(3)))),
        )?;
    }
    if fig.mark_min {
        if let Some((idx, _)) = minimum(fig, |_| true) {
            let (x, y) = (ks[idx / nc], cs[idx % nc]);
            let cross = Cross::new((x, y), s.at(8), RED.stroke_width(s.px(3)));
            chart.draw_series(std::iter::once(cross))?;
        }
        if let Some((idx, _)) = feasible_minimum(fig) {
            let (x, y) = (ks[idx / nc], cs[idx % nc]);
            let ring = Circle::new((x, y), s.px(9), MAGENTA.stroke_width(s.px(3)));
            chart.draw_series(std::iter::once(ring))?;
        }
    }
    let (bar, bar_label) = bar.split_horizontally(s.px(80));
    bar_label.draw(&Text::new(
        fig.label.clone(),
        (s.at(20), s.at(200)),
        (FAMILY, s.font(14)).into_font().transform(FontTransform::Rotate90),
    ))?;
    let steps = 100;
    let at = |a: f64| if log { lo * (hi / lo).powf(a) } else { lo + a * (hi - lo) };
    let gradient = (0..steps).map(|k| {
        let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
        Rectangle::new([(0.0, at(a)), (1.0, at(b))], colour(a).filled())
    });
    if log {
        colour_bar(&bar, (lo..hi).log_scale(), gradient, s)?;
    } else {
        colour_bar(&bar, lo..hi, gradient, s)?;
    }
    root.present()?;
    Ok(())
}

/// `area` below `text`, which is centred at its top: plotters' chart caption, with its
/// padding (5 units above and below) scaled.
fn titled<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    font: TextStyle,
    s: Scale,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    let (_, h) = area.estimate_text_size(text, &font)?;
    let pad = (h as i32 / 2).min(s.at(5));
    let (w, _) = area.dim_in_pixel();
    let font = font.pos(Pos::new(HPos::Center, VPos::Top));
    area.draw(&Text::new(text, (w as i32 / 2, pad), font))?;
    Ok(area.split_vertically(2 * pad + h as i32).1)
}

/// The colour bar: `gradient` on a value axis `y`, linear or log.
fn colour_bar<DB, Y>(
    area: &DrawingArea<DB, Shift>,
    y: Y,
    gradient: impl Iterator<Item = Rectangle<(f64, f64)>>,
    s: Scale,
) -> DrawResult<DB>
where
    DB: DrawingBackend,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut cb = ChartBuilder::on(area)
        .margin_top(s.px(40))
        .margin_bottom(s.px(60))
        .y_label_area_size(0)
        .right_y_label_area_size(s.px(60))
        .build_cartesian_2d(0.0..1.0, y)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .label_style((FAMILY, s.font(12)))
        .axis_style(mesh_lines(s).0)
        .set_all_tick_mark_size(s.at(TICK))
        .y_labels(6)
        // A space ahead of each label keeps its minus sign clear of the tick mark.
        .y_label_formatter(&|v| format!(" {}", crate::format::tick(*v, 3)))
        .draw()?;
    cb.draw_series(gradient)?;
    Ok(())
}

fn draw_surface<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    fig: &Figure,
    s: Scale,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (ks, cs) = (fig.grid.ks.values(), fig.grid.cs.values());
    let (lk, lc): (Vec<f64>, Vec<f64>) =
        (ks.iter().map(|v| v.log10()).collect(), cs.iter().map(|v| v.log10()).collect());
    let log = !fig.linear && log_scale(fig.values);
    let height: Vec<f64> = fig.values.iter().map(|&v| if log { v.log10() } else { v }).collect();
    let (lo, hi) = range(&height);
    let (clo, chi, colour) = palette(fig, lo, hi);
    let nc = cs.len();
    let (title, plot) = root.split_vertically(s.px(40));
    title.draw(&Text::new(fig.title.clone(), (s.at(20), s.at(10)), (FAMILY, s.font(20))))?;
    let mut chart = ChartBuilder::on(&plot).margin(s.px(30)).build_cartesian_3d(
        lk[0]..lk[lk.len() - 1],
        lo..hi,
        lc[0]..lc[nc - 1],
    )?;
    // Seen from the soft, lightly damped corner, so the k_s axis runs along the right and
    // the c_s axis along the left edge.
    chart.with_projection(|mut p| {
        p.pitch = 0.35;
        p.yaw = -0.6;
        p.scale = 0.8;
        p.into_matrix()
    });
    // Ticks at whole decades where the axes span a few, and none for k_s at its start:
    // that corner is c_s's end, which labels it.
    let decades = |l: &[f64]| (l[l.len() - 1] - l[0]).round().clamp(1.0, 6.0) as usize + 1;
    let k_start = lk[0];
    // Plotters' 3-D defaults, with the grid's stroke scaled (its axis lines stay 1 pixel:
    // the 3-D axes have no setter for them).
    chart
        .configure_axes()
        .label_style((FAMILY, s.font(12)))
        .bold_grid_style(BLACK.mix(0.2).stroke_width(s.px(1)))
        .light_grid_style(TRANSPARENT)
        .tick_size(s.at(TICK))
        .x_labels(decades(&lk))
        .z_labels(decades(&lc))
        .x_formatter(&|v| match (v - k_start).abs() < 1e-9 {
            true => String::new(),
            false => crate::format::power_of_ten(10f64.powf(*v)),
        })
        .z_formatter(&|v| crate::format::power_of_ten(10f64.powf(*v)))
        .y_formatter(&|v| match log {
            true => crate::format::power_of_ten(10f64.powf(*v)),
            false => crate::format::tick(*v, 3),
        })
        .draw()?;
    let index = |x: f64, z: f64| {
        let i = lk.iter().position(|&v| v == x).unwrap_or(0);
        let j = lc.iter().position(|&v| v == z).unwrap_or(0);
        height[i * nc + j]
    };
    chart.draw_series(
        SurfaceSeries::xoz(lk.iter().copied(), lc.iter().copied(), |x, z| {
            let v = index(x, z);
            if v.is_finite() { v } else { lo }
        })
        .style_func(&|&v| colour((v - clo) / (chi - clo)).mix(0.9).filled()),
    )?;
    let vertical = if log { format!("{} (log scale)", fig.label) } else { fig.label.clone() };
    root.draw(&Text::new(
        format!("vertical: {vertical}; left: {}; right: {}", fig.axes[1].1, fig.axes[0].1),
        (s.at(20), s.at(665)),
        (FAMILY, s.font(13)),
    ))?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ridemap_engine::optimize::LogAxis;

    /// A `points` × `points` grid over [1e2, 1e5]² and a bowl on it, least at (1e3, 1e4).
    fn bowl(points: usize) -> (Grid, Vec<f64>) {
        let axis = || LogAxis::new(1e2, 1e5, points).unwrap();
        let grid = Grid { ks: axis(), cs: axis() };
        let values = grid
            .cells()
            .iter()
            .map(|&(k, c)| (k.log10() - 3.0).powi(2) + (c.log10() - 4.0).powi(2))
            .collect();
        (grid, values)
    }

    fn figure<'a>(grid: &'a Grid, values: &'a [f64]) -> Figure<'a> {
        Figure {
            title: "bowl".into(),
            label: "value (-)".into(),
            grid,
            values,
            mark_min: true,
            linear: false,
            range: None,
            feasible: None,
            axes: KS_CS,
        }
    }

    /// Both views of a known bowl are written as non-empty PNG and SVG files, the PNG
    /// with its signature and the SVG mentioning the title.
    #[test]
    fn writes_png_and_svg() {
        let (grid, values) = bowl(7);
        let dir = std::env::temp_dir().join(format!("ridemap-fig-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fig = figure(&grid, &values);
        heatmap(&fig, &dir, "top", DEFAULT_DPI).unwrap();
        // With a feasible region (k_s ≥ 1e3 N/m): the caption names both minima.
        let feasible: Vec<bool> = grid.cells().iter().map(|&(k, _)| k >= 1e3 * 0.999).collect();
        let constrained = Figure { feasible: Some(&feasible), ..fig.clone() };
        assert!(caption(&constrained).contains("○ feasible min"), "{}", caption(&constrained));
        heatmap(&constrained, &dir, "feasible", DEFAULT_DPI).unwrap();
        let svg = std::fs::read_to_string(dir.join("feasible.svg")).unwrap();
        assert!(svg.contains("feasible min"));
        let none = vec![false; values.len()];
        assert!(caption(&Figure { feasible: Some(&none), ..fig.clone() }).contains("no feasible"));
        let panel = Panel {
            label: "a_w (m/s²)".into(),
            log: false,
            lines: vec![("passive".into(), vec![(30.0, 0.5), (60.0, 0.7), (90.0, 0.9)])],
        };
        let log = Panel { label: "k_s (N/m)".into(), log: true, ..panel.clone() };
        lines("sweep", "speed (km/h)", &[panel, log], &dir, "sweep", 150).unwrap();
        let sweep = std::fs::read_to_string(dir.join("sweep.svg")).unwrap();
        assert!(sweep.contains("passive"));
        // The log panel's ticks as the heat maps' (its one key point, 1, as `10⁰`, not
        // `1.00`); the linear panel's as numbers.
        assert!(sweep.contains(">\n10⁰\n<") && !sweep.contains("1.00"), "log ticks: {sweep}");
        assert!(sweep.contains(">\n0.500\n<"), "linear ticks: {sweep}");
        use crate::format::one_two_five;
        assert!([1.0, 2e3, 5e-3, 10.0].into_iter().all(one_two_five));
        assert!(![3.0, 4e3, 9.9, 0.7].into_iter().any(one_two_five));
        side_by_side(&fig, &fig, &dir, "pair", 72).unwrap();
        assert_eq!(&std::fs::read(dir.join("pair.png")).unwrap()[..4], b"\x89PNG");
        surface(&fig, &dir, "iso", DEFAULT_DPI).unwrap();
        for stem in ["top", "iso"] {
            let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
            let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
            assert!(svg.contains("bowl"));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A PNG's RGB pixels, size and recorded resolution (pixels per metre).
    fn decode(path: &Path) -> (Vec<u8>, (u32, u32), Option<u32>) {
        let mut reader = png::Decoder::new(std::fs::File::open(path).unwrap()).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let frame = reader.next_frame(&mut buf).unwrap();
        assert_eq!(frame.color_type, png::ColorType::Rgb);
        let ppm = reader.info().pixel_dims.map(|d| {
            assert_eq!(d.unit, png::Unit::Meter);
            assert_eq!(d.xppu, d.yppu);
            d.xppu
        });
        buf.truncate(frame.buffer_size());
        (buf, (frame.width, frame.height), ppm)
    }

    /// At 300 dpi a figure is the 100-dpi figure with three times the pixels in each
    /// direction: its size triples, the PNG records 300 dpi (11811 pixels per metre), the
    /// SVG is unchanged, and the layout scales — every region of one colour (cells, colour
    /// bar, marker) and the text's extent lie three times as far out. A length left
    /// unscaled (a margin, a label area) moves them by tens of pixels.
    #[test]
    fn a_png_at_300_dpi_is_the_same_figure_at_three_times_the_pixels() {
        let (grid, values) = bowl(9);
        let fig = figure(&grid, &values);
        let dir = std::env::temp_dir().join(format!("ridemap-dpi-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        heatmap(&fig, &dir, "lo", DEFAULT_DPI).unwrap();
        heatmap(&fig, &dir, "hi", 300).unwrap();
        let (lo, lo_size, lo_ppm) = decode(&dir.join("lo.png"));
        let (hi, hi_size, hi_ppm) = decode(&dir.join("hi.png"));
        assert_eq!(lo_size, SIZE);
        assert_eq!(hi_size, (3 * SIZE.0, 3 * SIZE.1));
        // 100 and 300 dots per inch in dots per metre, rounded: 3937 and 11811.
        assert_eq!((lo_ppm, hi_ppm), (Some(3937), Some(11811)));
        let svg = |stem: &str| std::fs::read(dir.join(format!("{stem}.svg"))).unwrap();
        assert_eq!(svg("lo"), svg("hi"));
        // Where each colour lies: its pixel count and bounding box (x0, x1, y0, y1).
        let boxes = |rgb: &[u8], w: usize| {
            let mut at = std::collections::HashMap::<[u8; 3], (usize, [usize; 4])>::new();
            for (i, p) in rgb.chunks(3).enumerate() {
                let (x, y) = (i % w, i / w);
                let e = at.entry([p[0], p[1], p[2]]).or_insert((0, [x, x, y, y]));
                e.0 += 1;
                e.1 = [e.1[0].min(x), e.1[1].max(x), e.1[2].min(y), e.1[3].max(y)];
            }
            at
        };
        let (a, b) = (boxes(&lo, SIZE.0 as usize), boxes(&hi, 3 * SIZE.0 as usize));
        // Every colour that fills a region (the cells, the colour bar's steps, the marker)
        // lies three times as far out: to the rounding of a position at either size (2
        // pixels) and plotters' inclusive pixel ranges (a span of n units drawn over 3n − 1
        // pixels, 2 more across the figure). A box's far edge is its last pixel, 3 u + 2.
        let off = |lo_box: &[usize; 4], hi_box: &[usize; 4]| {
            let want = |k: usize, u: usize| 3 * u + if k % 2 == 1 { 2 } else { 0 };
            (0..4).map(|k| want(k, lo_box[k]).abs_diff(hi_box[k])).max().unwrap()
        };
        let mut checked = 0;
        for (colour, (n, lo_box)) in a.iter().filter(|(c, (n, _))| *n >= 100 && **c != [0; 3]) {
            let (m, hi_box) = b.get(colour).unwrap_or_else(|| panic!("{colour:?} ({n} pixels)"));
            assert!(m > n, "{colour:?}: {m} pixels at 300 dpi against {n}");
            let off = off(lo_box, hi_box);
            assert!(off <= 4, "{colour:?} at {lo_box:?} and {hi_box:?}: {off} pixels off");
            checked += 1;
        }
        assert!(checked >= 20, "{checked} colours");
        // The text and axes (every dark pixel) span the same box, to the glyphs' outlines,
        // hinted and anti-aliased at three times the size: within 3 units.
        let dark = |rgb: &[u8], w: usize| {
            let mut b = [usize::MAX, 0, usize::MAX, 0];
            for (i, _) in rgb.chunks(3).enumerate().filter(|(_, p)| p.iter().all(|&c| c < 128)) {
                let (x, y) = (i % w, i / w);
                b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
            }
            b
        };
        let (d_lo, d_hi) = (dark(&lo, SIZE.0 as usize), dark(&hi, 3 * SIZE.0 as usize));
        assert!(off(&d_lo, &d_hi) <= 9, "text at {d_lo:?} and {d_hi:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
