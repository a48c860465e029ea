//! The ROS thread: [`Ros`] owns the node and everything that talks DDS except the state writer
//! (input checks, the parameter handler of both service mappings, `/parameter_events`,
//! `/rosout`); its loop polls the readers and servers, announces replayed parameter sets, warns
//! of a stale road and publishes `/diagnostics`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use ros2_client::builtin_interfaces::Time;
use ros2_client::dds::{Node, Publisher, Subscription};
use ros2_client::log::LogLevel;
use ros2_client::parameters::{raw, Parameter, ParameterValue};
use ros2_client::rcl_interfaces as rcl;
use ros2_client::rosout;
use rustdds::mio1;

use super::actuator::CommandIn;
use super::endpoints::{Polled, Resolved};
use super::params::{self, Change, ParamStore};
use super::rt::{ClockMode, Command, Input};
use super::stats::{self, Stats};
use super::{os, ring, ros_args, services, sim_services};
use crate::model::{Integrator, Model, Params, SuspensionMode};
use crate::msgs::{
    ActuatorCommand, Clock, DiagnosticArray, DiagnosticStatus, Header, KeyValue, RoadProfile,
    SuspensionParams,
};

pub(super) fn now_ns() -> i64 {
    Time::now().to_nanos()
}

/// Capacity of the loop's input queue (road samples, `/clock`), which this thread fills.
pub(super) const INPUT_QUEUE: usize = 4096;

/// The ROS side: owns the node and everything that talks DDS except the state writer.
pub(super) struct Ros {
    pub(super) node: Node,
    pub(super) fqn: String,
    pub(super) store: ParamStore,
    pub(super) checker: Model,
    pub(super) commands: ring::Producer<Command>,
    pub(super) inputs: ring::Producer<Input>,
    pub(super) garbage: ring::Consumer<Box<crate::road::RoadSource>>,
    pub(super) loop_thread: Option<std::thread::Thread>,
    pub(super) stats: Arc<Stats>,
    pub(super) mode: ClockMode,
    pub(super) last_road_stamp_ns: Option<i64>,
    /// Driven by `--replay`: the road_profile topic is not an input.
    pub(super) replaying: bool,
    pub(super) last_clock_ns: Option<i64>,
    pub(super) reported: std::collections::BTreeSet<&'static str>,
    pub(super) events: Publisher<raw::ParameterEvent>,
    pub(super) service_errors: u64,
    pub(super) record: Option<ring::Producer<crate::record::RecordItem>>,
    /// Full name of `~/state` (a lock-step loop starts once it has a subscriber).
    pub(super) state_name: String,
    /// A car of a fleet (`run --cars`): its number (1, 2, ...); its clock stays the wall clock.
    pub(super) fleet_car: Option<usize>,
}

