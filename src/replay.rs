//! Re-simulating a recorded road: the model stepped over road samples or a road generator
//! taken from a recording, with the recorded parameter sets taking effect at the states they
//! took effect at. [`replay`] is pure: [`read`] takes its inputs out of a recording (for the
//! batch `quarter-car replay` and the real-time `quarter-car run --replay` alike, see
//! [`crate::node::replay_feed`]), the caller writes the results.
//!
//! Run the same inputs through the same code and the states come out bit for bit the same: a
//! batch recording is re-run segment by segment through [`crate::sim::run_sine`]; samples are
//! interpolated by the same [`SampledRoad`] the node uses.

use crate::model::{
    Actuation, Integrator, Model, ModelError, Outputs, Params, RoadSpan, Suspension, SuspensionMode,
};
use crate::road::{self, Road, RoadSource, SampleRejection, SampledRoad};
use crate::sim::{self, SimError, SineRun};

mod read;
mod sim_control;

pub use read::{read, DamperError, ReadError, Recorded};

/// Where the replayed road comes from.
#[derive(Debug, Clone)]
pub enum ReplayRoad {
    /// A batch stepped-sine recording: each frequency from rest, as `simulate` ran it.
    BatchSine {
        /// The run's settings (the frequency is replaced per segment).
        template: SineRun,
        /// The frequencies, in order.
        frequencies_hz: Vec<f64>,
        /// The damper (`simulate --suspension`).
        mode: SuspensionMode,
    },
    /// Road samples (time since the first sample [s], r [m]), all known from the start and
    /// interpolated linearly; the run covers the first to the last sample.
    Samples(Vec<(f64, f64)>),
    /// A recording of the live node on the step grid (clock `wall`, `sim` or `fast`): its road
    /// source, and the samples and parameter sets as its loop took them in.
    Node(NodeRun),
    /// A recording of the live node in lock-step: one step per road sample, the road going
    /// linearly from the previous sample to this one.
    LockStep(NodeRun),
}

/// What the node's loop did, as its recording says.
#[derive(Debug, Clone)]
pub struct NodeRun {
    /// The road source the node was configured with (for `topic`, an empty [`SampledRoad`] of
    /// the node's capacity).
    pub road: RoadSource,
    /// The loop's start time [ns] (state `n` is stamped `t0 + n * period`).
    pub t0_ns: i64,
    /// The step [ns].
    pub period_ns: u64,
    /// States to make.
    pub steps: u64,
    /// Road samples in the order taken: (taken at [ns]: the stamp of the last state before the
    /// first step that used it, the sample's stamp [ns], r [m]). In lock-step: (stamp, stamp, r)
    /// of each step's sample.
    pub samples: Vec<(i64, i64, f64)>,
    /// Parameter sets after the first: (the stamp of the first state made with it [ns], set).
    pub param_changes: Vec<(i64, Params)>,
    /// The damper the node started with (`suspension_mode` and its settings).
    pub mode: SuspensionMode,
    /// The actuator commands the loop took, in order (a closed-loop run; empty otherwise).
    pub commands: Vec<RecordedCommand>,
    /// The damper's changes after the start (mode or settings), in order.
    pub mode_changes: Vec<ModePeriod>,
    /// `command_timeout` [ns] of the run at its start.
    pub command_timeout_ns: i64,
    /// Its run-time changes: (the first step run with it, timeout [ns]), in step order.
    pub timeout_changes: Vec<(u64, i64)>,
    /// Simulation control's resets, in step order (see [`crate::record::sim_events`]).
    pub resets: Vec<crate::record::sim_events::SimReset>,
}

pub use crate::record::closed_loop::{ModePeriod, RecordedCommand};

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The model refused the parameters or the step.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The batch run could not be repeated.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Nothing to replay.
    #[error("the road has {0} usable samples: at least 2 are needed")]
    TooFewSamples(usize),
}

/// What a replay did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReplayReport {
    /// Steps integrated.
    pub steps: u64,
    /// Samples refused by the interpolator, with the first reason.
    pub rejected_samples: u64,
    /// The first rejection.
    pub first_rejection: Option<String>,
}

