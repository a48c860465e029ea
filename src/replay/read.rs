//! What a recording gives a replay ([`read`]): the road and its inputs, the parameter sets
//! and the damper, for a batch run, a road topic or a recording of the live node; and why a
//! recording gives none ([`ReadError`]).

use std::path::PathBuf;

use super::{sim_control, NodeRun, ReplayRoad};
use crate::model::{ModelError, Params, SuspensionMode, SUSPENSION_MODE};
use crate::record::dynamic::LayoutError;
use crate::record::metadata::{RoadReport, RunMetadata};
use crate::record::RecordError;
use crate::road::{RoadError, RoadSource};
use crate::sim::SineRun;

/// Why [`read`] cannot make a replay of a recording. Each case names the file (or the topic)
/// and what is missing or wrong there.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file cannot be read, or a record of it breaks its contract.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The first parameter set breaks the model's rules.
    #[error("{path}: the recorded parameter set is invalid: {error}")]
    StartSet {
        /// The file.
        path: PathBuf,
        /// The rule broken.
        error: ModelError,
    },
    /// A later parameter set breaks the model's rules.
    #[error("{path}: a recorded parameter set is invalid: {error}")]
    LaterSet {
        /// The file.
        path: PathBuf,
        /// The rule broken.
        error: ModelError,
    },
    /// A batch run without its step.
    #[error("{path}: no dt_s in its settings")]
    NoStep {
        /// The file.
        path: PathBuf,
    },
    /// A batch run without its road.
    #[error("{path}: no road in its settings")]
    NoRoad {
        /// The file.
        path: PathBuf,
    },
    /// A batch run of an ISO 8608 road, which replay does not repeat.
    #[error("{path}: an ISO 8608 run of simulate: replay repeats sine runs, road topics and node runs, not this (run simulate --road iso8608 again with the recorded settings: the road is seeded)")]
    Iso8608Run {
        /// The file.
        path: PathBuf,
    },
    /// A batch run of another road than sines.
    #[error("{path}: a {road} road in a simulate run: replay repeats its sine runs only")]
    NotSineRun {
        /// The file.
        path: PathBuf,
        /// The road's source, as the metadata names it.
        road: &'static str,
    },
    /// A batch run's settle that is neither seconds nor `auto`.
    #[error("{path}: the recorded settle {settle:?} is neither seconds nor auto")]
    Settle {
        /// The file.
        path: PathBuf,
        /// The settle as recorded.
        settle: String,
    },
    /// The road topic has no schema.
    #[error("{path}: topic {topic} has no schema")]
    NoSchema {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
    },
    /// The road topic is not ROS 2 CDR.
    #[error(
        "{path}: topic {topic} is {encoding}/{message_encoding}, not a ROS 2 (ros2msg, cdr) topic"
    )]
    NotRos2 {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Its schema encoding.
        encoding: String,
        /// Its message encoding.
        message_encoding: String,
    },
    /// The road topic's schema does not parse.
    #[error("{path}: schema {schema}: {error}")]
    Schema {
        /// The file.
        path: PathBuf,
        /// The schema's name.
        schema: String,
        /// Why.
        error: LayoutError,
    },
    /// The road field asked for is not a number of the road topic's messages.
    #[error("--road-field {field}: {schema} on {topic}: {error}")]
    RoadField {
        /// The field asked for.
        field: String,
        /// The schema's name.
        schema: String,
        /// The topic.
        topic: String,
        /// Why.
        error: LayoutError,
    },
    /// A road message whose field or stamp does not read.
    #[error("{topic}: {error}")]
    Message {
        /// The topic.
        topic: String,
        /// Why.
        error: LayoutError,
    },
    /// A road message's header stamp does not read.
    #[error(transparent)]
    Stamp(#[from] LayoutError),
    /// A node run's road settings break the road's rules.
    #[error("{path}: the recorded road settings: {error}")]
    Road {
        /// The file.
        path: PathBuf,
        /// The rule broken.
        error: RoadError,
    },
    /// A node run without states.
    #[error("{path}: no states to replay against")]
    NoStates {
        /// The file.
        path: PathBuf,
    },
    /// A node run's damper settings are not a damper.
    #[error("{path}: the recorded damper settings: {error}")]
    Damper {
        /// The file.
        path: PathBuf,
        /// Why.
        error: DamperError,
    },
}

