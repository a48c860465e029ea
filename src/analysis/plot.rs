//! Line and marker plots as PNG and SVG (plotters), in the style of the paper's figures: gain
//! against frequency with the analytic curve drawn in, on linear or logarithmic axes, and
//! section 4.4's sprung-mass acceleration against suspension travel.
//!
//! Text is drawn with DejaVu Sans, read once from the system's fonts (Debian's
//! `fonts-dejavu-core`); [`PlotError::NoFont`] names the files looked for when it is missing.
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
    /// Dashed line (drawn as a thinner line; plotters has no dash for series).
    pub thin: bool,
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
        }
    }
    /// Markers only.
    pub fn markers(label: &str, points: Vec<(f64, f64)>, color: usize) -> Self {
        Self {
            label: label.into(),
            points,
            color,
            markers: true,
            thin: false,
        }
    }
    /// A thin line.
    pub fn thin(label: &str, points: Vec<(f64, f64)>, color: usize) -> Self {
        Self {
            label: label.into(),
            points,
            color,
            markers: false,
            thin: true,
        }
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
                0.04 * (hi - lo)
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
    /// Writes the figure to `path` (`.png`, 900x600 pixels, or `.svg`).
    pub fn write(&self, path: &Path) -> Result<(), PlotError> {
        ensure_font()?;
        let draw_err = |e: String| PlotError::Draw {
            path: path.to_path_buf(),
            reason: e,
        };
        let size = (900u32, 600u32);
        match path.extension().and_then(|e| e.to_str()) {
            Some("png") => {
                let root = BitMapBackend::new(path, size).into_drawing_area();
                self.draw(&root, path)?;
                root.present().map_err(|e| draw_err(e.to_string()))
            }
            Some("svg") => {
                let root = SVGBackend::new(path, size).into_drawing_area();
                self.draw(&root, path)?;
                root.present().map_err(|e| draw_err(e.to_string()))
            }
            _ => Err(PlotError::UnknownFormat {
                path: path.to_path_buf(),
            }),
        }
    }

    /// Writes `stem.png` and `stem.svg` into `dir`; returns both paths.
    pub fn write_both(&self, dir: &Path, stem: &str) -> Result<[PathBuf; 2], PlotError> {
        let png = dir.join(format!("{stem}.png"));
        let svg = dir.join(format!("{stem}.svg"));
        self.write(&png)?;
        self.write(&svg)?;
        Ok([png, svg])
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        path: &Path,
    ) -> Result<(), PlotError> {
        let err = |e: String| PlotError::Draw {
            path: path.to_path_buf(),
            reason: e,
        };
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let all = || {
            self.curves
                .iter()
                .flat_map(|c| c.points.iter())
                .chain(self.markers.iter().map(|m| &m.at))
        };
        let xr = range(all().map(|p| p.0), self.x_scale).ok_or_else(|| PlotError::Empty {
            path: path.to_path_buf(),
        })?;
        let yr = range(all().map(|p| p.1), self.y_scale).ok_or_else(|| PlotError::Empty {
            path: path.to_path_buf(),
        })?;
        let mut builder = ChartBuilder::on(root);
        builder
            .caption(&self.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70);
        macro_rules! finish {
            ($chart:expr) => {{
                let mut chart = $chart.map_err(|e| err(e.to_string()))?;
                chart
                    .configure_mesh()
                    .x_desc(self.x_label.as_str())
                    .y_desc(self.y_label.as_str())
                    .label_style(("sans-serif", 13))
                    .axis_desc_style(("sans-serif", 15))
                    .light_line_style(RGBColor(235, 235, 235))
                    .draw()
                    .map_err(|e| err(e.to_string()))?;
                let keep = |p: &&(f64, f64)| {
                    p.0.is_finite()
                        && p.1.is_finite()
                        && (self.x_scale == Scale::Linear || p.0 > 0.0)
                        && (self.y_scale == Scale::Linear || p.1 > 0.0)
                };
                for curve in &self.curves {
                    let c = color(curve.color);
                    let pts: Vec<(f64, f64)> = curve.points.iter().filter(keep).copied().collect();
                    if curve.markers {
                        chart
                            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                            .map_err(|e| err(e.to_string()))?
                            .label(curve.label.as_str())
                            .legend(move |(x, y)| Circle::new((x + 10, y), 3, c.filled()));
                    } else {
                        let width = if curve.thin { 1 } else { 2 };
                        chart
                            .draw_series(LineSeries::new(pts, c.stroke_width(width)))
                            .map_err(|e| err(e.to_string()))?
                            .label(curve.label.as_str())
                            .legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(width))
                            });
                    }
                }
                for m in &self.markers {
                    if !keep(&&m.at) {
                        continue;
                    }
                    let c = color(m.color);
                    chart
                        .draw_series(std::iter::once(Cross::new(m.at, 7, c.stroke_width(2))))
                        .map_err(|e| err(e.to_string()))?;
                    chart
                        .draw_series(std::iter::once(Text::new(
                            m.label.clone(),
                            m.at,
                            ("sans-serif", 12).into_font().color(&c),
                        )))
                        .map_err(|e| err(e.to_string()))?;
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 13))
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(|e| err(e.to_string()))?;
            }};
        }
        match (self.x_scale, self.y_scale) {
            (Scale::Linear, Scale::Linear) => {
                finish!(builder.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1))
            }
            (Scale::Log, Scale::Linear) => {
                finish!(builder.build_cartesian_2d((xr.0..xr.1).log_scale(), yr.0..yr.1))
            }
            (Scale::Linear, Scale::Log) => {
                finish!(builder.build_cartesian_2d(xr.0..xr.1, (yr.0..yr.1).log_scale()))
            }
            (Scale::Log, Scale::Log) => finish!(
                builder.build_cartesian_2d((xr.0..xr.1).log_scale(), (yr.0..yr.1).log_scale())
            ),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
                    Curve::markers("measured", pts.iter().step_by(10).copied().collect(), 1),
                ],
                markers: vec![Marker {
                    at: (1.0, 1.0),
                    label: "peak".into(),
                    color: 1,
                }],
            };
            let [png, svg] = plot.write_both(dir.path(), &format!("p{k}")).unwrap();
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
}
