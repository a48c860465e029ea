//! A closed-loop node recording, typed (INTERFACE.md "Closing the loop"): the actuator commands
//! the loop took (`<node>/actuator_command`, log_time the stamp of the latest state then), the
//! damper modes with the step each ran from (`suspension_mode` metadata records), and what
//! follows from them step by step, by the node's own rules (src/node/actuator.rs): which
//! command each step held or that it fell back, the force or damping applied, the loop delay.
//! The one reading `info`, `analyze`, `metrics --recording` and both replays share.

use std::collections::BTreeMap;

use super::{RecordError, Recording, StateSeries, Unusable};
use crate::model::{damper_mode, ClosedLoop, SuspensionMode, DAMPER_PARAMETERS, SUSPENSION_MODE};

/// The name of the metadata records that say which damper ran from which step.
pub const MODE_RECORD: &str = "suspension_mode";

/// The metadata record the node writes when `command_timeout` changes at run time: `from_step`
/// (the first step run with it), `stamp_ns` (the latest state's before it) and
/// `command_timeout_ns`.
pub const TIMEOUT_RECORD: &str = "command_timeout";

/// An actuator command as a node recording holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedCommand {
    /// When the loop took it in: the stamp of the latest state then [ns] (it applies from the
    /// next step on).
    pub taken_ns: i64,
    /// Its stamp [ns] (for the staleness).
    pub stamp_ns: i64,
    /// The step of the state it answers (0: not known).
    pub step: u64,
    /// Force [N].
    pub force_n: f64,
    /// Damping [N s/m].
    pub damping_n_s_per_m: f64,
}

/// The damper from a step on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModePeriod {
    /// The first step run with it.
    pub from_step: u64,
    /// The stamp of the latest state before it [ns].
    pub stamp_ns: i64,
    /// The damper, with its settings.
    pub mode: SuspensionMode,
}

/// The damper values a mode carries, by their parameter names (what a `suspension_mode`
/// record holds beside `mode`, so a replay rebuilds the damper exactly).
pub fn mode_settings(mode: &SuspensionMode) -> Vec<(&'static str, f64)> {
    use crate::model::DamperLaw;
    let bounds = |b: &crate::model::DamperBounds| {
        [
            ("min_damping", b.min_n_s_per_m),
            ("max_damping", b.max_n_s_per_m),
        ]
    };
    match mode {
        SuspensionMode::Passive | SuspensionMode::ClosedLoop(ClosedLoop::Active) => vec![],
        SuspensionMode::ClosedLoop(ClosedLoop::DamperInLoop) => vec![],
        SuspensionMode::ClosedLoop(ClosedLoop::SemiActive { bounds: b }) => bounds(b).to_vec(),
        SuspensionMode::SemiActive { law, bounds: b } => {
            let mut v = bounds(b).to_vec();
            match *law {
                DamperLaw::Skyhook {
                    sky_damping_n_s_per_m: c,
                }
                | DamperLaw::ActiveSkyhook {
                    sky_damping_n_s_per_m: c,
                }
                | DamperLaw::IdealSkyhook {
                    sky_damping_n_s_per_m: c,
                } => v.push(("sky_damping", c)),
                DamperLaw::Groundhook {
                    ground_damping_n_s_per_m: c,
                } => v.push(("ground_damping", c)),
            }
            v
        }
    }
}

/// The closed loop a node recording holds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClosedLoopRecording {
    /// The commands in the order taken.
    pub commands: Vec<RecordedCommand>,
    /// The damper at the start and after each change, in order of `from_step`.
    pub modes: Vec<ModePeriod>,
    /// Whether the `suspension_mode` records carry the damper's settings (recordings made
    /// before they did give only the word: the settings are then the start-up parameters').
    pub modes_with_settings: bool,
    /// Whether the run was lock-step (nothing is ever stale there).
    pub lock_step: bool,
    /// `command_timeout` at the start [ns].
    pub command_timeout_ns: i64,
    /// Its run-time changes: (the first step run with it, timeout [ns]), in step order.
    pub timeout_changes: Vec<(u64, i64)>,
}

fn invalid(rec: &Recording, reason: Unusable) -> RecordError {
    RecordError::invalid(rec.path(), reason)
}

