//! The clap command line: argument types, checked configurations and the commands that print
//! results (human-readable text by default, `--json` or `--csv` on request).

use std::f64::consts::PI;
use std::io::Write;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use serde_json::{json, Value};

use quarter_car::model::{
    find_peaks, frequency_response, Integrator, Modes, Output, Params, Poles, PAPER_DAMPING_RATIO,
    PAPER_NATURAL_FREQUENCY_HZ, PAPER_SPRUNG_MASS_KG, PAPER_TIRE_STIFFNESS_N_PER_M,
    PAPER_UNSPRUNG_MASS_KG,
};
use quarter_car::sim::{self, Settle, SineRun, SineRunResult};

/// A quarter-car suspension simulator: the paper's 2-DOF model as a live ROS 2 node, a batch
/// simulator and an analysis tool. All values are SI.
#[derive(Debug, Parser)]
#[command(name = "quarter-car", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the live ROS 2 node (default: the paper's base case at 1 kHz on the road
    /// 0.02 sin(2 pi t)), publishing `~/state`, taking `~/road_profile` and parameters.
    Run(quarter_car::node::RunArgs),
    /// Print a parameter set and everything derived from it (ride rate, natural frequencies,
    /// damping ratios, modes).
    Design(DesignArgs),
    /// Print the analytic gain and phase of every output against frequency, and the peaks.
    Response(ResponseArgs),
    /// Simulate sine roads from rest as fast as the CPU allows and compare the steady-state gains
    /// measured from the time series with the analytic ones.
    Simulate(SimulateArgs),
    /// Describe a recording: topics, types, counts, duration, rates, parameters, gaps in step.
    Info(crate::cli_record::InfoArgs),
    /// Rewrite a truncated recording (its writer killed) into a valid, indexed file keeping every
    /// complete chunk.
    Recover(crate::cli_record::RecoverArgs),
    /// Feed a recording's road through the model again (this program's run settings, a
    /// RoadProfile topic, or any numeric field of any topic), compare with the recorded states,
    /// and optionally record the result.
    Replay(crate::cli_record::ReplayArgs),
    /// Find the suspension stiffness and damping that minimise the ISO 2631-1 weighted RMS
    /// acceleration on an ISO 8608 road (or the paper's sines) under limits on working space and
    /// dynamic tyre load; print the Pareto front of comfort against road holding, judge the
    /// paper's recommendation on it and compare semi-active skyhook and groundhook dampers.
    Optimize(crate::cli_optimize::OptimizeArgs),
    /// Ride comfort and road holding of one design on a road: analytic, simulated, and with
    /// semi-active skyhook and groundhook dampers.
    Metrics(crate::cli_optimize::MetricsArgs),
    /// Gain and phase of every output against frequency from a recording (stepped-sine fits or
    /// H1 with coherence), beside the analytic values; table, CSV, JSON and PNG/SVG plots.
    Analyze(crate::cli_analysis::AnalyzeArgs),
    /// The paper's section 4 (studies 4.1 to 4.4) in one command: batch runs on all cores,
    /// recorded, analysed from the recordings, plotted, judged in a Markdown report.
    Study(crate::cli_analysis::StudyArgs),
    /// Simulate a broadband road (chirp or ISO 8608 random road) from rest and record it, for
    /// `analyze`'s H1 estimate.
    SimulateRoad(crate::cli_analysis::SimulateRoadArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell) on stdout.
    Completions(crate::cli_completions::CompletionsArgs),
}

