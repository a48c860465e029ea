//! `quarter-car analyze`: gain and phase of every output from a recording (stepped-sine fits or
//! H1 with coherence) beside the analytic values; table, CSV, JSON and plots.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use serde::Serialize;

use quarter_car::analysis::gain::{self, Analysis, Estimate, Method, Options, SettleBy};
use quarter_car::analysis::plot::{Curve, Plot, Scale};
use quarter_car::model::{frequency_response, Output};
use quarter_car::record::closed_loop::ClosedLoopSummary;
use quarter_car::record::metadata::ParamReport;
use quarter_car::record::Recording;
use quarter_car::report::Keyed;

use super::output::{print_csv, print_json};

/// The estimator of `analyze`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// From the data (and the recording's road source, as a hint).
    Auto,
    /// Sine fits per constant-frequency segment.
    Sine,
    /// H1 from averaged spectra, with the coherence.
    H1,
}

/// One estimate: a row of `--csv` and of the H1 table alike.
#[derive(Debug, Serialize)]
struct EstimateRow {
    frequency_hz: f64,
    output: &'static str,
    gain: f64,
    analytic_gain: f64,
    relative_gain_error: f64,
    phase_deg: f64,
    analytic_phase_deg: f64,
    phase_error_deg: f64,
    coherence: Option<f64>,
}

/// `quarter-car analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// The recording (MCAP, as `simulate --out`, `simulate-road` or the node write it).
    pub file: PathBuf,
    /// QuarterCarState topic to analyse [default: the first one].
    #[arg(long, value_name = "TOPIC")]
    pub topic: Option<String>,
    /// Estimator.
    #[arg(long, value_enum, default_value_t = MethodArg::Auto)]
    pub method: MethodArg,
    /// H1: Welch segment length [s] [default: about 32 s (shorter for short runs); for a chirp, the largest power of two of samples up to a third of the run].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub segment_s: Option<f64>,
    /// H1: most frequencies reported (log-spaced picks of the bins).
    #[arg(long, value_name = "N", default_value_t = 200)]
    pub max_points: usize,
    /// Write gain plots (PNG and SVG, linear and log axes, analytic curve drawn) into this folder.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long, conflicts_with = "csv")]
    pub json: bool,
    /// Print the estimates as CSV on stdout.
    #[arg(long)]
    pub csv: bool,
}

/// One estimate in `--json`: the gains keyed with their unit (`gain_m_per_m`, `gain_per_s2`).
#[derive(Serialize)]
struct EstimateDocument {
    #[serde(flatten)]
    gain: Keyed<f64>,
    #[serde(flatten)]
    analytic_gain: Keyed<f64>,
    relative_gain_error: f64,
    phase_deg: f64,
    analytic_phase_deg: f64,
    phase_error_deg: f64,
    /// H1 only.
    #[serde(skip_serializing_if = "Option::is_none")]
    coherence: Option<f64>,
}

impl EstimateDocument {
    fn of(e: &Estimate) -> Self {
        let suffix = e.output.gain_key_suffix();
        Self {
            gain: Keyed(format!("gain_{suffix}"), e.gain),
            analytic_gain: Keyed(format!("analytic_gain_{suffix}"), e.analytic_gain),
            relative_gain_error: e.relative_gain_error(),
            phase_deg: e.phase_deg,
            analytic_phase_deg: e.analytic_phase_deg,
            phase_error_deg: e.phase_error_deg(),
            coherence: e.coherence,
        }
    }
}

/// The largest |relative gain error| per output (H1: where the coherence exceeds 0.99).
fn worst_errors(a: &Analysis) -> BTreeMap<&'static str, (f64, usize)> {
    let mut out = BTreeMap::new();
    for o in Output::ALL {
        let es: Vec<Estimate> = a
            .estimates(o)
            .into_iter()
            .filter(|e| e.analytic_gain > 0.0 && e.coherence.is_none_or(|c| c > 0.99))
            .collect();
        let worst = es
            .iter()
            .map(|e| e.relative_gain_error().abs())
            .fold(0.0, f64::max);
        out.insert(o.name(), (worst, es.len()));
    }
    out
}

/// `analyze --json` (INTERFACE.md).
#[derive(Serialize)]
struct AnalysisDocument<'a> {
    file: String,
    topic: &'a str,
    method: &'static str,
    method_reason: &'a str,
    dt_s: f64,
    parameters: Option<ParamReport>,
    segments: Vec<SegmentDocument<'a>>,
    spectra: Vec<SpectrumDocument>,
    summary: BTreeMap<&'static str, WorstDocument>,
    excluded: Vec<ExcludedDocument<'a>>,
    notes: &'a [String],
    warnings: &'a [String],
    states: usize,
    closed_loop: Option<&'a ClosedLoopSummary>,
    timing: TimingDocument,
}

