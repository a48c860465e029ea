//! The loop under each clock mode (wall, sim, lock-step, fast) and while paused.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::model::RoadSpan;

use super::super::sched::{Schedule, Wake};
use super::{ClockMode, Input, Loop, Sample, LOCKSTEP_ROAD_BACKLOG};

impl Loop {
    /// Runs until stopped or `max_steps`. (Dropping the loop afterwards frees its buffers: do
    /// that outside the timed part, as the node's thread does once the loop has ended.)
    pub fn run(&mut self) {
        if self.cfg.mode == ClockMode::Wall {
            self.t0_ns = Some(ros2_client::builtin_interfaces::Time::now().to_nanos());
        }
        let initial = self.model.params().to_array();
        let stamp_ns = self.t0_ns.unwrap_or(0).max(0) as u64;
        self.last_stamp_ns = stamp_ns as i64;
        self.io.stats.last_stamp_ns.set(stamp_ns);
        self.record(crate::record::RecordItem::Params {
            stamp_ns,
            values: initial,
        });
        self.record_mode();
        // The wall and sim loops also return when a command switches between them.
        while !self.done() {
            if self.paused {
                self.run_paused();
                continue;
            }
            match self.cfg.mode {
                ClockMode::Wall => self.run_wall(),
                ClockMode::Fast => {
                    while !self.done() {
                        self.apply_commands();
                        if self.paused {
                            break;
                        }
                        self.take_inputs();
                        // A replay is stepped no further than it has been fed.
                        if self.replaying && self.held.is_none() {
                            std::thread::yield_now();
                            continue;
                        }
                        self.step_on_grid(Instant::now(), true);
                    }
                }
                ClockMode::Sim => self.run_sim(),
                ClockMode::LockStep => self.run_lockstep(),
            }
        }
        self.io.publisher.unpark();
    }

    /// Paused: no steps but those asked for (each published and recorded, none dropped), then
    /// hold until played.
    fn run_paused(&mut self) {
        while !self.done() {
            self.apply_commands();
            if !self.paused {
                self.io.sim.holding.store(false, Ordering::Release);
                return;
            }
            if self.budget == 0 {
                self.io.sim.holding.store(true, Ordering::Release);
                // Woken by the ROS thread with each command; the timeout only bounds a stop.
                std::thread::park_timeout(Duration::from_millis(20));
                continue;
            }
            self.io.sim.holding.store(false, Ordering::Release);
            self.take_inputs();
            if self.cfg.mode == ClockMode::LockStep {
                // No sample drives these steps: the road holds its last value.
                let r = self.lockstep_prev_r.unwrap_or(0.0);
                let t0 = self.t0_ns.unwrap_or(0);
                let stamp = t0 + (self.step as i64 + 1) * self.cfg.period_ns as i64;
                let span = RoadSpan {
                    start_m: r,
                    mid_m: r,
                    end_m: r,
                };
                self.advance(span, stamp, Instant::now(), true);
            } else {
                self.step_on_grid(Instant::now(), true);
            }
            self.budget -= 1;
        }
    }

    fn run_wall(&mut self) {
        let mut schedule = Schedule::new(self.cfg.period_ns, self.cfg.policy);
        let clock = MonotonicSleeper::start();
        // The ROS time of the start, read next to the monotonic base the deadlines count from,
        // so that a state's stamp is the wall-clock time of its deadline (the steps already
        // taken, under another clock, end now).
        let taken_ns = self.step as i64 * self.cfg.period_ns as i64;
        self.t0_ns = Some(ros2_client::builtin_interfaces::Time::now().to_nanos() - taken_ns);
        while !self.done() {
            let deadline_ns = schedule.next_deadline_ns();
            clock.sleep_until(deadline_ns, self.cfg.spin_ns, &self.io.stop);
            if self.done() {
                break; // stopped while asleep: no step before its deadline
            }
            let woke = Instant::now();
            let now_ns = clock.elapsed_ns(woke);
            let wake = schedule.wake(now_ns);
            self.count_wake(&wake, now_ns.saturating_sub(deadline_ns));
            self.apply_commands();
            if self.cfg.mode != ClockMode::Wall || self.paused {
                return;
            }
            self.step_wake(deadline_ns, &wake, &clock);
            self.io
                .stats
                .work_time
                .record(Instant::now().saturating_duration_since(woke).as_nanos() as u64);
            if let Some((every, ns)) = self.cfg.stall {
                if self.step.is_multiple_of(every.max(1)) {
                    std::thread::sleep(Duration::from_nanos(ns));
                }
            }
        }
    }

    /// Counts a wake-up on the wall clock: its latency [ns] and the ticks it missed.
    pub(super) fn count_wake(&self, wake: &Wake, latency_ns: u64) {
        let stats = &self.io.stats;
        stats.wake_latency.record(latency_ns);
        if wake.missed_ticks > 0 {
            stats.overruns.inc();
            stats.missed_ticks.add(wake.missed_ticks);
            if wake.steps == 1 {
                stats.skipped_ticks.add(wake.missed_ticks);
            }
        }
    }

