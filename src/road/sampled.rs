//! A road from samples (stamp [s], displacement [m]) arriving from a topic
//! (`road_source = topic`, the `road_profile` subscription), interpolated linearly.

use super::error::{non_negative, RoadQuantity as Q};
use super::{Road, RoadError};

/// Why [`SampledRoad::push`] refused a sample. The road is unchanged.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SampleRejection {
    /// The stamp is NaN or infinite.
    #[error("road sample rejected: stamp {stamp_s} s is not finite")]
    NonFiniteStamp {
        /// The stamp [s].
        stamp_s: f64,
    },
    /// The displacement is NaN or infinite.
    #[error("road sample at {stamp_s} s rejected: displacement {displacement_m} m is not finite")]
    NonFiniteDisplacement {
        /// The stamp [s].
        stamp_s: f64,
        /// The displacement [m].
        displacement_m: f64,
    },
    /// The stamp is older than the newest sample's.
    #[error("road sample rejected: stamp {stamp_s} s is older than the newest sample's, {newest_stamp_s} s (out of order)")]
    OutOfOrder {
        /// The stamp [s].
        stamp_s: f64,
        /// The newest accepted stamp [s].
        newest_stamp_s: f64,
    },
    /// The stamp is further ahead of the caller's 'now' than allowed (or 'now' is not finite).
    #[error("road sample rejected: stamp {stamp_s} s is more than {max_lead_s} s ahead of now, {now_s} s")]
    TooFarInFuture {
        /// The stamp [s].
        stamp_s: f64,
        /// The caller's current time [s].
        now_s: f64,
        /// The largest lead allowed [s].
        max_lead_s: f64,
    },
}

/// A fixed-capacity ring buffer of road samples, read as a piecewise-linear road.
///
/// - Before the first sample's stamp the road is 0 (static equilibrium, as INTERFACE.md asks
///   under `road_source = topic`).
/// - Between two samples it is interpolated linearly.
/// - After the newest sample it holds the newest value; [`SampledRoad::age_s`] says for how
///   long, so the caller can report a stale road.
///
/// [`SampledRoad::push`] accepts a sample unless (checked in this order) its stamp is not
/// finite, its displacement is not finite, its stamp is older than the newest sample's (out of
/// order), or its stamp is more than `max_lead_s` ahead of the `now_s` the caller passes. A
/// sample with the *same* stamp as the newest replaces the newest value (a correction).
/// When the buffer is full, the oldest sample is overwritten (counted by
/// [`SampledRoad::overwritten`]); query times before the oldest retained sample then read the
/// oldest value rather than 0. Query times advance monotonically in the loop, so the loop calls
/// [`SampledRoad::discard_before`] to drop samples it no longer needs.
///
/// Stamps, 'now' and query times must share one time base (e.g. ROS time in seconds, or run
/// time from 0 with the stamps shifted by the caller); f64 seconds keep sub-microsecond
/// resolution even for ROS epoch stamps (about 1.7e9 s).
///
/// All storage is allocated in [`SampledRoad::new`]: `push`, `discard_before` and
/// `displacement_m` never allocate. `displacement_m` is a binary search, O(log capacity).
#[derive(Debug, Clone, PartialEq)]
pub struct SampledRoad {
    stamps_s: Box<[f64]>,
    values_m: Box<[f64]>,
    /// Physical index of the oldest sample.
    head: usize,
    len: usize,
    max_lead_s: f64,
    overwritten: u64,
    /// Whether any sample was ever removed (overwritten or discarded).
    trimmed: bool,
}

impl SampledRoad {
    /// The default capacity [samples] (`road_topic_capacity`).
    pub const DEFAULT_CAPACITY: usize = 1024;
    /// The default largest lead of a stamp over 'now' [s] (`road_topic_max_lead`).
    pub const DEFAULT_MAX_LEAD_S: f64 = 1.0;

    /// An empty road holding up to `capacity` samples (at least 2), accepting stamps up to
    /// `max_lead_s` [s] (finite, >= 0) ahead of the caller's 'now'.
    pub fn new(capacity: usize, max_lead_s: f64) -> Result<Self, RoadError> {
        if capacity < 2 {
            return Err(RoadError::InvalidInteger {
                quantity: Q::TopicCapacity,
                value: i64::try_from(capacity).unwrap_or(i64::MAX),
                rule: "must be at least 2",
            });
        }
        let max_lead_s = non_negative(Q::TopicMaxLead, max_lead_s)?;
        Ok(Self {
            stamps_s: vec![0.0; capacity].into_boxed_slice(),
            values_m: vec![0.0; capacity].into_boxed_slice(),
            head: 0,
            len: 0,
            max_lead_s,
            overwritten: 0,
            trimmed: false,
        })
    }

    /// How many samples fit.
    pub fn capacity(&self) -> usize {
        self.stamps_s.len()
    }