/// A stepped-sine segment.
#[derive(Serialize)]
struct SegmentDocument<'a> {
    frequency_hz: f64,
    measured_frequency_hz: f64,
    first_step: u64,
    last_step: u64,
    fit_first_step: u64,
    fit_last_step: u64,
    settle_s: f64,
    window_s: f64,
    cycles: usize,
    settled_by: &'static str,
    change_per_cycle: Option<f64>,
    settle_rule: String,
    model_settle_s: Option<f64>,
    warning: &'a Option<String>,
    half_window_spread: f64,
    outputs: BTreeMap<&'static str, EstimateDocument>,
}

/// An H1 spectrum: per output, one column per quantity over `frequency_hz`.
#[derive(Serialize)]
struct SpectrumDocument {
    first_step: u64,
    last_step: u64,
    skipped_s: f64,
    from_rest: bool,
    segment_s: f64,
    resolution_hz: f64,
    averages: usize,
    band_hz: [f64; 2],
    bins_between_lines_left_out: usize,
    parameters: ParamReport,
    frequency_hz: Vec<f64>,
    outputs: BTreeMap<&'static str, SpectrumColumns>,
}

/// One output's columns of an H1 spectrum.
#[derive(Serialize)]
struct SpectrumColumns {
    #[serde(flatten)]
    gain: Keyed<Vec<f64>>,
    #[serde(flatten)]
    analytic_gain: Keyed<Vec<f64>>,
    relative_gain_error: Vec<f64>,
    phase_deg: Vec<f64>,
    analytic_phase_deg: Vec<f64>,
    coherence: Vec<f64>,
}

/// The largest |relative gain error| of one output.
#[derive(Serialize)]
struct WorstDocument {
    max_abs_relative_gain_error: f64,
    estimates: usize,
}

/// Steps left out, and why.
#[derive(Serialize)]
struct ExcludedDocument<'a> {
    first_step: u64,
    last_step: u64,
    reason: &'a str,
}

#[derive(Serialize)]
struct TimingDocument {
    read_decode_s: f64,
    analysis_s: f64,
}

/// `analyze --json` of a closed loop from which no gain can be estimated.
#[derive(Serialize)]
struct ClosedLoopOnlyDocument<'a> {
    file: String,
    method: Option<&'static str>,
    segments: Vec<SegmentDocument<'a>>,
    spectra: Vec<SpectrumDocument>,
    closed_loop: &'a ClosedLoopSummary,
    notes: [String; 1],
}

impl SegmentDocument<'_> {
    fn of(s: &gain::SineSegment) -> SegmentDocument<'_> {
        let (settled_by, change_per_cycle) = match s.settled_by {
            SettleBy::Model => ("model", None),
            SettleBy::Data { change_per_cycle } => ("data", Some(change_per_cycle)),
        };
        SegmentDocument {
            frequency_hz: s.frequency_hz,
            measured_frequency_hz: s.measured_frequency_hz,
            first_step: s.steps.0,
            last_step: s.steps.1,
            fit_first_step: s.fit_steps.0,
            fit_last_step: s.fit_steps.1,
            settle_s: s.settle_s,
            window_s: s.window_s,
            cycles: s.cycles,
            settled_by,
            change_per_cycle,
            settle_rule: s.settle_rule(),
            model_settle_s: s.model_settle_s,
            warning: &s.warning,
            half_window_spread: s.half_window_spread,
            outputs: s
                .estimates
                .iter()
                .map(|e| (e.output.name(), EstimateDocument::of(e)))
                .collect(),
        }
    }
}