/// The physical parameters. Ks comes from --suspension-stiffness or from --natural-frequency
/// (the paper's design rule); C from --suspension-damping or from --damping-ratio.
#[derive(Debug, Clone, Args)]
pub struct ParamArgs {
    /// Sprung mass m2 [kg].
    #[arg(long, value_name = "KG", default_value_t = PAPER_SPRUNG_MASS_KG, allow_negative_numbers = true)]
    pub sprung_mass: f64,
    /// Unsprung mass m1 [kg].
    #[arg(long, value_name = "KG", default_value_t = PAPER_UNSPRUNG_MASS_KG, allow_negative_numbers = true)]
    pub unsprung_mass: f64,
    /// Tyre stiffness Kw [N/m].
    #[arg(long, value_name = "N_PER_M", default_value_t = PAPER_TIRE_STIFFNESS_N_PER_M, allow_negative_numbers = true)]
    pub tire_stiffness: f64,
    /// Suspension stiffness Ks [N/m]. Default: from the natural frequency.
    #[arg(
        long,
        value_name = "N_PER_M",
        conflicts_with = "natural_frequency",
        allow_negative_numbers = true
    )]
    pub suspension_stiffness: Option<f64>,
    /// Suspension damping C [N s/m]. Default: from the damping ratio.
    #[arg(
        long,
        value_name = "N_S_PER_M",
        conflicts_with = "damping_ratio",
        allow_negative_numbers = true
    )]
    pub suspension_damping: Option<f64>,
    /// Bounce natural frequency sqrt(RR / m2) / 2 pi [Hz], giving Ks by the paper's design rule
    /// [default: 1].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub natural_frequency: Option<f64>,
    /// Damping ratio C / sqrt(4 Ks m2), giving C [default: 0.2].
    #[arg(long, value_name = "RATIO", allow_negative_numbers = true)]
    pub damping_ratio: Option<f64>,
}

impl ParamArgs {
    /// The checked parameter set. Errors name the option and the value.
    pub fn params(&self) -> Result<Params> {
        let option =
            |e: quarter_car::model::ModelError| anyhow::anyhow!("{}", option_names(&e.to_string()));
        let stiffness = match self.suspension_stiffness {
            Some(ks) => ks,
            None => {
                let f = self.natural_frequency.unwrap_or(PAPER_NATURAL_FREQUENCY_HZ);
                Params::from_design(
                    self.sprung_mass,
                    self.unsprung_mass,
                    self.tire_stiffness,
                    f,
                    0.0,
                )
                .map_err(option)?
                .suspension_stiffness_n_per_m()
            }
        };
        let damping = match self.suspension_damping {
            Some(c) => c,
            None => {
                let zeta = self.damping_ratio.unwrap_or(PAPER_DAMPING_RATIO);
                if !(zeta.is_finite() && zeta >= 0.0) {
                    bail!("--damping-ratio {zeta} is invalid: it must be finite and at least 0");
                }
                zeta * (4.0 * stiffness * self.sprung_mass).sqrt()
            }
        };
        Params::new(
            self.sprung_mass,
            self.unsprung_mass,
            stiffness,
            damping,
            self.tire_stiffness,
        )
        .map_err(option)
    }
}

/// Rewrites the model's parameter names in an error into the option names of this CLI.
fn option_names(message: &str) -> String {
    let mut text = message.to_string();
    for (param, option) in [
        ("parameter sprung_mass", "--sprung-mass"),
        ("parameter unsprung_mass", "--unsprung-mass"),
        ("parameter suspension_stiffness", "--suspension-stiffness"),
        ("parameter suspension_damping", "--suspension-damping"),
        ("parameter tire_stiffness", "--tire-stiffness"),
        ("parameter natural_frequency", "--natural-frequency"),
        ("natural frequency", "--natural-frequency"),
    ] {
        text = text.replace(param, option);
    }
    text
}

/// Output format of a command.
#[derive(Debug, Clone, Args)]
pub struct FormatArgs {
    /// Print one JSON document on stdout.
    #[arg(long, conflicts_with = "csv")]
    pub json: bool,
    /// Print the table as CSV on stdout.
    #[arg(long)]
    pub csv: bool,
}

/// `quarter-car design`.
#[derive(Debug, Args)]
pub struct DesignArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// A frequency grid from `--from-hz` to `--to-hz` in steps of `--step-hz`.
#[derive(Debug, Clone, Args)]
pub struct GridArgs {
    /// First frequency of the grid [Hz].
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub from_hz: f64,
    /// Last frequency of the grid [Hz].
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 25.0,
        allow_negative_numbers = true
    )]
    pub to_hz: f64,
    /// Grid spacing [Hz].
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 0.5,
        allow_negative_numbers = true
    )]
    pub step_hz: f64,
}

