//! The recording commands: `quarter-car info` and `quarter-car recover`.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde_json::{json, Value};

use quarter_car::record::{self, Recording};

/// `quarter-car info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The MCAP recording.
    file: PathBuf,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// `quarter-car recover`.
#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The truncated MCAP file.
    input: PathBuf,
    /// Where to write the valid, indexed file (never the input).
    output: PathBuf,
    /// Replace the output file if it exists (else an existing file is an error).
    #[arg(long)]
    force: bool,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

use crate::cli::print_json;

/// `quarter-car info`: topics, types, counts, duration, rates, parameters, gaps in `step`.
pub fn info(args: &InfoArgs) -> Result<()> {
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
    let steps = state.as_ref().map(|(channel, series)| {
        let gaps = series.gaps();
        let missing: u64 = gaps.iter().map(|g| g.1).sum();
        json!({
            "topic": channel.topic,
            "count": series.len(),
            "first_step": series.step.first(),
            "last_step": series.step.last(),
            "gap_count": gaps.len(),
            "missing_steps": missing,
            "gaps": gaps.iter().take(100).map(|(after, n)| json!({"after_step": after, "missing": n})).collect::<Vec<_>>(),
        })
    });
    let sets = record::optional(rec.parameter_sets(None))?
        .map(|(_, sets)| sets)
        .unwrap_or_default();
    let sets_json: Vec<Value> = sets
        .iter()
        .map(|t| {
            let p = &t.message;
            json!({
                "log_time_s": t.log_time_ns as f64 * 1e-9,
                "sprung_mass_kg": p.sprung_mass,
                "unsprung_mass_kg": p.unsprung_mass,
                "suspension_stiffness_n_per_m": p.suspension_stiffness,
                "suspension_damping_n_s_per_m": p.suspension_damping,
                "tire_stiffness_n_per_m": p.tire_stiffness,
            })
        })
        .collect();
    let quarter_car_meta = metadata.get("quarter_car").cloned().unwrap_or_default();

    if args.json {
        let topics: Vec<Value> = channels
            .iter()
            .map(|c| {
                json!({
                    "topic": c.topic,
                    "type": c.schema_name,
                    "message_encoding": c.message_encoding,
                    "message_count": c.message_count,
                    "rate_hz": rate(c),
                })
            })
            .collect();
        return print_json(&json!({
            "path": args.file,
            "size_bytes": rec.size_bytes(),
            "profile": rec.profile(),
            "start_time_s": start_s,
            "end_time_s": end_s,
            "duration_s": duration_s,
            "topics": topics,
            "parameter_sets": sets_json,
            "steps": steps,
            "metadata": metadata,
        }));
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
        if gaps.is_empty() {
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

/// `quarter-car recover`.
pub fn recover(args: &RecoverArgs) -> Result<()> {
    let report = record::recover(
        &args.input,
        &args.output,
        record::Overwrite::from_force(args.force),
    )?;
    let (lo, hi) = report
        .log_time_bounds_ns
        .map_or((0.0, 0.0), |(a, b)| (a as f64 * 1e-9, b as f64 * 1e-9));
    if args.json {
        return print_json(&json!({
            "input": args.input,
            "output": args.output,
            "messages": report.messages,
            "messages_per_topic": report.messages_per_topic,
            "metadata_records": report.metadata_records,
            "chunks_kept": report.chunks_kept,
            "chunks_dropped": report.chunks_dropped.len(),
            "dropped": report.chunks_dropped,
            "start_time_s": lo,
            "end_time_s": hi,
            "stopped_at": report.stopped_at,
        }));
    }
    println!(
        "recovered {} messages ({lo:.6} s to {hi:.6} s log time) and {} metadata records into {}",
        report.messages,
        report.metadata_records,
        args.output.display()
    );
    for (topic, n) in &report.messages_per_topic {
        println!("  {topic}: {n}");
    }
    println!(
        "kept {} chunks whose CRC and records check, left out {}",
        report.chunks_kept,
        report.chunks_dropped.len()
    );
    for reason in &report.chunks_dropped {
        println!("  left out {reason}");
    }
    match &report.stopped_at {
        Some(reason) => println!("reading stopped {reason}: what follows is lost"),
        None => println!("the input's records were readable to its footer"),
    }
    Ok(())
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
    #[arg(long, value_enum, default_value_t = crate::cli::IntegratorArg::Exact)]
    integrator: crate::cli::IntegratorArg,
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
pub fn replay(args: &ReplayArgs) -> Result<()> {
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
    let mut comparison = Comparison::default();
    let mut writer = match &args.out {
        Some(path) => Some(crate::batch_record::BatchWriter::create(
            path,
            &params,
            std::collections::BTreeMap::from([
                ("command".to_string(), "replay".to_string()),
                (
                    "replayed_from".to_string(),
                    args.input.display().to_string(),
                ),
                ("road".to_string(), road_description.clone()),
            ]),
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
    let bar = crate::cli_progress::bar("replay", last_step);
    let report = rp::replay(
        &params,
        &road,
        args.dt,
        args.integrator.into(),
        |step, t_s, out| {
            if let Some(w) = writer.as_mut() {
                w.state(step, t_s, out);
            }
            if step % crate::cli_progress::EVERY_STEPS == 0 {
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
        return print_json(&json!({
            "input": args.input,
            "road": road_description,
            "steps": report.steps,
            "rejected_samples": report.rejected_samples,
            "first_rejection": report.first_rejection,
            "parameters_overridden": overridden,
            "parameters": crate::cli::params_json(&params),
            "compared_states": comparison.compared,
            "bit_identical_states": comparison.bit_identical,
            "max_abs_difference": comparison.max_abs_diff,
            "wall_s": wall_s,
        }));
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
