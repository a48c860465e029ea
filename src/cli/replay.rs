//! `quarter-car replay`: a recording's road through the model again, compared with the recorded
//! states, optionally recorded.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use quarter_car::record::metadata::RunMetadata;
use quarter_car::record::{self, Recording};

use super::args::IntegratorArg;
use super::output::{params_json, print_json};

/// `replay --json` (INTERFACE.md).
#[derive(serde::Serialize)]
struct ReplayDocument<'a> {
    input: &'a std::path::Path,
    /// Which road was replayed, from where.
    road: &'a str,
    steps: u64,
    rejected_samples: u64,
    first_rejection: Option<&'a str>,
    parameters_overridden: bool,
    parameters: serde_json::Value,
    compared_states: u64,
    /// A file that keeps only windows of steps: the windows whose states were compared.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    recorded_windows: &'a [[u64; 2]],
    bit_identical_states: u64,
    max_abs_difference: f64,
    wall_s: f64,
}

/// `quarter-car replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording whose road to replay.
    input: PathBuf,
    /// Topic to take the road from. Default: this program's own run settings (a batch
    /// recording), else the first RoadProfile topic.
    #[arg(long, value_name = "TOPIC")]
    road_topic: Option<String>,
    /// Numeric field of --road-topic's messages that is the road displacement [m], dot
    /// separated (e.g. `data`, `point.z`) [default: displacement].
    #[arg(long, value_name = "FIELD", requires = "road_topic")]
    road_field: Option<String>,
    /// Integration step for a road of samples [s].
    #[arg(long, value_name = "S", default_value_t = 0.001)]
    dt: f64,
    /// Integrator for a road of samples.
    #[arg(long, value_enum, default_value_t = IntegratorArg::Exact)]
    integrator: IntegratorArg,
    /// Replace the recorded sprung mass m2 [kg] (default: the recorded value).
    #[arg(long, value_name = "KG", allow_negative_numbers = true)]
    sprung_mass: Option<f64>,
    /// Replace the recorded unsprung mass m1 [kg] (default: the recorded value).
    #[arg(long, value_name = "KG", allow_negative_numbers = true)]
    unsprung_mass: Option<f64>,
    /// Replace the recorded suspension stiffness Ks [N/m] (default: the recorded value).
    #[arg(long, value_name = "N_PER_M", allow_negative_numbers = true)]
    suspension_stiffness: Option<f64>,
    /// Replace the recorded suspension damping C [N s/m] (default: the recorded value).
    #[arg(long, value_name = "N_S_PER_M", allow_negative_numbers = true)]
    suspension_damping: Option<f64>,
    /// Replace the recorded tyre stiffness Kw [N/m] (default: the recorded value).
    #[arg(long, value_name = "N_PER_M", allow_negative_numbers = true)]
    tire_stiffness: Option<f64>,
    /// Record the replayed states to this MCAP file (never the input).
    #[arg(long, value_name = "FILE.mcap")]
    out: Option<PathBuf>,
    /// Replace the --out file if it exists (else an existing file is an error).
    #[arg(long, requires = "out")]
    force: bool,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