/// The frequencies of a range, endpoints included, or an error naming the options.
pub fn frequency_grid(
    from_hz: f64,
    to_hz: f64,
    step_hz: f64,
    names: [&str; 3],
) -> Result<Vec<f64>> {
    let [from, to, step] = names;
    if !from_hz.is_finite() || from_hz < 0.0 {
        bail!("{from} {from_hz} is invalid: it must be finite and at least 0");
    }
    if !to_hz.is_finite() || to_hz < from_hz {
        bail!("{to} {to_hz} is invalid: the range {from_hz}..{to_hz} Hz is empty or inverted");
    }
    if !(step_hz.is_finite() && step_hz > 0.0) {
        bail!("{step} {step_hz} is invalid: it must be finite and greater than 0");
    }
    let count = ((to_hz - from_hz) / step_hz + 1e-9).floor() as usize + 1;
    if count > 10_000_000 {
        bail!("{step} {step_hz} is too fine: the grid would have {count} points");
    }
    // Each point from its index, so no error accumulates along the grid, rounded to the decimals
    // the bounds and step were written with: 0.1 + 2 x 0.1 is 0.3, not 0.30000000000000004.
    let decimals = |v: f64| {
        let text = format!("{v}");
        text.split_once('.').map_or(0, |(_, d)| d.len())
    };
    let places = decimals(from_hz).max(decimals(step_hz));
    Ok((0..count)
        .map(|i| {
            let f = from_hz + i as f64 * step_hz;
            format!("{f:.places$}").parse().unwrap_or(f)
        })
        .collect())
}

/// `quarter-car response`.
#[derive(Debug, Args)]
pub struct ResponseArgs {
    #[command(flatten)]
    params: ParamArgs,
    #[command(flatten)]
    grid: GridArgs,
    #[command(flatten)]
    format: FormatArgs,
}

/// The road of `quarter-car simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IntegratorArg {
    /// Exact discretisation with a quadratic road hold (no lag; stable at any step).
    Exact,
    /// Classic fourth-order Runge-Kutta.
    Rk4,
}

impl From<IntegratorArg> for Integrator {
    fn from(arg: IntegratorArg) -> Self {
        match arg {
            IntegratorArg::Exact => Integrator::Exact,
            IntegratorArg::Rk4 => Integrator::Rk4,
        }
    }
}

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
    suspension: crate::cli_optimize::SuspensionArgs,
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

/// The parameter set and everything derived from it, as `design --json` prints it.
pub fn params_json(p: &Params) -> Value {
    let modes = Modes::of(p);
    let mode = |m: &quarter_car::model::Mode| match m.poles {
        Poles::Oscillatory {
            natural_frequency_hz,
            damped_frequency_hz,
            damping_ratio,
        } => json!({
            "kind": m.kind.name(),
            "natural_frequency_hz": natural_frequency_hz,
            "damped_frequency_hz": damped_frequency_hz,
            "damping_ratio": damping_ratio,
            "decay_rate_per_s": m.decay_rate_per_s,
        }),
        Poles::Overdamped {
            rates_per_s,
            time_constants_s,
        } => json!({
            "kind": m.kind.name(),
            "pole_rates_per_s": rates_per_s,
            "time_constants_s": time_constants_s,
            "decay_rate_per_s": m.decay_rate_per_s,
        }),
    };
    json!({
        "sprung_mass_kg": p.sprung_mass_kg(),
        "unsprung_mass_kg": p.unsprung_mass_kg(),
        "suspension_stiffness_n_per_m": p.suspension_stiffness_n_per_m(),
        "suspension_damping_n_s_per_m": p.suspension_damping_n_s_per_m(),
        "tire_stiffness_n_per_m": p.tire_stiffness_n_per_m(),
        "ride_rate_n_per_m": p.ride_rate_n_per_m(),
        "natural_frequency_rad_per_s": p.natural_frequency_rad_per_s(),
        "natural_frequency_hz": p.natural_frequency_hz(),
        "damping_ratio": p.damping_ratio(),
        "stiffness_ratio": p.stiffness_ratio(),
        "wheel_hop_frequency_rad_per_s": p.wheel_hop_frequency_rad_per_s(),
        "wheel_hop_frequency_hz": p.wheel_hop_frequency_hz(),
        "modes": modes.pairs.iter().map(mode).collect::<Vec<_>>(),
    })
}

