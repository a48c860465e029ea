//! `quarter-car recover`: a truncated recording rewritten into a valid, indexed file.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use quarter_car::record;

use super::output::print_json;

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

/// `quarter-car recover`.
pub fn run(args: &RecoverArgs) -> Result<()> {
    let report = record::recover(
        &args.input,
        &args.output,
        record::Overwrite::from_force(args.force),
    )?;
    let (lo, hi) = report
        .log_time_bounds_ns
        .map_or((0.0, 0.0), |(a, b)| (a as f64 * 1e-9, b as f64 * 1e-9));
    if args.json {
        return print_json(&RecoverDocument {
            input: &args.input,
            output: &args.output,
            messages: report.messages,
            messages_per_topic: &report.messages_per_topic,
            metadata_records: report.metadata_records,
            chunks_kept: report.chunks_kept,
            chunks_dropped: report.chunks_dropped.len(),
            dropped: &report.chunks_dropped,
            start_time_s: lo,
            end_time_s: hi,
            stopped_at: report.stopped_at.as_deref(),
        });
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

/// `recover --json` (INTERFACE.md): what was kept, what was left out and why.
#[derive(serde::Serialize)]
struct RecoverDocument<'a> {
    input: &'a std::path::Path,
    output: &'a std::path::Path,
    messages: u64,
    messages_per_topic: &'a std::collections::BTreeMap<String, u64>,
    metadata_records: u64,
    chunks_kept: u64,
    /// How many chunks were left out.
    chunks_dropped: usize,
    /// Each left out: "at byte N: reason".
    dropped: &'a [String],
    start_time_s: f64,
    end_time_s: f64,
    /// Where and why reading stopped before the footer, if it did.
    stopped_at: Option<&'a str>,
}