impl Ros {
    /// Logs through `log` (stderr, filtered by RUST_LOG) and to /rosout.
    pub(super) fn log(&self, level: LogLevel, text: &str) {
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
    pub(super) fn report_once(&mut self, kind: &'static str, text: impl FnOnce() -> String) {
        if self.reported.insert(kind) {
            let t = text();
            self.log(
                LogLevel::Warn,
                &format!("{t} (reported once; /diagnostics counts the rest)"),
            );
        }
    }

    pub(super) fn wake_loop(&self) {
        if let Some(t) = &self.loop_thread {
            t.unpark();
        }
    }

    pub(super) fn on_road(&mut self, msg: RoadProfile) {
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
        if r.abs() > params::ROAD_DISPLACEMENT_LIMIT_M {
            self.stats.road_rejected_out_of_range.inc();
            let limit = params::ROAD_DISPLACEMENT_LIMIT_M;
            self.report_once("road_out_of_range", || format!("road_profile sample r = {} m at stamp {stamp} ns rejected: out of range, |r| must be at most {limit} m; the road keeps its last good value", crate::model::Shown(r)));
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

    /// An actuator command: checked for the mode that runs (INTERFACE.md "Closing the loop"),
    /// its round trip measured, then queued for the loop, which applies it from its next step
    /// on. A stamp of 0 (a controller that leaves the header empty) counts from its receipt.
    pub(super) fn on_actuator(&mut self, msg: ActuatorCommand) {
        let cs = &self.stats.commands;
        cs.received.inc();
        if self.replaying {
            cs.ignored_not_closed_loop.inc();
            self.report_once("command_replaying", || {
                "actuator_command messages are ignored: the commands come from the replayed recording"
                    .into()
            });
            return;
        }
        let received = Instant::now();
        let (step, force, damping) = (msg.step, msg.force, msg.damping);
        let SuspensionMode::ClosedLoop(kind) = self.store.suspension_mode() else {
            cs.ignored_not_closed_loop.inc();
            let mode = self.store.suspension_mode().name();
            self.report_once("command_not_closed_loop", || format!("actuator_command for step {step} ignored: suspension_mode is {mode}, not active, semi_active or damper_in_loop"));
            return;
        };
        if let Err(e) = kind.check_command(force, damping) {
            cs.rejected_invalid.inc();
            self.report_once("command_invalid", || format!("actuator_command for step {step} refused: {e}; the loop keeps the last good command"));
            return;
        }
        if step != 0 {
            if let Some(ns) = cs.publish_times.since(step, received) {
                cs.round_trip.record(ns);
            }
        }
        let stamp_ns = match msg.header.stamp.to_nanos() {
            0 => match self.mode {
                ClockMode::Sim => self.last_clock_ns.unwrap_or(0),
                _ => now_ns(),
            },
            t => t,
        };
        let c = CommandIn {
            stamp_ns,
            step,
            force_n: force,
            damping_n_s_per_m: damping,
        };
        if self.inputs.try_push(Input::Actuator(c)).is_err() {
            self.stats.commands.dropped_queue_full.inc();
            self.report_once("command_flood", || format!("actuator_command messages arrive faster than the loop takes them: input queue of {INPUT_QUEUE} full, command for step {step} dropped"));
            return;
        }
        if matches!(self.mode, ClockMode::LockStep) {
            self.wake_loop();
        }
    }

    /// Reports once each kind of command the loop refused (it counts them; this thread names
    /// the first of each).
    pub(super) fn report_loop_refusals(&mut self, seen: &mut [u64; 2]) {
        let cs = &self.stats.commands;
        let now = [cs.rejected_future.get(), cs.rejected_out_of_order.get()];
        let (answered, computed) = (
            cs.last_refused.0.load(Ordering::Relaxed),
            cs.last_refused.1.load(Ordering::Relaxed),
        );
        if now[0] > seen[0] {
            self.report_once("command_future", || format!("actuator_command for step {answered} refused: the loop has computed only up to step {computed} (a command answers a state it has seen)"));
        }
        if now[1] > seen[1] {
            self.report_once("command_out_of_order", || format!("actuator_command for step {answered} refused: out of order, the loop already took a command answering a later state"));
        }
        *seen = now;
        if self.stats.non_finite_steps.get() > 0 {
            self.report_once("non_finite_state", || "the state went non-finite (a runaway input, say a huge actuator force): the loop holds the last finite state and counts such steps (non_finite_steps)".into());
        }
    }

    pub(super) fn on_clock(&mut self, msg: Clock) {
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
    pub(super) fn clock_switch(&self, change: &Change) -> Result<Option<ClockMode>, String> {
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
        if self.fleet_car.is_some() && want != self.mode {
            return Err(format!("parameter use_sim_time = {} is refused: the node is a car of a fleet (run --cars), stepped on the wall clock", params::show(value)));
        }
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
    pub(super) fn apply(&mut self, change: Change) -> Result<(), String> {
        let clock = self.clock_switch(&change)?;
        let needed = change.params.is_some() as usize
            + change.road.is_some() as usize
            + clock.is_some() as usize
            + change.command_timeout_s.is_some() as usize;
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
        if let Some(t) = change.command_timeout_s {
            let _ = self
                .commands
                .try_push(Command::CommandTimeout((t * 1e9) as i64));
        }
        self.announce(&change);
        Ok(())
    }

    /// Stores an applied change and announces it on /parameter_events (and the recording).
    pub(super) fn announce(&mut self, change: &Change) {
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
            let stamp_ns = self.record_stamp_ns();
            if let Some(r) = self.record.as_mut() {
                let item = crate::record::RecordItem::ParameterEvent {
                    stamp_ns,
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

    /// A replayed damper change the loop has taken in: into the store (so `get_parameters`
    /// answers it), on /parameter_events (the values that changed), as a live change is.
    pub(super) fn announce_replayed_damper(&mut self, mode: SuspensionMode) {
        let mut updates = vec![(
            params::SUSPENSION_MODE.to_string(),
            ParameterValue::String(mode.name().into()),
        )];
        updates.extend(
            crate::record::closed_loop::mode_settings(&mode)
                .into_iter()
                .map(|(n, v)| (n.to_string(), ParameterValue::Double(v))),
        );
        // Only what changed, as a live change announces it.
        updates.retain(|(n, v)| self.store.get(n) != Some(v));
        match self.store.prepare(&updates, false, &|_, _| Ok(())) {
            Ok(change) => self.announce(&change),
            Err(e) => self.report_once("replay_damper", || {
                format!(
                    "a replayed damper change to {} is not announced: {e}",
                    mode.name()
                )
            }),
        }
    }

    /// A replayed `command_timeout` change the loop has taken in: into the store and on
    /// /parameter_events, as a live change is.
    pub(super) fn announce_replayed_timeout(&mut self, timeout_ns: i64) {
        let value = ParameterValue::Double(timeout_ns as f64 / 1e9);
        let updates = [(params::COMMAND_TIMEOUT.to_string(), value)];
        match self.store.prepare(&updates, false, &|_, _| Ok(())) {
            Ok(change) => self.announce(&change),
            Err(e) => self.report_once("replay_timeout", || {
                format!("a replayed command_timeout change is not announced: {e}")
            }),
        }
    }

    /// The log time of what this thread records (/diagnostics, /parameter_events): the wall
    /// clock (ROS time) under `--clock wall`; else the stamp of the loop's latest state (as its
    /// commands are), so that a recording's time line is its steps' (not 0 to 1.8e9 s).
    pub(super) fn record_stamp_ns(&self) -> u64 {
        match self.mode {
            ClockMode::Wall => now_ns().max(0) as u64,
            ClockMode::Fast | ClockMode::LockStep | ClockMode::Sim => {
                self.stats.last_stamp_ns.get()
            }
        }
    }

    /// A replayed parameter set the loop has taken in: into the store, on /parameter_events.
    pub(super) fn announce_replayed(&mut self, p: Params) {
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
    pub(super) fn try_set(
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

    pub(super) fn on_suspension_params(&mut self, msg: SuspensionParams) {
        let updates: Vec<(String, ParameterValue)> = crate::model::PARAM_NAMES
            .iter()
            .zip(msg.to_array())
            .map(|(n, v)| (n.to_string(), ParameterValue::Double(v)))
            .collect();
        let _ = self.try_set(&updates, true);
    }

    pub(super) fn value(&self, name: &str) -> raw::ParameterValue {
        self.store
            .get(name)
            .cloned()
            .unwrap_or(ParameterValue::NotSet)
            .into()
    }
}

pub(super) fn result(r: Result<(), String>) -> raw::SetParametersResult {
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

pub(super) fn drain<M: serde::de::DeserializeOwned + 'static>(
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

/// Logs what start-up settled: ROS options given but not supported, the names, the
/// loopback confinement of the sockets, and the node's rate, clock and road.
pub(super) fn log_start(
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
pub(super) fn wait_for_subscriber(ros: &Ros, state_name: &str, wait_s: f64) {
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

/// What a replay announces: the replayed parameter sets and simulation-control events, each
/// with the step count at which the loop takes it in.
pub(super) type ReplayedParams = std::collections::VecDeque<(u64, Announce)>;

/// One replayed announcement.
pub(super) enum Announce {
    /// A parameter set, on `/parameter_events` once the loop has stepped with it.
    Params(Params),
    /// A recorded simulation-control event, on `/diagnostics` (and so in the recording) once
    /// the loop has come to its step.
    Sim(crate::record::sim_events::SimEvent),
    /// A damper change (`suspension_mode` and its settings), into the parameter store and on
    /// `/parameter_events` once the loop has stepped with it.
    Damper(SuspensionMode),
    /// A `command_timeout` change [ns], as a damper change.
    Timeout(i64),
}

/// How the ROS thread's loop ended.
pub(super) struct RosThreadEnd {
    /// When it started: the report's wall time counts from here.
    pub(super) started: Instant,
    /// It stopped because rustdds's threads had ended ([`DDS_LOST`]).
    pub(super) dds_lost: bool,
}

/// The ROS thread's loop: takes and checks inputs, serves the parameter services, announces
/// replayed parameter sets, warns of a stale road and publishes /diagnostics every
/// `diag_period`, until a signal, the loop's end or the loss of the DDS threads.
pub(super) fn ros_thread(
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
    // Publish-refusal episodes: periods in a row whose states the DDS writer refused.
    let (mut publish_refused_before, mut publish_refusals) = (false, 0u64);
    let mut stale_road = StaleRoadWarnings::default();
    let mut stale_command = StaleCommandWarnings::default();
    let mut refusals_seen = [0u64; 2];
    let mut subscribed = SubscriberWatch::default();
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
        drain(&io.actuator_sub, |m| ros.on_actuator(m));
        ros.report_loop_refusals(&mut refusals_seen);
        if !subscribed.signalled() {
            subscribed.update(ros);
        }
        while ros.garbage.try_pop().is_some() {}
        // A replayed parameter set is announced once the loop has stepped with it, a replayed
        // event once the loop is at its step.
        while let Some((take_at, what)) = replay_params.front() {
            let due = match what {
                Announce::Params(_) | Announce::Damper(_) | Announce::Timeout(_) => {
                    stats.steps.get() > *take_at
                }
                Announce::Sim(_) => stats.steps.get() >= *take_at,
            };
            if !due {
                break;
            }
            match replay_params.pop_front() {
                Some((_, Announce::Params(p))) => ros.announce_replayed(p),
                Some((_, Announce::Damper(mode))) => ros.announce_replayed_damper(mode),
                Some((_, Announce::Timeout(ns))) => ros.announce_replayed_timeout(ns),
                Some((_, Announce::Sim(e))) => {
                    let msg = crate::record::sim_events::to_diagnostics(&ros.fqn, &e, Time::now());
                    record_diagnostics(ros, &stats, &msg);
                    let _ = io.diag_pub.publish(msg);
                }
                None => break,
            }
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
            // What simulation control did, on /diagnostics and in the recording.
            for msg in io.sim.take_events(&ros.fqn) {
                record_diagnostics(ros, &stats, &msg);
                let _ = io.diag_pub.publish(msg);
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
            services::REPLY_FLUSH_PERIOD
        } else {
            Duration::from_millis(50)
        };

        let stale = road_stale.load(Ordering::Relaxed);
        stale_road.update(stale, ros);
        let command_stale = stats.commands.stale.load(Ordering::Relaxed);
        stale_command.update(command_stale, ros);
        let now = Instant::now();
        if now >= next_diag {
            next_diag += diag_period;
            if next_diag <= now {
                next_diag = now + diag_period; // after a stall of this thread: no burst of short periods
            }
            // The process's sockets and threads are watched by one ROS thread only: in a fleet,
            // car 1's (scanned by every car, they were 85 % of a 30-car fleet's CPU).
            let watches_process = ros.fleet_car.is_none_or(|k| k == 1);
            if loopback && watches_process {
                // rustdds may open sockets later (new peers): keep them on lo too.
                let c = os::confine_udp_to_loopback();
                for f in &c.failed {
                    ros.report_once("confine", || {
                        format!("loopback-only: could not tie UDP socket {f} to lo")
                    });
                }
            }
            // (A SIGINT taken by one of those threads ends it too: that is a stop, not a loss.)
            if watches_process
                && !os::stop_requested()
                && os::threads_named(DDS_THREAD_PREFIX) < dds_threads
            {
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
            // One line an episode (periods in a row with states the writer refused); the counts
            // go to /diagnostics and the exit report.
            let refusing = period.period_publish_errors > 0;
            if refusing && !publish_refused_before {
                publish_refusals += 1;
                ros.log(
                    LogLevel::Warn,
                    &format!(
                        "{} states not published in the last {:.1} s: {NOT_PUBLISHED} (episode {publish_refusals}; publish_errors counts them)",
                        period.period_publish_errors, period.period_s
                    ),
                );
            }
            publish_refused_before = refusing;
            if period.period_non_finite_steps > 0 {
                ros.log(
                    LogLevel::Warn,
                    &format!("{NON_FINITE} ({} steps)", period.period_non_finite_steps),
                );
            }
            let mut msg = diagnostics_message(&ros.fqn, stale, command_stale, &period, &report);
            io.sim.add_diagnostics(&mut msg);
            record_diagnostics(ros, &stats, &msg);
            let _ = io.diag_pub.publish(msg);
        }
        if os::stop_requested() || loop_done.load(Ordering::Acquire) {
            break;
        }
    }
    Ok(RosThreadEnd { started, dds_lost })
}

/// Queues a /diagnostics message for the recording, if there is one.
fn record_diagnostics(ros: &mut Ros, stats: &Stats, msg: &DiagnosticArray) {
    let stamp_ns = ros.record_stamp_ns();
    if let Some(r) = ros.record.as_mut() {
        let item = crate::record::RecordItem::Diagnostics {
            stamp_ns,
            array: msg.clone(),
        };
        if r.try_push(item).is_err() {
            stats.record_drops.inc();
        }
    }
}

/// Stale road: warn on the first episode, then at most every 10 s (a peer that stutters must
/// not flood the log); /diagnostics shows the state every period.
#[derive(Default)]
pub(super) struct StaleRoadWarnings {
    pub(super) was_stale: bool,
    pub(super) episodes: u64,
    pub(super) last_warning: Option<Instant>,
}

impl StaleRoadWarnings {
    pub(super) fn update(&mut self, stale: bool, ros: &Ros) {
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

/// A lock-step loop publishes its first state once `~/state` has a subscriber: this watches
/// for one (discovered, then given a moment to match) and tells the loop.
#[derive(Default)]
pub(super) struct SubscriberWatch {
    seen: Option<Instant>,
    signalled: bool,
}

impl SubscriberWatch {
    /// Discovered is not yet matched: the loop is told this long after.
    const MATCH_GRACE: Duration = Duration::from_millis(200);

    fn signalled(&self) -> bool {
        self.signalled
    }

    fn update(&mut self, ros: &mut Ros) {
        if ros.mode != ClockMode::LockStep {
            return;
        }
        match self.seen {
            None if ros.node.subscription_count(&ros.state_name) > 0 => {
                self.seen = Some(Instant::now())
            }
            Some(t)
                if t.elapsed() >= Self::MATCH_GRACE
                    && ros.commands.try_push(Command::StateSubscribed).is_ok() =>
            {
                self.signalled = true;
                ros.wake_loop();
            }
            _ => {}
        }
    }
}

/// Stale actuator commands: one line per episode (the first, then at most one every 10 s,
/// numbered, so a controller that stutters does not flood the log); /diagnostics shows the
/// state every period and counts the episodes.
#[derive(Default)]
pub(super) struct StaleCommandWarnings {
    was_stale: bool,
    last_warning: Option<Instant>,
}

impl StaleCommandWarnings {
    fn update(&mut self, stale: bool, ros: &Ros) {
        if stale == self.was_stale {
            return;
        }
        self.was_stale = stale;
        if stale
            && self
                .last_warning
                .is_none_or(|t: Instant| t.elapsed() >= Duration::from_secs(10))
        {
            self.last_warning = Some(Instant::now());
            let episode = ros.stats.commands.stale_episodes.get();
            let timeout = ros.store.command_timeout_s();
            ros.log(
                LogLevel::Warn,
                &format!("actuator_command stopped coming: the latest is older than command_timeout ({timeout} s), the car runs passive until the next (stale episode {episode})"),
            );
        }
    }
}

/// One /diagnostics message: the period's statistics beside the totals; WARN while the road or
/// the actuator command is stale or when the period had overruns or dropped samples.
pub(super) fn diagnostics_message(
    fqn: &str,
    stale: bool,
    command_stale: bool,
    period: &stats::PeriodReport,
    report: &stats::Report,
) -> DiagnosticArray {
    let worse = period.period_overruns > 0 || period.period_output_drops > 0;
    let non_finite = period.period_non_finite_steps > 0;
    let refused = period.period_publish_errors > 0;
    let level = if stale || command_stale || worse || non_finite || refused {
        DiagnosticStatus::WARN
    } else {
        DiagnosticStatus::OK
    };
    let message = if non_finite {
        NON_FINITE.to_string()
    } else if refused {
        format!("states not published: {NOT_PUBLISHED}")
    } else if stale {
        "road samples stale".to_string()
    } else if command_stale {
        "actuator commands stale: running passive".to_string()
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
                .chain(
                    stats::pairs(&period.commands)
                        .into_iter()
                        .map(|(k, v)| (format!("period_{k}"), v)),
                )
                .chain(report.pairs())
                .map(|(key, value)| KeyValue { key, value })
                .collect(),
        }],
    }
}

/// What `/diagnostics` and the log say of a period with a non-finite state.
const NON_FINITE: &str =
    "non-finite state in the last period: each such step was reset to the last finite state";

/// How rustdds names its threads (`RustDDS Participant N event loop`, `RustDDS discovery thread`).
const DDS_THREAD_PREFIX: &str = "RustDDS";
/// Why a state was not published: rustdds refuses a write while the reliable send window is full.
pub(super) const NOT_PUBLISHED: &str = "the DDS writer refused them, its send window full of states a reliable reader has not acknowledged";

pub(super) const DDS_LOST: &str = "the DDS stack's threads ended (rustdds ends them when the process is stopped and continued, as Ctrl-Z and fg do): the node can no longer publish or serve; stopping";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_period_with_a_non_finite_step_is_a_warning() {
        let stats = Stats::default();
        let mut periods = stats::PeriodStats::new(&stats);
        let (period, report) = periods.next(&stats);
        let quiet = diagnostics_message("/qc", false, false, &period, &report);
        assert_eq!(quiet.status[0].level, DiagnosticStatus::OK);
        stats.non_finite_steps.inc();
        let (period, report) = periods.next(&stats);
        assert_eq!(period.period_non_finite_steps, 1);
        let msg = diagnostics_message("/qc", false, false, &period, &report);
        assert_eq!(msg.status[0].level, DiagnosticStatus::WARN);
        assert_eq!(msg.status[0].message, NON_FINITE);
        // Only in that period.
        let (period, report) = periods.next(&stats);
        let after = diagnostics_message("/qc", false, false, &period, &report);
        assert_eq!(after.status[0].level, DiagnosticStatus::OK);
    }

    #[test]
    fn a_period_with_states_not_published_is_a_warning_that_says_so() {
        let stats = Stats::default();
        let mut periods = stats::PeriodStats::new(&stats);
        stats.publish_errors.add(3);
        let (period, report) = periods.next(&stats);
        assert_eq!(period.period_publish_errors, 3);
        let msg = diagnostics_message("/qc", false, false, &period, &report);
        assert_eq!(msg.status[0].level, DiagnosticStatus::WARN);
        assert!(msg.status[0].message.contains("not published"));
        let (period, report) = periods.next(&stats);
        let after = diagnostics_message("/qc", false, false, &period, &report);
        assert_eq!(after.status[0].level, DiagnosticStatus::OK);
    }
}
