//! The ROS 2 shell around the model: `quarter-car run`, a live node (ros2-client over rustdds)
//! to the contract of INTERFACE.md.
//!
//! Threads, and how they talk (all queues bounded and lock-free, [`ring`]):
//! - the **loop** thread ([`rt`]) owns the model and steps it on absolute deadlines; it takes
//!   commands (parameters, road changes) and inputs (road samples, `/clock`) from two queues
//!   and puts samples on a third, never waiting on anything but its deadline;
//! - the **publisher** thread takes samples off that queue and writes them to `~/state`;
//! - the **ROS** thread (the caller of [`run`]) owns the node: subscriptions, the parameter
//!   services in both service mappings ([`services`]), `/parameter_events`, `/rosout`,
//!   `/diagnostics`; it validates every input before the loop sees it.
//!
//! # Input rules
//! Every input is checked on the ROS thread before the loop sees it; a rejected input changes
//! nothing, is counted (`/diagnostics`, the report at exit) and is logged once per kind (not
//! per sample):
//! - `road_profile`: a NaN or infinite displacement, a stamp older than the previous sample's
//!   (an equal stamp corrects the previous value), or a stamp more than `road_topic_max_lead`
//!   [s] ahead of the node's time (wall clock, or the last `/clock`) is rejected. A flood is
//!   absorbed: the input queue (4096) and the road's ring buffer (`road_topic_capacity`) are
//!   bounded; what does not fit is dropped and counted. Samples arriving while `road_source`
//!   is not `topic` are ignored (counted). When samples stop for longer than `--road-timeout`,
//!   the road holds the last value, the steps are counted as stale and a warning is logged
//!   (at most every 10 s).
//! - Parameters (services of both mappings, and whole sets on `suspension_params`): unknown
//!   names, wrong types, non-finite/zero/negative masses and stiffnesses, negative damping,
//!   invalid road parameters and sets the integrator cannot step are rejected with a reason
//!   naming the parameter and the value; a set atomically (and a `suspension_params` message)
//!   is all or nothing. A double also takes an integer that converts exactly. `use_sim_time`
//!   switches between the wall clock and `/clock` at run time (the step count goes on); it is
//!   refused under `--clock lock-step` and `fast`.
//! - `/clock` going backwards is ignored (logged once).
//!
//! # Timing
//! Wall-clock steps run on absolute deadlines; late wake-ups are counted and handled by
//! [`sched::OverrunPolicy`] (catch-up by default: no step is lost and simulation time stays on
//! the wall clock). `--realtime` asks for SCHED_FIFO, mlockall and (with `--cpu`) a pinned
//! core and logs what was granted and what refused; `--spin US` trades CPU for less jitter.
//! Statistics (wake-up latency p50/p99/max, overruns, queue high-water marks, publish latency,
//! input counts) go to `/diagnostics` every `--diagnostics-period`, those of the period
//! (`period_*`, [`stats::PeriodStats`]) beside the totals; the totals are printed at exit
//! (SIGINT, SIGTERM, `--duration`, `--steps`).
//!
//! ```no_run
//! use clap::Parser;
//! #[derive(Parser)]
//! struct Cli { #[command(flatten)] run: quarter_car::node::RunArgs }
//! quarter_car::node::run(Cli::parse().run).unwrap();
//! ```
//!
//! Units: SI; rates in Hz, times in s on the command line, ns inside.

pub mod actuator;
pub mod meters;
pub mod names;
pub mod params_file;
mod rcl_scalar;
pub mod ros_args;

pub mod os;
pub mod params;
pub mod replay_feed;
pub mod ring;
pub mod rt;
pub mod sched;
pub mod security;
pub mod services;
pub mod sim_control;
pub mod sim_msgs;
pub mod sim_services;
pub mod stats;

mod endpoints;
pub mod error;
mod fleet;
mod plan;
mod report;
mod ros;
mod workers;

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use endpoints::{Endpoints, Polled};
pub use error::{EndpointError, NodeThread, RunError};
use plan::RunPlan;
use report::print_exit_report;
use ros::{log_start, now_ns, ros_thread, wait_for_subscriber, ReplayedParams, Ros, INPUT_QUEUE};
use rt::{ClockMode, Command, Input, LoopConfig, LoopIo, Sample};
use sched::OverrunPolicy;
use stats::Stats;
use workers::{
    log_realtime_outcome, spawn_feeder, spawn_loop, spawn_publisher, spawn_recorder, Threads,
};

