//! SVG figures drawn with plotters' SVG backend (text is SVG `<text>`, no font files needed):
//! [`figure`]s of one or more panels sharing an x axis (lines, dashed lines, markers, shaded
//! bands, vertical marks, categorical bars), the line chart and the torque plot with its error
//! panel built on them, and heat maps at the data's true aspect ratio with a colour bar.
//!
//! Every figure is sized for print: [`WIDTH`] px wide, printed one journal column
//! ([`COLUMN_WIDTH_IN`]) wide, its smallest text is at least [`MIN_TEXT_PT`]. Legends sit
//! beneath the data, never over it. Every plotted value must be finite; non-finite points are
//! left out (never drawn as NaN).

use super::markdown::sig;
use pkm_model::error::Error;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Figure width (px).
pub const WIDTH: u32 = 560;
/// Height of the data part of a one-panel chart (px), title and x axis included; the legend
/// beneath adds to it.
pub const HEIGHT: u32 = 380;
/// Printed width of a figure: one journal column (in).
pub const COLUMN_WIDTH_IN: f64 = 3.5;
/// Smallest printed text size (pt) at [`COLUMN_WIDTH_IN`].
pub const MIN_TEXT_PT: f64 = 7.0;
const FONT: &str = "sans-serif";
/// Plotters' size of body text (ticks, axis labels, legend). The SVG backend writes
/// `size / 1.24` as the `font-size` in px: 20 → 16.1 px, i.e. 7.3 pt printed at 3.5 in.
const TEXT: f64 = 20.0;
/// Plotters' size of a figure title (17.7 px written).
const TITLE: f64 = 22.0;
/// Height of the title strip (px).
const TITLE_H: i32 = 32;
/// Width of the y tick-label and axis-label area (px).
const Y_AREA: u32 = 88;
/// Height of the x tick-label area, with and without the axis label beneath (px).
const X_AREA: u32 = 54;
const X_AREA_TICKS: u32 = 30;
/// Height of one legend row (px) and the width of a legend swatch (px).
const LEGEND_ROW: i32 = 24;
const SWATCH: i32 = 30;
/// Estimated advance of one character of body text (px): 0.6 em of the written size, wider
/// than the average sans-serif glyph so that estimated legend entries never overlap.
const CHAR_PX: f64 = 0.6 * TEXT / 1.24;
/// Palette index drawn in black (legend keys of a line style, marks that belong to no data set).
pub const INK: usize = usize::MAX;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Printed size (pt) of text `px` high in an SVG `width_px` wide printed
/// [`COLUMN_WIDTH_IN`] wide.
pub fn printed_pt(px: f64, width_px: f64) -> f64 {
    px * COLUMN_WIDTH_IN * 72.0 / width_px
}

/// Named curves over a common abscissa: `(legend label, ordinates)`.
pub type Series<'a> = [(&'a str, &'a [f64])];

/// How a data set is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A solid line.
    Solid,
    /// A dashed line.
    Dashed,
    /// A wide translucent solid line (a measured curve under a dashed reference).
    Wide,
    /// Markers only (e.g. the paper's values).
    Markers,
    /// A thick horizontal bar from the first to the last point (an interval on a category row).
    Bar,
}

/// One data set of a chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates (same length as `x`).
    pub y: Vec<f64>,
    /// How it is drawn.
    pub style: Style,
    /// Palette index (lines sharing one have the same colour; [`INK`]: black); `None`: the
    /// line's position.
    pub colour: Option<usize>,
}

impl Line {
    /// A solid line through `(x, y)`.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Line {
            label: label.into(),
            x,
            y,
            style: Style::Solid,
            colour: None,
        }
    }

    /// A legend entry only: no data, drawn in black in `style` (the key of a line style).
    pub fn key(label: impl Into<String>, style: Style) -> Self {
        Line::new(label, Vec::new(), Vec::new())
            .style(style)
            .colour(INK)
    }

    /// The same data drawn as markers.
    pub fn markers(self) -> Self {
        self.style(Style::Markers)
    }

    /// The same data drawn in `style`.
    pub fn style(mut self, style: Style) -> Self {
        self.style = style;
        self
    }

    /// The same data in palette colour `k`.
    pub fn colour(mut self, k: usize) -> Self {
        self.colour = Some(k);
        self
    }

    fn points(&self) -> Vec<(f64, f64)> {
        self.x
            .iter()
            .zip(&self.y)
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .map(|(a, b)| (*a, *b))
            .collect()
    }
}

