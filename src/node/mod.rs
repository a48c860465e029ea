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

pub mod params_file;
pub mod ros_args;

pub mod os;
pub mod params;
pub mod replay_feed;
pub mod ring;
pub mod rt;
pub mod sched;
pub mod services;
pub mod sim_control;
pub mod sim_msgs;
pub mod sim_services;
pub mod stats;

use std::net::Ipv4Addr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context as _};
use ros2_client::builtin_interfaces::Time;
use ros2_client::dds::{Context, Node, Publisher, ServiceMapping, Subscription};
use ros2_client::log::LogLevel;
use ros2_client::node_options::NodeOptions;
use ros2_client::parameters::{raw, Parameter, ParameterValue};
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{rosout, Name, NodeName};
use rustdds::mio1;

use crate::model::{Integrator, Model, Params, SuspensionMode};
use crate::msgs::{
    Clock, DiagnosticArray, DiagnosticStatus, Header, KeyValue, QuarterCarState, RoadProfile,
    RosType, SuspensionParams,
};

use params::{Change, ParamStore};
use rt::{ClockMode, Command, Input, LoopConfig, LoopIo, Sample};
use sched::OverrunPolicy;
use stats::Stats;

/// `quarter-car run`: the live node.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Step rate [Hz] (the model's step is 1 / rate).
    #[arg(long = "rate", value_name = "HZ", default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Publish rate of `~/state` [Hz]: every n-th step, n = rate / publish-rate rounded
    /// (default: every step).
    #[arg(long = "publish-rate", value_name = "HZ")]
    pub publish_rate_hz: Option<f64>,
    /// How steps are timed (default: `wall`, or `sim` when `use_sim_time` is set).
    #[arg(long, value_enum)]
    pub clock: Option<ClockMode>,
    /// What a late wake-up does with the ticks it missed (wall clock).
    #[arg(long, value_enum, default_value_t)]
    pub overrun: OverrunPolicy,
    /// Stop after this much simulated time [s] (default: run until SIGINT/SIGTERM).
    #[arg(long = "duration", value_name = "S")]
    pub duration_s: Option<f64>,
    /// Stop after this many steps (default: run until SIGINT/SIGTERM; wins over --duration).
    #[arg(long, value_name = "N")]
    pub steps: Option<u64>,
    /// Wait up to this long [s] for a subscriber of `~/state` before stepping (samples sent
    /// before discovery completes are lost; default: start at once).
    #[arg(long = "wait-for-subscriber", value_name = "S")]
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
    #[arg(long = "rt-priority", value_name = "PRIO", default_value_t = 80)]
    pub rt_priority: i32,
    /// Pin the loop thread to this CPU core (default: not pinned, the OS chooses).
    #[arg(long = "cpu", value_name = "CORE")]
    pub cpu: Option<usize>,
    /// Busy-wait this long [us] before each deadline instead of sleeping it (less jitter, more
    /// CPU).
    #[arg(long = "spin", value_name = "US", default_value_t = 0)]
    pub spin_us: u64,
    /// A `topic` road whose newest sample is older than this [s] is held and reported stale.
    #[arg(long = "road-timeout", value_name = "S", default_value_t = 0.1)]
    pub road_timeout_s: f64,
    /// Period of `/diagnostics` [s].
    #[arg(long = "diagnostics-period", value_name = "S", default_value_t = 1.0)]
    pub diagnostics_period_s: f64,
    /// Record every step's state, the road samples taken, parameter changes, /parameter_events
    /// and /diagnostics to this MCAP file (written by its own thread from a bounded queue).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<std::path::PathBuf>,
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
            replay: None,
            replay_topic: None,
            replay_field: None,
            json: false,
            params_file: Vec::new(),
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

/// Capacities of the queues.
const COMMAND_QUEUE: usize = 64;
const INPUT_QUEUE: usize = 4096;
const SAMPLE_QUEUE: usize = 4096;
const GARBAGE_QUEUE: usize = 16;
/// History depth of the node's road_profile reader (2 s at 500 Hz, 25 ms of a 40 kHz flood).
const ROAD_READER_DEPTH: usize = 1000;
/// The loop's queue to the recorder: 16 s of a 1 kHz stream.
const RECORD_QUEUE: usize = 16384;
const RECORD_ROS_QUEUE: usize = 256;

/// Where `--record` writes: the path itself, or, for a folder (an existing one, or a path ending
/// in `/`, created if missing), `<node>_<UTC start time>.mcap` inside it.
fn record_path(
    requested: &std::path::Path,
    node: &str,
    now: std::time::SystemTime,
) -> anyhow::Result<std::path::PathBuf> {
    let text = requested.to_string_lossy();
    if !(requested.is_dir() || text.ends_with('/')) {
        return Ok(requested.to_path_buf());
    }
    std::fs::create_dir_all(requested)
        .with_context(|| format!("--record {}: cannot create the folder", requested.display()))?;
    let secs = now
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let name = format!(
        "{node}_{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z.mcap",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    );
    Ok(requested.join(name))
}

/// Every parameter's value as JSON, for the recording's metadata (doubles stay doubles: 1.0,
/// integers integers), so a file says how its run was configured.
fn parameters_json(store: &ParamStore) -> serde_json::Value {
    let mut out = serde_json::Map::new();
    for name in store.names() {
        let value = match store.get(&name) {
            Some(ParameterValue::Boolean(b)) => serde_json::json!(b),
            Some(ParameterValue::Integer(i)) => serde_json::json!(i),
            Some(ParameterValue::Double(d)) => serde_json::json!(d),
            Some(ParameterValue::String(s)) => serde_json::json!(s),
            Some(ParameterValue::BooleanArray(v)) => serde_json::json!(v),
            Some(ParameterValue::IntegerArray(v)) => serde_json::json!(v),
            Some(ParameterValue::DoubleArray(v)) => serde_json::json!(v),
            Some(ParameterValue::StringArray(v)) => serde_json::json!(v),
            Some(ParameterValue::ByteArray(v)) => serde_json::json!(v),
            Some(ParameterValue::NotSet) | None => serde_json::Value::Null,
        };
        out.insert(name, value);
    }
    serde_json::Value::Object(out)
}

/// The ROS domain from `ROS_DOMAIN_ID` (default 0).
fn domain_id() -> anyhow::Result<u16> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => {
            let d: u16 = s
                .trim()
                .parse()
                .with_context(|| format!("ROS_DOMAIN_ID={s:?} is not a domain number"))?;
            if d > 232 {
                bail!("ROS_DOMAIN_ID={d} is out of range (0-232)");
            }
            Ok(d)
        }
        _ => Ok(0),
    }
}

/// Whether ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST or ROS_LOCALHOST_ONLY=1 asks for loopback.
fn localhost_only() -> bool {
    let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default();
    let old = std::env::var("ROS_LOCALHOST_ONLY").unwrap_or_default();
    range.eq_ignore_ascii_case("LOCALHOST") || old.trim() == "1"
}

fn topic_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

fn now_ns() -> i64 {
    Time::now().to_nanos()
}

fn name(full: &str) -> anyhow::Result<Name> {
    Name::parse(full).map_err(|e| anyhow!("bad ROS name {full:?}: {e:?}"))
}

