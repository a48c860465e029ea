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
//! exact integrator. Each recording keeps only what the report uses (metadata `recorded:
//! fit_windows`): every frequency's fit window, and for 4.4 also the start-up from rest up to
//! its largest values; [`StudyOptions::full_recordings`] keeps every state instead (about
//! 650 MB in all).

mod exact;
mod report;
mod section_4_4;
mod verdict;

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::analysis::gain::{self, Analysis, Options};
use crate::analysis::plot::{Layout, Plot};
use crate::model::{Integrator, Params};
use crate::record::metadata::ParamSet;
use crate::record::Recording;
use crate::sim::{self, Settle, SineRun};

use exact::{grid, params_4_4, steady_4_4};
use report::report;
pub use report::StudySummary;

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
    /// Record every state of every case (about 650 MB in all); by default each recording keeps
    /// only the windows the report uses.
    pub full_recordings: bool,
}

impl StudyOptions {
    /// What each recording keeps; `startup` for the runs whose start-up the report states.
    fn kept(&self, startup: bool) -> crate::batch::Kept {
        if self.full_recordings {
            crate::batch::Kept::All
        } else {
            crate::batch::Kept::FitWindows { startup }
        }
    }
}

/// One frequency-response case.
#[derive(Debug, Clone)]
struct Case {
    name: String,
    label: String,
    params: Params,
}

struct CaseResult {
    case: Case,
    file: PathBuf,
    analysis: Analysis,
}

/// A case's parameter set as `study.json` gives it: the recorded set and figures derived from it.
#[derive(Debug, Clone, Copy, Serialize)]
struct CaseParams {
    #[serde(flatten)]
    set: ParamSet,
    natural_frequency_hz: f64,
    damping_ratio: f64,
    ride_rate_n_per_m: f64,
    stiffness_ratio: f64,
}

impl CaseParams {
    fn of(p: &Params) -> Self {
        Self {
            set: ParamSet::of(p),
            natural_frequency_hz: p.natural_frequency_hz(),
            damping_ratio: p.damping_ratio(),
            ride_rate_n_per_m: p.ride_rate_n_per_m(),
            stiffness_ratio: p.stiffness_ratio(),
        }
    }
}

/// One 4.4 run from rest: the steady amplitudes measured from its recording beside the exact
/// ones, and the start-up's largest values (a row of the report's table and of `study.json`).
#[derive(Debug, Clone, Serialize)]
struct Run44 {
    stiffness_ratio: f64,
    damping_ratio: f64,
    suspension_damping_n_s_per_m: f64,
    steady_acceleration_amplitude_m_per_s2: f64,
    steady_travel_amplitude_m: f64,
    exact_acceleration_amplitude_m_per_s2: f64,
    exact_travel_amplitude_m: f64,
    startup_max_acceleration_m_per_s2: f64,
    startup_max_travel_m: f64,
    /// The recording's file name.
    file: Option<String>,
}

