//! Lock-free meters the node's threads share: a histogram of durations, a counter and a
//! high-water mark (plain atomics, fixed size, allocated once; written without locks or
//! allocation by the real-time loop). [`super::stats`] and [`super::actuator`] build their
//! statistics from them, so both import this room and neither imports the other back.

use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// Buckets of 100 ns up to 100 us, then of 10 us up to 100 ms, then one overflow bucket.
const FINE_NS: u64 = 100;
const FINE_BUCKETS: usize = 1_000;
const COARSE_NS: u64 = 10_000;
const COARSE_BUCKETS: usize = 9_990;
const BUCKETS: usize = FINE_BUCKETS + COARSE_BUCKETS + 1;

/// A histogram of durations [ns], lock-free, fixed size (allocated once).
pub struct Histogram {
    buckets: Box<[AtomicU64]>,
    count: AtomicU64,
    max_ns: AtomicU64,
    /// The largest value since the reader last took it ([`Histogram::period_since`]).
    period_max_ns: AtomicU64,
    sum_ns: AtomicU64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// An empty histogram.
    pub fn new() -> Self {
        Self {
            buckets: (0..BUCKETS).map(|_| AtomicU64::new(0)).collect(),
            count: AtomicU64::new(0),
            max_ns: AtomicU64::new(0),
            period_max_ns: AtomicU64::new(0),
            sum_ns: AtomicU64::new(0),
        }
    }

    fn index(ns: u64) -> usize {
        let fine_limit = FINE_NS * FINE_BUCKETS as u64;
        if ns < fine_limit {
            (ns / FINE_NS) as usize
        } else {
            let i = ((ns - fine_limit) / COARSE_NS) as usize;
            FINE_BUCKETS + i.min(COARSE_BUCKETS)
        }
    }

    /// Upper edge of bucket `i` [ns].
    fn upper_ns(i: usize) -> u64 {
        if i < FINE_BUCKETS {
            (i as u64 + 1) * FINE_NS
        } else {
            FINE_NS * FINE_BUCKETS as u64 + (i - FINE_BUCKETS + 1) as u64 * COARSE_NS
        }
    }

    /// Records one value. Never allocates or blocks.
    #[inline]
    pub fn record(&self, ns: u64) {
        self.buckets[Self::index(ns)].fetch_add(1, Relaxed);
        self.count.fetch_add(1, Relaxed);
        self.sum_ns.fetch_add(ns, Relaxed);
        self.max_ns.fetch_max(ns, Relaxed);
        self.period_max_ns.fetch_max(ns, Relaxed);
    }

    /// Values recorded.
    pub fn count(&self) -> u64 {
        self.count.load(Relaxed)
    }

    /// The largest value [ns].
    pub fn max_ns(&self) -> u64 {
        self.max_ns.load(Relaxed)
    }

    /// The mean [ns] (0 when empty).
    pub fn mean_ns(&self) -> f64 {
        let n = self.count();
        if n == 0 {
            0.0
        } else {
            self.sum_ns.load(Relaxed) as f64 / n as f64
        }
    }

    /// The `q` quantile (0..=1) [ns], as the upper edge of its bucket (so at most 100 ns high
    /// below 100 us, 10 us high above), capped at the maximum. 0 when empty.
    pub fn quantile_ns(&self, q: f64) -> u64 {
        quantile_of(
            self.buckets.iter().map(|b| b.load(Relaxed)),
            self.count(),
            q,
            self.max_ns(),
        )
    }

    /// The values recorded since `mark` was last moved (count, p50, p99, max), and moves it to
    /// now. For the one thread that publishes periods; never allocates.
    pub fn period_since(&self, mark: &mut HistogramMark) -> PeriodQuantiles {
        let max_ns = self.period_max_ns.swap(0, Relaxed);
        let mut count = 0;
        for ((b, seen), delta) in self
            .buckets
            .iter()
            .zip(mark.seen.iter_mut())
            .zip(mark.delta.iter_mut())
        {
            let now = b.load(Relaxed);
            *delta = now - *seen;
            *seen = now;
            count += *delta;
        }
        let q = |q: f64| quantile_of(mark.delta.iter().copied(), count, q, max_ns);
        PeriodQuantiles {
            count,
            p50_ns: q(0.5),
            p99_ns: q(0.99),
            max_ns: if count == 0 { 0 } else { max_ns },
        }
    }
}