/// The ROS side: owns the node and everything that talks DDS except the state writer.
struct Ros {
    node: Node,
    fqn: String,
    store: ParamStore,
    checker: Model,
    commands: ring::Producer<Command>,
    inputs: ring::Producer<Input>,
    garbage: ring::Consumer<Box<crate::road::RoadSource>>,
    loop_thread: Option<std::thread::Thread>,
    stats: Arc<Stats>,
    mode: ClockMode,
    last_road_stamp_ns: Option<i64>,
    /// Driven by `--replay`: the road_profile topic is not an input.
    replaying: bool,
    last_clock_ns: Option<i64>,
    reported: std::collections::BTreeSet<&'static str>,
    events: Publisher<raw::ParameterEvent>,
    service_errors: u64,
    record: Option<ring::Producer<crate::record::RecordItem>>,
}

impl Ros {
    /// Logs through `log` (stderr, filtered by RUST_LOG) and to /rosout.
    fn log(&self, level: LogLevel, text: &str) {
        let local = match level {
            LogLevel::Fatal | LogLevel::Error => log::Level::Error,
            LogLevel::Warn => log::Level::Warn,
            LogLevel::Info => log::Level::Info,
            LogLevel::Debug => log::Level::Debug,
        };
        log::log!(local, "{}: {text}", self.fqn);
        rosout!(self.node, level, "{text}");
    }

    /// Logs `text` the first time `kind` happens; later ones are only counted.
    fn report_once(&mut self, kind: &'static str, text: impl FnOnce() -> String) {
        if self.reported.insert(kind) {
            let t = text();
            self.log(
                LogLevel::Warn,
                &format!("{t} (reported once; /diagnostics counts the rest)"),
            );
        }
    }

    fn wake_loop(&self) {
        if let Some(t) = &self.loop_thread {
            t.unpark();
        }
    }

    fn on_road(&mut self, msg: RoadProfile) {
        if self.replaying {
            self.stats.road_ignored.inc();
            self.report_once("road_replaying", || {
                "road_profile samples are ignored: the road comes from the replayed recording"
                    .into()
            });
            return;
        }
        let stamp = msg.header.stamp.to_nanos();
        let r = msg.displacement;
        if !r.is_finite() {
            self.stats.road_rejected_non_finite.inc();
            self.report_once("road_non_finite", || format!("road_profile sample r = {r} at stamp {stamp} ns rejected: not finite; the road keeps its last good value"));
            return;
        }
        if let Some(last) = self.last_road_stamp_ns {
            if stamp < last {
                self.stats.road_rejected_out_of_order.inc();
                self.report_once("road_out_of_order", || format!("road_profile sample r = {r} at stamp {stamp} ns rejected: older than the previous sample's stamp {last} ns (a sample with the same stamp corrects it)"));
                return;
            }
        }
        let now = match self.mode {
            ClockMode::Wall => Some(now_ns()),
            ClockMode::Sim => match self.last_clock_ns {
                Some(t) => Some(t),
                None => {
                    self.stats.road_ignored.inc();
                    self.report_once("road_before_clock", || format!("road_profile sample at {stamp} ns ignored: no /clock yet, so no time base"));
                    return;
                }
            },
            ClockMode::LockStep | ClockMode::Fast => None,
        };
        let max_lead_ns = (self.store.double(params::ROAD_TOPIC_MAX_LEAD) * 1e9) as i64;
        if let Some(now) = now {
            if stamp > now.saturating_add(max_lead_ns) {
                self.stats.road_rejected_future.inc();
                let lead = max_lead_ns as f64 * 1e-9;
                self.report_once("road_future", || format!("road_profile sample r = {r} at stamp {stamp} ns rejected: {:.3} s ahead of the node's time {now} ns (limit {lead} s)", (stamp - now) as f64 * 1e-9));
                return;
            }
        }
        if self
            .inputs
            .try_push(Input::Road {
                stamp_ns: stamp,
                r_m: r,
            })
            .is_err()
        {
            self.stats.road_dropped_queue_full.inc();
            self.report_once("road_flood", || format!("road_profile samples arrive faster than the loop takes them: input queue of {INPUT_QUEUE} full, sample at {stamp} ns dropped"));
            return;
        }
        self.last_road_stamp_ns = Some(stamp);
        if matches!(self.mode, ClockMode::LockStep) {
            self.wake_loop();
        }
    }

    fn on_clock(&mut self, msg: Clock) {
        self.stats.clock_msgs.inc();
        let t = msg.clock.to_nanos();
        if self.last_clock_ns.is_some_and(|last| t < last) {
            self.report_once("clock_backwards", || {
                format!("/clock went back to {t} ns; ignored")
            });
            return;
        }
        self.last_clock_ns = Some(t);
        if matches!(self.mode, ClockMode::Sim)
            && self.inputs.try_push(Input::Clock { t_ns: t }).is_ok()
        {
            self.wake_loop();
        }
    }

    /// The clock a change of `use_sim_time` switches to (wall or sim), if it switches; refused
    /// under lock-step and fast, whose steps follow road samples or nothing.
    fn clock_switch(&self, change: &Change) -> Result<Option<ClockMode>, String> {
        let Some((_, value)) = change
            .changed
            .iter()
            .find(|(n, _)| n == params::USE_SIM_TIME)
        else {
            return Ok(None);
        };
        let want = if matches!(value, ParameterValue::Boolean(true)) {
            ClockMode::Sim
        } else {
            ClockMode::Wall
        };
        if self.replaying && want != self.mode {
            return Err(format!("parameter use_sim_time = {} is refused: the node replays a recording, whose steps follow it", params::show(value)));
        }
        match self.mode {
            ClockMode::Wall | ClockMode::Sim => Ok((want != self.mode).then_some(want)),
            other => Err(format!(
                "parameter use_sim_time = {} is refused: the node runs --clock {}, which no clock drives",
                params::show(value),
                clap::ValueEnum::to_possible_value(&other).map_or_else(String::new, |v| v.get_name().to_owned())
            )),
        }
    }

    /// Applies an accepted change: to the loop, to the store, and on /parameter_events.
    fn apply(&mut self, change: Change) -> Result<(), String> {
        let clock = self.clock_switch(&change)?;
        let needed = change.params.is_some() as usize
            + change.road.is_some() as usize
            + clock.is_some() as usize;
        if self.commands.capacity() - self.commands.len() < needed {
            return Err("the loop's command queue is full: try again".into());
        }
        if let Some(mode) = clock {
            let _ = self.commands.try_push(Command::Clock(mode));
            self.mode = mode;
            self.wake_loop();
        }
        match (change.params, change.mode) {
            (p, Some(mode)) => {
                let p = p.unwrap_or_else(|| self.store.physical());
                let _ = self.commands.try_push(Command::Suspension(p, mode));
                let _ = self.checker.set_params(p);
            }
            (Some(p), None) => {
                let _ = self.commands.try_push(Command::Params(p));
                let _ = self.checker.set_params(p);
            }
            (None, None) => {}
        }
        if let Some(r) = change.road.clone() {
            let _ = self.commands.try_push(Command::Road(Box::new(r)));
        }
        self.announce(&change);
        Ok(())
    }

