//! Parameter changes (services, `~/suspension_params`, a replay): checked, applied to the loop,
//! announced on `/parameter_events`; the parameter handler of both service mappings.

use ros2_client::builtin_interfaces::Time;
use ros2_client::log::LogLevel;
use ros2_client::parameters::{raw, Parameter, ParameterValue};
use ros2_client::rcl_interfaces as rcl;

use crate::model::{Integrator, Params, SuspensionMode};
use crate::msgs::SuspensionParams;
use crate::node::params::{self, physical_updates, Change, ParamError};
use crate::node::rt::{ClockMode, Command};
use crate::node::services;

use super::*;

/// Why the ROS thread refused a parameter update: the store's reason, or the node's state. The
/// text is the reason a ROS client gets back.
#[derive(Debug, thiserror::Error)]
pub(super) enum Refused {
    /// The store refused the value or the set.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The loop has no room for the change's commands now.
    #[error("the loop's command queue is full: try again")]
    QueueFull,
    /// A `use_sim_time` change this node cannot make.
    #[error("parameter use_sim_time = {} is refused: {why}", params::show(.value))]
    ClockSwitch {
        /// The value asked for.
        value: ParameterValue,
        /// Why the clock cannot switch.
        why: ClockRefusal,
    },
}

/// Why `use_sim_time` cannot switch the clock.
#[derive(Debug, Clone, Copy)]
pub(super) enum ClockRefusal {
    /// The node is a car of a fleet, which steps on the wall clock.
    FleetCar,
    /// The node replays a recording.
    Replaying,
    /// The node runs a clock mode no clock drives (lock-step, fast).
    NoClock(ClockMode),
}

impl std::fmt::Display for ClockRefusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ClockRefusal::FleetCar => {
                f.write_str("the node is a car of a fleet (run --cars), stepped on the wall clock")
            }
            ClockRefusal::Replaying => {
                f.write_str("the node replays a recording, whose steps follow it")
            }
            ClockRefusal::NoClock(mode) => write!(
                f,
                "the node runs --clock {}, which no clock drives",
                clap::ValueEnum::to_possible_value(mode)
                    .map_or_else(String::new, |v| v.get_name().to_owned())
            ),
        }
    }
}

impl Ros {
    /// Applies an accepted change: to the loop, to the store, and on /parameter_events.
    pub(super) fn apply(&mut self, change: Change) -> Result<(), Refused> {
        let clock = self.clock_switch(&change)?;
        let needed = change.params.is_some() as usize
            + change.road.is_some() as usize
            + clock.is_some() as usize
            + change.command_timeout_s.is_some() as usize;
        if self.commands.capacity() - self.commands.len() < needed {
            return Err(Refused::QueueFull);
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
        let what = format!("damper change to {}", mode.name());
        self.announce_replayed_updates(&updates, "replay_damper", &what);
    }

    /// A replayed `command_timeout` change the loop has taken in: into the store and on
    /// /parameter_events, as a live change is.
    pub(super) fn announce_replayed_timeout(&mut self, timeout_ns: i64) {
        let value = ParameterValue::Double(timeout_ns as f64 / 1e9);
        let updates = [(params::COMMAND_TIMEOUT.to_string(), value)];
        self.announce_replayed_updates(&updates, "replay_timeout", "command_timeout change");
    }

    /// What a replay changed, taken in by the loop already: into the store and on
    /// /parameter_events unchecked (it was checked when recorded), or reported once as a
    /// `what` not announced. Returns whether it was announced.
    fn announce_replayed_updates(
        &mut self,
        updates: &[(String, ParameterValue)],
        kind: &'static str,
        what: &str,
    ) -> bool {
        match self.store.prepare(updates, false, &|_, _| Ok(())) {
            Ok(change) => {
                self.announce(&change);
                true
            }
            Err(e) => {
                self.report_once(kind, || format!("a replayed {what} is not announced: {e}"));
                false
            }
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
        let updates = physical_updates(p.to_array());
        if self.announce_replayed_updates(&updates, "replay_params", "parameter set") {
            let _ = self.checker.set_params(p);
        }
    }

    /// Validates and applies `updates` all or nothing. A rejection is logged each time for a
    /// service request (the caller asked and gets the reason back), once for a topic message
    /// (`from_topic`: a publisher in a loop must not flood the log; /diagnostics counts them).
    pub(super) fn try_set(
        &mut self,
        updates: &[(String, ParameterValue)],
        from_topic: bool,
    ) -> Result<(), Refused> {
        let dt_s = self.checker.dt_s();
        let check = |p: &Params, m: &SuspensionMode| m.check(p, dt_s, Integrator::Exact);
        let result = self
            .store
            .prepare(updates, false, &check)
            .map_err(Refused::from)
            .and_then(|c| self.apply(c));
        if let Err(reason) = &result {
            self.stats.params_rejected.inc();
            if from_topic {
                let reason = reason.to_string();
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
        let _ = self.try_set(&physical_updates(msg.to_array()), true);
    }

    pub(super) fn value(&self, name: &str) -> raw::ParameterValue {
        self.store
            .get(name)
            .cloned()
            .unwrap_or(ParameterValue::NotSet)
            .into()
    }
}

pub(super) fn result(r: Result<(), Refused>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason: reason.to_string(),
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

/// What a replay announces: the replayed parameter sets and simulation-control events, each
/// with the step count at which the loop takes it in.
pub(in crate::node) type ReplayedParams = std::collections::VecDeque<(u64, Announce)>;

/// One replayed announcement.
pub(in crate::node) enum Announce {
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
