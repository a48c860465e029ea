//! The worker threads beside the ROS thread: the loop thread (with what it was granted of
//! `--realtime`), the publisher of `~/state`, the `--record` writer and the replay feeder; and
//! [`Threads::stop`], which stops and joins them in order.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ros2_client::builtin_interfaces::Time;
use ros2_client::dds::Publisher;
use ros2_client::log::LogLevel;

use super::endpoints::Resolved;
use super::error::{NodeThread, RunError};
use super::plan::{parameters_json, record_path, RunPlan};
use super::ros::{Announce, ReplayedParams, Ros};
use super::rt::{self, Input, Sample};
use super::stats::Stats;
use super::{os, replay_feed, ring, RunArgs};
use crate::msgs::{Header, QuarterCarState};
use crate::record::sim_events::SimAction;
use crate::record::RecordError;

/// The loop's queue to the recorder: 16 s of a 1 kHz stream.
const RECORD_QUEUE: usize = 16384;
const RECORD_ROS_QUEUE: usize = 256;

pub(super) fn publisher_loop(
    publisher: Publisher<QuarterCarState>,
    mut samples: ring::Consumer<Sample>,
    frame_id: String,
    stats: Arc<Stats>,
    loop_done: Arc<AtomicBool>,
    retry_when_full: bool,
    sim: Arc<rt::SimSync>,
) {
    let car = PublisherPart {
        publisher,
        frame_id,
        stats,
        loop_done,
        retry_when_full,
        sim,
    };
    loop {
        let any = car.publish_queued(&mut samples);
        if car.loop_done.load(Ordering::Acquire) && samples.is_empty() {
            break;
        }
        if !any {
            std::thread::park_timeout(Duration::from_millis(50));
        }
    }
}

/// What publishing one car's `~/state` needs besides its sample queue.
pub(super) struct PublisherPart {
    pub(super) publisher: Publisher<QuarterCarState>,
    pub(super) frame_id: String,
    pub(super) stats: Arc<Stats>,
    pub(super) loop_done: Arc<AtomicBool>,
    pub(super) retry_when_full: bool,
    pub(super) sim: Arc<rt::SimSync>,
}

impl PublisherPart {
    /// Publishes every sample queued; whether there was any.
    fn publish_queued(&self, samples: &mut ring::Consumer<Sample>) -> bool {
        // How long a full send window is waited out in fast mode, where no sample may be lost
        // and no deadline can be missed; past it the sample counts as a publish error.
        const RETRY_FOR: Duration = Duration::from_secs(2);
        let stats = &self.stats;
        let mut any = false;
        while let Some(s) = samples.try_pop() {
            any = true;
            let first_try = Instant::now();
            // The steps a harness asked for while paused are as precious as fast mode's.
            let retry_when_full = self.retry_when_full || self.sim.paused.load(Ordering::Relaxed);
            loop {
                // Made for each try (publish takes it), not cloned for a retry that seldom comes.
                let msg = QuarterCarState::from_outputs(
                    Header {
                        stamp: Time::from_nanos(s.stamp_ns),
                        frame_id: self.frame_id.clone(),
                    },
                    s.step,
                    &s.outputs,
                );
                match self.publisher.publish(msg) {
                    Ok(()) => {
                        stats.published.inc();
                        // For the round trip to the command that answers this state.
                        stats
                            .commands
                            .publish_times
                            .published(s.step, Instant::now());
                        break;
                    }
                    Err(_) if retry_when_full && first_try.elapsed() < RETRY_FOR => {
                        std::thread::sleep(Duration::from_micros(50));
                    }
                    Err(_) => {
                        stats.publish_errors.inc();
                        break;
                    }
                }
            }
            stats.last_published_step.max(s.step);
            stats
                .publish_latency
                .record(Instant::now().saturating_duration_since(s.due).as_nanos() as u64);
        }
        any
    }
}

/// The fleet's publisher (`run --cars N`): one thread writes every car's `~/state`, woken by
/// the fleet's loop, until the channel of cars is closed and every car is done and drained.
pub(super) fn fleet_publisher_loop(
    cars: std::sync::mpsc::Receiver<(PublisherPart, ring::Consumer<Sample>)>,
    n: usize,
) {
    let mut all = Vec::with_capacity(n);
    let mut open = true;
    loop {
        while open {
            match cars.try_recv() {
                Ok(car) => all.push(car),
                Err(std::sync::mpsc::TryRecvError::Empty) => break,
                Err(std::sync::mpsc::TryRecvError::Disconnected) => open = false,
            }
        }
        let mut any = false;
        let mut running = false;
        for (car, samples) in all.iter_mut() {
            any |= car.publish_queued(samples);
            running |= !(car.loop_done.load(Ordering::Acquire) && samples.is_empty());
        }
        if !open && !running {
            break;
        }
        if !any {
            std::thread::park_timeout(Duration::from_millis(50));
        }
    }
}

