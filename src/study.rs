//! The paper's section 4 as one reproducible run: every case simulated as a batch run (cases on
//! all cores), recorded to MCAP, analysed back from the recordings with [`crate::analysis::gain`],
//! plotted, and judged against the paper's conclusions in a Markdown report.
//!
//! - 4.1: the base case's gain, 0.2 to 25 Hz, and its peaks;
//! - 4.2: natural frequencies 1 to 2 Hz, and the paper's "mean square acceleration" (gain squared
//!   times the peak road acceleration) beside the true RMS acceleration;
//! - 4.3: damping 10 to 200 % of critical;
//! - 4.4: sprung-mass acceleration against suspension travel as the damping varies, stiffness
//!   ratios 5 and 20, road 0.02 sin(3.14 t), in steady state and including the start-up from rest.
//!
//! Every extremum the report states is located on the closed form ([`crate::model`]'s
//! frequency response: a dense logarithmic scan brackets it, golden-section search refines it to
//! the limit of f64), and that very frequency is one of the recorded ones, so the value measured
//! from the recording stands beside the exact one with its error. Verdicts are taken on the exact
//! values; where the measured values are too coarse to tell the difference a verdict rests on,
//! the report says so. The one extremum with no closed form, the start-up optimum of 4.4, is
//! refined by golden-section search over simulated runs from rest.
//!
//! Grid (kept small so the study runs in CI in seconds): 24 log-spaced frequencies from 0.2 to
//! 25 Hz written to 3 significant digits, 1 Hz, and each case's exact extrema; each frequency
//! from rest, settled until the slowest mode decayed by 1e-8, then 4 whole cycles; step 1 ms,
//! exact integrator. The recordings are analysed and then removed unless asked to be kept
//! (together about 650 MB).

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::analysis::gain::{self, Analysis, Options};
use crate::analysis::plot::{Curve, Layout, Marker, Plot, Scale};
use crate::model::{
    frequency_response, golden_section_max, peak_kind, Integrator, Modes, Output, Params, PeakKind,
};
use crate::record::Recording;
use crate::sim::{self, Settle, SineRun};

/// The road amplitude of every case [m] (the paper's 0.02 sin(w t)).
pub const ROAD_AMPLITUDE_M: f64 = 0.02;
/// Section 4.4's road frequency: 3.14 rad/s [Hz].
#[allow(clippy::approx_constant)] // the paper's 3.14 rad/s, not pi
pub const SECTION_4_4_FREQUENCY_HZ: f64 = 3.14 / (2.0 * PI);
/// Section 4.2's natural frequencies [Hz].
pub const NATURAL_FREQUENCIES_HZ: [f64; 6] = [1.0, 1.16, 1.25, 1.5, 1.75, 2.0];
/// Section 4.3's damping ratios.
pub const DAMPING_RATIOS: [f64; 5] = [0.1, 0.2, 0.4, 1.0, 2.0];
/// Section 4.4's damping ratios (the curve's parameter).
pub const SECTION_4_4_DAMPING_RATIOS: [f64; 12] =
    [0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0];
/// The frequency the paper's 4.3 judges "at resonance": the natural frequency of its cases [Hz].
pub const SECTION_4_3_RESONANCE_HZ: f64 = 1.0;
/// Lowest and highest frequency of the response grid [Hz].
pub const GRID_HZ: (f64, f64) = (0.2, 25.0);

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The output folder could not be made.
    #[error("cannot create the output folder {path}: {source}")]
    Folder {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A recording failed.
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
    /// A simulation failed.
    #[error(transparent)]
    Sim(#[from] sim::SimError),
    /// A recorded batch run failed.
    #[error(transparent)]
    Batch(#[from] crate::batch::BatchError),
    /// A model parameter was invalid.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// An analysis failed.
    #[error("{path}: {source}")]
    Gain {
        /// The recording.
        path: PathBuf,
        /// Why.
        source: gain::GainError,
    },
    /// A plot failed.
    #[error(transparent)]
    Plot(#[from] crate::analysis::plot::PlotError),
    /// Writing the report failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// How the study runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StudyOptions {
    /// Keep every case's MCAP recording (about 650 MB in all); by default each is removed once
    /// analysed.
    pub keep_recordings: bool,
}

/// One frequency-response case.
#[derive(Debug, Clone)]
struct Case {
    name: String,
    label: String,
    params: Params,
}

/// One extremum located on the closed form, with the value measured from the recording at the
/// same frequency.
#[derive(Debug, Clone, Copy)]
struct Located {
    kind: PeakKind,
    frequency_hz: f64,
    exact: f64,
    measured: Option<f64>,
}

impl Located {
    fn error(&self) -> Option<f64> {
        self.measured.map(|m| (m - self.exact) / self.exact)
    }
    fn json(&self, unit_key: &str) -> Value {
        json!({
            "kind": self.kind.name(),
            "frequency_hz": self.frequency_hz,
            format!("exact_{unit_key}"): self.exact,
            format!("measured_{unit_key}"): self.measured,
            "relative_error": self.error(),
        })
    }
    /// "1.2345 at 0.9712 Hz (measured 1.2345, error 1.2e-7)".
    fn cell(&self, decimals: usize) -> String {
        let measured = match (self.measured, self.error()) {
            (Some(m), Some(e)) => format!("measured {m:.decimals$}, error {e:.1e}"),
            _ => "not measured".into(),
        };
        format!(
            "{:.decimals$} at {:.4} Hz ({measured})",
            self.exact, self.frequency_hz
        )
    }
}

/// A 4.2 case: its parameters and the located maxima of its gain, paper's MSA and RMS y2''.
type Row42 = (Params, Vec<Located>, Vec<Located>, Vec<Located>);

struct CaseResult {
    case: Case,
    file: PathBuf,
    analysis: Analysis,
}

/// The paper's "mean square acceleration": gain^2 times the peak road acceleration A w^2
/// [m/s^2].
fn paper_msa(f_hz: f64, gain: f64) -> f64 {
    gain * gain * ROAD_AMPLITUDE_M * (2.0 * PI * f_hz).powi(2)
}

/// The true RMS of y2'' under the road A sin(w t), from the acceleration gain [m/s^2].
fn rms_acceleration(acceleration_gain: f64) -> f64 {
    acceleration_gain * ROAD_AMPLITUDE_M / 2f64.sqrt()
}

/// The exact curves whose extrema the report states, as functions of frequency.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Quantity {
    /// y2/r [m/m].
    Gain,
    /// The paper's mean square acceleration [m/s^2].
    PaperMsa,
    /// RMS y2'' [m/s^2].
    RmsAcceleration,
}

impl Quantity {
    fn exact(self, p: &Params, f_hz: f64) -> f64 {
        match self {
            Quantity::Gain => frequency_response(p, Output::SprungDisplacement, f_hz).norm(),
            Quantity::PaperMsa => paper_msa(
                f_hz,
                frequency_response(p, Output::SprungDisplacement, f_hz).norm(),
            ),
            Quantity::RmsAcceleration => {
                rms_acceleration(frequency_response(p, Output::SprungAcceleration, f_hz).norm())
            }
        }
    }
    /// From the recording's estimates at exactly `f_hz`.
    fn measured(self, a: &Analysis, f_hz: f64) -> Option<f64> {
        match self {
            Quantity::Gain => measured_gain(a, Output::SprungDisplacement, f_hz),
            Quantity::PaperMsa => {
                measured_gain(a, Output::SprungDisplacement, f_hz).map(|g| paper_msa(f_hz, g))
            }
            Quantity::RmsAcceleration => {
                measured_gain(a, Output::SprungAcceleration, f_hz).map(rms_acceleration)
            }
        }
    }
}

/// The local maxima of `q` over the grid's range: a 4000-point log scan brackets each, golden
/// section refines it; each named by its mode.
fn exact_maxima(p: &Params, q: Quantity) -> Vec<(PeakKind, f64)> {
    let value = |f: f64| q.exact(p, f);
    let (lo, hi) = GRID_HZ;
    let n = 4000;
    let grid: Vec<f64> = (0..=n)
        .map(|i| lo * (hi / lo).powf(i as f64 / n as f64))
        .collect();
    let v: Vec<f64> = grid.iter().map(|&f| value(f)).collect();
    let modes = Modes::of(p);
    (1..n)
        .filter(|&i| v[i] > v[i - 1] && v[i] >= v[i + 1])
        .map(|i| {
            let f = golden_section_max(&value, grid[i - 1], grid[i + 1]);
            (peak_kind(&modes, f), f)
        })
        .collect()
}

fn measured_gain(a: &Analysis, output: Output, f_hz: f64) -> Option<f64> {
    a.estimates(output)
        .iter()
        .find(|e| (e.frequency_hz - f_hz).abs() <= 1e-9 * f_hz)
        .map(|e| e.gain)
}

fn locate(p: &Params, a: &Analysis, q: Quantity) -> Vec<Located> {
    exact_maxima(p, q)
        .into_iter()
        .map(|(kind, f)| Located {
            kind,
            frequency_hz: f,
            exact: q.exact(p, f),
            measured: q.measured(a, f),
        })
        .collect()
}

/// A frequency written to 3 significant digits, as a decimal number (0.249, not 0.2490...01).
fn three_digits(f: f64) -> f64 {
    let decimals = (2 - f.log10().floor() as i32).max(0) as usize;
    format!("{f:.decimals$}").parse().unwrap_or(f)
}

/// A case's frequencies: 24 log-spaced from 0.2 to 25 Hz (3 digits), 1 Hz, and every extremum
/// the report states, exactly where the closed form has it.
fn grid(params: &Params) -> Vec<f64> {
    let n = 24;
    let (lo, hi) = GRID_HZ;
    let mut exact: Vec<f64> = vec![SECTION_4_3_RESONANCE_HZ];
    for q in [
        Quantity::Gain,
        Quantity::PaperMsa,
        Quantity::RmsAcceleration,
    ] {
        exact.extend(exact_maxima(params, q).into_iter().map(|(_, f)| f));
    }
    let mut f: Vec<f64> = (0..n)
        .map(|i| three_digits(lo * (hi / lo).powf(i as f64 / (n - 1) as f64)))
        .collect();
    f.extend(exact);
    f.sort_by(f64::total_cmp);
    f.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * *b);
    f
}

fn params_json(p: &Params) -> Value {
    json!({
        "sprung_mass_kg": p.sprung_mass_kg(),
        "unsprung_mass_kg": p.unsprung_mass_kg(),
        "suspension_stiffness_n_per_m": p.suspension_stiffness_n_per_m(),
        "suspension_damping_n_s_per_m": p.suspension_damping_n_s_per_m(),
        "tire_stiffness_n_per_m": p.tire_stiffness_n_per_m(),
        "natural_frequency_hz": p.natural_frequency_hz(),
        "damping_ratio": p.damping_ratio(),
        "ride_rate_n_per_m": p.ride_rate_n_per_m(),
        "stiffness_ratio": p.stiffness_ratio(),
    })
}

/// Records a stepped sine, each frequency from rest, in the batch layout (the same as
/// `quarter-car simulate --out`): states, the parameter set, and a `quarter_car` metadata
/// record with the road and the segment list.
pub fn record_stepped_sine(
    path: &Path,
    params: &Params,
    frequencies_hz: &[f64],
    cycles: u32,
    dt_s: f64,
) -> Result<u64, StudyError> {
    let template = SineRun {
        amplitude_m: ROAD_AMPLITUDE_M,
        frequency_hz: 1.0,
        dt_s,
        integrator: Integrator::Exact,
        settle: Settle::Auto,
        cycles,
    };
    // The study's folder is its own output: a rerun replaces what the last one wrote.
    let results = crate::batch::record_sweep(
        crate::batch::OutFile {
            path,
            overwrite: crate::record::Overwrite::Replace,
        },
        "study",
        params,
        &crate::model::SuspensionMode::Passive,
        &template,
        frequencies_hz,
        "auto",
    )?;
    Ok(results.iter().map(|r| r.steps).sum())
}

fn analyse_file(path: &Path) -> Result<Analysis, StudyError> {
    let recording = Recording::open(path)?;
    let input = gain::load(&recording, None)?;
    gain::analyze(&input, &Options::default()).map_err(|source| StudyError::Gain {
        path: path.to_path_buf(),
        source,
    })
}

fn verdict(holds: bool) -> &'static str {
    if holds {
        "**holds**"
    } else {
        "**does not hold**"
    }
}