/// A shaded interval of the abscissa over the panel's whole height.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// Interval `[lo, hi]` on the x axis.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Palette index.
    pub colour: usize,
}

/// A dashed vertical line at one abscissa.
#[derive(Clone, Debug, PartialEq)]
pub struct VLine {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// Abscissa.
    pub x: f64,
    /// Palette index.
    pub colour: usize,
}

/// One panel of a [`Figure`]: its data, its y axis and its height.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// y axis label.
    pub y_label: String,
    /// Data sets, drawn in order over the bands.
    pub lines: Vec<Line>,
    /// Shaded x intervals (drawn first).
    pub bands: Vec<Band>,
    /// Vertical marks.
    pub vlines: Vec<VLine>,
    /// The y range; `None`: the data's, padded.
    pub y_range: Option<(f64, f64)>,
    /// Category rows: when not empty the y axis is categorical, row `k` (from 1 at the bottom)
    /// named `categories[k - 1]` (for [`Style::Bar`] data at `y = k`).
    pub categories: Vec<String>,
    /// Height of the data area (px).
    pub height: u32,
    /// A logarithmic y axis: the data are drawn at log₁₀ y, the ticks labelled in y itself
    /// (values ≤ 0 are left out).
    pub log_y: bool,
}

impl Panel {
    /// A panel of `lines` under `y_label`, [`HEIGHT`] tall with its title and x axis.
    pub fn new(y_label: impl Into<String>, lines: Vec<Line>) -> Self {
        Panel {
            y_label: y_label.into(),
            lines,
            bands: Vec::new(),
            vlines: Vec::new(),
            y_range: None,
            categories: Vec::new(),
            height: HEIGHT - TITLE_H as u32 - X_AREA,
            log_y: false,
        }
    }

    /// The same panel on a logarithmic y axis.
    pub fn log_y(mut self) -> Self {
        self.log_y = true;
        self
    }

    /// The points of line `l` that can be drawn: those with y > 0 on a logarithmic axis.
    fn drawn(&self, l: &Line) -> Vec<(f64, f64)> {
        if self.log_y {
            l.points().into_iter().filter(|p| p.1 > 0.0).collect()
        } else {
            l.points()
        }
    }

    /// The same panel `height` px tall (data area).
    pub fn height(mut self, height: u32) -> Self {
        self.height = height;
        self
    }

    fn y_extent(&self) -> (f64, f64) {
        if !self.categories.is_empty() {
            return (0.5, self.categories.len() as f64 + 0.5);
        }
        if let Some(r) = self.y_range {
            return r;
        }
        let ys = self.lines.iter().flat_map(|l| self.drawn(l)).map(|p| p.1);
        if self.log_y {
            // Padded by 5 % of the span in log₁₀ y.
            let (lo, hi) = range(ys.map(f64::log10), 0.05);
            (10f64.powf(lo), 10f64.powf(hi))
        } else {
            range(ys, 0.05)
        }
    }
}

/// Panels stacked over one x axis, a title above and one legend beneath.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title (empty: none).
    pub title: String,
    /// x axis label (beneath the last panel).
    pub x_label: String,
    /// The x range; `None`: the data's, padded by 2 %.
    pub x_range: Option<(f64, f64)>,
    /// Panels from the top.
    pub panels: Vec<Panel>,
}

/// Palette colour `k` (Tableau 10, cycling; [`INK`]: black).
pub fn palette(k: usize) -> RGBColor {
    const C: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    if k == INK {
        return BLACK;
    }
    let (r, g, b) = C[k % C.len()];
    RGBColor(r, g, b)
}

/// Colour at `t ∈ [0, 1]` piecewise linear through equally spaced samples `v` (non-finite `t`:
/// the first sample).
fn ramp(v: &[(f64, f64, f64)], t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let n = v.len() - 1;
    let s = t * n as f64;
    let i = (s.floor() as usize).min(n - 1);
    let f = s - i as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(
        mix(v[i].0, v[i + 1].0),
        mix(v[i].1, v[i + 1].1),
        mix(v[i].2, v[i + 1].2),
    )
}

