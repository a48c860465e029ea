//! Actuator commands in the loop (INTERFACE.md "Closing the loop"): which command a step
//! applies, when it is stale, and the statistics of the closed loop.
//!
//! Rules, each counted (and reported once, with the reason, by the ROS thread):
//! - a command with a non-finite force (`active`, `damper_in_loop`) or a non-finite or negative
//!   damping (`semi_active`) is refused by the ROS thread before it reaches the loop;
//! - a command while the mode is not a closed loop is ignored;
//! - a command answering a step the loop has not computed yet (`step` in the future) is
//!   refused; so is one answering an older state than the latest command taken (out of
//!   order); one answering the same state replaces it (a correction); `step` 0 means "not
//!   known" and is taken in, without a delay measurement;
//! - a command taken in before step k+1 is computed applies to step k+1 and the steps after,
//!   whole (held over each step), until the next one or until it is older than
//!   `command_timeout` (ROS time, from its stamp, at the step's start): then the car is passive
//!   again (fallback), counted per step (`command_stale_steps`) and per episode;
//! - a mode switch drops the latest command (a force is no damping): the new mode starts from
//!   the fallback until its first command;
//! - in lock-step step k+1 is computed when the command answering k has arrived; nothing is
//!   ever stale there.
//!
//! Every command received ends in one count: `commands_received` + `commands_replayed` =
//! `commands_applied` + `commands_superseded` + `commands_rejected` +
//! `commands_dropped_queue_full` + `commands_never_applied` (taken or queued, but the run ended
//! or a mode switch or reset forgot it before a step applied it). `commands_replayed`: those a
//! replay (`run --replay`) took from its recording, by the same rules.
//!
//! The delay of a command is `applied step - step answered` (1 at best: the state k out, the
//! command answering it applied to step k+1), recorded once per command, when first applied.
//! The round trip is from the publication of state k to the node's receipt of the command
//! answering it [ns].

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::time::Instant;

use crate::model::Actuation;

use super::meters::{Counter, Histogram, HistogramMark, PeriodQuantiles};

/// A command on its way to the loop (already checked finite for its mode).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandIn {
    /// The command's stamp [ns, ROS time].
    pub stamp_ns: i64,
    /// The step of the state it answers (0: not known).
    pub step: u64,
    /// Force [N].
    pub force_n: f64,
    /// Damping [N s/m].
    pub damping_n_s_per_m: f64,
}

impl CommandIn {
    fn actuation(&self) -> Actuation {
        Actuation::Command {
            force_n: self.force_n,
            damping_n_s_per_m: self.damping_n_s_per_m,
        }
    }
}

/// Delays in steps: one bucket per step up to [`DELAY_BUCKETS`] - 2, then one for more.
const DELAY_BUCKETS: usize = 32;

/// A histogram of delays in whole steps, lock-free, fixed size.
pub struct StepHistogram {
    buckets: [AtomicU64; DELAY_BUCKETS],
    max: AtomicU64,
    period_max: AtomicU64,
}

impl Default for StepHistogram {
    fn default() -> Self {
        Self {
            buckets: std::array::from_fn(|_| AtomicU64::new(0)),
            max: AtomicU64::new(0),
            period_max: AtomicU64::new(0),
        }
    }
}

/// p50, p99 and max of delays in steps, and how many were 1, 2 and more steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct DelaySummary {
    /// Commands measured.
    pub count: u64,
    /// Median [steps].
    pub p50_steps: u64,
    /// 99th percentile [steps].
    pub p99_steps: u64,
    /// Largest [steps].
    pub max_steps: u64,
    /// Commands applied one step after the state they answer.
    pub one_step: u64,
    /// Two steps after.
    pub two_steps: u64,
    /// More.
    pub more_steps: u64,
}

impl StepHistogram {
    /// Records one delay. Never allocates or blocks.
    #[inline]
    pub fn record(&self, steps: u64) {
        self.buckets[(steps as usize).min(DELAY_BUCKETS - 1)].fetch_add(1, Relaxed);
        self.max.fetch_max(steps, Relaxed);
        self.period_max.fetch_max(steps, Relaxed);
    }