/// `quarter-car run`: the live node.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Step rate [Hz] (the model's step is 1 / rate).
    #[arg(
        long = "rate",
        value_name = "HZ",
        allow_negative_numbers = true,
        default_value_t = 1000.0
    )]
    pub rate_hz: f64,
    /// Publish rate of `~/state` [Hz]: every n-th step, n = rate / publish-rate rounded
    /// (default: every step).
    #[arg(
        long = "publish-rate",
        value_name = "HZ",
        allow_negative_numbers = true
    )]
    pub publish_rate_hz: Option<f64>,
    /// How steps are timed (default: `wall`, or `sim` when `use_sim_time` is set).
    #[arg(long, value_enum)]
    pub clock: Option<ClockMode>,
    /// What a late wake-up does with the ticks it missed (wall clock).
    #[arg(long, value_enum, default_value_t)]
    pub overrun: OverrunPolicy,
    /// Stop after this much simulated time [s] (default: run until SIGINT/SIGTERM).
    #[arg(long = "duration", value_name = "S", allow_negative_numbers = true)]
    pub duration_s: Option<f64>,
    /// Stop after this many steps (default: run until SIGINT/SIGTERM; wins over --duration).
    #[arg(long, value_name = "N")]
    pub steps: Option<u64>,
    /// Wait up to this long [s] for a subscriber of `~/state` before stepping (samples sent
    /// before discovery completes are lost; default: start at once).
    #[arg(
        long = "wait-for-subscriber",
        value_name = "S",
        allow_negative_numbers = true
    )]
    pub wait_for_subscriber_s: Option<f64>,
    /// Start paused (simulation control: STATE_PAUSED), taking no step until a
    /// `~/set_simulation_state` to PLAYING, a `~/step_simulation` or a `~/simulate_steps` goal,
    /// so a harness can set the node up first.
    #[arg(long)]
    pub paused: bool,
    /// Run the loop under SCHED_FIFO with locked memory (says what the system refused).
    #[arg(long)]
    pub realtime: bool,
    /// SCHED_FIFO priority for --realtime (1-99).
    #[arg(
        long = "rt-priority",
        value_name = "PRIO",
        allow_negative_numbers = true,
        default_value_t = 80
    )]
    pub rt_priority: i32,
    /// Pin the loop thread to this CPU core (default: not pinned, the OS chooses).
    #[arg(long = "cpu", value_name = "CORE")]
    pub cpu: Option<usize>,
    /// Busy-wait this long [us] before each deadline instead of sleeping it (less jitter, more
    /// CPU).
    #[arg(long = "spin", value_name = "US", default_value_t = 0)]
    pub spin_us: u64,
    /// A `topic` road whose newest sample is older than this [s] is held and reported stale.
    #[arg(
        long = "road-timeout",
        value_name = "S",
        allow_negative_numbers = true,
        default_value_t = 0.1
    )]
    pub road_timeout_s: f64,
    /// Period of `/diagnostics` [s].
    #[arg(
        long = "diagnostics-period",
        value_name = "S",
        allow_negative_numbers = true,
        default_value_t = 1.0
    )]
    pub diagnostics_period_s: f64,
    /// Record every step's state, the road samples taken, parameter changes, /parameter_events
    /// and /diagnostics to this MCAP file (written by its own thread from a bounded queue).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<std::path::PathBuf>,
    /// Replace the --record file if it exists (else an existing file is an error; the
    /// --replay input is never replaced).
    #[arg(long, requires = "record")]
    pub force: bool,
    /// Drive the node from this MCAP recording instead of its input topics: its road samples
    /// and parameter changes reach the loop at the steps they were recorded at, at the
    /// recorded rate (`--clock fast`: as fast as possible). A recording of this node replays
    /// to bit-identical states; `--record` records the replay.
    #[arg(long, value_name = "FILE.mcap")]
    pub replay: Option<std::path::PathBuf>,
    /// With --replay: the topic to take the road from (default: the recording's own run
    /// settings, else its first RoadProfile topic).
    #[arg(long = "road-topic", value_name = "TOPIC", requires = "replay")]
    pub replay_topic: Option<String>,
    /// With --road-topic: its numeric field that is the road displacement [m], dot separated
    /// [default: displacement].
    #[arg(long = "road-field", value_name = "FIELD", requires = "replay_topic")]
    pub replay_field: Option<String>,
    /// Print the statistics at exit as one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
    /// A ROS 2 parameter file (`/**: ros__parameters:` format) to start with; the same as
    /// `--ros-args --params-file FILE`. May be given more than once; later files win.
    #[arg(long = "params-file", value_name = "FILE")]
    pub params_file: Vec<std::path::PathBuf>,
    /// Run this many cars in one process, each a full node named `/car1/quarter_car` ...
    /// `/carN/quarter_car` (under the `__ns` given, if any) with its own topics, services,
    /// /parameter_events and /diagnostics, all on one DDS participant. Per-car parameters come
    /// from the parameter file's `/carK/quarter_car:` entries (`/**:` for all cars); `--record
    /// run.mcap` writes one file per car, `run.car1.mcap` ... `run.carN.mcap`; `--json` prints
    /// one JSON document per car, a line each. Not with --replay.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub cars: usize,
    /// ROS arguments: `--ros-args -r __ns:=/car1 -r __node:=qc -p sprung_mass:=300 ...`.
    #[arg(long = "ros-args", num_args = 0.., allow_hyphen_values = true, value_name = "ARGS")]
    pub ros_args: Vec<String>,
}

