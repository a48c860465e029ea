//! `quarter-car run --replay FILE`: the live node driven by a recording instead of its input
//! topics. Publishing, `/diagnostics`, `/parameter_events`, `--record`, clock modes and
//! statistics are the node's own; only where the road samples and parameter sets come from
//! differs.
//!
//! The recording is read by [`crate::replay::read`] (the reader batch `quarter-car replay`
//! uses) and turned into a [`Plan`]: the node's start-up parameters and step, and the inputs
//! tagged with the step at which the recorded loop took them in ([`Input::Replayed`]). A
//! [`Feeder`] pushes them, in order, into the bounded input queue the `road_profile`
//! subscription uses otherwise, ahead of the loop: it fills the queue before the loop starts,
//! then keeps it filled from its own thread. A full queue makes the feeder wait, never the
//! loop; the loop holds an input popped early until its step, and counts one that came late
//! (`replay_late_inputs`: the feeder fell behind by the whole queue, 4 s at 1 kHz). Under
//! `--clock fast` the loop steps only as far as it has been fed, so nothing is ever late.
//!
//! What each kind of recording replays as:
//! - a node recording on the step grid (clock `wall`, `sim` or `fast`): its road source and
//!   parameters at start, each road sample and parameter change at its recorded step. The
//!   states are bit-identical to the recorded ones, step for step. Stamps are the replaying
//!   node's: the wall clock at its start plus `step * period` (ROS time, as INTERFACE.md says
//!   stamps are), or from 0 under `--clock fast`, as every fast run;
//! - a lock-step node recording: lock-step again, one step per recorded state's road value,
//!   each stamped with the recorded stamp (in lock-step the input's stamps are the time base),
//!   paced at the recorded stamps on the wall clock (or as fast as taken under `--clock
//!   fast`); bit-identical too;
//! - a batch recording (`simulate --out`): the road of its states as a `topic` road sampled
//!   every step (the batch run started each frequency from rest; the node runs them as one
//!   continuous run, so the states are not the batch run's);
//! - any numeric field of a topic (`--road-topic`, `--road-field`, as in `quarter-car replay`): a `topic` road of its
//!   samples, time 0 being the first sample, each taken one sample ahead of the step that
//!   needs it; the recorded first parameter set, if any.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::Thread;
use std::time::{Duration, Instant};

use ros2_client::ParameterValue;

use super::actuator::CommandIn;
use super::ring::Producer;
use super::rt::{ClockMode, Input, Replayed};
use crate::model::{Params, SuspensionMode};
use crate::record::RecordError;
use crate::replay::{NodeRun, ReadError, ReplayError, ReplayRoad};

/// Why a recording cannot be replayed by the node.
#[derive(Debug, thiserror::Error)]
pub enum FeedError {
    /// The file cannot be read.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The file holds no replay (as batch replay says it).
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A lock-step run the node cannot repeat.
    #[error("{path}: {why}")]
    LockStep {
        /// The file.
        path: std::path::PathBuf,
        /// Why not.
        why: LockStepRefusal,
    },
    /// A road topic of fewer than two samples.
    #[error("{path}: {}", ReplayError::TooFewSamples(*.samples))]
    TooFewSamples {
        /// The file.
        path: std::path::PathBuf,
        /// The samples it holds.
        samples: usize,
    },
    /// A road of no samples at all.
    #[error("{description}: no samples")]
    NoSamples {
        /// The road, as the plan describes it.
        description: String,
    },
    /// A clock the replay cannot run on.
    #[error("--replay runs on --clock wall (the recorded rate) or fast; {} is not possible: the steps follow the recording", format!("{:?}", .0).to_lowercase())]
    Clock(ClockMode),
}