/// The viridis colour map at `t ∈ [0, 1]` (piecewise linear through nine samples).
pub fn viridis(t: f64) -> RGBColor {
    const V: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    ramp(&V, t)
}

/// A diverging blue–white–red map at `t ∈ [0, 1]` (ColorBrewer RdBu, white at ½): for signed
/// differences on a scale symmetric about zero.
pub fn diverging(t: f64) -> RGBColor {
    const D: [(f64, f64, f64); 5] = [
        (33.0, 102.0, 172.0),
        (103.0, 169.0, 207.0),
        (247.0, 247.0, 247.0),
        (239.0, 138.0, 98.0),
        (178.0, 24.0, 43.0),
    ];
    ramp(&D, if t.is_finite() { t } else { 0.5 })
}

/// The colour map of a heat map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColourMap {
    /// [`viridis`]: magnitudes.
    Viridis,
    /// [`diverging`]: signed values on a scale symmetric about zero.
    Diverging,
}

impl ColourMap {
    fn at(self, t: f64) -> RGBColor {
        match self {
            ColourMap::Viridis => viridis(t),
            ColourMap::Diverging => diverging(t),
        }
    }
}

fn tick(v: f64) -> String {
    if v.abs() < 1e-12 {
        "0".into()
    } else {
        sig(v, 4)
    }
}

/// A padded range covering `values` (finite ones); a unit range when there are none.
fn range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let d = 0.1 * lo.abs().max(1e-12);
        return (lo - d, hi + d);
    }
    (lo - pad * span, hi + pad * span)
}

fn err(title: &str, e: impl std::fmt::Display) -> Error {
    Error::Invalid(format!("plot `{title}`: {e}"))
}

fn svg(
    title: &str,
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> DrawResult,
) -> Result<String, Error> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(title, e))?;
        draw(&root).map_err(|e| err(title, e))?;
        root.present().map_err(|e| err(title, e))?;
    }
    Ok(buf)
}

fn body() -> TextStyle<'static> {
    (FONT, TEXT).into_font().color(&BLACK)
}

