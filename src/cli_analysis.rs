//! `quarter-car analyze`, `quarter-car study` and `quarter-car simulate-road`: clap arguments and
//! the commands that print (text by default, `--json` or `--csv` on request).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use serde_json::{json, Value};

use quarter_car::analysis::gain::{self, Analysis, Estimate, Method, Options, SettleBy};
use quarter_car::analysis::plot::{Curve, Plot, Scale};
use quarter_car::model::{frequency_response, Integrator, Output, Params};
use quarter_car::record::Recording;
use quarter_car::road::{self, Road};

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

/// `quarter-car study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// Output folder for the recordings, plots, report.md and study.json.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Print the study's numbers as one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
    /// Keep every case's MCAP recording in DIR (about 650 MB in all); by default each is removed
    /// once analysed.
    #[arg(long)]
    pub keep_recordings: bool,
}

/// The road of `simulate-road`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RoadArg {
    /// A chirp (linear or logarithmic sweep).
    Chirp,
    /// An ISO 8608 random road driven at constant speed.
    Iso8608,
}

/// The chirp's sweep law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SweepArg {
    /// f(t) linear in t.
    Linear,
    /// Equal time per octave.
    Logarithmic,
}

/// `quarter-car simulate-road`.
#[derive(Debug, Args)]
pub struct SimulateRoadArgs {
    #[command(flatten)]
    pub params: crate::cli::ParamArgs,
    #[command(flatten)]
    pub suspension: crate::cli_optimize::SuspensionArgs,
    /// The road.
    #[arg(long, value_enum)]
    pub road: RoadArg,
    /// Simulated time [s].
    #[arg(
        long,
        value_name = "S",
        default_value_t = 400.0,
        allow_negative_numbers = true
    )]
    pub duration: f64,
    /// Chirp amplitude [m].
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.02,
        allow_negative_numbers = true
    )]
    pub amplitude: f64,
    /// Chirp start frequency [Hz].
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 0.2,
        allow_negative_numbers = true
    )]
    pub chirp_start_hz: f64,
    /// Chirp end frequency [Hz].
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 30.0,
        allow_negative_numbers = true
    )]
    pub chirp_end_hz: f64,
    /// Chirp sweep duration [s] [default: three quarters of the run; the road then stays at the
    /// end frequency, so the last Welch windows still see the top of the sweep].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub chirp_duration: Option<f64>,
    /// Chirp sweep law.
    #[arg(long, value_enum, default_value_t = SweepArg::Logarithmic)]
    pub sweep: SweepArg,
    /// ISO 8608 roughness class, A (very good) to H (`--iso-class` still works: its first name).
    #[arg(long, value_name = "A..H", default_value = "C", alias = "iso-class")]
    pub road_class: String,
    /// Vehicle speed over the ISO road [m/s].
    #[arg(
        long,
        value_name = "M_PER_S",
        default_value_t = 20.0,
        allow_negative_numbers = true
    )]
    pub speed: f64,
    /// Seed of the ISO road.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Integration step [s].
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.001,
        allow_negative_numbers = true
    )]
    pub dt: f64,
    /// The recording to write.
    #[arg(long, value_name = "FILE.mcap")]
    pub out: PathBuf,
    /// Replace the --out file if it exists (else an existing file is an error).
    #[arg(long)]
    pub force: bool,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

use crate::cli::print_json;

fn estimate_json(e: &Estimate) -> Value {
    let suffix = e.output.gain_key_suffix();
    let mut v = json!({
        format!("gain_{suffix}"): e.gain,
        format!("analytic_gain_{suffix}"): e.analytic_gain,
        "relative_gain_error": e.relative_gain_error(),
        "phase_deg": e.phase_deg,
        "analytic_phase_deg": e.analytic_phase_deg,
        "phase_error_deg": e.phase_error_deg(),
    });
    if let Some(c) = e.coherence {
        v["coherence"] = json!(c);
    }
    v
}

