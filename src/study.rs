//! The paper's section 4 as one reproducible run: every case simulated as a batch run (cases on
//! all cores), recorded to MCAP, analysed back from the recordings with [`crate::analysis::gain`],
//! plotted, and judged against the paper's conclusions in a Markdown report.
//!
//! - 4.1: the base case's gain, 0.2 to 25 Hz, with the peaks located from the measurements;
//! - 4.2: natural frequencies 1 to 2 Hz, and the paper's "mean square acceleration" (gain squared
//!   times the peak road acceleration) beside the true RMS acceleration;
//! - 4.3: damping 10 to 200 % of critical;
//! - 4.4: sprung-mass acceleration against suspension travel as the damping varies, stiffness
//!   ratios 5 and 20, road 0.02 sin(3.14 t), in steady state and including the start-up from rest.
//!
//! Grid (kept small so the study runs in CI in seconds): 24 log-spaced frequencies from 0.2 to
//! 25 Hz per case, plus each case's analytic body and wheel-hop peaks and points 3 % either side
//! of them (the measured peak is the vertex of the parabola through those three); each
//! frequency from rest, settled until the slowest mode decayed by 1e-8, then 4 whole cycles;
//! step 1 ms, exact integrator.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::analysis::gain::{self, Analysis, Options};
use crate::analysis::plot::{Curve, Marker, Plot, Scale};
use crate::model::{find_peaks, frequency_response, Integrator, Output, Params, PeakKind};
use crate::msgs::{Header, QuarterCarState, SuspensionParams};
use crate::record::{schema, Qos, Recorder, Recording};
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

/// One frequency-response case.
#[derive(Debug, Clone)]
struct Case {
    name: String,
    label: String,
    params: Params,
}

/// A measured peak and the analytic one.
#[derive(Debug, Clone, Copy)]
struct PeakPair {
    kind: PeakKind,
    measured_hz: f64,
    measured_gain: f64,
    analytic_hz: f64,
    analytic_gain: f64,
}

struct CaseResult {
    case: Case,
    file: PathBuf,
    analysis: Analysis,
    peaks: Vec<PeakPair>,
}