/// The ISO 8608 class of a `--road-class` argument (any case), or an error naming the argument.
pub fn road_class_arg(letter: &str) -> Result<quarter_car::road::RoughnessClass> {
    quarter_car::road::RoughnessClass::from_letter(letter).ok_or_else(|| {
        anyhow::anyhow!(
            "--road-class {letter:?} is invalid: ISO 8608 classes are A, B, C, D, E, F, G and H"
        )
    })
}

/// Prints one JSON document on stdout (INTERFACE.md's `--json`), pretty, newline-terminated.
pub fn print_json(value: &Value) -> Result<()> {
    let mut out = std::io::stdout().lock();
    serde_json::to_writer_pretty(&mut out, value)?;
    writeln!(out)?;
    Ok(())
}

fn print_params(p: &Params) {
    let modes = Modes::of(p);
    println!("Parameters");
    println!(
        "  sprung mass m2               {:>16.6} kg",
        p.sprung_mass_kg()
    );
    println!(
        "  unsprung mass m1             {:>16.6} kg",
        p.unsprung_mass_kg()
    );
    println!(
        "  suspension stiffness Ks      {:>16.6} N/m",
        p.suspension_stiffness_n_per_m()
    );
    println!(
        "  suspension damping C         {:>16.6} N s/m",
        p.suspension_damping_n_s_per_m()
    );
    println!(
        "  tyre stiffness Kw            {:>16.6} N/m",
        p.tire_stiffness_n_per_m()
    );
    println!("Derived (the paper's definitions)");
    println!(
        "  ride rate RR                 {:>16.6} N/m",
        p.ride_rate_n_per_m()
    );
    println!(
        "  natural frequency sqrt(RR/m2) {:>15.9} rad/s = {:.9} Hz",
        p.natural_frequency_rad_per_s(),
        p.natural_frequency_hz()
    );
    println!(
        "  damping ratio C/sqrt(4 Ks m2) {:>15.9}",
        p.damping_ratio()
    );
    println!(
        "  stiffness ratio Kw/Ks        {:>16.6}",
        p.stiffness_ratio()
    );
    println!(
        "  wheel hop sqrt((Ks+Kw)/m1)   {:>16.6} rad/s = {:.6} Hz",
        p.wheel_hop_frequency_rad_per_s(),
        p.wheel_hop_frequency_hz()
    );
    println!("Modes (eigenvalues of the state matrix)");
    for m in &modes.pairs {
        match m.poles {
            Poles::Oscillatory {
                natural_frequency_hz,
                damped_frequency_hz,
                damping_ratio,
            } => println!(
                "  {:<24} natural {natural_frequency_hz:.6} Hz, damped {damped_frequency_hz:.6} Hz, damping ratio {damping_ratio:.6}, decay {:.6} 1/s",
                m.kind.words(),
                m.decay_rate_per_s
            ),
            Poles::Overdamped {
                rates_per_s,
                time_constants_s,
            } => println!(
                "  {:<24} two real poles -{:.6} and -{:.6} 1/s: time constants {:.6} s and {:.6} s (no natural frequency or damping ratio)",
                m.kind.words(),
                rates_per_s[0],
                rates_per_s[1],
                time_constants_s[0],
                time_constants_s[1]
            ),
        }
    }
}

