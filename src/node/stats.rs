//! Timing and input statistics shared between the node's threads: plain atomics, written
//! without locks or allocation (the real-time loop writes its own, the others read them for
//! `/diagnostics` and the report printed at exit).
//!
//! Two views: the totals since start ([`Stats::report`], printed at exit) and the last
//! publishing period ([`PeriodStats`], beside the totals on `/diagnostics`). The writers know
//! nothing of periods: the thread that publishes keeps, for each histogram, a copy of its
//! buckets at the last period's end (allocated once) and takes the difference; counters are
//! differences of totals; a maximum and a high-water mark are kept twice by the writer, the
//! period's copy swapped to 0 by the reader.

use std::time::Instant;

use super::meters::{Counter, HighWater, Histogram, HistogramMark};

/// Everything the node counts.
#[derive(Default)]
pub struct Stats {
    /// Lateness of each wake-up after its deadline [ns] (wall-clock mode).
    pub wake_latency: Histogram,
    /// From a sample's deadline to the end of its DDS write [ns].
    pub publish_latency: Histogram,
    /// Duration of the loop's work per wake-up (inputs, steps, queueing) [ns].
    pub work_time: Histogram,
    /// Model steps taken.
    pub steps: Counter,
    /// The stamp of the latest state computed [ns] (at the start: the first state's start):
    /// the run's time, for what the other threads record under `--clock fast` and lock-step,
    /// where the wall clock is not.
    pub last_stamp_ns: Counter,
    /// Late wake-ups (at least one tick missed).
    pub overruns: Counter,
    /// Ticks missed by late wake-ups (simulated at once under catch-up).
    pub missed_ticks: Counter,
    /// Ticks dropped under the skip policy.
    pub skipped_ticks: Counter,
    /// Samples dropped because the output queue was full.
    pub output_drops: Counter,
    /// High-water mark of the output queue.
    pub output_queue_max: HighWater,
    /// States published.
    pub published: Counter,
    /// The step of the newest state handed to DDS (written or failed), for simulation control:
    /// a stepping request is answered once its last state is out.
    pub last_published_step: Counter,
    /// DDS write errors.
    pub publish_errors: Counter,
    /// Road samples accepted into the loop.
    pub road_accepted: Counter,
    /// Road samples rejected: NaN or infinite.
    pub road_rejected_non_finite: Counter,
    /// Road samples rejected: larger than the road displacement limit.
    pub road_rejected_out_of_range: Counter,
    /// Road samples rejected: stamp not after the previous one.
    pub road_rejected_out_of_order: Counter,
    /// Road samples rejected: stamp too far in the future.
    pub road_rejected_future: Counter,
    /// Road samples dropped: the input queue was full (a flood).
    pub road_dropped_queue_full: Counter,
    /// Road samples that arrived while the road was not `topic` (ignored).
    pub road_ignored: Counter,
    /// Road samples dropped by the loop: its sample buffer was full.
    pub road_dropped_buffer_full: Counter,
    /// High-water mark of the road input queue.
    pub road_queue_max: HighWater,
    /// Steps whose road was held at the last sample because samples stopped coming (topic road).
    pub road_stale_steps: Counter,
    /// Parameter sets applied (services or suspension_params).
    pub params_applied: Counter,
    /// Parameter sets rejected.
    pub params_rejected: Counter,
    /// Steps whose outputs were not finite (the state was reset to the last good one).
    pub non_finite_steps: Counter,
    /// /clock messages received.
    pub clock_msgs: Counter,
    /// Items the recorder's queue had no room for.
    pub record_drops: Counter,
    /// Replayed inputs taken in after the step they were recorded at (the feeder fell behind).
    pub replay_late_inputs: Counter,
    /// The closed loop's actuator commands.
    pub commands: super::actuator::CommandStats,
}

