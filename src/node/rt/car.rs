//! The car of one loop, step by step: commands and inputs taken in, each step over the road.

use std::sync::atomic::Ordering;
use std::time::Instant;

use crate::model::{Actuation, ClosedLoop, Outputs, RoadSpan, SuspensionMode};
use crate::road::SampleRejection;

use super::super::actuator::CommandIn;
use super::super::sim_control::Order;
use super::{ClockMode, Command, Input, Loop, Replayed, Sample};

impl Loop {
    pub(super) fn apply_commands(&mut self) {
        while let Some(c) = self.io.commands.try_pop() {
            match c {
                // Validated by the sender against the same step; an error leaves the old set.
                Command::Params(p) => {
                    let applied = self.model.set_params(p);
                    self.record_params(applied, p);
                }
                Command::Suspension(p, mode) => {
                    let before = self.model.mode();
                    let applied = self.model.reconfigure(p, mode);
                    let changed = applied.is_ok() && before != mode;
                    if changed && before.name() != mode.name() {
                        // A force is no damping: the new mode starts from its fallback.
                        self.commands.clear(&self.io.stats.commands);
                    }
                    self.record_params(applied, p);
                    if changed {
                        self.record_mode(); // settings too, so a replay rebuilds the damper
                    }
                }
                Command::CommandTimeout(ns) => self.set_command_timeout(ns),
                Command::StateSubscribed => self.subscribed = true,
                Command::Road(r) => {
                    let old = std::mem::replace(&mut self.road, r);
                    if let Err(old) = self.io.garbage.try_push(old) {
                        drop(old); // the garbage queue is full: free it here, a rare exception
                    }
                }
                Command::Clock(mode) => {
                    let switchable = |m| matches!(m, ClockMode::Wall | ClockMode::Sim);
                    if mode != self.cfg.mode && switchable(mode) && switchable(self.cfg.mode) {
                        self.cfg.mode = mode;
                        // Rebased by the new clock: the wall clock when its loop starts, the
                        // first /clock in sim mode (so the step count goes on).
                        self.t0_ns = None;
                    }
                }
                Command::Sim(order) => {
                    self.apply_sim(order);
                    self.io
                        .sim
                        .applied_at_step
                        .store(self.step, Ordering::Relaxed);
                    self.io.sim.applied.fetch_add(1, Ordering::Release);
                }
            }
        }
    }

    /// Takes road samples into the buffer; returns the clock time of the newest `/clock`.
    pub(super) fn take_inputs(&mut self) -> Option<i64> {
        let depth = self.io.inputs.len() as u64;
        self.io.stats.road_queue_max.max(depth);
        let mut clock = None;
        if !self.take_held() {
            return clock;
        }
        while let Some(i) = self.io.inputs.try_pop() {
            match i {
                Input::Road { stamp_ns, r_m } => self.take_road(stamp_ns, r_m),
                Input::Clock { t_ns } => {
                    // The time base: this clock time is the end of the steps taken so far.
                    let taken_ns = self.step as i64 * self.cfg.period_ns as i64;
                    self.t0_ns.get_or_insert(t_ns - taken_ns);
                    clock = Some(t_ns);
                }
                Input::Actuator(c) => self.take_command(c),
                Input::Replayed { take_at, what } => {
                    self.replaying = true;
                    if take_at > self.step {
                        self.held = Some((take_at, what));
                        break;
                    }
                    self.take_replayed(take_at, what);
                }
            }
        }
        clock
    }

    /// Takes in the held replayed input if its step has come; whether the queue may be read on
    /// (nothing is held any more).
    pub(super) fn take_held(&mut self) -> bool {
        match self.held {
            Some((take_at, what)) if take_at <= self.step => {
                self.held = None;
                self.take_replayed(take_at, what);
                true
            }
            Some(_) => false,
            None => true,
        }
    }