/// The title centred in the strip at the top.
fn draw_title(root: &Area, title: &str) -> DrawResult {
    if !title.is_empty() {
        root.draw(&Text::new(
            title.to_string(),
            (WIDTH as i32 / 2, TITLE_H / 2),
            (FONT, TITLE)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
    }
    Ok(())
}

/// One legend entry: its swatch and text.
enum Swatch {
    Line(Style, RGBColor),
    Band(RGBColor),
    Mark(RGBColor),
}

/// The figure's legend entries in order (bands, marks, labelled lines), each label once.
fn legend_entries(panels: &[Panel]) -> Vec<(String, Swatch)> {
    let mut out: Vec<(String, Swatch)> = Vec::new();
    let push = |label: &str, s: Swatch, out: &mut Vec<(String, Swatch)>| {
        if !label.is_empty() && !out.iter().any(|(l, _)| l == label) {
            out.push((label.to_string(), s));
        }
    };
    for p in panels {
        for b in &p.bands {
            push(&b.label, Swatch::Band(palette(b.colour)), &mut out);
        }
        for v in &p.vlines {
            push(&v.label, Swatch::Mark(palette(v.colour)), &mut out);
        }
        for (k, l) in p.lines.iter().enumerate() {
            let c = palette(l.colour.unwrap_or(k));
            push(&l.label, Swatch::Line(l.style, c), &mut out);
        }
    }
    out
}

/// Estimated width of a legend entry (px): swatch, gap, text, spacing.
fn entry_width(label: &str) -> i32 {
    SWATCH + 8 + (label.chars().count() as f64 * CHAR_PX).ceil() as i32 + 18
}

/// Entries flowed into rows across the figure's width: `(row, x)` of each.
fn legend_layout(labels: &[&str]) -> Vec<(i32, i32)> {
    let (mut row, mut x) = (0, 10);
    labels
        .iter()
        .map(|l| {
            let w = entry_width(l);
            if x > 10 && x + w > WIDTH as i32 - 6 {
                row += 1;
                x = 10;
            }
            let at = (row, x);
            x += w;
            at
        })
        .collect()
}

/// Height of the legend strip for `entries` (px; 0 without entries).
fn legend_height(entries: &[(String, Swatch)]) -> i32 {
    let labels: Vec<&str> = entries.iter().map(|e| e.0.as_str()).collect();
    legend_layout(&labels)
        .last()
        .map_or(0, |(row, _)| (row + 1) * LEGEND_ROW + 8)
}

fn draw_legend(area: &Area, entries: &[(String, Swatch)]) -> DrawResult {
    let labels: Vec<&str> = entries.iter().map(|e| e.0.as_str()).collect();
    for ((label, swatch), (row, x)) in entries.iter().zip(legend_layout(&labels)) {
        let y = 4 + row * LEGEND_ROW + LEGEND_ROW / 2;
        let seg = vec![(x, y), (x + SWATCH, y)];
        match swatch {
            Swatch::Line(Style::Solid, c) => {
                area.draw(&PathElement::new(seg, c.stroke_width(2)))?
            }
            Swatch::Line(Style::Wide, c) => {
                area.draw(&PathElement::new(seg, c.mix(0.45).stroke_width(5)))?
            }
            Swatch::Line(Style::Dashed, c) => {
                area.draw(&DashedPathElement::new(seg, 7, 4, c.stroke_width(2)))?
            }
            Swatch::Line(Style::Markers, c) => {
                area.draw(&Circle::new((x + SWATCH / 2, y), 4, c.filled()))?
            }
            Swatch::Line(Style::Bar, c) | Swatch::Band(c) => area.draw(&Rectangle::new(
                [(x, y - 7), (x + SWATCH, y + 7)],
                if matches!(swatch, Swatch::Band(_)) {
                    c.mix(0.22).filled()
                } else {
                    c.filled()
                },
            ))?,
            Swatch::Mark(c) => area.draw(&DashedPathElement::new(
                vec![(x + SWATCH / 2, y - 9), (x + SWATCH / 2, y + 9)],
                4,
                3,
                c.stroke_width(2),
            ))?,
        }
        area.draw(&Text::new(
            label.clone(),
            (x + SWATCH + 8, y),
            body().pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    Ok(())
}

/// One panel over `x_range`; the x axis label only when `last`.
fn draw_panel(
    area: &Area,
    p: &Panel,
    x_label: &str,
    x_range: (f64, f64),
    last: bool,
) -> DrawResult {
    if p.log_y {
        return draw_log_panel(area, p, x_label, x_range, last);
    }
    let (y0, y1) = p.y_extent();
    let mut chart = ChartBuilder::on(area)
        .margin_left(6)
        .margin_right(18)
        .margin_top(8)
        .x_label_area_size(if last { X_AREA } else { X_AREA_TICKS })
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(x_range.0..x_range.1, y0..y1)?;
    let categories = &p.categories;
    let y_fmt = |v: &f64| {
        if categories.is_empty() {
            tick(*v)
        } else {
            let k = v.round();
            if (v - k).abs() < 1e-6 && k >= 1.0 && k as usize <= categories.len() {
                categories[k as usize - 1].clone()
            } else {
                String::new()
            }
        }
    };
    chart
        .configure_mesh()
        .x_labels(6)
        .y_labels(if categories.is_empty() {
            6
        } else {
            categories.len() + 1
        })
        .x_desc(if last { x_label } else { "" })
        .y_desc(p.y_label.as_str())
        .label_style((FONT, TEXT))
        .axis_desc_style((FONT, TEXT))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&y_fmt)
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(WHITE)
        .draw()?;
    let clip = |v: f64| v.clamp(x_range.0, x_range.1);
    for b in &p.bands {
        if b.hi > x_range.0 && b.lo < x_range.1 {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(clip(b.lo), y0), (clip(b.hi), y1)],
                palette(b.colour).mix(0.22).filled(),
            )))?;
        }
    }
    for v in p
        .vlines
        .iter()
        .filter(|v| v.x >= x_range.0 && v.x <= x_range.1)
    {
        chart.draw_series(DashedLineSeries::new(
            vec![(v.x, y0), (v.x, y1)],
            6,
            4,
            palette(v.colour).stroke_width(2),
        ))?;
    }
    for (k, l) in p.lines.iter().enumerate() {
        let c = palette(l.colour.unwrap_or(k));
        let pts = p.drawn(l);
        match l.style {
            Style::Solid => {
                chart.draw_series(LineSeries::new(pts, c.stroke_width(2)))?;
            }
            Style::Wide => {
                chart.draw_series(LineSeries::new(pts, c.mix(0.45).stroke_width(5)))?;
            }
            Style::Dashed => {
                chart.draw_series(DashedLineSeries::new(pts, 7, 4, c.stroke_width(2)))?;
            }
            Style::Markers => {
                chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, c.filled())))?;
            }
            Style::Bar => {
                chart.draw_series(LineSeries::new(pts, c.stroke_width(12)))?;
            }
        }
    }
    Ok(())
}

