//! The analysis input gathered from a recording: its states, parameter sets and hints.

use super::*;

/// The chirp sweep law of a recorded name (`linear`; anything else: logarithmic, the default).
pub(super) fn sweep_of(name: &str) -> crate::road::Sweep {
    if name == "linear" {
        crate::road::Sweep::Linear
    } else {
        crate::road::Sweep::Logarithmic
    }
}

pub(super) fn f64_list(value: Option<&Value>) -> Vec<f64> {
    match value {
        Some(Value::Array(a)) => a.iter().filter_map(Value::as_f64).collect(),
        Some(v) => v.as_f64().into_iter().collect(),
        None => Vec::new(),
    }
}

/// Gathers the analysis input from a recording: the states of `topic` (the first
/// QuarterCarState topic when None), the parameter sets (the SuspensionParams topic, else the
/// metadata), and the metadata's hints.
pub fn load(
    recording: &Recording,
    topic: Option<&str>,
) -> Result<Input, crate::record::RecordError> {
    let (channel, series) = recording.states(topic)?;
    if series.is_empty() {
        return Err(crate::record::RecordError::invalid(
            recording.path(),
            crate::record::Unusable::NoStates {
                topic: channel.topic.clone(),
                schema: channel.schema_name.clone(),
            },
        ));
    }
    let mut notes = Vec::new();
    // The metadata only hints: a file whose metadata breaks the contract is still analysed.
    let meta = RunMetadata::of(recording).unwrap_or_else(|e| {
        notes.push(format!("the recording's metadata was ignored: {e}"));
        RunMetadata::default()
    });
    let meta_params = meta.parameters;
    let mut hints = Hints::default();
    if let Some(road) = &meta.road {
        hints.road_source = Some(road.source().to_string());
        match road {
            RoadReport::Sine(s) | RoadReport::SteppedSine(s) => {
                hints.frequencies_hz = s.frequencies_hz.clone();
                hints.sweep_frequencies_hz = s.frequencies_hz.clone();
            }
            RoadReport::Chirp(c) => {
                hints.chirp = crate::road::Chirp::new(
                    c.start_frequency_hz,
                    c.end_frequency_hz,
                    c.duration_s,
                    c.amplitude_m,
                    sweep_of(&c.sweep),
                )
                .ok();
            }
            RoadReport::Iso8608(i) => hints.band_hz = Some((i.band_hz[0], i.band_hz[1])),
        }
    }
    // The node's run: its ROS road parameters.
    if let Some(p) = meta.node.as_ref().map(|n| &n.parameters) {
        if hints.road_source.is_none() {
            hints.road_source = p
                .get("road_source")
                .and_then(Value::as_str)
                .map(String::from);
        }
        if hints.road_source.as_deref() == Some("sweep") && hints.sweep_frequencies_hz.is_empty() {
            hints.sweep_frequencies_hz = f64_list(p.get("road_sweep_frequencies"));
        }
        hints
            .frequencies_hz
            .extend(f64_list(p.get("road_sweep_frequencies")));
        hints
            .frequencies_hz
            .extend(f64_list(p.get("road_frequency")));
        let g = |k: &str| p.get(k).and_then(Value::as_f64);
        if hints.road_source.as_deref() == Some("chirp") && hints.chirp.is_none() {
            if let (Some(f0), Some(f1), Some(d)) = (
                g("road_chirp_start_frequency"),
                g("road_chirp_end_frequency"),
                g("road_chirp_duration"),
            ) {
                let sweep = sweep_of(
                    p.get("road_chirp_sweep")
                        .and_then(Value::as_str)
                        .unwrap_or(""),
                );
                hints.chirp = crate::road::Chirp::new(f0, f1, d, 1.0, sweep).ok();
            }
        }
        if hints.road_source.as_deref() == Some("iso8608") && hints.band_hz.is_none() {
            if let Some(v) = g("road_vehicle_speed") {
                hints.band_hz = Some((
                    crate::road::ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M * v,
                    crate::road::ISO8608_MAX_SPATIAL_FREQUENCY_CYCLES_PER_M * v,
                ));
            }
        }
    }
    hints.recorded_windows = meta.recorded_windows.clone();
    hints.segments = meta
        .segments
        .iter()
        .map(|s| SegmentHint {
            frequency_hz: s.frequency_hz,
            first_step: s.first_step,
            fit_first_step: s.fit_first_step,
            last_step: s.last_step,
        })
        .collect();
    // Parameter sets: from the topic next to the states (same node prefix), else any.
    let prefix = channel
        .topic
        .rsplit_once('/')
        .map(|(p, _)| p.to_string())
        .unwrap_or_default();
    let params_topic = format!("{prefix}/suspension_params");
    let sets = crate::record::optional(
        recording
            .parameter_sets(Some(&params_topic))
            .or_else(|_| recording.parameter_sets(None)),
    )?;
    let mut params = Vec::new();
    hints.sim = crate::analysis::sim_segments::SimCuts::read(recording)?;
    match sets {
        Some((params_channel, sets)) if !sets.is_empty() => {
            // Stamps that jump (simulation control) do not tell the step: the file order does.
            let by_order = if hints.sim.time_breaks.is_empty() {
                None
            } else {
                Some(crate::analysis::sim_segments::param_steps(
                    recording,
                    &channel,
                    &params_channel,
                )?)
            };
            for (k, timed) in sets.iter().enumerate() {
                match timed.message.params() {
                    Ok(p) => {
                        // The step in force from: the first state stamped at or after the set.
                        let t_s = timed.log_time_ns as f64 * 1e-9;
                        let index = match by_order.as_ref().and_then(|o| o.get(k)) {
                            Some(&from) => series.step.partition_point(|&x| x < from),
                            None => series.stamp_s.partition_point(|&x| x < t_s - 1e-12),
                        };
                        let step = series.step.get(index).copied().unwrap_or(u64::MAX);
                        let step = if params.is_empty() && index == 0 {
                            0
                        } else {
                            step
                        };
                        params.push((step, p));
                    }
                    Err(e) => notes.push(format!(
                        "a recorded parameter set is invalid and was ignored: {e}"
                    )),
                }
            }
            if let (Some(first), Some(meta)) = (params.first(), meta_params) {
                if first.0 > 0 {
                    // States before the first set: the metadata's parameters.
                    params.insert(0, (0, meta));
                }
            }
        }
        _ => {
            if let Some(p) = meta_params {
                notes.push(
                    "no SuspensionParams topic: the parameters come from the recording's metadata"
                        .into(),
                );
                params.push((0, p));
            }
        }
    }
    if let Some(road_source) = &hints.road_source {
        if road_source == "topic"
            && crate::record::optional(recording.road_samples(None))?
                .is_none_or(|(_, r)| r.is_empty())
        {
            notes.push("the road came from the road_profile topic, which is not in the recording: the road is taken from the states' road_displacement".into());
        }
    }
    Ok(Input {
        series,
        params,
        hints,
        notes,
    })
}