/// The damper at the start and after each change, as a node recording's `suspension_mode`
/// records say (in order of `from_step`; empty without records, as in a batch recording), and
/// whether every record carries the settings of its damper (recordings made before they did
/// give only the word: the settings are then the start-up parameters'). Errors name the file
/// and the record that is wrong.
pub fn read_modes(rec: &Recording) -> Result<(Vec<ModePeriod>, bool), RecordError> {
    let records = rec.metadata_records(MODE_RECORD)?;
    let meta = super::metadata::RunMetadata::of(rec).unwrap_or_default();
    let node = meta.node.unwrap_or_default();
    let start_value = |name: &str| node.parameters.get(name).and_then(|v| v.as_f64());
    let mut modes = Vec::new();
    let mut with_settings = !records.is_empty();
    for r in &records {
        let get = |key: &'static str| {
            r.get(key).ok_or_else(|| {
                invalid(
                    rec,
                    Unusable::RecordKeyMissing {
                        record: MODE_RECORD,
                        key,
                    },
                )
            })
        };
        let word = get("mode")?;
        let number = |key: &'static str| -> Result<i128, RecordError> {
            get(key)?.parse().map_err(|_| {
                invalid(
                    rec,
                    Unusable::RecordKeyNotWhole {
                        record: MODE_RECORD,
                        key,
                    },
                )
            })
        };
        let (from_step, stamp_ns) = (number("from_step")?, number("stamp_ns")?);
        let settings_here = DAMPER_PARAMETERS.iter().any(|(n, _, _)| r.contains_key(*n))
            || matches!(word.as_str(), "passive" | "active" | "damper_in_loop");
        with_settings &= settings_here;
        let value = |name: &str| match r.get(name) {
            Some(v) => Some(v.parse().unwrap_or(f64::NAN)),
            None => start_value(name),
        };
        let mode = damper_mode(word, value)
            .map_err(|error| {
                invalid(
                    rec,
                    Unusable::RecordedMode {
                        record: MODE_RECORD,
                        mode: word.clone(),
                        from_step,
                        error,
                    },
                )
            })?
            .ok_or_else(|| {
                invalid(
                    rec,
                    Unusable::UnknownMode {
                        record: MODE_RECORD,
                        mode: word.clone(),
                    },
                )
            })?;
        modes.push(ModePeriod {
            from_step: from_step.max(0) as u64,
            stamp_ns: stamp_ns as i64,
            mode,
        });
    }
    modes.sort_by_key(|m| m.from_step); // stable: two records of one step keep their order
    Ok((modes, with_settings))
}

/// The run-time changes of `command_timeout` a node recording's `command_timeout` records say:
/// (the first step run with it, timeout [ns]), in step order (empty in recordings made before
/// the node wrote them). Errors name the file and the record that is wrong.
pub fn read_timeouts(rec: &Recording) -> Result<Vec<(u64, i64)>, RecordError> {
    let mut out = Vec::new();
    for r in rec.metadata_records(TIMEOUT_RECORD)? {
        let number = |key: &'static str| -> Result<i64, RecordError> {
            r.get(key).and_then(|v| v.parse().ok()).ok_or_else(|| {
                invalid(
                    rec,
                    Unusable::RecordNoWholeNumber {
                        record: TIMEOUT_RECORD,
                        key,
                    },
                )
            })
        };
        let (from_step, timeout_ns) = (number("from_step")?, number("command_timeout_ns")?);
        out.push((from_step.max(0) as u64, timeout_ns));
    }
    out.sort_by_key(|&(k, _)| k); // stable: two changes before one step keep their order
    Ok(out)
}

/// The keys of a `command_timeout` metadata record: `timeout_ns` from `from_step`.
pub fn timeout_record(from_step: u64, stamp_ns: u64, timeout_ns: i64) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("from_step".to_string(), from_step.to_string()),
        ("stamp_ns".to_string(), stamp_ns.to_string()),
        ("command_timeout_ns".to_string(), timeout_ns.to_string()),
    ])
}

/// `command_timeout` [ns] for step `step`: the latest change from it or before, else `start_ns`.
pub fn timeout_at(changes: &[(u64, i64)], step: u64, start_ns: i64) -> i64 {
    changes
        .iter()
        .rev()
        .find(|&&(k, _)| k <= step)
        .map_or(start_ns, |&(_, t)| t)
}

