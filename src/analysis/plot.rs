//! Line and marker plots as PNG and SVG (plotters), in the style of the paper's figures: gain
//! against frequency with the analytic curve drawn in, on linear or logarithmic axes, and
//! section 4.4's sprung-mass acceleration against suspension travel.
//!
//! Text is drawn with DejaVu Sans, read once from the system's fonts (Debian's
//! `fonts-dejavu-core`); [`PlotError::NoFont`] names the files looked for when it is missing.
//!
//! Everything is placed before anything is drawn: [`Plot::layout`] measures every text with the
//! font and returns a [`Layout`] in pixels (plot area, tick labels, axis labels, the legend
//! beside the plot area, each drawn point, each call-out label), which drawing then follows and a
//! test can inspect. Ticks are chosen so their labels never overlap (a log axis is labelled at
//! each decade and between: 1-2-5 or denser); labels of points and call-outs are put where they
//! cover no other label and no drawn point, with a leader line when they sit away from it.
//!
//! ```no_run
//! use quarter_car::analysis::plot::{Curve, Plot, Scale};
//! let plot = Plot {
//!     title: "y2/r".into(), x_label: "f [Hz]".into(), y_label: "gain".into(),
//!     x_scale: Scale::Linear, y_scale: Scale::Linear,
//!     curves: vec![Curve::line("analytic", vec![(0.0, 1.0), (1.0, 2.0)], 0)],
//!     markers: vec![],
//! };
//! plot.write(std::path::Path::new("gain.svg")).unwrap();
//! ```

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontTransform;

/// Where DejaVu Sans may be.
pub const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// What can go wrong drawing a plot.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No font to draw text with.
    #[error("cannot draw plots: no DejaVu Sans font found (looked for {}); install fonts-dejavu-core", FONT_PATHS.join(", "))]
    NoFont,
    /// The file's extension is neither png nor svg.
    #[error("{path}: a plot is written as .png or .svg")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// Nothing to draw.
    #[error("{path}: nothing to plot (no finite points)")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// Drawing or writing failed.
    #[error("{path}: {reason}")]
    Draw {
        /// The file.
        path: PathBuf,
        /// What plotters said.
        reason: String,
    },
}

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Logarithmic (non-positive values are left out).
    Log,
}

/// One drawn series.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Palette index.
    pub color: usize,
    /// Draw markers instead of a line.
    pub markers: bool,
    /// A thin line (the analytic curves under measured markers).
    pub thin: bool,
    /// A label per point (empty: none), drawn beside each point.
    pub point_labels: Vec<String>,
}

impl Curve {
    /// A solid line.
    pub fn line(label: &str, points: Vec<(f64, f64)>, color: usize) -> Self {
        Self {
            label: label.into(),
            points,
            color,
            markers: false,
            thin: false,
            point_labels: Vec::new(),
        }
    }
    /// Markers only.
    pub fn markers(label: &str, points: Vec<(f64, f64)>, color: usize) -> Self {
        Self {
            markers: true,
            ..Self::line(label, points, color)
        }
    }
    /// A thin line.
    pub fn thin(label: &str, points: Vec<(f64, f64)>, color: usize) -> Self {
        Self {
            thin: true,
            ..Self::line(label, points, color)
        }
    }
    /// The same curve with a label beside each point.
    pub fn with_point_labels(mut self, labels: Vec<String>) -> Self {
        self.point_labels = labels;
        self
    }
}

/// A point called out with a label (a peak, an optimum).
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Where.
    pub at: (f64, f64),
    /// What it says.
    pub label: String,
    /// Palette index.
    pub color: usize,
}

