//! Road samples and actuator commands from their topics: checked, then queued for the loop.

use std::sync::atomic::Ordering;
use std::time::Instant;

use crate::model::SuspensionMode;
use crate::msgs::{ActuatorCommand, RoadProfile};
use crate::node::actuator::CommandIn;
use crate::node::params::{self};
use crate::node::rt::{ClockMode, Input};

use super::*;

impl Ros {
    pub(super) fn on_road(&mut self, msg: RoadProfile) {
        if self.replaying {
            self.stats.road_ignored.inc();
            self.report_once("road_replaying", || {
                "road_profile samples are ignored: the road comes from the replayed recording"
                    .into()
            });
            return;
        }
        let stamp = msg.header.stamp.to_nanos();
        let r = msg.displacement;
        if !r.is_finite() {
            self.stats.road_rejected_non_finite.inc();
            self.report_once("road_non_finite", || format!("road_profile sample r = {r} at stamp {stamp} ns rejected: not finite; the road keeps its last good value"));
            return;
        }
        if r.abs() > params::ROAD_DISPLACEMENT_LIMIT_M {
            self.stats.road_rejected_out_of_range.inc();
            let limit = params::ROAD_DISPLACEMENT_LIMIT_M;
            self.report_once("road_out_of_range", || format!("road_profile sample r = {} m at stamp {stamp} ns rejected: out of range, |r| must be at most {limit} m; the road keeps its last good value", crate::model::Shown(r)));
            return;
        }
        if let Some(last) = self.last_road_stamp_ns {
            if stamp < last {
                self.stats.road_rejected_out_of_order.inc();
                self.report_once("road_out_of_order", || format!("road_profile sample r = {r} at stamp {stamp} ns rejected: older than the previous sample's stamp {last} ns (a sample with the same stamp corrects it)"));
                return;
            }
        }
        let now = match self.mode {
            ClockMode::Wall => Some(now_ns()),
            ClockMode::Sim => match self.last_clock_ns {
                Some(t) => Some(t),
                None => {
                    self.stats.road_ignored.inc();
                    self.report_once("road_before_clock", || format!("road_profile sample at {stamp} ns ignored: no /clock yet, so no time base"));
                    return;
                }
            },
            ClockMode::LockStep | ClockMode::Fast => None,
        };
        let max_lead_ns = (self.store.double(params::ROAD_TOPIC_MAX_LEAD) * 1e9) as i64;
        if let Some(now) = now {
            if stamp > now.saturating_add(max_lead_ns) {
                self.stats.road_rejected_future.inc();
                let lead = max_lead_ns as f64 * 1e-9;
                self.report_once("road_future", || format!("road_profile sample r = {r} at stamp {stamp} ns rejected: {:.3} s ahead of the node's time {now} ns (limit {lead} s)", (stamp - now) as f64 * 1e-9));
                return;
            }
        }
        if self
            .inputs
            .try_push(Input::Road {
                stamp_ns: stamp,
                r_m: r,
            })
            .is_err()
        {
            self.stats.road_dropped_queue_full.inc();
            self.report_once("road_flood", || format!("road_profile samples arrive faster than the loop takes them: input queue of {INPUT_QUEUE} full, sample at {stamp} ns dropped"));
            return;
        }
        self.last_road_stamp_ns = Some(stamp);
        if matches!(self.mode, ClockMode::LockStep) {
            self.wake_loop();
        }
    }

    /// An actuator command: checked for the mode that runs (INTERFACE.md "Closing the loop"),
    /// its round trip measured, then queued for the loop, which applies it from its next step
    /// on. A stamp of 0 (a controller that leaves the header empty) counts from its receipt.
    pub(super) fn on_actuator(&mut self, msg: ActuatorCommand) {
        let cs = &self.stats.commands;
        cs.received.inc();
        if self.replaying {
            cs.ignored_not_closed_loop.inc();
            self.report_once("command_replaying", || {
                "actuator_command messages are ignored: the commands come from the replayed recording"
                    .into()
            });
            return;
        }
        let received = Instant::now();
        let (step, force, damping) = (msg.step, msg.force, msg.damping);
        let SuspensionMode::ClosedLoop(kind) = self.store.suspension_mode() else {
            cs.ignored_not_closed_loop.inc();
            let mode = self.store.suspension_mode().name();
            self.report_once("command_not_closed_loop", || format!("actuator_command for step {step} ignored: suspension_mode is {mode}, not active, semi_active or damper_in_loop"));
            return;
        };
        if let Err(e) = kind.check_command(force, damping) {
            cs.rejected_invalid.inc();
            self.report_once("command_invalid", || format!("actuator_command for step {step} refused: {e}; the loop keeps the last good command"));
            return;
        }
        if step != 0 {
            if let Some(ns) = cs.publish_times.since(step, received) {
                cs.round_trip.record(ns);
            }
        }
        let stamp_ns = match msg.header.stamp.to_nanos() {
            0 => match self.mode {
                ClockMode::Sim => self.last_clock_ns.unwrap_or(0),
                _ => now_ns(),
            },
            t => t,
        };
        let c = CommandIn {
            stamp_ns,
            step,
            force_n: force,
            damping_n_s_per_m: damping,
        };
        if self.inputs.try_push(Input::Actuator(c)).is_err() {
            self.stats.commands.dropped_queue_full.inc();
            self.report_once("command_flood", || format!("actuator_command messages arrive faster than the loop takes them: input queue of {INPUT_QUEUE} full, command for step {step} dropped"));
            return;
        }
        if matches!(self.mode, ClockMode::LockStep) {
            self.wake_loop();
        }
    }

    /// Reports once each kind of command the loop refused (it counts them; this thread names
    /// the first of each).
    pub(super) fn report_loop_refusals(&mut self, seen: &mut [u64; 2]) {
        let cs = &self.stats.commands;
        let now = [cs.rejected_future.get(), cs.rejected_out_of_order.get()];
        let (answered, computed) = (
            cs.last_refused.0.load(Ordering::Relaxed),
            cs.last_refused.1.load(Ordering::Relaxed),
        );
        if now[0] > seen[0] {
            self.report_once("command_future", || format!("actuator_command for step {answered} refused: the loop has computed only up to step {computed} (a command answers a state it has seen)"));
        }
        if now[1] > seen[1] {
            self.report_once("command_out_of_order", || format!("actuator_command for step {answered} refused: out of order, the loop already took a command answering a later state"));
        }
        *seen = now;
        if self.stats.non_finite_steps.get() > 0 {
            self.report_once("non_finite_state", || "the state went non-finite (a runaway input, say a huge actuator force): the loop holds the last finite state and counts such steps (non_finite_steps)".into());
        }
    }
}
