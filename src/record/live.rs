//! The node's recording: what the node hands over (plain data, no allocation on the loop
//! thread) and how it is written. The node owns the thread and the bounded queue that feed
//! [`LiveRecording::write`]; this module owns the file.
//!
//! Topics, resolved by the node (INTERFACE.md): `<node>/state`, `<node>/road_profile`,
//! `<node>/suspension_params`, `<node>/actuator_command`, `/parameter_events`, `/diagnostics`. A SuspensionParams message is
//! written for the initial set and for every change.
//!
//! Disk full or any other write error: said once (the returned error of the first failing
//! write), then every later item is counted as dropped and nothing else is attempted, so the
//! node keeps running and the file up to the last flushed chunk stays readable by streaming
//! readers and `quarter-car recover`. The summary then counts the states really in the file
//! (read back as `recover` reads it), not those handed to the writer: a chunk still in memory
//! when the disk filled is not in the file.

use std::collections::BTreeMap;
use std::path::Path;

use ros2_client::builtin_interfaces::Time;
use ros2_client::parameters::raw::ParameterEvent;

use super::schema;
use super::{ChannelId, Overwrite, Qos, RecordError, Recorder, RecordingSummary};
use crate::model::Outputs;
use crate::msgs::{
    ActuatorCommand, DiagnosticArray, Header, QuarterCarState, RoadProfile, SuspensionParams,
};

/// One thing to record. Times in ns of ROS time (the node's clock: system or /clock, or
/// simulation time in batch and lock-step runs).
#[derive(Debug, Clone)]
pub enum RecordItem {
    /// A published state.
    State {
        /// The step number.
        step: u64,
        /// The state's stamp [ns].
        stamp_ns: u64,
        /// The model outputs.
        outputs: Outputs,
    },
    /// A road sample as the loop applied it.
    Road {
        /// When the loop took it in (the stamp of the step that first used it) [ns].
        taken_ns: u64,
        /// The sample's own stamp [ns].
        stamp_ns: u64,
        /// r [m].
        displacement_m: f64,
    },
    /// A parameter set that took effect.
    Params {
        /// When it took effect [ns].
        stamp_ns: u64,
        /// The five values, in the order of [`crate::model::PARAM_NAMES`].
        values: [f64; 5],
    },
    /// An actuator command the loop took in (INTERFACE.md "Closing the loop"). Written on
    /// `<node>/actuator_command` with log_time the stamp of the latest state when it was taken
    /// (so it applies from the step after that state on) and publish_time its own stamp; its
    /// frame_id is not kept.
    Command {
        /// The stamp of the latest state computed when it was taken [ns].
        taken_ns: u64,
        /// The command's stamp [ns].
        stamp_ns: i64,
        /// The step of the state it answers.
        step: u64,
        /// Force [N].
        force_n: f64,
        /// Damping [N s/m].
        damping_n_s_per_m: f64,
    },
    /// The damper from a step on (at the start and after each change of mode or settings): a
    /// `suspension_mode` metadata record with `mode`, `from_step`, `stamp_ns` and the damper's
    /// settings by parameter name (`min_damping`, ...).
    Mode {
        /// The stamp of the latest state before the switch [ns].
        stamp_ns: u64,
        /// The first step run in this mode.
        from_step: u64,
        /// The damper (its `suspension_mode` word and settings are written).
        mode: crate::model::SuspensionMode,
    },
    /// A run-time change of `command_timeout`, as the loop took it: a `command_timeout`
    /// metadata record ([`super::closed_loop::TIMEOUT_RECORD`]).
    CommandTimeout {
        /// The stamp of the latest state before it [ns].
        stamp_ns: u64,
        /// The first step run with it.
        from_step: u64,
        /// The timeout [ns].
        timeout_ns: i64,
    },
    /// A message the node published on /parameter_events.
    ParameterEvent {
        /// When it was published [ns].
        stamp_ns: u64,
        /// The event.
        event: ParameterEvent,
    },
    /// A message the node published on /diagnostics.
    Diagnostics {
        /// When it was published [ns].
        stamp_ns: u64,
        /// The array.
        array: DiagnosticArray,
    },
}

