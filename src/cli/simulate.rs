//! `quarter-car simulate`: sine runs from rest (steady-state gains measured against the
//! analytic ones) or one ISO 8608 road (ride metrics), optionally recorded.

use std::collections::BTreeMap;
use std::io::Write;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use serde::Serialize;

use quarter_car::model::{Integrator, Params};
use quarter_car::record::metadata::{
    DamperReport, Iso8608Road, ParamReport, RoadReport, RunMetadata,
};
use quarter_car::report::Keyed;
use quarter_car::sim::{self, Settle, SineRun, SineRunResult};

use super::args::{
    check_dt, check_mode, comfort_error, frequency_grid, road_class_arg, road_error, FormatArgs,
    IntegratorArg, ParamArgs, SuspensionArgs,
};
use super::output::{mode_json, print_csv, print_json, print_metrics, MetricsReport};

/// The road of `quarter-car simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SimulateRoad {
    /// Sines from rest (--frequency or the --sweep-* range): steady-state gains measured.
    Sine,
    /// An ISO 8608 random road (--road-class, --speed, --seed, --duration): ride comfort and
    /// road holding measured (as `metrics` reports them).
    Iso8608,
}

/// `quarter-car simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Road.
    #[arg(long, value_enum, default_value_t = SimulateRoad::Sine)]
    road: SimulateRoad,
    /// ISO 8608 roughness class, A (very good) to H (--road iso8608).
    #[arg(long, value_name = "A..H", default_value = "C")]
    road_class: String,
    /// Vehicle speed over the ISO 8608 road [m/s] (--road iso8608).
    #[arg(
        long,
        value_name = "M_PER_S",
        default_value_t = 20.0,
        allow_negative_numbers = true
    )]
    speed: f64,
    /// Seed of the ISO 8608 road's realisation (--road iso8608).
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
    /// Simulated time on the ISO 8608 road [s], the settle time included (--road iso8608).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 60.0,
        allow_negative_numbers = true
    )]
    duration: f64,
    /// Road amplitude A of r = A sin(2 pi f t) [m].
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.02,
        allow_negative_numbers = true
    )]
    amplitude: f64,
    /// Road frequency f [Hz]; a comma-separated list runs each from rest (a stepped-sine sweep).
    #[arg(
        long,
        value_name = "HZ",
        value_delimiter = ',',
        default_value = "1",
        conflicts_with = "sweep_from_hz",
        allow_negative_numbers = true
    )]
    frequency: Vec<f64>,
    /// Stepped-sine sweep over a range instead of --frequency: first frequency [Hz] (default:
    /// no range, --frequency's list).
    #[arg(long, value_name = "HZ", requires_all = ["sweep_to_hz", "sweep_step_hz"], allow_negative_numbers = true)]
    sweep_from_hz: Option<f64>,
    /// Last frequency of the sweep [Hz] (needed with --sweep-from-hz, no default).
    #[arg(
        long,
        value_name = "HZ",
        requires = "sweep_from_hz",
        allow_negative_numbers = true
    )]
    sweep_to_hz: Option<f64>,
    /// Frequency step of the sweep [Hz] (needed with --sweep-from-hz, no default).
    #[arg(
        long,
        value_name = "HZ",
        requires = "sweep_from_hz",
        allow_negative_numbers = true
    )]
    sweep_step_hz: Option<f64>,
    /// Integration step [s].
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.001,
        allow_negative_numbers = true
    )]
    dt: f64,
    /// Integrator (of the passive suspension; a semi-active one steps by RK4).
    #[arg(long, value_enum, default_value_t = IntegratorArg::Exact)]
    integrator: IntegratorArg,
    #[command(flatten)]
    suspension: SuspensionArgs,
    /// Time to let the start-up transient die out before measuring [s], rounded up to whole road
    /// cycles; `auto` waits until the slowest mode has decayed by 1e-8.
    #[arg(long, value_name = "S|auto", default_value = "auto")]
    settle: String,
    /// Whole road cycles to fit the steady-state sine over.
    #[arg(long, value_name = "N", default_value_t = 10)]
    cycles: u32,
    /// Record every state to this MCAP file (ROS 2 profile; topics as the node names them). A
    /// sweep's runs follow each other in one file, each from rest, with steps counted on.
    #[arg(long, value_name = "FILE.mcap")]
    out: Option<std::path::PathBuf>,
    /// Replace the --out file if it exists (else an existing file is an error).
    #[arg(long, requires = "out")]
    force: bool,
    #[command(flatten)]
    format: FormatArgs,
}