    fn summary(counts: &[u64; DELAY_BUCKETS], max: u64) -> DelaySummary {
        let count: u64 = counts.iter().sum();
        let q = |q: f64| {
            if count == 0 {
                return 0;
            }
            let rank = ((q * count as f64).ceil() as u64).max(1);
            let mut seen = 0;
            for (i, c) in counts.iter().enumerate() {
                seen += c;
                if seen >= rank {
                    return if i == DELAY_BUCKETS - 1 {
                        max
                    } else {
                        i as u64
                    };
                }
            }
            max
        };
        DelaySummary {
            count,
            p50_steps: q(0.5),
            p99_steps: q(0.99),
            max_steps: if count == 0 { 0 } else { max },
            one_step: counts[1],
            two_steps: counts[2],
            more_steps: counts[3..].iter().sum(),
        }
    }

    /// Since start.
    pub fn total(&self) -> DelaySummary {
        let counts = std::array::from_fn(|i| self.buckets[i].load(Relaxed));
        Self::summary(&counts, self.max.load(Relaxed))
    }

    /// Since the mark, which moves to now (for the one thread that publishes periods).
    pub fn period_since(&self, mark: &mut [u64; DELAY_BUCKETS]) -> DelaySummary {
        let counts = std::array::from_fn(|i| {
            let now = self.buckets[i].load(Relaxed);
            let d = now - mark[i];
            mark[i] = now;
            d
        });
        Self::summary(&counts, self.period_max.swap(0, Relaxed))
    }
}

/// Everything the closed loop counts.
#[derive(Default)]
pub struct CommandStats {
    /// Commands received from `~/actuator_command`.
    pub received: Counter,
    /// Commands a replay took from its recording (`run --replay`).
    pub replayed: Counter,
    /// Refused: a non-finite force or a non-finite or negative damping.
    pub rejected_invalid: Counter,
    /// Refused: answering a step not computed yet.
    pub rejected_future: Counter,
    /// Refused: answering an older state than the latest command taken.
    pub rejected_out_of_order: Counter,
    /// Ignored: the mode is not a closed loop.
    pub ignored_not_closed_loop: Counter,
    /// Dropped: the loop's input queue was full (a flood).
    pub dropped_queue_full: Counter,
    /// Commands taken in by the loop.
    pub taken: Counter,
    /// Taken, then applied by a step (at least one step took its force or damping).
    pub applied: Counter,
    /// Taken, then replaced by a later one before any step applied them (two answers within
    /// one step).
    pub superseded: Counter,
    /// Received (or replayed) but never applied: forgotten by a mode switch or a reset before a
    /// step applied it, or still the latest unapplied one, or still queued, when the run ended.
    pub never_applied: Counter,
    /// Steps computed with the fallback because the latest command was stale.
    pub stale_steps: Counter,
    /// Stale episodes: the latest command went stale (counted by the loop when it does).
    pub stale_episodes: Counter,
    /// Set by the loop while the latest command is stale.
    pub stale: AtomicBool,
    /// Delays [steps].
    pub delay: StepHistogram,
    /// State published -> command answering it received [ns].
    pub round_trip: Histogram,
    /// The step answered by the latest command the loop refused, and the loop's last computed
    /// step then (for the ROS thread's report).
    pub last_refused: (AtomicU64, AtomicU64),
    /// When the latest states were published (by the publisher thread).
    pub publish_times: PublishTimes,
}

/// A snapshot of the closed loop's statistics (totals, or one period).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct CommandReport {
    /// Commands received.
    pub commands_received: u64,
    /// Commands a replay took from its recording.
    pub commands_replayed: u64,
    /// Commands refused (invalid, future, out of order) or ignored (not a closed loop).
    pub commands_rejected: u64,
    /// Of them: invalid values.
    pub commands_rejected_invalid: u64,
    /// Of them: a future step.
    pub commands_rejected_future: u64,
    /// Of them: out of order.
    pub commands_rejected_out_of_order: u64,
    /// Of them: ignored, the mode not a closed loop.
    pub commands_ignored_not_closed_loop: u64,
    /// Commands dropped, input queue full.
    pub commands_dropped_queue_full: u64,
    /// Commands applied by at least one step.
    pub commands_applied: u64,
    /// Commands replaced by a later one before any step applied them.
    pub commands_superseded: u64,
    /// Commands never applied: forgotten by a mode switch or reset, or left when the run ended.
    pub commands_never_applied: u64,
    /// Steps computed with the fallback: the latest command was stale.
    pub command_stale_steps: u64,
    /// Times the latest command went stale.
    pub command_stale_episodes: u64,
    /// Delay [steps] p50.
    pub command_delay_p50_steps: u64,
    /// Delay [steps] p99.
    pub command_delay_p99_steps: u64,
    /// Delay [steps] max.
    pub command_delay_max_steps: u64,
    /// Commands applied one step after the state they answer.
    pub command_delay_one_step: u64,
    /// Two steps after.
    pub command_delay_two_steps: u64,
    /// More.
    pub command_delay_more_steps: u64,
    /// Round trip state published -> command received, p50 [us].
    pub command_round_trip_p50_us: f64,
    /// p99 [us].
    pub command_round_trip_p99_us: f64,
    /// max [us].
    pub command_round_trip_max_us: f64,
}

