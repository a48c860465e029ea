//! What simulation control did in a node recording, typed: the pauses, plays, stepping
//! requests and resets that the node puts on `/diagnostics` (a status named
//! `<node>: simulation control`, its message what was done, its values `simulation_state` and
//! `step`, the step count when the loop applied it: every state up to that step came before).
//! The one reader of those statuses, for `info`, `replay` and `analyze`.
//!
//! Also [`steps_taken_before`]: for the messages of a channel, the step of the last state
//! written before each, in file order. The node's loop hands states, parameter sets, road
//! samples and commands to the recorder in the order it takes them, so this is the step count
//! at which the loop took each in, whatever their stamps say (a time reset sends the stamps
//! back; under the wall clock a pause moves them on).

use serde::Serialize;

use super::{RecordError, Recording};
use crate::msgs::DiagnosticArray;

/// The end of the status name of simulation control's events (after the node's name).
pub const STATUS_SUFFIX: &str = ": simulation control";

/// One thing simulation control did.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum SimAction {
    /// Paused: no step until played or stepped.
    Pause,
    /// Playing in the clock mode again.
    Play,
    /// A reset: the car at rest and the built-in road at its t = 0 (`state`), the simulation
    /// time at 0 (`time`).
    Reset {
        /// SCOPE_STATE.
        state: bool,
        /// SCOPE_TIME.
        time: bool,
    },
    /// A finished stepping request (a StepSimulation call or a SimulateSteps goal).
    Steps {
        /// `StepSimulation` or `SimulateSteps`.
        request: String,
        /// Steps asked for.
        asked: u64,
        /// Steps taken.
        taken: u64,
        /// The first step it took (the step after the last one before it).
        first_step: u64,
        /// The last step it took (`first_step - 1` when none).
        last_step: u64,
        /// Cancelled before all were taken.
        cancelled: bool,
    },
    /// QUITTING: the node ended.
    Quit,
    /// A message this reader does not know (a newer node), kept as written.
    Other {
        /// The status message.
        message: String,
    },
}

impl std::fmt::Display for SimAction {
    /// As the node words it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimAction::Pause => write!(f, "paused"),
            SimAction::Play => write!(f, "playing"),
            SimAction::Reset { state, time } => write!(
                f,
                "reset: {}",
                match (state, time) {
                    (true, true) => "state and time",
                    (true, false) => "state",
                    (false, true) => "time",
                    (false, false) => "nothing",
                }
            ),
            SimAction::Steps {
                request,
                asked,
                taken,
                first_step,
                last_step,
                cancelled,
            } => write!(
                f,
                "{request}: {taken} of {asked} steps taken{}, steps {first_step} to {last_step}",
                if *cancelled { " (cancelled)" } else { "" }
            ),
            SimAction::Quit => write!(f, "quitting"),
            SimAction::Other { message } => write!(f, "{message}"),
        }
    }
}

/// One recorded event.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimEvent {
    /// The step count when the loop applied it (a stepping request: its last step).
    pub step: u64,
    /// The simulation state the node reported with it (`PAUSED`, `PLAYING`, ...).
    pub simulation_state: String,
    /// When the recorder took it [s] (the node's ROS time).
    pub log_time_s: f64,
    /// What was done.
    #[serde(flatten)]
    pub action: SimAction,
}

/// A reset of the state or the time, at the step count `after_step` (state `after_step + 1` is
/// the first one after it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimReset {
    /// The step count when it was applied.
    pub after_step: u64,
    /// The car put at rest and the built-in road restarted at its t = 0.
    pub state: bool,
    /// The simulation time set back to 0.
    pub time: bool,
}

/// The actions one status message names: the node joins the orders of one request with ", "
/// (a stop is `paused, reset: state and time`); a stepping request is one action.
pub fn parse_message(message: &str) -> Vec<SimAction> {
    if let Some(steps) = parse_steps(message) {
        return vec![steps];
    }
    message
        .split(", ")
        .map(|part| match part {
            "paused" => SimAction::Pause,
            "playing" => SimAction::Play,
            "quitting" => SimAction::Quit,
            "reset: state and time" => SimAction::Reset {
                state: true,
                time: true,
            },
            "reset: state" => SimAction::Reset {
                state: true,
                time: false,
            },
            "reset: time" => SimAction::Reset {
                state: false,
                time: true,
            },
            "reset: nothing" => SimAction::Reset {
                state: false,
                time: false,
            },
            other => SimAction::Other {
                message: other.to_string(),
            },
        })
        .collect()
}

/// `StepSimulation: 1000 of 1000 steps taken, steps 1 to 1000` (with ` (cancelled)` after
/// `taken` when cancelled).
fn parse_steps(message: &str) -> Option<SimAction> {
    let (request, rest) = message.split_once(": ")?;
    if request != "StepSimulation" && request != "SimulateSteps" {
        return None;
    }
    let words: Vec<&str> = rest.split_whitespace().collect();
    let number = |i: usize| words.get(i)?.trim_end_matches(',').parse::<u64>().ok();
    let cancelled = words.get(5) == Some(&"(cancelled),");
    let at = if cancelled { 8 } else { 7 };
    if words.get(1) != Some(&"of") || words.get(at) != Some(&"to") {
        return None;
    }
    Some(SimAction::Steps {
        request: request.to_string(),
        taken: number(0)?,
        asked: number(2)?,
        first_step: number(at - 1)?,
        last_step: number(at + 1)?,
        cancelled,
    })
}

