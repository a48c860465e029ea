//! `quarter-car simulate-road`: a broadband road (chirp or ISO 8608) from rest, recorded for
//! `analyze`'s H1 estimate.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::{Args, ValueEnum};

use quarter_car::model::Integrator;
use quarter_car::record::metadata::{ChirpRoad, Iso8608Road, RoadReport, RunMetadata};
use quarter_car::road::{self, Road, RoadQuantity};

use super::args::{check_dt, check_mode, road_class_arg, road_error, ParamArgs, SuspensionArgs};
use super::output::{params_json, print_json};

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
    pub params: ParamArgs,
    #[command(flatten)]
    pub suspension: SuspensionArgs,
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

/// The road's parameters this command sets, and its options for them.
const ROAD_OPTIONS: &[(RoadQuantity, &str)] = &[
    (RoadQuantity::ChirpStartFrequency, "--chirp-start-hz"),
    (RoadQuantity::ChirpEndFrequency, "--chirp-end-hz"),
    (RoadQuantity::ChirpDuration, "--chirp-duration"),
    (RoadQuantity::Amplitude, "--amplitude"),
    (RoadQuantity::VehicleSpeed, "--speed"),
];

/// `quarter-car simulate-road`.
pub fn run(args: &SimulateRoadArgs) -> Result<()> {
    let p = args.params.params()?;
    if !(args.duration.is_finite() && args.duration > 0.0) {
        bail!(
            "--duration {} is invalid: it must be finite and greater than 0",
            args.duration
        );
    }
    check_dt(args.dt)?;
    let mode = args.suspension.mode()?;
    check_mode(&mode, &p, args.dt, Integrator::Exact)?;
    let mut model = quarter_car::model::Suspension::new(p, mode, args.dt, Integrator::Exact)?;
    let steps = (args.duration / args.dt).round() as u64;
    let nyquist = 0.5 / args.dt;
    let (road_report, road): (RoadReport, Box<dyn Road>) = match args.road {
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
            .map_err(|e| road_error(e, ROAD_OPTIONS))?;
            (
                RoadReport::Chirp(ChirpRoad {
                    start_frequency_hz: args.chirp_start_hz,
                    end_frequency_hz: args.chirp_end_hz,
                    duration_s: duration,
                    sweep: sweep.as_str().to_string(),
                    amplitude_m: args.amplitude,
                }),
                Box::new(chirp),
            )
        }
        RoadArg::Iso8608 => {
            let class = road_class_arg(&args.road_class)?;
            let iso = road::Iso8608::new(class, args.speed, args.seed)
                .map_err(|e| road_error(e, ROAD_OPTIONS))?;
            let band = iso.frequency_band_hz();
            (
                RoadReport::Iso8608(Iso8608Road {
                    class: class.letter().to_string(),
                    vehicle_speed_m_per_s: args.speed,
                    seed: args.seed,
                    band_hz: [band.0, band.1],
                    rms_m: iso.rms_m(),
                    duration_s: None,
                    settle_s: None,
                }),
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
    let metadata = RunMetadata {
        command: Some("simulate-road".into()),
        road: Some(road_report.clone()),
        integrator: Some(model.integrator()),
        dt_s: Some(args.dt),
        suspension: Some(mode),
        ..RunMetadata::default()
    };
    let started = std::time::Instant::now();
    let mut writer = quarter_car::batch::BatchWriter::create(
        &args.out,
        &p,
        metadata,
        quarter_car::record::Overwrite::from_force(args.force),
    )?;
    let bar = super::output::progress::bar("simulate-road", steps);
    quarter_car::sim::run_road(&mut model, &Dyn(road.as_ref()), steps, |n, t, out| {
        writer.state(n, t, out);
        if n % super::output::progress::EVERY_STEPS == 0 {
            bar.set_position(n);
        }
    });
    bar.finish_and_clear(); // before the writer logs what it recorded
    writer.finish()?;
    let wall_s = started.elapsed().as_secs_f64();
    if args.json {
        return print_json(&SimulateRoadDocument {
            file: args.out.display().to_string(),
            road: &road_report,
            steps,
            dt_s: args.dt,
            simulated_s: steps as f64 * args.dt,
            wall_s,
            parameters: params_json(&p),
        });
    }
    println!(
        "recorded {} s of {} road ({steps} steps) to {} in {wall_s:.2} s",
        steps as f64 * args.dt,
        road_report.source(),
        args.out.display()
    );
    Ok(())
}

/// `simulate-road --json` (INTERFACE.md).
#[derive(serde::Serialize)]
struct SimulateRoadDocument<'a> {
    /// The recording written.
    file: String,
    road: &'a RoadReport,
    steps: u64,
    dt_s: f64,
    simulated_s: f64,
    wall_s: f64,
    parameters: serde_json::Value,
}