fn grid(params: &Params) -> Vec<f64> {
    let n = 24;
    let mut f: Vec<f64> = (0..n)
        .map(|i| 0.2 * (25.0f64 / 0.2).powf(i as f64 / (n - 1) as f64))
        .collect();
    for p in find_peaks(params, Output::SprungDisplacement, 25.0) {
        f.extend([p.frequency_hz * 0.97, p.frequency_hz, p.frequency_hz * 1.03]);
    }
    f.sort_by(f64::total_cmp);
    f.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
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
    let mut segments = Vec::new();
    let mut first = 1u64;
    for &f in frequencies_hz {
        let plan = sim::plan_sine(
            params,
            &SineRun {
                frequency_hz: f,
                ..template
            },
        )?;
        segments.push(json!({"frequency_hz": f, "first_step": first, "fit_first_step": first + plan.settle_steps, "last_step": first + plan.total_steps - 1}));
        first += plan.total_steps;
    }
    let road = json!({"source": "stepped_sine", "amplitude_m": ROAD_AMPLITUDE_M, "frequencies_hz": frequencies_hz, "each_from_rest": true, "settle": "auto", "cycles": cycles});
    let metadata = BTreeMap::from([
        ("command".to_string(), "study".to_string()),
        ("road".to_string(), road.to_string()),
        ("integrator".to_string(), "exact".to_string()),
        ("dt_s".to_string(), format!("{dt_s:e}")),
        ("segments".to_string(), Value::Array(segments).to_string()),
        ("parameters".to_string(), params_json(params).to_string()),
        ("version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
    ]);
    // The study's folder is its own output: a rerun replaces what the last one wrote.
    let mut recorder = Recorder::create(path, crate::record::Overwrite::Replace)?;
    let states = recorder.add_channel(
        "/quarter_car/state",
        &schema::QUARTER_CAR_STATE,
        Qos::DEFAULT,
    )?;
    let params_channel = recorder.add_channel(
        "/quarter_car/suspension_params",
        &schema::SUSPENSION_PARAMS,
        Qos::DEFAULT,
    )?;
    recorder.write_metadata("quarter_car", metadata)?;
    let [m2, m1, ks, c, kw] = params.to_array();
    recorder.write(
        params_channel,
        0,
        0,
        &SuspensionParams {
            sprung_mass: m2,
            unsprung_mass: m1,
            suspension_stiffness: ks,
            suspension_damping: c,
            tire_stiffness: kw,
        },
    )?;
    let mut offset = 0u64;
    let mut failed = None;
    for &f in frequencies_hz {
        let result = sim::run_sine(
            params,
            &SineRun {
                frequency_hz: f,
                ..template
            },
            |n, _t, out| {
                if failed.is_some() {
                    return;
                }
                let step = offset + n;
                let t_ns = (step as f64 * dt_s * 1e9).round() as u64;
                let state = QuarterCarState::from_outputs(
                    Header::new(
                        ros2_client::builtin_interfaces::Time::from_nanos(t_ns as i64),
                        "quarter_car",
                    ),
                    step,
                    out,
                );
                if let Err(e) = recorder.write(states, t_ns, t_ns, &state) {
                    failed = Some(e);
                }
            },
        )?;
        if let Some(e) = failed.take() {
            return Err(e.into());
        }
        offset += result.steps;
    }
    recorder.finish()?;
    Ok(offset)
}

fn analyse_file(path: &Path) -> Result<Analysis, StudyError> {
    let recording = Recording::open(path)?;
    let input = gain::load(&recording, None)?;
    gain::analyze(&input, &Options::default()).map_err(|source| StudyError::Gain {
        path: path.to_path_buf(),
        source,
    })
}

/// The vertex of the parabola (in log f) through the measured point nearest `near_hz` and its
/// neighbours.
fn measured_peak(points: &[(f64, f64)], near_hz: f64) -> Option<(f64, f64)> {
    let i = points
        .iter()
        .enumerate()
        .min_by(|a, b| ((a.1 .0 / near_hz).ln().abs()).total_cmp(&(b.1 .0 / near_hz).ln().abs()))?
        .0;
    if i == 0 || i + 1 >= points.len() {
        return None;
    }
    let (x0, x1, x2) = (points[i - 1].0.ln(), points[i].0.ln(), points[i + 1].0.ln());
    let (y0, y1, y2) = (points[i - 1].1, points[i].1, points[i + 1].1);
    let d = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / d;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / d;
    let c = (x1 * x2 * (x1 - x2) * y0 + x2 * x0 * (x2 - x0) * y1 + x0 * x1 * (x0 - x1) * y2) / d;
    if a >= 0.0 {
        return None;
    }
    let xv = -b / (2.0 * a);
    Some((xv.exp(), c - b * b / (4.0 * a)))
}

fn gain_points(a: &Analysis, output: Output) -> Vec<(f64, f64)> {
    a.estimates(output)
        .iter()
        .map(|e| (e.frequency_hz, e.gain))
        .collect()
}

fn analytic_curve(
    p: &Params,
    output: Output,
    transform: impl Fn(f64, f64) -> f64,
) -> Vec<(f64, f64)> {
    (0..=500)
        .map(|i| 0.2 * (125.0f64).powf(i as f64 / 500.0))
        .map(|f| (f, transform(f, frequency_response(p, output, f).norm())))
        .collect()
}

/// Progress of a study: (work done, total work), in simulated steps.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// The study's numbers, as `study --json` prints them.
pub fn run(out: &Path, progress: Progress) -> Result<Value, StudyError> {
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
    // 4.4's runs: (stiffness ratio, damping ratio, params).
    let mut runs_4_4 = Vec::new();
    for ratio in [5.0f64, 20.0] {
        let ks: f64 = 190_000.0 / ratio;
        for &z in &SECTION_4_4_DAMPING_RATIOS {
            let c = z * (4.0 * ks * 290.0).sqrt();
            runs_4_4.push((ratio, z, Params::new(290.0, 59.0, ks, c, 190_000.0)?));
        }
    }
    // Work, in steps, for the progress bar.
    let steps_of = |p: &Params, freqs: &[f64]| -> u64 {
        freqs
            .iter()
            .map(|&f| {
                sim::plan_sine(
                    p,
                    &SineRun {
                        amplitude_m: 0.02,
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
        .map(|c| steps_of(&c.params, &grid(&c.params)))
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
    let results: Vec<CaseResult> = cases
        .par_iter()
        .map(|case| {
            let file = out.join(format!("{}.mcap", case.name));
            let freqs = grid(&case.params);
            let steps = record_stepped_sine(&file, &case.params, &freqs, cycles, dt_s)?;
            let analysis = analyse_file(&file)?;
            tick(steps);
            let points = gain_points(&analysis, Output::SprungDisplacement);
            let peaks = find_peaks(&case.params, Output::SprungDisplacement, 25.0)
                .into_iter()
                .filter_map(|p| {
                    measured_peak(&points, p.frequency_hz).map(|(mf, mg)| PeakPair {
                        kind: p.kind,
                        measured_hz: mf,
                        measured_gain: mg,
                        analytic_hz: p.frequency_hz,
                        analytic_gain: p.gain,
                    })
                })
                .collect();
            Ok(CaseResult {
                case: case.clone(),
                file,
                analysis,
                peaks,
            })
        })
        .collect::<Result<_, StudyError>>()?;
    // 4.4: steady state from the analysis of each recording, start-up from the recorded series.
    let rows_4_4: Vec<Value> = runs_4_4
        .par_iter()
        .map(|&(ratio, z, p)| {
            let file = out.join(format!("4_4_ratio_{ratio:.0}_damping_{:03.0}pct.mcap", z * 100.0));
            let steps = record_stepped_sine(&file, &p, &[SECTION_4_4_FREQUENCY_HZ], cycles, dt_s)?;
            let analysis = analyse_file(&file)?;
            let recording = Recording::open(&file)?;
            let (_, s) = recording.states(None)?;
            tick(steps);
            let seg = &analysis.segments[0];
            let acc = seg.estimates[4].gain * ROAD_AMPLITUDE_M;
            let travel = seg.estimates[2].gain * ROAD_AMPLITUDE_M;
            let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            Ok(json!({
                "stiffness_ratio": ratio,
                "damping_ratio": z,
                "suspension_damping_n_s_per_m": p.suspension_damping_n_s_per_m(),
                "steady_acceleration_amplitude_m_per_s2": acc,
                "steady_travel_amplitude_m": travel,
                "analytic_acceleration_amplitude_m_per_s2": seg.estimates[4].analytic_gain * ROAD_AMPLITUDE_M,
                "analytic_travel_amplitude_m": seg.estimates[2].analytic_gain * ROAD_AMPLITUDE_M,
                "startup_max_acceleration_m_per_s2": max_abs(&s.sprung_acceleration_m_per_s2),
                "startup_max_travel_m": max_abs(&s.suspension_travel_m),
                "file": file.file_name().map(|f| f.to_string_lossy().to_string()),
            }))
        })
        .collect::<Result<_, StudyError>>()?;
    let wall_s = started.elapsed().as_secs_f64();
    report(out, &results, &rows_4_4, wall_s, total)
}

fn peak_json(p: &PeakPair) -> Value {
    json!({
        "kind": p.kind.name(),
        "measured_frequency_hz": p.measured_hz,
        "measured_gain_m_per_m": p.measured_gain,
        "analytic_frequency_hz": p.analytic_hz,
        "analytic_gain_m_per_m": p.analytic_gain,
        "relative_gain_error": (p.measured_gain - p.analytic_gain) / p.analytic_gain,
        "relative_frequency_error": (p.measured_hz - p.analytic_hz) / p.analytic_hz,
    })
}

fn verdict(holds: bool) -> &'static str {
    if holds {
        "**holds**"
    } else {
        "**does not hold**"
    }
}

fn write(path: &Path, text: &str) -> Result<(), StudyError> {
    std::fs::write(path, text).map_err(|source| StudyError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The paper's "mean square acceleration": gain^2 times the peak road acceleration A w^2.
fn paper_msa(f_hz: f64, gain: f64) -> f64 {
    gain * gain * ROAD_AMPLITUDE_M * (2.0 * PI * f_hz).powi(2)
}

#[allow(clippy::too_many_lines, clippy::approx_constant)] // the paper's tables, as printed
fn report(
    out: &Path,
    results: &[CaseResult],
    rows_4_4: &[Value],
    wall_s: f64,
    total_steps: u64,
) -> Result<Value, StudyError> {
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
    let mut md = String::new();
    md.push_str("# The paper's section 4, reproduced\n\n");
    md.push_str(&format!(
        "Every case below was simulated from rest as a batch run (exact integrator, step 1 ms), recorded to MCAP in this folder, and analysed back from the recording with `quarter-car analyze`'s estimator (a sine fit over 4 whole cycles after the slowest mode has decayed by 1e-8, per frequency). Grid: 24 log-spaced frequencies from 0.2 to 25 Hz plus each case's analytic peaks and points 3 % either side (the measured peak is the vertex of the parabola through those three). {} simulated steps in {:.2} s of wall time.\n\n",
        total_steps, wall_s
    ));
    // Worst errors over every estimate.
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
    md.push_str(&format!("Largest relative gain error of any output at any frequency of any case against the analytic response: {worst:.2e}.\n\n"));

    // 4.1
    md.push_str("## 4.1 Response gain of the base case\n\n![gain, linear axes](4_1_gain.png)\n![gain, log axes](4_1_gain_log.png)\n\n");
    let p = base.case.params;
    md.push_str("| parameter | paper | ours |\n|---|---|---|\n");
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
        md.push_str(&format!("| {name} | {paper} | {ours:.6} |\n"));
    }
    let pts = gain_points(&base.analysis, Output::SprungDisplacement);
    let first = pts[0];
    let last = *pts.last().unwrap_or(&first);
    let body = base
        .peaks
        .iter()
        .find(|x| x.kind == PeakKind::Body)
        .copied();
    let hop = base
        .peaks
        .iter()
        .find(|x| x.kind == PeakKind::WheelHop)
        .copied();
    md.push_str("\n| peak | measured frequency [Hz] | measured gain | analytic frequency [Hz] | analytic gain | gain error |\n|---|---|---|---|---|---|\n");
    for pk in &base.peaks {
        md.push_str(&format!(
            "| {} | {:.4} | {:.5} | {:.4} | {:.5} | {:.1e} |\n",
            pk.kind.name(),
            pk.measured_hz,
            pk.measured_gain,
            pk.analytic_hz,
            pk.analytic_gain,
            (pk.measured_gain - pk.analytic_gain) / pk.analytic_gain
        ));
    }
    md.push_str("\nThe paper's conclusions:\n\n");
    md.push_str(&format!("- Gain 1 at 0 Hz: {} (analytically exactly 1 at 0 Hz; measured {:.4} at {:.2} Hz, the lowest frequency run).\n", verdict((first.1 - 1.0).abs() < 0.05), first.1, first.0));
    if let (Some(b), Some(h)) = (body, hop) {
        md.push_str(&format!("- The gain rises to a maximum at resonance: {} (measured peak {:.4} at {:.4} Hz; the bounce natural frequency sqrt(RR/m2) is {:.4} Hz: the peak sits {:.1} % below it, as damping moves a peak of transmissibility).\n", verdict(b.measured_gain > first.1), b.measured_gain, b.measured_hz, p.natural_frequency_hz(), 100.0 * (1.0 - b.measured_hz / p.natural_frequency_hz())));
        md.push_str(&format!("- A slight increase at wheel hop: {} (a local maximum {:.4} at {:.3} Hz; wheel hop sqrt((Ks+Kw)/m1)/2pi = {:.3} Hz).\n", verdict(h.measured_gain > 0.0), h.measured_gain, h.measured_hz, p.wheel_hop_frequency_hz()));
    }
    md.push_str(&format!(
        "- Beyond wheel hop the gain tends to 0: {} ({:.4} at {:.1} Hz).\n\n",
        verdict(last.1 < 0.05),
        last.1,
        last.0
    ));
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
        Curve::line(
            "analytic y2/r",
            analytic_curve(&p, Output::SprungDisplacement, |_, g| g),
            0,
        ),
        Curve::markers("measured from the recording", pts.clone(), 1),
    ];
    let base_markers: Vec<Marker> = base
        .peaks
        .iter()
        .map(|pk| Marker {
            at: (pk.measured_hz, pk.measured_gain),
            label: format!(
                "{} {:.3} at {:.2} Hz",
                pk.kind.name(),
                pk.measured_gain,
                pk.measured_hz
            ),
            color: 1,
        })
        .collect();
    pl(
        "4.1 response gain y2/r, base case",
        "gain [m/m]",
        base_curves.clone(),
        base_markers.clone(),
        Scale::Linear,
        Scale::Linear,
    )
    .write_both(out, "4_1_gain")?;
    pl(
        "4.1 response gain y2/r, base case",
        "gain [m/m]",
        base_curves,
        base_markers,
        Scale::Log,
        Scale::Log,
    )
    .write_both(out, "4_1_gain_log")?;

    // 4.1 family + 4.2
    md.push_str("## 4.1 (family) and 4.2: natural frequencies 1 to 2 Hz\n\n![gain family](4_1_family.png)\n![mean square acceleration](4_2_msa.png)\n![RMS acceleration](4_2_rms.png)\n\n");
    md.push_str("| fn [Hz] | paper Ks [N/m] | our Ks [N/m] | paper C [N s/m] | our C [N s/m] | paper RR [N/m] | our RR [N/m] | body peak measured (f, gain) | analytic | wheel-hop peak measured (f, gain) | analytic |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    let paper_42 = [
        (12182.83659, 751.853453, 11448.74),
        (16764.73031, 881.9770328, 15405.43),
        (19747.94325, 957.2379887, 17888.66),
        (29799.84726, 1175.888138, 25759.67),
        (42996.07795, 1412.451067, 35061.77),
        (60337.99864, 1673.225365, 45794.96),
    ];
    let mut family_json = Vec::new();
    let mut msa_rows = Vec::new();
    for (r, (pks, pc, prr)) in fam_42.iter().zip(paper_42) {
        let q = r.case.params;
        let cell = |k: PeakKind, measured: bool| {
            r.peaks
                .iter()
                .find(|x| x.kind == k)
                .map(|x| {
                    if measured {
                        format!("{:.4} Hz, {:.4}", x.measured_hz, x.measured_gain)
                    } else {
                        format!("{:.4} Hz, {:.4}", x.analytic_hz, x.analytic_gain)
                    }
                })
                .unwrap_or_else(|| "none".into())
        };
        md.push_str(&format!(
            "| {:.2} | {pks} | {:.5} | {pc} | {:.5} | {prr} | {:.2} | {} | {} | {} | {} |\n",
            q.natural_frequency_hz(),
            q.suspension_stiffness_n_per_m(),
            q.suspension_damping_n_s_per_m(),
            q.ride_rate_n_per_m(),
            cell(PeakKind::Body, true),
            cell(PeakKind::Body, false),
            cell(PeakKind::WheelHop, true),
            cell(PeakKind::WheelHop, false)
        ));
        // Mean square acceleration (paper's), from the measured gains; true RMS from the measured
        // acceleration gains.
        let y2 = gain_points(&r.analysis, Output::SprungDisplacement);
        let acc = gain_points(&r.analysis, Output::SprungAcceleration);
        let msa: Vec<(f64, f64)> = y2.iter().map(|&(f, g)| (f, paper_msa(f, g))).collect();
        let rms: Vec<(f64, f64)> = acc
            .iter()
            .map(|&(f, g)| (f, g * ROAD_AMPLITUDE_M / 2f64.sqrt()))
            .collect();
        let max_of = |v: &[(f64, f64)], lo: f64, hi: f64| {
            v.iter()
                .filter(|x| x.0 >= lo && x.0 <= hi)
                .copied()
                .fold((0.0, 0.0), |m, x| if x.1 > m.1 { x } else { m })
        };
        let msa_body = max_of(&msa, 0.2, 4.0);
        let msa_hop = max_of(&msa, 5.0, 25.0);
        let rms_body = max_of(&rms, 0.2, 4.0);
        let rms_hop = max_of(&rms, 5.0, 25.0);
        msa_rows.push((
            q.natural_frequency_hz(),
            msa_body,
            msa_hop,
            rms_body,
            rms_hop,
            msa,
            rms,
        ));
        family_json.push(json!({
            "case": r.case.name,
            "file": r.file.file_name().map(|f| f.to_string_lossy().to_string()),
            "parameters": params_json(&q),
            "peaks": r.peaks.iter().map(peak_json).collect::<Vec<_>>(),
            "paper_msa_body_peak": {"frequency_hz": msa_body.0, "value_m_per_s2": msa_body.1},
            "paper_msa_wheel_hop_peak": {"frequency_hz": msa_hop.0, "value_m_per_s2": msa_hop.1},
            "rms_acceleration_body_peak": {"frequency_hz": rms_body.0, "value_m_per_s2": rms_body.1},
            "rms_acceleration_wheel_hop_peak": {"frequency_hz": rms_hop.0, "value_m_per_s2": rms_hop.1},
        }));
    }
    let body_gains: Vec<f64> = fam_42
        .iter()
        .map(|r| {
            r.peaks
                .iter()
                .find(|x| x.kind == PeakKind::Body)
                .map(|x| x.measured_gain)
                .unwrap_or(f64::NAN)
        })
        .collect();
    let increasing = body_gains.windows(2).all(|w| w[1] > w[0]);
    md.push_str(&format!(
        "\n- The gain is higher for a higher natural frequency: {} (body peak gains {}).\n",
        verdict(increasing),
        body_gains
            .iter()
            .map(|g| format!("{g:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    md.push_str("\n| fn [Hz] | paper's MSA peak near bounce (f, value [m/s^2]) | at wheel hop | true RMS acceleration peak near bounce (f, [m/s^2]) | at wheel hop |\n|---|---|---|---|---|\n");
    for (f, mb, mh, rb, rh, _, _) in &msa_rows {
        md.push_str(&format!(
            "| {f:.2} | {:.3} Hz, {:.4} | {:.3} Hz, {:.4} | {:.3} Hz, {:.4} | {:.3} Hz, {:.4} |\n",
            mb.0, mb.1, mh.0, mh.1, rb.0, rb.1, rh.0, rh.1
        ));
    }
    let msa_b: Vec<f64> = msa_rows.iter().map(|x| x.1 .1).collect();
    let msa_h: Vec<f64> = msa_rows.iter().map(|x| x.2 .1).collect();
    let argmax = |v: &[f64]| {
        v.iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|x| x.0)
            .unwrap_or(0)
    };
    let argmin = |v: &[f64]| {
        v.iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|x| x.0)
            .unwrap_or(0)
    };
    md.push_str(&format!("\n- The mean square acceleration is largest for 2 Hz: {} (largest body-resonance value {:.4} for fn = {} Hz).\n", verdict(argmax(&msa_b) == 5), msa_b[argmax(&msa_b)], NATURAL_FREQUENCIES_HZ[argmax(&msa_b)]));
    md.push_str(&format!(
        "- The stiffer the spring, the larger the peak at resonance: {} ({}).\n",
        verdict(msa_b.windows(2).all(|w| w[1] > w[0])),
        msa_b
            .iter()
            .map(|g| format!("{g:.4}"))
            .collect::<Vec<_>>()
            .join(" < ")
    ));
    md.push_str(&format!(
        "- The least for 1 Hz: {} (smallest {:.4} for fn = {} Hz).\n",
        verdict(argmin(&msa_b) == 0),
        msa_b[argmin(&msa_b)],
        NATURAL_FREQUENCIES_HZ[argmin(&msa_b)]
    ));
    md.push_str(&format!("- Stiffer springs give more mean square acceleration at wheel hop too: {} (wheel-hop values {}).\n", verdict(msa_h.windows(2).all(|w| w[1] > w[0])), msa_h.iter().map(|g| format!("{g:.4}")).collect::<Vec<_>>().join(", ")));
    let rms_b: Vec<f64> = msa_rows.iter().map(|x| x.3 .1).collect();
    let rms_h: Vec<f64> = msa_rows.iter().map(|x| x.4 .1).collect();
    md.push_str(&format!(
        "- The paper's \"mean square acceleration\" is gain squared times the peak road acceleration A w^2, not a mean square; the true RMS of y2'' under the road A sin(w t) is (y2''/r gain) A / sqrt(2). By the true RMS, the peak near bounce grows with the natural frequency: {} ({}); at wheel hop: {} ({}).\n\n",
        verdict(rms_b.windows(2).all(|w| w[1] > w[0])),
        rms_b.iter().map(|g| format!("{g:.4}")).collect::<Vec<_>>().join(", "),
        verdict(rms_h.windows(2).all(|w| w[1] > w[0])),
        rms_h.iter().map(|g| format!("{g:.4}")).collect::<Vec<_>>().join(", ")
    ));
    let fam_curves = |transform: &dyn Fn(f64, f64) -> f64, output: Output| -> Vec<Curve> {
        let mut v = Vec::new();
        for (i, r) in fam_42.iter().enumerate() {
            v.push(Curve::thin(
                &format!("{} analytic", r.case.label),
                analytic_curve(&r.case.params, output, transform),
                i,
            ));
            let meas: Vec<(f64, f64)> = gain_points(&r.analysis, output)
                .iter()
                .map(|&(f, g)| (f, transform(f, g)))
                .collect();
            v.push(Curve::markers(
                &format!("{} measured", r.case.label),
                meas,
                i,
            ));
        }
        v
    };
    pl(
        "4.1 response gain y2/r for natural frequencies 1 to 2 Hz",
        "gain [m/m]",
        fam_curves(&|_, g| g, Output::SprungDisplacement),
        vec![],
        Scale::Log,
        Scale::Linear,
    )
    .write_both(out, "4_1_family")?;
    pl(
        "4.2 mean square acceleration (paper's definition: gain^2 x A w^2)",
        "MSA [m/s^2]",
        fam_curves(&paper_msa, Output::SprungDisplacement),
        vec![],
        Scale::Log,
        Scale::Linear,
    )
    .write_both(out, "4_2_msa")?;
    pl(
        "4.2 true RMS sprung-mass acceleration, road 0.02 sin(w t)",
        "RMS y2'' [m/s^2]",
        fam_curves(
            &|_, g| g * ROAD_AMPLITUDE_M / 2f64.sqrt(),
            Output::SprungAcceleration,
        ),
        vec![],
        Scale::Log,
        Scale::Linear,
    )
    .write_both(out, "4_2_rms")?;

    // 4.3
    md.push_str("## 4.3 Damping 10 to 200 % of critical\n\n![damping family](4_3_damping.png)\n![damping family, log axes](4_3_damping_log.png)\n\n");
    md.push_str("| damping | paper C [N s/m] | our C [N s/m] | peak gain (measured, f) | analytic peak | gain at 1 Hz | mean gain 2 to 25 Hz |\n|---|---|---|---|---|---|---|\n");
    let paper_43 = [375.92, 751.85, 1503.70, 3759.26, 7518.5];
    let mut damping_json = Vec::new();
    let mut at_res = Vec::new();
    let mut beyond = Vec::new();
    let mut peak_max = Vec::new();
    for (r, pc) in fam_43.iter().zip(paper_43) {
        let q = r.case.params;
        let pts = gain_points(&r.analysis, Output::SprungDisplacement);
        let at = |f: f64| {
            pts.iter()
                .min_by(|a, b| (a.0 - f).abs().total_cmp(&(b.0 - f).abs()))
                .map(|x| x.1)
                .unwrap_or(f64::NAN)
        };
        let high: Vec<f64> = pts.iter().filter(|x| x.0 >= 2.0).map(|x| x.1).collect();
        let mean_high = high.iter().sum::<f64>() / high.len().max(1) as f64;
        let top = pts
            .iter()
            .copied()
            .fold((0.0, 0.0), |m, x| if x.1 > m.1 { x } else { m });
        let analytic_top = find_peaks(&q, Output::SprungDisplacement, 25.0)
            .into_iter()
            .map(|p| p.gain)
            .fold(1.0f64, f64::max);
        md.push_str(&format!(
            "| {:.0} % | {pc} | {:.2} | {:.4} at {:.3} Hz | {:.4} | {:.4} | {:.4} |\n",
            q.damping_ratio() * 100.0,
            q.suspension_damping_n_s_per_m(),
            top.1,
            top.0,
            analytic_top,
            at(1.0),
            mean_high
        ));
        at_res.push(at(1.0));
        beyond.push(mean_high);
        peak_max.push(top.1);
        damping_json.push(json!({"case": r.case.name, "damping_ratio": q.damping_ratio(), "suspension_damping_n_s_per_m": q.suspension_damping_n_s_per_m(), "peaks": r.peaks.iter().map(peak_json).collect::<Vec<_>>(), "max_measured_gain_m_per_m": top.1, "max_measured_gain_frequency_hz": top.0, "gain_near_1hz_m_per_m": at(1.0), "mean_gain_2_to_25hz_m_per_m": mean_high}));
    }
    md.push_str(&format!("\n- 10 % damping has the largest gain at resonance: {} (gain near 1 Hz {:.4}, the largest is for {:.0} %).\n", verdict(argmax(&at_res) == 0), at_res[0], DAMPING_RATIOS[argmax(&at_res)] * 100.0));
    md.push_str(&format!("- ... but the least beyond it: {} (mean gain 2 to 25 Hz {:.4}; the least is for {:.0} %).\n", verdict(argmin(&beyond) == 0), beyond[0], DAMPING_RATIOS[argmin(&beyond)] * 100.0));
    md.push_str(&format!("- 200 % damping has the least gain at resonance: {} (near 1 Hz {:.4}; the least is for {:.0} %) and the highest beyond: {} (mean 2 to 25 Hz {:.4}; the highest is for {:.0} %).\n", verdict(argmin(&at_res) == 4), at_res[4], DAMPING_RATIOS[argmin(&at_res)] * 100.0, verdict(argmax(&beyond) == 4), beyond[4], DAMPING_RATIOS[argmax(&beyond)] * 100.0));
    md.push_str(&format!("- 100 % damping: low at resonance ({:.4} near 1 Hz), higher beyond ({:.4} mean 2 to 25 Hz, against {:.4} for 20 %): {}.\n", at_res[3], beyond[3], beyond[1], verdict(at_res[3] < at_res[1] && beyond[3] > beyond[1])));
    let best_peak = argmin(&peak_max);
    md.push_str(&format!("- 40 % is the best compromise (less gain at resonance and beyond than the others): judged by the largest gain anywhere from 0.2 to 25 Hz, the least is for {:.0} % ({:.4}; 40 %: {:.4}); beyond resonance 40 % gives {:.4} against {:.4} for 10 %: {} -- 40 % lowers the resonance peak but raises the gain above it relative to lighter damping, so it is a compromise, not best on both counts.\n\n", DAMPING_RATIOS[best_peak] * 100.0, peak_max[best_peak], peak_max[2], beyond[2], beyond[0], verdict(argmin(&at_res) == 2 && argmin(&beyond) == 2)));
    let damp_curves: Vec<Curve> = fam_43
        .iter()
        .enumerate()
        .flat_map(|(i, r)| {
            vec![
                Curve::thin(
                    &format!("{} analytic", r.case.label),
                    analytic_curve(&r.case.params, Output::SprungDisplacement, |_, g| g),
                    i,
                ),
                Curve::markers(
                    &format!("{} measured", r.case.label),
                    gain_points(&r.analysis, Output::SprungDisplacement),
                    i,
                ),
            ]
        })
        .collect();
    pl(
        "4.3 response gain y2/r, damping 10 to 200 % of critical",
        "gain [m/m]",
        damp_curves.clone(),
        vec![],
        Scale::Linear,
        Scale::Linear,
    )
    .write_both(out, "4_3_damping")?;
    pl(
        "4.3 response gain y2/r, damping 10 to 200 % of critical",
        "gain [m/m]",
        damp_curves,
        vec![],
        Scale::Log,
        Scale::Log,
    )
    .write_both(out, "4_3_damping_log")?;

    // 4.4
    md.push_str("## 4.4 Sprung-mass acceleration against suspension travel, damping varied\n\nRoad 0.02 sin(3.14 t) (0.4997 Hz). Steady state: amplitudes from the sine fit of each recording; start-up: the largest |value| over the whole run from rest.\n\n![4.4 steady state](4_4_steady.png)\n![4.4 including the start-up](4_4_startup.png)\n\n");
    md.push_str("| stiffness ratio | paper Ks | our Ks | paper RR | our RR | paper fn [Hz] | our fn [Hz] |\n|---|---|---|---|---|---|---|\n");
    for (ratio, pks, prr, pfn) in [
        (5.0, 38000.0, 31666.66667, 1.663115105),
        (20.0, 9500.0, 9047.619048, 0.888972417),
    ] {
        let q = Params::new(290.0, 59.0, 190_000.0 / ratio, 1000.0, 190_000.0)?;
        md.push_str(&format!(
            "| {ratio} | {pks} | {:.3} | {prr} | {:.5} | {pfn} | {:.9} |\n",
            q.suspension_stiffness_n_per_m(),
            q.ride_rate_n_per_m(),
            q.natural_frequency_hz()
        ));
    }
    md.push_str("\n| ratio | damping | C [N s/m] | steady acc. [m/s^2] | analytic | steady travel [m] | analytic | start-up max acc. [m/s^2] | start-up max travel [m] |\n|---|---|---|---|---|---|---|---|---|\n");
    let g = |v: &Value, k: &str| v.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
    for v in rows_4_4 {
        md.push_str(&format!(
            "| {} | {:.0} % | {:.1} | {:.5} | {:.5} | {:.6} | {:.6} | {:.5} | {:.6} |\n",
            g(v, "stiffness_ratio"),
            100.0 * g(v, "damping_ratio"),
            g(v, "suspension_damping_n_s_per_m"),
            g(v, "steady_acceleration_amplitude_m_per_s2"),
            g(v, "analytic_acceleration_amplitude_m_per_s2"),
            g(v, "steady_travel_amplitude_m"),
            g(v, "analytic_travel_amplitude_m"),
            g(v, "startup_max_acceleration_m_per_s2"),
            g(v, "startup_max_travel_m")
        ));
    }
    let mut s44 = serde_json::Map::new();
    let mut steady_curves = Vec::new();
    let mut startup_curves = Vec::new();
    let mut steady_markers = Vec::new();
    let mut startup_markers = Vec::new();
    for (ci, ratio) in [5.0, 20.0].into_iter().enumerate() {
        let rows: Vec<&Value> = rows_4_4
            .iter()
            .filter(|v| g(v, "stiffness_ratio") == ratio)
            .collect();
        let pts = |ka: &str, kt: &str| {
            rows.iter()
                .map(|v| (g(v, kt), g(v, ka)))
                .collect::<Vec<_>>()
        };
        let steady = pts(
            "steady_acceleration_amplitude_m_per_s2",
            "steady_travel_amplitude_m",
        );
        let startup = pts("startup_max_acceleration_m_per_s2", "startup_max_travel_m");
        let opt = |v: &[(f64, f64)]| {
            v.iter()
                .enumerate()
                .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
                .map(|x| x.0)
                .unwrap_or(0)
        };
        let (os, ou) = (opt(&steady), opt(&startup));
        let zeta = |i: usize| g(rows[i], "damping_ratio");
        steady_markers.push(Marker {
            at: steady[os],
            label: format!("optimum, ratio {ratio}: {:.0} %", zeta(os) * 100.0),
            color: ci,
        });
        startup_markers.push(Marker {
            at: startup[ou],
            label: format!("optimum, ratio {ratio}: {:.0} %", zeta(ou) * 100.0),
            color: ci,
        });
        steady_curves.push(Curve::line(
            &format!("stiffness ratio {ratio}"),
            steady.clone(),
            ci,
        ));
        steady_curves.push(Curve::markers(
            &format!("ratio {ratio}, one point per damping"),
            steady.clone(),
            ci,
        ));
        startup_curves.push(Curve::line(
            &format!("stiffness ratio {ratio}"),
            startup.clone(),
            ci,
        ));
        startup_curves.push(Curve::markers(
            &format!("ratio {ratio}, one point per damping"),
            startup.clone(),
            ci,
        ));
        let interior = |i: usize, n: usize| i > 0 && i + 1 < n;
        // Below the optimum: acc and travel both larger; above: acc larger, travel smaller.
        let sides = |v: &[(f64, f64)], o: usize| {
            // Vacuous at an end of the range: nothing was run on that side of the optimum.
            let below = o > 0 && (0..o).all(|i| v[i].1 > v[o].1 && v[i].0 > v[o].0);
            let above =
                o + 1 < v.len() && (o + 1..v.len()).all(|i| v[i].1 > v[o].1 && v[i].0 < v[o].0);
            (below, above)
        };
        let (sb, sa) = sides(&steady, os);
        let (ub, ua) = sides(&startup, ou);
        s44.insert(format!("ratio_{ratio:.0}"), json!({
            "steady_optimum_damping_ratio": zeta(os),
            "steady_optimum_interior": interior(os, steady.len()),
            "steady_max_travel_m": steady.iter().map(|x| x.0).fold(0.0, f64::max),
            "steady_max_acceleration_m_per_s2": steady.iter().map(|x| x.1).fold(0.0, f64::max),
            "startup_optimum_damping_ratio": zeta(ou),
            "startup_optimum_interior": interior(ou, startup.len()),
            "startup_max_travel_m": startup.iter().map(|x| x.0).fold(0.0, f64::max),
            "startup_max_acceleration_m_per_s2": startup.iter().map(|x| x.1).fold(0.0, f64::max),
            "steady_less_damping_more_acc_and_travel": sb, "steady_more_damping_more_acc_less_travel": sa,
            "startup_less_damping_more_acc_and_travel": ub, "startup_more_damping_more_acc_less_travel": ua,
        }));
    }
    let r5 = &s44["ratio_5"];
    let r20 = &s44["ratio_20"];
    let b = |v: &Value, k: &str| v.get(k).and_then(Value::as_bool).unwrap_or(false);
    for (label, prefix) in [
        ("steady state", "steady"),
        ("including the start-up from rest", "startup"),
    ] {
        md.push_str(&format!("\nConclusions, {label}:\n\n"));
        let k = |s: &str| format!("{prefix}_{s}");
        md.push_str(&format!("- The largest suspension travel is much smaller for ratio 5 than for ratio 20: {} ({:.5} m against {:.5} m).\n", verdict(g(r5, &k("max_travel_m")) < g(r20, &k("max_travel_m"))), g(r5, &k("max_travel_m")), g(r20, &k("max_travel_m"))));
        md.push_str(&format!("- The largest sprung-mass acceleration is larger for ratio 5: {} ({:.4} against {:.4} m/s^2).\n", verdict(g(r5, &k("max_acceleration_m_per_s2")) > g(r20, &k("max_acceleration_m_per_s2"))), g(r5, &k("max_acceleration_m_per_s2")), g(r20, &k("max_acceleration_m_per_s2"))));
        md.push_str(&format!("- Both have an optimum (lowest point) inside the damping range: {} (ratio 5: {:.0} %, ratio 20: {:.0} %, of {:.0} to {:.0} %).\n", verdict(b(r5, &k("optimum_interior")) && b(r20, &k("optimum_interior"))), 100.0 * g(r5, &k("optimum_damping_ratio")), 100.0 * g(r20, &k("optimum_damping_ratio")), 100.0 * SECTION_4_4_DAMPING_RATIOS[0], 100.0 * SECTION_4_4_DAMPING_RATIOS[SECTION_4_4_DAMPING_RATIOS.len() - 1]));
        md.push_str(&format!("- Less damping than the optimum: more acceleration and more travel: {} (ratio 5: {}, ratio 20: {}).\n", verdict(b(r5, &k("less_damping_more_acc_and_travel")) && b(r20, &k("less_damping_more_acc_and_travel"))), b(r5, &k("less_damping_more_acc_and_travel")), b(r20, &k("less_damping_more_acc_and_travel"))));
        md.push_str(&format!("- More damping than the optimum: more acceleration, less travel: {} (ratio 5: {}, ratio 20: {}).\n", verdict(b(r5, &k("more_damping_more_acc_less_travel")) && b(r20, &k("more_damping_more_acc_less_travel"))), b(r5, &k("more_damping_more_acc_less_travel")), b(r20, &k("more_damping_more_acc_less_travel"))));
    }
    let xy = |title: &str, x_label: &str, curves: Vec<Curve>, markers: Vec<Marker>| Plot {
        title: title.into(),
        x_label: x_label.into(),
        y_label: "sprung-mass acceleration amplitude / largest |y2''| [m/s^2]".into(),
        x_scale: Scale::Log,
        y_scale: Scale::Linear,
        curves,
        markers,
    };
    xy(
        "4.4 steady state, road 0.02 sin(3.14 t), damping 5 to 300 %",
        "suspension travel amplitude [m]",
        steady_curves,
        steady_markers,
    )
    .write_both(out, "4_4_steady")?;
    xy(
        "4.4 largest values including the start-up from rest",
        "largest |suspension travel| [m]",
        startup_curves,
        startup_markers,
    )
    .write_both(out, "4_4_startup")?;
    md.push_str(&format!("\n## Conclusion (section 5)\n\n- Lower natural frequency, less transmissibility and mean square acceleration: {} (see 4.1 and 4.2).\n- About 40 % damping is the best compromise: see 4.3 for what holds of it.\n", verdict(increasing && msa_b.windows(2).all(|w| w[1] > w[0]))));
    write(&out.join("report.md"), &md)?;
    let summary = json!({
        "output_folder": out.display().to_string(),
        "wall_s": wall_s,
        "simulated_steps": total_steps,
        "worst_relative_gain_error": worst,
        "section_4_1": {"parameters": params_json(&p), "peaks": base.peaks.iter().map(peak_json).collect::<Vec<_>>(), "lowest_frequency_hz": first.0, "gain_at_lowest_frequency_m_per_m": first.1, "highest_frequency_hz": last.0, "gain_at_highest_frequency_m_per_m": last.1},
        "section_4_2": family_json,
        "section_4_3": damping_json,
        "section_4_4": {"runs": rows_4_4, "summary": s44},
        "report": out.join("report.md").display().to_string(),
    });
    write(
        &out.join("study.json"),
        &serde_json::to_string_pretty(&summary).unwrap_or_default(),
    )?;
    Ok(summary)
}