    pub(super) fn take_replayed(&mut self, take_at: u64, what: Replayed) {
        if take_at < self.step {
            self.io.stats.replay_late_inputs.inc();
        }
        match what {
            Replayed::Road { from_start_ns, r_m } => match self.t0_ns {
                Some(t0) => self.take_road(t0 + from_start_ns, r_m),
                None => self.io.stats.road_ignored.inc(),
            },
            Replayed::Params(p) => {
                let applied = self.model.set_params(p);
                self.record_params(applied, p);
            }
            Replayed::Command(c) => {
                self.io.stats.commands.replayed.inc();
                let stamp_ns = self.t0_ns.unwrap_or(0) + c.stamp_ns;
                self.take_command(CommandIn { stamp_ns, ..c });
            }
            Replayed::Reset { state, time } => {
                let owns_time = matches!(self.cfg.mode, ClockMode::Fast | ClockMode::LockStep);
                self.apply_sim(Order::Reset {
                    state,
                    time: time && owns_time,
                });
            }
            Replayed::Damper(mode) => {
                let before = self.model.mode();
                let applied = self.model.reconfigure(*self.model.params(), mode);
                if applied.is_ok() && before != mode {
                    if before.name() != mode.name() {
                        self.commands.clear(&self.io.stats.commands);
                    }
                    self.record_mode();
                }
            }
            Replayed::CommandTimeout(ns) => self.set_command_timeout(ns),
            Replayed::End => {}
        }
    }

    /// A new `command_timeout` from the next step on, recorded (so a replay repeats it there).
    fn set_command_timeout(&mut self, ns: i64) {
        self.cfg.command_timeout_ns = ns;
        let item = crate::record::RecordItem::CommandTimeout {
            stamp_ns: self.last_stamp_ns.max(0) as u64,
            from_step: self.step + 1,
            timeout_ns: ns,
        };
        self.record(item);
    }

    pub(super) fn closed_loop(&self) -> Option<ClosedLoop> {
        match self.model.mode() {
            SuspensionMode::ClosedLoop(k) => Some(k),
            _ => None,
        }
    }

    /// Takes an actuator command in (it applies from the next step on) and records it, at the
    /// stamp of the latest state: the start of the step it first applies to.
    pub(super) fn take_command(&mut self, c: CommandIn) {
        let kind = self.closed_loop();
        let taken = self
            .commands
            .take(c, self.step, kind.is_some(), &self.io.stats.commands);
        if taken.is_ok() {
            let item = crate::record::RecordItem::Command {
                taken_ns: self.last_stamp_ns.max(0) as u64,
                stamp_ns: c.stamp_ns,
                step: c.step,
                force_n: c.force_n,
                damping_n_s_per_m: c.damping_n_s_per_m,
            };
            self.record(item);
        }
    }

    /// Takes a road sample into the road's buffer (and the recording).
    fn take_road(&mut self, stamp_ns: i64, r_m: f64) {
        let (Some(t0), Some(road)) = (self.t0_ns, self.road.sampled_mut()) else {
            self.io.stats.road_ignored.inc();
            return;
        };
        let before = road.overwritten();
        // 'now' is checked by the sender (which knows the ROS time); here only order
        // and finiteness, again.
        let pushed = road.push((stamp_ns - t0) as f64 * 1e-9, r_m, f64::INFINITY);
        let overwritten = road.overwritten() - before;
        self.io.stats.road_dropped_buffer_full.add(overwritten);
        match pushed {
            Ok(()) => {
                self.io.stats.road_accepted.inc();
                let taken_ns = (t0 + self.step as i64 * self.cfg.period_ns as i64).max(0) as u64;
                self.record(crate::record::RecordItem::Road {
                    taken_ns,
                    stamp_ns: stamp_ns.max(0) as u64,
                    displacement_m: r_m,
                });
            }
            Err(SampleRejection::OutOfOrder { .. }) => {
                self.io.stats.road_rejected_out_of_order.inc()
            }
            Err(_) => self.io.stats.road_rejected_non_finite.inc(),
        }
    }