/// The events of one `/diagnostics` message (none when it is not simulation control's).
pub fn events_of(array: &DiagnosticArray, log_time_ns: u64) -> Vec<SimEvent> {
    let mut out = Vec::new();
    for status in &array.status {
        if !status.name.ends_with(STATUS_SUFFIX) {
            continue;
        }
        let value = |key: &str| {
            status
                .values
                .iter()
                .find(|kv| kv.key == key)
                .map(|kv| kv.value.as_str())
        };
        let Some(step) = value("step").and_then(|s| s.parse::<u64>().ok()) else {
            continue; // not an event this reader can place
        };
        let simulation_state = value("simulation_state").unwrap_or_default().to_string();
        for action in parse_message(&status.message) {
            out.push(SimEvent {
                step,
                simulation_state: simulation_state.clone(),
                log_time_s: log_time_ns as f64 * 1e-9,
                action,
            });
        }
    }
    out
}

/// `event` as the node publishes it on `/diagnostics` (the status of node `fqn`, stamped
/// `stamp`): what a replaying node announces, so its own recording marks the replayed resets.
pub fn to_diagnostics(
    fqn: &str,
    event: &SimEvent,
    stamp: ros2_client::builtin_interfaces::Time,
) -> DiagnosticArray {
    use crate::msgs::{DiagnosticStatus, Header, KeyValue};
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::OK,
            name: format!("{fqn}{STATUS_SUFFIX}"),
            message: event.action.to_string(),
            hardware_id: fqn.to_string(),
            values: vec![
                KeyValue {
                    key: "simulation_state".into(),
                    value: event.simulation_state.clone(),
                },
                KeyValue {
                    key: "step".into(),
                    value: event.step.to_string(),
                },
            ],
        }],
    }
}

/// Every simulation-control event of a recording, in the order recorded (empty when it has no
/// `/diagnostics` topic: a batch run, or a node that was not driven).
pub fn read(rec: &Recording) -> Result<Vec<SimEvent>, RecordError> {
    let Some(channel) = super::optional(rec.channel_by_topic("/diagnostics"))? else {
        return Ok(Vec::new());
    };
    if channel.schema_name != super::schema::DIAGNOSTIC_ARRAY.name {
        return Ok(Vec::new());
    }
    let arrays = rec.decode_channel::<DiagnosticArray>(channel.id)?;
    let mut events: Vec<SimEvent> = arrays
        .iter()
        .flat_map(|t| events_of(&t.message, t.log_time_ns))
        .collect();
    // In the order the loop applied them (the recorder may take a later message first only
    // if two came from different threads; the step is the node's own count).
    events.sort_by_key(|e| e.step);
    Ok(events)
}

/// The resets among `events`, in order.
pub fn resets(events: &[SimEvent]) -> Vec<SimReset> {
    events
        .iter()
        .filter_map(|e| match e.action {
            SimAction::Reset { state, time } if state || time => Some(SimReset {
                after_step: e.step,
                state,
                time,
            }),
            _ => None,
        })
        .collect()
}

/// For each message of `channel_id`, in file order, the `step` of the last state of
/// `state_channel_id` written before it (0 before the first state).
pub fn steps_taken_before(
    rec: &Recording,
    state_channel_id: u16,
    channel_id: u16,
) -> Result<Vec<u64>, RecordError> {
    let marks = rec.map_all_messages(|m| {
        Ok(if m.channel.id == state_channel_id {
            // The step follows the header (stamp, frame_id): decode the state.
            let s: crate::msgs::QuarterCarState = super::decode_cdr(&m.data)?;
            Some(Some(s.step))
        } else if m.channel.id == channel_id {
            Some(None)
        } else {
            None
        })
    })?;
    let mut last = 0;
    let mut out = Vec::new();
    for mark in marks.into_iter().flatten() {
        match mark {
            Some(step) => last = step,
            None => out.push(last),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_message_the_node_writes_parses_back_to_itself() {
        // The node's own wording (src/node/sim_control.rs, sim_services.rs).
        for message in [
            "paused",
            "playing",
            "quitting",
            "reset: state",
            "reset: time",
            "reset: state and time",
            "StepSimulation: 1000 of 1000 steps taken, steps 1 to 1000",
            "SimulateSteps: 13709 of 1000000 steps taken (cancelled), steps 3501 to 17209",
            "SimulateSteps: 0 of 5 steps taken (cancelled), steps 8 to 7",
        ] {
            let actions = parse_message(message);
            assert_eq!(actions.len(), 1, "{message}");
            assert!(!matches!(actions[0], SimAction::Other { .. }), "{message}");
            assert_eq!(actions[0].to_string(), message);
        }
        assert_eq!(
            parse_message(
                "SimulateSteps: 13709 of 1000000 steps taken (cancelled), steps 3501 to 17209"
            ),
            vec![SimAction::Steps {
                request: "SimulateSteps".into(),
                asked: 1_000_000,
                taken: 13709,
                first_step: 3501,
                last_step: 17209,
                cancelled: true
            }]
        );
    }

    #[test]
    fn a_stop_is_a_pause_and_a_reset() {
        assert_eq!(
            parse_message("paused, reset: state and time"),
            vec![
                SimAction::Pause,
                SimAction::Reset {
                    state: true,
                    time: true
                }
            ]
        );
    }

    #[test]
    fn an_unknown_message_is_kept_not_guessed() {
        assert_eq!(
            parse_message("rewound"),
            vec![SimAction::Other {
                message: "rewound".into()
            }]
        );
        // A steps message cut short is not read as steps.
        assert!(matches!(
            parse_message("StepSimulation: 10 of").as_slice(),
            [SimAction::Other { .. }]
        ));
    }
}