impl SpectrumDocument {
    fn of(s: &gain::Spectrum) -> Self {
        let outputs = Output::ALL
            .iter()
            .enumerate()
            .map(|(k, o)| {
                let suffix = o.gain_key_suffix();
                let col = |f: &dyn Fn(&Estimate) -> f64| -> Vec<f64> {
                    s.estimates.iter().map(|e| f(&e[k])).collect()
                };
                let columns = SpectrumColumns {
                    gain: Keyed(format!("gain_{suffix}"), col(&|e| e.gain)),
                    analytic_gain: Keyed(
                        format!("analytic_gain_{suffix}"),
                        col(&|e| e.analytic_gain),
                    ),
                    relative_gain_error: col(&|e| e.relative_gain_error()),
                    phase_deg: col(&|e| e.phase_deg),
                    analytic_phase_deg: col(&|e| e.analytic_phase_deg),
                    coherence: col(&|e| e.coherence.unwrap_or(f64::NAN)),
                };
                (o.name(), columns)
            })
            .collect();
        Self {
            first_step: s.steps.0,
            last_step: s.steps.1,
            skipped_s: s.skipped_s,
            from_rest: s.from_rest,
            segment_s: s.segment_s,
            resolution_hz: s.resolution_hz,
            averages: s.averages,
            band_hz: [s.band_hz.0, s.band_hz.1],
            bins_between_lines_left_out: s.between_lines,
            parameters: ParamReport::of(&s.params),
            frequency_hz: s.estimates.iter().map(|e| e[0].frequency_hz).collect(),
            outputs,
        }
    }
}

/// What `analyze --json` prints besides the analysis.
struct Extras<'a> {
    states: usize,
    closed_loop: Option<&'a ClosedLoopSummary>,
    timing: TimingDocument,
}

fn analysis_document<'a>(
    path: &Path,
    topic: &'a str,
    a: &'a Analysis,
    extras: Extras<'a>,
) -> AnalysisDocument<'a> {
    let params = a
        .segments
        .first()
        .map(|s| s.params)
        .or(a.spectra.first().map(|s| s.params));
    AnalysisDocument {
        file: path.display().to_string(),
        topic,
        method: a.method.name(),
        method_reason: &a.method_reason,
        dt_s: a.dt_s,
        parameters: params.as_ref().map(ParamReport::of),
        segments: a.segments.iter().map(SegmentDocument::of).collect(),
        spectra: a.spectra.iter().map(SpectrumDocument::of).collect(),
        summary: worst_errors(a)
            .into_iter()
            .map(|(k, (w, n))| {
                (
                    k,
                    WorstDocument {
                        max_abs_relative_gain_error: w,
                        estimates: n,
                    },
                )
            })
            .collect(),
        excluded: a
            .excluded
            .iter()
            .map(|e| ExcludedDocument {
                first_step: e.steps.0,
                last_step: e.steps.1,
                reason: &e.reason,
            })
            .collect(),
        notes: &a.notes,
        warnings: &a.warnings,
        states: extras.states,
        closed_loop: extras.closed_loop,
        timing: extras.timing,
    }
}

fn plots(dir: &Path, a: &Analysis) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the plot folder {}", dir.display()))?;
    let params = a
        .segments
        .first()
        .map(|s| s.params)
        .or(a.spectra.first().map(|s| s.params));
    let mut written = Vec::new();
    for o in Output::ALL {
        let es = a.estimates(o);
        let (lo, hi) = es.iter().fold((f64::INFINITY, 0.0f64), |m, e| {
            (m.0.min(e.frequency_hz), m.1.max(e.frequency_hz))
        });
        let mut curves = Vec::new();
        if let Some(p) = params {
            let n = 400;
            let pts: Vec<(f64, f64)> = (0..=n)
                .map(|i| lo * (hi / lo).powf(i as f64 / n as f64))
                .map(|f| (f, frequency_response(&p, o, f).norm()))
                .collect();
            curves.push(Curve::line("analytic", pts, 0));
        }
        let label = match a.method {
            Method::SteppedSine => "sine fit per segment".to_string(),
            Method::H1 => "H1 estimate".to_string(),
        };
        curves.push(Curve::markers(
            &label,
            es.iter().map(|e| (e.frequency_hz, e.gain)).collect(),
            1,
        ));
        if a.method == Method::H1 {
            let coherent: Vec<(f64, f64)> = es
                .iter()
                .filter(|e| e.coherence.unwrap_or(0.0) > 0.99)
                .map(|e| (e.frequency_hz, e.gain))
                .collect();
            curves.push(Curve::markers("coherence > 0.99", coherent, 2));
        }
        for (scale, stem) in [
            (Scale::Linear, format!("{}_gain", o.name())),
            (Scale::Log, format!("{}_gain_log", o.name())),
        ] {
            let plot = Plot {
                title: format!("{} / road", o.name()),
                x_label: "frequency [Hz]".into(),
                y_label: format!("gain [{}]", o.gain_unit()),
                x_scale: scale,
                y_scale: scale,
                curves: curves.clone(),
                markers: vec![],
            };
            written.extend(plot.write_both(dir, &stem)?.0);
        }
    }
    Ok(written)
}