impl Default for RunArgs {
    fn default() -> Self {
        Self {
            rate_hz: 1000.0,
            publish_rate_hz: None,
            clock: None,
            overrun: OverrunPolicy::CatchUp,
            duration_s: None,
            steps: None,
            wait_for_subscriber_s: None,
            paused: false,
            realtime: false,
            rt_priority: 80,
            cpu: None,
            spin_us: 0,
            road_timeout_s: 0.1,
            diagnostics_period_s: 1.0,
            record: None,
            force: false,
            replay: None,
            replay_topic: None,
            replay_field: None,
            json: false,
            params_file: Vec::new(),
            cars: 1,
            ros_args: Vec::new(),
        }
    }
}

/// Splits a command line into the program's own arguments and the ROS arguments, as rcl
/// does: every `--ros-args ... [--]` section, anywhere, is taken out (without the markers).
/// Lets `quarter-car run --ros-args -p x:=1 -- --json` work: call it on `std::env::args()`
/// before clap, and append the second list to [`RunArgs::ros_args`].
///
/// ```
/// let argv = ["quarter-car", "run", "--ros-args", "-r", "__ns:=/car1", "--", "--json"];
/// let (own, ros) = quarter_car::node::strip_ros_args(argv.iter().map(|s| s.to_string()));
/// assert_eq!(own, ["quarter-car", "run", "--json"]);
/// assert_eq!(ros, ["-r", "__ns:=/car1"]);
/// ```
pub fn strip_ros_args(args: impl IntoIterator<Item = String>) -> (Vec<String>, Vec<String>) {
    let (mut own, mut ros) = (Vec::new(), Vec::new());
    let mut in_ros = false;
    for a in args {
        match (in_ros, a.as_str()) {
            (_, "--ros-args") => in_ros = true,
            (true, "--") => in_ros = false,
            (true, _) => ros.push(a),
            (false, _) => own.push(a),
        }
    }
    (own, ros)
}

/// Capacities of the queues. The loop takes every command at each step, but the ROS thread may
/// answer hundreds of parameter requests between two steps (a burst from one client: with 64,
/// some of 500 were refused with "the loop's command queue is full"); 1024 holds a burst as
/// deep as the parameter services' request reader (services::parameter_qos).
const COMMAND_QUEUE: usize = 1024;

const SAMPLE_QUEUE: usize = 4096;

const GARBAGE_QUEUE: usize = 16;

/// Runs the node until SIGINT/SIGTERM/SIGHUP, `--duration` or `--steps`; prints the statistics at
/// exit.
pub fn run(args: RunArgs) -> Result<(), RunError> {
    if args.cars != 1 {
        return fleet::run(args);
    }
    let plan = RunPlan::new(&args)?;
    os::install_signal_handlers().map_err(RunError::Signals)?;
    let endpoints = Endpoints::create(&plan)?;
    let ended = run_started(&args, plan, endpoints, None)?;
    report_end(ended, &args)
}

/// A node's run once its ROS thread has ended and its threads are stopped: what its report
/// at exit needs.
struct Ended {
    ros: Ros,
    clock: ClockMode,
    started: std::time::Instant,
    by_signal: bool,
    dds_lost: bool,
    /// The recording's figures for the report.
    record_extra: Vec<(String, serde_json::Value)>,
    /// The recorder's first error: the run went on, but its recording failed.
    record_error: Option<crate::record::RecordError>,
}