/// A whole figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Plot {
    /// Title.
    pub title: String,
    /// X axis label (with unit).
    pub x_label: String,
    /// Y axis label (with unit).
    pub y_label: String,
    /// X scale.
    pub x_scale: Scale,
    /// Y scale.
    pub y_scale: Scale,
    /// Series.
    pub curves: Vec<Curve>,
    /// Called-out points.
    pub markers: Vec<Marker>,
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn ensure_font() -> Result<(), PlotError> {
    static FONT: OnceLock<bool> = OnceLock::new();
    let ok = *FONT.get_or_init(|| {
        for path in FONT_PATHS {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::NoFont)
    }
}

fn range(values: impl Iterator<Item = f64>, scale: Scale) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values {
        if v.is_finite() && (scale == Scale::Linear || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if lo.partial_cmp(&hi) == Some(std::cmp::Ordering::Greater) || lo.is_infinite() {
        return None;
    }
    Some(match scale {
        Scale::Linear => {
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                lo.abs().max(1.0) * 0.1
            };
            (
                if lo >= 0.0 && lo - pad < 0.0 {
                    0.0
                } else {
                    lo - pad
                },
                hi + pad,
            )
        }
        Scale::Log => {
            let (a, b) = if hi > lo {
                (lo, hi)
            } else {
                (lo / 2.0, hi * 2.0)
            };
            (a / 1.15, b * 1.15)
        }
    })
}

/// A rectangle in pixels, x to the right, y down; `x1`, `y1` exclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rect {
    /// Left.
    pub x0: i32,
    /// Top.
    pub y0: i32,
    /// Right.
    pub x1: i32,
    /// Bottom.
    pub y1: i32,
}

impl Rect {
    fn at(x0: i32, y0: i32, (w, h): (u32, u32)) -> Self {
        Self {
            x0,
            y0,
            x1: x0 + w as i32,
            y1: y0 + h as i32,
        }
    }
    /// Whether the two share any pixel.
    pub fn overlaps(&self, other: &Rect) -> bool {
        self.x0 < other.x1 && other.x0 < self.x1 && self.y0 < other.y1 && other.y0 < self.y1
    }
    /// Whether `p` lies inside (or within `margin` pixels of) the rectangle.
    pub fn near(&self, p: (i32, i32), margin: i32) -> bool {
        p.0 >= self.x0 - margin
            && p.0 < self.x1 + margin
            && p.1 >= self.y0 - margin
            && p.1 < self.y1 + margin
    }
    /// Whether `other` lies wholly inside.
    pub fn contains(&self, other: &Rect) -> bool {
        other.x0 >= self.x0 && other.x1 <= self.x1 && other.y0 >= self.y0 && other.y1 <= self.y1
    }
    fn grow(&self, by: i32) -> Rect {
        Rect {
            x0: self.x0 - by,
            y0: self.y0 - by,
            x1: self.x1 + by,
            y1: self.y1 + by,
        }
    }
}

/// A text and the box it is drawn in.
#[derive(Debug, Clone, PartialEq)]
pub struct TextBox {
    /// The text.
    pub text: String,
    /// Where it is drawn.
    pub rect: Rect,
}

/// A label beside a point: the text's box, the point it names, and whether a leader line joins
/// them.
#[derive(Debug, Clone, PartialEq)]
pub struct PointLabel {
    /// The text and its box.
    pub text: TextBox,
    /// The point named [pixels].
    pub point: (i32, i32),
    /// Palette index.
    pub color: usize,
    /// Drawn with a leader line from the point to the box.
    pub leader: bool,
}

/// One legend entry: its curve and its text box.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendEntry {
    /// Index into [`Plot::curves`].
    pub curve: usize,
    /// The text and its box.
    pub text: TextBox,
}

/// Where everything of a figure goes, in pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Figure size.
    pub size: (u32, u32),
    /// The title.
    pub title: TextBox,
    /// The area the data are drawn in.
    pub plot_area: Rect,
    /// X tick values and labels.
    pub x_ticks: Vec<(f64, TextBox)>,
    /// Y tick values and labels.
    pub y_ticks: Vec<(f64, TextBox)>,
    /// The x axis label.
    pub x_label: TextBox,
    /// The y axis label (drawn turned a quarter left; the box is the turned one).
    pub y_label: TextBox,
    /// The legend's frame, beside the plot area.
    pub legend: Rect,
    /// The legend's entries.
    pub legend_entries: Vec<LegendEntry>,
    /// Each drawn marker point: (curve index, pixel).
    pub points: Vec<(usize, (i32, i32))>,
    /// Labels of points ([`Curve::point_labels`]) and call-outs ([`Plot::markers`]).
    pub labels: Vec<PointLabel>,
    /// Minor grid values (log axes: every 1..9 x 10^k), x and y.
    pub minor: (Vec<f64>, Vec<f64>),
}

/// Maps data to pixels along one axis.
#[derive(Debug, Clone, Copy)]
struct Axis {
    scale: Scale,
    lo: f64,
    hi: f64,
    p0: f64,
    p1: f64,
}

