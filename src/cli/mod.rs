//! The clap command line, one module per command (as foxglove/mcap's `rust/cli/src/commands/`):
//! this file holds the [`Cli`], the [`Command`] enum and the dispatch; [`args`] the argument
//! groups every command shares, each turned into a checked configuration once; [`output`] the
//! `--json` documents, printers and progress bars several commands share. A command module
//! imports only `args`, `output` and the library, never a sibling command; batch runs are the
//! library's (`sim`, `batch`, `optimize::compare_modes`).

pub mod analyze;
pub mod args;
pub mod completions;
pub mod design;
#[cfg(test)]
mod help_tests;
pub mod info;
mod info_sim;
#[cfg(feature = "security")]
pub mod keystore;
pub mod metrics;
pub mod optimize;
pub mod output;
pub mod recover;
pub mod replay;
pub mod response;
pub mod simulate;
pub mod simulate_road;
pub mod study;

use anyhow::Result;
use clap::{Parser, Subcommand};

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
    Design(design::DesignArgs),
    /// Print the analytic gain and phase of every output against frequency, and the peaks.
    Response(response::ResponseArgs),
    /// Simulate sine roads from rest as fast as the CPU allows and compare the steady-state gains
    /// measured from the time series with the analytic ones.
    Simulate(simulate::SimulateArgs),
    /// Describe a recording: topics, types, counts, duration, rates, parameters, gaps in step.
    Info(info::InfoArgs),
    /// Rewrite a truncated recording (its writer killed) into a valid, indexed file keeping every
    /// complete chunk.
    Recover(recover::RecoverArgs),
    /// Feed a recording's road through the model again (this program's run settings, a
    /// RoadProfile topic, or any numeric field of any topic), compare with the recorded states,
    /// and optionally record the result.
    Replay(replay::ReplayArgs),
    /// Find the suspension stiffness and damping that minimise the ISO 2631-1 weighted RMS
    /// acceleration on an ISO 8608 road (or the paper's sines) under limits on working space and
    /// dynamic tyre load; print the Pareto front of comfort against road holding, judge the
    /// paper's recommendation on it and compare semi-active skyhook and groundhook dampers.
    Optimize(optimize::OptimizeArgs),
    /// Ride comfort and road holding of one design on a road: analytic, simulated, and with
    /// semi-active skyhook and groundhook dampers.
    Metrics(metrics::MetricsArgs),
    /// Gain and phase of every output against frequency from a recording (stepped-sine fits or
    /// H1 with coherence), beside the analytic values; table, CSV, JSON and PNG/SVG plots.
    Analyze(analyze::AnalyzeArgs),
    /// The paper's section 4 (studies 4.1 to 4.4) in one command: batch runs on all cores,
    /// recorded, analysed from the recordings, plotted, judged in a Markdown report.
    Study(study::StudyArgs),
    /// Simulate a broadband road (chirp or ISO 8608 random road) from rest and record it, for
    /// `analyze`'s H1 estimate.
    SimulateRoad(simulate_road::SimulateRoadArgs),
    /// Make an SROS2 keystore and enclaves for DDS security (`ROS_SECURITY_KEYSTORE`).
    #[cfg(feature = "security")]
    Keystore(keystore::KeystoreArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell) on stdout.
    Completions(completions::CompletionsArgs),
}

/// Runs `command`; `ros_args` (`--ros-args ...` taken out of the command line before clap) go
/// to `run`.
pub fn dispatch(command: Command, ros_args: Vec<String>) -> Result<()> {
    match command {
        Command::Run(mut a) => {
            a.ros_args.extend(ros_args);
            Ok(quarter_car::node::run(a)?)
        }
        Command::Design(a) => design::run(&a),
        Command::Response(a) => response::run(&a),
        Command::Simulate(a) => simulate::run(&a),
        Command::Info(a) => info::run(&a),
        Command::Recover(a) => recover::run(&a),
        Command::Replay(a) => replay::run(&a),
        Command::Optimize(a) => optimize::run(&a),
        Command::Metrics(a) => metrics::run(&a),
        Command::Analyze(a) => analyze::run(&a),
        Command::Study(a) => study::run(&a),
        Command::SimulateRoad(a) => simulate_road::run(&a),
        Command::Completions(a) => completions::run(&a),
        #[cfg(feature = "security")]
        Command::Keystore(a) => keystore::run(&a),
    }
}
