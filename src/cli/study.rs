//! `quarter-car study`: the paper's section 4 in one command.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use super::output::print_json;

/// `quarter-car study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// Output folder for the recordings, plots, report.md and study.json.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Print the study's numbers as one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
    /// Record every state of every case (about 650 MB in all); by default each case's
    /// recording keeps only what the report uses: each frequency's fit window, and 4.4's
    /// start-up from rest up to its largest values (about 150 MB in all).
    #[arg(long, visible_alias = "keep-recordings")]
    pub full_recordings: bool,
}

/// `quarter-car study`.
pub fn run(args: &StudyArgs) -> Result<()> {
    let bar = super::output::progress::bar("study", 1);
    let progress = |done: u64, total: u64| {
        bar.set_length(total.max(1));
        bar.set_position(done);
    };
    let started = std::time::Instant::now();
    let options = quarter_car::study::StudyOptions {
        full_recordings: args.full_recordings,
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
        summary.worst_relative_gain_error
    );
    Ok(())
}