impl SimulateArgs {
    fn frequencies(&self) -> Result<Vec<f64>> {
        match (self.sweep_from_hz, self.sweep_to_hz, self.sweep_step_hz) {
            (Some(from), Some(to), Some(step)) => {
                let grid = frequency_grid(
                    from,
                    to,
                    step,
                    ["--sweep-from-hz", "--sweep-to-hz", "--sweep-step-hz"],
                )?;
                if grid.first() == Some(&0.0) {
                    bail!(
                        "--sweep-from-hz 0 is invalid: a sine run needs a frequency greater than 0"
                    );
                }
                Ok(grid)
            }
            _ => {
                if self.frequency.is_empty() {
                    bail!("--frequency needs at least one value");
                }
                for &f in &self.frequency {
                    if !(f.is_finite() && f > 0.0) {
                        bail!("--frequency {f} is invalid: it must be finite and greater than 0");
                    }
                }
                Ok(self.frequency.clone())
            }
        }
    }

    /// `--settle`: seconds (at least 0) or `auto`.
    fn settle(&self) -> Result<Settle> {
        if self.settle == "auto" {
            return Ok(Settle::Auto);
        }
        let s: f64 = self.settle.parse().with_context(|| {
            format!(
                "--settle {:?} is invalid: expected seconds or auto",
                self.settle
            )
        })?;
        if !(s.is_finite() && s >= 0.0) {
            bail!("--settle {s} is invalid: it must be finite and at least 0");
        }
        Ok(Settle::Seconds(s))
    }

    fn template(&self, params: &Params) -> Result<SineRun> {
        if !(self.amplitude.is_finite() && self.amplitude > 0.0) {
            bail!(
                "--amplitude {} is invalid: it must be finite and greater than 0",
                self.amplitude
            );
        }
        check_dt(self.dt)?;
        if self.cycles == 0 {
            bail!("--cycles 0 is invalid: it must be at least 1");
        }
        let settle = self.settle()?;
        if settle == Settle::Auto {
            sim::auto_settle_s(params).map_err(|e| anyhow::anyhow!("{e} (--settle)"))?;
        }
        let integrator: Integrator = self.integrator.into();
        // Check the step against the integrator's stability before any run starts.
        let mode = self.suspension.mode()?;
        check_mode(&mode, params, self.dt, integrator)?;
        let run = SineRun {
            amplitude_m: self.amplitude,
            frequency_hz: 1.0,
            dt_s: self.dt,
            integrator,
            settle,
            cycles: self.cycles,
        };
        sim::effective_run(params, &mode, &run).map_err(|e| {
            anyhow::anyhow!(
                "{e} (--settle, with --min-damping {})",
                self.suspension.damper.min_damping
            )
        })
    }
}

fn nyquist_check(frequencies: &[f64], dt_s: f64) -> Result<()> {
    let nyquist_hz = 0.5 / dt_s;
    if let Some(f) = frequencies.iter().find(|&&f| f >= nyquist_hz) {
        bail!("--frequency {f} is invalid: it must be below half the step rate ({nyquist_hz} Hz at --dt {dt_s})");
    }
    Ok(())
}