/// Starts the node on its endpoints, runs its ROS thread on the calling thread until the end
/// (a signal, `--duration`, `--steps`, QUITTING) and stops its other threads.
fn run_started(
    args: &RunArgs,
    plan: RunPlan,
    endpoints: Endpoints,
    fleet: Option<&fleet::FleetLink>,
) -> Result<Ended, RunError> {
    let clock = plan.mode;
    let mut node = start(args, plan, endpoints, fleet)?;
    let diag_period = Duration::from_secs_f64(args.diagnostics_period_s); // checked by the plan
    let end = ros_thread(
        &mut node.ros,
        &mut node.polled,
        node.replay_params,
        &node.road_stale,
        &node.loop_done,
        diag_period,
        node.loopback,
    )?;
    let by_signal = os::stop_requested();
    let (record_extra, record_error) =
        node.threads
            .stop(&mut node.ros, &node.stop, args.record.as_deref());
    Ok(Ended {
        ros: node.ros,
        clock,
        started: end.started,
        by_signal,
        dds_lost: end.dds_lost,
        record_extra,
        record_error,
    })
}

/// Prints the statistics at exit; an error when DDS was lost or the recording failed.
fn report_end(ended: Ended, args: &RunArgs) -> Result<(), RunError> {
    print_exit_report(
        &ended.ros,
        args,
        ended.clock,
        ended.started,
        ended.by_signal,
        ended.record_extra,
    );
    if ended.dds_lost {
        return Err(RunError::DdsLost);
    }
    if let Some(error) = ended.record_error {
        // The run went on, but its recording is not what was asked for: not a success.
        return Err(RunError::RecordingFailed { error });
    }
    Ok(())
}

/// The node once started: the ROS side, the threads beside it and what they share.
struct Started {
    ros: Ros,
    polled: Polled,
    threads: Threads,
    /// Tells the loop (and the replay feeder) to stop.
    stop: Arc<AtomicBool>,
    /// Set by the loop thread when it has taken its last step.
    loop_done: Arc<AtomicBool>,
    /// Set by the loop while a `topic` road is past `--road-timeout`.
    road_stale: Arc<AtomicBool>,
    replay_params: ReplayedParams,
    loopback: bool,
}