/// A snapshot of the statistics, for printing and `/diagnostics`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    /// Model steps taken.
    pub steps: u64,
    /// Wake-up lateness p50 [us].
    pub wake_latency_p50_us: f64,
    /// Wake-up lateness p99 [us].
    pub wake_latency_p99_us: f64,
    /// Wake-up lateness max [us].
    pub wake_latency_max_us: f64,
    /// Work per wake-up p99 [us].
    pub work_time_p99_us: f64,
    /// Late wake-ups.
    pub overruns: u64,
    /// Ticks missed by late wake-ups.
    pub missed_ticks: u64,
    /// Ticks dropped (skip policy).
    pub skipped_ticks: u64,
    /// Output queue drops.
    pub output_drops: u64,
    /// Output queue high-water mark.
    pub output_queue_max: u64,
    /// States published.
    pub published: u64,
    /// DDS write errors.
    pub publish_errors: u64,
    /// Publish latency p50 [us].
    pub publish_latency_p50_us: f64,
    /// Publish latency p99 [us].
    pub publish_latency_p99_us: f64,
    /// Publish latency max [us].
    pub publish_latency_max_us: f64,
    /// Road samples accepted.
    pub road_accepted: u64,
    /// Road samples rejected as NaN/infinite.
    pub road_rejected_non_finite: u64,
    /// Road samples rejected as larger than the road displacement limit.
    pub road_rejected_out_of_range: u64,
    /// Road samples rejected as out of order.
    pub road_rejected_out_of_order: u64,
    /// Road samples rejected as too far in the future.
    pub road_rejected_future: u64,
    /// Road samples dropped, input queue full.
    pub road_dropped_queue_full: u64,
    /// Road samples ignored (road not `topic`).
    pub road_ignored: u64,
    /// Road samples dropped, loop buffer full.
    pub road_dropped_buffer_full: u64,
    /// Road input queue high-water mark.
    pub road_queue_max: u64,
    /// Steps with a stale (held) topic road.
    pub road_stale_steps: u64,
    /// Parameter sets applied.
    pub params_applied: u64,
    /// Parameter sets rejected.
    pub params_rejected: u64,
    /// Non-finite steps.
    pub non_finite_steps: u64,
    /// Items dropped on the way to the recorder (its queue was full).
    pub record_drops: u64,
    /// Replayed inputs taken in late (`run --replay`).
    pub replay_late_inputs: u64,
    /// The closed loop's actuator commands.
    #[serde(flatten)]
    pub commands: super::actuator::CommandReport,
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

impl Stats {
    /// A snapshot.
    pub fn report(&self) -> Report {
        Report {
            steps: self.steps.get(),
            wake_latency_p50_us: us(self.wake_latency.quantile_ns(0.5)),
            wake_latency_p99_us: us(self.wake_latency.quantile_ns(0.99)),
            wake_latency_max_us: us(self.wake_latency.max_ns()),
            work_time_p99_us: us(self.work_time.quantile_ns(0.99)),
            overruns: self.overruns.get(),
            missed_ticks: self.missed_ticks.get(),
            skipped_ticks: self.skipped_ticks.get(),
            output_drops: self.output_drops.get(),
            output_queue_max: self.output_queue_max.get(),
            published: self.published.get(),
            publish_errors: self.publish_errors.get(),
            publish_latency_p50_us: us(self.publish_latency.quantile_ns(0.5)),
            publish_latency_p99_us: us(self.publish_latency.quantile_ns(0.99)),
            publish_latency_max_us: us(self.publish_latency.max_ns()),
            road_accepted: self.road_accepted.get(),
            road_rejected_non_finite: self.road_rejected_non_finite.get(),
            road_rejected_out_of_range: self.road_rejected_out_of_range.get(),
            road_rejected_out_of_order: self.road_rejected_out_of_order.get(),
            road_rejected_future: self.road_rejected_future.get(),
            road_dropped_queue_full: self.road_dropped_queue_full.get(),
            road_ignored: self.road_ignored.get(),
            road_dropped_buffer_full: self.road_dropped_buffer_full.get(),
            road_queue_max: self.road_queue_max.get(),
            road_stale_steps: self.road_stale_steps.get(),
            params_applied: self.params_applied.get(),
            params_rejected: self.params_rejected.get(),
            non_finite_steps: self.non_finite_steps.get(),
            record_drops: self.record_drops.get(),
            replay_late_inputs: self.replay_late_inputs.get(),
            commands: self.commands.report(),
        }
    }
}

/// The statistics of one publishing period (the totals are in [`Report`]).
#[derive(Debug, Clone, serde::Serialize)]
pub struct PeriodReport {
    /// Length of the period [s].
    pub period_s: f64,
    /// Model steps taken in the period.
    pub period_steps: u64,
    /// Wake-up lateness p50 [us].
    pub period_wake_latency_p50_us: f64,
    /// Wake-up lateness p99 [us].
    pub period_wake_latency_p99_us: f64,
    /// Wake-up lateness max [us].
    pub period_wake_latency_max_us: f64,
    /// Work per wake-up p99 [us].
    pub period_work_time_p99_us: f64,
    /// Late wake-ups.
    pub period_overruns: u64,
    /// Ticks missed by late wake-ups.
    pub period_missed_ticks: u64,
    /// Ticks dropped (skip policy).
    pub period_skipped_ticks: u64,
    /// Output queue drops.
    pub period_output_drops: u64,
    /// Output queue high-water mark.
    pub period_output_queue_max: u64,
    /// Road input queue high-water mark.
    pub period_road_queue_max: u64,
    /// States published.
    pub period_published: u64,
    /// DDS write errors.
    pub period_publish_errors: u64,
    /// Publish latency p50 [us].
    pub period_publish_latency_p50_us: f64,
    /// Publish latency p99 [us].
    pub period_publish_latency_p99_us: f64,
    /// Publish latency max [us].
    pub period_publish_latency_max_us: f64,
    /// Items dropped on the way to the recorder.
    pub period_record_drops: u64,
    /// Steps whose state was not finite (each reset to the last finite state).
    pub period_non_finite_steps: u64,
    /// The closed loop's actuator commands in the period (keys prefixed `period_` on
    /// `/diagnostics`).
    #[serde(skip)]
    pub commands: super::actuator::CommandReport,
}

