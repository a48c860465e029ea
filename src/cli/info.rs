//! `quarter-car info`: topics, types, counts, duration, rates, parameters, gaps in step,
//! simulation control, and a closed loop's modes, commands, force or damping applied and
//! delays.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde::Serialize;

use quarter_car::record::{self, Recording};

use super::output::print_json;

/// `quarter-car info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The MCAP recording.
    file: PathBuf,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// `quarter-car info`: topics, types, counts, duration, rates, parameters, gaps in `step`.
pub fn run(args: &InfoArgs) -> Result<()> {
    let rec = Recording::open(&args.file)?;
    let bounds = rec.log_time_bounds_ns();
    let (start_s, end_s) = bounds.map_or((0.0, 0.0), |(a, b)| (a as f64 * 1e-9, b as f64 * 1e-9));
    let duration_s = end_s - start_s;
    let channels = rec.channels();
    let metadata = rec.metadata()?;
    let bounds = rec.channel_time_bounds_ns()?;
    // A topic's rate over its own first to last message.
    let rate = |c: &record::ChannelSummary| {
        let (first, last) = bounds.get(&c.id).copied()?;
        (last > first && c.message_count > 1)
            .then(|| (c.message_count - 1) as f64 / ((last - first) as f64 * 1e-9))
    };

    let state = record::optional(rec.states(None))?;
    // A file that keeps only windows of steps (a study's): the gaps between them are by design.
    // Info reads broken metadata too, so a bad value only loses this.
    let windows = record::metadata::RunMetadata::of(&rec)
        .map(|m| m.recorded_windows)
        .unwrap_or_default();
    let by_design = |after: u64, n: u64| {
        windows
            .windows(2)
            .any(|w| w[0][1] == after && w[1][0] == after + n + 1)
    };
    let steps = state.as_ref().map(|(channel, series)| {
        let gaps = series.gaps();
        let missing: u64 = gaps.iter().map(|g| g.1).sum();
        let unexpected = gaps.iter().filter(|g| !by_design(g.0, g.1)).count();
        let fit_windows = !windows.is_empty();
        StepsDocument {
            topic: channel.topic.clone(),
            count: series.len(),
            first_step: series.step.first().copied(),
            last_step: series.step.last().copied(),
            gap_count: gaps.len(),
            missing_steps: missing,
            gaps: gaps
                .iter()
                .take(100)
                .map(|&(after_step, missing)| Gap {
                    after_step,
                    missing,
                })
                .collect(),
            recorded: fit_windows.then_some(record::metadata::RECORDED_FIT_WINDOWS),
            recorded_windows: windows.clone(),
            gaps_not_between_windows: fit_windows.then_some(unexpected),
        }
    });
    let sets = record::optional(rec.parameter_sets(None))?
        .map(|(_, sets)| sets)
        .unwrap_or_default();
    let sets_json: Vec<ParameterSet> = sets
        .iter()
        .map(|t| {
            let p = &t.message;
            ParameterSet {
                log_time_s: t.log_time_ns as f64 * 1e-9,
                sprung_mass_kg: p.sprung_mass,
                unsprung_mass_kg: p.unsprung_mass,
                suspension_stiffness_n_per_m: p.suspension_stiffness,
                suspension_damping_n_s_per_m: p.suspension_damping,
                tire_stiffness_n_per_m: p.tire_stiffness,
            }
        })
        .collect();
    let quarter_car_meta = metadata.get("quarter_car").cloned().unwrap_or_default();
    let sim_events = record::sim_events::read(&rec)?;
    let closed_loop = record::closed_loop::summarize(&rec)?.map(|(_, _, summary)| summary);

    if args.json {
        let topics: Vec<Topic> = channels
            .iter()
            .map(|c| Topic {
                topic: &c.topic,
                schema_name: &c.schema_name,
                message_encoding: &c.message_encoding,
                message_count: c.message_count,
                rate_hz: rate(c),
            })
            .collect();
        return print_json(&InfoDocument {
            path: &args.file,
            size_bytes: rec.size_bytes(),
            profile: rec.profile(),
            start_time_s: start_s,
            end_time_s: end_s,
            duration_s,
            topics,
            parameter_sets: sets_json,
            steps,
            simulation_control: &sim_events,
            closed_loop: closed_loop.as_ref(),
            metadata: &metadata,
        });
    }
    println!(
        "file       {} ({} bytes, profile {})",
        args.file.display(),
        rec.size_bytes(),
        rec.profile().unwrap_or_default()
    );
    println!("time       {start_s:.6} s to {end_s:.6} s log time: {duration_s:.6} s");
    println!("topics");
    for c in &channels {
        let r = rate(c).map_or(String::new(), |r| format!("{r:>10.3} Hz"));
        println!(
            "  {:<34} {:<40} {:>9} msgs {r}",
            c.topic, c.schema_name, c.message_count
        );
    }
    if let Some((channel, series)) = &state {
        let gaps = series.gaps();
        let missing: u64 = gaps.iter().map(|g| g.1).sum();
        let range = match (series.step.first(), series.step.last()) {
            (Some(a), Some(b)) => format!("steps {a} to {b}"),
            _ => "no states".to_string(),
        };
        if !windows.is_empty() {
            let kept: u64 = windows.iter().map(|w| w[1] - w[0] + 1).sum();
            let others: Vec<&(u64, u64)> = gaps.iter().filter(|g| !by_design(g.0, g.1)).collect();
            println!(
                "steps      {} on {}: the file keeps only {} windows of steps, {kept} steps (metadata recorded: fit_windows), the gaps between them by design; {}",
                range,
                channel.topic,
                windows.len(),
                if others.is_empty() {
                    "no other gap".to_string()
                } else {
                    format!("{} other gaps", others.len())
                }
            );
            for w in windows.iter().take(10) {
                println!("             kept steps {} to {}", w[0], w[1]);
            }
            for (after, n) in others.iter().take(10) {
                println!("             after step {after}: {n} missing");
            }
        } else if gaps.is_empty() {
            println!("steps      {} on {}: no gap", range, channel.topic);
        } else {
            println!(
                "steps      {} on {}: {} gaps, {missing} steps missing",
                range,
                channel.topic,
                gaps.len()
            );
            for (after, n) in gaps.iter().take(10) {
                println!("             after step {after}: {n} missing");
            }
        }
    }
    if !sets.is_empty() {
        println!(
            "parameter sets ({}: the first, then every change)",
            sets.len()
        );
        for t in sets.iter().take(20) {
            let p = &t.message;
            println!(
                "  at {:.6} s: m2 {} kg, m1 {} kg, Ks {} N/m, C {} N s/m, Kw {} N/m",
                t.log_time_ns as f64 * 1e-9,
                p.sprung_mass,
                p.unsprung_mass,
                p.suspension_stiffness,
                p.suspension_damping,
                p.tire_stiffness
            );
        }
    }
    super::info_sim::print(&sim_events);
    if let Some(c) = &closed_loop {
        println!("closed loop (the commands on their steps, by the node's rules)");
        for line in c.lines() {
            println!("  {line}");
        }
    }
    if !quarter_car_meta.is_empty() {
        println!("run settings (metadata record quarter_car)");
        for (k, v) in &quarter_car_meta {
            if k != "parameters" {
                println!("  {k}: {v}");
            }
        }
    }
    let others: Vec<&String> = metadata
        .keys()
        .filter(|k| k.as_str() != "quarter_car")
        .collect();
    if !others.is_empty() {
        println!(
            "other metadata records: {}",
            others
                .iter()
                .map(|s| s.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(())
}

/// `info --json` (INTERFACE.md).
#[derive(Serialize)]
struct InfoDocument<'a> {
    path: &'a std::path::Path,
    size_bytes: u64,
    profile: Option<String>,
    start_time_s: f64,
    end_time_s: f64,
    duration_s: f64,
    topics: Vec<Topic<'a>>,
    parameter_sets: Vec<ParameterSet>,
    steps: Option<StepsDocument>,
    simulation_control: &'a [record::sim_events::SimEvent],
    closed_loop: Option<&'a record::closed_loop::ClosedLoopSummary>,
    metadata: &'a std::collections::BTreeMap<String, std::collections::BTreeMap<String, String>>,
}

/// One channel.
#[derive(Serialize)]
struct Topic<'a> {
    topic: &'a str,
    #[serde(rename = "type")]
    schema_name: &'a str,
    message_encoding: &'a str,
    message_count: u64,
    /// Over the topic's own first to last message; none with fewer than two.
    rate_hz: Option<f64>,
}

/// A `~/parameters` message: the first, then every change.
#[derive(Serialize)]
struct ParameterSet {
    log_time_s: f64,
    sprung_mass_kg: f64,
    unsprung_mass_kg: f64,
    suspension_stiffness_n_per_m: f64,
    suspension_damping_n_s_per_m: f64,
    tire_stiffness_n_per_m: f64,
}

/// The states' steps and the gaps in them (the first 100 listed).
#[derive(Serialize)]
struct StepsDocument {
    topic: String,
    count: usize,
    first_step: Option<u64>,
    last_step: Option<u64>,
    gap_count: usize,
    missing_steps: u64,
    gaps: Vec<Gap>,
    /// A file that keeps only windows of steps: `fit_windows`, and the windows kept.
    #[serde(skip_serializing_if = "Option::is_none")]
    recorded: Option<&'static str>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    recorded_windows: Vec<[u64; 2]>,
    /// The gaps that are not between kept windows.
    #[serde(skip_serializing_if = "Option::is_none")]
    gaps_not_between_windows: Option<usize>,
}

/// Steps missing after a step.
#[derive(Serialize)]
struct Gap {
    after_step: u64,
    missing: u64,
}