impl ReplayArgs {
    fn overrides(&self) -> [(&'static str, Option<f64>); 5] {
        [
            ("sprung_mass", self.sprung_mass),
            ("unsprung_mass", self.unsprung_mass),
            ("suspension_stiffness", self.suspension_stiffness),
            ("suspension_damping", self.suspension_damping),
            ("tire_stiffness", self.tire_stiffness),
        ]
    }
}

/// Field by field comparison of replayed and recorded states of the same step.
#[derive(Debug, Default)]
struct Comparison {
    compared: u64,
    bit_identical: u64,
    max_abs_diff: f64,
}

/// `quarter-car replay`.
pub fn run(args: &ReplayArgs) -> Result<()> {
    use quarter_car::replay::{self as rp, ReplayRoad};

    if let Some(out) = &args.out {
        record::refuse_own_input(out, &[&args.input])?;
    }
    let rec = Recording::open(&args.input)?;
    let recorded = rp::read(&rec, args.road_topic.as_deref(), args.road_field.as_deref())?;
    let mut params = recorded.params;
    if recorded.param_sets > 1
        && !matches!(recorded.road, ReplayRoad::Node(_) | ReplayRoad::LockStep(_))
    {
        log::warn!(
            "{} changes the parameters {} times; the replay uses the first set throughout",
            args.input.display(),
            recorded.param_sets - 1
        );
    }
    let mut overridden = false;
    for (name, value) in args.overrides() {
        if let Some(v) = value {
            params = params
                .with(name, v)
                .map_err(|e| anyhow::anyhow!("--{}: {e}", name.replace('_', "-")))?;
            overridden = true;
        }
    }
    let (road, road_description) = (recorded.road, recorded.description);

    // The recorded states to compare with, by step.
    let recorded = record::optional(rec.states(None))?.map(|(_, s)| s);
    // A file that keeps only windows of steps (a study's): the replay makes every step from the
    // run's settings and compares those kept.
    let windows = RunMetadata::of(&rec)
        .map(|m| m.recorded_windows)
        .unwrap_or_default();
    let mut comparison = Comparison::default();
    let mut writer = match &args.out {
        Some(path) => Some(quarter_car::batch::BatchWriter::create(
            path,
            &params,
            RunMetadata {
                command: Some("replay".into()),
                replayed_from: Some(args.input.display().to_string()),
                replayed_road: Some(road_description.clone()),
                ..RunMetadata::default()
            },
            record::Overwrite::from_force(args.force),
        )?),
        None => None,
    };
    let mut index = 0usize;
    let started = std::time::Instant::now();
    // The recorded states' last step is the length of the work, when there are any.
    let last_step = recorded
        .as_ref()
        .and_then(|s| s.step.last().copied())
        .unwrap_or(0);
    let bar = super::output::progress::bar("replay", last_step);
    let report = rp::replay(
        &params,
        &road,
        args.dt,
        args.integrator.into(),
        |step, t_s, out| {
            if let Some(w) = writer.as_mut() {
                w.state(step, t_s, out);
            }
            if step % super::output::progress::EVERY_STEPS == 0 {
                bar.set_position(step);
            }
            if let Some(series) = &recorded {
                while index < series.len() && series.step[index] < step {
                    index += 1;
                }
                if index < series.len() && series.step[index] == step {
                    let mine = [
                        out.road_displacement_m,
                        out.sprung_displacement_m,
                        out.unsprung_displacement_m,
                        out.sprung_velocity_m_per_s,
                        out.unsprung_velocity_m_per_s,
                        out.sprung_acceleration_m_per_s2,
                        out.unsprung_acceleration_m_per_s2,
                        out.suspension_travel_m,
                        out.tire_deflection_m,
                    ];
                    let theirs = [
                        series.road_displacement_m[index],
                        series.sprung_displacement_m[index],
                        series.unsprung_displacement_m[index],
                        series.sprung_velocity_m_per_s[index],
                        series.unsprung_velocity_m_per_s[index],
                        series.sprung_acceleration_m_per_s2[index],
                        series.unsprung_acceleration_m_per_s2[index],
                        series.suspension_travel_m[index],
                        series.tire_deflection_m[index],
                    ];
                    comparison.compared += 1;
                    if mine
                        .iter()
                        .zip(&theirs)
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                    {
                        comparison.bit_identical += 1;
                    }
                    for (a, b) in mine.iter().zip(&theirs) {
                        comparison.max_abs_diff = comparison.max_abs_diff.max((a - b).abs());
                    }
                }
            }
        },
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", args.input.display()))?;
    let wall_s = started.elapsed().as_secs_f64();
    bar.finish_and_clear(); // before the writer logs what it recorded
    if let Some(w) = writer {
        w.finish()?;
    }
    if args.json {
        return print_json(&ReplayDocument {
            input: &args.input,
            road: &road_description,
            steps: report.steps,
            rejected_samples: report.rejected_samples,
            first_rejection: report.first_rejection.as_deref(),
            parameters_overridden: overridden,
            parameters: params_json(&params),
            compared_states: comparison.compared,
            recorded_windows: &windows,
            bit_identical_states: comparison.bit_identical,
            max_abs_difference: comparison.max_abs_diff,
            wall_s,
        });
    }
    println!(
        "replayed {} steps of the road from {road_description} in {wall_s:.3} s",
        report.steps
    );
    if report.rejected_samples > 0 {
        println!(
            "{} road samples refused; the first: {}",
            report.rejected_samples,
            report.first_rejection.unwrap_or_default()
        );
    }
    if !windows.is_empty() {
        let kept: u64 = windows.iter().map(|w| w[1] - w[0] + 1).sum();
        println!(
            "the recording keeps only {} windows of steps, {kept} of its {} (metadata recorded: fit_windows): every step was re-simulated from the run's settings, the states between the windows have nothing recorded to compare with",
            windows.len(),
            report.steps
        );
    }
    if comparison.compared > 0 {
        println!(
            "against the {} recorded states of the same steps: {} bit-identical, largest difference {:e}{}",
            comparison.compared,
            comparison.bit_identical,
            comparison.max_abs_diff,
            if overridden { " (parameters overridden)" } else { "" }
        );
    }
    Ok(())
}