/// `quarter-car simulate --road iso8608`: one run from rest over the random road, its ride
/// metrics after the settle time, recorded with `--out`.
fn simulate_iso8608(args: &SimulateArgs, p: &Params) -> Result<()> {
    use quarter_car::analysis::comfort::MetricsAccumulator;
    use quarter_car::road::Iso8608;
    let mode = args.suspension.mode()?;
    let class = road_class_arg(&args.road_class)?;
    let iso = Iso8608::new(class, args.speed, args.seed).map_err(|e| {
        road_error(
            e,
            &[(quarter_car::road::RoadQuantity::VehicleSpeed, "--speed")],
        )
    })?;
    check_dt(args.dt)?;
    let integrator: Integrator = args.integrator.into();
    check_mode(&mode, p, args.dt, integrator)?;
    let mut suspension = quarter_car::model::Suspension::new(*p, mode, args.dt, integrator)?;
    // As for sines: `auto` waits until the slowest mode (of the least damping the damper
    // gives) has decayed by 1e-8.
    let settle_s = match args.settle()? {
        Settle::Auto => sim::auto_settle_s(&sim::least_damped(p, &mode)?)
            .map_err(|e| anyhow::anyhow!("{e} (--settle)"))?,
        Settle::Seconds(s) => s,
    };
    if !(args.duration.is_finite() && args.duration > settle_s) {
        bail!(
            "--duration {} is invalid: it must be longer than the settle time ({settle_s:.3} s)",
            args.duration
        );
    }
    let mut metrics =
        MetricsAccumulator::new(p, args.dt, settle_s).map_err(|e| comfort_error(e, "--dt"))?;
    let steps = (args.duration / args.dt).round() as u64;
    let band = iso.frequency_band_hz();
    let road_report = RoadReport::Iso8608(Iso8608Road {
        class: class.letter().to_string(),
        vehicle_speed_m_per_s: args.speed,
        seed: args.seed,
        band_hz: [band.0, band.1],
        rms_m: iso.rms_m(),
        duration_s: Some(args.duration),
        settle_s: Some(settle_s),
    });
    let mut writer = match &args.out {
        Some(path) => Some(quarter_car::batch::BatchWriter::create(
            path,
            p,
            RunMetadata {
                command: Some("simulate".into()),
                road: Some(road_report.clone()),
                integrator: Some(suspension.integrator()),
                dt_s: Some(args.dt),
                suspension: Some(mode),
                ..RunMetadata::default()
            },
            quarter_car::record::Overwrite::from_force(args.force),
        )?),
        None => None,
    };
    let started = std::time::Instant::now();
    sim::run_road(&mut suspension, &iso, steps, |n, t_s, out| {
        metrics.add(t_s, out);
        if let Some(w) = writer.as_mut() {
            w.state(n, t_s, out);
        }
    });
    let wall_s = started.elapsed().as_secs_f64();
    if let Some(w) = writer {
        w.finish()?;
    }
    let m = metrics.finish().map_err(|e| anyhow::anyhow!("{e}"))?;
    if args.format.json {
        return print_json(&Iso8608Document {
            parameters: ParamReport::of(p),
            suspension: DamperReport::of(&mode),
            road: &road_report,
            integrator: suspension.integrator().name(),
            dt_s: args.dt,
            steps,
            metrics: MetricsReport::of(&m),
            simulated_s: steps as f64 * args.dt,
            wall_s,
        });
    }
    println!(
        "ISO 8608 class {} road at {} m/s (seed {}, RMS {:.5} m), {} suspension, {} s from rest ({} at {} s steps), metrics after {settle_s:.3} s",
        class.letter(),
        args.speed,
        args.seed,
        iso.rms_m(),
        mode.name(),
        args.duration,
        suspension.integrator().name(),
        args.dt
    );
    print_metrics(&m);
    println!(
        "simulated {:.3} s in {wall_s:.3} s of wall time",
        steps as f64 * args.dt
    );
    Ok(())
}

/// One measured gain: a row of `--csv` and of the table alike.
#[derive(Debug, Serialize)]
struct GainRow {
    frequency_hz: f64,
    output: &'static str,
    measured_gain: f64,
    analytic_gain: f64,
    relative_gain_error: f64,
    measured_phase_deg: f64,
    analytic_phase_deg: f64,
    phase_error_deg: f64,
}

fn gain_rows(results: &[SineRunResult]) -> Vec<GainRow> {
    results
        .iter()
        .flat_map(|r| {
            r.gains.iter().map(|g| GainRow {
                frequency_hz: r.run.frequency_hz,
                output: g.output.name(),
                measured_gain: g.measured_gain,
                analytic_gain: g.analytic_gain,
                relative_gain_error: g.relative_gain_error(),
                measured_phase_deg: g.measured_phase_deg,
                analytic_phase_deg: g.analytic_phase_deg,
                phase_error_deg: g.phase_error_deg(),
            })
        })
        .collect()
}