    /// Stores an applied change and announces it on /parameter_events (and the recording).
    fn announce(&mut self, change: &Change) {
        self.store.commit(change);
        self.stats.params_applied.inc();
        let changed: Vec<raw::Parameter> = change
            .changed
            .iter()
            .map(|(n, v)| raw::Parameter {
                name: n.clone(),
                value: v.clone().into(),
            })
            .collect();
        if !changed.is_empty() {
            let ev = raw::ParameterEvent {
                stamp: Time::now(),
                node: self.fqn.clone(),
                new_parameters: vec![],
                changed_parameters: changed,
                deleted_parameters: vec![],
            };
            if let Some(r) = self.record.as_mut() {
                let item = crate::record::RecordItem::ParameterEvent {
                    stamp_ns: now_ns().max(0) as u64,
                    event: ev.clone(),
                };
                if r.try_push(item).is_err() {
                    self.stats.record_drops.inc();
                }
            }
            if let Err(e) = self.events.publish(ev) {
                self.report_once("parameter_events", || {
                    format!("/parameter_events publish failed: {e:?}")
                });
            }
        }
    }

    /// A replayed parameter set the loop has taken in: into the store, on /parameter_events.
    fn announce_replayed(&mut self, p: Params) {
        let updates: Vec<(String, ParameterValue)> = crate::model::PARAM_NAMES
            .iter()
            .zip(p.to_array())
            .map(|(n, v)| (n.to_string(), ParameterValue::Double(v)))
            .collect();
        match self.store.prepare(&updates, false, &|_, _| Ok(())) {
            Ok(change) => {
                let _ = self.checker.set_params(p);
                self.announce(&change);
            }
            Err(e) => self.report_once("replay_params", || {
                format!("a replayed parameter set is not announced: {e}")
            }),
        }
    }

    /// Validates and applies `updates` all or nothing. A rejection is logged each time for a
    /// service request (the caller asked and gets the reason back), once for a topic message
    /// (`from_topic`: a publisher in a loop must not flood the log; /diagnostics counts them).
    fn try_set(
        &mut self,
        updates: &[(String, ParameterValue)],
        from_topic: bool,
    ) -> Result<(), String> {
        let dt_s = self.checker.dt_s();
        let check = |p: &Params, m: &SuspensionMode| {
            m.check(p, dt_s, Integrator::Exact)
                .map_err(|e| e.to_string())
        };
        let result = self
            .store
            .prepare(updates, false, &check)
            .and_then(|c| self.apply(c));
        if let Err(reason) = &result {
            self.stats.params_rejected.inc();
            if from_topic {
                let reason = reason.clone();
                self.report_once("suspension_params", || {
                    format!("suspension_params message rejected, nothing changed: {reason}")
                });
            } else {
                self.log(
                    LogLevel::Warn,
                    &format!("parameter update rejected: {reason}"),
                );
            }
        }
        result
    }

    fn on_suspension_params(&mut self, msg: SuspensionParams) {
        let updates: Vec<(String, ParameterValue)> = crate::model::PARAM_NAMES
            .iter()
            .zip(msg.to_array())
            .map(|(n, v)| (n.to_string(), ParameterValue::Double(v)))
            .collect();
        let _ = self.try_set(&updates, true);
    }

    fn value(&self, name: &str) -> raw::ParameterValue {
        self.store
            .get(name)
            .cloned()
            .unwrap_or(ParameterValue::NotSet)
            .into()
    }
}

fn result(r: Result<(), String>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

impl services::ParamHandler for Ros {
    fn get(&mut self, req: rcl::GetParametersRequest) -> rcl::GetParametersResponse {
        rcl::GetParametersResponse {
            values: req.names.iter().map(|n| self.value(n)).collect(),
        }
    }
    fn get_types(&mut self, req: rcl::GetParameterTypesRequest) -> rcl::GetParameterTypesResponse {
        rcl::GetParameterTypesResponse {
            values: req.names.iter().map(|n| self.store.type_code(n)).collect(),
        }
    }
    fn set(&mut self, req: rcl::SetParametersRequest) -> rcl::SetParametersResponse {
        let results = req
            .parameter
            .into_iter()
            .map(|p| {
                let p = Parameter::from(p);
                result(self.try_set(&[(p.name, p.value)], false))
            })
            .collect();
        rcl::SetParametersResponse { results }
    }
    fn set_atomically(
        &mut self,
        req: rcl::SetParametersRequest,
    ) -> rcl::SetParametersAtomicallyResponse {
        let updates: Vec<(String, ParameterValue)> = req
            .parameter
            .into_iter()
            .map(Parameter::from)
            .map(|p| (p.name, p.value))
            .collect();
        rcl::SetParametersAtomicallyResponse {
            result: result(self.try_set(&updates, false)),
        }
    }
    fn list(&mut self, req: rcl::ListParametersRequest) -> rcl::ListParametersResponse {
        let names = self
            .store
            .names()
            .into_iter()
            .filter(|n| {
                req.prefixes.is_empty()
                    || req.prefixes.iter().any(|p| {
                        n == p
                            || n.strip_prefix(p.as_str())
                                .is_some_and(|r| r.starts_with('.'))
                    })
            })
            .collect();
        rcl::ListParametersResponse {
            result: rcl::ListParametersResult {
                names,
                prefixes: vec![],
            },
        }
    }
    fn describe(&mut self, req: rcl::DescribeParametersRequest) -> rcl::DescribeParametersResponse {
        rcl::DescribeParametersResponse {
            values: req.names.iter().map(|n| self.store.describe(n)).collect(),
        }
    }
    fn service_error(&mut self, what: String) {
        self.service_errors += 1;
        self.report_once("service_error", || what);
    }
}

fn drain<M: serde::de::DeserializeOwned + 'static>(
    sub: &Subscription<M>,
    mut f: impl FnMut(M),
) -> usize {
    let mut n = 0;
    loop {
        match sub.take() {
            Ok(Some((m, _info))) => {
                f(m);
                n += 1;
            }
            Ok(None) => break,
            Err(_) => {
                n += 1; // a sample that did not deserialize: skip it
                if n > 100_000 {
                    break;
                }
            }
        }
    }
    n
}