/// Round tick values of a logarithmic axis over `lo..hi` (> 0): the mantissas 1, 1.5, 2, 3, 4,
/// 5, 6 and 8 of every decade the range touches.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    const MANTISSAS: [f64; 8] = [1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0];
    let (d0, d1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    (d0..=d1.min(d0 + 12))
        .flat_map(|d| MANTISSAS.iter().map(move |m| m * 10f64.powi(d)))
        .filter(|v| *v >= lo && *v <= hi)
        .collect()
}

/// One panel on a logarithmic y axis over `x_range` (its lines only: no bands, marks or
/// categories); the x axis label only when `last`.
fn draw_log_panel(
    area: &Area,
    p: &Panel,
    x_label: &str,
    x_range: (f64, f64),
    last: bool,
) -> DrawResult {
    let (y0, y1) = p.y_extent();
    let mut chart = ChartBuilder::on(area)
        .margin_left(6)
        .margin_right(18)
        .margin_top(8)
        .x_label_area_size(if last { X_AREA } else { X_AREA_TICKS })
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(
            x_range.0..x_range.1,
            (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
        )?;
    chart
        .configure_mesh()
        .x_labels(6)
        .y_labels(12)
        .x_desc(if last { x_label } else { "" })
        .y_desc(p.y_label.as_str())
        .label_style((FONT, TEXT))
        .axis_desc_style((FONT, TEXT))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(WHITE)
        .draw()?;
    for (k, l) in p.lines.iter().enumerate() {
        let c = palette(l.colour.unwrap_or(k));
        let pts = p.drawn(l);
        match l.style {
            Style::Markers => {
                chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, c.filled())))?;
            }
            Style::Dashed => {
                chart.draw_series(DashedLineSeries::new(pts, 7, 4, c.stroke_width(2)))?;
            }
            _ => {
                chart.draw_series(LineSeries::new(pts, c.stroke_width(2)))?;
            }
        }
    }
    Ok(())
}

/// The figure `f` (SVG text): [`WIDTH`] wide, its panels stacked under the title, the legend
/// beneath.
pub fn figure(f: &Figure) -> Result<String, Error> {
    let xr = f.x_range.unwrap_or_else(|| {
        range(
            f.panels
                .iter()
                .flat_map(|p| p.lines.iter().flat_map(|l| l.points()))
                .map(|p| p.0),
            0.02,
        )
    });
    let entries = legend_entries(&f.panels);
    let top = if f.title.is_empty() { 4 } else { TITLE_H };
    let n = f.panels.len();
    let heights: Vec<i32> = f
        .panels
        .iter()
        .enumerate()
        .map(|(k, p)| p.height as i32 + if k + 1 == n { X_AREA } else { X_AREA_TICKS } as i32 + 8)
        .collect();
    let data_h: i32 = heights.iter().sum();
    let height = top + data_h + legend_height(&entries);
    svg(&f.title, (WIDTH, height as u32), |root| {
        draw_title(root, &f.title)?;
        let mut y = top;
        for (k, (p, h)) in f.panels.iter().zip(&heights).enumerate() {
            let area = root.clone().shrink((0, y), (WIDTH, *h as u32));
            draw_panel(&area, p, &f.x_label, xr, k + 1 == n)?;
            y += h;
        }
        let legend = root
            .clone()
            .shrink((0, y), (WIDTH, (height - y).max(1) as u32));
        draw_legend(&legend, &entries)
    })
}