    /// How many samples are held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no sample is held (none arrived yet).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The largest lead of a stamp over 'now' [s].
    pub fn max_lead_s(&self) -> f64 {
        self.max_lead_s
    }

    /// How many samples were overwritten because the buffer was full.
    pub fn overwritten(&self) -> u64 {
        self.overwritten
    }

    #[inline]
    fn physical(&self, logical: usize) -> usize {
        let i = self.head + logical;
        if i >= self.capacity() {
            i - self.capacity()
        } else {
            i
        }
    }

    #[inline]
    fn sample(&self, logical: usize) -> (f64, f64) {
        let i = self.physical(logical);
        (self.stamps_s[i], self.values_m[i])
    }

    /// The newest sample (stamp [s], displacement [m]), if any.
    pub fn newest(&self) -> Option<(f64, f64)> {
        (self.len > 0).then(|| self.sample(self.len - 1))
    }

    /// The oldest retained sample (stamp [s], displacement [m]), if any.
    pub fn oldest(&self) -> Option<(f64, f64)> {
        (self.len > 0).then(|| self.sample(0))
    }

    /// How long [s] the road at `t_s` has been held at the newest value: `t_s` minus the newest
    /// stamp, when positive; 0 while `t_s` is within the samples; `None` before any sample.
    pub fn age_s(&self, t_s: f64) -> Option<f64> {
        self.newest().map(|(stamp_s, _)| (t_s - stamp_s).max(0.0))
    }

    /// Adds a sample stamped `stamp_s` [s] with `displacement_m` [m], given the caller's current
    /// time `now_s` [s] (in the same time base). See the type's docs for the rules.
    pub fn push(
        &mut self,
        stamp_s: f64,
        displacement_m: f64,
        now_s: f64,
    ) -> Result<(), SampleRejection> {
        if !stamp_s.is_finite() {
            return Err(SampleRejection::NonFiniteStamp { stamp_s });
        }
        if !displacement_m.is_finite() {
            return Err(SampleRejection::NonFiniteDisplacement {
                stamp_s,
                displacement_m,
            });
        }
        if let Some((newest_stamp_s, _)) = self.newest() {
            if stamp_s < newest_stamp_s {
                return Err(SampleRejection::OutOfOrder {
                    stamp_s,
                    newest_stamp_s,
                });
            }
        }
        if now_s.is_nan() || stamp_s > now_s + self.max_lead_s {
            return Err(SampleRejection::TooFarInFuture {
                stamp_s,
                now_s,
                max_lead_s: self.max_lead_s,
            });
        }
        if let Some((newest_stamp_s, _)) = self.newest() {
            if stamp_s == newest_stamp_s {
                let i = self.physical(self.len - 1);
                self.values_m[i] = displacement_m;
                return Ok(());
            }
        }
        if self.len == self.capacity() {
            self.head = self.physical(1);
            self.len -= 1;
            self.overwritten += 1;
            self.trimmed = true;
        }
        let i = self.physical(self.len);
        self.stamps_s[i] = stamp_s;
        self.values_m[i] = displacement_m;
        self.len += 1;
        Ok(())
    }

    /// Drops the samples no query at or after `t_s` [s] needs: all but the newest sample stamped
    /// at or before `t_s`. Returns how many were dropped.
    pub fn discard_before(&mut self, t_s: f64) -> usize {
        let mut dropped = 0;
        while self.len >= 2 && self.sample(1).0 <= t_s {
            self.head = self.physical(1);
            self.len -= 1;
            dropped += 1;
        }
        if dropped > 0 {
            self.trimmed = true;
        }
        dropped
    }

    /// Forgets all samples (the road is 0 again until the next one).
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
        self.trimmed = false;
    }
}