impl Axis {
    fn t(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Linear => v,
            Scale::Log => v.ln(),
        }
    }
    fn px(&self, v: f64) -> i32 {
        let (a, b) = (self.t(self.lo), self.t(self.hi));
        (self.p0 + (self.t(v) - a) / (b - a) * (self.p1 - self.p0)).round() as i32
    }
}

const TITLE_PT: f64 = 20.0;
const TICK_PT: f64 = 13.0;
const AXIS_PT: f64 = 15.0;
const LEGEND_PT: f64 = 13.0;
const LABEL_PT: f64 = 12.0;
const SIZE: (u32, u32) = (1150, 640);

fn font(pt: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::SansSerif, pt, FontStyle::Normal)
}

fn measure(text: &str, pt: f64) -> (u32, u32) {
    font(pt)
        .box_size(text)
        .unwrap_or((text.len() as u32 * 7, pt as u32))
}

/// Text of a tick value: as many decimals as the step between ticks needs.
fn tick_text(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    if text.starts_with('-') && text.trim_start_matches(['-', '0', '.']).is_empty() {
        text[1..].to_string()
    } else {
        text
    }
}

/// Candidate tick sets, densest first: (values, decimals of each).
fn tick_candidates(scale: Scale, lo: f64, hi: f64) -> Vec<Vec<(f64, usize)>> {
    let mut out = Vec::new();
    match scale {
        Scale::Linear => {
            let span = hi - lo;
            let mut k = (span / 40.0).log10().floor() as i32;
            while out.len() < 40 {
                for m in [1.0, 2.0, 5.0] {
                    let step = m * 10f64.powi(k);
                    let n = (span / step).floor() as usize;
                    if n > 40 {
                        continue;
                    }
                    if n < 2 && !out.is_empty() {
                        return out;
                    }
                    let decimals = (-(step.log10().floor() as i32)).max(0) as usize;
                    let first = (lo / step).ceil() as i64;
                    let last = (hi / step).floor() as i64;
                    out.push(
                        (first..=last)
                            .map(|i| (i as f64 * step, decimals))
                            .collect(),
                    );
                }
                k += 1;
            }
        }
        Scale::Log => {
            let sets: [&[f64]; 5] = [
                &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
                &[1.0, 2.0, 3.0, 5.0],
                &[1.0, 2.0, 5.0],
                &[1.0, 3.0],
                &[1.0],
            ];
            let k0 = lo.log10().floor() as i32;
            let k1 = hi.log10().ceil() as i32;
            for set in sets {
                let mut v = Vec::new();
                for k in k0..=k1 {
                    for &m in set {
                        let x = m * 10f64.powi(k);
                        if x >= lo && x <= hi {
                            v.push((x, (-k).max(0) as usize));
                        }
                    }
                }
                out.push(v);
            }
            // Decades further apart than the axis is long: every 10th, 100th ... decade.
            for every in [2, 3, 5, 10] {
                let v: Vec<(f64, usize)> = (k0..=k1)
                    .filter(|k| k.rem_euclid(every) == 0)
                    .map(|k| (10f64.powi(k), (-k).max(0) as usize))
                    .filter(|(x, _)| *x >= lo && *x <= hi)
                    .collect();
                out.push(v);
            }
        }
    }
    out
}

fn minor_grid(scale: Scale, lo: f64, hi: f64) -> Vec<f64> {
    match scale {
        Scale::Linear => Vec::new(),
        Scale::Log => {
            let mut v = Vec::new();
            for k in lo.log10().floor() as i32..=hi.log10().ceil() as i32 {
                for m in 1..10 {
                    let x = m as f64 * 10f64.powi(k);
                    if x >= lo && x <= hi {
                        v.push(x);
                    }
                }
            }
            v
        }
    }
}

fn any_overlap(boxes: &[Rect], gap: i32) -> bool {
    boxes
        .iter()
        .enumerate()
        .any(|(i, a)| boxes[i + 1..].iter().any(|b| a.grow(gap).overlaps(b)))
}