/// Replays `road` with `params` from rest at step `dt_s` (node runs keep their own step);
/// `on_sample` gets (step, time [s]: since the start, or the node's stamp, outputs) for every
/// state.
pub fn replay(
    params: &Params,
    road: &ReplayRoad,
    dt_s: f64,
    integrator: Integrator,
    mut on_sample: impl FnMut(u64, f64, &Outputs),
) -> Result<ReplayReport, ReplayError> {
    match road {
        ReplayRoad::Node(run) => replay_node(params, run, false, on_sample),
        ReplayRoad::LockStep(run) => replay_node(params, run, true, on_sample),
        ReplayRoad::BatchSine {
            template,
            frequencies_hz,
            mode,
        } => {
            let mut offset = 0;
            for &frequency_hz in frequencies_hz {
                let run = SineRun {
                    frequency_hz,
                    ..*template
                };
                let result = sim::run_sine(params, mode, &run, |n, _, out| {
                    let step = offset + n;
                    on_sample(step, step as f64 * run.dt_s, out)
                })?;
                offset += result.steps;
            }
            Ok(ReplayReport {
                steps: offset,
                ..Default::default()
            })
        }
        ReplayRoad::Samples(samples) => {
            let mut report = ReplayReport::default();
            let capacity = samples.len().max(2);
            // Every sample is known from the start, so there is no 'now' to be ahead of: any lead
            // is accepted (the ceiling only has to be finite).
            let mut sampled = SampledRoad::new(capacity, f64::MAX)
                .map_err(|_| ReplayError::TooFewSamples(samples.len()))?;
            for &(t_s, r_m) in samples {
                if let Err(rejection) = sampled.push(t_s, r_m, 0.0) {
                    report.rejected_samples += 1;
                    report
                        .first_rejection
                        .get_or_insert_with(|| describe(&rejection, t_s, r_m));
                }
            }
            let (Some((first_s, _)), Some((last_s, _))) = (sampled.oldest(), sampled.newest())
            else {
                return Err(ReplayError::TooFewSamples(0));
            };
            if sampled.len() < 2 {
                return Err(ReplayError::TooFewSamples(sampled.len()));
            }
            let mut model = Model::new(*params, dt_s, integrator)?;
            // Start at rest on the road's first value, as a car parked on it.
            let steps = ((last_s - first_s) / dt_s + 1e-9).floor() as u64;
            let shifted = Shifted {
                road: &sampled,
                by_s: first_s,
            };
            let r0 = shifted.displacement_m(0.0);
            model.set_state(crate::model::State {
                sprung_displacement_m: r0,
                unsprung_displacement_m: r0,
                ..Default::default()
            });
            for k in 0..steps {
                let span: RoadSpan = road::span(&shifted, k, dt_s);
                let out = model.step(span);
                on_sample(k + 1, (k + 1) as f64 * dt_s, &out);
            }
            report.steps = steps;
            Ok(report)
        }
    }
}