/// Why the node cannot repeat a lock-step run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum LockStepRefusal {
    /// An open-loop run whose damper changed at run time.
    #[error("a lock-step run whose damper changed at run time ({mode} from step {from_step}): --replay repeats the damper changes of a lock-step run only when it is a closed loop throughout")]
    DamperChanged {
        /// The mode it changed to.
        mode: &'static str,
        /// The first step run with it.
        from_step: u64,
    },
    /// A closed-loop run that switched to an open-loop damper.
    #[error("a lock-step run switched out of the closed loop ({mode} from step {from_step}): the open lock-step steps on road samples the recording does not hold as they came, so --replay cannot repeat it")]
    LeftClosedLoop {
        /// The mode it changed to.
        mode: &'static str,
        /// The first step run with it.
        from_step: u64,
    },
}

/// A replay, ready to run.
pub struct Plan {
    /// Step [ns] (the recording's, for this program's own recordings).
    pub period_ns: u64,
    /// States the recording makes.
    pub steps: u64,
    /// Whether the node runs lock-step (a lock-step recording).
    pub lock_step: bool,
    /// Start-up parameters, before the command line's (which win).
    pub parameters: Vec<(String, ParameterValue)>,
    /// Parameter changes: (the loop's step count when it takes it, set), for the ROS side to
    /// announce on `/parameter_events` once the loop has taken it.
    pub param_changes: Vec<(u64, Params)>,
    /// Damper changes (mode or settings): (the loop's step count when it takes it, damper), for
    /// the ROS side to announce on `/parameter_events` and put in its parameter store once the
    /// loop has taken it, as a live change is.
    pub damper_changes: Vec<(u64, SuspensionMode)>,
    /// `command_timeout` changes: (the loop's step count when it takes it, timeout [ns]), for
    /// the ROS side to put in its store and announce, as a damper change.
    pub timeout_changes: Vec<(u64, i64)>,
    /// The recorded run's simulation-control events (its resets are replayed as inputs), for
    /// the ROS side to announce on `/diagnostics` once the loop is there, so that the
    /// replay's own recording marks them too.
    pub sim_events: Vec<crate::record::sim_events::SimEvent>,
    /// What is replayed, for the log.
    pub description: String,
    /// The inputs.
    pub feeder: Feeder,
}

/// `ceil(a / b)` for `b > 0`.
fn ceil_div(a: i64, b: i64) -> i64 {
    a.div_euclid(b) + i64::from(a.rem_euclid(b) != 0)
}

impl Plan {
    /// Reads `path` (`topic` and `field` as `quarter-car replay --road-topic/--road-field`);
    /// `period_ns` is the node's step for a recording that has none of its own. Errors name the
    /// file and what is wrong, as batch replay's do.
    pub fn read(
        path: &std::path::Path,
        topic: Option<&str>,
        field: Option<&str>,
        period_ns: u64,
    ) -> Result<Plan, FeedError> {
        let rec = crate::record::Recording::open(path)?;
        let recorded = crate::replay::read(&rec, topic, field)?;
        let name = path.display();
        match recorded.road {
            ReplayRoad::Node(run) => {
                let parameters = node_parameters(recorded.node_parameters);
                let sim_events = crate::record::sim_events::read(&rec)?;
                Ok(Plan {
                    sim_events,
                    ..Self::grid(run, parameters, recorded.description)
                })
            }
            ReplayRoad::LockStep(run) => {
                let parameters = node_parameters(recorded.node_parameters);
                let sim_events = crate::record::sim_events::read(&rec)?;
                let plan =
                    Self::lock_step(run, parameters, recorded.description).map_err(|why| {
                        FeedError::LockStep {
                            path: path.to_path_buf(),
                            why,
                        }
                    })?;
                Ok(Plan { sim_events, ..plan })
            }
            ReplayRoad::BatchSine { template, .. } => {
                let period_ns = (template.dt_s * 1e9).round() as u64;
                let (_, states) = rec.states(None)?;
                let samples: Vec<(i64, f64)> = states
                    .step
                    .iter()
                    .zip(&states.road_displacement_m)
                    .map(|(&n, &r)| (n as i64 * period_ns as i64, r))
                    .collect();
                let description = format!(
                    "the road of {name}'s {} batch states, as one continuous run",
                    samples.len()
                );
                Self::samples(&samples, period_ns, &recorded.params, description)
            }
            ReplayRoad::Samples(samples) => {
                if samples.len() < 2 {
                    return Err(FeedError::TooFewSamples {
                        path: path.to_path_buf(),
                        samples: samples.len(),
                    });
                }
                let samples: Vec<(i64, f64)> = samples
                    .iter()
                    .map(|&(t_s, r)| ((t_s * 1e9).round() as i64, r))
                    .collect();
                Self::samples(&samples, period_ns, &recorded.params, recorded.description)
            }
        }
    }