impl Layout {
    /// What a reader needs of any figure, checked on the layout: axis labels present and clear of
    /// the data, tick labels not overlapping (by their measured text extents), a log axis
    /// labelled at least twice per decade it spans, the legend outside the plot area with an entry
    /// per curve, no label over another label, a drawn point or the frame. Empty when all hold.
    pub fn problems(&self, plot: &Plot) -> Vec<String> {
        let mut out = Vec::new();
        if self.x_label.text.is_empty() || self.y_label.text.is_empty() {
            out.push("an axis label is missing".to_string());
        }
        if self.plot_area.overlaps(&self.x_label.rect)
            || self.plot_area.overlaps(&self.y_label.rect)
        {
            out.push("an axis label overlaps the plot area".to_string());
        }
        for (axis, ticks, scale) in [
            ("x", &self.x_ticks, plot.x_scale),
            ("y", &self.y_ticks, plot.y_scale),
        ] {
            if ticks.len() < 2 {
                out.push(format!("{axis} axis: {} tick labels", ticks.len()));
                continue;
            }
            let boxes: Vec<Rect> = ticks.iter().map(|(_, b)| b.rect).collect();
            if any_overlap(&boxes, 0) {
                out.push(format!("{axis} axis: tick labels overlap"));
            }
            if boxes.iter().any(|b| b.overlaps(&self.plot_area)) {
                out.push(format!("{axis} axis: a tick label overlaps the plot area"));
            }
            if scale == Scale::Log {
                let decades = (ticks[ticks.len() - 1].0 / ticks[0].0).log10();
                if (ticks.len() as f64) < 2.0 * decades.max(0.5) {
                    out.push(format!(
                        "{axis} axis: {} labels over {decades:.1} decades",
                        ticks.len()
                    ));
                }
            }
        }
        if self.legend.overlaps(&self.plot_area) {
            out.push("the legend overlaps the plot area".to_string());
        }
        if self.legend_entries.len() != plot.curves.len() {
            out.push("a curve has no legend entry".to_string());
        }
        if self.legend.x1 > self.size.0 as i32 || self.legend.y1 > self.size.1 as i32 {
            out.push("the legend runs off the figure".to_string());
        }
        for (i, a) in self.labels.iter().enumerate() {
            for b in &self.labels[i + 1..] {
                if a.text.rect.overlaps(&b.text.rect) {
                    out.push(format!(
                        "labels {:?} and {:?} overlap",
                        a.text.text, b.text.text
                    ));
                }
            }
            if !self.plot_area.contains(&a.text.rect) {
                out.push(format!("label {:?} leaves the plot area", a.text.text));
            }
            if let Some((_, p)) = self.points.iter().find(|(_, p)| a.text.rect.near(*p, 2)) {
                out.push(format!("label {:?} covers the point at {p:?}", a.text.text));
            }
        }
        out
    }
}

impl Plot {
    fn ranges(&self, path: &Path) -> Result<[(f64, f64); 2], PlotError> {
        let all = || {
            self.curves
                .iter()
                .flat_map(|c| c.points.iter())
                .chain(self.markers.iter().map(|m| &m.at))
        };
        let empty = || PlotError::Empty {
            path: path.to_path_buf(),
        };
        let xr = range(all().map(|p| p.0), self.x_scale).ok_or_else(empty)?;
        let yr = range(all().map(|p| p.1), self.y_scale).ok_or_else(empty)?;
        Ok([xr, yr])
    }

    fn keep(&self, p: (f64, f64)) -> bool {
        p.0.is_finite()
            && p.1.is_finite()
            && (self.x_scale == Scale::Linear || p.0 > 0.0)
            && (self.y_scale == Scale::Linear || p.1 > 0.0)
    }