impl ClosedLoopRecording {
    /// Reads the closed loop of a node recording: `None` when no closed-loop mode ran in it
    /// (an open-loop or batch recording). Errors name the file and the record that is wrong.
    pub fn read(rec: &Recording) -> Result<Option<Self>, RecordError> {
        let (mut modes, with_settings) = read_modes(rec)?;
        // The metadata only says the start-up parameters and the clock: a file whose metadata
        // breaks the contract is still read (its modes from their own records).
        let meta = super::metadata::RunMetadata::of(rec).unwrap_or_default();
        let node = meta.node.unwrap_or_default();
        let start_value = |name: &str| node.parameters.get(name).and_then(|v| v.as_f64());
        let commands: Vec<RecordedCommand> = super::optional(rec.actuator_commands(None))?
            .map(|(_, c)| c)
            .unwrap_or_default()
            .iter()
            .map(|t| RecordedCommand {
                taken_ns: t.log_time_ns as i64,
                stamp_ns: t.message.header.stamp.to_nanos(),
                step: t.message.step,
                force_n: t.message.force,
                damping_n_s_per_m: t.message.damping,
            })
            .collect();
        let closed = modes
            .iter()
            .any(|m| matches!(m.mode, SuspensionMode::ClosedLoop(_)));
        let started_closed = node
            .parameters
            .get(SUSPENSION_MODE)
            .and_then(|v| v.as_str())
            .is_some_and(|w| matches!(w, "active" | "semi_active" | "damper_in_loop"));
        if !closed && !started_closed && commands.is_empty() {
            return Ok(None);
        }
        if modes.is_empty() {
            // No record of the modes (a file cut short before its first): the start-up one.
            let word = node
                .parameters
                .get(SUSPENSION_MODE)
                .and_then(|v| v.as_str())
                .unwrap_or("passive");
            if let Ok(Some(mode)) = damper_mode(word, start_value) {
                modes.push(ModePeriod {
                    from_step: 1,
                    stamp_ns: 0,
                    mode,
                });
            }
        }
        let command_timeout_ns = (start_value(crate::model::COMMAND_TIMEOUT)
            .unwrap_or(crate::model::COMMAND_TIMEOUT_DEFAULT_S)
            * 1e9) as i64;
        Ok(Some(Self {
            commands,
            modes,
            modes_with_settings: with_settings,
            lock_step: node.clock == "lockstep",
            command_timeout_ns,
            timeout_changes: read_timeouts(rec)?,
        }))
    }

    /// The damper step `step` ran with (the first one's before it).
    pub fn mode_at(&self, step: u64) -> Option<&ModePeriod> {
        self.modes
            .iter()
            .rev()
            .find(|m| m.from_step <= step)
            .or(self.modes.first())
    }

