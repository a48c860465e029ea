//! A node recording made under simulation control, made replayable: its resets (from the
//! recorded events, [`crate::record::sim_events`]) at the steps the loop applied them, and its
//! inputs' times put on one continuous time line.
//!
//! A replay places each parameter set, road sample and command at a step by its time
//! (`t0 + step * period`). A time reset sends the stamps back to 0, and under the wall clock
//! a pause moves them on by its length, so the times alone would place inputs at wrong
//! steps. When the states show such a jump, each input's step is taken from the file's order
//! instead (the loop hands its items to the recorder in the order it takes them) and its
//! times are moved to where a run without jumps would have had them. Pauses are no lost
//! data: the steps go on without a gap, and nothing waits out the paused time.

use super::NodeRun;
use crate::record::sim_events::{self, SimReset};
use crate::record::{schema, ChannelSummary, RecordError, Recording, StateSeries};

/// Sets `run.resets` from the recorded events and, where the states' time base jumps, moves
/// the inputs' times onto one continuous time line (`run.t0_ns + step * period`).
pub(super) fn place(
    rec: &Recording,
    run: &mut NodeRun,
    state_channel: &ChannelSummary,
    states: &StateSeries,
    lock_step: bool,
) -> Result<(), RecordError> {
    let events = sim_events::read(rec)?;
    run.resets = sim_events::resets(&events);
    let p = run.period_ns as i64;
    // In lock-step the states carry the input's stamps, and parameter sets are stamped on
    // the step grid from 0 until a time reset moves it.
    let jumps = if lock_step {
        run.resets.iter().any(|r| r.time)
    } else {
        states
            .step
            .iter()
            .zip(&states.stamp_ns)
            .any(|(&n, &t)| t - n as i64 * p != run.t0_ns)
    };
    if !jumps {
        return Ok(());
    }
    let taken_at = |schema_name: &str| -> Result<Vec<u64>, RecordError> {
        match crate::record::optional(rec.find_channel(schema_name, None))? {
            Some(c) => sim_events::steps_taken_before(rec, state_channel.id, c.id),
            None => Ok(Vec::new()),
        }
    };
    let base = if lock_step { 0 } else { run.t0_ns };
    // A set taken at step count m is first used by state m + 1. The first set is the start's.
    let sets = taken_at(schema::SUSPENSION_PARAMS.name)?;
    for (change, &m) in run.param_changes.iter_mut().zip(sets.iter().skip(1)) {
        change.0 = base + (m as i64 + 1) * p;
    }
    if lock_step {
        return Ok(()); // its road and times are the states' own
    }
    let samples = taken_at(schema::ROAD_PROFILE.name)?;
    for (s, &m) in run.samples.iter_mut().zip(&samples) {
        let moved = run.t0_ns + m as i64 * p;
        s.1 += moved - s.0;
        s.0 = moved;
    }
    let commands = taken_at(schema::ACTUATOR_COMMAND.name)?;
    for (c, &m) in run.commands.iter_mut().zip(&commands) {
        let moved = run.t0_ns + m as i64 * p;
        c.stamp_ns += moved - c.taken_ns;
        c.taken_ns = moved;
    }
    Ok(())
}

/// The resets of a run, taken in step order as the replay goes.
pub(super) struct Resets<'a> {
    resets: &'a [SimReset],
    next: usize,
}

impl<'a> Resets<'a> {
    pub(super) fn new(resets: &'a [SimReset]) -> Self {
        Self { resets, next: 0 }
    }

    /// The resets applied at step count `k` (before state `k + 1`), merged: (state, time).
    pub(super) fn at(&mut self, k: u64) -> (bool, bool) {
        let (mut state, mut time) = (false, false);
        while let Some(r) = self.resets.get(self.next).filter(|r| r.after_step <= k) {
            state |= r.state;
            time |= r.time;
            self.next += 1;
        }
        (state, time)
    }
}