/// Records a stepped sine, each frequency from rest, in the batch layout (the same as
/// `quarter-car simulate --out`): states (those `kept` says), the parameter set, and a
/// `quarter_car` metadata record with the road, the segment list and any windows kept.
pub fn record_stepped_sine(
    path: &Path,
    params: &Params,
    frequencies_hz: &[f64],
    cycles: u32,
    dt_s: f64,
    kept: crate::batch::Kept,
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
        kept,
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

fn write(path: &Path, text: &str) -> Result<(), StudyError> {
    std::fs::write(path, text).map_err(|source| StudyError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Progress of a study: (work done, total work), in simulated steps.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// The study's numbers, as `study --json` prints them.
pub fn run(
    out: &Path,
    options: &StudyOptions,
    progress: Progress,
) -> Result<StudySummary, StudyError> {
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
    let finish_file = |file: &Path| {
        let size = std::fs::metadata(file).map(|m| m.len()).unwrap_or(0);
        recorded_bytes.fetch_add(size, std::sync::atomic::Ordering::Relaxed);
    };
    let results: Vec<CaseResult> = cases
        .par_iter()
        .zip(&grids)
        .map(|(case, freqs)| {
            let file = out.join(format!("{}.mcap", case.name));
            let steps = record_stepped_sine(
                &file,
                &case.params,
                freqs,
                cycles,
                dt_s,
                options.kept(false),
            )?;
            let analysis = analyse_file(&file)?;
            finish_file(&file);
            tick(steps);
            Ok(CaseResult {
                case: case.clone(),
                file,
                analysis,
            })
        })
        .collect::<Result<_, StudyError>>()?;
    // 4.4: steady state from the analysis of each recording, start-up from the recorded series.
    let rows_4_4: Vec<Run44> = runs_4_4
        .par_iter()
        .map(|&(ratio, z, p)| {
            let file = out.join(format!(
                "4_4_ratio_{ratio:.0}_damping_{:03.0}pct.mcap",
                z * 100.0
            ));
            let steps = record_stepped_sine(
                &file,
                &p,
                &[SECTION_4_4_FREQUENCY_HZ],
                cycles,
                dt_s,
                options.kept(true),
            )?;
            let analysis = analyse_file(&file)?;
            let recording = Recording::open(&file)?;
            let (_, s) = recording.states(None)?;
            drop(recording);
            finish_file(&file);
            tick(steps);
            let seg = &analysis.segments[0];
            let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let (exact_acc, exact_travel) = steady_4_4(&p);
            Ok(Run44 {
                stiffness_ratio: ratio,
                damping_ratio: z,
                suspension_damping_n_s_per_m: p.suspension_damping_n_s_per_m(),
                steady_acceleration_amplitude_m_per_s2: seg.estimates[4].gain * ROAD_AMPLITUDE_M,
                steady_travel_amplitude_m: seg.estimates[2].gain * ROAD_AMPLITUDE_M,
                exact_acceleration_amplitude_m_per_s2: exact_acc,
                exact_travel_amplitude_m: exact_travel,
                startup_max_acceleration_m_per_s2: max_abs(&s.sprung_acceleration_m_per_s2),
                startup_max_travel_m: max_abs(&s.suspension_travel_m),
                file: file.file_name().map(|f| f.to_string_lossy().to_string()),
            })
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
            full: options.full_recordings,
            dt_s,
            cycles,
        },
    )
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

/// How the study ran, for the report.
struct Run {
    wall_s: f64,
    total_steps: u64,
    recorded_bytes: u64,
    full: bool,
    dt_s: f64,
    cycles: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::Kept;

    fn record_and_analyse(dir: &Path, name: &str, p: &Params, f: &[f64], kept: Kept) -> Analysis {
        let file = dir.join(name);
        record_stepped_sine(&file, p, f, 4, 1e-3, kept).unwrap();
        analyse_file(&file).unwrap()
    }

    /// The study's small recordings give the gains of full ones bit for bit: the same fit
    /// windows, the same samples, the same sums.
    #[test]
    fn a_file_of_fit_windows_gives_the_full_files_gains_bit_for_bit() {
        let dir = tempfile::tempdir().unwrap();
        let p = Params::paper_base_case();
        // Slow and fast, and frequencies whose fit starts just before or after a road sample.
        let f = [0.2, 0.999, 1.0, 1.37, 9.87, 25.0];
        let full = record_and_analyse(dir.path(), "full.mcap", &p, &f, Kept::All);
        for startup in [false, true] {
            let small = record_and_analyse(
                dir.path(),
                "small.mcap",
                &p,
                &f,
                Kept::FitWindows { startup },
            );
            assert_eq!(small.segments.len(), f.len(), "{:?}", small.excluded);
            assert_eq!(small.dt_s.to_bits(), full.dt_s.to_bits());
            for (a, b) in small.segments.iter().zip(&full.segments) {
                assert_eq!(
                    (a.steps, a.fit_steps, a.cycles),
                    (b.steps, b.fit_steps, b.cycles)
                );
                // The settle time is a difference of stamps taken from other first states.
                assert!((a.settle_s - b.settle_s).abs() < 1e-12, "{a:?} vs {b:?}");
                for (x, y) in a.estimates.iter().zip(&b.estimates) {
                    assert_eq!(x.gain.to_bits(), y.gain.to_bits(), "{x:?} vs {y:?}");
                    assert_eq!(x.phase_deg.to_bits(), y.phase_deg.to_bits());
                }
            }
            assert!(small.warnings.is_empty(), "{:?}", small.warnings);
        }
    }

    /// 4.4's small file holds the start-up's largest values and the steady fit: the maxima and
    /// the amplitudes the report states come out the same as from the full file.
    #[test]
    fn a_file_of_fit_windows_keeps_the_start_ups_largest_values() {
        let dir = tempfile::tempdir().unwrap();
        for (ratio, z) in [(20.0, 0.05), (5.0, 3.0)] {
            let p = params_4_4(ratio, z).unwrap();
            let f = [SECTION_4_4_FREQUENCY_HZ];
            let mut maxima = Vec::new();
            for (name, kept) in [
                ("full.mcap", Kept::All),
                ("small.mcap", Kept::FitWindows { startup: true }),
            ] {
                let file = dir.path().join(name);
                record_stepped_sine(&file, &p, &f, 4, 1e-3, kept).unwrap();
                let (_, s) = Recording::open(&file).unwrap().states(None).unwrap();
                let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let a = analyse_file(&file).unwrap();
                maxima.push((
                    max_abs(&s.sprung_acceleration_m_per_s2).to_bits(),
                    max_abs(&s.suspension_travel_m).to_bits(),
                    a.segments[0].estimates[4].gain.to_bits(),
                    a.segments[0].estimates[2].gain.to_bits(),
                    s.len(),
                    std::fs::metadata(&file).unwrap().len(),
                ));
            }
            let (full, small) = (maxima[0], maxima[1]);
            assert_eq!(
                (full.0, full.1, full.2, full.3),
                (small.0, small.1, small.2, small.3),
                "ratio {ratio}, damping {z}"
            );
            assert!(
                small.4 < full.4,
                "ratio {ratio}, damping {z}: {small:?} vs {full:?}"
            );
        }
    }
}