/// What the publishing thread keeps to cut the statistics into periods.
pub struct PeriodStats {
    wake: HistogramMark,
    work: HistogramMark,
    publish: HistogramMark,
    commands: super::actuator::CommandMarks,
    last: Report,
    since: Instant,
}

impl PeriodStats {
    /// Starts the first period now.
    pub fn new(stats: &Stats) -> Self {
        Self {
            wake: HistogramMark::default(),
            work: HistogramMark::default(),
            publish: HistogramMark::default(),
            commands: Default::default(),
            last: stats.report(),
            since: Instant::now(),
        }
    }

    /// Ends the current period: its statistics and the totals; the next period starts now.
    pub fn next(&mut self, stats: &Stats) -> (PeriodReport, Report) {
        let now = Instant::now();
        let wake = stats.wake_latency.period_since(&mut self.wake);
        let work = stats.work_time.period_since(&mut self.work);
        let publish = stats.publish_latency.period_since(&mut self.publish);
        let total = stats.report();
        let last = std::mem::replace(&mut self.last, total.clone());
        let period = PeriodReport {
            period_s: now.saturating_duration_since(self.since).as_secs_f64(),
            period_steps: total.steps - last.steps,
            period_wake_latency_p50_us: us(wake.p50_ns),
            period_wake_latency_p99_us: us(wake.p99_ns),
            period_wake_latency_max_us: us(wake.max_ns),
            period_work_time_p99_us: us(work.p99_ns),
            period_overruns: total.overruns - last.overruns,
            period_missed_ticks: total.missed_ticks - last.missed_ticks,
            period_skipped_ticks: total.skipped_ticks - last.skipped_ticks,
            period_output_drops: total.output_drops - last.output_drops,
            period_output_queue_max: stats.output_queue_max.take_period(),
            period_road_queue_max: stats.road_queue_max.take_period(),
            period_published: total.published - last.published,
            period_publish_errors: total.publish_errors - last.publish_errors,
            period_publish_latency_p50_us: us(publish.p50_ns),
            period_publish_latency_p99_us: us(publish.p99_ns),
            period_publish_latency_max_us: us(publish.max_ns),
            period_record_drops: total.record_drops - last.record_drops,
            period_non_finite_steps: total.non_finite_steps - last.non_finite_steps,
            commands: stats.commands.period(&mut self.commands),
        };
        self.since = now;
        (period, total)
    }
}

/// (key, value) pairs of a report's fields, for DiagnosticStatus values and the text report;
/// sorted by key (serde_json's map is): stable and easy to scan.
pub fn pairs(report: &impl serde::Serialize) -> Vec<(String, String)> {
    match serde_json::to_value(report) {
        Ok(serde_json::Value::Object(map)) => {
            map.into_iter().map(|(k, v)| (k, v.to_string())).collect()
        }
        _ => Vec::new(),
    }
}

impl Report {
    /// (key, value) pairs, see [`pairs`].
    pub fn pairs(&self) -> Vec<(String, String)> {
        pairs(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_period_sees_only_its_own_values_and_starts_again_from_zero() {
        let stats = Stats::default();
        let mut periods = PeriodStats::new(&stats);
        for _ in 0..99 {
            stats.wake_latency.record(1_950); // reported as its bucket's upper edge, 2 us
        }
        stats.wake_latency.record(80_000_000); // a stall
        stats.overruns.inc();
        stats.missed_ticks.add(80);
        stats.output_queue_max.max(50);
        let (first, total) = periods.next(&stats);
        assert_eq!(
            (
                first.period_wake_latency_p50_us,
                first.period_wake_latency_max_us
            ),
            (2.0, 80_000.0)
        );
        assert_eq!(
            (
                first.period_overruns,
                first.period_missed_ticks,
                first.period_output_queue_max
            ),
            (1, 80, 50)
        );
        for _ in 0..100 {
            stats.wake_latency.record(2_950);
        }
        stats.output_queue_max.max(3);
        let (second, total2) = periods.next(&stats);
        assert_eq!(
            (
                second.period_wake_latency_p99_us,
                second.period_wake_latency_max_us
            ),
            (2.95, 2.95)
        );
        assert_eq!(
            (
                second.period_overruns,
                second.period_missed_ticks,
                second.period_output_queue_max
            ),
            (0, 0, 3)
        );
        // the totals keep everything
        assert_eq!(
            (total.overruns, total2.overruns, total2.output_queue_max),
            (1, 1, 50)
        );
        assert_eq!(total2.wake_latency_max_us, 80_000.0);
        let (empty, _) = periods.next(&stats);
        assert_eq!(
            (
                empty.period_wake_latency_p99_us,
                empty.period_wake_latency_max_us,
                empty.period_steps
            ),
            (0.0, 0.0, 0)
        );
    }
}