/// A line chart of `lines` (SVG text).
pub fn line_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Line],
) -> Result<String, Error> {
    figure(&Figure {
        title: title.into(),
        x_label: x_label.into(),
        x_range: None,
        panels: vec![Panel::new(y_label, lines.to_vec())],
    })
}

/// Curves against a common abscissa, with an optional error panel beneath (label and its
/// curves, the k-th in the k-th curve's colour), sharing the x axis.
pub fn plot_series(
    title: &str,
    x_label: &str,
    y_label: &str,
    x: &[f64],
    series: &Series,
    error_series: Option<(&str, &Series)>,
) -> Result<String, Error> {
    let lines = |s: &Series| -> Vec<Line> {
        s.iter()
            .map(|(l, y)| Line::new(*l, x.to_vec(), y.to_vec()))
            .collect()
    };
    let xr = range(x.iter().copied(), 0.0);
    let mut panels = vec![Panel::new(y_label, lines(series))];
    if let Some((label, err)) = error_series {
        panels[0].height = 230;
        panels.push(Panel::new(label, lines(err)).height(120));
    }
    figure(&Figure {
        title: title.into(),
        x_label: x_label.into(),
        x_range: Some(xr),
        panels,
    })
}

pub use pkm_agreement::maps::HeatGrid;

/// Largest side of a heat map's data area (px).
const MAP_SIDE: u32 = 330;
/// Width of the colour bar with its tick labels and axis label (px).
const BAR_AREA: u32 = 118;
/// Width of the colour bar itself (px).
const BAR_W: u32 = 24;

/// Data-area size `(w, h)` (px) of a map over `x` × `y` at equal scale on both axes, the larger
/// side [`MAP_SIDE`] (the other at least a tenth of it).
fn map_size(x: (f64, f64), y: (f64, f64)) -> (u32, u32) {
    let (sx, sy) = ((x.1 - x.0).abs(), (y.1 - y.0).abs());
    let aspect = if sx > 0.0 && sy > 0.0 && (sy / sx).is_finite() {
        (sy / sx).clamp(0.1, 10.0)
    } else {
        1.0
    };
    let side = MAP_SIDE as f64;
    if aspect <= 1.0 {
        (MAP_SIDE, (side * aspect).round() as u32)
    } else {
        ((side / aspect).round() as u32, MAP_SIDE)
    }
}

/// A heat map of `grid` in viridis with colours over `scale` (`(min, max)`, so that several
/// maps can share one); see [`heat_map_in`].
pub fn heat_map(
    title: &str,
    x_label: &str,
    y_label: &str,
    grid: &HeatGrid,
    scale: (f64, f64),
    value_label: &str,
) -> Result<String, Error> {
    heat_map_in(
        title,
        x_label,
        y_label,
        grid,
        scale,
        value_label,
        ColourMap::Viridis,
    )
}