impl Road for SampledRoad {
    fn displacement_m(&self, t_s: f64) -> f64 {
        if self.len == 0 {
            return 0.0;
        }
        let (first_s, first_m) = self.sample(0);
        if t_s.is_nan() || t_s < first_s {
            return if self.trimmed { first_m } else { 0.0 };
        }
        let (last_s, last_m) = self.sample(self.len - 1);
        if t_s >= last_s {
            return last_m;
        }
        // Invariant: stamp(lo) <= t < stamp(hi).
        let (mut lo, mut hi) = (0, self.len - 1);
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if self.sample(mid).0 <= t_s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (s0, v0) = self.sample(lo);
        let (s1, v1) = self.sample(hi);
        v0 + (v1 - v0) * ((t_s - s0) / (s1 - s0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_before_any_sample_then_interpolates_then_holds() {
        let mut road = SampledRoad::new(8, 1.0).unwrap();
        assert_eq!(road.displacement_m(5.0), 0.0);
        assert_eq!(road.age_s(5.0), None);
        road.push(1.0, 0.1, 1.0).unwrap();
        road.push(2.0, 0.3, 1.5).unwrap();
        road.push(4.0, -0.1, 3.5).unwrap();
        assert_eq!(road.displacement_m(0.5), 0.0);
        assert_eq!(road.displacement_m(1.0), 0.1);
        assert!((road.displacement_m(1.5) - 0.2).abs() < 1e-15);
        assert_eq!(road.displacement_m(2.0), 0.3);
        assert!((road.displacement_m(3.0) - 0.1).abs() < 1e-15);
        assert_eq!(road.displacement_m(4.0), -0.1);
        assert_eq!(road.displacement_m(10.0), -0.1);
        assert_eq!(road.age_s(10.0), Some(6.0));
        assert_eq!(road.age_s(3.0), Some(0.0));
    }

    #[test]
    fn rejections_leave_the_road_unchanged() {
        let mut road = SampledRoad::new(4, 0.5).unwrap();
        road.push(1.0, 0.1, 1.0).unwrap();
        let before = road.clone();
        assert!(matches!(
            road.push(f64::NAN, 0.1, 1.0),
            Err(SampleRejection::NonFiniteStamp { .. })
        ));
        assert!(matches!(
            road.push(f64::INFINITY, 0.1, 1.0),
            Err(SampleRejection::NonFiniteStamp { .. })
        ));
        assert!(matches!(
            road.push(2.0, f64::NAN, 2.0),
            Err(SampleRejection::NonFiniteDisplacement { .. })
        ));
        assert_eq!(
            road.push(0.5, 0.2, 1.0),
            Err(SampleRejection::OutOfOrder {
                stamp_s: 0.5,
                newest_stamp_s: 1.0
            })
        );
        assert_eq!(
            road.push(1.6, 0.2, 1.0),
            Err(SampleRejection::TooFarInFuture {
                stamp_s: 1.6,
                now_s: 1.0,
                max_lead_s: 0.5
            })
        );
        assert!(matches!(
            road.push(1.2, 0.2, f64::NAN),
            Err(SampleRejection::TooFarInFuture { .. })
        ));
        assert_eq!(road, before);
        // Exactly at the lead limit is accepted; a repeated stamp corrects the newest value.
        road.push(1.5, 0.2, 1.0).unwrap();
        road.push(1.5, 0.4, 1.0).unwrap();
        assert_eq!(road.len(), 2);
        assert_eq!(road.newest(), Some((1.5, 0.4)));
        let msg = SampleRejection::OutOfOrder {
            stamp_s: 0.5,
            newest_stamp_s: 1.0,
        }
        .to_string();
        assert!(
            msg.contains("0.5 s") && msg.contains("out of order"),
            "{msg}"
        );
    }

    #[test]
    fn full_buffer_overwrites_the_oldest() {
        let mut road = SampledRoad::new(3, 10.0).unwrap();
        for k in 0..5 {
            road.push(k as f64, k as f64 * 0.1, 0.0).unwrap();
        }
        assert_eq!(road.len(), 3);
        assert_eq!(road.overwritten(), 2);
        assert_eq!(road.oldest(), Some((2.0, 0.2)));
        // Before the oldest retained sample: the oldest value, not 0.
        assert_eq!(road.displacement_m(0.5), 0.2);
        assert!((road.displacement_m(3.5) - 0.35).abs() < 1e-15);
    }

    #[test]
    fn discard_keeps_what_later_queries_need() {
        let mut road = SampledRoad::new(16, 100.0).unwrap();
        for k in 0..10 {
            road.push(k as f64, (k * k) as f64, 0.0).unwrap();
        }
        assert_eq!(road.discard_before(4.5), 4);
        assert_eq!(road.oldest(), Some((4.0, 16.0)));
        assert_eq!(road.displacement_m(4.5), 20.5);
        assert_eq!(road.discard_before(4.5), 0);
        assert_eq!(road.discard_before(100.0), 5);
        assert_eq!(road.len(), 1);
        assert_eq!(road.displacement_m(100.0), 81.0);
        // Wrapping around the ring many times keeps interpolation right.
        let mut road = SampledRoad::new(4, 100.0).unwrap();
        for k in 0..100 {
            road.push(k as f64, k as f64, 0.0).unwrap();
            road.discard_before(k as f64 - 1.5);
            let t = k as f64 - 0.25;
            if k > 0 {
                assert!((road.displacement_m(t) - t).abs() < 1e-12, "k = {k}");
            }
        }
        road.clear();
        assert!(road.is_empty());
        assert_eq!(road.displacement_m(50.0), 0.0);
    }

    #[test]
    fn rejects_bad_construction_naming_the_parameter() {
        let err = SampledRoad::new(1, 1.0).unwrap_err();
        assert!(err.to_string().contains("road_topic_capacity = 1"), "{err}");
        let err = SampledRoad::new(8, -1.0).unwrap_err();
        assert!(
            err.to_string().contains("road_topic_max_lead = -1"),
            "{err}"
        );
    }
}