/// The `q` quantile of a histogram given by its bucket counts (`n` in all) [ns]: the upper edge
/// of the bucket it falls in, capped at `max_ns` (the overflow bucket has no upper edge).
fn quantile_of(counts: impl Iterator<Item = u64>, n: u64, q: f64, max_ns: u64) -> u64 {
    if n == 0 {
        return 0;
    }
    let rank = ((q.clamp(0.0, 1.0) * n as f64).ceil() as u64).max(1);
    let mut seen = 0;
    for (i, c) in counts.enumerate() {
        seen += c;
        if seen >= rank {
            if i == BUCKETS - 1 {
                return max_ns;
            }
            return Histogram::upper_ns(i).min(max_ns);
        }
    }
    max_ns
}

/// A histogram's bucket counts at the last period's end, kept by the reader (allocated once).
pub struct HistogramMark {
    seen: Vec<u64>,
    delta: Vec<u64>,
}

impl Default for HistogramMark {
    fn default() -> Self {
        Self {
            seen: vec![0; BUCKETS],
            delta: vec![0; BUCKETS],
        }
    }
}

/// One period of a histogram [ns].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PeriodQuantiles {
    /// Values recorded in the period.
    pub count: u64,
    /// Median [ns].
    pub p50_ns: u64,
    /// 99th percentile [ns].
    pub p99_ns: u64,
    /// Largest [ns].
    pub max_ns: u64,
}

/// A counter.
#[derive(Default)]
pub struct Counter(AtomicU64);

impl Counter {
    /// Adds `n`.
    #[inline]
    pub fn add(&self, n: u64) {
        self.0.fetch_add(n, Relaxed);
    }
    /// Adds 1.
    #[inline]
    pub fn inc(&self) {
        self.add(1);
    }
    /// Keeps the larger of the value and `n` (a high-water mark).
    #[inline]
    pub fn max(&self, n: u64) {
        self.0.fetch_max(n, Relaxed);
    }
    /// Sets the value.
    #[inline]
    pub fn set(&self, n: u64) {
        self.0.store(n, Relaxed);
    }
    /// The value.
    pub fn get(&self) -> u64 {
        self.0.load(Relaxed)
    }
}

/// A high-water mark, kept since start and for the current period (the reader takes and resets
/// that one each period).
#[derive(Default)]
pub struct HighWater {
    total: AtomicU64,
    period: AtomicU64,
}

impl HighWater {
    /// Keeps the larger of the marks and `n`.
    #[inline]
    pub fn max(&self, n: u64) {
        self.total.fetch_max(n, Relaxed);
        self.period.fetch_max(n, Relaxed);
    }
    /// The mark since start.
    pub fn get(&self) -> u64 {
        self.total.load(Relaxed)
    }
    /// The mark of the period now ending; the next period starts from 0.
    pub fn take_period(&self) -> u64 {
        self.period.swap(0, Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_spread() {
        let h = Histogram::new();
        for ns in 1..=10_000u64 {
            h.record(ns * 10); // 10 ns .. 100 us, uniform
        }
        let p50 = h.quantile_ns(0.5);
        assert!((49_900..=50_100).contains(&p50), "{p50}");
        let p99 = h.quantile_ns(0.99);
        assert!((98_900..=99_100).contains(&p99), "{p99}");
        assert_eq!(h.max_ns(), 100_000);
        h.record(5_000_000_000); // overflow bucket
        assert_eq!(h.max_ns(), 5_000_000_000);
        assert_eq!(h.quantile_ns(1.0), 5_000_000_000);
    }

    #[test]
    fn empty_is_zero() {
        let h = Histogram::new();
        assert_eq!((h.quantile_ns(0.99), h.max_ns(), h.mean_ns()), (0, 0, 0.0));
    }
}