    /// Step by step over `states` (a node recording's states, every step from 1 on), the loop's
    /// rules replayed: the command each step held (or its fallback), the force or damping it
    /// applied, and each command's delay when first applied. `damping_n_s_per_m` is the
    /// parameter set's C for each state (the fallback's damper).
    pub fn applied(&self, states: &StateSeries, damping_n_s_per_m: &[f64]) -> Applied {
        let n = states.len();
        let mut out = Applied {
            step: states.step.clone(),
            ..Applied::default()
        };
        let (mut next_command, mut next_mode) = (0usize, 0usize);
        let mut latest: Option<usize> = None;
        let mut measured = false;
        let mut mode = self.modes.first().map(|m| m.mode);
        // The loop's step count when it took a command: the step of the latest state whose
        // stamp is at most the command's log_time (0 before the first state).
        let mut taken_after = Vec::with_capacity(self.commands.len());
        let mut i = 0usize;
        for c in &self.commands {
            while i < n && states.stamp_ns[i] <= c.taken_ns {
                i += 1;
            }
            taken_after.push(if i == 0 { 0 } else { states.step[i - 1] });
        }
        let period_ns = match states.stamp_ns.as_slice() {
            [a, b, ..] if states.step[1] > states.step[0] => {
                (b - a) / (states.step[1] - states.step[0]) as i64
            }
            _ => 0,
        };
        for k in 0..n {
            let s = states.step[k];
            // A change of damper takes effect before the commands taken at the same count;
            // one of another name forgets the latest command.
            while next_mode < self.modes.len() && self.modes[next_mode].from_step <= s {
                let m = self.modes[next_mode].mode;
                if mode.is_some_and(|old| old.name() != m.name()) {
                    latest = None;
                    measured = false;
                }
                mode = Some(m);
                next_mode += 1;
            }
            while next_command < self.commands.len() && taken_after[next_command] < s {
                if latest.is_some() && !measured {
                    out.superseded += 1;
                }
                latest = Some(next_command);
                measured = false;
                next_command += 1;
            }
            let start_ns = states.stamp_ns[k] - period_ns;
            let c_fallback = damping_n_s_per_m.get(k).copied().unwrap_or(f64::NAN);
            let travel_velocity =
                states.sprung_velocity_m_per_s[k] - states.unsprung_velocity_m_per_s[k];
            let (source, value) = match mode {
                Some(SuspensionMode::ClosedLoop(kind)) => {
                    let timeout_ns = timeout_at(&self.timeout_changes, s, self.command_timeout_ns);
                    let held = latest.filter(|&j| {
                        self.lock_step
                            || start_ns.saturating_sub(self.commands[j].stamp_ns) <= timeout_ns
                    });
                    match held {
                        Some(j) => {
                            let c = &self.commands[j];
                            if !measured {
                                measured = true;
                                if c.step != 0 {
                                    out.delays_steps.push(s.saturating_sub(c.step));
                                }
                            }
                            let value = match kind {
                                // As the model clips it.
                                ClosedLoop::SemiActive { bounds } => c
                                    .damping_n_s_per_m
                                    .clamp(bounds.min_n_s_per_m, bounds.max_n_s_per_m),
                                _ => c.force_n,
                            };
                            (Source::Command(j), value)
                        }
                        None => {
                            let source = if latest.is_some() {
                                Source::Stale
                            } else {
                                Source::Fallback
                            };
                            let value = match kind {
                                ClosedLoop::Active => 0.0,
                                ClosedLoop::SemiActive { .. } => c_fallback,
                                // The passive damper's force at the end of the step.
                                ClosedLoop::DamperInLoop => -c_fallback * travel_velocity,
                            };
                            (source, value)
                        }
                    }
                }
                _ => (Source::Open, f64::NAN),
            };
            out.source.push(source);
            out.value.push(value);
        }
        out
    }

    /// What `applied` says, summed up: the modes, the commands, the force and damping applied
    /// (over the steps a command held), the steps that fell back, the delay statistics.
    pub fn summary(&self, applied: &Applied) -> ClosedLoopSummary {
        let mut force = Moments::default();
        let mut damping = Moments::default();
        let (mut commanded, mut fallback, mut stale) = (0u64, 0u64, 0u64);
        for (k, source) in applied.source.iter().enumerate() {
            match source {
                Source::Command(_) => {
                    commanded += 1;
                    let v = applied.value[k];
                    match self.mode_at(applied.step[k]).map(|m| m.mode) {
                        Some(SuspensionMode::ClosedLoop(ClosedLoop::SemiActive { .. })) => {
                            damping.add(v)
                        }
                        _ => force.add(v),
                    }
                }
                Source::Fallback => fallback += 1,
                Source::Stale => stale += 1,
                Source::Open => {}
            }
        }
        ClosedLoopSummary {
            modes: self
                .modes
                .iter()
                .map(|m| (m.from_step, m.mode.name()))
                .collect(),
            commands: self.commands.len() as u64,
            superseded: applied.superseded,
            commanded_steps: commanded,
            fallback_steps: fallback,
            stale_steps: stale,
            force_n: force.stats(),
            damping_n_s_per_m: damping.stats(),
            delay: DelayStats::of(&applied.delays_steps),
        }
    }
}

/// Where a step's damper came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The command of this index held over the step.
    Command(usize),
    /// The fallback: no command yet in this mode.
    Fallback,
    /// The fallback: the latest command was older than `command_timeout`.
    Stale,
    /// Not a closed-loop mode.
    Open,
}

/// The closed loop step by step, one entry per recorded state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Applied {
    /// The state's step.
    pub step: Vec<u64>,
    /// Where its damper came from.
    pub source: Vec<Source>,
    /// The force [N] (`active`, `damper_in_loop`) or damping [N s/m] (`semi_active`) applied
    /// over the step: the command's (a damping clipped to the bounds), or the fallback's
    /// (force 0; the damper C; in `damper_in_loop` the damper C's force at the step's end);
    /// NaN in an open-loop mode.
    pub value: Vec<f64>,
    /// Each measured command's delay when first applied: applied step - step answered.
    pub delays_steps: Vec<u64>,
    /// Commands replaced by a later one before a step applied them.
    pub superseded: u64,
}