/// The node's loop, step for step (src/node/rt.rs): parameter sets and samples are taken in
/// before the step they were first used in, a `topic` road drops samples older than the step's
/// start, and a non-finite step falls back to the last good state.
fn replay_node(
    params: &Params,
    run: &NodeRun,
    lock_step: bool,
    mut on_sample: impl FnMut(u64, f64, &Outputs),
) -> Result<ReplayReport, ReplayError> {
    let dt_s = run.period_ns as f64 * 1e-9;
    let p = run.period_ns as i64;
    let mut model = Suspension::new(*params, run.mode, dt_s, Integrator::Exact)?;
    let mut road = run.road.clone();
    let mut report = ReplayReport::default();
    let mut last_good = model.state();
    let (mut next_sample, mut next_params, mut next_command) = (0usize, 0usize, 0usize);
    let mut next_mode = 0usize;
    let mut command: Option<RecordedCommand> = None;
    let mut prev_r: Option<f64> = None;
    let steps = if lock_step {
        run.samples.len() as u64
    } else {
        run.steps
    };
    let param_t0 = if lock_step { 0 } else { run.t0_ns };
    // Simulation control's resets: the built-in road restarts at the step of a state reset,
    // the stamps at that of a time reset (the loop's rule, src/node/rt.rs).
    let mut resets = sim_control::Resets::new(&run.resets);
    let (mut road_origin, mut time_origin) = (0u64, 0u64);
    for k in 0..steps {
        let (reset_state, reset_time) = resets.at(k);
        if reset_state {
            model.set_state(Default::default());
            last_good = model.state();
            road_origin = k;
            prev_r = None;
            command = None;
        }
        if reset_time {
            time_origin = k;
        }
        let k_road = if road.sampled_mut().is_some() {
            k
        } else {
            k - road_origin
        };
        while next_params < run.param_changes.len()
            && run.param_changes[next_params].0 <= param_t0 + (k as i64 + 1) * p
        {
            model.set_params(run.param_changes[next_params].1)?;
            next_params += 1;
        }
        // A change of damper, before the commands taken at the same step (the loop's order);
        // one of another name forgets the latest command.
        while next_mode < run.mode_changes.len() && run.mode_changes[next_mode].from_step <= k + 1 {
            let mode = run.mode_changes[next_mode].mode;
            if model.mode().name() != mode.name() {
                command = None;
            }
            model.reconfigure(*model.params(), mode)?;
            next_mode += 1;
        }
        // A closed loop in lock-step on a generated road steps over the generator's road (the
        // open lock-step, and a `topic` road, over the samples).
        let generated =
            matches!(model.mode(), SuspensionMode::ClosedLoop(_)) && road.sampled_mut().is_none();
        let span = if lock_step && generated {
            road::span(&road, k_road, dt_s)
        } else if lock_step {
            let (_, _, r_m) = run.samples[k as usize];
            let start = prev_r.unwrap_or(r_m);
            prev_r = Some(r_m);
            RoadSpan {
                start_m: start,
                mid_m: 0.5 * (start + r_m),
                end_m: r_m,
            }
        } else {
            while next_sample < run.samples.len()
                && run.samples[next_sample].0 <= run.t0_ns + k as i64 * p
            {
                let (_, stamp_ns, r_m) = run.samples[next_sample];
                if let Some(sampled) = road.sampled_mut() {
                    let t_s = (stamp_ns - run.t0_ns) as f64 * 1e-9;
                    if let Err(rejection) = sampled.push(t_s, r_m, f64::INFINITY) {
                        report.rejected_samples += 1;
                        report
                            .first_rejection
                            .get_or_insert_with(|| describe(&rejection, t_s, r_m));
                    }
                }
                next_sample += 1;
            }
            if let Some(sampled) = road.sampled_mut() {
                sampled.discard_before(k as f64 * dt_s);
            }
            road::span(&road, k_road, dt_s)
        };
        // The command taken before this step, held until stale (the loop's rule).
        // The stamp of the latest state before this step (the loop's time a command is taken).
        let start_ns = match (lock_step, k) {
            (false, _) => run.t0_ns + k as i64 * p,
            (true, 0) => 0,
            (true, _) => run.samples[k as usize - 1].1,
        };
        while next_command < run.commands.len() && run.commands[next_command].taken_ns <= start_ns {
            command = Some(run.commands[next_command]);
            next_command += 1;
        }
        let timeout_ns = crate::record::closed_loop::timeout_at(
            &run.timeout_changes,
            k + 1,
            run.command_timeout_ns,
        );
        let u = match command {
            Some(c) if lock_step || start_ns.saturating_sub(c.stamp_ns) <= timeout_ns => {
                Actuation::Command {
                    force_n: c.force_n,
                    damping_n_s_per_m: c.damping_n_s_per_m,
                }
            }
            _ => Actuation::Fallback,
        };
        let mut out = model.step_with(span, u);
        if out.is_finite() {
            last_good = model.state();
        } else {
            model.set_state(last_good);
            out = model.outputs(span.end_m);
        }
        let stamp_s = if lock_step {
            run.samples[k as usize].1 as f64 * 1e-9
        } else {
            (run.t0_ns + (k - time_origin) as i64 * p + p) as f64 * 1e-9
        };
        on_sample(k + 1, stamp_s, &out);
    }
    report.steps = steps;
    Ok(report)
}

fn describe(rejection: &SampleRejection, t_s: f64, r_m: f64) -> String {
    format!("sample at {t_s} s with r = {r_m} m: {rejection}")
}

/// A road read `by_s` later than asked: time 0 is the first sample.
struct Shifted<'a> {
    road: &'a SampledRoad,
    by_s: f64,
}

impl road::Road for Shifted<'_> {
    fn displacement_m(&self, t_s: f64) -> f64 {
        self.road.displacement_m(t_s + self.by_s)
    }
}