/// A heat map of `grid` in colour map `cmap` over `scale`, at equal scale on x and y (the
/// data's true aspect ratio), a colour bar labelled `value_label` on the right, empty bins in
/// light grey.
pub fn heat_map_in(
    title: &str,
    x_label: &str,
    y_label: &str,
    grid: &HeatGrid,
    scale: (f64, f64),
    value_label: &str,
    cmap: ColourMap,
) -> Result<String, Error> {
    let (lo, hi) = if scale.1 > scale.0 {
        scale
    } else {
        (scale.0, scale.0 + scale.0.abs().max(1e-12))
    };
    let (w, h) = map_size(grid.x, grid.y);
    let left = ((WIDTH - (Y_AREA + w + BAR_AREA)) / 2) as i32;
    let height = TITLE_H as u32 + 8 + h + X_AREA + 6;
    svg(title, (WIDTH, height), |root| {
        draw_title(root, title)?;
        let main = root
            .clone()
            .shrink((left, TITLE_H + 8), (Y_AREA + w, h + X_AREA));
        let mut chart = ChartBuilder::on(&main)
            .x_label_area_size(X_AREA)
            .y_label_area_size(Y_AREA)
            .build_cartesian_2d(grid.x.0..grid.x.1, grid.y.0..grid.y.1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(5)
            .y_labels(5)
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style((FONT, TEXT))
            .axis_desc_style((FONT, TEXT))
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .draw()?;
        let dx = (grid.x.1 - grid.x.0) / grid.nx as f64;
        let dy = (grid.y.1 - grid.y.0) / grid.ny as f64;
        chart.draw_series((0..grid.ny).flat_map(|iy| {
            (0..grid.nx).map(move |ix| {
                let x0 = grid.x.0 + ix as f64 * dx;
                let y0 = grid.y.0 + iy as f64 * dy;
                let colour = match grid.values[iy * grid.nx + ix] {
                    Some(v) => cmap.at((v - lo) / (hi - lo)),
                    None => RGBColor(225, 225, 225),
                };
                Rectangle::new([(x0, y0), (x0 + dx, y0 + dy)], colour.filled())
            })
        }))?;
        let bar = root.clone().shrink(
            (left + (Y_AREA + w) as i32 + 16, TITLE_H + 8),
            (BAR_AREA - 16, h),
        );
        let mut cb = ChartBuilder::on(&bar)
            .set_label_area_size(LabelAreaPosition::Right, BAR_AREA - 16 - BAR_W)
            .build_cartesian_2d(0.0..1.0, lo..hi)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(8)
            .y_desc(value_label)
            .label_style((FONT, TEXT))
            .axis_desc_style((FONT, TEXT))
            .y_label_formatter(&|v| tick(*v))
            .draw()?;
        let n = 64;
        cb.draw_series((0..n).map(|k| {
            let a = lo + (hi - lo) * k as f64 / n as f64;
            let b = lo + (hi - lo) * (k + 1) as f64 / n as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                cmap.at((k as f64 + 0.5) / n as f64).filled(),
            )
        }))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `width` attribute of an SVG and every `font-size` in it (px).
    fn width_and_fonts(svg: &str) -> (f64, Vec<f64>) {
        let attr = |s: &str, name: &str| -> Option<f64> {
            let k = s.find(&format!("{name}=\""))? + name.len() + 2;
            s[k..].split('"').next()?.parse().ok()
        };
        let width = attr(svg, "width").expect("svg width");
        let fonts = svg
            .match_indices("font-size=\"")
            .filter_map(|(k, _)| attr(&svg[k..], "font-size"))
            .collect();
        (width, fonts)
    }

    /// Asserts that the smallest text of `svg` prints at ≥ 7 pt at 3.5 in and returns it (pt).
    fn assert_readable(kind: &str, svg: &str) -> f64 {
        let (width, fonts) = width_and_fonts(svg);
        assert!(!fonts.is_empty(), "{kind}: no text");
        let min = fonts.iter().copied().fold(f64::INFINITY, f64::min);
        let pt = printed_pt(min, width);
        assert!(
            pt >= MIN_TEXT_PT,
            "{kind}: smallest text {min} px in {width} px prints at {pt:.2} pt < {MIN_TEXT_PT} pt"
        );
        pt
    }

    fn grid() -> HeatGrid {
        HeatGrid {
            x: (-0.1, 0.1),
            y: (-0.1, 0.1),
            nx: 2,
            ny: 2,
            values: vec![Some(1.0), Some(2.0), None, Some(3.0)],
        }
    }

    #[test]
    fn every_figure_kind_prints_at_least_7_pt_in_one_column() {
        let x = [0.0, 1.0, 2.0];
        let torque = plot_series(
            "Torque of leg 1",
            "time (s)",
            "torque (N·m)",
            &x,
            &[("leg 1", &[0.0, 1.0, 0.5])],
            Some(("error", &[("", &[0.0, 0.1, -0.1])])),
        )
        .unwrap();
        let chart = line_chart(
            "a line chart",
            "φ (°)",
            "E (J)",
            &[Line::new("run", x.to_vec(), vec![1.0, 2.0, 3.0])],
        )
        .unwrap();
        let mut bands = Panel::new("clearance (mm)", vec![]);
        bands.bands.push(Band {
            label: "feasible".into(),
            lo: 0.5,
            hi: 1.5,
            colour: 2,
        });
        bands.vlines.push(VLine {
            label: "singular".into(),
            x: 1.8,
            colour: 3,
        });
        let mut cats = Panel::new(
            "",
            vec![Line::new("", vec![0.0, 1.0], vec![1.0, 1.0]).style(Style::Bar)],
        );
        cats.categories = vec!["≤1 layer".into()];
        let banded = figure(&Figure {
            title: "bands".into(),
            x_label: "φ (°)".into(),
            x_range: Some((0.0, 2.0)),
            panels: vec![bands, cats],
        })
        .unwrap();
        let map = heat_map("map", "x (m)", "y (m)", &grid(), (1.0, 3.0), "P (W)").unwrap();
        let diff = heat_map_in(
            "difference",
            "x (m)",
            "y (m)",
            &grid(),
            (-3.0, 3.0),
            "ΔP (W)",
            ColourMap::Diverging,
        )
        .unwrap();
        for (kind, svg) in [
            ("torque with error panel", &torque),
            ("line chart", &chart),
            ("bands, marks and category bars", &banded),
            ("heat map", &map),
            ("difference map", &diff),
        ] {
            assert_readable(kind, svg);
        }
    }

    #[test]
    fn the_7_pt_rule_rejects_the_old_sizes() {
        // 13-point plotters text (10.5 px written) on an 820 px canvas prints at 3.2 pt.
        assert!(printed_pt(13.0 / 1.24, 820.0) < MIN_TEXT_PT);
        assert!(printed_pt(TEXT / 1.24, WIDTH as f64) >= MIN_TEXT_PT);
    }

    #[test]
    fn heat_maps_keep_the_true_aspect_ratio() {
        assert_eq!(map_size((-0.1, 0.1), (-0.1, 0.1)), (MAP_SIDE, MAP_SIDE));
        assert_eq!(map_size((0.0, 0.2), (0.0, 0.1)), (MAP_SIDE, MAP_SIDE / 2));
        assert_eq!(map_size((0.0, 0.1), (0.0, 0.2)), (MAP_SIDE / 2, MAP_SIDE));
        // The drawn bins are squares for a square grid: equal pixel width and height.
        let svg = heat_map("map", "x (m)", "y (m)", &grid(), (1.0, 3.0), "P (W)").unwrap();
        let rect = svg
            .lines()
            .find(|l| l.contains("<rect") && l.contains("fill=\"#440154\""))
            .expect("the lowest bin's rectangle");
        let num = |name: &str| -> f64 {
            let k = rect.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
            rect[k..].split('"').next().unwrap().parse().unwrap()
        };
        assert!((num("width") - num("height")).abs() <= 1.0, "{rect}");
    }

    #[test]
    fn legends_sit_beneath_the_data_and_wrap() {
        let labels: Vec<String> = (0..12)
            .map(|k| format!("a long legend entry {k}"))
            .collect();
        let refs: Vec<&str> = labels.iter().map(String::as_str).collect();
        let at = legend_layout(&refs);
        assert!(
            at.last().unwrap().0 >= 2,
            "twelve long entries need several rows"
        );
        for (k, (row, x)) in at.iter().enumerate() {
            assert!(
                x + entry_width(refs[k]) <= WIDTH as i32,
                "entry {k} at row {row} overflows"
            );
        }
    }

    #[test]
    fn svg_has_readable_text() {
        let x = [0.0, 1.0, 2.0];
        let s = plot_series(
            "Torque of leg 1",
            "time (s)",
            "torque (N·m)",
            &x,
            &[
                ("analytic", &[0.0, 1.0, 0.5]),
                ("measured", &[0.0, 1.1, 0.4]),
            ],
            Some(("error (N·m)", &[("measured − analytic", &[0.0, 0.1, -0.1])])),
        )
        .unwrap();
        assert!(s.starts_with("<svg"));
        for t in ["Torque of leg 1", "time (s)", "analytic", "measured"] {
            assert!(s.contains(t), "missing text {t}");
        }
        assert!(!s.contains("NaN"));
    }

    #[test]
    fn colour_map_ends() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), RGBColor(68, 1, 84));
        assert_eq!(diverging(0.5), RGBColor(247, 247, 247));
        assert_eq!(diverging(0.0), RGBColor(33, 102, 172));
        assert_eq!(diverging(1.0), RGBColor(178, 24, 43));
    }
}