/// The recorder thread: writes what the loop and the ROS thread queue, until the loop is done
/// and both queues are empty; then finishes the file. A write error is reported once by
/// [`crate::record::LiveRecording`] (later items are counted as dropped).
pub(super) fn record_loop(
    mut live: crate::record::LiveRecording,
    mut from_loop: ring::Consumer<crate::record::RecordItem>,
    mut from_ros: ring::Consumer<crate::record::RecordItem>,
    loop_done: Arc<AtomicBool>,
) -> crate::record::LiveSummary {
    let mut reported = false;
    loop {
        let mut any = false;
        while let Some(item) = from_ros.try_pop().or_else(|| from_loop.try_pop()) {
            any = true;
            if let Err(e) = live.write(&item) {
                if !reported {
                    reported = true;
                    log::error!("recording: {e}; the node keeps running, later items are counted as dropped");
                }
            }
        }
        if loop_done.load(Ordering::Acquire) && from_loop.is_empty() && from_ros.is_empty() {
            break;
        }
        if !any {
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    live.finish()
}

/// The `--record` thread and the flag that tells it the loop is done (it then drains both its
/// queues and finishes the file).
pub(super) struct Recorder {
    pub(super) thread: std::thread::JoinHandle<crate::record::LiveSummary>,
    pub(super) loop_done: Arc<AtomicBool>,
}

/// The error of a refused spawn of `thread`.
pub(super) fn spawning(thread: NodeThread) -> impl FnOnce(std::io::Error) -> RunError {
    move |source| RunError::Spawn { thread, source }
}

pub(super) type RecordQueue = ring::Producer<crate::record::RecordItem>;

/// Creates the `--record` file, whose metadata says how the run was configured, and spawns its
/// writer thread; returns it with the producers of the loop and of the ROS thread.
pub(super) fn spawn_recorder(
    requested: &std::path::Path,
    args: &RunArgs,
    plan: &RunPlan,
    ep: &Resolved,
) -> Result<(Recorder, RecordQueue, RecordQueue), RunError> {
    let (node_base, fqn, mode) = (&ep.node_base, &ep.fqn, plan.mode);
    let path = &record_path(requested, node_base, std::time::SystemTime::now())?;
    let topics = crate::record::LiveTopics {
        node_name: node_base.clone(),
        state: ep.state_name.clone(),
        road_profile: ep.road_name.clone(),
        suspension_params: ep.sp_name.clone(),
        actuator_command: ep.actuator_name.clone(),
    };
    let meta = crate::record::metadata::RunMetadata {
        version: Some(env!("CARGO_PKG_VERSION").into()),
        parameters: Some(*plan.checker.params()),
        replayed_from: args.replay.as_ref().map(|p| p.display().to_string()),
        node: Some(crate::record::metadata::NodeRun {
            command_line: std::env::args().collect::<Vec<_>>().join(" "),
            node: fqn.clone(),
            rate_hz: args.rate_hz,
            clock: format!("{mode:?}").to_lowercase(),
            period_ns: plan.period_ns,
            parameters: parameters_json(&plan.store),
        }),
        ..Default::default()
    }
    .to_map();
    log::info!("{fqn}: recording to {}", path.display());
    if let Some(input) = &args.replay {
        crate::record::refuse_own_input(path, &[input]).map_err(RunError::RecordOwnInput)?;
    }
    let overwrite = crate::record::Overwrite::from_force(args.force);
    let live =
        crate::record::LiveRecording::create(path, &topics, meta, overwrite).map_err(|source| {
            RunError::Record {
                path: path.clone(),
                source,
            }
        })?;
    let (ltx, lrx) = ring::ring::<crate::record::RecordItem>(RECORD_QUEUE);
    let (rtx, rrx) = ring::ring::<crate::record::RecordItem>(RECORD_ROS_QUEUE);
    let loop_done = Arc::new(AtomicBool::new(false));
    let done = Arc::clone(&loop_done);
    let thread = std::thread::Builder::new()
        .name("qc-record".into())
        .spawn(move || {
            os::nice_this_thread(10);
            record_loop(live, lrx, rrx, done)
        })
        .map_err(spawning(NodeThread::Recorder))?;
    Ok((Recorder { thread, loop_done }, ltx, rtx))
}

/// Spawns the publisher thread, which writes the loop's samples to `~/state` (`fast`: waiting
/// out a full send window rather than losing a sample).
pub(super) fn spawn_publisher(
    state_pub: Publisher<QuarterCarState>,
    samples: ring::Consumer<Sample>,
    frame: String,
    stats: &Arc<Stats>,
    loop_done: &Arc<AtomicBool>,
    fast: bool,
    sim: &Arc<rt::SimSync>,
) -> Result<std::thread::JoinHandle<()>, RunError> {
    let stats = Arc::clone(stats);
    let loop_done = Arc::clone(loop_done);
    let sim = Arc::clone(sim);
    std::thread::Builder::new()
        .name("qc-publish".into())
        .spawn(move || publisher_loop(state_pub, samples, frame, stats, loop_done, fast, sim))
        .map_err(spawning(NodeThread::Publisher))
}

/// The loop thread, and what it was granted and refused of `--realtime` / `--cpu` (sent once,
/// before its first step).
pub(super) struct LoopThread {
    /// Returns the loop, for [`rt::Loop::finish_commands`] once nothing more is received.
    pub(super) handle: std::thread::JoinHandle<rt::Loop>,
    pub(super) realtime: std::sync::mpsc::Receiver<os::RealtimeOutcome>,
}

/// Spawns the loop thread: it asks for SCHED_FIFO and locked memory (`--realtime`) or only for
/// the pinning and a tight timer slack, reports what it got, runs the loop, then sets
/// `loop_done`.
pub(super) fn spawn_loop(
    mut the_loop: rt::Loop,
    args: &RunArgs,
    loop_done: &Arc<AtomicBool>,
) -> Result<LoopThread, RunError> {
    let (rt_tx, rt_rx) = std::sync::mpsc::channel::<os::RealtimeOutcome>();
    let realtime = args.realtime;
    let (rt_priority, cpu) = (args.rt_priority, args.cpu);
    let loop_done = Arc::clone(loop_done);
    let handle = std::thread::Builder::new()
        .name("qc-loop".into())
        .spawn(move || {
            let outcome = os::prepare_loop_thread(realtime, rt_priority, cpu);
            let _ = rt_tx.send(outcome);
            the_loop.run();
            loop_done.store(true, Ordering::Release);
            the_loop
        })
        .map_err(spawning(NodeThread::Loop))?;
    Ok(LoopThread {
        handle,
        realtime: rt_rx,
    })
}

/// Announces the replay and spawns its feeder, which keeps the loop's input queue filled;
/// returns it with the recording's parameter changes, for the ROS thread to announce.
pub(super) fn spawn_feeder(
    ros: &Ros,
    plan: replay_feed::Plan,
    queue: ring::Producer<Input>,
    loop_thread: std::thread::Thread,
    stop: &Arc<AtomicBool>,
    paced: bool,
) -> Result<(std::thread::JoinHandle<()>, ReplayedParams), RunError> {
    ros.log(
        LogLevel::Info,
        &format!("replaying {}: {} steps", plan.description, plan.steps),
    );
    let mut replay_params = ReplayedParams::new();
    replay_params.extend(
        plan.param_changes
            .into_iter()
            .map(|(k, p)| (k, Announce::Params(p))),
    );
    replay_params.extend(
        plan.damper_changes
            .into_iter()
            .map(|(k, mode)| (k, Announce::Damper(mode))),
    );
    replay_params.extend(
        plan.timeout_changes
            .into_iter()
            .map(|(k, ns)| (k, Announce::Timeout(ns))),
    );
    // The recorded resets, announced as applied: the time only where this loop owns it.
    let owns_time = !paced || plan.lock_step;
    replay_params.extend(plan.sim_events.into_iter().map(|mut e| {
        if let SimAction::Reset { time, .. } = &mut e.action {
            *time &= owns_time;
        }
        (e.step, Announce::Sim(e))
    }));
    replay_params.make_contiguous().sort_by_key(|&(k, _)| k); // stable: each kind keeps its order
    let stop = Arc::clone(stop);
    let feeder = plan.feeder;
    let thread = std::thread::Builder::new()
        .name("qc-replay".into())
        .spawn(move || feeder.run(queue, loop_thread, stop, paced))
        .map_err(spawning(NodeThread::ReplayFeeder))?;
    Ok((thread, replay_params))
}

/// Logs what the loop thread was granted and refused (waiting up to 5 s for it to say), and
/// warns of a whole-period spin under SCHED_FIFO.
pub(super) fn log_realtime_outcome(
    ros: &Ros,
    outcome: &std::sync::mpsc::Receiver<os::RealtimeOutcome>,
    args: &RunArgs,
    period_ns: u64,
) {
    if let Ok(outcome) = outcome.recv_timeout(Duration::from_secs(5)) {
        if !outcome.granted.is_empty() {
            ros.log(
                LogLevel::Info,
                &format!("loop thread: {}", outcome.granted.join(", ")),
            );
        }
        // Without --realtime only --cpu asks for anything.
        let asked = if args.realtime { "--realtime" } else { "--cpu" };
        for r in &outcome.refused {
            ros.log(LogLevel::Warn, &format!("{asked}: {r}"));
        }
        // A SCHED_FIFO thread that never sleeps is stopped by the kernel's RT throttle for the
        // rest of each RT period once it has used its runtime (50 ms of every second by default).
        let rt_runtime_us = std::fs::read_to_string("/proc/sys/kernel/sched_rt_runtime_us")
            .ok()
            .and_then(|s| s.trim().parse::<i64>().ok());
        if args.realtime
            && outcome.refused.is_empty()
            && args.spin_us * 1000 >= period_ns
            && rt_runtime_us.is_some_and(|us| us >= 0)
        {
            ros.log(
                LogLevel::Warn,
                &format!(
                    "--spin {} busy-waits the whole {} us period under SCHED_FIFO: the kernel's RT throttle (kernel.sched_rt_runtime_us = {}) will stall the loop every second; drop --realtime (a full spin needs no priority on an idle core) or set kernel.sched_rt_runtime_us=-1",
                    args.spin_us,
                    period_ns / 1000,
                    rt_runtime_us.unwrap_or_default()
                ),
            );
        }
    }
}

/// The threads `run` starts besides its own.
pub(super) struct Threads {
    /// None for a car of a fleet, whose loop and publisher are the fleet's.
    pub(super) the_loop: Option<std::thread::JoinHandle<rt::Loop>>,
    pub(super) feeder: Option<std::thread::JoinHandle<()>>,
    pub(super) publisher: Option<std::thread::JoinHandle<()>>,
    /// A car of a fleet: set by the fleet's loop once the car has taken its last step.
    pub(super) car_done: Option<Arc<AtomicBool>>,
    pub(super) recorder: Option<Recorder>,
}

impl Threads {
    /// Stops and joins them in order: the loop, the replay feeder, the publisher (which drains
    /// the samples), then the recorder (which drains its queues and finishes the file). Returns
    /// the recording's summary, for the report.
    pub(super) fn stop(
        self,
        ros: &mut Ros,
        stop: &AtomicBool,
        record: Option<&std::path::Path>,
    ) -> (Vec<(String, serde_json::Value)>, Option<RecordError>) {
        stop.store(true, Ordering::Release);
        if let Some(l) = self.the_loop {
            l.thread().unpark();
            // The ROS thread has stopped: the commands left can be counted (never applied).
            if let Ok(mut the_loop) = l.join() {
                the_loop.finish_commands();
            }
        }
        if let Some(f) = self.feeder {
            let _ = f.join();
        }
        if let Some(p) = self.publisher {
            p.thread().unpark();
            let _ = p.join();
        }
        if let Some(done) = &self.car_done {
            // The fleet's loop sees the stop within a period; the recorder may finish then.
            let until = Instant::now() + Duration::from_secs(5);
            while !done.load(Ordering::Acquire) && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        let mut extra = Vec::new();
        let mut record_error = None;
        if let Some(recorder) = self.recorder {
            drop(ros.record.take());
            recorder.loop_done.store(true, Ordering::Release);
            match recorder.thread.join() {
                Ok(summary) => {
                    extra.push((
                        "record_file".to_string(),
                        record
                            .map(|p| p.display().to_string())
                            .unwrap_or_default()
                            .into(),
                    ));
                    extra.push((
                        "record_states_written".to_string(),
                        summary.states_written.into(),
                    ));
                    extra.push(("record_states_lost".to_string(), summary.states_lost.into()));
                    extra.push((
                        "record_dropped_after_error".to_string(),
                        summary.dropped_after_error.into(),
                    ));
                    if let Some(e) = summary.first_error {
                        ros.log(LogLevel::Error, &format!("recording: {e}"));
                        extra.push(("record_error".to_string(), e.to_string().into()));
                        record_error = Some(e);
                    }
                }
                Err(_) => ros.log(LogLevel::Error, "the recorder thread panicked"),
            }
        }
        (extra, record_error)
    }
}