    /// The clock the replay runs on, given the one asked for: lock-step for a lock-step
    /// recording (paced by the feeder), else `wall` or `fast`.
    pub fn clock(&self, asked: ClockMode) -> Result<ClockMode, FeedError> {
        match (self.lock_step, asked) {
            (true, _) => Ok(ClockMode::LockStep),
            (false, ClockMode::Wall | ClockMode::Fast) => Ok(asked),
            (false, other) => Err(FeedError::Clock(other)),
        }
    }

    /// A node run on the step grid: each input at the step it was taken at (as
    /// [`crate::replay::replay`] takes them).
    fn grid(run: NodeRun, parameters: Vec<(String, ParameterValue)>, description: String) -> Plan {
        let p = run.period_ns as i64;
        let step_at = |t_ns: i64| ceil_div(t_ns - run.t0_ns, p).max(0) as u64;
        let mut tagged: Vec<(u64, Replayed)> = run
            .samples
            .iter()
            .map(|&(taken_ns, stamp_ns, r_m)| {
                (
                    step_at(taken_ns),
                    Replayed::Road {
                        from_start_ns: stamp_ns - run.t0_ns,
                        r_m,
                    },
                )
            })
            .collect();
        // A set first used by state n (stamped t0 + n p) is taken at step count n - 1.
        let param_changes: Vec<(u64, Params)> = run
            .param_changes
            .iter()
            .map(|&(stamp_ns, set)| (step_at(stamp_ns).saturating_sub(1), set))
            .collect();
        tagged.extend(
            param_changes
                .iter()
                .map(|&(k, set)| (k, Replayed::Params(set))),
        );
        // A change of damper from step n at step count n - 1, before that count's commands.
        let damper_changes = damper_changes(&run);
        tagged.extend(
            damper_changes
                .iter()
                .map(|&(k, mode)| (k, Replayed::Damper(mode))),
        );
        // A change of `command_timeout` from step n at step count n - 1, as a damper change.
        let timeout_changes: Vec<(u64, i64)> = run
            .timeout_changes
            .iter()
            .map(|&(from, ns)| (from.saturating_sub(1), ns))
            .collect();
        tagged.extend(
            timeout_changes
                .iter()
                .map(|&(k, ns)| (k, Replayed::CommandTimeout(ns))),
        );
        // A command taken after state n (its log_time that state's stamp) at step count n.
        tagged.extend(run.commands.iter().map(|c| {
            (
                step_at(c.taken_ns),
                Replayed::Command(CommandIn {
                    stamp_ns: c.stamp_ns - run.t0_ns,
                    step: c.step,
                    force_n: c.force_n,
                    damping_n_s_per_m: c.damping_n_s_per_m,
                }),
            )
        }));
        let mut items: Vec<Input> = in_step_order(tagged, &run.resets, |_, what| what)
            .into_iter()
            .map(|(take_at, what)| Input::Replayed { take_at, what })
            .collect();
        items.push(Input::Replayed {
            take_at: u64::MAX,
            what: Replayed::End,
        });
        Plan {
            period_ns: run.period_ns,
            steps: run.steps,
            lock_step: false,
            parameters,
            param_changes,
            damper_changes,
            timeout_changes,
            sim_events: Vec::new(),
            description,
            feeder: Feeder {
                items,
                due_ns: None,
                next: 0,
            },
        }
    }

