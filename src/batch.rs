//! Batch runs recorded (`simulate --out`, `simulate-road`, `replay --out`, the study): the
//! node's layout, with simulation time from 0 as log and publish time, and the run's settings in
//! the file (a SuspensionParams message and a `quarter_car` metadata record), so the file alone
//! says how it was made. The runs themselves are [`crate::sim`]'s; this only writes them.

use std::path::Path;

use ros2_client::builtin_interfaces::Time;

use crate::model::{Outputs, Params, SuspensionMode};
use crate::msgs::{Header, QuarterCarState, SuspensionParams};
use crate::record::metadata::{self, RoadReport, RunMetadata, Segment, SineRoad};
use crate::record::{schema, ChannelId, Overwrite, Qos, RecordError, Recorder};
use crate::sim::{self, SimError, SineRun, SineRunResult};

/// What can go wrong recording a batch run.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// The run's settings are invalid.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Writing the file failed.
    #[error(transparent)]
    Record(#[from] RecordError),
}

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
    /// Opens the file with its channels, the metadata (to which this adds the version and the
    /// parameter set) and the parameter set, all flushed before any state.
    pub fn create(
        path: &Path,
        params: &Params,
        metadata: RunMetadata,
        overwrite: Overwrite,
    ) -> Result<Self, RecordError> {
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
        let metadata = RunMetadata {
            version: Some(env!("CARGO_PKG_VERSION").into()),
            parameters: Some(*params),
            ..metadata
        };
        recorder.write_metadata(metadata::NAME, metadata.to_map())?;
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
    pub fn check(&mut self) -> Result<(), RecordError> {
        match self.failed.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Finishes the file and says so (an info line).
    pub fn finish(mut self) -> Result<(), RecordError> {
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

/// The file a batch run records to, and whether an existing one may be replaced.
#[derive(Debug, Clone, Copy)]
pub struct OutFile<'a> {
    /// The MCAP file to write.
    pub path: &'a Path,
    /// Whether an existing file is replaced or refused.
    pub overwrite: Overwrite,
}

/// Which states a batch recording keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kept {
    /// Every state the run makes.
    All,
    /// Only each segment's fit window `[fit_first_step - 1, last_step + 1]` (the states either
    /// side of the fit make the road's zero crossings it starts and ends at, so a reader finds
    /// the same window as in the full file), and with `startup` also the start-up from rest up to the last step at which
    /// |sprung-mass acceleration| or |suspension travel| reached a new largest value, so the
    /// file holds the run's largest values. The metadata lists the windows
    /// ([`RunMetadata::recorded_windows`]).
    FitWindows {
        /// Keep the start-up transient's largest values too.
        startup: bool,
    },
}

/// The last step (counted from 1) of `run` from rest at which |y2''| or |y2 - y1| reaches a
/// new largest value: the states after it change neither largest value.
fn last_new_largest_step(
    params: &Params,
    mode: &SuspensionMode,
    run: &SineRun,
) -> Result<u64, SimError> {
    let (mut acceleration, mut travel, mut last) = (0.0f64, 0.0f64, 1u64);
    sim::run_sine(params, mode, run, |n, _t_s, out: &Outputs| {
        let (a, x) = (
            out.sprung_acceleration_m_per_s2.abs(),
            out.suspension_travel_m.abs(),
        );
        if a > acceleration || x > travel {
            acceleration = acceleration.max(a);
            travel = travel.max(x);
            last = n;
        }
    })?;
    Ok(last)
}

/// The windows of steps `kept` keeps of `segments`, merged where they touch.
fn kept_windows(
    params: &Params,
    mode: &SuspensionMode,
    template: &SineRun,
    segments: &[Segment],
    kept: Kept,
) -> Result<Vec<[u64; 2]>, SimError> {
    let Kept::FitWindows { startup } = kept else {
        return Ok(Vec::new());
    };
    let mut windows: Vec<[u64; 2]> = Vec::new();
    for seg in segments {
        let mut push = |w: [u64; 2]| match windows.last_mut() {
            Some(last) if w[0] <= last[1] + 1 => last[1] = last[1].max(w[1]),
            _ => windows.push(w),
        };
        if startup {
            let run = SineRun {
                frequency_hz: seg.frequency_hz,
                ..*template
            };
            let n = last_new_largest_step(params, mode, &run)?;
            push([seg.first_step, seg.first_step + n - 1]);
        }
        // Through the next segment's first state: with the window's last one it makes the road's
        // last zero crossing, as in the full file.
        let run_last_step = segments.last().map_or(seg.last_step, |s| s.last_step);
        push([
            seg.fit_first_step.saturating_sub(1).max(seg.first_step),
            (seg.last_step + 1).min(run_last_step),
        ]);
    }
    Ok(windows)
}

/// Runs the sweep one frequency after another, each from rest, recording the states `kept`
/// says (every one: [`Kept::All`]) with steps counted on, and returns the results as
/// [`sim::run_sweep`] does. `command` names the run in the metadata; `settle_option` is the
/// settle time as the user gave it (seconds or `auto`).
#[allow(clippy::too_many_arguments)]
pub fn record_sweep(
    out: OutFile,
    command: &str,
    params: &Params,
    mode: &SuspensionMode,
    template: &SineRun,
    frequencies_hz: &[f64],
    settle_option: &str,
    kept: Kept,
) -> Result<Vec<SineRunResult>, BatchError> {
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
        segments.push(Segment {
            frequency_hz,
            first_step,
            fit_first_step: first_step + plan.settle_steps,
            last_step: first_step + plan.total_steps - 1,
        });
        first_step += plan.total_steps;
    }
    let sines = SineRoad {
        amplitude_m: template.amplitude_m,
        frequencies_hz: frequencies_hz.to_vec(),
        each_from_rest: true,
        settle: settle_option.to_string(),
        cycles: template.cycles,
    };
    let windows = kept_windows(params, mode, template, &segments, kept)?;
    let metadata = RunMetadata {
        command: Some(command.into()),
        road: Some(if frequencies_hz.len() == 1 {
            RoadReport::Sine(sines)
        } else {
            RoadReport::SteppedSine(sines)
        }),
        integrator: Some(template.integrator),
        dt_s: Some(template.dt_s),
        segments,
        suspension: Some(*mode),
        recorded_windows: windows.clone(),
        ..RunMetadata::default()
    };
    let mut writer = BatchWriter::create(out.path, params, metadata, out.overwrite)?;
    let mut results = Vec::with_capacity(frequencies_hz.len());
    let mut offset = 0u64;
    // The window the next kept state falls in (windows in step order).
    let mut window = 0usize;
    for &frequency_hz in frequencies_hz {
        let run = SineRun {
            frequency_hz,
            ..*template
        };
        let result = sim::run_sine(params, mode, &run, |n, _t_s, out: &Outputs| {
            let step = offset + n;
            if !windows.is_empty() {
                while window < windows.len() && windows[window][1] < step {
                    window += 1;
                }
                if window == windows.len() || step < windows[window][0] {
                    return;
                }
            }
            writer.state(step, step as f64 * run.dt_s, out);
        })?;
        writer.check()?;
        offset += result.steps;
        results.push(result);
    }
    writer.finish()?;
    Ok(results)
}