/// What the period reader keeps between periods (allocated once).
#[derive(Default)]
pub struct CommandMarks {
    received: u64,
    invalid: u64,
    future: u64,
    out_of_order: u64,
    ignored: u64,
    dropped: u64,
    stale_steps: u64,
    stale_episodes: u64,
    superseded: u64,
    applied: u64,
    never_applied: u64,
    replayed: u64,
    delay: [u64; DELAY_BUCKETS],
    round_trip: HistogramMark,
}

/// The counters of [`CommandStats::counts`].
const COUNTS: usize = 12;

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

impl CommandStats {
    fn report_of(
        counts: [u64; COUNTS],
        delay: DelaySummary,
        round_trip: PeriodQuantiles,
    ) -> CommandReport {
        let [received, invalid, future, out_of_order, ignored, dropped, stale_steps, episodes, superseded, applied, never_applied, replayed] =
            counts;
        CommandReport {
            commands_received: received,
            commands_replayed: replayed,
            commands_rejected: invalid + future + out_of_order + ignored,
            commands_rejected_invalid: invalid,
            commands_rejected_future: future,
            commands_rejected_out_of_order: out_of_order,
            commands_ignored_not_closed_loop: ignored,
            commands_dropped_queue_full: dropped,
            commands_applied: applied,
            commands_superseded: superseded,
            commands_never_applied: never_applied,
            command_stale_steps: stale_steps,
            command_stale_episodes: episodes,
            command_delay_p50_steps: delay.p50_steps,
            command_delay_p99_steps: delay.p99_steps,
            command_delay_max_steps: delay.max_steps,
            command_delay_one_step: delay.one_step,
            command_delay_two_steps: delay.two_steps,
            command_delay_more_steps: delay.more_steps,
            command_round_trip_p50_us: us(round_trip.p50_ns),
            command_round_trip_p99_us: us(round_trip.p99_ns),
            command_round_trip_max_us: us(round_trip.max_ns),
        }
    }

    fn counts(&self) -> [u64; COUNTS] {
        [
            self.received.get(),
            self.rejected_invalid.get(),
            self.rejected_future.get(),
            self.rejected_out_of_order.get(),
            self.ignored_not_closed_loop.get(),
            self.dropped_queue_full.get(),
            self.stale_steps.get(),
            self.stale_episodes.get(),
            self.superseded.get(),
            self.applied.get(),
            self.never_applied.get(),
            self.replayed.get(),
        ]
    }

    /// The totals since start.
    pub fn report(&self) -> CommandReport {
        let rt = &self.round_trip;
        let round_trip = PeriodQuantiles {
            count: rt.count(),
            p50_ns: rt.quantile_ns(0.5),
            p99_ns: rt.quantile_ns(0.99),
            max_ns: rt.max_ns(),
        };
        Self::report_of(self.counts(), self.delay.total(), round_trip)
    }

    /// The period since the marks, which move to now.
    pub fn period(&self, marks: &mut CommandMarks) -> CommandReport {
        let now = self.counts();
        let before = [
            &mut marks.received,
            &mut marks.invalid,
            &mut marks.future,
            &mut marks.out_of_order,
            &mut marks.ignored,
            &mut marks.dropped,
            &mut marks.stale_steps,
            &mut marks.stale_episodes,
            &mut marks.superseded,
            &mut marks.applied,
            &mut marks.never_applied,
            &mut marks.replayed,
        ];
        let mut delta = [0; COUNTS];
        for ((d, b), n) in delta.iter_mut().zip(before).zip(now) {
            *d = n - *b;
            *b = n;
        }
        let delay = self.delay.period_since(&mut marks.delay);
        let round_trip = self.round_trip.period_since(&mut marks.round_trip);
        Self::report_of(delta, delay, round_trip)
    }
}

/// Publication times of the latest states, written by the publisher thread and read by the ROS
/// thread when the command answering a state arrives (a ring indexed by step; an entry
/// overwritten by a later step reads as unknown).
pub struct PublishTimes {
    base: Instant,
    slots: Box<[(AtomicU64, AtomicU64)]>,
}