#[derive(Debug, Default)]
struct Moments {
    n: u64,
    min: f64,
    max: f64,
    sum_sq: f64,
}

impl Moments {
    fn add(&mut self, v: f64) {
        if self.n == 0 {
            (self.min, self.max) = (v, v);
        }
        self.n += 1;
        self.min = self.min.min(v);
        self.max = self.max.max(v);
        self.sum_sq += v * v;
    }

    fn stats(&self) -> Option<ValueStats> {
        (self.n > 0).then(|| ValueStats {
            steps: self.n,
            min: self.min,
            max: self.max,
            rms: (self.sum_sq / self.n as f64).sqrt(),
        })
    }
}

/// Minimum, maximum and RMS of a value over the steps it was applied.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ValueStats {
    /// Steps.
    pub steps: u64,
    /// Least.
    pub min: f64,
    /// Most.
    pub max: f64,
    /// Root mean square.
    pub rms: f64,
}

/// The loop delay in steps, as the node reports it (nearest-rank quantiles).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct DelayStats {
    /// Commands measured (applied, `step` known).
    pub count: u64,
    /// Median [steps].
    pub p50_steps: u64,
    /// 99th percentile [steps].
    pub p99_steps: u64,
    /// Largest [steps].
    pub max_steps: u64,
    /// Applied one step after the state they answer.
    pub one_step: u64,
    /// Two steps after.
    pub two_steps: u64,
    /// More.
    pub more_steps: u64,
}

impl DelayStats {
    /// Of these delays.
    pub fn of(delays: &[u64]) -> Self {
        let mut d = delays.to_vec();
        d.sort_unstable();
        let q = |q: f64| {
            let rank = ((q * d.len() as f64).ceil() as usize).max(1);
            d.get(rank - 1).copied().unwrap_or(0)
        };
        Self {
            count: d.len() as u64,
            p50_steps: q(0.5),
            p99_steps: q(0.99),
            max_steps: d.last().copied().unwrap_or(0),
            one_step: d.iter().filter(|&&x| x == 1).count() as u64,
            two_steps: d.iter().filter(|&&x| x == 2).count() as u64,
            more_steps: d.iter().filter(|&&x| x > 2).count() as u64,
        }
    }

    /// The share of measured commands one step late, two, more.
    pub fn shares(&self) -> [f64; 3] {
        let n = self.count.max(1) as f64;
        [
            self.one_step as f64 / n,
            self.two_steps as f64 / n,
            self.more_steps as f64 / n,
        ]
    }
}

/// A closed-loop recording summed up; serialised as `--json` documents give it (`info`,
/// `analyze`, `metrics`), keys with their units.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ClosedLoopSummary {
    /// The modes: (first step, `suspension_mode`).
    #[serde(serialize_with = "modes_from_step")]
    pub modes: Vec<(u64, &'static str)>,
    /// Commands recorded (taken by the loop).
    pub commands: u64,
    /// Of these, replaced before a step applied them.
    #[serde(rename = "commands_superseded")]
    pub superseded: u64,
    /// Steps a command held.
    pub commanded_steps: u64,
    /// Closed-loop steps before the mode's first command (the fallback).
    pub fallback_steps: u64,
    /// Closed-loop steps whose command was stale (the fallback).
    pub stale_steps: u64,
    /// The force applied [N] (`active`, `damper_in_loop`).
    pub force_n: Option<ValueStats>,
    /// The damping applied [N s/m] (`semi_active`, clipped).
    pub damping_n_s_per_m: Option<ValueStats>,
    /// The loop delay.
    #[serde(serialize_with = "delay_with_shares")]
    pub delay: DelayStats,
}