/// Why a node run's start-up parameters select no damper.
#[derive(Debug, thiserror::Error)]
pub enum DamperError {
    /// `suspension_mode` is not text.
    #[error("{SUSPENSION_MODE} = {0:?} is not a word")]
    NotAWord(ros2_client::ParameterValue),
    /// A damper setting breaks the model's rules.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// `suspension_mode` is no mode.
    #[error("parameter {SUSPENSION_MODE} = {0:?} is invalid: it must be passive, skyhook, groundhook, active, semi_active or damper_in_loop")]
    UnknownMode(String),
}

/// What a recording gives a replay: the road, the first parameter set, and (for a recording of
/// the live node) every parameter the node started with.
#[derive(Debug, Clone)]
pub struct Recorded {
    /// The road, with the steps its inputs were taken at.
    pub road: ReplayRoad,
    /// Where the road came from, for the report.
    pub description: String,
    /// The first recorded parameter set (the paper's base case when the file has none).
    pub params: Params,
    /// How many parameter sets the file holds (the first and every change).
    pub param_sets: usize,
    /// A node recording's start-up parameters (every parameter the node had), by name.
    pub node_parameters: Option<std::collections::BTreeMap<String, ros2_client::ParameterValue>>,
}

/// Reads what to replay out of `rec`, the one place that does for batch and real-time replay:
/// this program's node or batch run settings when the file has them and no `road_topic` is
/// named, else the numeric `road_field` (default `displacement`) of `road_topic` (default: the
/// first RoadProfile topic). Errors name the file and what is missing or wrong.
pub fn read(
    rec: &crate::record::Recording,
    road_topic: Option<&str>,
    road_field: Option<&str>,
) -> Result<Recorded, ReadError> {
    use crate::record::dynamic::MessageLayout;
    use crate::sim::Settle;

    let path = || rec.path().to_path_buf();
    // The run settings count only when no road topic is named; then they must be readable.
    let meta = match road_topic {
        None => RunMetadata::of(rec)?,
        Some(_) => RunMetadata::default(),
    };
    let sets = crate::record::optional(rec.parameter_sets(None))?
        .map(|(_, s)| s)
        .unwrap_or_default();
    let params = match sets.first() {
        Some(t) => t.message.params().map_err(|error| ReadError::StartSet {
            path: path(),
            error,
        })?,
        None => Params::paper_base_case(),
    };
    let mut node_parameters = None;
    let (road, description) = if let Some(node) = &meta.node {
        let (road, description, parameters) = node_run(rec, node, &sets)?;
        node_parameters = Some(parameters);
        (road, description)
    } else if matches!(meta.command.as_deref(), Some("simulate" | "study")) {
        // A study's recordings are simulate's batch layout (all states or only fit windows).
        let dt_s = meta
            .dt_s
            .ok_or_else(|| ReadError::NoStep { path: path() })?;
        let sines = match &meta.road {
            Some(RoadReport::Sine(s) | RoadReport::SteppedSine(s)) => s,
            Some(RoadReport::Iso8608(_)) => return Err(ReadError::Iso8608Run { path: path() }),
            Some(other) => {
                return Err(ReadError::NotSineRun {
                    path: path(),
                    road: other.source(),
                })
            }
            None => return Err(ReadError::NoRoad { path: path() }),
        };
        let settle = match sines.settle.as_str() {
            "auto" => Settle::Auto,
            s => Settle::Seconds(s.parse().map_err(|_| ReadError::Settle {
                path: path(),
                settle: s.to_owned(),
            })?),
        };
        let template = SineRun {
            amplitude_m: sines.amplitude_m,
            frequency_hz: 1.0,
            dt_s,
            integrator: meta.integrator.unwrap_or_default(),
            settle,
            cycles: sines.cycles,
        };
        (
            ReplayRoad::BatchSine {
                template,
                frequencies_hz: sines.frequencies_hz.clone(),
                // None: passive, as before there was a choice.
                mode: meta.suspension.unwrap_or(SuspensionMode::Passive),
            },
            "the recorded run settings (quarter_car metadata)".to_string(),
        )
    } else {
        let channel = match road_topic {
            Some(topic) => rec.channel_by_topic(topic)?,
            None => rec.find_channel(crate::record::schema::ROAD_PROFILE.name, None)?,
        };
        let (schema_name, encoding, schema_data) =
            rec.schema_of(channel.id)
                .ok_or_else(|| ReadError::NoSchema {
                    path: path(),
                    topic: channel.topic.clone(),
                })?;
        if encoding != "ros2msg" || channel.message_encoding != "cdr" {
            return Err(ReadError::NotRos2 {
                path: path(),
                topic: channel.topic.clone(),
                encoding,
                message_encoding: channel.message_encoding.clone(),
            });
        }
        let layout = MessageLayout::parse(&schema_name, &String::from_utf8_lossy(&schema_data))
            .map_err(|error| ReadError::Schema {
                path: path(),
                schema: schema_name.clone(),
                error,
            })?;
        let field = road_field.unwrap_or("displacement");
        layout
            .check_numeric(field)
            .map_err(|error| ReadError::RoadField {
                field: field.to_owned(),
                schema: schema_name.clone(),
                topic: channel.topic.clone(),
                error,
            })?;
        let mut samples = Vec::new();
        for (log_ns, _, data) in rec.raw_messages(channel.id)? {
            let r_m = layout
                .read_f64(&data, field)
                .map_err(|error| ReadError::Message {
                    topic: channel.topic.clone(),
                    error,
                })?;
            let t_ns = if layout.has_header() {
                // A stamp that does not read says only why (the header is the schema's own).
                let sec = layout.read_f64(&data, "header.stamp.sec")?;
                let nsec = layout.read_f64(&data, "header.stamp.nanosec")?;
                sec as i64 * 1_000_000_000 + nsec as i64
            } else {
                log_ns as i64
            };
            samples.push((t_ns, r_m));
        }
        let t0 = samples.first().map(|s| s.0).unwrap_or(0);
        let samples: Vec<(f64, f64)> = samples
            .iter()
            .map(|&(t, r)| ((t - t0) as f64 * 1e-9, r))
            .collect();
        (
            ReplayRoad::Samples(samples),
            format!("{} ({schema_name}, field {field})", channel.topic),
        )
    };
    Ok(Recorded {
        road,
        description,
        params,
        param_sets: sets.len(),
        node_parameters,
    })
}

