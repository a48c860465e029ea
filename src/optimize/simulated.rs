//! The simulated objective's road: one realisation sampled once, that every simulated design is
//! driven over.

use rayon::prelude::*;

use super::{OptimizeError, Setting};
use crate::analysis::comfort::{Metrics, MetricsAccumulator};
use crate::model::{Integrator, Model, Outputs, Params, RoadSpan};
use crate::road::Road;

/// One realisation of a road, sampled once at every step's start, middle and end, that every
/// simulated design is driven over.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedRoad {
    dt_s: f64,
    settle_s: f64,
    /// r at k dt / 2, k = 0 ..= 2 steps.
    half_step_samples_m: Vec<f64>,
}

impl SimulatedRoad {
    /// Samples `road` for `duration_s` [s] at step `dt_s` [s]; metrics count from `settle_s` [s].
    pub fn new(
        road: &(impl Road + Sync),
        dt_s: f64,
        duration_s: f64,
        settle_s: f64,
    ) -> Result<Self, OptimizeError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(OptimizeError::InvalidValue {
                setting: Setting::Dt,
                value: dt_s,
                rule: "must be finite and greater than 0",
            });
        }
        if !(settle_s.is_finite() && settle_s >= 0.0) {
            return Err(OptimizeError::InvalidValue {
                setting: Setting::Settle,
                value: settle_s,
                rule: "must be finite and at least 0",
            });
        }
        if !(duration_s.is_finite() && duration_s > settle_s + dt_s) {
            return Err(OptimizeError::InvalidValue {
                setting: Setting::Duration,
                value: duration_s,
                rule: "must be finite and longer than the settle time",
            });
        }
        let steps = (duration_s / dt_s).round() as usize;
        let half_step_samples_m = (0..=2 * steps)
            .into_par_iter()
            .map(|k| road.displacement_m(k as f64 * 0.5 * dt_s))
            .collect();
        Ok(Self {
            dt_s,
            settle_s,
            half_step_samples_m,
        })
    }

    /// The step [s].
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Steps in a run.
    pub fn steps(&self) -> usize {
        (self.half_step_samples_m.len() - 1) / 2
    }

    /// Drives any stepper over the road and returns the metrics of the car `params` (for Kw and
    /// the static load). `step` advances one step over the given road span.
    pub fn run(
        &self,
        params: &Params,
        mut step: impl FnMut(RoadSpan) -> Outputs,
    ) -> Result<Metrics, OptimizeError> {
        let mut acc = MetricsAccumulator::new(params, self.dt_s, self.settle_s)?;
        let r = &self.half_step_samples_m;
        for k in 0..self.steps() {
            let out = step(RoadSpan {
                start_m: r[2 * k],
                mid_m: r[2 * k + 1],
                end_m: r[2 * k + 2],
            });
            acc.add((k + 1) as f64 * self.dt_s, &out);
        }
        Ok(acc.finish()?)
    }

    /// The metrics of a passive design, by the exact-discretisation model.
    pub fn passive_metrics(&self, params: &Params) -> Result<Metrics, OptimizeError> {
        let mut model = Model::new(*params, self.dt_s, Integrator::Exact)?;
        self.run(params, |span| model.step(span))
    }
}