fn not_applicable(reason: &str) -> String {
    format!("**not applicable**: {reason}")
}

fn join(v: &[f64], decimals: usize, sep: &str) -> String {
    v.iter()
        .map(|x| format!("{x:.decimals$}"))
        .collect::<Vec<_>>()
        .join(sep)
}

fn strictly_increasing(v: &[f64]) -> bool {
    v.windows(2).all(|w| w[1] > w[0])
}

/// Whether the recordings resolve what a verdict rests on, and in words.
struct Res {
    resolved: bool,
    text: String,
}

impl std::fmt::Display for Res {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// The verdict on `holds` (taken on the exact values), or "cannot judge" when the recordings are
/// too coarse to bear it out.
fn judge(holds: bool, res: &Res) -> Verdict {
    if res.resolved {
        Verdict::Holds(holds)
    } else {
        Verdict::CannotJudge(format!(
            "{}; on the closed form it {}",
            res.text,
            if holds { "holds" } else { "does not hold" }
        ))
    }
}

/// Whether the measured values bear out an ordering judged on the exact ones: the largest
/// measurement error against the smallest difference the ordering rests on.
fn resolution(exact: &[f64], measured: &[Option<f64>]) -> Res {
    let Some(m): Option<Vec<f64>> = measured.iter().copied().collect() else {
        return Res {
            resolved: true,
            text: "some values do not exist on the closed form (no local maximum), so were not measured: judged on the exact values".into(),
        };
    };
    let worst = exact
        .iter()
        .zip(&m)
        .map(|(x, y)| (y - x).abs())
        .fold(0.0, f64::max);
    let gap = exact
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(f64::INFINITY, f64::min);
    let same = exact
        .windows(2)
        .zip(m.windows(2))
        .all(|(x, y)| (x[1] > x[0]) == (y[1] > y[0]));
    if gap > 2.0 * worst && same {
        Res {
            resolved: true,
            text: format!(
                "the measured values, within {worst:.1e} of the exact ones, show the same order"
            ),
        }
    } else {
        Res {
            resolved: false,
            text: format!("the recordings, within {worst:.1e} of the exact values, are too coarse to tell differences of {gap:.1e} apart"),
        }
    }
}

fn write(path: &Path, text: &str) -> Result<(), StudyError> {
    std::fs::write(path, text).map_err(|source| StudyError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Section 4.4's parameter set: stiffness ratio Kw/Ks and damping ratio C / sqrt(4 Ks m2).
fn params_4_4(ratio: f64, zeta: f64) -> Result<Params, StudyError> {
    let ks = 190_000.0 / ratio;
    Ok(Params::new(
        290.0,
        59.0,
        ks,
        zeta * (4.0 * ks * 290.0).sqrt(),
        190_000.0,
    )?)
}

/// Steady amplitudes under 4.4's road: (y2'' [m/s^2], y2 - y1 [m]), in closed form.
fn steady_4_4(p: &Params) -> (f64, f64) {
    let f = SECTION_4_4_FREQUENCY_HZ;
    (
        ROAD_AMPLITUDE_M * frequency_response(p, Output::SprungAcceleration, f).norm(),
        ROAD_AMPLITUDE_M * frequency_response(p, Output::SuspensionTravel, f).norm(),
    )
}

/// The largest |y2''| and |y2 - y1| of a run from rest under 4.4's road, as recorded.
fn startup_4_4(p: &Params, dt_s: f64, cycles: u32) -> Result<(f64, f64), StudyError> {
    let (mut acc, mut travel) = (0.0f64, 0.0f64);
    sim::run_sine(
        p,
        &crate::model::SuspensionMode::Passive,
        &SineRun {
            amplitude_m: ROAD_AMPLITUDE_M,
            frequency_hz: SECTION_4_4_FREQUENCY_HZ,
            dt_s,
            integrator: Integrator::Exact,
            settle: Settle::Auto,
            cycles,
        },
        |_, _, o| {
            acc = acc.max(o.sprung_acceleration_m_per_s2.abs());
            travel = travel.max(o.suspension_travel_m.abs());
        },
    )?;
    Ok((acc, travel))
}

/// The damping ratio in [lo, hi] that minimises `value` (a log scan of 600 points brackets it,
/// golden section refines it); `None` when the least value is at an end of the range.
fn minimise_over_damping(value: &dyn Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> Option<f64> {
    let z: Vec<f64> = (0..=n)
        .map(|i| lo * (hi / lo).powf(i as f64 / n as f64))
        .collect();
    let v: Vec<f64> = z.iter().map(|&x| value(x)).collect();
    let i = (0..=n).min_by(|&a, &b| v[a].total_cmp(&v[b]))?;
    if i == 0 || i == n {
        return None;
    }
    let x = golden_section_max(&|t: f64| -value(t.exp()), z[i - 1].ln(), z[i + 1].ln());
    Some(x.exp())
}

/// Progress of a study: (work done, total work), in simulated steps.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// The study's numbers, as `study --json` prints them.
pub fn run(out: &Path, options: &StudyOptions, progress: Progress) -> Result<Value, StudyError> {
    use rayon::prelude::*;
    std::fs::create_dir_all(out).map_err(|source| StudyError::Folder {
        path: out.to_path_buf(),
        source,
    })?;
    let started = std::time::Instant::now();
    let design = |fn_hz: f64, zeta: f64| Params::from_design(290.0, 59.0, 190_000.0, fn_hz, zeta);
    let mut cases = Vec::new();
    for &f in &NATURAL_FREQUENCIES_HZ {
        cases.push(Case {
            name: format!("4_2_fn_{f:.2}hz"),
            label: format!("fn = {f} Hz"),
            params: design(f, 0.2)?,
        });
    }
    let base = Params::paper_base_case();
    let ks = base.suspension_stiffness_n_per_m();
    for &z in &DAMPING_RATIOS {
        let c = z * (4.0 * ks * 290.0).sqrt();
        cases.push(Case {
            name: format!("4_3_damping_{:03.0}pct", z * 100.0),
            label: format!("{:.0} % damping", z * 100.0),
            params: Params::new(290.0, 59.0, ks, c, 190_000.0)?,
        });
    }
    let dt_s = 1e-3;
    let cycles = 4;
    let mut runs_4_4 = Vec::new();
    for ratio in [5.0f64, 20.0] {
        for &z in &SECTION_4_4_DAMPING_RATIOS {
            runs_4_4.push((ratio, z, params_4_4(ratio, z)?));
        }
    }
    let grids: Vec<Vec<f64>> = cases.iter().map(|c| grid(&c.params)).collect();
    let steps_of = |p: &Params, freqs: &[f64]| -> u64 {
        freqs
            .iter()
            .map(|&f| {
                sim::plan_sine(
                    p,
                    &SineRun {
                        amplitude_m: ROAD_AMPLITUDE_M,
                        frequency_hz: f,
                        dt_s,
                        integrator: Integrator::Exact,
                        settle: Settle::Auto,
                        cycles,
                    },
                )
                .map(|x| x.total_steps)
                .unwrap_or(0)
            })
            .sum()
    };
    let total: u64 = cases
        .iter()
        .zip(&grids)
        .map(|(c, g)| steps_of(&c.params, g))
        .sum::<u64>()
        + runs_4_4
            .iter()
            .map(|(_, _, p)| steps_of(p, &[SECTION_4_4_FREQUENCY_HZ]))
            .sum::<u64>();
    let done = std::sync::atomic::AtomicU64::new(0);
    let tick = |n: u64| {
        let d = done.fetch_add(n, std::sync::atomic::Ordering::Relaxed) + n;
        progress(d, total);
    };
    progress(0, total);
    let recorded_bytes = std::sync::atomic::AtomicU64::new(0);
    let finish_file = |file: &Path| -> Result<(), StudyError> {
        let size = std::fs::metadata(file).map(|m| m.len()).unwrap_or(0);
        recorded_bytes.fetch_add(size, std::sync::atomic::Ordering::Relaxed);
        if !options.keep_recordings {
            std::fs::remove_file(file).map_err(|source| StudyError::Io {
                path: file.to_path_buf(),
                source,
            })?;
        }
        Ok(())
    };
    let results: Vec<CaseResult> = cases
        .par_iter()
        .zip(&grids)
        .map(|(case, freqs)| {
            let file = out.join(format!("{}.mcap", case.name));
            let steps = record_stepped_sine(&file, &case.params, freqs, cycles, dt_s)?;
            let analysis = analyse_file(&file)?;
            finish_file(&file)?;
            tick(steps);
            Ok(CaseResult {
                case: case.clone(),
                file,
                analysis,
            })
        })
        .collect::<Result<_, StudyError>>()?;
    // 4.4: steady state from the analysis of each recording, start-up from the recorded series.
    let rows_4_4: Vec<Value> = runs_4_4
        .par_iter()
        .map(|&(ratio, z, p)| {
            let file = out.join(format!(
                "4_4_ratio_{ratio:.0}_damping_{:03.0}pct.mcap",
                z * 100.0
            ));
            let steps = record_stepped_sine(&file, &p, &[SECTION_4_4_FREQUENCY_HZ], cycles, dt_s)?;
            let analysis = analyse_file(&file)?;
            let recording = Recording::open(&file)?;
            let (_, s) = recording.states(None)?;
            drop(recording);
            finish_file(&file)?;
            tick(steps);
            let seg = &analysis.segments[0];
            let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let (exact_acc, exact_travel) = steady_4_4(&p);
            Ok(json!({
                "stiffness_ratio": ratio,
                "damping_ratio": z,
                "suspension_damping_n_s_per_m": p.suspension_damping_n_s_per_m(),
                "steady_acceleration_amplitude_m_per_s2": seg.estimates[4].gain * ROAD_AMPLITUDE_M,
                "steady_travel_amplitude_m": seg.estimates[2].gain * ROAD_AMPLITUDE_M,
                "exact_acceleration_amplitude_m_per_s2": exact_acc,
                "exact_travel_amplitude_m": exact_travel,
                "startup_max_acceleration_m_per_s2": max_abs(&s.sprung_acceleration_m_per_s2),
                "startup_max_travel_m": max_abs(&s.suspension_travel_m),
                "file": file.file_name().map(|f| f.to_string_lossy().to_string()),
            }))
        })
        .collect::<Result<_, StudyError>>()?;
    let wall_s = started.elapsed().as_secs_f64();
    let recorded = recorded_bytes.load(std::sync::atomic::Ordering::Relaxed);
    report(
        out,
        &results,
        &rows_4_4,
        Run {
            wall_s,
            total_steps: total,
            recorded_bytes: recorded,
            kept: options.keep_recordings,
            dt_s,
            cycles,
        },
    )
}

struct Run {
    wall_s: f64,
    total_steps: u64,
    recorded_bytes: u64,
    kept: bool,
    dt_s: f64,
    cycles: u32,
}

/// Draws a plot into `out` and notes any layout problem it has.
fn draw(
    plot: &Plot,
    out: &Path,
    stem: &str,
    problems: &mut BTreeMap<String, Vec<String>>,
) -> Result<Layout, StudyError> {
    let (_, layout) = plot.write_both(out, stem)?;
    let p = layout.problems(plot);
    if !p.is_empty() {
        problems.insert(stem.to_string(), p);
    }
    Ok(layout)
}

fn analytic_curve(p: &Params, q: Quantity) -> Vec<(f64, f64)> {
    let (lo, hi) = GRID_HZ;
    (0..=600)
        .map(|i| lo * (hi / lo).powf(i as f64 / 600.0))
        .map(|f| (f, q.exact(p, f)))
        .collect()
}

fn measured_curve(a: &Analysis, q: Quantity) -> Vec<(f64, f64)> {
    a.estimates(Output::SprungDisplacement)
        .iter()
        .filter_map(|e| q.measured(a, e.frequency_hz).map(|v| (e.frequency_hz, v)))
        .collect()
}

/// A verdict on one of the paper's claims.
enum Verdict {
    Holds(bool),
    NotApplicable(String),
    /// The recordings cannot bear a verdict out: why, and what the closed form says.
    CannotJudge(String),
}

/// The report's text and the same verdicts as data.
struct Claims {
    md: String,
    list: Vec<Value>,
}

impl Claims {
    fn claim(&mut self, section: &str, claim: &str, v: Verdict, detail: &str) {
        let (word, text) = match &v {
            Verdict::Holds(h) => (
                if *h { "holds" } else { "does not hold" },
                verdict(*h).to_string(),
            ),
            Verdict::NotApplicable(why) => ("not applicable", not_applicable(why)),
            Verdict::CannotJudge(why) => ("cannot judge", format!("**cannot judge**: {why}")),
        };
        self.md
            .push_str(&format!("- {claim}: {text} ({detail}).\n"));
        self.list
            .push(json!({"section": section, "claim": claim, "verdict": word, "detail": detail}));
    }
}

/// Which of `exact` `pick` chooses, and whether the measured values choose the same and resolve
/// the margin it wins by.
fn resolution_pick(exact: &[f64], measured: &[Option<f64>], pick: &dyn Fn(&[f64]) -> usize) -> Res {
    let Some(m): Option<Vec<f64>> = measured.iter().copied().collect() else {
        return Res {
            resolved: true,
            text: "some values do not exist on the closed form, so were not measured: judged on the exact values".into(),
        };
    };
    let best = pick(exact);
    let worst = exact
        .iter()
        .zip(&m)
        .map(|(x, y)| (y - x).abs())
        .fold(0.0, f64::max);
    let margin = exact
        .iter()
        .enumerate()
        .filter(|(j, _)| *j != best)
        .map(|(_, x)| (x - exact[best]).abs())
        .fold(f64::INFINITY, f64::min);
    if pick(&m) == best && margin > 2.0 * worst {
        Res {
            resolved: true,
            text: format!(
                "the measured values, within {worst:.1e} of the exact ones, pick the same"
            ),
        }
    } else {
        Res {
            resolved: false,
            text: format!("the recordings, within {worst:.1e} of the exact values, cannot resolve a margin of {margin:.1e}"),
        }
    }
}

fn argmax(v: &[f64]) -> usize {
    v.iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|x| x.0)
        .unwrap_or(0)
}

fn argmin(v: &[f64]) -> usize {
    v.iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|x| x.0)
        .unwrap_or(0)
}

/// The mode a peak belongs to, in words for a table cell that already gives its frequency.
fn mode_words(kind: PeakKind) -> &'static str {
    match kind {
        PeakKind::Body => "body bounce",
        PeakKind::WheelHop => "wheel hop",
        PeakKind::BodyAndWheel => "body and wheel together",
        PeakKind::None => "of no oscillating mode",
    }
}

fn find_kind(v: &[Located], kind: PeakKind) -> Option<Located> {
    v.iter().find(|x| x.kind == kind).copied()
}

/// The 24-point log grid's frequencies in [lo, hi], the same in every case.
fn log_grid_between(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = GRID_HZ;
    (0..24)
        .map(|i| three_digits(a * (b / a).powf(i as f64 / 23.0)))
        .filter(|f| *f >= lo && *f <= hi)
        .collect()
}

#[allow(clippy::too_many_lines, clippy::approx_constant)] // the paper's tables, as printed
fn report(
    out: &Path,
    results: &[CaseResult],
    rows_4_4: &[Value],
    run: Run,
) -> Result<Value, StudyError> {
    let mut problems: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let by = |name: &str| results.iter().find(|r| r.case.name == name);
    let fam_42: Vec<&CaseResult> = results
        .iter()
        .filter(|r| r.case.name.starts_with("4_2"))
        .collect();
    let fam_43: Vec<&CaseResult> = results
        .iter()
        .filter(|r| r.case.name.starts_with("4_3"))
        .collect();
    let base = by("4_2_fn_1.00hz").expect("the base case is part of the study");
    let mut c = Claims {
        md: String::new(),
        list: Vec::new(),
    };
    c.md.push_str("# The paper's section 4, reproduced\n\n");
    c.md.push_str(&format!(
        "Every case below was simulated from rest as a batch run (exact integrator, step {} ms), recorded to MCAP and analysed back from the recording with `quarter-car analyze`'s estimator (a sine fit over {} whole cycles after the slowest mode has decayed by 1e-8, per frequency). {} simulated steps in {:.2} s of wall time.\n\n",
        run.dt_s * 1e3, run.cycles, run.total_steps, run.wall_s
    ));
    c.md.push_str("How the numbers are found: every extremum stated (a peak of the gain, of the mean square or RMS acceleration, an optimum damping) is located on the closed-form response (a dense logarithmic scan brackets it, golden-section search refines it to the limit of f64), and that exact frequency is one of the frequencies recorded, so the value measured from the recording stands beside the exact one with its relative error. Verdicts are taken on the exact values, and each says whether the measured values are fine enough to bear it out; where they are not, the verdict is **cannot judge**, with the closed form's answer beside it. A claim whose premise is empty (an optimum at the end of the range, with nothing beyond it) is **not applicable**, with the reason. The response grid: 24 frequencies from 0.2 to 25 Hz, log-spaced and written to 3 digits, plus 1 Hz and each case's exact extrema.\n\n");
    c.md.push_str(&if run.kept {
        format!("Recordings: kept in this folder ({:.0} MB).\n\n", run.recorded_bytes as f64 / 1e6)
    } else {
        format!("Recordings: each case's MCAP recording ({:.0} MB in all) was removed once analysed; `quarter-car study --keep-recordings` keeps them.\n\n", run.recorded_bytes as f64 / 1e6)
    });
    let mut worst = 0.0f64;
    for r in results {
        for seg in &r.analysis.segments {
            for e in &seg.estimates {
                if e.analytic_gain > 0.0 {
                    worst = worst.max(e.relative_gain_error().abs());
                }
            }
        }
    }
    c.md.push_str(&format!("Largest relative gain error of any output at any frequency of any case against the closed form: {worst:.2e}.\n\n"));

    // 4.1
    c.md.push_str("## 4.1 Response gain of the base case\n\n![gain, linear axes](4_1_gain.png)\n![gain, log axes](4_1_gain_log.png)\n\n");
    let p = base.case.params;
    c.md.push_str("| parameter | paper | ours |\n|---|---|---|\n");
    for (name, paper, ours) in [
        ("tyre stiffness [N/m]", 190000.0, p.tire_stiffness_n_per_m()),
        ("natural frequency [Hz]", 1.0, p.natural_frequency_hz()),
        (
            "angular natural frequency [rad/s]",
            6.283185307,
            p.natural_frequency_rad_per_s(),
        ),
        ("ride rate [N/m]", 11448.74111, p.ride_rate_n_per_m()),
        (
            "suspension stiffness [N/m]",
            12182.83659,
            p.suspension_stiffness_n_per_m(),
        ),
        ("damping ratio", 0.2, p.damping_ratio()),
        (
            "suspension damping [N s/m]",
            751.853455,
            p.suspension_damping_n_s_per_m(),
        ),
    ] {
        c.md.push_str(&format!("| {name} | {paper} | {ours:.6} |\n"));
    }
    let base_peaks = locate(&p, &base.analysis, Quantity::Gain);
    c.md.push_str("\n| peak of y2/r (mode) | exact frequency [Hz] | exact gain [m/m] | measured gain at that frequency [m/m] | relative error |\n|---|---|---|---|---|\n");
    for pk in &base_peaks {
        c.md.push_str(&format!(
            "| {} | {:.6} | {:.6} | {} | {} |\n",
            pk.kind.describe(pk.frequency_hz),
            pk.frequency_hz,
            pk.exact,
            pk.measured
                .map_or("not measured".into(), |m| format!("{m:.6}")),
            pk.error().map_or("-".into(), |e| format!("{e:.1e}"))
        ));
    }
    let pts = measured_curve(&base.analysis, Quantity::Gain);
    let first = pts[0];
    let last = *pts.last().unwrap_or(&first);
    let g0 = frequency_response(&p, Output::SprungDisplacement, 0.0).norm();
    let at = |f: f64| Quantity::Gain.exact(&p, f);
    c.md.push_str("\nThe paper's conclusions:\n\n");
    c.claim(
        "4.1",
        "Gain 1 at 0 Hz",
        Verdict::Holds((g0 - 1.0).abs() < 1e-12),
        &format!(
            "exact gain at 0 Hz {g0:.12}; at {} Hz, the lowest frequency run, exact {:.6}, measured {:.6}",
            first.0,
            at(first.0),
            first.1
        ),
    );
    let body = find_kind(&base_peaks, PeakKind::Body);
    let hop = find_kind(&base_peaks, PeakKind::WheelHop);
    match body {
        Some(b) => c.claim(
            "4.1",
            "The gain rises to a maximum at resonance",
            Verdict::Holds(b.exact > 1.0),
            &format!(
                "body-bounce peak {}; the bounce natural frequency sqrt(RR/m2) is {:.4} Hz: the peak sits {:.2} % below it, as damping moves a peak of transmissibility",
                b.cell(5),
                p.natural_frequency_hz(),
                100.0 * (1.0 - b.frequency_hz / p.natural_frequency_hz())
            ),
        ),
        None => c.claim("4.1", "The gain rises to a maximum at resonance", Verdict::Holds(false), "the closed form has no body-bounce peak"),
    }
    match hop {
        Some(h) => c.claim(
            "4.1",
            "A slight increase at wheel hop",
            Verdict::Holds(true),
            &format!(
                "a local maximum {}; wheel hop sqrt((Ks+Kw)/m1)/2pi = {:.3} Hz",
                h.cell(5),
                p.wheel_hop_frequency_hz()
            ),
        ),
        None => c.claim(
            "4.1",
            "A slight increase at wheel hop",
            Verdict::Holds(false),
            "the closed form has no local maximum near wheel hop",
        ),
    }
    let hop_f = hop.map_or(10.0, |h| h.frequency_hz);
    let falling = (0..=200)
        .map(|i| hop_f * (GRID_HZ.1 / hop_f).powf(i as f64 / 200.0))
        .map(at)
        .collect::<Vec<_>>()
        .windows(2)
        .all(|w| w[1] < w[0]);
    c.claim(
        "4.1",
        "Beyond wheel hop the gain tends to 0",
        Verdict::Holds(falling && at(last.0) < 0.05),
        &format!(
            "the exact gain falls all the way from the wheel-hop peak to {} Hz, where it is {:.5} (measured {:.5}), and as 1/f^3 beyond",
            last.0,
            at(last.0),
            last.1
        ),
    );
    c.md.push('\n');
    let pl =
        |title: &str, y: &str, curves: Vec<Curve>, markers: Vec<Marker>, xs: Scale, ys: Scale| {
            Plot {
                title: title.into(),
                x_label: "road frequency [Hz]".into(),
                y_label: y.into(),
                x_scale: xs,
                y_scale: ys,
                curves,
                markers,
            }
        };
    let base_curves = vec![
        Curve::line("y2/r, closed form", analytic_curve(&p, Quantity::Gain), 0),
        Curve::markers("y2/r, measured from the recording", pts.clone(), 1),
    ];
    let base_markers: Vec<Marker> = base_peaks
        .iter()
        .map(|pk| Marker {
            at: (pk.frequency_hz, pk.exact),
            label: format!(
                "{} peak {:.4} at {:.3} Hz",
                pk.kind.describe(pk.frequency_hz),
                pk.exact,
                pk.frequency_hz
            ),
            color: 1,
        })
        .collect();
    for (stem, s) in [("4_1_gain", Scale::Linear), ("4_1_gain_log", Scale::Log)] {
        draw(
            &pl(
                "4.1 response gain y2/r, base case",
                "gain y2/r [m/m]",
                base_curves.clone(),
                base_markers.clone(),
                s,
                s,
            ),
            out,
            stem,
            &mut problems,
        )?;
    }

    // 4.1 family + 4.2
    c.md.push_str("## 4.1 (family) and 4.2: natural frequencies 1 to 2 Hz\n\n![gain family](4_1_family.png)\n![mean square acceleration](4_2_msa.png)\n![RMS acceleration](4_2_rms.png)\n\n");
    c.md.push_str("Peaks of y2/r: exact value at the exact frequency, and the value measured there.\n\n| fn [Hz] | paper Ks [N/m] | our Ks [N/m] | paper C [N s/m] | our C [N s/m] | paper RR [N/m] | our RR [N/m] | body-bounce peak of y2/r | wheel-hop peak of y2/r |\n|---|---|---|---|---|---|---|---|---|\n");
    let paper_42 = [
        (12182.83659, 751.853453, 11448.74),
        (16764.73031, 881.9770328, 15405.43),
        (19747.94325, 957.2379887, 17888.66),
        (29799.84726, 1175.888138, 25759.67),
        (42996.07795, 1412.451067, 35061.77),
        (60337.99864, 1673.225365, 45794.96),
    ];
    let none = || "no local maximum".to_string();
    let mut family_json = Vec::new();
    let mut rows = Vec::new();
    for (r, (pks, pc, prr)) in fam_42.iter().zip(paper_42) {
        let q = r.case.params;
        let gain = locate(&q, &r.analysis, Quantity::Gain);
        let msa = locate(&q, &r.analysis, Quantity::PaperMsa);
        let rms = locate(&q, &r.analysis, Quantity::RmsAcceleration);
        c.md.push_str(&format!(
            "| {:.2} | {pks} | {:.5} | {pc} | {:.5} | {prr} | {:.2} | {} | {} |\n",
            q.natural_frequency_hz(),
            q.suspension_stiffness_n_per_m(),
            q.suspension_damping_n_s_per_m(),
            q.ride_rate_n_per_m(),
            find_kind(&gain, PeakKind::Body).map_or_else(none, |x| x.cell(4)),
            find_kind(&gain, PeakKind::WheelHop).map_or_else(none, |x| x.cell(4)),
        ));
        family_json.push(json!({
            "case": r.case.name,
            "file": r.file.file_name().map(|f| f.to_string_lossy().to_string()),
            "parameters": params_json(&q),
            "frequencies_hz": r.analysis.estimates(Output::SprungDisplacement).iter().map(|e| e.frequency_hz).collect::<Vec<_>>(),
            "gain_peaks": gain.iter().map(|x| x.json("gain_m_per_m")).collect::<Vec<_>>(),
            "paper_msa_peaks": msa.iter().map(|x| x.json("value_m_per_s2")).collect::<Vec<_>>(),
            "rms_acceleration_peaks": rms.iter().map(|x| x.json("value_m_per_s2")).collect::<Vec<_>>(),
        }));
        rows.push((q, gain, msa, rms));
    }
    let series = |pick: &dyn Fn(&Row42) -> Option<Located>| -> (Vec<f64>, Vec<Option<f64>>) {
        rows.iter()
            .map(|r| pick(r).map_or((f64::NAN, None), |x| (x.exact, x.measured)))
            .unzip()
    };
    let (body_gain, body_gain_m) = series(&|r| find_kind(&r.1, PeakKind::Body));
    let (msa_b, msa_b_m) = series(&|r| find_kind(&r.2, PeakKind::Body));
    let (msa_h, msa_h_m) = series(&|r| find_kind(&r.2, PeakKind::WheelHop));
    let (rms_b, rms_b_m) = series(&|r| find_kind(&r.3, PeakKind::Body));
    let (rms_h, rms_h_m) = series(&|r| find_kind(&r.3, PeakKind::WheelHop));
    c.md.push('\n');
    c.claim(
        "4.1",
        "The gain is higher for a higher natural frequency",
        judge(
            strictly_increasing(&body_gain),
            &resolution(&body_gain, &body_gain_m),
        ),
        &format!(
            "exact body-bounce peak gains {} for fn = 1 to 2 Hz; {}",
            join(&body_gain, 5, " < "),
            resolution(&body_gain, &body_gain_m)
        ),
    );
    c.md.push_str("\nThe paper's \"mean square acceleration\" (MSA) is gain squared times the peak road acceleration A w^2, not a mean square; the true RMS of y2'' under the road A sin(w t) is (y2''/r gain) A / sqrt(2). Both, at their exact local maxima (the frequency of each differs from the gain peak's), with the values measured there:\n\n");
    c.md.push_str("| fn [Hz] | paper's MSA, body-bounce maximum [m/s^2] | paper's MSA, wheel-hop maximum [m/s^2] | RMS y2'', body-bounce maximum [m/s^2] | RMS y2'', wheel-hop maximum [m/s^2] |\n|---|---|---|---|---|\n");
    for (q, _, msa, rms) in &rows {
        c.md.push_str(&format!(
            "| {:.2} | {} | {} | {} | {} |\n",
            q.natural_frequency_hz(),
            find_kind(msa, PeakKind::Body).map_or_else(none, |x| x.cell(4)),
            find_kind(msa, PeakKind::WheelHop).map_or_else(none, |x| x.cell(4)),
            find_kind(rms, PeakKind::Body).map_or_else(none, |x| x.cell(4)),
            find_kind(rms, PeakKind::WheelHop).map_or_else(none, |x| x.cell(4)),
        ));
    }
    c.md.push('\n');
    let fns = NATURAL_FREQUENCIES_HZ;
    c.claim(
        "4.2",
        "The mean square acceleration is largest for 2 Hz",
        judge(
            argmax(&msa_b) == 5,
            &resolution_pick(&msa_b, &msa_b_m, &argmax),
        ),
        &format!(
            "largest exact body-bounce MSA maximum {:.4} m/s^2, for fn = {} Hz; {}",
            msa_b[argmax(&msa_b)],
            fns[argmax(&msa_b)],
            resolution_pick(&msa_b, &msa_b_m, &argmax)
        ),
    );
    c.claim(
        "4.2",
        "The stiffer the spring, the larger the MSA peak at resonance",
        judge(strictly_increasing(&msa_b), &resolution(&msa_b, &msa_b_m)),
        &format!(
            "{} m/s^2; {}",
            join(&msa_b, 4, " < "),
            resolution(&msa_b, &msa_b_m)
        ),
    );
    c.claim(
        "4.2",
        "The MSA is least for 1 Hz",
        judge(
            argmin(&msa_b) == 0,
            &resolution_pick(&msa_b, &msa_b_m, &argmin),
        ),
        &format!(
            "smallest {:.4} m/s^2, for fn = {} Hz; {}",
            msa_b[argmin(&msa_b)],
            fns[argmin(&msa_b)],
            resolution_pick(&msa_b, &msa_b_m, &argmin)
        ),
    );
    c.claim(
        "4.2",
        "Stiffer springs give more MSA at wheel hop too",
        judge(strictly_increasing(&msa_h), &resolution(&msa_h, &msa_h_m)),
        &format!(
            "exact wheel-hop MSA maxima {} m/s^2; {}",
            join(&msa_h, 4, ", "),
            resolution(&msa_h, &msa_h_m)
        ),
    );
    c.claim(
        "4.2",
        "By the true RMS, the peak near bounce grows with the natural frequency",
        judge(strictly_increasing(&rms_b), &resolution(&rms_b, &rms_b_m)),
        &format!(
            "exact maxima {} m/s^2; {}",
            join(&rms_b, 4, ", "),
            resolution(&rms_b, &rms_b_m)
        ),
    );
    c.claim(
        "4.2",
        "By the true RMS, the peak at wheel hop grows with the natural frequency",
        judge(strictly_increasing(&rms_h), &resolution(&rms_h, &rms_h_m)),
        &format!(
            "exact maxima {} m/s^2; {}",
            join(&rms_h, 4, ", "),
            resolution(&rms_h, &rms_h_m)
        ),
    );
    c.md.push('\n');
    let fam_curves = |q: Quantity, what: &str| -> Vec<Curve> {
        let mut v = Vec::new();
        for (i, r) in fam_42.iter().enumerate() {
            v.push(Curve::thin(
                &format!("{}, {what} closed form", r.case.label),
                analytic_curve(&r.case.params, q),
                i,
            ));
            v.push(Curve::markers(
                &format!("{}, measured", r.case.label),
                measured_curve(&r.analysis, q),
                i,
            ));
        }
        v
    };
    draw(
        &pl(
            "4.1 response gain y2/r, natural frequencies 1 to 2 Hz",
            "gain y2/r [m/m]",
            fam_curves(Quantity::Gain, "y2/r"),
            vec![],
            Scale::Log,
            Scale::Linear,
        ),
        out,
        "4_1_family",
        &mut problems,
    )?;
    draw(
        &pl(
            "4.2 the paper's mean square acceleration: gain^2 x A w^2",
            "paper's MSA [m/s^2]",
            fam_curves(Quantity::PaperMsa, "MSA"),
            vec![],
            Scale::Log,
            Scale::Linear,
        ),
        out,
        "4_2_msa",
        &mut problems,
    )?;
    draw(
        &pl(
            "4.2 true RMS sprung-mass acceleration, road 0.02 sin(w t)",
            "RMS y2'' [m/s^2]",
            fam_curves(Quantity::RmsAcceleration, "RMS"),
            vec![],
            Scale::Log,
            Scale::Linear,
        ),
        out,
        "4_2_rms",
        &mut problems,
    )?;

    // 4.3
    let beyond_f = log_grid_between(2.0, GRID_HZ.1);
    c.md.push_str("## 4.3 Damping 10 to 200 % of critical\n\n![damping family](4_3_damping.png)\n![damping family, log axes](4_3_damping_log.png)\n\n");
    c.md.push_str(&format!("\"At resonance\" is read as at 1 Hz, the natural frequency of every case here; \"beyond it\" as the mean of y2/r over the {} grid frequencies from 2 to 25 Hz that every case shares ({} Hz).\n\n", beyond_f.len(), beyond_f.iter().map(|f| f.to_string()).collect::<Vec<_>>().join(", ")));
    c.md.push_str("| damping | paper C [N s/m] | our C [N s/m] | largest y2/r, 0.2 to 25 Hz (exact, located) | y2/r at 1 Hz: exact | measured at 1 Hz (error) | mean y2/r, 2 to 25 Hz: exact | measured (error) |\n|---|---|---|---|---|---|---|---|\n");
    let paper_43 = [375.92, 751.85, 1503.70, 3759.26, 7518.5];
    let mut damping_json = Vec::new();
    let (mut at1, mut at1_m, mut mean, mut mean_m, mut top, mut top_m) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    for (r, pc) in fam_43.iter().zip(paper_43) {
        let q = r.case.params;
        let peaks = locate(&q, &r.analysis, Quantity::Gain);
        // The largest gain anywhere: the highest local maximum, or an end of the range.
        let highest = peaks
            .iter()
            .copied()
            .max_by(|a, b| a.exact.total_cmp(&b.exact));
        let x1 = Quantity::Gain.exact(&q, SECTION_4_3_RESONANCE_HZ);
        let m1 = Quantity::Gain.measured(&r.analysis, SECTION_4_3_RESONANCE_HZ);
        let xs: Vec<f64> = beyond_f
            .iter()
            .map(|&f| Quantity::Gain.exact(&q, f))
            .collect();
        let ms: Option<Vec<f64>> = beyond_f
            .iter()
            .map(|&f| Quantity::Gain.measured(&r.analysis, f))
            .collect();
        let xm = xs.iter().sum::<f64>() / xs.len() as f64;
        let mm = ms.as_ref().map(|v| v.iter().sum::<f64>() / v.len() as f64);
        let err = |m: Option<f64>, x: f64| {
            m.map_or("not measured".to_string(), |m| {
                format!("{m:.5} ({:.1e})", (m - x) / x)
            })
        };
        c.md.push_str(&format!(
            "| {:.0} % | {pc} | {:.2} | {} | {x1:.5} | {} | {xm:.5} | {} |\n",
            q.damping_ratio() * 100.0,
            q.suspension_damping_n_s_per_m(),
            highest.map_or_else(none, |h| format!("{} ({})", h.cell(4), mode_words(h.kind))),
            err(m1, x1),
            err(mm, xm),
        ));
        at1.push(x1);
        at1_m.push(m1);
        mean.push(xm);
        mean_m.push(mm);
        top.push(highest.map_or(f64::NAN, |h| h.exact));
        top_m.push(highest.and_then(|h| h.measured));
        damping_json.push(json!({
            "case": r.case.name,
            "damping_ratio": q.damping_ratio(),
            "suspension_damping_n_s_per_m": q.suspension_damping_n_s_per_m(),
            "gain_peaks": peaks.iter().map(|x| x.json("gain_m_per_m")).collect::<Vec<_>>(),
            "at_resonance": {"frequency_hz": SECTION_4_3_RESONANCE_HZ, "exact_gain_m_per_m": x1, "measured_gain_m_per_m": m1},
            "beyond_resonance": {"frequencies_hz": beyond_f, "exact_mean_gain_m_per_m": xm, "measured_mean_gain_m_per_m": mm},
        }));
    }
    let pct = |i: usize| DAMPING_RATIOS[i] * 100.0;
    c.md.push('\n');
    c.claim(
        "4.3",
        "10 % damping has the largest gain at resonance",
        judge(argmax(&at1) == 0, &resolution_pick(&at1, &at1_m, &argmax)),
        &format!(
            "at 1 Hz {:.4} for 10 %; the largest is for {:.0} %; {}",
            at1[0],
            pct(argmax(&at1)),
            resolution_pick(&at1, &at1_m, &argmax)
        ),
    );
    c.claim(
        "4.3",
        "... but the least beyond it",
        judge(
            argmin(&mean) == 0,
            &resolution_pick(&mean, &mean_m, &argmin),
        ),
        &format!(
            "mean 2 to 25 Hz {:.4} for 10 %; the least is for {:.0} %; {}",
            mean[0],
            pct(argmin(&mean)),
            resolution_pick(&mean, &mean_m, &argmin)
        ),
    );
    c.claim(
        "4.3",
        "200 % damping has the least gain at resonance",
        judge(argmin(&at1) == 4, &resolution_pick(&at1, &at1_m, &argmin)),
        &format!(
            "at 1 Hz {:.4} for 200 %; the least is for {:.0} %; {}",
            at1[4],
            pct(argmin(&at1)),
            resolution_pick(&at1, &at1_m, &argmin)
        ),
    );
    c.claim(
        "4.3",
        "... and the highest beyond it",
        judge(
            argmax(&mean) == 4,
            &resolution_pick(&mean, &mean_m, &argmax),
        ),
        &format!(
            "mean 2 to 25 Hz {:.4} for 200 %; the highest is for {:.0} %; {}",
            mean[4],
            pct(argmax(&mean)),
            resolution_pick(&mean, &mean_m, &argmax)
        ),
    );
    c.claim(
        "4.3",
        "100 % damping: low at resonance, higher beyond",
        Verdict::Holds(at1[3] < at1[1] && mean[3] > mean[1]),
        &format!(
            "at 1 Hz {:.4} against {:.4} for 20 %; mean 2 to 25 Hz {:.4} against {:.4} for 20 %",
            at1[3], at1[1], mean[3], mean[1]
        ),
    );
    c.claim("4.3", "40 % is best both at resonance and beyond", judge(argmin(&top) == 2 && argmin(&mean) == 2, &resolution_pick(&top, &top_m, &argmin)), &format!("the largest gain anywhere from 0.2 to 25 Hz is least for {:.0} % ({:.4}; 40 %: {:.4}; {}); the mean 2 to 25 Hz is least for {:.0} % (40 %: {:.4}, 10 %: {:.4}): 40 % lowers the resonance peak but raises the gain above it relative to lighter damping, a compromise, not best on both counts", pct(argmin(&top)), top[argmin(&top)], top[2], resolution_pick(&top, &top_m, &argmin), pct(argmin(&mean)), mean[2], mean[0]));
    c.md.push('\n');
    let damp_curves: Vec<Curve> = fam_43
        .iter()
        .enumerate()
        .flat_map(|(i, r)| {
            vec![
                Curve::thin(
                    &format!("{}, closed form", r.case.label),
                    analytic_curve(&r.case.params, Quantity::Gain),
                    i,
                ),
                Curve::markers(
                    &format!("{}, measured", r.case.label),
                    measured_curve(&r.analysis, Quantity::Gain),
                    i,
                ),
            ]
        })
        .collect();
    for (stem, s) in [
        ("4_3_damping", Scale::Linear),
        ("4_3_damping_log", Scale::Log),
    ] {
        draw(
            &pl(
                "4.3 response gain y2/r, damping 10 to 200 % of critical",
                "gain y2/r [m/m]",
                damp_curves.clone(),
                vec![],
                s,
                s,
            ),
            out,
            stem,
            &mut problems,
        )?;
    }

    // 4.4
    c.md.push_str("## 4.4 Sprung-mass acceleration against suspension travel, damping varied\n\nRoad 0.02 sin(3.14 t) (0.4997 Hz). Steady state: amplitudes from the sine fit of each recording beside the closed form; start-up: the largest |value| over the whole run from rest (no closed form: measured from the recordings, the optimum refined by golden-section search over runs simulated the same way).\n\n![4.4 steady state](4_4_steady.png)\n![4.4 including the start-up](4_4_startup.png)\n\n");
    c.md.push_str("| stiffness ratio | paper Ks | our Ks | paper RR | our RR | paper fn [Hz] | our fn [Hz] |\n|---|---|---|---|---|---|---|\n");
    for (ratio, pks, prr, pfn) in [
        (5.0, 38000.0, 31666.66667, 1.663115105),
        (20.0, 9500.0, 9047.619048, 0.888972417),
    ] {
        let q = params_4_4(ratio, 0.2)?;
        c.md.push_str(&format!(
            "| {ratio} | {pks} | {:.3} | {prr} | {:.5} | {pfn} | {:.9} |\n",
            q.suspension_stiffness_n_per_m(),
            q.ride_rate_n_per_m(),
            q.natural_frequency_hz()
        ));
    }
    c.md.push_str("\n| ratio | damping | C [N s/m] | steady acc. amplitude, exact [m/s^2] | measured (error) | steady travel amplitude, exact [m] | measured (error) | start-up largest abs acc. [m/s^2] | start-up largest abs travel [m] |\n|---|---|---|---|---|---|---|---|---|\n");
    let g = |v: &Value, k: &str| v.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
    for v in rows_4_4 {
        let (xa, ma) = (
            g(v, "exact_acceleration_amplitude_m_per_s2"),
            g(v, "steady_acceleration_amplitude_m_per_s2"),
        );
        let (xt, mt) = (
            g(v, "exact_travel_amplitude_m"),
            g(v, "steady_travel_amplitude_m"),
        );
        c.md.push_str(&format!(
            "| {} | {:.0} % | {:.1} | {xa:.6} | {ma:.6} ({:.1e}) | {xt:.7} | {mt:.7} ({:.1e}) | {:.5} | {:.6} |\n",
            g(v, "stiffness_ratio"),
            100.0 * g(v, "damping_ratio"),
            g(v, "suspension_damping_n_s_per_m"),
            (ma - xa) / xa,
            (mt - xt) / xt,
            g(v, "startup_max_acceleration_m_per_s2"),
            g(v, "startup_max_travel_m")
        ));
    }
    let (z_lo, z_hi) = (
        SECTION_4_4_DAMPING_RATIOS[0],
        SECTION_4_4_DAMPING_RATIOS[SECTION_4_4_DAMPING_RATIOS.len() - 1],
    );
    let scan: Vec<f64> = (0..=600)
        .map(|i| z_lo * (z_hi / z_lo).powf(i as f64 / 600.0))
        .collect();
    let mut s44 = serde_json::Map::new();
    let mut steady_curves = Vec::new();
    let mut startup_curves = Vec::new();
    let mut steady_markers = Vec::new();
    let mut startup_markers = Vec::new();
    let mut findings = Vec::new();
    for (ci, ratio) in [5.0, 20.0].into_iter().enumerate() {
        let runs: Vec<&Value> = rows_4_4
            .iter()
            .filter(|v| g(v, "stiffness_ratio") == ratio)
            .collect();
        let zetas: Vec<f64> = runs.iter().map(|v| g(v, "damping_ratio")).collect();
        let labels: Vec<String> = zetas
            .iter()
            .map(|z| format!("{:.0} %", z * 100.0))
            .collect();
        let measured_steady: Vec<(f64, f64)> = runs
            .iter()
            .map(|v| {
                (
                    g(v, "steady_travel_amplitude_m"),
                    g(v, "steady_acceleration_amplitude_m_per_s2"),
                )
            })
            .collect();
        let startup: Vec<(f64, f64)> = runs
            .iter()
            .map(|v| {
                (
                    g(v, "startup_max_travel_m"),
                    g(v, "startup_max_acceleration_m_per_s2"),
                )
            })
            .collect();
        let exact = |z: f64| {
            params_4_4(ratio, z)
                .map(|p| steady_4_4(&p))
                .unwrap_or((f64::NAN, f64::NAN))
        };
        let curve: Vec<(f64, f64)> = scan
            .iter()
            .map(|&z| {
                let (a, t) = exact(z);
                (t, a)
            })
            .collect();
        // Steady optimum: the least acceleration on the closed form, over the damping range.
        let steady_opt = minimise_over_damping(&|z| exact(z).0, z_lo, z_hi, 600);
        let (steady_z, steady_interior) = match steady_opt {
            Some(z) => (z, true),
            None => (
                if exact(z_hi).0 < exact(z_lo).0 {
                    z_hi
                } else {
                    z_lo
                },
                false,
            ),
        };
        let (sa, st) = exact(steady_z);
        // Start-up optimum: the run with the least largest |y2''|, refined between its neighbours.
        let accs: Vec<f64> = startup.iter().map(|x| x.1).collect();
        let i = argmin(&accs);
        let startup_interior = i > 0 && i + 1 < accs.len();
        let (startup_z, startup_a, startup_t) = if startup_interior {
            let value = |t: f64| {
                params_4_4(ratio, t.exp())
                    .ok()
                    .and_then(|p| startup_4_4(&p, run.dt_s, run.cycles).ok())
                    .map_or(f64::NEG_INFINITY, |x| -x.0)
            };
            let z = golden_section_max(&value, zetas[i - 1].ln(), zetas[i + 1].ln()).exp();
            let (a, t) = startup_4_4(&params_4_4(ratio, z)?, run.dt_s, run.cycles)?;
            (z, a, t)
        } else {
            (zetas[i], startup[i].1, startup[i].0)
        };
        steady_curves.push(Curve::thin(
            &format!("ratio {ratio}, closed form, damping 5 to 300 %"),
            curve,
            ci,
        ));
        steady_curves.push(
            Curve::markers(
                &format!("ratio {ratio}, measured, labelled by damping"),
                measured_steady.clone(),
                ci,
            )
            .with_point_labels(labels.clone()),
        );
        startup_curves.push(Curve::line(
            &format!("ratio {ratio}, one run per damping"),
            startup.clone(),
            ci,
        ));
        startup_curves.push(
            Curve::markers(
                &format!("ratio {ratio}, measured, labelled by damping"),
                startup.clone(),
                ci,
            )
            .with_point_labels(labels.clone()),
        );
        steady_markers.push(Marker {
            at: (st, sa),
            label: if steady_interior {
                format!("ratio {ratio}: optimum {:.1} %", steady_z * 100.0)
            } else {
                format!(
                    "ratio {ratio}: least at {:.0} % (end of range)",
                    steady_z * 100.0
                )
            },
            color: ci,
        });
        startup_markers.push(Marker {
            at: (startup_t, startup_a),
            label: if startup_interior {
                format!("ratio {ratio}: optimum {:.1} %", startup_z * 100.0)
            } else {
                format!(
                    "ratio {ratio}: least at {:.0} % (end of range)",
                    startup_z * 100.0
                )
            },
            color: ci,
        });
        // The paper's sides of the optimum, on the closed form (steady) and on the runs (start-up).
        let steady_below = scan
            .iter()
            .filter(|&&z| z < steady_z * (1.0 - 1e-6))
            .all(|&z| {
                let (a, t) = exact(z);
                a > sa && t > st
            });
        let steady_above = scan
            .iter()
            .filter(|&&z| z > steady_z * (1.0 + 1e-6))
            .all(|&z| {
                let (a, t) = exact(z);
                a > sa && t < st
            });
        let startup_below = (0..i).all(|j| startup[j].1 > startup_a && startup[j].0 > startup_t);
        let startup_above =
            (i + 1..startup.len()).all(|j| startup[j].1 > startup_a && startup[j].0 < startup_t);
        let steady_max = |k: usize| {
            scan.iter()
                .map(|&z| if k == 0 { exact(z).0 } else { exact(z).1 })
                .fold(0.0, f64::max)
        };
        s44.insert(format!("ratio_{ratio:.0}"), json!({
            "steady_optimum_damping_ratio": steady_z,
            "steady_optimum_interior": steady_interior,
            "steady_optimum_acceleration_m_per_s2": sa,
            "steady_optimum_travel_m": st,
            "steady_max_travel_m": steady_max(1),
            "steady_max_acceleration_m_per_s2": steady_max(0),
            "startup_optimum_damping_ratio": startup_z,
            "startup_optimum_interior": startup_interior,
            "startup_optimum_acceleration_m_per_s2": startup_a,
            "startup_optimum_travel_m": startup_t,
            "startup_max_travel_m": startup.iter().map(|x| x.0).fold(0.0, f64::max),
            "startup_max_acceleration_m_per_s2": startup.iter().map(|x| x.1).fold(0.0, f64::max),
        }));
        findings.push((
            steady_interior,
            steady_z,
            steady_below,
            steady_above,
            startup_interior,
            startup_z,
            startup_below,
            startup_above,
        ));
    }
    let r5 = &s44["ratio_5"];
    let r20 = &s44["ratio_20"];
    for (label, prefix, k) in [
        (
            "steady state (closed form, the recordings beside it in the table)",
            "steady",
            0,
        ),
        (
            "including the start-up from rest (the recorded runs)",
            "startup",
            1,
        ),
    ] {
        c.md.push_str(&format!("\nConclusions, {label}:\n\n"));
        let key = |s: &str| format!("{prefix}_{s}");
        let section = format!("4.4 {prefix}");
        let over = if k == 0 {
            "over 5 to 300 % on the closed form"
        } else {
            "over the 12 runs"
        };
        c.claim(
            &section,
            "The largest suspension travel is much smaller for ratio 5 than for ratio 20",
            Verdict::Holds(g(r5, &key("max_travel_m")) < g(r20, &key("max_travel_m"))),
            &format!(
                "{:.5} m against {:.5} m, {over}",
                g(r5, &key("max_travel_m")),
                g(r20, &key("max_travel_m"))
            ),
        );
        c.claim(
            &section,
            "The largest sprung-mass acceleration is larger for ratio 5",
            Verdict::Holds(
                g(r5, &key("max_acceleration_m_per_s2"))
                    > g(r20, &key("max_acceleration_m_per_s2")),
            ),
            &format!(
                "{:.4} against {:.4} m/s^2, {over}",
                g(r5, &key("max_acceleration_m_per_s2")),
                g(r20, &key("max_acceleration_m_per_s2"))
            ),
        );
        let f = |i: usize| findings[i];
        let pick = |i: usize| {
            if k == 0 {
                (f(i).0, f(i).1, f(i).2, f(i).3)
            } else {
                (f(i).4, f(i).5, f(i).6, f(i).7)
            }
        };
        let (i5, z5, b5, a5) = pick(0);
        let (i20, z20, b20, a20) = pick(1);
        let place = |interior: bool, z: f64| {
            if interior {
                format!("{:.2} %", z * 100.0)
            } else {
                format!(
                    "none inside: least at {:.0} %, the end of the range",
                    z * 100.0
                )
            }
        };
        c.claim(
            &section,
            "Both have an optimum (lowest point) inside the damping range",
            Verdict::Holds(i5 && i20),
            &format!(
                "ratio 5: {}, ratio 20: {}, of 5 to 300 %{}",
                place(i5, z5),
                place(i20, z20),
                if k == 0 {
                    ", located on the closed form"
                } else {
                    ", refined by golden-section search over simulated runs"
                }
            ),
        );
        let sides = |b5: bool, b20: bool, below: bool| {
            let (e5, e20) = if below {
                (z5 > z_lo * 1.000001, z20 > z_lo * 1.000001)
            } else {
                (z5 < z_hi / 1.000001, z20 < z_hi / 1.000001)
            };
            if !e5 || !e20 {
                let which: Vec<&str> = [(e5, "5"), (e20, "20")]
                    .iter()
                    .filter(|x| !x.0)
                    .map(|x| x.1)
                    .collect();
                Verdict::NotApplicable(format!("for ratio {} the least acceleration is at the {} end of the range ({:.0} %), and the study covers no damping {} it", which.join(" and "), if below { "lower" } else { "upper" }, if below { z_lo * 100.0 } else { z_hi * 100.0 }, if below { "below" } else { "above" }))
            } else {
                Verdict::Holds(b5 && b20)
            }
        };
        let yes = |b: bool| if b { "yes" } else { "no" };
        let runs = if k == 0 {
            "every damping of the closed-form scan"
        } else {
            "every run"
        };
        c.claim(
            &section,
            "Less damping than the optimum: more acceleration and more travel",
            sides(b5, b20, true),
            &format!(
                "{runs} below the least point has both larger: ratio 5 {}, ratio 20 {}",
                yes(b5),
                yes(b20)
            ),
        );
        let above = sides(a5, a20, false);
        let detail = match above {
            Verdict::NotApplicable(_) => "nothing to compare".to_string(),
            _ => format!(
                "{runs} above the least point has more acceleration and less travel: ratio 5 {}, ratio 20 {}",
                yes(a5),
                yes(a20)
            ),
        };
        c.claim(
            &section,
            "More damping than the optimum: more acceleration, less travel",
            above,
            &detail,
        );
    }
    let xy =
        |title: &str, x_label: &str, y_label: &str, curves: Vec<Curve>, markers: Vec<Marker>| {
            Plot {
                title: title.into(),
                x_label: x_label.into(),
                y_label: y_label.into(),
                x_scale: Scale::Log,
                y_scale: Scale::Linear,
                curves,
                markers,
            }
        };
    draw(
        &xy(
            "4.4 steady state, road 0.02 sin(3.14 t), damping 5 to 300 %",
            "suspension travel amplitude [m]",
            "sprung-mass acceleration amplitude [m/s^2]",
            steady_curves,
            steady_markers,
        ),
        out,
        "4_4_steady",
        &mut problems,
    )?;
    draw(
        &xy(
            "4.4 largest values of a run from rest, road 0.02 sin(3.14 t)",
            "largest |suspension travel| [m]",
            "largest |sprung-mass acceleration| [m/s^2]",
            startup_curves,
            startup_markers,
        ),
        out,
        "4_4_startup",
        &mut problems,
    )?;
    let increasing = strictly_increasing(&body_gain);
    c.md.push_str("\n## Conclusion (section 5)\n\n");
    c.claim(
        "5",
        "Lower natural frequency, less transmissibility and mean square acceleration",
        Verdict::Holds(increasing && strictly_increasing(&msa_b)),
        "see 4.1 and 4.2",
    );
    c.md.push_str("- About 40 % damping is the best compromise: see 4.3 for what holds of it.\n");
    if !problems.is_empty() {
        c.md.push_str("\n## Plot layout problems\n\n");
        for (stem, list) in &problems {
            c.md.push_str(&format!("- {stem}: {}\n", list.join("; ")));
        }
    }
    write(&out.join("report.md"), &c.md)?;
    let summary = json!({
        "output_folder": out.display().to_string(),
        "wall_s": run.wall_s,
        "simulated_steps": run.total_steps,
        "recorded_bytes": run.recorded_bytes,
        "recordings_kept": run.kept,
        "worst_relative_gain_error": worst,
        "section_4_1": {"parameters": params_json(&p), "gain_peaks": base_peaks.iter().map(|x| x.json("gain_m_per_m")).collect::<Vec<_>>(), "exact_gain_at_0_hz_m_per_m": g0, "lowest_frequency_hz": first.0, "measured_gain_at_lowest_frequency_m_per_m": first.1, "highest_frequency_hz": last.0, "measured_gain_at_highest_frequency_m_per_m": last.1},
        "section_4_2": family_json,
        "section_4_3": damping_json,
        "section_4_4": {"runs": rows_4_4, "summary": s44},
        "verdicts": c.list,
        "plot_layout_problems": problems,
        "report": out.join("report.md").display().to_string(),
    });
    write(
        &out.join("study.json"),
        &serde_json::to_string_pretty(&summary).unwrap_or_default(),
    )?;
    Ok(summary)
}