/// The damper a node recording's start-up parameters select (those not given keep their
/// defaults; a double may be given as an integer).
fn recorded_damper(
    parameters: &std::collections::BTreeMap<String, ros2_client::ParameterValue>,
) -> Result<SuspensionMode, DamperError> {
    use ros2_client::ParameterValue;
    let word = match parameters.get(SUSPENSION_MODE) {
        Some(ParameterValue::String(s)) => s.as_str(),
        None => "passive",
        Some(other) => return Err(DamperError::NotAWord(other.clone())),
    };
    let value = |name: &str| match parameters.get(name) {
        Some(ParameterValue::Double(d)) => Some(*d),
        Some(ParameterValue::Integer(i)) => Some(*i as f64),
        Some(_) => Some(f64::NAN),
        None => None,
    };
    crate::model::damper_mode(word, value)?.ok_or_else(|| DamperError::UnknownMode(word.to_owned()))
}

/// The live node's run, as its recording tells it: road source and step from the metadata,
/// road samples and parameter sets with the times the loop took them in, and the start-up
/// parameters.
fn node_run(
    rec: &crate::record::Recording,
    meta: &crate::record::metadata::NodeRun,
    sets: &[crate::record::Timed<crate::msgs::SuspensionParams>],
) -> Result<
    (
        ReplayRoad,
        String,
        std::collections::BTreeMap<String, ros2_client::ParameterValue>,
    ),
    ReadError,