fn publisher_loop(
    publisher: Publisher<QuarterCarState>,
    mut samples: ring::Consumer<Sample>,
    frame_id: String,
    stats: Arc<Stats>,
    loop_done: Arc<AtomicBool>,
    retry_when_full: bool,
) {
    // How long a full send window is waited out in fast mode, where no sample may be lost and
    // no deadline can be missed; past it the sample counts as a publish error.
    const RETRY_FOR: Duration = Duration::from_secs(2);
    loop {
        let mut any = false;
        while let Some(s) = samples.try_pop() {
            any = true;
            let msg = QuarterCarState::from_outputs(
                Header {
                    stamp: Time::from_nanos(s.stamp_ns),
                    frame_id: frame_id.clone(),
                },
                s.step,
                &s.outputs,
            );
            let first_try = Instant::now();
            loop {
                match publisher.publish(msg.clone()) {
                    Ok(()) => {
                        stats.published.inc();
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
        if loop_done.load(Ordering::Acquire) && samples.is_empty() {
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
fn record_loop(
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

fn print_report(report: &stats::Report, json: bool, extra: &[(String, serde_json::Value)]) {
    if json {
        let mut v = serde_json::to_value(report).unwrap_or_default();
        if let serde_json::Value::Object(m) = &mut v {
            for (k, val) in extra {
                m.insert(k.clone(), val.clone());
            }
        }
        println!("{v}");
    } else {
        println!("quarter-car run: statistics");
        let extra = extra.iter().map(|(k, v)| {
            (
                k.clone(),
                v.as_str()
                    .map(str::to_string)
                    .unwrap_or_else(|| v.to_string()),
            )
        });
        for (k, v) in extra.chain(report.pairs()) {
            println!("  {k:<28} {v}");
        }
    }
}

/// The start-up parameters as one change, all or nothing. A refusal names where the refused
/// value was written (file:line:column or the `-p` argument): every value refused on its own,
/// else (a set refused only as a whole) where each value was written.
fn prepare_startup(
    store: &ParamStore,
    settings: &std::collections::BTreeMap<String, params_file::Setting>,
    check: &dyn Fn(&Params, &SuspensionMode) -> Result<(), String>,
) -> anyhow::Result<Change> {
    let updates: Vec<(String, ParameterValue)> = settings
        .iter()
        .map(|(n, s)| (n.clone(), s.value.clone()))
        .collect();
    let whole_error = match store.prepare(&updates, true, check) {
        Ok(change) => return Ok(change),
        Err(e) => e,
    };
    // Every value refused on its own, in the order they were written, so one run shows them all.
    let mut refused: Vec<(&params_file::Origin, String)> = settings
        .iter()
        .filter_map(|(name, s)| {
            store
                .prepare(&[(name.clone(), s.value.clone())], true, check)
                .err()
                .map(|e| (&s.origin, e))
        })
        .collect();
    refused.sort_by(|a, b| a.0.cmp(b.0));
    match refused.as_slice() {
        [] => {}
        [(origin, e)] => bail!("{origin}: {e}"),
        all => {
            let lines: Vec<String> = all
                .iter()
                .map(|(origin, e)| format!("  {origin}: {e}"))
                .collect();
            bail!(
                "{} start-up parameters refused:\n{}",
                all.len(),
                lines.join("\n")
            )
        }
    }
    let origins: Vec<String> = settings
        .iter()
        .map(|(n, s)| format!("{n} at {}", s.origin))
        .collect();
    bail!(
        "the start-up parameters ({}): {whole_error}",
        origins.join(", ")
    )
}

/// Runs the node until SIGINT/SIGTERM, `--duration` or `--steps`; prints the statistics at
/// exit.
pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let plan = RunPlan::new(&args)?;
    os::install_signal_handlers().context("installing SIGINT/SIGTERM handlers")?;
    let endpoints = Endpoints::create(&plan)?;
    let clock = plan.mode;
    let mut node = start(&args, plan, endpoints)?;

    let diag_period = Duration::from_secs_f64(args.diagnostics_period_s.max(0.01));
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

    let record_extra = node
        .threads
        .stop(&mut node.ros, &node.stop, args.record.as_deref());
    print_exit_report(
        &node.ros,
        &args,
        clock,
        end.started,
        by_signal,
        record_extra,
    );
    if end.dds_lost {
        bail!("{DDS_LOST}");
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
fn start(args: &RunArgs, plan: RunPlan, ep: Endpoints) -> anyhow::Result<Started> {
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

    let publisher = spawn_publisher(
        ep.state_pub,
        sample_rx,
        ep.resolved.node_base.clone(),
        &stats,
        &loop_done,
        plan.mode == ClockMode::Fast,
    )?;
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
        publisher: publisher.thread().clone(),
        stop: Arc::clone(&stop),
        road_stale: Arc::clone(&road_stale),
        stats: Arc::clone(&stats),
        sim: Arc::clone(&ep.polled.sim_sync),
    };
    let the_loop = rt::build(cfg, io).map_err(|e| anyhow!("the loop: {e}"))?;
    let mut replay = plan.replay;
    if let (Some(plan), Some(queue)) = (replay.as_mut(), feed_inputs.as_mut()) {
        plan.feeder.fill(queue); // the first steps' inputs are there before the loop starts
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
            the_loop: loop_thread.handle,
            feeder,
            publisher,
            recorder,
        },
        stop,
        loop_done,
        road_stale,
        replay_params,
        loopback: ep.resolved.loopback,
    })
}

/// What `run` settles from its arguments before any DDS: the step period and publish divisor,
/// the replay plan, the ROS arguments and the node's identity, the start-up parameters (the
/// recorded run's, then the command line's), the clock and when to stop.
struct RunPlan {
    period_ns: u64,
    /// `~/state` carries every n-th step.
    publish_every: u64,
    replay: Option<replay_feed::Plan>,
    ros_args: ros_args::RosArgs,
    identity: ros_args::NodeIdentity,
    store: ParamStore,
    /// The model the ROS thread checks parameter sets with, at the start-up parameters.
    checker: Model,
    mode: ClockMode,
    /// `--steps`, `--duration` or the replay's length; `None`: until SIGINT/SIGTERM.
    max_steps: Option<u64>,
    /// `--paused`.
    paused: bool,
}

impl RunPlan {
    fn new(args: &RunArgs) -> anyhow::Result<Self> {
        if !(args.rate_hz.is_finite() && args.rate_hz > 0.0 && args.rate_hz <= 1.0e6) {
            bail!(
                "--rate {} Hz is invalid: it must be in (0, 1e6]",
                args.rate_hz
            );
        }
        let period_ns = (1e9 / args.rate_hz).round() as u64;
        // A replay steps at the recorded rate (this program's recordings say theirs).
        let replay = match &args.replay {
            Some(path) => Some(replay_feed::Plan::read(
                path,
                args.replay_topic.as_deref(),
                args.replay_field.as_deref(),
                period_ns,
            )?),
            None => None,
        };
        let period_ns = match &replay {
            Some(plan)
                if plan.period_ns != period_ns && args.rate_hz != RunArgs::default().rate_hz =>
            {
                bail!(
                    "--rate {} Hz: {} steps at {} Hz, and a replay runs at the recorded rate",
                    args.rate_hz,
                    args.replay
                        .as_ref()
                        .map(|p| p.display().to_string())
                        .unwrap_or_default(),
                    1e9 / plan.period_ns as f64
                )
            }
            Some(plan) => plan.period_ns,
            None => period_ns,
        };
        let publish_every = match args.publish_rate_hz {
            None => 1,
            Some(p) if p.is_finite() && p > 0.0 && p <= args.rate_hz => {
                (args.rate_hz / p).round().max(1.0) as u64
            }
            Some(p) => bail!(
                "--publish-rate {p} Hz is invalid: it must be in (0, rate = {} Hz]",
                args.rate_hz
            ),
        };
        // `--params-file F` is `--ros-args --params-file F`, read before the other ROS arguments so
        // that `-p` given there still wins, as in rcl.
        let files = args
            .params_file
            .iter()
            .flat_map(|f| ["--params-file".to_string(), f.display().to_string()]);
        let parsed = ros_args::parse_ros_args(
            std::iter::once("--ros-args".to_string())
                .chain(files)
                .chain(args.ros_args.iter().cloned()),
        )
        .map_err(|e| anyhow!("--ros-args: {e}"))?;
        if !parsed.other_args.is_empty() {
            bail!(
                "arguments after --ros-args ... --: {:?}; put quarter-car's own options before --ros-args",
                parsed.other_args
            );
        }
        let ros_args = parsed.ros;
        let identity = ros_args
            .node_identity("quarter_car", "/")
            .map_err(|e| anyhow!("--ros-args: {e}"))?;
        let startup_settings = ros_args.parameters_for(&identity)?;

        let mut store = ParamStore::new();
        let dt_s = period_ns as f64 * 1e-9;
        {
            let check = |p: &Params, m: &SuspensionMode| {
                m.check(p, dt_s, Integrator::Exact)
                    .map_err(|e| e.to_string())
            };
            if let Some(plan) = &replay {
                // The recorded run's parameters first; the command line's win.
                let known: Vec<(String, ParameterValue)> = plan
                    .parameters
                    .iter()
                    .filter(|(n, _)| store.get(n).is_some())
                    .cloned()
                    .collect();
                let recorded = store
                    .prepare(&known, true, &check)
                    .map_err(|e| anyhow!("--replay: the recorded start-up parameters: {e}"))?;
                store.commit(&recorded);
            }
            let startup = prepare_startup(&store, &startup_settings, &check)?;
            store.commit(&startup);
        }
        let checker =
            Model::new(store.physical(), dt_s, Integrator::Exact).context("start-up parameters")?;
        let mode = args.clock.unwrap_or(if store.use_sim_time() {
            ClockMode::Sim
        } else {
            ClockMode::Wall
        });
        let mode = match &replay {
            Some(plan) => plan.clock(mode)?,
            None => mode,
        };
        if mode == ClockMode::Sim && !store.use_sim_time() {
            let c = store
                .prepare(
                    &[(params::USE_SIM_TIME.into(), ParameterValue::Boolean(true))],
                    true,
                    &|_, _| Ok(()),
                )
                .map_err(|e| anyhow!(e))?;
            store.commit(&c);
        }
        let max_steps = match (args.steps, args.duration_s) {
            (Some(n), _) => Some(n),
            (None, Some(d)) if d.is_finite() && d >= 0.0 => Some((d / dt_s).round() as u64),
            (None, Some(d)) => bail!("--duration {d} s is invalid"),
            (None, None) => None,
        };
        let max_steps = max_steps.or(replay.as_ref().map(|plan| plan.steps));
        if mode == ClockMode::Fast && max_steps.is_none() {
            log::info!("--clock fast without --steps or --duration runs until SIGINT/SIGTERM");
        }
        Ok(Self {
            period_ns,
            publish_every,
            replay,
            ros_args,
            identity,
            store,
            checker,
            mode,
            max_steps,
            paused: args.paused,
        })
    }
}

/// The node on its own DDS participant with every topic, writer, reader and service server it
/// uses, created before any thread starts.
struct Endpoints {
    node: Node,
    state_pub: Publisher<QuarterCarState>,
    events: Publisher<raw::ParameterEvent>,
    polled: Polled,
    resolved: Resolved,
}

/// Where the endpoints are: domain, discovery range and resolved names.
struct Resolved {
    fqn: String,
    /// The node's own name (without namespace): `~/state`'s frame_id, the recording's node.
    node_base: String,
    domain: u16,
    /// ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST or ROS_LOCALHOST_ONLY=1.
    loopback: bool,
    /// Full names of `~/state`, `~/road_profile`, `~/suspension_params`, `~/get_parameters`.
    state_name: String,
    road_name: String,
    sp_name: String,
    get_parameters_name: String,
}

/// What the ROS thread's loop polls, serves and writes besides what [`Ros`] owns.
struct Polled {
    /// Wakes the ROS thread for the three readers and the service servers.
    poll: mio1::Poll,
    road_sub: Subscription<RoadProfile>,
    sp_sub: Subscription<SuspensionParams>,
    clock_sub: Subscription<Clock>,
    fastrtps: services::ParamServers,
    cyclone: services::ParamServers,
    /// Simulation control (simulation_interfaces), with what the loop tells it.
    sim: sim_services::SimServices,
    sim_sync: Arc<rt::SimSync>,
    publish_every: u64,
    diag_pub: Publisher<DiagnosticArray>,
    /// For the service servers' matching and the discovery log; last, as it was made first.
    participant: rustdds::DomainParticipant,
}

impl Endpoints {
    fn create(plan: &RunPlan) -> anyhow::Result<Self> {
        let (ros_args, identity) = (&plan.ros_args, &plan.identity);
        let (namespace, node_base) = (&identity.namespace, &identity.name);
        // DDS: our own participant, so that ROS_DOMAIN_ID and the loopback-only setting hold.
        let domain = domain_id()?;
        let loopback = localhost_only();
        let mut builder = rustdds::DomainParticipantBuilder::new(domain);
        if loopback {
            builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
        }
        let participant = builder
            .build()
            .map_err(|e| anyhow!("creating the DDS participant on domain {domain}: {e:?}"))?;
        let context = Context::from_domain_participant(participant.clone())
            .map_err(|e| anyhow!("ROS context: {e:?}"))?;
        let node_name = NodeName::new(namespace, node_base)
            .map_err(|e| anyhow!("node name {node_base:?} in namespace {namespace:?}: {e:?}"))?;
        let mut node = context
            .new_node(
                node_name,
                NodeOptions::new()
                    .enable_rosout(true)
                    .start_parameter_services(false),
            )
            .map_err(|e| anyhow!("creating the node: {e}"))?;
        let fqn = node.fully_qualified_name();
        let resolve = |n: &str| -> anyhow::Result<String> {
            ros_args
                .resolve_topic_name(n, identity)
                .map_err(|e| anyhow!("topic {n}: {e}"))
        };

        let qos = topic_qos();
        let state_name = resolve("~/state")?;
        let state_topic = node
            .create_topic(&name(&state_name)?, QuarterCarState::type_name(), &qos)
            .map_err(|e| anyhow!("topic {state_name}: {e:?}"))?;
        let state_qos = qos.clone().reliability_reliable(WhenFull::Fail);
        let state_pub: Publisher<QuarterCarState> = node
            .create_publisher(&state_topic, Some(state_qos))
            .map_err(|e| anyhow!("publisher {state_name}: {e:?}"))?;
        let road_name = resolve("~/road_profile")?;
        let road_topic = node
            .create_topic(&name(&road_name)?, RoadProfile::type_name(), &qos)
            .map_err(|e| anyhow!("topic {road_name}: {e:?}"))?;
        // The topic's QoS is the contract's (reliable, volatile, keep-last 10); the node's own
        // reader keeps more (history depth is local, so every writer still matches): a stall of the
        // ROS thread (tens of ms on a loaded machine) must not lose samples inside DDS, uncounted.
        let road_reader_qos = qos.clone().history(History::KeepLast {
            depth: ROAD_READER_DEPTH,
        });
        let mut road_sub: Subscription<RoadProfile> = node
            .create_subscription(&road_topic, Some(road_reader_qos))
            .map_err(|e| anyhow!("subscription {road_name}: {e:?}"))?;
        let sp_name = resolve("~/suspension_params")?;
        let sp_topic = node
            .create_topic(&name(&sp_name)?, SuspensionParams::type_name(), &qos)
            .map_err(|e| anyhow!("topic {sp_name}: {e:?}"))?;
        let mut sp_sub: Subscription<SuspensionParams> = node
            .create_subscription(&sp_topic, None)
            .map_err(|e| anyhow!("subscription {sp_name}: {e:?}"))?;
        let clock_qos = QosProfile::subscription_default().history(History::KeepLast { depth: 10 });
        let clock_topic = node
            .create_topic(&name("/clock")?, Clock::type_name(), &clock_qos)
            .map_err(|e| anyhow!("topic /clock: {e:?}"))?;
        let mut clock_sub: Subscription<Clock> = node
            .create_subscription(&clock_topic, None)
            .map_err(|e| anyhow!("subscription /clock: {e:?}"))?;
        let diag_topic = node
            .create_topic(&name("/diagnostics")?, DiagnosticArray::type_name(), &qos)
            .map_err(|e| anyhow!("topic /diagnostics: {e:?}"))?;
        let diag_pub: Publisher<DiagnosticArray> = node
            .create_publisher(&diag_topic, None)
            .map_err(|e| anyhow!("publisher /diagnostics: {e:?}"))?;
        let events_topic = context.get_parameter_events_topic();
        let events: Publisher<raw::ParameterEvent> = node
            .create_publisher(&events_topic, None)
            .map_err(|e| anyhow!("publisher /parameter_events: {e:?}"))?;
        // The parameter services go with the node's name and namespace and follow service rules.
        let resolve_service = |n: &str| -> anyhow::Result<String> {
            ros_args
                .resolve_service_name(&format!("~/{n}"), identity)
                .map_err(|e| anyhow!("service ~/{n}: {e}"))
        };
        let mut fastrtps =
            services::ParamServers::new(&mut node, &resolve_service, ServiceMapping::Enhanced)?;
        let mut cyclone =
            services::ParamServers::new(&mut node, &resolve_service, ServiceMapping::Cyclone)?;
        let get_parameters_name = resolve_service("get_parameters")?;
        let clock_name = match plan.mode {
            ClockMode::Wall => "wall",
            ClockMode::Sim => "sim",
            ClockMode::LockStep => "lock-step",
            ClockMode::Fast => "fast",
        };
        let owns_time = matches!(plan.mode, ClockMode::Fast | ClockMode::LockStep);
        let control = sim_control::SimControl::new(plan.paused, owns_time, clock_name);
        let mut sim = sim_services::SimServices::new(&mut node, &resolve_service, control)?;

        let poll = mio1::Poll::new().context("mio poll")?;
        {
            use mio1::{Interest, Token};
            let reg = poll.registry();
            reg.register(&mut road_sub, Token(0), Interest::READABLE)?;
            reg.register(&mut sp_sub, Token(1), Interest::READABLE)?;
            reg.register(&mut clock_sub, Token(2), Interest::READABLE)?;
            let next = fastrtps.register(reg, 3)?;
            let next = cyclone.register(reg, next)?;
            sim.register(reg, next)?;
        }
        Ok(Self {
            node,
            state_pub,
            events,
            polled: Polled {
                poll,
                road_sub,
                sp_sub,
                clock_sub,
                fastrtps,
                cyclone,
                sim,
                sim_sync: Default::default(),
                publish_every: plan.publish_every,
                diag_pub,
                participant,
            },
            resolved: Resolved {
                fqn,
                node_base: node_base.clone(),
                domain,
                loopback,
                state_name,
                road_name,
                sp_name,
                get_parameters_name,
            },
        })
    }
}

/// The `--record` thread and the flag that tells it the loop is done (it then drains both its
/// queues and finishes the file).
struct Recorder {
    thread: std::thread::JoinHandle<crate::record::LiveSummary>,
    loop_done: Arc<AtomicBool>,
}

type RecordQueue = ring::Producer<crate::record::RecordItem>;

/// Creates the `--record` file, whose metadata says how the run was configured, and spawns its
/// writer thread; returns it with the producers of the loop and of the ROS thread.
fn spawn_recorder(
    requested: &std::path::Path,
    args: &RunArgs,
    plan: &RunPlan,
    ep: &Resolved,
) -> anyhow::Result<(Recorder, RecordQueue, RecordQueue)> {
    let (node_base, fqn, mode) = (&ep.node_base, &ep.fqn, plan.mode);
    let path = &record_path(requested, node_base, std::time::SystemTime::now())?;
    let topics = crate::record::LiveTopics {
        node_name: node_base.clone(),
        state: ep.state_name.clone(),
        road_profile: ep.road_name.clone(),
        suspension_params: ep.sp_name.clone(),
    };
    let mut meta = std::collections::BTreeMap::new();
    meta.insert(
        "command_line".to_string(),
        std::env::args().collect::<Vec<_>>().join(" "),
    );
    meta.insert("node".to_string(), fqn.clone());
    meta.insert("rate_hz".to_string(), args.rate_hz.to_string());
    meta.insert("clock".to_string(), format!("{mode:?}").to_lowercase());
    meta.insert("period_ns".to_string(), plan.period_ns.to_string());
    meta.insert(
        "parameters".to_string(),
        parameters_json(&plan.store).to_string(),
    );
    if let Some(p) = &args.replay {
        meta.insert("replayed_from".to_string(), p.display().to_string());
    }
    log::info!("{fqn}: recording to {}", path.display());
    let live = crate::record::LiveRecording::create(path, &topics, meta)
        .with_context(|| format!("--record {}", path.display()))?;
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
        .context("spawning the recorder thread")?;
    Ok((Recorder { thread, loop_done }, ltx, rtx))
}

/// Logs what start-up settled: ROS options given but not supported, the names, the
/// loopback confinement of the sockets, and the node's rate, clock and road.
fn log_start(
    ros: &Ros,
    ros_args: &ros_args::RosArgs,
    ep: &Resolved,
    rate_hz: f64,
    publish_every: u64,
) {
    let (fqn, domain, state_name, road_name, sp_name) = (
        &ep.fqn,
        ep.domain,
        &ep.state_name,
        &ep.road_name,
        &ep.sp_name,
    );
    for warning in ros_args.unsupported_options() {
        ros.log(LogLevel::Warn, &warning);
    }
    log::debug!(
        "{fqn}: topics {state_name}, {road_name}, {sp_name}; parameter services {} and five more",
        ep.get_parameters_name
    );

    let loopback_note = if ep.loopback {
        let c = os::confine_udp_to_loopback();
        for f in &c.failed {
            ros.log(LogLevel::Warn, &format!("loopback-only: could not tie UDP socket {f} to lo (SO_BINDTODEVICE needs CAP_NET_RAW); it still listens on every interface: run inside a network namespace holding only lo"));
        }
        format!(
            "loopback only: {} UDP sockets on 127.0.0.1, {} tied to lo, {} not confined",
            c.loopback_bound,
            c.tied_to_lo,
            c.failed.len()
        )
    } else {
        "discovery on all interfaces".to_string()
    };
    let mode = ros.mode;
    ros.log(
        LogLevel::Info,
        &format!(
            "node {fqn} on domain {domain} ({loopback_note}): {:.1} Hz, clock {mode:?}, publishing {state_name} every {publish_every} step(s); road {}",
            rate_hz,
            ros.store.road().kind()
        ),
    );
}

/// `--wait-for-subscriber`: waits up to `wait_s` for a reader of `~/state` (or a stop).
fn wait_for_subscriber(ros: &Ros, state_name: &str, wait_s: f64) {
    let until = Instant::now() + Duration::from_secs_f64(wait_s.max(0.0));
    let mut seen = false;
    while Instant::now() < until && !os::stop_requested() {
        if ros.node.subscription_count(state_name) > 0 {
            seen = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    if seen {
        // Discovered is not yet matched: give the writer a moment to match the reader.
        std::thread::sleep(Duration::from_millis(300));
    } else {
        ros.log(
            LogLevel::Warn,
            &format!("no subscriber of {state_name} after {wait_s} s; starting anyway"),
        );
    }
}

/// Spawns the publisher thread, which writes the loop's samples to `~/state` (`fast`: waiting
/// out a full send window rather than losing a sample).
fn spawn_publisher(
    state_pub: Publisher<QuarterCarState>,
    samples: ring::Consumer<Sample>,
    frame: String,
    stats: &Arc<Stats>,
    loop_done: &Arc<AtomicBool>,
    fast: bool,
) -> anyhow::Result<std::thread::JoinHandle<()>> {
    let stats = Arc::clone(stats);
    let loop_done = Arc::clone(loop_done);
    std::thread::Builder::new()
        .name("qc-publish".into())
        .spawn(move || publisher_loop(state_pub, samples, frame, stats, loop_done, fast))
        .context("spawning the publisher thread")
}

/// The loop thread, and what it was granted and refused of `--realtime` / `--cpu` (sent once,
/// before its first step).
struct LoopThread {
    handle: std::thread::JoinHandle<()>,
    realtime: std::sync::mpsc::Receiver<os::RealtimeOutcome>,
}

/// Spawns the loop thread: it asks for SCHED_FIFO and locked memory (`--realtime`) or only for
/// the pinning and a tight timer slack, reports what it got, runs the loop, then sets
/// `loop_done`.
fn spawn_loop(
    mut the_loop: rt::Loop,
    args: &RunArgs,
    loop_done: &Arc<AtomicBool>,
) -> anyhow::Result<LoopThread> {
    let (rt_tx, rt_rx) = std::sync::mpsc::channel::<os::RealtimeOutcome>();
    let realtime = args.realtime;
    let (rt_priority, cpu) = (args.rt_priority, args.cpu);
    let loop_done = Arc::clone(loop_done);
    let handle = std::thread::Builder::new()
        .name("qc-loop".into())
        .spawn(move || {
            let outcome = if realtime {
                os::make_realtime(rt_priority, cpu)
            } else {
                let mut o = os::RealtimeOutcome::default();
                if let Some(core) = cpu {
                    match os::pin_to_core(core) {
                        Ok(()) => o.granted.push(format!("pinned to CPU {core}")),
                        Err(e) => o
                            .refused
                            .push(format!("pinning to CPU {core} refused: {e}")),
                    }
                }
                if os::tight_timer_slack() {
                    o.granted.push("timer slack 1 ns".into());
                }
                o
            };
            let _ = rt_tx.send(outcome);
            the_loop.run();
            loop_done.store(true, Ordering::Release);
        })
        .context("spawning the loop thread")?;
    Ok(LoopThread {
        handle,
        realtime: rt_rx,
    })
}

/// The replayed parameter sets, each with the step after which the loop has taken it in.
type ReplayedParams = std::collections::VecDeque<(u64, Params)>;

/// Announces the replay and spawns its feeder, which keeps the loop's input queue filled;
/// returns it with the recording's parameter changes, for the ROS thread to announce.
fn spawn_feeder(
    ros: &Ros,
    plan: replay_feed::Plan,
    queue: ring::Producer<Input>,
    loop_thread: std::thread::Thread,
    stop: &Arc<AtomicBool>,
    paced: bool,
) -> anyhow::Result<(std::thread::JoinHandle<()>, ReplayedParams)> {
    ros.log(
        LogLevel::Info,
        &format!("replaying {}: {} steps", plan.description, plan.steps),
    );
    let mut replay_params = ReplayedParams::new();
    replay_params.extend(plan.param_changes);
    let stop = Arc::clone(stop);
    let feeder = plan.feeder;
    let thread = std::thread::Builder::new()
        .name("qc-replay".into())
        .spawn(move || feeder.run(queue, loop_thread, stop, paced))
        .context("spawning the replay feeder")?;
    Ok((thread, replay_params))
}

/// Logs what the loop thread was granted and refused (waiting up to 5 s for it to say), and
/// warns of a whole-period spin under SCHED_FIFO.
fn log_realtime_outcome(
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
        for r in &outcome.refused {
            ros.log(LogLevel::Warn, &format!("--realtime: {r}"));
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

/// How the ROS thread's loop ended.
struct RosThreadEnd {
    /// When it started: the report's wall time counts from here.
    started: Instant,
    /// It stopped because rustdds's threads had ended ([`DDS_LOST`]).
    dds_lost: bool,
}

/// The ROS thread's loop: takes and checks inputs, serves the parameter services, announces
/// replayed parameter sets, warns of a stale road and publishes /diagnostics every
/// `diag_period`, until a signal, the loop's end or the loss of the DDS threads.
fn ros_thread(
    ros: &mut Ros,
    io: &mut Polled,
    mut replay_params: ReplayedParams,
    road_stale: &AtomicBool,
    loop_done: &AtomicBool,
    diag_period: Duration,
    loopback: bool,
) -> anyhow::Result<RosThreadEnd> {
    let stats = Arc::clone(&ros.stats);
    let mut events = mio1::Events::with_capacity(64);
    let mut next_diag = Instant::now() + diag_period;
    let mut periods = stats::PeriodStats::new(&stats);
    // rustdds's event loop and discovery threads end for good on an interrupted poll, which
    // stopping and continuing the process (Ctrl-Z, fg; SIGSTOP, SIGCONT) causes: the node can
    // then no longer talk DDS, so it stops and says why instead of running on mute.
    let dds_threads = os::threads_named(DDS_THREAD_PREFIX);
    let mut dds_lost = false;
    // What discovery knows, logged (debug) when it changes: for a peer that sees the node but
    // gets no reply, whether the node ever learnt of that peer's endpoints.
    let mut discovered = (0, 0);
    let mut stale_road = StaleRoadWarnings::default();
    let started = Instant::now();
    let mut poll_timeout = Duration::from_millis(50);
    loop {
        // Woken for the next /diagnostics too, so its periods keep their length.
        let timeout = poll_timeout.min(next_diag.saturating_duration_since(Instant::now()));
        match io.poll.poll(&mut events, Some(timeout)) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e).context("polling DDS readers"),
        }
        drain(&io.road_sub, |m| ros.on_road(m));
        drain(&io.clock_sub, |m| ros.on_clock(m));
        drain(&io.sp_sub, |m| ros.on_suspension_params(m));
        while ros.garbage.try_pop().is_some() {}
        // A replayed parameter set is announced once the loop has stepped with it.
        while let Some(&(take_at, p)) = replay_params.front() {
            if stats.steps.get() <= take_at {
                break;
            }
            replay_params.pop_front();
            ros.announce_replayed(p);
        }
        {
            let mut readers = services::Readers::new(&io.participant);
            io.fastrtps.serve(ros, &mut readers);
            io.cyclone.serve(ros, &mut readers);
        }
        {
            let mut readers = services::Readers::new(&io.participant);
            let mut link = sim_services::LoopLink {
                commands: &mut ros.commands,
                loop_thread: ros.loop_thread.as_ref(),
                sync: &io.sim_sync,
                stats: &stats,
                publish_every: io.publish_every,
            };
            let mut errors = Vec::new();
            io.sim
                .serve(&mut link, &mut readers, &mut |e| errors.push(e));
            for e in errors {
                services::ParamHandler::service_error(ros, e);
            }
        }
        // QUITTING: the node ends once its replies are out (or could not be, in time).
        if let Some(since) = io.sim.quitting_since() {
            if !io.sim.busy() || since.elapsed() > services::REPLY_HOLD_LIMIT {
                break;
            }
        }
        poll_timeout = if io.sim.busy() {
            // Steps are answered as soon as they are published.
            Duration::from_millis(1)
        } else if io.fastrtps.pending() + io.cyclone.pending() > 0 {
            Duration::from_millis(5)
        } else {
            Duration::from_millis(50)
        };

        let stale = road_stale.load(Ordering::Relaxed);
        stale_road.update(stale, ros);
        let now = Instant::now();
        if now >= next_diag {
            next_diag += diag_period;
            if next_diag <= now {
                next_diag = now + diag_period; // after a stall of this thread: no burst of short periods
            }
            if loopback {
                // rustdds may open sockets later (new peers): keep them on lo too.
                let c = os::confine_udp_to_loopback();
                for f in &c.failed {
                    ros.report_once("confine", || {
                        format!("loopback-only: could not tie UDP socket {f} to lo")
                    });
                }
            }
            // (A SIGINT taken by one of those threads ends it too: that is a stop, not a loss.)
            if !os::stop_requested() && os::threads_named(DDS_THREAD_PREFIX) < dds_threads {
                dds_lost = true;
                ros.log(LogLevel::Error, DDS_LOST);
                break;
            }
            if log::log_enabled!(log::Level::Debug) {
                let now_discovered = (
                    io.participant.discovered_readers().len(),
                    io.participant.discovered_writers().len(),
                );
                if now_discovered != discovered {
                    discovered = now_discovered;
                    let fqn = &ros.fqn;
                    log::debug!(
                        "{fqn}: discovery knows {} readers and {} writers of other participants",
                        discovered.0,
                        discovered.1
                    );
                }
            }
            let (period, report) = periods.next(&stats);
            let msg = diagnostics_message(&ros.fqn, stale, &period, &report);
            if let Some(r) = ros.record.as_mut() {
                let item = crate::record::RecordItem::Diagnostics {
                    stamp_ns: now_ns().max(0) as u64,
                    array: msg.clone(),
                };
                if r.try_push(item).is_err() {
                    stats.record_drops.inc();
                }
            }
            let _ = io.diag_pub.publish(msg);
        }
        if os::stop_requested() || loop_done.load(Ordering::Acquire) {
            break;
        }
    }
    Ok(RosThreadEnd { started, dds_lost })
}

/// Stale road: warn on the first episode, then at most every 10 s (a peer that stutters must
/// not flood the log); /diagnostics shows the state every period.
#[derive(Default)]
struct StaleRoadWarnings {
    was_stale: bool,
    episodes: u64,
    last_warning: Option<Instant>,
}

impl StaleRoadWarnings {
    fn update(&mut self, stale: bool, ros: &Ros) {
        if stale != self.was_stale {
            self.was_stale = stale;
            if stale {
                self.episodes += 1;
                let stale_episodes = self.episodes;
                if self
                    .last_warning
                    .is_none_or(|t: Instant| t.elapsed() >= Duration::from_secs(10))
                {
                    self.last_warning = Some(Instant::now());
                    ros.log(
                        LogLevel::Warn,
                        &format!("road_profile samples stopped coming: the road holds the last sample's value (episode {stale_episodes})"),
                    );
                }
            }
        }
    }
}

/// One /diagnostics message: the period's statistics beside the totals; WARN while the road is
/// stale or when the period had overruns or dropped samples.
fn diagnostics_message(
    fqn: &str,
    stale: bool,
    period: &stats::PeriodReport,
    report: &stats::Report,
) -> DiagnosticArray {
    let worse = period.period_overruns > 0 || period.period_output_drops > 0;
    let level = if stale || worse {
        DiagnosticStatus::WARN
    } else {
        DiagnosticStatus::OK
    };
    let message = if stale {
        "road samples stale".to_string()
    } else if worse {
        "overruns or dropped samples in the last period".to_string()
    } else {
        "running".to_string()
    };
    DiagnosticArray {
        header: Header {
            stamp: Time::now(),
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: format!("{fqn}: loop"),
            message,
            hardware_id: fqn.to_string(),
            values: stats::pairs(period)
                .into_iter()
                .chain(report.pairs())
                .map(|(key, value)| KeyValue { key, value })
                .collect(),
        }],
    }
}

/// The threads `run` starts besides its own.
struct Threads {
    the_loop: std::thread::JoinHandle<()>,
    feeder: Option<std::thread::JoinHandle<()>>,
    publisher: std::thread::JoinHandle<()>,
    recorder: Option<Recorder>,
}

impl Threads {
    /// Stops and joins them in order: the loop, the replay feeder, the publisher (which drains
    /// the samples), then the recorder (which drains its queues and finishes the file). Returns
    /// the recording's summary, for the report.
    fn stop(
        self,
        ros: &mut Ros,
        stop: &AtomicBool,
        record: Option<&std::path::Path>,
    ) -> Vec<(String, serde_json::Value)> {
        stop.store(true, Ordering::Release);
        self.the_loop.thread().unpark();
        let _ = self.the_loop.join();
        if let Some(f) = self.feeder {
            let _ = f.join();
        }
        self.publisher.thread().unpark();
        let _ = self.publisher.join();
        let mut extra = Vec::new();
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
                    extra.push((
                        "record_dropped_after_error".to_string(),
                        summary.dropped_after_error.into(),
                    ));
                    if let Some(e) = &summary.first_error {
                        ros.log(LogLevel::Error, &format!("recording: {e}"));
                        extra.push(("record_error".to_string(), e.clone().into()));
                    }
                }
                Err(_) => ros.log(LogLevel::Error, "the recorder thread panicked"),
            }
        }
        extra
    }
}

/// Logs the stop and prints the statistics (`--json`: as one JSON document).
fn print_exit_report(
    ros: &Ros,
    args: &RunArgs,
    mode: ClockMode,
    started: Instant,
    by_signal: bool,
    extra: Vec<(String, serde_json::Value)>,
) {
    let report = ros.stats.report();
    let wall_s = started.elapsed().as_secs_f64();
    ros.log(
        LogLevel::Info,
        &format!(
            "stopping ({}): {} steps, {} published, {} dropped, {} overruns",
            if by_signal { "signal" } else { "done" },
            report.steps,
            report.published,
            report.output_drops,
            report.overruns
        ),
    );
    print_report(
        &report,
        args.json,
        &[
            ("node".to_string(), serde_json::Value::from(ros.fqn.clone())),
            ("clock".into(), format!("{mode:?}").to_lowercase().into()),
            ("wall_time_s".into(), ((wall_s * 1e3).round() / 1e3).into()),
            ("rate_hz".into(), args.rate_hz.into()),
        ]
        .into_iter()
        .chain(extra)
        .collect::<Vec<_>>(),
    );
}

/// How rustdds names its threads (`RustDDS Participant N event loop`, `RustDDS discovery thread`).
const DDS_THREAD_PREFIX: &str = "RustDDS";
const DDS_LOST: &str = "the DDS stack's threads ended (rustdds ends them when the process is stopped and continued, as Ctrl-Z and fg do): the node can no longer publish or serve; stopping";

#[cfg(test)]
mod tests {
    #[test]
    fn record_path_names_files_in_a_folder_by_node_and_utc_start() {
        let dir = tempfile::tempdir().unwrap();
        let t = std::time::UNIX_EPOCH + std::time::Duration::from_secs(1_781_356_599);
        let p = super::record_path(dir.path(), "quarter_car", t).unwrap();
        assert_eq!(p, dir.path().join("quarter_car_20260613T131639Z.mcap"));
        let sub = dir.path().join("recordings/");
        let p = super::record_path(&sub, "qc", t).unwrap();
        assert!(sub.is_dir() && p.ends_with("qc_20260613T131639Z.mcap"));
        let file = dir.path().join("run.mcap");
        assert_eq!(super::record_path(&file, "qc", t).unwrap(), file);
    }
}