/// Resolved topic names of a node's recording.
#[derive(Debug, Clone)]
pub struct LiveTopics {
    /// The node's name, also the states' frame_id.
    pub node_name: String,
    /// State topic, e.g. `/quarter_car/state`.
    pub state: String,
    /// Road topic, e.g. `/quarter_car/road_profile`.
    pub road_profile: String,
    /// Parameter set topic, e.g. `/quarter_car/suspension_params`.
    pub suspension_params: String,
    /// Actuator command topic, e.g. `/quarter_car/actuator_command`.
    pub actuator_command: String,
}

impl LiveTopics {
    /// The topics of a node with this fully qualified name, e.g. `/quarter_car` or `/car1/qc`.
    pub fn for_node(fully_qualified_name: &str) -> Self {
        let node_name = fully_qualified_name
            .rsplit('/')
            .next()
            .unwrap_or(fully_qualified_name)
            .to_string();
        Self {
            node_name,
            state: format!("{fully_qualified_name}/state"),
            road_profile: format!("{fully_qualified_name}/road_profile"),
            suspension_params: format!("{fully_qualified_name}/suspension_params"),
            actuator_command: format!("{fully_qualified_name}/actuator_command"),
        }
    }
}

/// How a recording went.
#[derive(Debug)]
pub struct LiveSummary {
    /// The finished file's summary (None if it could not be finished).
    pub recording: Option<RecordingSummary>,
    /// Items written.
    pub written: u64,
    /// States in the file: all handed over when it finished, else those `recover` gets back.
    pub states_written: u64,
    /// States handed over that are not in the file (lost with the failed write, or after it).
    pub states_lost: u64,
    /// Items not written because an earlier write failed.
    pub dropped_after_error: u64,
    /// The first error, if any.
    pub first_error: Option<RecordError>,
}

/// An open node recording.
pub struct LiveRecording {
    recorder: Option<Recorder>,
    path: std::path::PathBuf,
    state_topic: String,
    frame_id: String,
    state: ChannelId,
    road: ChannelId,
    params: ChannelId,
    commands: ChannelId,
    events: ChannelId,
    diagnostics: ChannelId,
    written: u64,
    states_written: u64,
    /// States given to [`Self::write`], written or not.
    states_handed_over: u64,
    dropped_after_error: u64,
    first_error: Option<RecordError>,
}

impl LiveRecording {
    /// Creates the file and its channels, with `metadata` (say, the node's command line and
    /// start parameters) in a `quarter_car` metadata record, all flushed to disk before the first
    /// sample. Fails before anything runs if the path cannot be written.
    pub fn create(
        path: &Path,
        topics: &LiveTopics,
        metadata: BTreeMap<String, String>,
        overwrite: Overwrite,
    ) -> Result<Self, RecordError> {
        let mut recorder = Recorder::create(path, overwrite)?;
        let state =
            recorder.add_channel(&topics.state, &schema::QUARTER_CAR_STATE, Qos::DEFAULT)?;
        let road =
            recorder.add_channel(&topics.road_profile, &schema::ROAD_PROFILE, Qos::DEFAULT)?;
        let params = recorder.add_channel(
            &topics.suspension_params,
            &schema::SUSPENSION_PARAMS,
            Qos::DEFAULT,
        )?;
        let commands = recorder.add_channel(
            &topics.actuator_command,
            &schema::ACTUATOR_COMMAND,
            Qos::DEFAULT,
        )?;
        let events = recorder.add_channel(
            "/parameter_events",
            &schema::PARAMETER_EVENT,
            Qos {
                depth: 1000,
                reliable: true,
                transient_local: false,
            },
        )?;
        let diagnostics =
            recorder.add_channel("/diagnostics", &schema::DIAGNOSTIC_ARRAY, Qos::DEFAULT)?;
        recorder.write_metadata("quarter_car", metadata)?;
        recorder.flush()?;
        Ok(Self {
            recorder: Some(recorder),
            path: path.to_path_buf(),
            state_topic: topics.state.clone(),
            frame_id: topics.node_name.clone(),
            state,
            road,
            params,
            commands,
            events,
            diagnostics,
            written: 0,
            states_written: 0,
            states_handed_over: 0,
            dropped_after_error: 0,
            first_error: None,
        })
    }

