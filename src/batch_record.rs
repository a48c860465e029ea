//! Recording batch runs (`simulate --out`, `replay --out`): the node's layout, with simulation
//! time from 0 as log and publish time, and the run's settings in the file (a SuspensionParams
//! message and a `quarter_car` metadata record), so the file alone says how it was made.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use ros2_client::builtin_interfaces::Time;
use serde_json::json;

use quarter_car::model::{Outputs, Params, SuspensionMode};
use quarter_car::msgs::{Header, QuarterCarState, SuspensionParams};
use quarter_car::record::{schema, ChannelId, Overwrite, Qos, RecordError, Recorder};
use quarter_car::sim::{self, SineRun, SineRunResult};

/// The node name batch recordings use for topics and frame ids, as the node's default.
pub const NODE_NAME: &str = "quarter_car";

/// A batch recording being written: states and the parameter set.
pub struct BatchWriter {
    recorder: Recorder,
    states: ChannelId,
    failed: Option<RecordError>,
    written: u64,
}

impl BatchWriter {
    /// Opens the file with its channels, the metadata and the parameter set, all flushed before
    /// any state.
    pub fn create(
        path: &Path,
        params: &Params,
        metadata: BTreeMap<String, String>,
        overwrite: Overwrite,
    ) -> Result<Self> {
        let mut recorder = Recorder::create(path, overwrite)?;
        let states = recorder.add_channel(
            &format!("/{NODE_NAME}/state"),
            &schema::QUARTER_CAR_STATE,
            Qos::DEFAULT,
        )?;
        let params_channel = recorder.add_channel(
            &format!("/{NODE_NAME}/suspension_params"),
            &schema::SUSPENSION_PARAMS,
            Qos::DEFAULT,
        )?;
        let mut metadata = metadata;
        metadata.insert("version".into(), env!("CARGO_PKG_VERSION").into());
        metadata.insert(
            "parameters".into(),
            crate::cli::params_json(params).to_string(),
        );
        recorder.write_metadata("quarter_car", metadata)?;
        let [m2, m1, ks, c, kw] = params.to_array();
        let set = SuspensionParams {
            sprung_mass: m2,
            unsprung_mass: m1,
            suspension_stiffness: ks,
            suspension_damping: c,
            tire_stiffness: kw,
        };
        recorder.write(params_channel, 0, 0, &set)?;
        recorder.flush()?;
        Ok(Self {
            recorder,
            states,
            failed: None,
            written: 0,
        })
    }

    /// Records state `step` at `t_s`; after a failed write, later ones are skipped and the error
    /// comes back from [`BatchWriter::finish`] or [`BatchWriter::check`].
    pub fn state(&mut self, step: u64, t_s: f64, out: &Outputs) {
        if self.failed.is_some() {
            return;
        }
        let t_ns = (t_s * 1e9).round() as u64;
        let state = QuarterCarState::from_outputs(
            Header::new(Time::from_nanos(t_ns as i64), NODE_NAME),
            step,
            out,
        );
        match self.recorder.write(self.states, t_ns, t_ns, &state) {
            Ok(()) => self.written += 1,
            Err(e) => self.failed = Some(e),
        }
    }

    /// The first write error, if any.
    pub fn check(&mut self) -> Result<()> {
        match self.failed.take() {
            Some(e) => Err(e).context("recording stopped"),
            None => Ok(()),
        }
    }

    /// Finishes the file and says so (an info line).
    pub fn finish(mut self) -> Result<()> {
        self.check()?;
        let summary = self.recorder.finish()?;
        log::info!(
            "recorded {} states to {}",
            self.written,
            summary.path.display()
        );
        Ok(())
    }
}

/// Runs the sweep one frequency after another, recording every state, and returns the results
/// as `sim::run_sweep` does.
pub fn record_sweep(
    path: &Path,
    params: &Params,
    mode: &SuspensionMode,
    template: &SineRun,
    frequencies_hz: &[f64],
    settle_option: &str,
    overwrite: Overwrite,
) -> Result<Vec<SineRunResult>> {
    let template = &sim::effective_run(params, mode, template)?;
    // Plan every run first, so the metadata (written before any state) names every segment.
    let mut segments = Vec::new();
    let mut first_step = 1u64;
    for &frequency_hz in frequencies_hz {
        let run = SineRun {
            frequency_hz,
            ..*template
        };
        let plan = sim::plan_sine(params, &run)?;
        segments.push(json!({
            "frequency_hz": frequency_hz,
            "first_step": first_step,
            "fit_first_step": first_step + plan.settle_steps,
            "last_step": first_step + plan.total_steps - 1,
        }));
        first_step += plan.total_steps;
    }
    let road = json!({
        "source": if frequencies_hz.len() == 1 { "sine" } else { "stepped_sine" },
        "amplitude_m": template.amplitude_m,
        "frequencies_hz": frequencies_hz,
        "each_from_rest": true,
        "settle": settle_option,
        "cycles": template.cycles,
    });
    let metadata = BTreeMap::from([
        ("command".to_string(), "simulate".to_string()),
        ("road".to_string(), road.to_string()),
        (
            "integrator".to_string(),
            template.integrator.name().to_string(),
        ),
        ("dt_s".to_string(), format!("{:e}", template.dt_s)),
        (
            "segments".to_string(),
            serde_json::Value::Array(segments).to_string(),
        ),
        (
            "suspension".to_string(),
            crate::cli_optimize::mode_json(mode).to_string(),
        ),
    ]);
    let mut writer = BatchWriter::create(path, params, metadata, overwrite)?;
    let mut results = Vec::with_capacity(frequencies_hz.len());
    let mut offset = 0u64;
    for &frequency_hz in frequencies_hz {
        let run = SineRun {
            frequency_hz,
            ..*template
        };
        let result = sim::run_sine_mode(params, mode, &run, |n, _t_s, out: &Outputs| {
            let step = offset + n;
            writer.state(step, step as f64 * run.dt_s, out);
        })?;
        writer.check()?;
        offset += result.steps;
        results.push(result);
    }
    writer.finish()?;
    Ok(results)
}