fn params_value(p: &Params) -> Value {
    crate::cli::params_json(p)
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

fn analysis_json(path: &Path, topic: &str, a: &Analysis) -> Value {
    let segments: Vec<Value> = a
        .segments
        .iter()
        .map(|s| {
            let outputs: serde_json::Map<String, Value> = s
                .estimates
                .iter()
                .map(|e| (e.output.name().to_string(), estimate_json(e)))
                .collect();
            let (settled_by, change) = match s.settled_by {
                SettleBy::Model => ("model", None),
                SettleBy::Data { change_per_cycle } => ("data", Some(change_per_cycle)),
            };
            json!({
                "frequency_hz": s.frequency_hz,
                "measured_frequency_hz": s.measured_frequency_hz,
                "first_step": s.steps.0, "last_step": s.steps.1,
                "fit_first_step": s.fit_steps.0, "fit_last_step": s.fit_steps.1,
                "settle_s": s.settle_s, "window_s": s.window_s, "cycles": s.cycles,
                "settled_by": settled_by, "change_per_cycle": change,
                "settle_rule": s.settle_rule(), "model_settle_s": s.model_settle_s,
                "warning": s.warning,
                "half_window_spread": s.half_window_spread,
                "outputs": outputs,
            })
        })
        .collect();
    let spectra: Vec<Value> = a
        .spectra
        .iter()
        .map(|s| {
            let mut outputs = serde_json::Map::new();
            for (k, o) in Output::ALL.iter().enumerate() {
                let suffix = o.gain_key_suffix();
                let col = |f: &dyn Fn(&Estimate) -> f64| s.estimates.iter().map(|e| f(&e[k])).collect::<Vec<f64>>();
                outputs.insert(o.name().into(), json!({
                    format!("gain_{suffix}"): col(&|e| e.gain),
                    format!("analytic_gain_{suffix}"): col(&|e| e.analytic_gain),
                    "relative_gain_error": col(&|e| e.relative_gain_error()),
                    "phase_deg": col(&|e| e.phase_deg),
                    "analytic_phase_deg": col(&|e| e.analytic_phase_deg),
                    "coherence": col(&|e| e.coherence.unwrap_or(f64::NAN)),
                }));
            }
            json!({
                "first_step": s.steps.0, "last_step": s.steps.1,
                "skipped_s": s.skipped_s, "from_rest": s.from_rest, "segment_s": s.segment_s, "resolution_hz": s.resolution_hz,
                "averages": s.averages, "band_hz": [s.band_hz.0, s.band_hz.1], "bins_between_lines_left_out": s.between_lines,
                "parameters": params_value(&s.params),
                "frequency_hz": s.estimates.iter().map(|e| e[0].frequency_hz).collect::<Vec<_>>(),
                "outputs": outputs,
            })
        })
        .collect();
    let worst: serde_json::Map<String, Value> = worst_errors(a)
        .into_iter()
        .map(|(k, (w, n))| {
            (
                k.to_string(),
                json!({"max_abs_relative_gain_error": w, "estimates": n}),
            )
        })
        .collect();
    let params = a
        .segments
        .first()
        .map(|s| s.params)
        .or(a.spectra.first().map(|s| s.params));
    json!({
        "file": path.display().to_string(),
        "topic": topic,
        "method": a.method.name(),
        "method_reason": a.method_reason,
        "dt_s": a.dt_s,
        "parameters": params.as_ref().map(params_value),
        "segments": segments,
        "spectra": spectra,
        "summary": worst,
        "excluded": a.excluded.iter().map(|e| json!({"first_step": e.steps.0, "last_step": e.steps.1, "reason": e.reason})).collect::<Vec<_>>(),
        "notes": a.notes,
        "warnings": a.warnings,
    })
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

/// `quarter-car analyze`.
pub fn analyze(args: &AnalyzeArgs) -> Result<()> {
    let started = std::time::Instant::now();
    let spinner = crate::cli_progress::spinner("analyze");
    spinner.set_message(format!("reading {}", args.file.display()));
    let recording = Recording::open(&args.file)?;
    let input = gain::load(&recording, args.topic.as_deref())?;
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
    let a = gain::analyze(&input, &options)
        .with_context(|| format!("{}: no gain estimated", args.file.display()))?;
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
        let mut doc = analysis_json(&args.file, &topic, &a);
        doc["states"] = json!(input.series.len());
        doc["timing"] = json!({"read_decode_s": read_s, "analysis_s": analysis_s});
        return print_json(&doc);
    }
    let mut out = std::io::stdout().lock();
    let rows = || {
        Output::ALL
            .iter()
            .flat_map(|&o| a.estimates(o))
            .collect::<Vec<_>>()
    };
    if args.csv {
        writeln!(out, "frequency_hz,output,gain,analytic_gain,relative_gain_error,phase_deg,analytic_phase_deg,phase_error_deg,coherence")?;
        let mut all = rows();
        all.sort_by(|x, y| x.frequency_hz.total_cmp(&y.frequency_hz));
        for e in all {
            writeln!(
                out,
                "{},{},{},{},{},{},{},{},{}",
                e.frequency_hz,
                e.output.name(),
                e.gain,
                e.analytic_gain,
                e.relative_gain_error(),
                e.phase_deg,
                e.analytic_phase_deg,
                e.phase_error_deg(),
                e.coherence.map(|c| c.to_string()).unwrap_or_default()
            )?;
        }
        return Ok(());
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
            let mut all = rows();
            all.sort_by(|x, y| x.frequency_hz.total_cmp(&y.frequency_hz));
            for e in all {
                writeln!(
                    out,
                    "{:>10.4} {:<22} {:>14.8} {:>14.8} {:>10.2e} {:>9.3} {:>9.3} {:>10.6}",
                    e.frequency_hz,
                    e.output.name(),
                    e.gain,
                    e.analytic_gain,
                    e.relative_gain_error(),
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
    if !a.excluded.is_empty() {
        writeln!(out, "left out:")?;
        for e in &a.excluded {
            writeln!(out, "  steps {}..{}: {}", e.steps.0, e.steps.1, e.reason)?;
        }
    }
    Ok(())
}

/// `quarter-car study`.
pub fn study(args: &StudyArgs) -> Result<()> {
    let bar = crate::cli_progress::bar("study", 1);
    let progress = |done: u64, total: u64| {
        bar.set_length(total.max(1));
        bar.set_position(done);
    };
    let started = std::time::Instant::now();
    let options = quarter_car::study::StudyOptions {
        keep_recordings: args.keep_recordings,
    };
    let summary = quarter_car::study::run(&args.out, &options, &progress)
        .with_context(|| format!("study into {}", args.out.display()))?;
    bar.finish_and_clear();
    if args.json {
        return print_json(&summary);
    }
    println!(
        "study written to {} in {:.2} s: report {}, worst relative gain error {:.2e}",
        args.out.display(),
        started.elapsed().as_secs_f64(),
        args.out.join("report.md").display(),
        summary["worst_relative_gain_error"]
            .as_f64()
            .unwrap_or(f64::NAN)
    );
    Ok(())
}

/// `quarter-car simulate-road`.
pub fn simulate_road(args: &SimulateRoadArgs) -> Result<()> {
    let p = args.params.params()?;
    if !(args.duration.is_finite() && args.duration > 0.0) {
        bail!(
            "--duration {} is invalid: it must be finite and greater than 0",
            args.duration
        );
    }
    if !(args.dt.is_finite() && args.dt > 0.0) {
        bail!(
            "--dt {} is invalid: it must be finite and greater than 0",
            args.dt
        );
    }
    let mode = args.suspension.mode()?;
    crate::cli_optimize::check_mode(&mode, &p, args.dt, Integrator::Exact)?;
    let mut model = quarter_car::model::Suspension::new(p, mode, args.dt, Integrator::Exact)?;
    let steps = (args.duration / args.dt).round() as u64;
    let nyquist = 0.5 / args.dt;
    let (road_json, road): (Value, Box<dyn Road>) = match args.road {
        RoadArg::Chirp => {
            let sweep = match args.sweep {
                SweepArg::Linear => road::Sweep::Linear,
                SweepArg::Logarithmic => road::Sweep::Logarithmic,
            };
            let duration = args.chirp_duration.unwrap_or(0.75 * args.duration);
            if args.chirp_end_hz >= nyquist || args.chirp_start_hz >= nyquist {
                bail!("--chirp-end-hz {} is invalid: it must be below half the step rate ({nyquist} Hz at --dt {})", args.chirp_end_hz.max(args.chirp_start_hz), args.dt);
            }
            let chirp = road::Chirp::new(
                args.chirp_start_hz,
                args.chirp_end_hz,
                duration,
                args.amplitude,
                sweep,
            )
            .map_err(|e| anyhow::anyhow!("{}", cli_road_names(&e.to_string())))?;
            (
                json!({"source": "chirp", "start_frequency_hz": args.chirp_start_hz, "end_frequency_hz": args.chirp_end_hz, "duration_s": duration, "sweep": sweep.as_str(), "amplitude_m": args.amplitude}),
                Box::new(chirp),
            )
        }
        RoadArg::Iso8608 => {
            let class = crate::cli::road_class_arg(&args.road_class)?;
            let iso = road::Iso8608::new(class, args.speed, args.seed)
                .map_err(|e| anyhow::anyhow!("{}", cli_road_names(&e.to_string())))?;
            let band = iso.frequency_band_hz();
            (
                json!({"source": "iso8608", "class": class.letter(), "vehicle_speed_m_per_s": args.speed, "seed": args.seed, "band_hz": [band.0, band.1], "rms_m": iso.rms_m()}),
                Box::new(iso),
            )
        }
    };
    struct Dyn<'a>(&'a dyn Road);
    impl Road for Dyn<'_> {
        fn displacement_m(&self, t_s: f64) -> f64 {
            self.0.displacement_m(t_s)
        }
    }
    let metadata = BTreeMap::from([
        ("command".to_string(), "simulate-road".to_string()),
        ("road".to_string(), road_json.to_string()),
        (
            "integrator".to_string(),
            model.integrator().name().to_string(),
        ),
        ("dt_s".to_string(), format!("{:e}", args.dt)),
        (
            "suspension".to_string(),
            crate::cli_optimize::mode_json(&mode).to_string(),
        ),
    ]);
    let started = std::time::Instant::now();
    let mut writer = crate::batch_record::BatchWriter::create(
        &args.out,
        &p,
        metadata,
        quarter_car::record::Overwrite::from_force(args.force),
    )?;
    let bar = crate::cli_progress::bar("simulate-road", steps);
    quarter_car::sim::run_road(&mut model, &Dyn(road.as_ref()), steps, |n, t, out| {
        writer.state(n, t, out);
        if n % crate::cli_progress::EVERY_STEPS == 0 {
            bar.set_position(n);
        }
    });
    bar.finish_and_clear(); // before the writer logs what it recorded
    writer.finish()?;
    let wall_s = started.elapsed().as_secs_f64();
    if args.json {
        return print_json(
            &json!({"file": args.out.display().to_string(), "road": road_json, "steps": steps, "dt_s": args.dt, "simulated_s": steps as f64 * args.dt, "wall_s": wall_s, "parameters": params_value(&p)}),
        );
    }
    println!(
        "recorded {} s of {} road ({steps} steps) to {} in {wall_s:.2} s",
        steps as f64 * args.dt,
        road_json["source"].as_str().unwrap_or("?"),
        args.out.display()
    );
    Ok(())
}

/// The road module names ROS parameters; this command's options differ.
fn cli_road_names(message: &str) -> String {
    let mut text = message.to_string();
    for (param, option) in [
        ("road_chirp_start_frequency", "--chirp-start-hz"),
        ("road_chirp_end_frequency", "--chirp-end-hz"),
        ("road_chirp_duration", "--chirp-duration"),
        ("road_amplitude", "--amplitude"),
        ("road_vehicle_speed", "--speed"),
    ] {
        text = text.replace(param, option);
    }
    text
}