/// A closed-loop recording from which no gain can be estimated: its closed loop alone, and
/// why there is no gain.
fn closed_loop_only(args: &AnalyzeArgs, summary: &ClosedLoopSummary, why: &str) -> Result<()> {
    let note = format!("no gain estimated: {why}");
    if args.json {
        return print_json(&ClosedLoopOnlyDocument {
            file: args.file.display().to_string(),
            method: None,
            segments: Vec::new(),
            spectra: Vec::new(),
            closed_loop: summary,
            notes: [note],
        });
    }
    if args.csv {
        bail!("{}: {note}; no estimates for --csv", args.file.display());
    }
    println!("{}: a closed loop; {note}", args.file.display());
    for line in summary.lines() {
        println!("  {line}");
    }
    Ok(())
}

/// `quarter-car analyze`.
pub fn run(args: &AnalyzeArgs) -> Result<()> {
    let started = std::time::Instant::now();
    let spinner = super::output::progress::spinner("analyze");
    spinner.set_message(format!("reading {}", args.file.display()));
    let recording = Recording::open(&args.file)?;
    // A closed loop: the force or damping over time beside the states, whether or not a gain
    // can be estimated (a controller on a flat road excites no road gain).
    let closed_loop = quarter_car::record::closed_loop::summarize(&recording)?;
    if let Some((cl, applied, _)) = &closed_loop {
        if let Some(dir) = &args.plot {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create the plot folder {}", dir.display()))?;
            let (_, states) = recording.states(args.topic.as_deref())?;
            let written =
                quarter_car::analysis::closed_loop::time_plots(dir, &states, cl, applied)?;
            log::info!(
                "wrote {} closed-loop plots into {}",
                written.len(),
                dir.display()
            );
        }
    }
    let input = match (gain::load(&recording, args.topic.as_deref()), &closed_loop) {
        (Ok(input), _) => input,
        (Err(e), Some((_, _, summary))) => {
            spinner.finish_and_clear();
            return closed_loop_only(args, summary, &format!("{e:#}"));
        }
        (Err(e), None) => return Err(e.into()),
    };
    let read_s = started.elapsed().as_secs_f64();
    let topic = recording
        .find_channel(
            quarter_car::record::schema::QUARTER_CAR_STATE.name,
            args.topic.as_deref(),
        )
        .map(|c| c.topic)
        .unwrap_or_default();
    let options = Options {
        method: match args.method {
            MethodArg::Auto => None,
            MethodArg::Sine => Some(Method::SteppedSine),
            MethodArg::H1 => Some(Method::H1),
        },
        segment_s: args.segment_s,
        max_points: args.max_points,
        ..Options::default()
    };
    if let Some(s) = args.segment_s {
        if !(s.is_finite() && s > 0.0) {
            bail!("--segment-s {s} is invalid: it must be finite and greater than 0");
        }
    }
    let analysis_started = std::time::Instant::now();
    spinner.set_message(format!(
        "estimating gains from {} states",
        input.series.len()
    ));
    let a = match (gain::analyze(&input, &options), &closed_loop) {
        (Ok(a), _) => a,
        (Err(e), Some((_, _, summary))) => {
            spinner.finish_and_clear();
            return closed_loop_only(args, summary, &e.to_string());
        }
        (Err(e), None) => {
            return Err(e).with_context(|| format!("{}: no gain estimated", args.file.display()))
        }
    };
    let analysis_s = analysis_started.elapsed().as_secs_f64();
    spinner.finish_and_clear();
    for n in &a.notes {
        log::info!("note: {n}");
    }
    for e in &a.excluded {
        log::info!("left out: steps {}..{}: {}", e.steps.0, e.steps.1, e.reason);
    }
    if args.json || args.csv {
        for w in &a.warnings {
            log::warn!("{w}");
        }
    }
    if let Some(dir) = &args.plot {
        let written = plots(dir, &a)?;
        log::info!("wrote {} plots into {}", written.len(), dir.display());
    }
    if args.json {
        let extras = Extras {
            states: input.series.len(),
            closed_loop: closed_loop.as_ref().map(|(_, _, s)| s),
            timing: TimingDocument {
                read_decode_s: read_s,
                analysis_s,
            },
        };
        return print_json(&analysis_document(&args.file, &topic, &a, extras));
    }
    let mut out = std::io::stdout().lock();
    // Every estimate, by frequency: the rows of --csv and of the H1 table.
    let mut rows: Vec<EstimateRow> = Output::ALL
        .iter()
        .flat_map(|&o| a.estimates(o))
        .map(|e| EstimateRow {
            frequency_hz: e.frequency_hz,
            output: e.output.name(),
            gain: e.gain,
            analytic_gain: e.analytic_gain,
            relative_gain_error: e.relative_gain_error(),
            phase_deg: e.phase_deg,
            analytic_phase_deg: e.analytic_phase_deg,
            phase_error_deg: e.phase_error_deg(),
            coherence: e.coherence,
        })
        .collect();
    rows.sort_by(|x, y| x.frequency_hz.total_cmp(&y.frequency_hz));
    if args.csv {
        drop(out);
        return print_csv(&rows);
    }
    writeln!(
        out,
        "{} ({}): {} estimate, {}",
        args.file.display(),
        topic,
        a.method.name(),
        a.method_reason
    )?;
    match a.method {
        Method::SteppedSine => {
            writeln!(
                out,
                "{} segments; sine fits over whole cycles once settled",
                a.segments.len()
            )?;
            writeln!(
                out,
                "{:>10} {:>7} {:>8} {:>10} {:<22} {:>14} {:>14} {:>10} {:>9} {:>9}",
                "f [Hz]",
                "cycles",
                "settle[s]",
                "settled by",
                "output",
                "gain",
                "analytic",
                "rel.err",
                "phase",
                "analytic"
            )?;
            for s in &a.segments {
                for e in &s.estimates {
                    writeln!(
                        out,
                        "{:>10.4} {:>7} {:>8.2} {:>10} {:<22} {:>14.8} {:>14.8} {:>10.2e} {:>9.3} {:>9.3}",
                        s.frequency_hz,
                        s.cycles,
                        s.settle_s,
                        match s.settled_by {
                            SettleBy::Model => "model",
                            SettleBy::Data { .. } => "data",
                        },
                        e.output.name(),
                        e.gain,
                        e.analytic_gain,
                        e.relative_gain_error(),
                        e.phase_deg,
                        e.analytic_phase_deg
                    )?;
                }
            }
            writeln!(out, "settling per segment:")?;
            for s in &a.segments {
                writeln!(
                    out,
                    "  {:.4} Hz: {} cycles after {:.2} s; {}",
                    s.frequency_hz,
                    s.cycles,
                    s.settle_s,
                    s.settle_rule()
                )?;
            }
        }
        Method::H1 => {
            for s in &a.spectra {
                writeln!(
                    out,
                    "H1 over steps {}..{}: {} Welch segments of {:.3} s (Hann, 50 % overlap), resolution {:.4} Hz, first {:.2} s skipped for the transient, band {:.3} to {:.3} Hz",
                    s.steps.0, s.steps.1, s.averages, s.segment_s, s.resolution_hz, s.skipped_s, s.band_hz.0, s.band_hz.1
                )?;
            }
            writeln!(
                out,
                "{:>10} {:<22} {:>14} {:>14} {:>10} {:>9} {:>9} {:>10}",
                "f [Hz]", "output", "gain", "analytic", "rel.err", "phase", "analytic", "coherence"
            )?;
            for e in &rows {
                writeln!(
                    out,
                    "{:>10.4} {:<22} {:>14.8} {:>14.8} {:>10.2e} {:>9.3} {:>9.3} {:>10.6}",
                    e.frequency_hz,
                    e.output,
                    e.gain,
                    e.analytic_gain,
                    e.relative_gain_error,
                    e.phase_deg,
                    e.analytic_phase_deg,
                    e.coherence.unwrap_or(f64::NAN)
                )?;
            }
        }
    }
    writeln!(
        out,
        "largest |relative gain error| per output{}:",
        if a.method == Method::H1 {
            " where the coherence exceeds 0.99"
        } else {
            ""
        }
    )?;
    for (name, (w, n)) in worst_errors(&a) {
        writeln!(out, "  {name:<22} {w:.3e} over {n} estimates")?;
    }
    for w in &a.warnings {
        writeln!(out, "warning: {w}")?;
    }
    for n in &a.notes {
        writeln!(out, "note: {n}")?;
    }
    if let Some((_, _, summary)) = &closed_loop {
        writeln!(
            out,
            "closed loop (the analytic gains above are the passive car's; this car had its damper from the commands):"
        )?;
        for line in summary.lines() {
            writeln!(out, "  {line}")?;
        }
    }
    if !a.excluded.is_empty() {
        writeln!(out, "left out:")?;
        for e in &a.excluded {
            writeln!(out, "  steps {}..{}: {}", e.steps.0, e.steps.1, e.reason)?;
        }
    }
    Ok(())
}