    /// A lock-step run: one road sample per step, each parameter set queued just before the
    /// sample of the step that first used it.
    fn lock_step(
        run: NodeRun,
        parameters: Vec<(String, ParameterValue)>,
        description: String,
    ) -> Result<Plan, LockStepRefusal> {
        let p = run.period_ns as i64;
        // In lock-step a set first used by state n is stamped n p (the loop has no time base).
        let param_changes: Vec<(u64, Params)> = run
            .param_changes
            .iter()
            .map(|&(stamp_ns, set)| ((ceil_div(stamp_ns, p) - 1).max(0) as u64, set))
            .collect();
        let first_stamp = run.samples.first().map_or(0, |s| s.1);
        if matches!(run.mode, SuspensionMode::ClosedLoop(_)) {
            return Self::lock_step_closed(run, parameters, param_changes, description);
        }
        // Each step count's parameter sets, then the sample of the step after it; all due at
        // that sample's recorded stamp.
        let mut tagged: Vec<(u64, Input)> = param_changes
            .iter()
            .map(|&(take_at, set)| {
                let what = Replayed::Params(set);
                (take_at, Input::Replayed { take_at, what })
            })
            .collect();
        for (k, &(_, stamp_ns, r_m)) in run.samples.iter().enumerate() {
            tagged.push((k as u64, Input::Road { stamp_ns, r_m }));
        }
        let tagged = in_step_order(tagged, &run.resets, |take_at, what| Input::Replayed {
            take_at,
            what,
        });
        let last = run.samples.len().saturating_sub(1);
        let due_ns = tagged
            .iter()
            .map(|&(k, _)| {
                let stamp_ns = run.samples.get((k as usize).min(last)).map_or(0, |s| s.1);
                (stamp_ns - first_stamp).max(0) as u64
            })
            .collect();
        let items = tagged.into_iter().map(|(_, i)| i).collect();
        if let Some(m) = run.mode_changes.first() {
            return Err(LockStepRefusal::DamperChanged {
                mode: m.mode.name(),
                from_step: m.from_step,
            });
        }
        Ok(Plan {
            period_ns: run.period_ns,
            steps: run.samples.len() as u64,
            lock_step: true,
            parameters,
            param_changes,
            damper_changes: Vec::new(),
            timeout_changes: Vec::new(),
            sim_events: Vec::new(),
            description,
            feeder: Feeder {
                items,
                due_ns: Some(due_ns),
                next: 0,
            },
        })
    }

    /// A lock-step closed loop: each step's inputs held until the loop's step count they were
    /// taken at (parameter sets, damper changes, then the commands answering that state), the
    /// road sample of the next step after them (a `topic` road; a generated one is the
    /// node's own). Each step count's inputs are due at the recorded stamp of its state.
    fn lock_step_closed(
        run: NodeRun,
        parameters: Vec<(String, ParameterValue)>,
        param_changes: Vec<(u64, Params)>,
        description: String,
    ) -> Result<Plan, LockStepRefusal> {
        let topic_road = run.road.sampled().is_some();
        let open = run
            .mode_changes
            .iter()
            .find(|m| !matches!(m.mode, SuspensionMode::ClosedLoop(_)));
        if let Some(m) = open {
            return Err(LockStepRefusal::LeftClosedLoop {
                mode: m.mode.name(),
                from_step: m.from_step,
            });
        }
        // The loop's step count when each command was taken: the latest state stamped at or
        // before its log_time.
        let stamps: Vec<i64> = run.samples.iter().map(|s| s.1).collect();
        let count_at = |t_ns: i64| stamps.partition_point(|&s| s <= t_ns) as u64;
        let mut tagged: Vec<(u64, Input)> = Vec::new();
        for &(take_at, set) in &param_changes {
            tagged.push((
                take_at,
                Input::Replayed {
                    take_at,
                    what: Replayed::Params(set),
                },
            ));
        }
        let damper_changes = damper_changes(&run);
        for &(take_at, mode) in &damper_changes {
            let what = Replayed::Damper(mode);
            tagged.push((take_at, Input::Replayed { take_at, what }));
        }
        for c in &run.commands {
            let take_at = count_at(c.taken_ns);
            let what = Replayed::Command(CommandIn {
                stamp_ns: c.stamp_ns,
                step: c.step,
                force_n: c.force_n,
                damping_n_s_per_m: c.damping_n_s_per_m,
            });
            tagged.push((take_at, Input::Replayed { take_at, what }));
        }
        if topic_road {
            // Sample k + 1 is stepped over from step count k on (after that count's command).
            for (k, &(_, stamp_ns, r_m)) in run.samples.iter().enumerate() {
                tagged.push((k as u64, Input::Road { stamp_ns, r_m }));
            }
        }
        let tagged = in_step_order(tagged, &run.resets, |take_at, what| Input::Replayed {
            take_at,
            what,
        });
        let first_stamp = run.samples.first().map_or(0, |s| s.1);
        let p = run.period_ns as i64;
        let due_of = |k: u64| match k {
            0 => 0,
            k => run
                .samples
                .get(k as usize - 1)
                .map_or(k as i64 * p, |s| s.1 - first_stamp + p)
                .max(0) as u64,
        };
        let due_ns = tagged.iter().map(|&(k, _)| due_of(k)).collect();
        let mut items: Vec<Input> = tagged.into_iter().map(|(_, i)| i).collect();
        items.push(Input::Replayed {
            take_at: u64::MAX,
            what: Replayed::End,
        });
        let mut due_ns: Vec<u64> = due_ns;
        due_ns.push(due_ns.last().copied().unwrap_or(0));
        Ok(Plan {
            period_ns: run.period_ns,
            steps: run.samples.len() as u64,
            lock_step: true,
            parameters,
            param_changes,
            damper_changes,
            // Nothing is stale in lock-step: the timeout does not act there.
            timeout_changes: Vec::new(),
            description,
            feeder: Feeder {
                items,
                due_ns: Some(due_ns),
                next: 0,
            },
            sim_events: Vec::new(),
        })
    }

