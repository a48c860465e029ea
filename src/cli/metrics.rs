//! `quarter-car metrics`: ride comfort and road holding of one design on a road (analytic,
//! simulated, semi-active), or of a recording's states.

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;

use serde_json::Value;

use quarter_car::analysis::comfort::analytic_metrics;

use super::args::{comfort_error, explain, simulated_road};
use super::args::{ParamArgs, RoadArgs, RoadDocument, SemiActiveArgs, SimArgs, SimulationReport};
use super::output::{
    mode_rows, params_json, print_json, print_metrics, print_modes, MetricsReport, ModeRow,
};
use quarter_car::record::closed_loop::ClosedLoopSummary;

/// `quarter-car metrics`.
#[derive(Debug, Args)]
pub struct MetricsArgs {
    #[command(flatten)]
    pub params: ParamArgs,
    #[command(flatten)]
    pub road: RoadArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    #[command(flatten)]
    pub semi_active: SemiActiveArgs,
    /// Take the metrics of a recording's states instead (an MCAP file of `simulate --out` or the
    /// node); the car is the recording's first parameter set, else the parameter options. The
    /// first --settle seconds are skipped.
    #[arg(long, value_name = "MCAP")]
    pub recording: Option<std::path::PathBuf>,
    /// The QuarterCarState topic of --recording [default: the first].
    #[arg(long, value_name = "TOPIC", requires = "recording")]
    pub topic: Option<String>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `quarter-car metrics --recording`: the metrics of recorded states.
fn recording_metrics(args: &MetricsArgs, path: &std::path::Path) -> Result<()> {
    use quarter_car::analysis::comfort::metrics_from_samples;
    use quarter_car::model::Outputs;
    let recording = quarter_car::record::Recording::open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    let (channel, s) = recording
        .states(args.topic.as_deref())
        .with_context(|| format!("reading the states of {}", path.display()))?;
    if s.len() < 3 {
        bail!(
            "{} has {} states on {}: too few to measure",
            path.display(),
            s.len(),
            channel.topic
        );
    }
    let params = match quarter_car::record::optional(recording.parameter_sets(None))? {
        Some((_, sets)) if !sets.is_empty() => sets[0]
            .message
            .params()
            .map_err(|e| anyhow!("the recording's parameter set is invalid: {e}"))?,
        _ => args.params.params()?,
    };
    // A file that keeps only windows of steps (a study's): metrics across windows would join
    // unrelated runs, so they are of the last window alone (a settled fit window).
    let windows = quarter_car::record::metadata::RunMetadata::of(&recording)
        .map(|m| m.recorded_windows)
        .unwrap_or_default();
    let (lo, hi) = match windows.last() {
        Some(w) => (
            s.step.partition_point(|&x| x < w[0]),
            s.step.partition_point(|&x| x <= w[1]),
        ),
        None => (0, s.len()),
    };
    if hi - lo < 3 {
        bail!(
            "{} has {} states in its last kept window on {}: too few to measure",
            path.display(),
            hi - lo,
            channel.topic
        );
    }
    let window_note = windows.last().map(|w| {
        format!(
            "the file keeps only {} windows of steps (metadata recorded: fit_windows); these are the metrics of the last, steps {} to {}, a settled fit window, so --settle is not applied",
            windows.len(),
            w[0],
            w[1]
        )
    });
    let mut steps: Vec<f64> = s.stamp_s[lo..hi].windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let dt_s = steps[steps.len() / 2];
    let gaps: Vec<&[u64]> = s.step[lo..hi]
        .windows(2)
        .filter(|w| w[1] != w[0] + 1)
        .collect();
    let t0 = s.stamp_s[lo];
    let samples = (lo..hi).map(|i| {
        (
            s.stamp_s[i] - t0,
            Outputs {
                road_displacement_m: s.road_displacement_m[i],
                sprung_displacement_m: s.sprung_displacement_m[i],
                unsprung_displacement_m: s.unsprung_displacement_m[i],
                sprung_velocity_m_per_s: s.sprung_velocity_m_per_s[i],
                unsprung_velocity_m_per_s: s.unsprung_velocity_m_per_s[i],
                sprung_acceleration_m_per_s2: s.sprung_acceleration_m_per_s2[i],
                unsprung_acceleration_m_per_s2: s.unsprung_acceleration_m_per_s2[i],
                suspension_travel_m: s.suspension_travel_m[i],
                tire_deflection_m: s.tire_deflection_m[i],
            },
        )
    });
    let settle_s = if windows.is_empty() {
        args.sim.settle
    } else {
        0.0
    };
    let m = metrics_from_samples(&params, dt_s, settle_s, samples)
        .map_err(|e| comfort_error(e, "the recording's sample step"))?;
    let duration_s = s.stamp_s[hi - 1] - t0;
    // A closed loop: the actuator's figures beside the car's (summed over the same states).
    let closed_loop =
        quarter_car::record::closed_loop::summarize(&recording)?.map(|(_, _, summary)| summary);
    if args.json {
        return print_json(&RecordingMetricsDocument {
            recording: path.display().to_string(),
            topic: &channel.topic,
            states: hi - lo,
            recorded_windows: &windows,
            window: windows.last(),
            sample_step_s: dt_s,
            duration_s,
            settle_s,
            step_gaps: gaps.len(),
            parameters: params_json(&params),
            metrics: MetricsReport::of(&m),
            closed_loop: closed_loop.as_ref(),
        });
    }
    println!(
        "Recording: {} ({}: {} states, {:.3} s at {:.6} s steps, {} gaps; first {} s skipped)",
        path.display(),
        channel.topic,
        hi - lo,
        duration_s,
        dt_s,
        gaps.len(),
        settle_s
    );
    if let Some(note) = &window_note {
        println!("  note: {note}");
    }
    print_metrics(&m);
    if let Some(c) = &closed_loop {
        println!("Closed loop (over the whole recording):");
        for line in c.lines() {
            println!("  {line}");
        }
    }
    if !gaps.is_empty() {
        println!(
            "  note: {} gaps in step; the Wk filter assumes evenly spaced samples",
            gaps.len()
        );
    }
    Ok(())
}

/// `quarter-car metrics`.
pub fn run(args: &MetricsArgs) -> Result<()> {
    if let Some(path) = &args.recording {
        return recording_metrics(args, path);
    }
    let params = args.params.params()?;
    let road = args.road.check()?;
    let analytic = analytic_metrics(&params, &road.spectrum);
    let simulated = match &road.iso {
        Some(_) => {
            let spinner = super::output::progress::spinner("metrics");
            spinner.set_message("simulating the passive and semi-active dampers");
            let sim = simulated_road(&road, &args.sim)?;
            let settings = args.semi_active.settings()?;
            let modes = quarter_car::optimize::compare_modes(&params, &sim, &settings, None)
                .map_err(explain)?;
            spinner.finish_and_clear();
            Some(modes)
        }
        None => None,
    };
    if args.json {
        return print_json(&RoadMetricsDocument {
            road: &road.report,
            parameters: params_json(&params),
            analytic: MetricsReport::of(&analytic),
            simulation: simulated.as_ref().map(|_| args.sim.report()),
            simulated: simulated.as_ref().map(|m| mode_rows(m, None)),
        });
    }
    println!("Road: {}", road.label);
    println!(
        "Design: Ks {:.1} N/m, C {:.1} N s/m ({:.3} Hz, {:.1} % damping)",
        params.suspension_stiffness_n_per_m(),
        params.suspension_damping_n_s_per_m(),
        params.natural_frequency_hz(),
        params.damping_ratio() * 100.0
    );
    println!("Analytic (transfer functions and the road spectrum):");
    println!(
        "  Wk-weighted RMS sprung acceleration  {:.4} m/s^2 ({})",
        analytic.wk_rms_sprung_acceleration_m_per_s2,
        analytic.comfort_rating()
    );
    println!(
        "  RMS sprung acceleration              {:.4} m/s^2",
        analytic.rms_sprung_acceleration_m_per_s2
    );
    println!(
        "  RMS dynamic tyre load / static load  {:.4}",
        analytic.rms_dynamic_tire_load_ratio
    );
    println!(
        "  RMS working space                    {:.5} m",
        analytic.rms_working_space_m
    );
    if let (Some(a), Some(t), Some(w)) = (
        analytic.peak_sprung_acceleration_m_per_s2,
        analytic.peak_dynamic_tire_load_ratio,
        analytic.peak_working_space_m,
    ) {
        println!(
            "  peaks: acceleration {a:.4} m/s^2, tyre load ratio {t:.4}, working space {w:.5} m"
        );
    }
    if let Some(rows) = &simulated {
        println!(
            "Simulated ({} s at dt {} s, seed {}), passive and semi-active with the same spring:",
            args.sim.duration, args.sim.dt, args.road.seed
        );
        print_modes(rows);
        let p = rows[0].metrics;
        println!(
            "  passive peaks: acceleration {:.4} m/s^2, tyre load ratio {:.4}, working space {:.5} m",
            p.peak_sprung_acceleration_m_per_s2.unwrap_or(f64::NAN),
            p.peak_dynamic_tire_load_ratio.unwrap_or(f64::NAN),
            p.peak_working_space_m.unwrap_or(f64::NAN)
        );
    }
    Ok(())
}

/// `metrics --recording --json` (INTERFACE.md).
#[derive(serde::Serialize)]
struct RecordingMetricsDocument<'a> {
    recording: String,
    topic: &'a str,
    states: usize,
    /// A file that keeps only windows of steps: the windows, and the one measured (the last).
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    recorded_windows: &'a [[u64; 2]],
    #[serde(skip_serializing_if = "Option::is_none")]
    window: Option<&'a [u64; 2]>,
    sample_step_s: f64,
    duration_s: f64,
    settle_s: f64,
    step_gaps: usize,
    parameters: Value,
    metrics: MetricsReport,
    closed_loop: Option<&'a ClosedLoopSummary>,
}

/// `metrics --json` on a road: analytic, and simulated when asked.
#[derive(serde::Serialize)]
struct RoadMetricsDocument<'a> {
    road: &'a RoadDocument,
    parameters: Value,
    analytic: MetricsReport,
    simulation: Option<SimulationReport>,
    simulated: Option<Vec<ModeRow>>,
}