    fn span_now(&mut self) -> RoadSpan {
        let dt_s = self.cfg.period_ns as f64 * 1e-9;
        let t_start_s = self.step as f64 * dt_s;
        if let Some(sampled) = self.road.sampled_mut() {
            sampled.discard_before(t_start_s);
            let stale = sampled
                .age_s(t_start_s + dt_s)
                .is_some_and(|age| age > self.cfg.road_timeout_ns as f64 * 1e-9);
            if stale {
                self.io.stats.road_stale_steps.inc();
            }
            self.io.road_stale.store(stale, Ordering::Relaxed);
        }
        // A sampled road is timed by its samples' stamps; the built-in ones restart at a reset.
        let k = if self.road.sampled_mut().is_some() {
            self.step
        } else {
            self.step - self.road_origin
        };
        crate::road::span(&*self.road, k, dt_s)
    }

    /// One step over `span`, ending at `stamp_ns`: recorded, published; returns the state.
    pub(super) fn advance(
        &mut self,
        span: RoadSpan,
        stamp_ns: i64,
        due: Instant,
        wait_for_room: bool,
    ) -> Outputs {
        let lock_step = self.cfg.mode == ClockMode::LockStep;
        let u = if self.closed_loop().is_some() {
            let start_ns = stamp_ns - self.cfg.period_ns as i64;
            self.commands.actuation(
                self.step + 1,
                start_ns,
                self.cfg.command_timeout_ns,
                lock_step,
                &self.io.stats.commands,
            )
        } else {
            self.io.stats.commands.stale.store(false, Ordering::Relaxed);
            Actuation::Fallback
        };
        let out = self.model.step_with(span, u);
        self.step += 1;
        self.last_stamp_ns = stamp_ns;
        self.io.stats.last_stamp_ns.set(stamp_ns.max(0) as u64);
        self.io.stats.steps.inc();
        let out = if out.is_finite() {
            self.last_good = self.model.state();
            out
        } else {
            self.io.stats.non_finite_steps.inc();
            self.model.set_state(self.last_good);
            self.model.outputs(span.end_m)
        };
        if self.io.record.is_some() {
            let item = crate::record::RecordItem::State {
                step: self.step,
                stamp_ns: stamp_ns.max(0) as u64,
                outputs: out,
            };
            if wait_for_room {
                self.record_waiting(item);
            } else {
                self.record(item);
            }
        }
        if self.step.is_multiple_of(self.cfg.publish_every) {
            let mut s = Sample {
                step: self.step,
                stamp_ns,
                outputs: out,
                due,
            };
            loop {
                match self.io.samples.try_push(s) {
                    Ok(()) => break,
                    Err(back) if wait_for_room && !self.io.stop.load(Ordering::Relaxed) => {
                        s = back;
                        self.io.publisher.unpark();
                        std::thread::yield_now();
                    }
                    Err(_) => {
                        self.io.stats.output_drops.inc();
                        break;
                    }
                }
            }
            self.io
                .stats
                .output_queue_max
                .max(self.io.samples.len() as u64);
            self.io.publisher.unpark();
        }
        out
    }

    /// One step at the model's next time slot (wall, sim and fast modes).
    pub(super) fn step_on_grid(&mut self, due: Instant, wait_for_room: bool) {
        let t0 = self.t0_ns.unwrap_or(0);
        let p = self.cfg.period_ns as i64;
        let t_start = t0 + self.step as i64 * p;
        let span = self.span_now();
        let _ = self.advance(span, t_start + p, due, wait_for_room);
    }

    /// Counts the commands no step will apply now that the run has ended (the latest, if
    /// unapplied, and those still queued): call it once the loop has ended and nothing more is
    /// received (the ROS thread has stopped), so every command received is accounted for.
    pub fn finish_commands(&mut self) {
        let stats = &self.io.stats.commands;
        self.commands.clear(stats);
        while let Some(i) = self.io.inputs.try_pop() {
            if let Input::Actuator(_) = i {
                stats.never_applied.inc();
            }
        }
    }
}