    /// A `topic` road of samples (time since the start [ns], r [m]): sample `i` is taken at the
    /// step in which the road passes sample `i - 1`, so the span of every step lies between
    /// samples the road already holds.
    fn samples(
        samples: &[(i64, f64)],
        period_ns: u64,
        params: &Params,
        description: String,
    ) -> Result<Plan, FeedError> {
        let p = period_ns as i64;
        let Some(&(last_ns, _)) = samples.last() else {
            return Err(FeedError::NoSamples { description });
        };
        let mut items: Vec<Input> = samples
            .iter()
            .enumerate()
            .map(|(i, &(t_ns, r_m))| {
                let take_at = if i == 0 {
                    0
                } else {
                    (samples[i - 1].0.max(0) / p) as u64
                };
                Input::Replayed {
                    take_at,
                    what: Replayed::Road {
                        from_start_ns: t_ns,
                        r_m,
                    },
                }
            })
            .collect();
        items.push(Input::Replayed {
            take_at: u64::MAX,
            what: Replayed::End,
        });
        let mut parameters = vec![(
            "road_source".to_string(),
            ParameterValue::String("topic".into()),
        )];
        parameters.extend(super::params::physical_updates(params.to_array()));
        Ok(Plan {
            period_ns,
            steps: (last_ns.max(0) / p) as u64,
            lock_step: false,
            parameters,
            param_changes: Vec::new(),
            damper_changes: Vec::new(),
            timeout_changes: Vec::new(),
            sim_events: Vec::new(),
            description,
            feeder: Feeder {
                items,
                due_ns: None,
                next: 0,
            },
        })
    }
}

/// The damper's changes of a node run, each at the loop's step count that takes it in: a
/// change from step n at count n - 1.
fn damper_changes(run: &NodeRun) -> Vec<(u64, SuspensionMode)> {
    run.mode_changes
        .iter()
        .map(|m| (m.from_step.saturating_sub(1), m.mode))
        .collect()
}

/// A plan's inputs, each tagged with the loop's step count to take it at, in that order
/// (stable: each kind keeps its order), with simulation control's recorded resets spliced in
/// ahead of the other inputs of their step count: the loop applies a reset before it takes
/// that count's inputs (a command taken then answers the state after it). The one place every
/// node plan (the grid and both lock-step ones) takes the resets in; `wrap` makes an input of
/// a replayed one and its step count.
fn in_step_order<T>(
    mut tagged: Vec<(u64, T)>,
    resets: &[crate::record::sim_events::SimReset],
    wrap: impl Fn(u64, Replayed) -> T,
) -> Vec<(u64, T)> {
    let resets = resets.iter().map(|r| {
        let what = Replayed::Reset {
            state: r.state,
            time: r.time,
        };
        (r.after_step, wrap(r.after_step, what))
    });
    tagged.splice(0..0, resets);
    tagged.sort_by_key(|&(k, _)| k);
    tagged
}