/// The modes as `{"from_step", "mode"}` objects.
fn modes_from_step<S: serde::Serializer>(
    modes: &[(u64, &'static str)],
    serializer: S,
) -> Result<S::Ok, S::Error> {
    #[derive(serde::Serialize)]
    struct ModeSpan {
        from_step: u64,
        mode: &'static str,
    }
    serializer.collect_seq(
        modes
            .iter()
            .map(|&(from_step, mode)| ModeSpan { from_step, mode }),
    )
}

/// The delay statistics with the share of commands one step late, two, more.
fn delay_with_shares<S: serde::Serializer>(
    d: &DelayStats,
    serializer: S,
) -> Result<S::Ok, S::Error> {
    #[derive(serde::Serialize)]
    struct DelayReport {
        commands_measured: u64,
        p50_steps: u64,
        p99_steps: u64,
        max_steps: u64,
        one_step: u64,
        two_steps: u64,
        more_steps: u64,
        one_step_share: f64,
        two_steps_share: f64,
        more_steps_share: f64,
    }
    let [one_step_share, two_steps_share, more_steps_share] = d.shares();
    serde::Serialize::serialize(
        &DelayReport {
            commands_measured: d.count,
            p50_steps: d.p50_steps,
            p99_steps: d.p99_steps,
            max_steps: d.max_steps,
            one_step: d.one_step,
            two_steps: d.two_steps,
            more_steps: d.more_steps,
            one_step_share,
            two_steps_share,
            more_steps_share,
        },
        serializer,
    )
}

impl ClosedLoopSummary {
    /// As text lines, for `info`, `analyze` and `metrics`.
    pub fn lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        let modes: Vec<String> = self
            .modes
            .iter()
            .map(|(from, m)| format!("{m} from step {from}"))
            .collect();
        out.push(format!("modes      {}", modes.join(", ")));
        out.push(format!(
            "commands   {} taken ({} replaced before applied); steps: {} commanded, {} fallback before a first command, {} stale",
            self.commands, self.superseded, self.commanded_steps, self.fallback_steps, self.stale_steps
        ));
        for (name, unit, s) in [
            ("force", "N", &self.force_n),
            ("damping", "N s/m", &self.damping_n_s_per_m),
        ] {
            if let Some(s) = s {
                out.push(format!(
                    "{name:<10} min {:.6} {unit}, max {:.6} {unit}, RMS {:.6} {unit} over {} steps",
                    s.min, s.max, s.rms, s.steps
                ));
            }
        }
        let d = &self.delay;
        let [one, two, more] = d.shares();
        out.push(format!(
            "delay      p50 {} p99 {} max {} steps over {} commands; one step late {:.2} %, two {:.2} %, more {:.2} %",
            d.p50_steps, d.p99_steps, d.max_steps, d.count, one * 100.0, two * 100.0, more * 100.0
        ));
        out
    }
}

/// The parameter sets' damping C per state: the set in effect at each state's stamp (the
/// first set before).
pub fn damping_per_state(rec: &Recording, states: &StateSeries) -> Result<Vec<f64>, RecordError> {
    let sets = super::optional(rec.parameter_sets(None))?
        .map(|(_, s)| s)
        .unwrap_or_default();
    let mut out = Vec::with_capacity(states.len());
    let mut j = 0usize;
    for &t in &states.stamp_ns {
        while j + 1 < sets.len() && sets[j + 1].log_time_ns as i64 <= t {
            j += 1;
        }
        out.push(
            sets.get(j)
                .map_or(f64::NAN, |s| s.message.suspension_damping),
        );
    }
    Ok(out)
}

/// Reads a recording's closed loop and sums it up over its states (`None`: no closed loop).
pub fn summarize(
    rec: &Recording,
) -> Result<Option<(ClosedLoopRecording, Applied, ClosedLoopSummary)>, RecordError> {
    let Some(cl) = ClosedLoopRecording::read(rec)? else {
        return Ok(None);
    };
    let states = super::optional(rec.states(None))?
        .map(|(_, s)| s)
        .unwrap_or_default();
    let damping = damping_per_state(rec, &states)?;
    let applied = cl.applied(&states, &damping);
    let summary = cl.summary(&applied);
    Ok(Some((cl, applied, summary)))
}

/// The keys of a `suspension_mode` metadata record for `mode` from `from_step`.
pub fn mode_record(
    mode: &SuspensionMode,
    from_step: u64,
    stamp_ns: u64,
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::from([
        ("mode".to_string(), mode.name().to_string()),
        ("from_step".to_string(), from_step.to_string()),
        ("stamp_ns".to_string(), stamp_ns.to_string()),
    ]);
    for (name, v) in mode_settings(mode) {
        m.insert(name.to_string(), v.to_string());
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_quantiles_are_nearest_rank_as_the_node_reports_them() {
        let d = DelayStats::of(&[1, 1, 1, 2, 5]);
        assert_eq!(
            (d.count, d.p50_steps, d.p99_steps, d.max_steps),
            (5, 1, 5, 5)
        );
        assert_eq!((d.one_step, d.two_steps, d.more_steps), (3, 1, 1));
        assert_eq!(DelayStats::of(&[]), DelayStats::default());
    }

    /// States 1..=n every 1 ms from t0, all at rest.
    fn states(n: u64, t0: i64) -> StateSeries {
        let mut s = StateSeries::default();
        for k in 1..=n {
            s.step.push(k);
            s.stamp_ns.push(t0 + k as i64 * 1_000_000);
            s.sprung_velocity_m_per_s.push(0.0);
            s.unsprung_velocity_m_per_s.push(0.0);
        }
        s
    }

    fn command(taken_after: i64, step: u64, force_n: f64, t0: i64) -> RecordedCommand {
        let taken_ns = t0 + taken_after * 1_000_000;
        RecordedCommand {
            taken_ns,
            stamp_ns: taken_ns,
            step,
            force_n,
            damping_n_s_per_m: force_n,
        }
    }

    /// The loop's rules (src/node/actuator.rs) on a small wall-clock run: a command taken after
    /// state k holds from step k + 1; two taken before one step: the first is replaced; older
    /// than the timeout at a step's start: stale; a switch to another mode forgets it.
    #[test]
    fn each_step_holds_what_the_loop_held() {
        let t0 = 5_000_000_000;
        let semi = ClosedLoop::SemiActive {
            bounds: crate::model::DamperBounds {
                min_n_s_per_m: 300.0,
                max_n_s_per_m: 5000.0,
            },
        };
        let cl = ClosedLoopRecording {
            commands: vec![
                command(0, 0, 10.0, t0), // before step 1: not measured (step 0)
                command(2, 1, 20.0, t0), // replaced before step 3 by the next
                command(2, 2, 30.0, t0), // applied to 3: one step late
                command(8, 7, 9e3, t0),  // after the switch: clipped to 5000
            ],
            modes: vec![
                ModePeriod {
                    from_step: 1,
                    stamp_ns: t0,
                    mode: ClosedLoop::Active.into(),
                },
                ModePeriod {
                    from_step: 8,
                    stamp_ns: t0 + 7_000_000,
                    mode: semi.into(),
                },
            ],
            modes_with_settings: true,
            lock_step: false,
            command_timeout_ns: 3_000_000,
            timeout_changes: vec![],
        };
        let s = states(10, t0);
        let a = cl.applied(&s, &[751.0; 10]);
        use Source::*;
        assert_eq!(
            a.source,
            [
                Command(0),
                Command(0),
                Command(2),
                Command(2),
                Command(2),
                Command(2),
                Stale,    // step 7 starts 4 ms after command 2's stamp
                Fallback, // the switch forgot it
                Command(3),
                Command(3)
            ]
        );
        assert_eq!(&a.value[..3], &[10.0, 10.0, 30.0]);
        assert_eq!((a.value[6], a.value[7], a.value[8]), (0.0, 751.0, 5000.0));
        assert_eq!((a.delays_steps.clone(), a.superseded), (vec![1, 2], 1));
        let sum = cl.summary(&a);
        assert_eq!(
            (sum.commanded_steps, sum.fallback_steps, sum.stale_steps),
            (8, 1, 1)
        );
        assert_eq!(sum.damping_n_s_per_m.map(|d| d.max), Some(5000.0));
        assert_eq!(sum.modes, [(1, "active"), (8, "semi_active")]);
    }

    #[test]
    fn the_timeout_of_a_step_is_the_latest_change_from_it_or_before() {
        let changes = [(5, 10), (9, 20)];
        let at = |k| timeout_at(&changes, k, 3);
        assert_eq!(
            (at(1), at(4), at(5), at(8), at(9), at(100)),
            (3, 3, 10, 10, 20, 20)
        );
        let r = timeout_record(5, 99, 10);
        assert_eq!(
            (r["from_step"].as_str(), r["command_timeout_ns"].as_str()),
            ("5", "10")
        );
    }

    #[test]
    fn a_mode_record_holds_the_settings_that_rebuild_the_damper() {
        let mode = damper_mode("semi_active", |n| (n == "max_damping").then_some(4321.5))
            .unwrap()
            .unwrap();
        let r = mode_record(&mode, 7, 99);
        let back = damper_mode(&r["mode"], |n| r.get(n).map(|v| v.parse().unwrap()))
            .unwrap()
            .unwrap();
        assert_eq!(back, mode);
        assert_eq!(
            (r["from_step"].as_str(), r["stamp_ns"].as_str()),
            ("7", "99")
        );
    }
}