    /// The steps a wake-up for `deadline_ns` asks for, each on the deadline it belonged to (the
    /// oldest first under catch-up), each after the inputs up to it.
    pub(super) fn step_wake(&mut self, deadline_ns: u64, wake: &Wake, clock: &MonotonicSleeper) {
        self.take_inputs();
        for i in 0..wake.steps {
            let tick_ns = deadline_ns + (i * self.cfg.period_ns);
            if i > 0 {
                self.take_inputs(); // a replay's inputs for this step (caught up)
            }
            self.step_on_grid(clock.instant_at(tick_ns), false);
            if self.done() {
                break;
            }
        }
    }

    fn wait_for_input(&self) {
        std::thread::park_timeout(Duration::from_millis(20));
    }

    fn run_sim(&mut self) {
        let p = self.cfg.period_ns as i64;
        while !self.done() {
            self.apply_commands();
            if self.cfg.mode != ClockMode::Sim || self.paused {
                return;
            }
            let clock = self.take_inputs();
            if let Some(t_ns) = clock {
                let t0 = self.t0_ns.unwrap_or(t_ns);
                let target = ((t_ns - t0).max(0) / p) as u64;
                while self.step < target && !self.done() {
                    self.step_on_grid(Instant::now(), false);
                }
            } else {
                self.wait_for_input();
            }
        }
    }

    fn run_lockstep(&mut self) {
        if self.closed_loop().is_some() {
            return self.run_lockstep_closed();
        }
        while !self.done() {
            self.apply_commands();
            if self.paused {
                return;
            }
            if self.closed_loop().is_some() {
                return; // switched into a closed loop: its lock-step rule from the next step
            }
            let mut any = false;
            while let Some(i) = self.io.inputs.try_pop() {
                // A replayed lock-step run queues each parameter set and reset just before the
                // sample of its step.
                if let Input::Replayed { take_at, what } = i {
                    self.replaying = true;
                    self.take_replayed(take_at, what);
                }
                if let Input::Actuator(c) = i {
                    self.take_command(c); // not a closed loop: refused and counted
                }
                if let Input::Road { stamp_ns, r_m } = i {
                    any = true;
                    self.io.stats.road_accepted.inc();
                    let span = self.lockstep_span(r_m);
                    let _ = self.advance(span, stamp_ns, Instant::now(), false);
                    if self.done() {
                        break;
                    }
                }
            }
            if !any {
                self.wait_for_input();
            }
        }
    }
}

/// The longest the wall-clock loop sleeps before it looks at its stop flag again [ns]: a signal
/// stops the node within this (and the threads' joins) however long a period is.
const SLEEP_SLICE_NS: u64 = 20_000_000;

impl Loop {
    /// The lock-step road over the next step: from the last sample taken to `r_m` [m], the
    /// sample then the last taken.
    fn lockstep_span(&mut self, r_m: f64) -> RoadSpan {
        let start = self.lockstep_prev_r.unwrap_or(r_m);
        self.lockstep_prev_r = Some(r_m);
        RoadSpan {
            start_m: start,
            mid_m: 0.5 * (start + r_m),
            end_m: r_m,
        }
    }

    /// Hands a sample to the publisher (dropped and counted when its queue is full).
    fn publish(&mut self, s: Sample) {
        if self.io.samples.try_push(s).is_err() {
            self.io.stats.output_drops.inc();
        }
        self.io.publisher.unpark();
    }

