//! Where everything of a figure goes, in pixels, placed before anything is drawn: text measured
//! with the font, ticks whose labels never overlap, the legend beside the plot area, and labels
//! of points and call-outs put where they cover nothing else.

use std::path::Path;

use plotters::prelude::*;

use super::{ensure_font, range, Plot, PlotError, Scale};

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
    pub(super) fn at(x0: i32, y0: i32, (w, h): (u32, u32)) -> Self {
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
    pub(super) fn grow(&self, by: i32) -> Rect {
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
pub(super) struct Axis {
    pub(super) scale: Scale,
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) p0: f64,
    pub(super) p1: f64,
}

impl Axis {
    pub(super) fn t(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Linear => v,
            Scale::Log => v.ln(),
        }
    }
    pub(super) fn px(&self, v: f64) -> i32 {
        let (a, b) = (self.t(self.lo), self.t(self.hi));
        (self.p0 + (self.t(v) - a) / (b - a) * (self.p1 - self.p0)).round() as i32
    }
}

pub(super) const TITLE_PT: f64 = 20.0;
pub(super) const TICK_PT: f64 = 13.0;
pub(super) const AXIS_PT: f64 = 15.0;
pub(super) const LEGEND_PT: f64 = 13.0;
pub(super) const LABEL_PT: f64 = 12.0;
pub(super) const SIZE: (u32, u32) = (1150, 640);

pub(super) fn font(pt: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::SansSerif, pt, FontStyle::Normal)
}

pub(super) fn measure(text: &str, pt: f64) -> (u32, u32) {
    font(pt)
        .box_size(text)
        .unwrap_or((text.len() as u32 * 7, pt as u32))
}

/// Text of a tick value: as many decimals as the step between ticks needs.
pub(super) fn tick_text(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    if text.starts_with('-') && text.trim_start_matches(['-', '0', '.']).is_empty() {
        text[1..].to_string()
    } else {
        text
    }
}

/// Candidate tick sets, densest first: (values, decimals of each).
pub(super) fn tick_candidates(scale: Scale, lo: f64, hi: f64) -> Vec<Vec<(f64, usize)>> {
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

pub(super) fn minor_grid(scale: Scale, lo: f64, hi: f64) -> Vec<f64> {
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

pub(super) fn any_overlap(boxes: &[Rect], gap: i32) -> bool {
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
    pub(super) fn ranges(&self, path: &Path) -> Result<[(f64, f64); 2], PlotError> {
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

    pub(super) fn keep(&self, p: (f64, f64)) -> bool {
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
}