/// `quarter-car design`.
pub fn design(args: &DesignArgs) -> Result<()> {
    let p = args.params.params()?;
    if args.json {
        print_json(&params_json(&p))
    } else {
        print_params(&p);
        Ok(())
    }
}

/// Phase [deg] unwrapped along an ordered sequence, starting in (-180, 180].
fn unwrap_phase_deg(wrapped_deg: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(wrapped_deg.len());
    let mut offset = 0.0;
    for (i, &p) in wrapped_deg.iter().enumerate() {
        if i > 0 {
            let prev = wrapped_deg[i - 1];
            offset -= 360.0 * ((p - prev) / 360.0).round();
        }
        out.push(p + offset);
    }
    out
}

/// `quarter-car response`.
pub fn response(args: &ResponseArgs) -> Result<()> {
    let p = args.params.params()?;
    let grid = frequency_grid(
        args.grid.from_hz,
        args.grid.to_hz,
        args.grid.step_hz,
        ["--from-hz", "--to-hz", "--step-hz"],
    )?;
    let max_hz = (*grid.last().unwrap_or(&25.0)).max(1e-3);
    let columns: Vec<(Output, Vec<f64>, Vec<f64>)> = Output::ALL
        .iter()
        .map(|&o| {
            let h: Vec<_> = grid.iter().map(|&f| frequency_response(&p, o, f)).collect();
            let gain = h.iter().map(|h| h.norm()).collect();
            let wrapped: Vec<f64> = h.iter().map(|h| h.arg() * 180.0 / PI).collect();
            (o, gain, unwrap_phase_deg(&wrapped))
        })
        .collect();
    let peaks: Vec<(Output, Vec<quarter_car::model::Peak>)> = Output::ALL
        .iter()
        .map(|&o| (o, find_peaks(&p, o, max_hz)))
        .collect();
    if args.format.json {
        let mut outputs = serde_json::Map::new();
        for ((o, gain, phase), (_, pk)) in columns.iter().zip(&peaks) {
            let gain_key = format!("gain_{}", o.gain_key_suffix());
            let peaks: Vec<Value> = pk
                .iter()
                .map(|pk| json!({ "kind": pk.kind.name(), "frequency_hz": pk.frequency_hz, &gain_key: pk.gain }))
                .collect();
            outputs.insert(
                o.name().into(),
                json!({ &gain_key: gain, "phase_deg": phase, "peaks": peaks }),
            );
        }
        return print_json(
            &json!({ "parameters": params_json(&p), "frequency_hz": grid, "outputs": outputs }),
        );
    }
    let mut out = std::io::stdout().lock();
    if args.format.csv {
        write!(out, "frequency_hz")?;
        for (o, _, _) in &columns {
            write!(
                out,
                ",{}_gain_{},{}_phase_deg",
                o.name(),
                o.gain_key_suffix(),
                o.name()
            )?;
        }
        writeln!(out)?;
        for (i, f) in grid.iter().enumerate() {
            write!(out, "{f}")?;
            for (_, gain, phase) in &columns {
                write!(out, ",{},{}", gain[i], phase[i])?;
            }
            writeln!(out)?;
        }
        return Ok(());
    }
    writeln!(
        out,
        "Gain and phase relative to the road displacement (phase unwrapped along the grid)"
    )?;
    write!(out, "{:>9}", "f [Hz]")?;
    for (o, _, _) in &columns {
        write!(
            out,
            " {:>22} {:>9}",
            format!("{} [{}]", short_name(*o), o.gain_unit()),
            "[deg]"
        )?;
    }
    writeln!(out)?;
    for (i, f) in grid.iter().enumerate() {
        write!(out, "{f:>9.3}")?;
        for (_, gain, phase) in &columns {
            write!(out, " {:>22.6} {:>9.2}", gain[i], phase[i])?;
        }
        writeln!(out)?;
    }
    writeln!(
        out,
        "Peaks (found by golden-section search, not read off the grid)"
    )?;
    for (o, pk) in &peaks {
        for pk in pk {
            writeln!(
                out,
                "  {:<22} {:<26} at {:.9} Hz: gain {:.9} {}",
                o.name(),
                pk.kind.describe(pk.frequency_hz),
                pk.frequency_hz,
                pk.gain,
                o.gain_unit()
            )?;
        }
    }
    Ok(())
}