    /// The lock-step closed loop (INTERFACE.md): once `~/state` has a subscriber the latest
    /// state goes out (the state at rest as step 0); step k+1 is computed once the command
    /// answering step k has come (and, with a topic road, a road sample); while waiting the
    /// awaited state goes out again once a second (a repeat, never a gap). Stamps are
    /// `step * period` from 0, or the road sample's stamp. Returns when the mode is switched
    /// out of the closed loop (the open lock-step rule goes on from the same step).
    fn run_lockstep_closed(&mut self) {
        let p = self.cfg.period_ns as i64;
        let dt_s = self.cfg.period_ns as f64 * 1e-9;
        let topic_road = self.road.sampled_mut().is_some();
        let r_now = match self.lockstep_prev_r {
            Some(r) => r,
            None if topic_road => 0.0,
            None => crate::road::span(&*self.road, self.step - self.road_origin, dt_s).start_m,
        };
        let mut awaited = Sample {
            step: self.step,
            stamp_ns: if topic_road {
                self.last_stamp_ns
            } else {
                self.step as i64 * p
            },
            outputs: self.model.outputs(r_now),
            due: Instant::now(),
        };
        let mut sent: Option<Instant> = None;
        while !self.done() {
            self.apply_commands();
            if self.closed_loop().is_none() || self.paused {
                return;
            }
            let mut readable = self.take_held();
            while let Some(i) = readable.then(|| self.io.inputs.try_pop()).flatten() {
                match i {
                    // A replay's inputs (`run --replay`), each at the step count it was taken.
                    Input::Replayed { take_at, what } => {
                        self.replaying = true;
                        if take_at > self.step {
                            self.held = Some((take_at, what));
                            readable = false;
                        } else {
                            self.take_replayed(take_at, what);
                        }
                        if self.closed_loop().is_none() {
                            return;
                        }
                    }
                    Input::Actuator(c) => self.take_command(c),
                    Input::Road { stamp_ns, r_m } if topic_road => {
                        if self.lockstep_roads.len() < LOCKSTEP_ROAD_BACKLOG {
                            self.io.stats.road_accepted.inc();
                            self.lockstep_roads.push_back((stamp_ns, r_m));
                        } else {
                            self.io.stats.road_dropped_buffer_full.inc();
                        }
                    }
                    Input::Road { .. } => self.io.stats.road_ignored.inc(),
                    _ => {}
                }
            }
            // A replay answers itself: nobody need listen.
            if !self.subscribed && !self.replaying {
                self.wait_for_input();
                continue;
            }
            let answered = self.commands.latest_step() == Some(self.step);
            let road = if topic_road {
                self.lockstep_roads.front().copied()
            } else {
                Some((0, 0.0))
            };
            match (answered, road) {
                (true, Some((road_stamp_ns, r_m))) => {
                    let (span, stamp_ns) = if topic_road {
                        self.lockstep_roads.pop_front();
                        (self.lockstep_span(r_m), road_stamp_ns)
                    } else {
                        // The built-in road restarts at a reset of the state.
                        let k = self.step - self.road_origin;
                        let span = crate::road::span(&*self.road, k, dt_s);
                        (span, (self.step as i64 + 1) * p)
                    };
                    let now = Instant::now();
                    let outputs = self.advance(span, stamp_ns, now, false);
                    awaited = Sample {
                        step: self.step,
                        stamp_ns,
                        outputs,
                        due: now,
                    };
                    if !self.step.is_multiple_of(self.cfg.publish_every) {
                        self.publish(awaited); // the controller answers every state
                    }
                    sent = Some(now);
                }
                _ if sent.is_none_or(|t| t.elapsed() >= LOCKSTEP_REPEAT) => {
                    awaited.due = Instant::now();
                    self.publish(awaited);
                    sent = Some(awaited.due);
                }
                _ => self.wait_for_input(),
            }
        }
    }
}

/// A lock-step closed loop waiting for a command publishes the awaited state again this often.
const LOCKSTEP_REPEAT: Duration = Duration::from_secs(1);

/// Absolute sleeps on CLOCK_MONOTONIC (the clock `Instant` reads on Linux), so a deadline is
/// never computed from a stale "now".
pub(super) struct MonotonicSleeper {
    base: Instant,
    base_ns: i128,
}

fn monotonic_ns() -> i128 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid pointer to a timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as i128 * 1_000_000_000 + ts.tv_nsec as i128
}

impl MonotonicSleeper {
    pub(super) fn start() -> Self {
        let base = Instant::now();
        let base_ns = monotonic_ns();
        Self { base, base_ns }
    }

    pub(super) fn elapsed_ns(&self, t: Instant) -> u64 {
        t.saturating_duration_since(self.base).as_nanos() as u64
    }

    pub(super) fn instant_at(&self, ns: u64) -> Instant {
        self.base + Duration::from_nanos(ns)
    }

    /// Sleeps until `deadline_ns` (its last `spin_ns` busy-waited), in slices of at most
    /// [`SLEEP_SLICE_NS`], and returns early once `stop` is set: a stop is seen within a slice
    /// whatever the period (`--rate 1e-9` included).
    pub(super) fn sleep_until(&self, deadline_ns: u64, spin_ns: u64, stop: &AtomicBool) {
        let wake_ns = deadline_ns.saturating_sub(spin_ns);
        loop {
            let now_ns = self.elapsed_ns(Instant::now());
            if now_ns >= wake_ns || stop.load(Ordering::Relaxed) {
                break;
            }
            let until_ns = self.base_ns + wake_ns.min(now_ns + SLEEP_SLICE_NS) as i128;
            let ts = libc::timespec {
                tv_sec: (until_ns / 1_000_000_000) as libc::time_t,
                tv_nsec: (until_ns % 1_000_000_000) as libc::c_long,
            };
            // SAFETY: valid timespec; EINTR just wakes us early, this loop copes with that.
            unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                );
            }
        }
        if spin_ns > 0 && !stop.load(Ordering::Relaxed) {
            let deadline = self.instant_at(deadline_ns);
            while Instant::now() < deadline {
                std::hint::spin_loop();
            }
        }
    }
}