/// A node recording's start-up parameters, but `use_sim_time`: the replay's clock is its own.
fn node_parameters(
    map: Option<std::collections::BTreeMap<String, ParameterValue>>,
) -> Vec<(String, ParameterValue)> {
    map.unwrap_or_default()
        .into_iter()
        .filter(|(n, _)| n != super::params::USE_SIM_TIME)
        .collect()
}

/// Pushes a replay's inputs into the loop's input queue, in order.
pub struct Feeder {
    items: Vec<Input>,
    /// Lock-step: when each item is due, since the first sample [ns].
    due_ns: Option<Vec<u64>>,
    next: usize,
}

/// How long the feeder sleeps when the queue is full: from the shortest, doubled while it
/// stays full, up to the longest (a queue of 4096 takes 4 s to drain at 1 kHz, but a few ms
/// under `--clock fast`).
const FULL_WAIT_MIN: Duration = Duration::from_micros(200);
const FULL_WAIT_MAX: Duration = Duration::from_millis(20);

impl Feeder {
    /// Pushes what fits now; call it before the loop starts, so the first steps' inputs are
    /// there in time. Lock-step items are left to [`Feeder::run`]'s pacing (the first ones are
    /// due at once anyway).
    pub fn fill(&mut self, queue: &mut Producer<Input>) -> usize {
        let start = self.next;
        if self.due_ns.is_none() {
            while self.next < self.items.len() && queue.try_push(self.items[self.next]).is_ok() {
                self.next += 1;
            }
        }
        self.next - start
    }