/// States whose publication times are kept: 4 s at 1 kHz.
const PUBLISH_TIMES: usize = 4096;

impl Default for PublishTimes {
    fn default() -> Self {
        Self::new(PUBLISH_TIMES)
    }
}

impl PublishTimes {
    /// A ring of `n` entries (allocated here, once).
    pub fn new(n: usize) -> Self {
        Self {
            base: Instant::now(),
            slots: (0..n.max(1))
                .map(|_| (AtomicU64::new(u64::MAX), AtomicU64::new(0)))
                .collect(),
        }
    }

    fn slot(&self, step: u64) -> &(AtomicU64, AtomicU64) {
        &self.slots[(step % self.slots.len() as u64) as usize]
    }

    /// State `step` was published at `at`.
    pub fn published(&self, step: u64, at: Instant) {
        let (s, t) = self.slot(step);
        s.store(u64::MAX, Relaxed);
        t.store(
            at.saturating_duration_since(self.base).as_nanos() as u64,
            Relaxed,
        );
        s.store(step, Relaxed);
    }

    /// The time from state `step`'s publication to `now` [ns], if it is still in the ring.
    pub fn since(&self, step: u64, now: Instant) -> Option<u64> {
        let (s, t) = self.slot(step);
        let at = t.load(Relaxed);
        (s.load(Relaxed) == step).then(|| {
            (now.saturating_duration_since(self.base).as_nanos() as u64).saturating_sub(at)
        })
    }
}

/// Why the loop refused a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// It answers a step the loop has not computed.
    Future,
    /// It answers an older state than the latest command taken.
    OutOfOrder,
    /// The mode is not a closed loop.
    NotClosedLoop,
}

/// The loop's side: the latest command and what the next step applies. No allocation.
#[derive(Debug, Default)]
pub struct Commands {
    latest: Option<CommandIn>,
    /// Whether the latest command's delay has been recorded.
    measured: bool,
}

impl Commands {
    /// Takes a command in before step `computed + 1` is computed (`computed` is the last step
    /// computed); refuses (and counts) one for a future step or out of order.
    pub fn take(
        &mut self,
        c: CommandIn,
        computed: u64,
        closed_loop: bool,
        stats: &CommandStats,
    ) -> Result<(), Refusal> {
        let refusal = if !closed_loop {
            stats.ignored_not_closed_loop.inc();
            Some(Refusal::NotClosedLoop)
        } else if c.step > computed {
            stats.rejected_future.inc();
            Some(Refusal::Future)
        } else if c.step != 0 && self.latest.is_some_and(|l| c.step < l.step) {
            stats.rejected_out_of_order.inc();
            Some(Refusal::OutOfOrder)
        } else {
            None
        };
        if let Some(r) = refusal {
            stats.last_refused.0.store(c.step, Relaxed);
            stats.last_refused.1.store(computed, Relaxed);
            return Err(r);
        }
        stats.taken.inc();
        if self.latest.is_some() && !self.measured {
            stats.superseded.inc();
        }
        self.latest = Some(c);
        self.measured = false;
        Ok(())
    }

    /// The step answered by the latest command taken, if any.
    pub fn latest_step(&self) -> Option<u64> {
        self.latest.map(|c| c.step)
    }

    /// What step `step` (about to be computed, starting at ROS time `start_ns`) applies: the
    /// latest command, or the fallback before the first and while it is stale (never under
    /// lock-step). Records the delay of a command the first time it is applied.
    pub fn actuation(
        &mut self,
        step: u64,
        start_ns: i64,
        timeout_ns: i64,
        lock_step: bool,
        stats: &CommandStats,
    ) -> Actuation {
        let Some(c) = self.latest else {
            stats.stale.store(false, Relaxed); // none yet (or forgotten by a switch): not stale
            return Actuation::Fallback;
        };
        if !lock_step && start_ns.saturating_sub(c.stamp_ns) > timeout_ns {
            stats.stale_steps.inc();
            if !stats.stale.swap(true, Relaxed) {
                stats.stale_episodes.inc();
            }
            return Actuation::Fallback;
        }
        stats.stale.store(false, Relaxed);
        if !self.measured {
            self.measured = true;
            stats.applied.inc();
            if c.step != 0 {
                stats.delay.record(step.saturating_sub(c.step));
            }
        }
        c.actuation()
    }