    /// Places every element of the figure (see [`Layout`]); nothing is drawn.
    pub fn layout(&self) -> Result<Layout, PlotError> {
        ensure_font()?;
        let [(xlo, xhi), (ylo, yhi)] = self.ranges(Path::new("(layout)"))?;
        let (w, h) = (SIZE.0 as i32, SIZE.1 as i32);
        let title_size = measure(&self.title, TITLE_PT);
        let title = TextBox {
            text: self.title.clone(),
            rect: Rect::at((w - title_size.0 as i32) / 2, 8, title_size),
        };
        // Legend: one line per curve, beside the plot area on the right.
        let glyph_w = 28;
        let entry_sizes: Vec<(u32, u32)> = self
            .curves
            .iter()
            .map(|c| measure(&c.label, LEGEND_PT))
            .collect();
        let legend_w = entry_sizes.iter().map(|s| s.0 as i32).max().unwrap_or(0) + glyph_w + 18;
        let line_h = (LEGEND_PT * 1.45) as i32;
        let top = title.rect.y1 + 14;
        let x_axis_label_size = measure(&self.x_label, AXIS_PT);
        let y_axis_label_size = measure(&self.y_label, AXIS_PT);
        let tick_h = measure("0.1", TICK_PT).1 as i32;
        let bottom = h - (8 + x_axis_label_size.1 as i32 + 10 + tick_h + 8);
        let yaxis = Axis {
            scale: self.y_scale,
            lo: ylo,
            hi: yhi,
            p0: bottom as f64,
            p1: top as f64,
        };
        // Y ticks first: their width sets the left edge of the plot area.
        let y_ticks_pick = tick_candidates(self.y_scale, ylo, yhi)
            .into_iter()
            .filter(|set| set.len() >= 2 || self.y_scale == Scale::Log)
            .find(|set| {
                let boxes: Vec<Rect> = set
                    .iter()
                    .map(|&(v, d)| {
                        let s = measure(&tick_text(v, d), TICK_PT);
                        Rect::at(0, yaxis.px(v) - s.1 as i32 / 2, s)
                    })
                    .collect();
                set.len() <= 12 && !any_overlap(&boxes, 3)
            })
            .unwrap_or_default();
        let y_tick_w = y_ticks_pick
            .iter()
            .map(|&(v, d)| measure(&tick_text(v, d), TICK_PT).0 as i32)
            .max()
            .unwrap_or(0);
        let left = 10 + y_axis_label_size.1 as i32 + 10 + y_tick_w + 8;
        let right = w - legend_w - 24;
        let plot_area = Rect {
            x0: left,
            y0: top,
            x1: right,
            y1: bottom,
        };
        let y_ticks: Vec<(f64, TextBox)> = y_ticks_pick
            .iter()
            .map(|&(v, d)| {
                let text = tick_text(v, d);
                let s = measure(&text, TICK_PT);
                let rect = Rect::at(left - 8 - s.0 as i32, yaxis.px(v) - s.1 as i32 / 2, s);
                (v, TextBox { text, rect })
            })
            .collect();
        let xaxis = Axis {
            scale: self.x_scale,
            lo: xlo,
            hi: xhi,
            p0: left as f64,
            p1: right as f64,
        };
        let x_box = |v: f64, d: usize| {
            let text = tick_text(v, d);
            let s = measure(&text, TICK_PT);
            let rect = Rect::at(xaxis.px(v) - s.0 as i32 / 2, bottom + 6, s);
            TextBox { text, rect }
        };
        let x_ticks: Vec<(f64, TextBox)> = tick_candidates(self.x_scale, xlo, xhi)
            .into_iter()
            .filter(|set| set.len() >= 2 || self.x_scale == Scale::Log)
            .map(|set| {
                set.iter()
                    .map(|&(v, d)| (v, x_box(v, d)))
                    .collect::<Vec<_>>()
            })
            .find(|set| {
                let boxes: Vec<Rect> = set.iter().map(|(_, b)| b.rect).collect();
                set.len() <= 16
                    && !any_overlap(&boxes, 8)
                    && boxes.iter().all(|b| b.x0 >= 0 && b.x1 <= w)
            })
            .unwrap_or_default();
        let x_label = TextBox {
            text: self.x_label.clone(),
            rect: Rect::at(
                (left + right - x_axis_label_size.0 as i32) / 2,
                bottom + 6 + tick_h + 10,
                x_axis_label_size,
            ),
        };
        // Turned a quarter: the box is as tall as the text is long.
        let y_label = TextBox {
            text: self.y_label.clone(),
            rect: Rect::at(
                10,
                (top + bottom - y_axis_label_size.0 as i32) / 2,
                (y_axis_label_size.1, y_axis_label_size.0),
            ),
        };
        let legend = Rect {
            x0: right + 16,
            y0: top,
            x1: right + 16 + legend_w,
            y1: top + 8 + line_h * self.curves.len() as i32 + 4,
        };
        let legend_entries = entry_sizes
            .iter()
            .enumerate()
            .map(|(i, s)| LegendEntry {
                curve: i,
                text: TextBox {
                    text: self.curves[i].label.clone(),
                    rect: Rect::at(
                        legend.x0 + 8 + glyph_w,
                        legend.y0 + 8 + line_h * i as i32 + (line_h - s.1 as i32) / 2,
                        *s,
                    ),
                },
            })
            .collect();
        let to_px = |p: (f64, f64)| (xaxis.px(p.0), yaxis.px(p.1));
        let mut points = Vec::new();
        let mut line_points = Vec::new();
        for (i, c) in self.curves.iter().enumerate() {
            for &p in c.points.iter().filter(|&&p| self.keep(p)) {
                if c.markers {
                    points.push((i, to_px(p)));
                } else {
                    line_points.push(to_px(p));
                }
            }
        }
        // Labels: call-outs first, then point labels, each where it covers no label, no tick
        // label and no drawn point, nearest its point first.
        let mut wanted: Vec<(String, (i32, i32), usize)> = self
            .markers
            .iter()
            .filter(|m| self.keep(m.at))
            .map(|m| (m.label.clone(), to_px(m.at), m.color))
            .collect();
        for c in &self.curves {
            for (p, text) in c.points.iter().zip(&c.point_labels) {
                if self.keep(*p) && !text.is_empty() {
                    wanted.push((text.clone(), to_px(*p), c.color));
                }
            }
        }
        let mut taken: Vec<Rect> = Vec::new();
        let mut labels = Vec::new();
        let inner = plot_area.grow(-2);
        for (text, at, color_index) in wanted {
            let s = measure(&text, LABEL_PT);
            let (bw, bh) = (s.0 as i32, s.1 as i32);
            let mut best = None;
            // First clear of lines too, then clear of points and labels only.
            'passes: for avoid_lines in [true, false] {
                for radius in [6, 14, 26, 40, 56, 76, 100, 130, 170, 220] {
                    for k in 0..16 {
                        let a = std::f64::consts::PI * 2.0 * k as f64 / 16.0 - 0.4;
                        let (dx, dy) = (
                            (radius as f64 * a.cos()) as i32,
                            (radius as f64 * a.sin()) as i32,
                        );
                        // The box's corner or edge centre nearest the point sits at the offset.
                        let x0 = if dx > 2 {
                            at.0 + dx
                        } else if dx < -2 {
                            at.0 + dx - bw
                        } else {
                            at.0 - bw / 2
                        };
                        let y0 = if dy > 2 {
                            at.1 + dy
                        } else if dy < -2 {
                            at.1 + dy - bh
                        } else {
                            at.1 - bh / 2
                        };
                        let r = Rect::at(x0, y0, s);
                        if inner.contains(&r)
                            && !taken.iter().any(|t| t.grow(2).overlaps(&r))
                            && !points.iter().any(|(_, p)| r.near(*p, 5))
                            && !r.near(at, 5)
                            && (!avoid_lines || !line_points.iter().any(|p| r.near(*p, 2)))
                        {
                            best = Some((r, radius > 14));
                            break 'passes;
                        }
                    }
                }
            }
            let (rect, leader) = best.unwrap_or((Rect::at(at.0 + 6, at.1 - bh - 6, s), false));
            taken.push(rect);
            labels.push(PointLabel {
                text: TextBox { text, rect },
                point: at,
                color: color_index,
                leader,
            });
        }
        Ok(Layout {
            size: SIZE,
            title,
            plot_area,
            x_ticks,
            y_ticks,
            x_label,
            y_label,
            legend,
            legend_entries,
            points,
            labels,
            minor: (
                minor_grid(self.x_scale, xlo, xhi),
                minor_grid(self.y_scale, ylo, yhi),
            ),
        })
    }

    /// Writes the figure to `path` (`.png` or `.svg`); returns where everything went.
    pub fn write(&self, path: &Path) -> Result<Layout, PlotError> {
        let ext = path.extension().and_then(|e| e.to_str());
        if !matches!(ext, Some("png" | "svg")) {
            return Err(PlotError::UnknownFormat {
                path: path.to_path_buf(),
            });
        }
        ensure_font()?;
        self.ranges(path)?;
        let layout = self.layout()?;
        let draw_err = |e: String| PlotError::Draw {
            path: path.to_path_buf(),
            reason: e,
        };
        match path.extension().and_then(|e| e.to_str()) {
            Some("png") => {
                let root = BitMapBackend::new(path, SIZE).into_drawing_area();
                self.draw(&root, &layout, path)?;
                root.present().map_err(|e| draw_err(e.to_string()))?;
            }
            Some("svg") => {
                let root = SVGBackend::new(path, SIZE).into_drawing_area();
                self.draw(&root, &layout, path)?;
                root.present().map_err(|e| draw_err(e.to_string()))?;
            }
            _ => {
                return Err(PlotError::UnknownFormat {
                    path: path.to_path_buf(),
                })
            }
        }
        Ok(layout)
    }

    /// Writes `stem.png` and `stem.svg` into `dir`; returns both paths and the layout.
    pub fn write_both(&self, dir: &Path, stem: &str) -> Result<([PathBuf; 2], Layout), PlotError> {
        let png = dir.join(format!("{stem}.png"));
        let svg = dir.join(format!("{stem}.svg"));
        let layout = self.write(&png)?;
        self.write(&svg)?;
        Ok(([png, svg], layout))
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        layout: &Layout,
        path: &Path,
    ) -> Result<(), PlotError> {
        let err = |e: String| PlotError::Draw {
            path: path.to_path_buf(),
            reason: e,
        };
        macro_rules! put {
            ($e:expr) => {
                root.draw(&$e).map_err(|e| err(e.to_string()))?
            };
        }
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let [(xlo, xhi), (ylo, yhi)] = self.ranges(path)?;
        let a = layout.plot_area;
        let xaxis = Axis {
            scale: self.x_scale,
            lo: xlo,
            hi: xhi,
            p0: a.x0 as f64,
            p1: a.x1 as f64,
        };
        let yaxis = Axis {
            scale: self.y_scale,
            lo: ylo,
            hi: yhi,
            p0: a.y1 as f64,
            p1: a.y0 as f64,
        };
        let to_px = |p: (f64, f64)| (xaxis.px(p.0), yaxis.px(p.1));
        let text = |t: &TextBox, pt: f64, c: RGBColor| {
            Text::new(
                t.text.clone(),
                (t.rect.x0, t.rect.y0),
                font(pt).color(&c).pos(Pos::new(HPos::Left, VPos::Top)),
            )
        };
        let minor = RGBColor(238, 238, 238);
        let major = RGBColor(205, 205, 205);
        for &v in &layout.minor.0 {
            let x = xaxis.px(v);
            put!(PathElement::new(vec![(x, a.y0), (x, a.y1)], minor));
        }
        for &v in &layout.minor.1 {
            let y = yaxis.px(v);
            put!(PathElement::new(vec![(a.x0, y), (a.x1, y)], minor));
        }
        for (v, t) in &layout.x_ticks {
            let x = xaxis.px(*v);
            put!(PathElement::new(vec![(x, a.y0), (x, a.y1)], major));
            put!(PathElement::new(vec![(x, a.y1), (x, a.y1 + 4)], BLACK));
            put!(text(t, TICK_PT, BLACK));
        }
        for (v, t) in &layout.y_ticks {
            let y = yaxis.px(*v);
            put!(PathElement::new(vec![(a.x0, y), (a.x1, y)], major));
            put!(PathElement::new(vec![(a.x0 - 4, y), (a.x0, y)], BLACK));
            put!(text(t, TICK_PT, BLACK));
        }
        put!(Rectangle::new([(a.x0, a.y0), (a.x1, a.y1)], BLACK));
        put!(text(&layout.title, TITLE_PT, BLACK));
        put!(text(&layout.x_label, AXIS_PT, BLACK));
        let yl = layout.y_label.rect;
        put!(Text::new(
            layout.y_label.text.clone(),
            ((yl.x0 + yl.x1) / 2, (yl.y0 + yl.y1) / 2),
            font(AXIS_PT)
                .transform(FontTransform::Rotate270)
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ));
        for curve in &self.curves {
            let c = color(curve.color);
            let pts: Vec<(i32, i32)> = curve
                .points
                .iter()
                .copied()
                .filter(|&p| self.keep(p))
                .map(to_px)
                .collect();
            if curve.markers {
                for p in pts {
                    put!(Circle::new(p, 3, c.filled()));
                }
            } else {
                let width = if curve.thin { 1 } else { 2 };
                put!(PathElement::new(pts, c.stroke_width(width)));
            }
        }
        for m in &self.markers {
            if self.keep(m.at) {
                put!(Cross::new(to_px(m.at), 6, color(m.color).stroke_width(2)));
            }
        }
        for l in &layout.labels {
            let c = color(l.color);
            if l.leader {
                let r = l.text.rect;
                let end = (
                    l.point.0.clamp(r.x0, r.x1 - 1),
                    l.point.1.clamp(r.y0, r.y1 - 1),
                );
                put!(PathElement::new(vec![l.point, end], c.stroke_width(1)));
            }
            put!(text(&l.text, LABEL_PT, c));
        }
        let g = layout.legend;
        put!(Rectangle::new([(g.x0, g.y0), (g.x1, g.y1)], BLACK));
        for e in &layout.legend_entries {
            let curve = &self.curves[e.curve];
            let c = color(curve.color);
            let y = (e.text.rect.y0 + e.text.rect.y1) / 2;
            let x = g.x0 + 8;
            if curve.markers {
                put!(Circle::new((x + 12, y), 3, c.filled()));
            } else {
                let width = if curve.thin { 1 } else { 2 };
                put!(PathElement::new(
                    vec![(x, y), (x + 24, y)],
                    c.stroke_width(width)
                ));
            }
            put!(text(&e.text, LEGEND_PT, BLACK));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_layout(plot: &Plot, l: &Layout) {
        let problems = l.problems(plot);
        assert!(problems.is_empty(), "{}: {problems:#?}", plot.title);
    }

    #[test]
    fn writes_png_and_svg_on_both_scales() {
        let dir = tempfile::tempdir().unwrap();
        let pts: Vec<(f64, f64)> = (1..200)
            .map(|i| (i as f64 * 0.1, 1.0 / (1.0 + (i as f64 * 0.1 - 1.0).powi(2))))
            .collect();
        for (k, (xs, ys)) in [(Scale::Linear, Scale::Linear), (Scale::Log, Scale::Log)]
            .into_iter()
            .enumerate()
        {
            let plot = Plot {
                title: "test".into(),
                x_label: "f [Hz]".into(),
                y_label: "gain [m/m]".into(),
                x_scale: xs,
                y_scale: ys,
                curves: vec![
                    Curve::line("analytic", pts.clone(), 0),
                    Curve::markers("measured", pts.iter().step_by(10).copied().collect(), 1)
                        .with_point_labels((0..20).map(|i| format!("p{i}")).collect()),
                ],
                markers: vec![Marker {
                    at: (1.0, 1.0),
                    label: "peak".into(),
                    color: 1,
                }],
            };
            let ([png, svg], layout) = plot.write_both(dir.path(), &format!("p{k}")).unwrap();
            check_layout(&plot, &layout);
            let png_bytes = std::fs::read(&png).unwrap();
            assert!(png_bytes.starts_with(b"\x89PNG"));
            let svg_text = std::fs::read_to_string(&svg).unwrap();
            assert!(svg_text.contains("<svg") && svg_text.contains("analytic"));
        }
        let bad = Plot {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            x_scale: Scale::Log,
            y_scale: Scale::Log,
            curves: vec![],
            markers: vec![],
        };
        assert!(matches!(
            bad.write(&dir.path().join("x.svg")),
            Err(PlotError::Empty { .. })
        ));
        assert!(matches!(
            bad.write(&dir.path().join("x.pdf")),
            Err(PlotError::UnknownFormat { .. })
        ));
    }

    /// A log axis over less than two decades is labelled between the decades (the issue's
    /// start-up plot had only 0.01 and 0.02).
    #[test]
    fn a_short_log_axis_is_labelled_between_decades() {
        let plot = Plot {
            title: "t".into(),
            x_label: "travel [m]".into(),
            y_label: "acc [m/s^2]".into(),
            x_scale: Scale::Log,
            y_scale: Scale::Linear,
            curves: vec![Curve::markers("m", vec![(0.0013, 0.4), (0.019, 1.2)], 0)],
            markers: vec![],
        };
        let l = plot.layout().unwrap();
        check_layout(&plot, &l);
        assert!(l.x_ticks.len() >= 5, "{:?}", l.x_ticks);
    }
}
