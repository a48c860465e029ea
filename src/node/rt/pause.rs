//! Simulation-control orders applied in the loop: pause, play, a number of steps, reset.

use std::sync::atomic::Ordering;

use super::super::sim_control::Order;
use super::{ClockMode, Loop};

impl Loop {
    /// A simulation-control order (validated by [`super::sim_control::SimControl`]).
    pub(super) fn apply_sim(&mut self, order: Order) {
        match order {
            Order::Pause => {
                self.paused = true;
                self.io.sim.paused.store(true, Ordering::Relaxed);
            }
            Order::Play => {
                self.paused = false;
                self.io.sim.paused.store(false, Ordering::Relaxed);
                self.budget = 0;
                if self.cfg.mode == ClockMode::Sim {
                    // Rebased by the next /clock, so the time paused is not stepped through.
                    self.t0_ns = None;
                }
            }
            Order::Step(n) => {
                self.io.sim.step_start.store(self.step, Ordering::Relaxed);
                self.budget = self.budget.saturating_add(n);
                let target = self.step.saturating_add(self.budget);
                self.io.sim.step_target.store(target, Ordering::Relaxed);
            }
            Order::CancelSteps => {
                self.budget = 0;
                self.io.sim.step_target.store(self.step, Ordering::Relaxed);
            }
            Order::Reset { state, time } => {
                if state {
                    self.model.set_state(Default::default());
                    self.last_good = Default::default();
                    self.road_origin = self.step;
                    self.lockstep_prev_r = None;
                    // The held actuator command answered a state that is gone: the fallback
                    // until the next one.
                    self.commands.clear(&self.io.stats.commands);
                }
                if time {
                    // The next step is stamped one period (the step count goes on).
                    self.t0_ns = Some(-(self.step as i64) * self.cfg.period_ns as i64);
                }
            }
            Order::Quit => {}
        }
    }
}
