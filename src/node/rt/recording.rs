//! Recording from the loop: items handed to the recorder's queue, never waiting but in fast
//! mode.

use std::sync::atomic::Ordering;

use crate::model::{ModelError, Params};

use super::{ClockMode, Loop};

impl Loop {
    /// Hands an item to the recorder, if recording; a full queue drops it (counted), but in fast
    /// mode, where the loop waits for room instead (a fast replay takes a road sample every
    /// step: they filled the queue and were lost).
    #[inline]
    pub(super) fn record(&mut self, item: crate::record::RecordItem) {
        if self.cfg.mode == ClockMode::Fast {
            return self.record_waiting(item);
        }
        if let Some(r) = self.io.record.as_mut() {
            if r.try_push(item).is_err() {
                self.io.stats.record_drops.inc();
            }
        }
    }

    /// Hands an item to the recorder, waiting for room while the loop runs (fast mode, where
    /// no sample may be lost and no deadline can be missed).
    pub(super) fn record_waiting(&mut self, mut item: crate::record::RecordItem) {
        let Some(r) = self.io.record.as_mut() else {
            return;
        };
        loop {
            match r.try_push(item) {
                Ok(()) => return,
                Err(back) if !self.io.stop.load(Ordering::Relaxed) => {
                    item = back;
                    std::thread::yield_now();
                }
                Err(_) => {
                    self.io.stats.record_drops.inc();
                    return;
                }
            }
        }
    }

    /// Records an applied parameter set.
    pub(super) fn record_params(&mut self, applied: Result<(), ModelError>, p: Params) {
        if applied.is_ok() {
            let stamp_ns = self.next_stamp_ns();
            self.record(crate::record::RecordItem::Params {
                stamp_ns,
                values: p.to_array(),
            });
        }
    }

    /// Records the damper mode the steps from the next one on run with.
    pub(super) fn record_mode(&mut self) {
        let item = crate::record::RecordItem::Mode {
            stamp_ns: self.last_stamp_ns.max(0) as u64,
            from_step: self.step + 1,
            mode: self.model.mode(),
        };
        self.record(item);
    }
}