/// Starts the node in order: queues, recorder, the ROS side (logging from here on), the wait for
/// a subscriber, the publisher, the loop (its first replayed inputs queued before it starts),
/// the replay feeder; then lowers this thread's priority and logs what the loop thread got.
/// A car of a fleet (`fleet`) hands its loop and its publishing to the fleet's threads instead.
fn start(
    args: &RunArgs,
    plan: RunPlan,
    ep: Endpoints,
    fleet: Option<&fleet::FleetLink>,
) -> Result<Started, RunError> {
    // Queues and threads.
    let stats = Arc::new(Stats::default());
    let (cmd_tx, cmd_rx) = ring::ring::<Command>(COMMAND_QUEUE);
    let (in_tx, in_rx) = ring::ring::<Input>(INPUT_QUEUE);
    let (sample_tx, sample_rx) = ring::ring::<Sample>(SAMPLE_QUEUE);
    let (garbage_tx, garbage_rx) = ring::ring::<Box<crate::road::RoadSource>>(GARBAGE_QUEUE);
    // The recording: its own thread, fed by the loop and by this thread.
    let (recorder, loop_record, ros_record) = match &args.record {
        Some(requested) => {
            let (recorder, from_loop, from_ros) =
                spawn_recorder(requested, args, &plan, &ep.resolved)?;
            (Some(recorder), Some(from_loop), Some(from_ros))
        }
        None => (None, None, None),
    };
    let stop = Arc::new(AtomicBool::new(false));
    let loop_done = Arc::new(AtomicBool::new(false));
    let road_stale = Arc::new(AtomicBool::new(false));

    // Under --replay the feeder owns the input queue; the ROS side gets one nobody reads.
    let (ros_inputs, mut feed_inputs) = if plan.replay.is_some() {
        (ring::ring::<Input>(1).0, Some(in_tx))
    } else {
        (in_tx, None)
    };
    let mut ros = Ros {
        node: ep.node,
        fqn: ep.resolved.fqn.clone(),
        store: plan.store,
        checker: plan.checker,
        commands: cmd_tx,
        inputs: ros_inputs,
        garbage: garbage_rx,
        loop_thread: None,
        stats: Arc::clone(&stats),
        mode: plan.mode,
        last_road_stamp_ns: None,
        replaying: plan.replay.is_some(),
        last_clock_ns: None,
        reported: Default::default(),
        events: ep.events,
        service_errors: 0,
        record: ros_record,
        state_name: ep.resolved.state_name.clone(),
        fleet_car: fleet.map(|f| f.car),
    };
    log_start(
        &ros,
        &plan.ros_args,
        &ep.resolved,
        args.rate_hz,
        plan.publish_every,
    );
    if let Some(wait_s) = args.wait_for_subscriber_s {
        wait_for_subscriber(&ros, &ep.resolved.state_name, wait_s);
    }

    let (publisher, publisher_thread) = match fleet {
        None => {
            let publisher = spawn_publisher(
                ep.state_pub,
                sample_rx,
                ep.resolved.node_base.clone(),
                &stats,
                &loop_done,
                plan.mode == ClockMode::Fast,
                &ep.polled.sim_sync,
            )?;
            let thread = publisher.thread().clone();
            (Some(publisher), thread)
        }
        Some(f) => {
            let part = workers::PublisherPart {
                publisher: ep.state_pub,
                frame_id: ep.resolved.node_base.clone(),
                stats: Arc::clone(&stats),
                loop_done: Arc::clone(&loop_done),
                retry_when_full: false,
                sim: Arc::clone(&ep.polled.sim_sync),
            };
            f.publishers
                .send((part, sample_rx))
                .map_err(|_| RunError::FleetThreadEnded(NodeThread::FleetPublisher))?;
            // The fleet's loop wakes the publisher once a period for all cars; a car's own
            // wake-up goes to the loop thread, which never parks (a no-op).
            (None, f.loop_thread.clone())
        }
    };
    let cfg = LoopConfig {
        period_ns: plan.period_ns,
        mode: plan.mode,
        policy: args.overrun,
        publish_every: plan.publish_every,
        max_steps: plan.max_steps,
        params: ros.store.physical(),
        suspension: ros.store.suspension_mode(),
        road: ros.store.road(),
        t0_ns: now_ns(),
        road_timeout_ns: (args.road_timeout_s * 1e9) as i64,
        command_timeout_ns: (ros.store.command_timeout_s() * 1e9) as i64,
        spin_ns: args.spin_us * 1000,
        stall: None,
        start_paused: plan.paused,
    };
    let io = LoopIo {
        commands: cmd_rx,
        inputs: in_rx,
        samples: sample_tx,
        garbage: garbage_tx,
        record: loop_record,
        publisher: publisher_thread,
        stop: Arc::clone(&stop),
        road_stale: Arc::clone(&road_stale),
        stats: Arc::clone(&stats),
        sim: Arc::clone(&ep.polled.sim_sync),
    };
    let the_loop = rt::build(cfg, io).map_err(RunError::Loop)?;
    let mut replay = plan.replay;
    if let (Some(plan), Some(queue)) = (replay.as_mut(), feed_inputs.as_mut()) {
        plan.feeder.fill(queue); // the first steps' inputs are there before the loop starts
    }
    if let Some(f) = fleet {
        ros.loop_thread = Some(f.loop_thread.clone());
        let car = rt::FleetCar {
            the_loop,
            loop_done: Arc::clone(&loop_done),
        };
        f.loops
            .send(car)
            .map_err(|_| RunError::FleetThreadEnded(NodeThread::FleetLoop))?;
        os::nice_this_thread(5);
        return Ok(Started {
            ros,
            polled: ep.polled,
            threads: Threads {
                the_loop: None,
                feeder: None,
                publisher: None,
                car_done: Some(Arc::clone(&loop_done)),
                recorder,
            },
            stop,
            loop_done,
            road_stale,
            replay_params: Default::default(),
            loopback: ep.resolved.loopback,
        });
    }
    let loop_thread = spawn_loop(the_loop, args, &loop_done)?;
    ros.loop_thread = Some(loop_thread.handle.thread().clone());
    let (feeder, replay_params) = match (replay, feed_inputs) {
        (Some(plan), Some(queue)) => {
            let paced = args.clock != Some(ClockMode::Fast);
            let (feeder, params) = spawn_feeder(
                &ros,
                plan,
                queue,
                loop_thread.handle.thread().clone(),
                &stop,
                paced,
            )?;
            (Some(feeder), params)
        }
        _ => (None, Default::default()),
    };
    // Input validation, services and diagnostics may wait; the loop must not (threads spawned
    // before this keep their priority).
    os::nice_this_thread(5);
    log_realtime_outcome(&ros, &loop_thread.realtime, args, plan.period_ns);
    Ok(Started {
        ros,
        polled: ep.polled,
        threads: Threads {
            the_loop: Some(loop_thread.handle),
            feeder,
            publisher,
            car_done: None,
            recorder,
        },
        stop,
        loop_done,
        road_stale,
        replay_params,
        loopback: ep.resolved.loopback,
    })
}