fn short_name(o: Output) -> &'static str {
    match o {
        Output::SprungDisplacement => "y2/r",
        Output::UnsprungDisplacement => "y1/r",
        Output::SuspensionTravel => "(y2-y1)/r",
        Output::TireDeflection => "(y1-r)/r",
        Output::SprungAcceleration => "y2''/r",
    }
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
        if !(self.dt.is_finite() && self.dt > 0.0) {
            bail!(
                "--dt {} is invalid: it must be finite and greater than 0",
                self.dt
            );
        }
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
        crate::cli_optimize::check_mode(&mode, params, self.dt, integrator)?;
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
    use quarter_car::road::{self, Iso8608};
    let mode = args.suspension.mode()?;
    let class = road_class_arg(&args.road_class)?;
    let iso = Iso8608::new(class, args.speed, args.seed).map_err(|e| {
        anyhow::anyhow!("{}", e.to_string().replace("road_vehicle_speed", "--speed"))
    })?;
    if !(args.dt.is_finite() && args.dt > 0.0) {
        bail!(
            "--dt {} is invalid: it must be finite and greater than 0",
            args.dt
        );
    }
    let integrator: Integrator = args.integrator.into();
    crate::cli_optimize::check_mode(&mode, p, args.dt, integrator)?;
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
        MetricsAccumulator::new(p, args.dt, settle_s).map_err(|e| anyhow::anyhow!("--dt: {e}"))?;
    let steps = (args.duration / args.dt).round() as u64;
    let band = iso.frequency_band_hz();
    let road_json = json!({"source": "iso8608", "class": class.letter(), "vehicle_speed_m_per_s": args.speed, "seed": args.seed, "band_hz": [band.0, band.1], "rms_m": iso.rms_m(), "duration_s": args.duration, "settle_s": settle_s});
    let mut writer = match &args.out {
        Some(path) => Some(crate::batch_record::BatchWriter::create(
            path,
            p,
            std::collections::BTreeMap::from([
                ("command".to_string(), "simulate".to_string()),
                ("road".to_string(), road_json.to_string()),
                (
                    "integrator".to_string(),
                    suspension.integrator().name().to_string(),
                ),
                ("dt_s".to_string(), format!("{:e}", args.dt)),
                (
                    "suspension".to_string(),
                    crate::cli_optimize::mode_json(&mode).to_string(),
                ),
            ]),
            quarter_car::record::Overwrite::from_force(args.force),
        )?),
        None => None,
    };
    let started = std::time::Instant::now();
    for k in 0..steps {
        let out = suspension.step(road::span(&iso, k, args.dt));
        let (n, t_s) = (k + 1, (k + 1) as f64 * args.dt);
        metrics.add(t_s, &out);
        if let Some(w) = writer.as_mut() {
            w.state(n, t_s, &out);
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    if let Some(w) = writer {
        w.finish()?;
    }
    let m = metrics.finish().map_err(|e| anyhow::anyhow!("{e}"))?;
    if args.format.json {
        return print_json(&json!({
            "parameters": params_json(p),
            "suspension": crate::cli_optimize::mode_json(&mode),
            "road": road_json,
            "integrator": suspension.integrator().name(),
            "dt_s": args.dt,
            "steps": steps,
            "metrics": crate::cli_optimize::metrics_json(&m),
            "simulated_s": steps as f64 * args.dt,
            "wall_s": wall_s,
        }));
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
    crate::cli_optimize::print_metrics(&m);
    println!(
        "simulated {:.3} s in {wall_s:.3} s of wall time",
        steps as f64 * args.dt
    );
    Ok(())
}

/// `quarter-car simulate`.
pub fn simulate(args: &SimulateArgs) -> Result<()> {
    let p = args.params.params()?;
    if args.road == SimulateRoad::Iso8608 {
        return simulate_iso8608(args, &p);
    }
    let frequencies = args.frequencies()?;
    let template = args.template(&p)?;
    let mode = args.suspension.mode()?;
    nyquist_check(&frequencies, template.dt_s)?;
    let started = std::time::Instant::now();
    let spinner = crate::cli_progress::spinner("simulate");
    spinner.set_message(format!("{} sine runs", frequencies.len()));
    let results = match &args.out {
        None => sim::run_sweep_mode(&p, &mode, &template, &frequencies)?,
        Some(path) => crate::batch_record::record_sweep(
            path,
            &p,
            &mode,
            &template,
            &frequencies,
            &args.settle,
            quarter_car::record::Overwrite::from_force(args.force),
        )?,
    };
    spinner.finish_and_clear();
    let wall_s = started.elapsed().as_secs_f64();
    let simulated_s: f64 = results.iter().map(|r| r.steps as f64 * r.run.dt_s).sum();
    if args.format.json {
        let mut doc = simulate_json(&p, &template, &results, wall_s, simulated_s);
        doc["suspension"] = crate::cli_optimize::mode_json(&mode);
        return print_json(&doc);
    }
    let mut out = std::io::stdout().lock();
    if args.format.csv {
        writeln!(out, "frequency_hz,output,measured_gain,analytic_gain,relative_gain_error,measured_phase_deg,analytic_phase_deg,phase_error_deg")?;
        for r in &results {
            for g in &r.gains {
                writeln!(
                    out,
                    "{},{},{},{},{},{},{},{}",
                    r.run.frequency_hz,
                    g.output.name(),
                    g.measured_gain,
                    g.analytic_gain,
                    g.relative_gain_error(),
                    g.measured_phase_deg,
                    g.analytic_phase_deg,
                    g.phase_error_deg()
                )?;
            }
        }
        return Ok(());
    }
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
            crate::cli_optimize::mode_json(&mode),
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
    for r in &results {
        for g in &r.gains {
            writeln!(
                out,
                "{:>9.4} {:<22} {:>16.9} {:>16.9} {:>11.2e} {:>10.4} {:>10.4} {:>9.2e}",
                r.run.frequency_hz,
                g.output.name(),
                g.measured_gain,
                g.analytic_gain,
                g.relative_gain_error(),
                g.measured_phase_deg,
                g.analytic_phase_deg,
                g.phase_error_deg()
            )?;
        }
    }
    writeln!(
        out,
        "simulated {simulated_s:.3} s in {wall_s:.3} s of wall time ({:.0}x real time)",
        simulated_s / wall_s
    )?;
    Ok(())
}

fn simulate_json(
    p: &Params,
    template: &SineRun,
    results: &[SineRunResult],
    wall_s: f64,
    simulated_s: f64,
) -> Value {
    let runs: Vec<Value> = results
        .iter()
        .map(|r| {
            let mut outputs = serde_json::Map::new();
            for g in &r.gains {
                let suffix = g.output.gain_key_suffix();
                outputs.insert(
                    g.output.name().into(),
                    json!({
                        format!("measured_gain_{suffix}"): g.measured_gain,
                        format!("analytic_gain_{suffix}"): g.analytic_gain,
                        "relative_gain_error": g.relative_gain_error(),
                        "measured_phase_deg": g.measured_phase_deg,
                        "analytic_phase_deg": g.analytic_phase_deg,
                        "phase_error_deg": g.phase_error_deg(),
                    }),
                );
            }
            json!({
                "frequency_hz": r.run.frequency_hz,
                "settle_s": r.settle_s,
                "window_s": r.window_s,
                "steps": r.steps,
                "outputs": outputs,
            })
        })
        .collect();
    json!({
        "parameters": params_json(p),
        "integrator": template.integrator.name(),
        "dt_s": template.dt_s,
        "amplitude_m": template.amplitude_m,
        "cycles": template.cycles,
        "runs": runs,
        "simulated_s": simulated_s,
        "wall_s": wall_s,
    })
}