/// `quarter-car simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let p = args.params.params()?;
    if args.road == SimulateRoad::Iso8608 {
        return simulate_iso8608(args, &p);
    }
    let frequencies = args.frequencies()?;
    let template = args.template(&p)?;
    let mode = args.suspension.mode()?;
    nyquist_check(&frequencies, template.dt_s)?;
    let started = std::time::Instant::now();
    let spinner = super::output::progress::spinner("simulate");
    spinner.set_message(format!("{} sine runs", frequencies.len()));
    let results = match &args.out {
        None => sim::run_sweep(&p, &mode, &template, &frequencies)?,
        Some(path) => quarter_car::batch::record_sweep(
            quarter_car::batch::OutFile {
                path,
                overwrite: quarter_car::record::Overwrite::from_force(args.force),
            },
            "simulate",
            &p,
            &mode,
            &template,
            &frequencies,
            &args.settle,
            quarter_car::batch::Kept::All,
        )?,
    };
    spinner.finish_and_clear();
    let wall_s = started.elapsed().as_secs_f64();
    let simulated_s: f64 = results.iter().map(|r| r.steps as f64 * r.run.dt_s).sum();
    if args.format.json {
        return print_json(&SineDocument {
            parameters: ParamReport::of(&p),
            suspension: DamperReport::of(&mode),
            integrator: template.integrator.name(),
            dt_s: template.dt_s,
            amplitude_m: template.amplitude_m,
            cycles: template.cycles,
            runs: results.iter().map(RunDocument::of).collect(),
            simulated_s,
            wall_s,
        });
    }
    let rows = gain_rows(&results);
    if args.format.csv {
        return print_csv(&rows);
    }
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "Steady-state gains, measured by a sine fit over {} whole cycles after the transient, beside the analytic ones",
        template.cycles
    )?;
    writeln!(
        out,
        "integrator {}, step {} s, road amplitude {} m",
        template.integrator.name(),
        template.dt_s,
        template.amplitude_m
    )?;
    if mode != quarter_car::model::SuspensionMode::Passive {
        writeln!(
            out,
            "suspension {} (measured: the first harmonic of a nonlinear response; analytic: the passive suspension with C = {} N s/m)",
            mode_json(&mode),
            p.suspension_damping_n_s_per_m()
        )?;
    }
    writeln!(
        out,
        "{:>9} {:<22} {:>16} {:>16} {:>11} {:>10} {:>10} {:>9}",
        "f [Hz]",
        "output",
        "gain measured",
        "gain analytic",
        "rel. error",
        "phase [deg]",
        "analytic",
        "error"
    )?;
    for g in &rows {
        writeln!(
            out,
            "{:>9.4} {:<22} {:>16.9} {:>16.9} {:>11.2e} {:>10.4} {:>10.4} {:>9.2e}",
            g.frequency_hz,
            g.output,
            g.measured_gain,
            g.analytic_gain,
            g.relative_gain_error,
            g.measured_phase_deg,
            g.analytic_phase_deg,
            g.phase_error_deg
        )?;
    }
    writeln!(
        out,
        "simulated {simulated_s:.3} s in {wall_s:.3} s of wall time ({:.0}x real time)",
        simulated_s / wall_s
    )?;
    Ok(())
}

/// `simulate --road iso8608 --json` (INTERFACE.md).
#[derive(Serialize)]
struct Iso8608Document<'a> {
    parameters: ParamReport,
    suspension: DamperReport,
    road: &'a RoadReport,
    integrator: &'static str,
    dt_s: f64,
    steps: u64,
    metrics: MetricsReport,
    simulated_s: f64,
    wall_s: f64,
}

/// `simulate --json` of sines (INTERFACE.md).
#[derive(Serialize)]
struct SineDocument {
    parameters: ParamReport,
    suspension: DamperReport,
    integrator: &'static str,
    dt_s: f64,
    amplitude_m: f64,
    cycles: u32,
    runs: Vec<RunDocument>,
    simulated_s: f64,
    wall_s: f64,
}

/// One sine run from rest.
#[derive(Serialize)]
struct RunDocument {
    frequency_hz: f64,
    settle_s: f64,
    window_s: f64,
    steps: u64,
    outputs: BTreeMap<&'static str, MeasuredGainDocument>,
}

/// One output's measured gain: the gains keyed with their unit (`measured_gain_m_per_m`).
#[derive(Serialize)]
struct MeasuredGainDocument {
    #[serde(flatten)]
    measured_gain: Keyed<f64>,
    #[serde(flatten)]
    analytic_gain: Keyed<f64>,
    relative_gain_error: f64,
    measured_phase_deg: f64,
    analytic_phase_deg: f64,
    phase_error_deg: f64,
}

impl RunDocument {
    fn of(r: &SineRunResult) -> Self {
        let outputs = r
            .gains
            .iter()
            .map(|g| {
                let suffix = g.output.gain_key_suffix();
                let gain = MeasuredGainDocument {
                    measured_gain: Keyed(format!("measured_gain_{suffix}"), g.measured_gain),
                    analytic_gain: Keyed(format!("analytic_gain_{suffix}"), g.analytic_gain),
                    relative_gain_error: g.relative_gain_error(),
                    measured_phase_deg: g.measured_phase_deg,
                    analytic_phase_deg: g.analytic_phase_deg,
                    phase_error_deg: g.phase_error_deg(),
                };
                (g.output.name(), gain)
            })
            .collect();
        Self {
            frequency_hz: r.run.frequency_hz,
            settle_s: r.settle_s,
            window_s: r.window_s,
            steps: r.steps,
            outputs,
        }
    }
}