    /// Feeds the rest until done or `stop`: keeps the queue filled (waiting while it is full);
    /// lock-step items go out at their recorded time since the start when `paced`, else as
    /// fast as the loop takes them. Wakes the loop after each push in lock-step (it parks
    /// waiting for a sample).
    pub fn run(
        mut self,
        mut queue: Producer<Input>,
        loop_thread: Thread,
        stop: Arc<AtomicBool>,
        paced: bool,
    ) {
        let started = Instant::now();
        let mut wait = FULL_WAIT_MIN;
        let mut full = |pushed: bool| {
            wait = if pushed {
                FULL_WAIT_MIN
            } else {
                (wait * 2).min(FULL_WAIT_MAX)
            };
            if !pushed {
                std::thread::sleep(wait);
            }
        };
        while self.next < self.items.len() && !stop.load(Ordering::Relaxed) {
            if let Some(due) = &self.due_ns {
                if paced {
                    let at = started + Duration::from_nanos(due[self.next]);
                    let now = Instant::now();
                    if at > now {
                        std::thread::sleep((at - now).min(Duration::from_millis(50)));
                        continue;
                    }
                }
                let pushed = queue.try_push(self.items[self.next]).is_ok();
                if pushed {
                    self.next += 1;
                    loop_thread.unpark();
                }
                full(pushed);
            } else {
                let pushed = self.fill(&mut queue) > 0;
                full(pushed);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::RoadSource;

    fn take_ats(items: &[Input]) -> Vec<u64> {
        items
            .iter()
            .map(|i| {
                if let Input::Replayed { take_at, .. } = i {
                    *take_at
                } else {
                    u64::MAX - 1
                }
            })
            .collect()
    }

    #[test]
    fn grid_inputs_are_tagged_with_the_step_the_recorded_loop_took_them_at() {
        let p = 1_000_000;
        let t0 = 5_000_000_000;
        let set = Params::paper_base_case()
            .with("suspension_damping", 1503.7)
            .unwrap();
        let run = NodeRun {
            commands: vec![],
            mode_changes: vec![],
            command_timeout_ns: 50_000_000,
            timeout_changes: vec![],
            resets: Vec::new(),
            road: RoadSource::default(),
            t0_ns: t0,
            period_ns: p as u64,
            steps: 10,
            // taken at step counts 0, 0, 3; stamped 20 ms ahead
            samples: vec![
                (t0, t0 + 20 * p, 0.1),
                (t0, t0 + 21 * p, 0.2),
                (t0 + 3 * p, t0 + 24 * p, 0.3),
            ],
            // first used by state 5: taken at step count 4
            param_changes: vec![(t0 + 5 * p, set)],
            mode: crate::model::SuspensionMode::Passive,
        };
        let plan = Plan::grid(run, vec![], String::new());
        assert_eq!(take_ats(&plan.feeder.items), [0, 0, 3, 4, u64::MAX]);
        assert!(
            matches!(plan.feeder.items[2], Input::Replayed { what: Replayed::Road { from_start_ns, .. }, .. } if from_start_ns == 24 * p)
        );
        assert_eq!(plan.param_changes.len(), 1);
        assert_eq!(plan.param_changes[0].0, 4);
    }

    /// Both lock-step plans take the recorded resets in, ahead of the other inputs of their
    /// step count: the closed loop's before the command taken at that count.
    #[test]
    fn lock_step_plans_feed_the_resets_before_that_counts_inputs() {
        use crate::record::sim_events::SimReset;
        let p = 1_000_000i64;
        let reset = SimReset {
            after_step: 2,
            state: true,
            time: false,
        };
        let closed = crate::model::SuspensionMode::ClosedLoop(crate::model::ClosedLoop::Active);
        let run = |mode| NodeRun {
            // one state per step, stamped k p; a command answering each, taken after it
            commands: (0..4)
                .map(|k| crate::replay::RecordedCommand {
                    taken_ns: k * p,
                    stamp_ns: k * p,
                    step: k as u64,
                    force_n: 1.0,
                    damping_n_s_per_m: 0.0,
                })
                .collect(),
            mode_changes: vec![],
            command_timeout_ns: 50_000_000,
            timeout_changes: vec![],
            resets: vec![reset],
            road: RoadSource::default(),
            t0_ns: 0,
            period_ns: p as u64,
            steps: 4,
            samples: (1..=4).map(|k| (k * p, k * p, 0.0)).collect(),
            param_changes: vec![],
            mode,
        };
        let is_reset = |i: &Input| {
            matches!(
                i,
                Input::Replayed {
                    what: Replayed::Reset { state: true, .. },
                    ..
                }
            )
        };
        let plan = Plan::lock_step(run(closed), vec![], String::new()).unwrap();
        let items = &plan.feeder.items;
        assert_eq!(take_ats(items), [0, 1, 2, 2, 3, u64::MAX]);
        assert!(is_reset(&items[2]), "{:?}", items[2]);
        assert!(matches!(
            items[3],
            Input::Replayed {
                what: Replayed::Command(CommandIn { step: 2, .. }),
                ..
            }
        ));
        let open = Plan::lock_step(
            run(crate::model::SuspensionMode::Passive),
            vec![],
            String::new(),
        )
        .unwrap();
        let items = &open.feeder.items;
        assert_eq!(items.len(), 5, "{items:?}"); // four samples, the reset before the third
        assert!(is_reset(&items[2]), "{:?}", items[2]);
    }

    /// The loop fed by a [`Feeder`] (a queue much smaller than the feed, so the feeder waits
    /// on it) makes exactly the states batch replay makes of the same run.
    #[test]
    fn the_fed_loop_is_batch_replay_bit_for_bit() {
        use super::super::ring::ring;
        use super::super::rt::{self, LoopConfig};
        use super::super::stats::Stats;

        let p = 1_000_000i64;
        let t0 = 7_000_000_000;
        let road = RoadSource::from_parameters(|n| {
            (n == "road_source").then(|| crate::road::RoadSetting::String("topic".into()))
        })
        .unwrap();
        // A sample every 2 steps, stamped 20 ms ahead, taken as it came; a new set at state 700.
        let samples = (0..900)
            .map(|i| {
                (
                    t0 + 2 * i * p,
                    t0 + (2 * i + 20) * p,
                    0.01 * (i as f64 * 0.05).sin(),
                )
            })
            .collect();
        let set = Params::paper_base_case()
            .with("suspension_damping", 1503.7)
            .unwrap();
        let run = NodeRun {
            commands: vec![],
            mode_changes: vec![],
            command_timeout_ns: 50_000_000,
            timeout_changes: vec![],
            resets: Vec::new(),
            road: road.clone(),
            t0_ns: t0,
            period_ns: p as u64,
            steps: 2000,
            samples,
            param_changes: vec![(t0 + 700 * p, set)],
            mode: crate::model::SuspensionMode::Passive,
        };
        let mut want = Vec::new();
        crate::replay::replay(
            &Params::paper_base_case(),
            &ReplayRoad::Node(run.clone()),
            1e-3,
            crate::model::Integrator::Exact,
            |n, _, out| want.push((n, *out)),
        )
        .unwrap();

        let mut plan = Plan::grid(run, vec![], String::new());
        let stats = Arc::new(Stats::default());
        let (_c, commands) = ring(4);
        let (mut in_tx, inputs) = ring(64);
        let (samples_tx, mut samples_rx) = ring(4096);
        let io = rt::test_io(commands, inputs, samples_tx, &stats);
        let stop = Arc::clone(&io.stop);
        let cfg = LoopConfig {
            road,
            ..LoopConfig::base_case(p as u64, ClockMode::Fast, Some(plan.steps))
        };
        let mut the_loop = rt::build(cfg, io).unwrap();
        plan.feeder.fill(&mut in_tx);
        let feeder = plan.feeder;
        let looping = std::thread::spawn(move || the_loop.run());
        let feeding = {
            let stop = Arc::clone(&stop);
            let thread = looping.thread().clone();
            std::thread::spawn(move || feeder.run(in_tx, thread, stop, false))
        };
        looping.join().unwrap();
        stop.store(true, Ordering::Release);
        feeding.join().unwrap();
        let got: Vec<(u64, crate::model::Outputs)> = std::iter::from_fn(|| samples_rx.try_pop())
            .map(|s| (s.step, s.outputs))
            .collect();
        assert_eq!(got.len(), 2000);
        assert!(
            got == want,
            "the first difference at step {:?}",
            got.iter()
                .zip(&want)
                .find(|(a, b)| a != b)
                .map(|(a, _)| a.0)
        );
        assert_eq!(stats.replay_late_inputs.get(), 0);
        assert_eq!(stats.road_accepted.get(), 900);
    }

    #[test]
    fn samples_are_taken_one_sample_ahead() {
        // 2 ms apart at a 1 ms step: sample i is taken when the road passes sample i - 1.
        let samples: Vec<(i64, f64)> = (0..4).map(|i| (i * 2_000_000, i as f64)).collect();
        let plan = Plan::samples(
            &samples,
            1_000_000,
            &Params::paper_base_case(),
            String::new(),
        )
        .unwrap();
        assert_eq!(take_ats(&plan.feeder.items), [0, 0, 2, 4, u64::MAX]);
        assert_eq!(plan.steps, 6);
    }

    #[test]
    fn a_full_queue_holds_the_feeder_not_the_items() {
        let samples: Vec<(i64, f64)> = (0..10).map(|i| (i * 1_000_000, 0.0)).collect();
        let mut plan = Plan::samples(
            &samples,
            1_000_000,
            &Params::paper_base_case(),
            String::new(),
        )
        .unwrap();
        let (mut tx, mut rx) = super::super::ring::ring::<Input>(4);
        assert_eq!(plan.feeder.fill(&mut tx), 4);
        assert_eq!(plan.feeder.fill(&mut tx), 0);
        let got: Vec<Input> = std::iter::from_fn(|| rx.try_pop()).collect();
        assert_eq!(take_ats(&got), [0, 0, 1, 2]);
        assert_eq!(plan.feeder.fill(&mut tx), 4, "goes on where it stopped");
    }
}