    /// Drops the latest command (a mode switch: the new mode starts from its fallback); one no
    /// step applied is counted never applied.
    pub fn clear(&mut self, stats: &CommandStats) {
        if self.latest.is_some() && !self.measured {
            stats.never_applied.inc();
        }
        self.latest = None;
        self.measured = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(step: u64, stamp_ns: i64, force_n: f64) -> CommandIn {
        CommandIn {
            stamp_ns,
            step,
            force_n,
            damping_n_s_per_m: 0.0,
        }
    }

    #[test]
    fn commands_apply_from_the_next_step_until_stale() {
        let stats = CommandStats::default();
        let mut c = Commands::default();
        assert_eq!(c.actuation(1, 0, 50, false, &stats), Actuation::Fallback);
        c.take(cmd(1, 1_000, 5.0), 1, true, &stats).unwrap();
        let want = Actuation::Command {
            force_n: 5.0,
            damping_n_s_per_m: 0.0,
        };
        assert_eq!(c.actuation(2, 1_000, 50, false, &stats), want);
        assert_eq!(c.actuation(3, 1_050, 50, false, &stats), want);
        // Older than the timeout at the step's start: the fallback, counted.
        assert_eq!(
            c.actuation(4, 1_051, 50, false, &stats),
            Actuation::Fallback
        );
        assert!(stats.stale.load(Relaxed));
        // Never stale in lock-step.
        assert_eq!(c.actuation(4, 9_999, 50, true, &stats), want);
        assert_eq!(stats.stale_steps.get(), 1);
        // One delay per command, when first applied: applied to 2, answering 1.
        assert_eq!(stats.delay.total().one_step, 1);
        assert_eq!(stats.delay.total().count, 1);
    }

    #[test]
    fn future_and_out_of_order_commands_are_refused_and_counted() {
        let stats = CommandStats::default();
        let mut c = Commands::default();
        assert_eq!(
            c.take(cmd(6, 0, 1.0), 5, true, &stats),
            Err(Refusal::Future)
        );
        c.take(cmd(5, 0, 1.0), 5, true, &stats).unwrap();
        assert_eq!(
            c.take(cmd(4, 0, 1.0), 5, true, &stats),
            Err(Refusal::OutOfOrder)
        );
        // The same state again: a correction; step 0: not known, taken.
        c.take(cmd(5, 0, 2.0), 5, true, &stats).unwrap();
        c.take(cmd(0, 0, 3.0), 5, true, &stats).unwrap();
        assert_eq!(
            c.take(cmd(5, 0, 1.0), 5, false, &stats),
            Err(Refusal::NotClosedLoop)
        );
        let r = stats.report();
        assert_eq!(
            (
                r.commands_rejected_future,
                r.commands_rejected_out_of_order,
                r.commands_ignored_not_closed_loop,
                r.commands_rejected
            ),
            (1, 1, 1, 3)
        );
        assert_eq!(stats.taken.get(), 3);
        // Taken, then the second and third superseded before any step; the last forgotten.
        c.clear(&stats);
        assert_eq!(c.actuation(6, 0, 50, false, &stats), Actuation::Fallback);
        let r = stats.report();
        assert_eq!(
            (
                r.commands_applied,
                r.commands_superseded,
                r.commands_never_applied
            ),
            (0, 2, 1)
        );
    }

    #[test]
    fn delay_quantiles_and_periods() {
        let h = StepHistogram::default();
        for _ in 0..98 {
            h.record(1);
        }
        h.record(2);
        h.record(200);
        let t = h.total();
        assert_eq!(
            (t.count, t.p50_steps, t.p99_steps, t.max_steps),
            (100, 1, 2, 200)
        );
        assert_eq!((t.one_step, t.two_steps, t.more_steps), (98, 1, 1));
        let mut mark = [0; DELAY_BUCKETS];
        assert_eq!(h.period_since(&mut mark).count, 100);
        h.record(3);
        let p = h.period_since(&mut mark);
        assert_eq!((p.count, p.max_steps, p.more_steps), (1, 3, 1));
    }

    #[test]
    fn publish_times_answer_for_the_steps_still_in_the_ring() {
        let times = PublishTimes::new(4);
        let t0 = Instant::now();
        times.published(7, t0);
        let later = t0 + std::time::Duration::from_micros(300);
        assert_eq!(times.since(7, later), Some(300_000));
        times.published(11, later); // the same slot: 7 is gone
        assert_eq!(times.since(7, later), None);
    }
}
