//! Simulation control in the analysis: a reset of the state starts a new segment (the car is
//! back at rest, so a fit window across it would mix two transients), and the time base is
//! measured where the stamps run on (a time reset sends them back to 0, a pause under the
//! wall clock moves them on by its length; neither is lost data).

use crate::record::sim_events::{self, SimAction};
use crate::record::{ChannelSummary, RecordError, Recording, StateSeries};

/// What the recording's simulation-control events mean for the analysis.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimCuts {
    /// The step counts after which the state was reset (state `k + 1` starts from rest).
    pub resets: Vec<u64>,
    /// The step counts after which the stamps may jump: every reset of the time and every
    /// play (under the wall clock a pause moves the time on).
    pub time_breaks: Vec<u64>,
}

impl SimCuts {
    /// From the recording's events (none for a recording without simulation control).
    pub fn read(rec: &Recording) -> Result<Self, RecordError> {
        let mut cuts = SimCuts::default();
        for e in sim_events::read(rec)? {
            match e.action {
                SimAction::Reset { state, time } => {
                    if state {
                        cuts.resets.push(e.step);
                    }
                    if time {
                        cuts.time_breaks.push(e.step);
                    }
                }
                SimAction::Play => cuts.time_breaks.push(e.step),
                _ => {}
            }
        }
        cuts.resets.dedup();
        cuts.time_breaks.dedup();
        Ok(cuts)
    }
}

/// Where the states after each reset start: (index of the first state after it, the step
/// count it came at), for resets followed by a state.
pub(super) fn reset_cuts(s: &StateSeries, resets: &[u64]) -> Vec<(usize, u64)> {
    resets
        .iter()
        .map(|&after| (s.step.partition_point(|&x| x <= after), after))
        .filter(|&(index, _)| index > 0 && index < s.len())
        .collect()
}

/// The index range [a, b] of the longest stretch of states without a time break, to measure
/// the step's length over (the whole series when there is none).
pub(super) fn time_base_range(s: &StateSeries, breaks: &[u64]) -> (usize, usize) {
    let n = s.len();
    let mut bounds: Vec<usize> = vec![0];
    bounds.extend(
        breaks
            .iter()
            .map(|&after| s.step.partition_point(|&x| x <= after))
            .filter(|&i| i > 0 && i < n),
    );
    bounds.push(n);
    bounds.sort_unstable();
    bounds.dedup();
    bounds
        .windows(2)
        .map(|w| (w[0], w[1] - 1))
        .max_by_key(|&(a, b)| b - a)
        .unwrap_or((0, n.saturating_sub(1)))
}

/// The step each parameter set of `params_channel` is in force from: the state after the
/// last one written before it (the loop takes a set in between two steps), by file order,
/// for recordings whose stamps jump.
pub(super) fn param_steps(
    rec: &Recording,
    state_channel: &ChannelSummary,
    params_channel: &ChannelSummary,
) -> Result<Vec<u64>, RecordError> {
    Ok(
        sim_events::steps_taken_before(rec, state_channel.id, params_channel.id)?
            .into_iter()
            .map(|m| m + 1)
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::gain::{analyze, Input, Options};
    use crate::model::{Integrator, Model, Params};
    use crate::road::{self, Sine};

    /// The node's run of the paper's road (1 Hz) from rest for 2 x 30 s, the state reset after
    /// step 30000 (the car at rest, the road at its t = 0, which at a whole cycle goes on
    /// smoothly), and with `time_reset` the stamps starting again from one step too.
    fn run_with_a_reset(time_reset: bool) -> StateSeries {
        let dt_s = 1e-3;
        let road = Sine::paper_default();
        let mut model = Model::new(Params::paper_base_case(), dt_s, Integrator::Exact).unwrap();
        let mut s = StateSeries::default();
        let reset_after = 30_000u64;
        for k in 0..2 * reset_after {
            if k == reset_after {
                model.set_state(Default::default());
            }
            let origin = if k >= reset_after { reset_after } else { 0 };
            let o = model.step(road::span(&road, k - origin, dt_s));
            let n = k + 1;
            let stamp_steps = if time_reset { n - origin } else { n };
            s.push_outputs(n, stamp_steps as f64 * dt_s, &o);
        }
        s
    }

    fn input(series: StateSeries, sim: SimCuts) -> Input {
        let mut input = Input {
            series,
            params: vec![(0, Params::paper_base_case())],
            ..Default::default()
        };
        input.hints.sim = sim;
        input
    }

    /// Largest relative gain error of any output of any segment.
    fn worst(a: &crate::analysis::gain::Analysis) -> f64 {
        a.segments
            .iter()
            .flat_map(|s| s.estimates.iter().map(|e| e.relative_gain_error().abs()))
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_reset_starts_a_new_segment_whose_gains_are_the_theory() {
        for time_reset in [false, true] {
            let sim = SimCuts {
                resets: vec![30_000],
                time_breaks: if time_reset { vec![30_000] } else { vec![] },
            };
            let a = analyze(
                &input(run_with_a_reset(time_reset), sim),
                &Options::default(),
            )
            .unwrap();
            assert_eq!(a.segments.len(), 2, "{:?}", a.excluded);
            for seg in &a.segments {
                assert!(
                    (seg.frequency_hz - 1.0).abs() < 1e-9,
                    "{}",
                    seg.frequency_hz
                );
                // A segment never spans the reset: the second one starts after it.
                assert!(seg.steps.1 <= 30_000 || seg.steps.0 > 30_000, "{seg:?}");
            }
            assert!(worst(&a) < 1e-6, "time reset {time_reset}: {}", worst(&a));
            assert!((a.dt_s - 1e-3).abs() < 1e-12, "{}", a.dt_s);
            assert!(
                a.notes
                    .iter()
                    .any(|n| n.contains("reset the state after step 30000")),
                "{:?}",
                a.notes
            );
        }
    }

    #[test]
    fn without_the_rule_the_fit_would_span_the_reset_and_miss_the_theory() {
        // The road goes on smoothly over the reset, so nothing in it shows the car was put
        // back at rest: one 60 s run of equal periods, settled after the start's transient,
        // whose fit window then takes in the second transient too.
        let a = analyze(
            &input(run_with_a_reset(false), SimCuts::default()),
            &Options::default(),
        )
        .unwrap();
        assert_eq!(a.segments.len(), 1, "{:?}", a.excluded);
        assert!(worst(&a) > 1e-3, "{}", worst(&a));
    }
}
