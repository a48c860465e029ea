//! The fleet's loop (`run --cars N`): one thread steps every car each period on one
//! wall-clock schedule, so N cars cost one wake-up a period, not N. Each car keeps its own
//! [`Loop`] (model, road, queues, statistics, simulation control): the per-period body of the
//! single node's wall loop, run for every car in turn. Nothing here allocates or waits but the
//! sleep to the next deadline: cars arrive on a channel into room reserved for all of them.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::sync::Arc;
use std::time::Instant;

use super::clock::MonotonicSleeper;
use super::{ClockMode, Loop};
use crate::node::sched::{OverrunPolicy, Schedule, Wake};

/// A car handed to the fleet's loop: its loop and the flag it sets once it has taken its last
/// step.
pub struct FleetCar {
    /// The car's loop (built by [`super::build`], clock mode `wall`).
    pub the_loop: Loop,
    /// Set when the car has stopped.
    pub loop_done: Arc<AtomicBool>,
}

/// One car's state in the fleet's loop.
struct Running {
    car: FleetCar,
    /// Paused at the last period (a play rebases its time on the wall clock, as the single
    /// node's wall loop does when it starts again).
    was_paused: bool,
    done: bool,
}

impl Loop {
    /// The car joins the fleet's grid, its next step stamped `next_stamp_ns` (the ROS time of
    /// the fleet's next deadline), its initial parameters and damper recorded (what
    /// [`Loop::run`] does before its first step).
    fn fleet_join(&mut self, next_stamp_ns: i64) {
        self.rebase(next_stamp_ns);
        let stamp_ns = self.t0_ns.unwrap_or(0).max(0) as u64;
        self.last_stamp_ns = stamp_ns as i64;
        let initial = self.model.params().to_array();
        self.record(crate::record::RecordItem::Params {
            stamp_ns,
            values: initial,
        });
        self.record_mode();
    }

    /// Moves the time base so that the next step is stamped `next_stamp_ns`.
    fn rebase(&mut self, next_stamp_ns: i64) {
        let p = self.cfg.period_ns as i64;
        self.t0_ns = Some(next_stamp_ns - (self.step as i64 + 1) * p);
    }

    /// One period of the fleet for this car, woken at `woke` for the deadline `deadline_ns`:
    /// its commands and inputs, then the steps the schedule asks for (or, paused, one of the
    /// steps asked for, if any). Returns whether it was paused.
    fn fleet_period(
        &mut self,
        deadline_ns: u64,
        wake: &Wake,
        latency_ns: u64,
        clock: &MonotonicSleeper,
        grid_t0_ns: i64,
        was_paused: bool,
    ) -> bool {
        let started = Instant::now();
        self.count_wake(wake, latency_ns);
        self.apply_commands();
        if self.paused {
            let holding = self.budget == 0;
            self.io.sim.holding.store(holding, Ordering::Release);
            if !holding {
                self.take_inputs();
                self.step_on_grid(clock.instant_at(deadline_ns), false);
                self.budget -= 1;
            }
            return true;
        }
        if was_paused {
            self.io.sim.holding.store(false, Ordering::Release);
            // Played again: the time paused is not stepped through (as the single node's
            // wall loop starts again), and the car stays on the fleet's grid.
            self.rebase(grid_t0_ns + deadline_ns as i64);
        }
        self.step_wake(deadline_ns, wake, clock);
        self.io
            .stats
            .work_time
            .record(Instant::now().saturating_duration_since(started).as_nanos() as u64);
        false
    }
}

/// The fleet's loop: room for every car, reserved before the first step.
pub struct Fleet {
    running: Vec<Running>,
    n: usize,
}

impl Fleet {
    /// Room for `n` cars (the one allocation; dropping the fleet frees the cars).
    pub fn new(n: usize) -> Self {
        Self {
            running: Vec::with_capacity(n),
            n,
        }
    }

    /// Steps every car handed on `cars` each period of `period_ns` until every car has stopped
    /// and the channel is closed (every sender dropped). Cars join the schedule as they come,
    /// `n` at most. `publisher` (the thread that writes every car's samples) is woken once a
    /// period, after every car has stepped: the cars' own loops are given this thread to wake
    /// (a no-op, it never parks), so the publisher is not woken N times a period.
    pub fn run(
        &mut self,
        cars: &Receiver<FleetCar>,
        period_ns: u64,
        policy: OverrunPolicy,
        spin_ns: u64,
        stop: &AtomicBool,
        publisher: &std::thread::Thread,
    ) {
        let mut open = true;
        let mut schedule = Schedule::new(period_ns, policy);
        let clock = MonotonicSleeper::start();
        // The ROS time of the schedule's start, read next to its monotonic base: every car's
        // state of a period is stamped with the ROS time of that period's deadline.
        let grid_t0_ns = ros2_client::builtin_interfaces::Time::now().to_nanos();
        loop {
            while open {
                match cars.try_recv() {
                    Ok(mut car) if self.running.len() < self.n => {
                        debug_assert_eq!(car.the_loop.cfg.mode, ClockMode::Wall);
                        let next_ns = grid_t0_ns + schedule.next_deadline_ns() as i64;
                        car.the_loop.fleet_join(next_ns);
                        self.running.push(Running {
                            was_paused: car.the_loop.paused,
                            car,
                            done: false,
                        });
                    }
                    Ok(car) => car.loop_done.store(true, Ordering::Release), // more than room
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => open = false,
                }
            }
            if !open && self.running.iter().all(|r| r.done) {
                break;
            }
            let deadline_ns = schedule.next_deadline_ns();
            clock.sleep_until(deadline_ns, spin_ns, stop);
            let now_ns = clock.elapsed_ns(Instant::now());
            let wake = schedule.wake(now_ns);
            let latency_ns = now_ns.saturating_sub(deadline_ns);
            for r in self.running.iter_mut().filter(|r| !r.done) {
                let l = &mut r.car.the_loop;
                if l.done() {
                    // Its last step is taken: the commands left will never apply.
                    l.finish_commands();
                    r.done = true;
                    r.car.loop_done.store(true, Ordering::Release);
                    continue;
                }
                r.was_paused = l.fleet_period(
                    deadline_ns,
                    &wake,
                    latency_ns,
                    &clock,
                    grid_t0_ns,
                    r.was_paused,
                );
            }
            publisher.unpark();
        }
    }
}
