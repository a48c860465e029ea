//! The tick schedule of the wall-clock loop: absolute deadlines `k * period` from the start, so
//! the loop never drifts (after an hour of 1 kHz the step count is exactly 3 600 000, whatever
//! the wake-up jitter).
//!
//! # Overrun policy
//! A wake-up later than the next tick's deadline is an *overrun* (one is counted per late
//! wake-up, with the number of ticks it missed). What happens to the missed ticks is chosen by
//! [`OverrunPolicy`]:
//! - [`OverrunPolicy::CatchUp`] (default): every missed tick is still simulated at once, back to
//!   back (a step costs well under a microsecond), so simulation time stays locked to the wall
//!   clock and the state stream has no gap; only the publishing of those samples bunches up.
//! - [`OverrunPolicy::Skip`]: missed ticks are dropped; the model takes one step per wake-up, so
//!   simulation time falls behind the wall clock by the skipped ticks (counted as
//!   `skipped_ticks`), and the next deadline stays on the original grid (no burst).

/// What to do with ticks missed by a late wake-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum OverrunPolicy {
    /// Simulate every missed tick at once (simulation time stays on the wall clock).
    #[default]
    CatchUp,
    /// Drop missed ticks (simulation time falls behind, no burst).
    Skip,
}

/// What a wake-up must do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    /// Model steps to run now (at least 1).
    pub steps: u64,
    /// Ticks whose deadline had already passed before the current one (0 when on time).
    pub missed_ticks: u64,
}

/// Absolute-deadline tick schedule with period `period_ns`, times in ns since the start.
#[derive(Debug, Clone)]
pub struct Schedule {
    period_ns: u64,
    next_tick: u64,
    policy: OverrunPolicy,
}

impl Schedule {
    /// Ticks at `period_ns`, 2 `period_ns`, ... (the first step ends one period after the start).
    pub fn new(period_ns: u64, policy: OverrunPolicy) -> Self {
        Self {
            period_ns: period_ns.max(1),
            next_tick: 1,
            policy,
        }
    }

    /// The next deadline [ns since start].
    pub fn next_deadline_ns(&self) -> u64 {
        self.next_tick * self.period_ns
    }

    /// Called on waking at `now_ns` (at or after the deadline): which steps to run, and moves
    /// the deadline on to the first tick still in the future.
    pub fn wake(&mut self, now_ns: u64) -> Wake {
        let due_ticks = (now_ns / self.period_ns).max(self.next_tick);
        let ticks = due_ticks - self.next_tick + 1;
        self.next_tick = due_ticks + 1;
        let missed_ticks = ticks - 1;
        let steps = match self.policy {
            OverrunPolicy::CatchUp => ticks,
            OverrunPolicy::Skip => 1,
        };
        Wake {
            steps,
            missed_ticks,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_time_wakes_step_once_and_never_drift() {
        let mut s = Schedule::new(1_000_000, OverrunPolicy::CatchUp);
        let mut steps = 0;
        for k in 1..=3_600_000u64 {
            let deadline = s.next_deadline_ns();
            assert_eq!(deadline, k * 1_000_000);
            // woken 0..900 us late, never a full period
            let w = s.wake(deadline + (k * 7919) % 900_000);
            assert_eq!(
                w,
                Wake {
                    steps: 1,
                    missed_ticks: 0
                }
            );
            steps += w.steps;
        }
        assert_eq!(steps, 3_600_000, "one hour at 1 kHz is exactly 3.6 M steps");
    }

    #[test]
    fn catch_up_runs_missed_ticks() {
        let mut s = Schedule::new(1_000, OverrunPolicy::CatchUp);
        assert_eq!(s.wake(1_000).steps, 1);
        // deadline 2000, woken at 5500: ticks 2,3,4,5 are due
        assert_eq!(
            s.wake(5_500),
            Wake {
                steps: 4,
                missed_ticks: 3
            }
        );
        assert_eq!(s.next_deadline_ns(), 6_000);
    }

    #[test]
    fn skip_drops_missed_ticks_and_keeps_the_grid() {
        let mut s = Schedule::new(1_000, OverrunPolicy::Skip);
        s.wake(1_000);
        assert_eq!(
            s.wake(5_500),
            Wake {
                steps: 1,
                missed_ticks: 3
            }
        );
        assert_eq!(s.next_deadline_ns(), 6_000);
    }

    #[test]
    fn early_wake_counts_as_the_due_tick() {
        let mut s = Schedule::new(1_000, OverrunPolicy::CatchUp);
        assert_eq!(
            s.wake(999),
            Wake {
                steps: 1,
                missed_ticks: 0
            }
        );
        assert_eq!(s.next_deadline_ns(), 2_000);
    }
}