> {
    use ros2_client::ParameterValue;
    use serde_json::Value;
    let path = || rec.path().to_path_buf();
    let (period_ns, parameters) = (meta.period_ns, &meta.parameters);
    let to_value = |v: &Value| -> Option<ParameterValue> {
        Some(match v {
            Value::Bool(b) => ParameterValue::Boolean(*b),
            Value::Number(n) if n.is_f64() => ParameterValue::Double(n.as_f64()?),
            Value::Number(n) => ParameterValue::Integer(n.as_i64()?),
            Value::String(s) => ParameterValue::String(s.clone()),
            Value::Array(a) if a.iter().all(|x| x.is_f64()) && !a.is_empty() => {
                ParameterValue::DoubleArray(a.iter().filter_map(Value::as_f64).collect())
            }
            Value::Array(a) if a.iter().all(Value::is_i64) && !a.is_empty() => {
                ParameterValue::IntegerArray(a.iter().filter_map(Value::as_i64).collect())
            }
            Value::Array(a) if a.iter().all(Value::is_boolean) && !a.is_empty() => {
                ParameterValue::BooleanArray(a.iter().filter_map(Value::as_bool).collect())
            }
            Value::Array(a) => ParameterValue::StringArray(
                a.iter()
                    .filter_map(|x| x.as_str().map(String::from))
                    .collect(),
            ),
            Value::Null | Value::Object(_) => return None,
        })
    };
    let map: std::collections::BTreeMap<String, ParameterValue> = parameters
        .iter()
        .filter_map(|(k, v)| to_value(v).map(|v| (k.clone(), v)))
        .collect();
    let road = RoadSource::from_parameters(|name| {
        map.get(name).and_then(crate::param_value::road_setting)
    })
    .map_err(|error| ReadError::Road {
        path: path(),
        error,
    })?;
    let (state_channel, states) = rec.states(None)?;
    let (Some(&first_step), Some(&first_stamp), Some(&last_step)) = (
        states.step.first(),
        states.stamp_ns.first(),
        states.step.last(),
    ) else {
        return Err(ReadError::NoStates { path: path() });
    };
    let t0_ns = first_stamp - first_step as i64 * period_ns as i64;
    let lock_step = meta.clock == "lockstep";
    let samples: Vec<(i64, i64, f64)> = if lock_step {
        states
            .stamp_ns
            .iter()
            .zip(&states.road_displacement_m)
            .map(|(&t, &r)| (t, t, r))
            .collect()
    } else {
        let samples = crate::record::optional(rec.road_samples(None))?
            .map(|(_, s)| s)
            .unwrap_or_default();
        samples
            .iter()
            .map(|t| {
                (
                    t.log_time_ns as i64,
                    t.publish_time_ns as i64,
                    t.message.displacement,
                )
            })
            .collect()
    };
    let mut param_changes = Vec::new();
    for t in sets.iter().skip(1) {
        let set = t.message.params().map_err(|error| ReadError::LaterSet {
            path: path(),
            error,
        })?;
        param_changes.push((t.log_time_ns as i64, set));
    }
    let commands = crate::record::closed_loop::ClosedLoopRecording::read(rec)?
        .unwrap_or_default()
        .commands;
    // Every change of damper, open or closed loop, at the step its record says.
    let (modes, modes_with_settings) = crate::record::closed_loop::read_modes(rec)?;
    let mode_changes = modes.iter().skip(1).copied().collect();
    // Road settings changed at run time are not replayed: say so.
    if let Ok(channel) = rec.channel_by_topic("/parameter_events") {
        let events =
            rec.decode_channel::<ros2_client::parameters::raw::ParameterEvent>(channel.id)?;
        // The damper's changes are replayed when the recording says each one's step and
        // settings (its `suspension_mode` records).
        let not_replayed = |name: &str| {
            name.starts_with("road_")
                || (crate::model::is_damper_parameter(name) && !modes_with_settings)
        };
        if let Some(e) = events.iter().find(|e| {
            e.message
                .changed_parameters
                .iter()
                .any(|p| not_replayed(&p.name))
        }) {
            log::warn!(
                "{}: the road or damper settings changed at {:.3} s; the replay uses the settings of the start throughout",
                rec.path().display(),
                (e.log_time_ns as i64 - t0_ns) as f64 * 1e-9
            );
        }
    }
    let command_timeout_ns = match map.get(crate::model::COMMAND_TIMEOUT) {
        Some(ParameterValue::Double(t)) => (t * 1e9) as i64,
        _ => (crate::model::COMMAND_TIMEOUT_DEFAULT_S * 1e9) as i64,
    };
    let kind = road.kind();
    let mode = recorded_damper(&map).map_err(|error| ReadError::Damper {
        path: path(),
        error,
    })?;
    let mut run = NodeRun {
        road,
        t0_ns,
        period_ns,
        steps: last_step,
        samples,
        param_changes,
        mode,
        commands,
        mode_changes,
        command_timeout_ns,
        timeout_changes: crate::record::closed_loop::read_timeouts(rec)?,
        resets: Vec::new(),
    };
    sim_control::place(rec, &mut run, &state_channel, &states, lock_step)?;
    let description = format!(
        "the node's run (road {kind:?}, clock {}, period {period_ns} ns)",
        meta.clock
    );
    Ok((
        if lock_step {
            ReplayRoad::LockStep(run)
        } else {
            ReplayRoad::Node(run)
        },
        description,
        map,
    ))
}
