//! `quarter-car recover`: a truncated recording rewritten into a valid, indexed file.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde_json::json;

use quarter_car::record;

use super::output::print_json;

/// `quarter-car recover`.
#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The truncated MCAP file.
    input: PathBuf,
    /// Where to write the valid, indexed file (must differ from the input).
    output: PathBuf,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// `quarter-car recover`.
pub fn run(args: &RecoverArgs) -> Result<()> {
    let same = match (args.input.canonicalize(), args.output.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        anyhow::bail!(
            "recover: the output {} must not be the input",
            args.output.display()
        );
    }
    let report = record::recover(&args.input, &args.output)?;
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
    match &report.stopped_at {
        Some(reason) => println!("the input ends in an incomplete record ({reason}): what follows the last complete chunk is lost"),
        None => println!("the input was readable to its end"),
    }
    Ok(())
}
