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

mod layout;

use layout::{font, Axis, AXIS_PT, LABEL_PT, LEGEND_PT, SIZE, TICK_PT, TITLE_PT};
pub use layout::{Layout, LegendEntry, PointLabel, Rect, TextBox};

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

/// Writes 8-bit RGB pixels, row by row from the top, as a PNG file.
fn write_png(path: &Path, (width_px, height_px): (u32, u32), rgb: &[u8]) -> Result<(), String> {
    // Encoded in memory, then written at once: every error of the write is seen.
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width_px, height_px);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(rgb).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    std::fs::write(path, bytes).map_err(|e| e.to_string())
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

impl Plot {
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
                // Drawn into memory and encoded with the png crate: plotters' own file writer
                // is the `image` crate with JPEG and BMP codecs this program never uses.
                let (width_px, height_px) = SIZE;
                let mut rgb = vec![0u8; width_px as usize * height_px as usize * 3];
                {
                    let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
                    self.draw(&root, &layout, path)?;
                    root.present().map_err(|e| draw_err(e.to_string()))?;
                }
                write_png(path, SIZE, &rgb).map_err(draw_err)?;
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