    /// Writes one item. Returns the error the first time a write fails (to be reported once;
    /// [`LiveSummary::first_error`] keeps it); from then on items are counted as dropped and
    /// `Ok` is returned.
    pub fn write(&mut self, item: &RecordItem) -> Result<(), &RecordError> {
        let Some(recorder) = self
            .recorder
            .as_mut()
            .filter(|_| self.first_error.is_none())
        else {
            self.dropped_after_error += 1;
            self.states_handed_over += matches!(item, RecordItem::State { .. }) as u64;
            return Ok(());
        };
        let stamp = |ns: u64| Time::from_nanos(ns as i64);
        let result = match item {
            RecordItem::State {
                step,
                stamp_ns,
                outputs,
            } => {
                let msg = QuarterCarState::from_outputs(
                    Header::new(stamp(*stamp_ns), &self.frame_id),
                    *step,
                    outputs,
                );
                recorder.write(self.state, *stamp_ns, *stamp_ns, &msg)
            }
            RecordItem::Road {
                taken_ns,
                stamp_ns,
                displacement_m,
            } => {
                let msg = RoadProfile {
                    header: Header::new(stamp(*stamp_ns), ""),
                    displacement: *displacement_m,
                };
                recorder.write(self.road, *taken_ns, *stamp_ns, &msg)
            }
            RecordItem::Params { stamp_ns, values } => {
                let [m2, m1, ks, c, kw] = *values;
                let msg = SuspensionParams {
                    sprung_mass: m2,
                    unsprung_mass: m1,
                    suspension_stiffness: ks,
                    suspension_damping: c,
                    tire_stiffness: kw,
                };
                recorder.write(self.params, *stamp_ns, *stamp_ns, &msg)
            }
            RecordItem::Command {
                taken_ns,
                stamp_ns,
                step,
                force_n,
                damping_n_s_per_m,
            } => {
                let msg = ActuatorCommand {
                    header: Header::new(Time::from_nanos(*stamp_ns), ""),
                    step: *step,
                    force: *force_n,
                    damping: *damping_n_s_per_m,
                };
                recorder.write(self.commands, *taken_ns, (*stamp_ns).max(0) as u64, &msg)
            }
            RecordItem::Mode {
                stamp_ns,
                from_step,
                mode,
            } => recorder.write_metadata(
                super::closed_loop::MODE_RECORD,
                super::closed_loop::mode_record(mode, *from_step, *stamp_ns),
            ),
            RecordItem::CommandTimeout {
                stamp_ns,
                from_step,
                timeout_ns,
            } => recorder.write_metadata(
                super::closed_loop::TIMEOUT_RECORD,
                super::closed_loop::timeout_record(*from_step, *stamp_ns, *timeout_ns),
            ),
            RecordItem::ParameterEvent { stamp_ns, event } => {
                recorder.write(self.events, *stamp_ns, *stamp_ns, event)
            }
            RecordItem::Diagnostics { stamp_ns, array } => {
                recorder.write(self.diagnostics, *stamp_ns, *stamp_ns, array)
            }
        };
        match result {
            Ok(()) => {
                self.written += 1;
                if matches!(item, RecordItem::State { .. }) {
                    self.states_written += 1;
                    self.states_handed_over += 1;
                }
                Ok(())
            }
            Err(e) => {
                self.dropped_after_error += 1;
                self.states_handed_over += matches!(item, RecordItem::State { .. }) as u64;
                Err(self.first_error.insert(e))
            }
        }
    }

    /// States written so far.
    pub fn states_written(&self) -> u64 {
        self.states_written
    }

    /// Finishes the file (summary, indexes, statistics, rosbag2 metadata) and says how it went.
    pub fn finish(mut self) -> LiveSummary {
        let recording = match self.recorder.take().map(Recorder::finish) {
            Some(Ok(summary)) => Some(summary),
            Some(Err(e)) => {
                self.first_error.get_or_insert(e);
                None
            }
            None => None,
        };
        // After a failure, what is in the file is what reads back.
        let states_written = if self.first_error.is_some() {
            super::recoverable(&self.path)
                .ok()
                .and_then(|r| r.messages_per_topic.get(&self.state_topic).copied())
                .unwrap_or(0)
        } else {
            self.states_written
        };
        LiveSummary {
            recording,
            written: self.written,
            states_written,
            states_lost: self.states_handed_over.saturating_sub(states_written),
            dropped_after_error: self.dropped_after_error,
            first_error: self.first_error,
        }
    }
}
