//! The start-up plan: what `run` settles from its arguments before any DDS (the step period,
//! the replay, the ROS arguments and the node's identity, the start-up parameters, the clock,
//! when to stop), and where `--record` writes with what metadata.

use std::path::PathBuf;

use ros2_client::parameters::ParameterValue;

use super::params::{self, Change, ParamError, ParamStore};
use super::params_file::{Origin, ParamsFileError};
use super::replay_feed::FeedError;
use super::ros_args::RosArgsError;
use super::rt::ClockMode;
use super::{params_file, replay_feed, ros_args, RunArgs};
use crate::model::{Integrator, Model, ModelError, Params, Shown, SuspensionMode};

/// Why `run` cannot start with its arguments: each case names the option, the file or the
/// parameter, and the value refused.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// `--rate` out of its range.
    #[error("--rate {} Hz is invalid: it must be in (0, 1e6]", Shown(*.0))]
    Rate(f64),
    /// `--rate` given with a replay of another rate.
    #[error("--rate {rate_hz} Hz: {} steps at {recorded_hz} Hz, and a replay runs at the recorded rate", .replay.display())]
    RateOfReplay {
        /// `--rate` [Hz].
        rate_hz: f64,
        /// The recording replayed.
        replay: PathBuf,
        /// Its rate [Hz].
        recorded_hz: f64,
    },
    /// `--publish-rate` out of its range.
    #[error(
        "--publish-rate {publish_rate_hz} Hz is invalid: it must be in (0, rate = {rate_hz} Hz]"
    )]
    PublishRate {
        /// `--publish-rate` [Hz].
        publish_rate_hz: f64,
        /// `--rate` [Hz].
        rate_hz: f64,
    },
    /// `--diagnostics-period` out of its range.
    #[error("--diagnostics-period {} s is invalid: it must be finite and at least {MIN_DIAGNOSTICS_PERIOD_S} s", Shown(*.0))]
    DiagnosticsPeriod(f64),
    /// `--road-timeout` out of its range.
    #[error("--road-timeout {} s is invalid: it must be finite and at least 0", Shown(*.0))]
    RoadTimeout(f64),
    /// `--rt-priority` out of SCHED_FIFO's range.
    #[error("--rt-priority {0} is invalid: it must be in 1-99 (SCHED_FIFO's priorities)")]
    RtPriority(i32),
    /// `--duration` not a finite number of seconds at least 0.
    #[error("--duration {0} s is invalid")]
    Duration(f64),
    /// The ROS arguments do not parse, or name an invalid node.
    #[error("--ros-args: {0}")]
    RosArgs(RosArgsError),
    /// Arguments after `--ros-args ... --`.
    #[error(
        "arguments after --ros-args ... --: {0:?}; put quarter-car's own options before --ros-args"
    )]
    AfterRosArgs(Vec<String>),
    /// A parameter file or `-p` value that does not read.
    #[error(transparent)]
    ParamsFile(#[from] ParamsFileError),
    /// The recording to replay.
    #[error(transparent)]
    Replay(#[from] FeedError),
    /// The replayed run's start-up parameters, refused.
    #[error("--replay: the recorded start-up parameters: {0}")]
    RecordedParameters(ParamError),
    /// The start-up parameters, refused (boxed: the list of refusals is the largest case).
    #[error(transparent)]
    Startup(Box<StartupError>),
    /// A parameter the clock sets, refused.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The model of the start-up parameters.
    #[error("start-up parameters")]
    Checker(#[source] ModelError),
    /// `--record`'s folder cannot be made.
    #[error("--record {}: cannot create the folder", .path.display())]
    RecordFolder {
        /// The folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

impl From<StartupError> for PlanError {
    fn from(e: StartupError) -> Self {
        PlanError::Startup(Box::new(e))
    }
}

/// Where `--record` writes: the path itself, or, for a folder (an existing one, or a path ending
/// in `/`, created if missing), `<node>_<UTC start time>.mcap` inside it.
pub(super) fn record_path(
    requested: &std::path::Path,
    node: &str,
    now: std::time::SystemTime,
) -> Result<PathBuf, PlanError> {
    let text = requested.to_string_lossy();
    if !(requested.is_dir() || text.ends_with('/')) {
        return Ok(requested.to_path_buf());
    }
    std::fs::create_dir_all(requested).map_err(|source| PlanError::RecordFolder {
        path: requested.to_path_buf(),
        source,
    })?;
    let secs = now
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0) as i64;
    let t = crate::utc::UtcDateTime::from_unix_s(secs);
    let name = format!(
        "{node}_{:04}{:02}{:02}T{:02}{:02}{:02}Z.mcap",
        t.year, t.month, t.day, t.hour, t.minute, t.second
    );
    Ok(requested.join(name))
}

/// Every parameter's value as JSON, for the recording's metadata (doubles stay doubles: 1.0,
/// integers integers), so a file says how its run was configured.
pub(super) fn parameters_json(store: &ParamStore) -> serde_json::Map<String, serde_json::Value> {
    use serde_json::Value;
    let mut out = serde_json::Map::new();
    for name in store.names() {
        let value = match store.get(&name) {
            Some(ParameterValue::Boolean(b)) => Value::from(*b),
            Some(ParameterValue::Integer(i)) => Value::from(*i),
            Some(ParameterValue::Double(d)) => Value::from(*d),
            Some(ParameterValue::String(s)) => Value::from(s.as_str()),
            Some(ParameterValue::BooleanArray(v)) => Value::from(v.as_slice()),
            Some(ParameterValue::IntegerArray(v)) => Value::from(v.as_slice()),
            Some(ParameterValue::DoubleArray(v)) => Value::from(v.as_slice()),
            Some(ParameterValue::StringArray(v)) => Value::from(v.as_slice()),
            Some(ParameterValue::ByteArray(v)) => Value::from(v.as_slice()),
            Some(ParameterValue::NotSet) | None => Value::Null,
        };
        out.insert(name, value);
    }
    out
}

/// Why the start-up parameters were refused, with where each refused value was written
/// (file:line:column or the `-p` argument).
#[derive(Debug, thiserror::Error)]
pub enum StartupError {
    /// One value refused on its own.
    #[error("{origin}: {error}")]
    One {
        /// Where it was written.
        origin: Origin,
        /// Why it was refused.
        error: ParamError,
    },
    /// Several values refused, each on its own: the first [`MAX_LISTED`] listed, the rest
    /// counted.
    #[error("{} start-up parameters refused:\n{}", .refused.len() + .not_listed, Listed(.refused, *.not_listed))]
    Many {
        /// The listed refusals, in the order the values were written.
        refused: Vec<(Origin, ParamError)>,
        /// How many more were refused.
        not_listed: usize,
    },
    /// Every value accepted on its own, the set refused as a whole.
    #[error("the start-up parameters ({}): {error}", Written(.written))]
    Whole {
        /// Each parameter of the set and where it was written, by name.
        written: Vec<(String, Origin)>,
        /// Why the set was refused.
        error: ParamError,
    },
}

/// At most this many refused start-up values are listed; the rest are counted.
const MAX_LISTED: usize = 20;

/// The lines of [`StartupError::Many`].
struct Listed<'a>(&'a [(Origin, ParamError)], usize);

impl std::fmt::Display for Listed<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (k, (origin, e)) in self.0.iter().enumerate() {
            if k > 0 {
                f.write_str("\n")?;
            }
            write!(f, "  {origin}: {e}")?;
        }
        if self.1 > 0 {
            write!(f, "\n  ... and {} more refused", self.1)?;
        }
        Ok(())
    }
}

/// The set of [`StartupError::Whole`]: `name at origin, ...`.
struct Written<'a>(&'a [(String, Origin)]);

impl std::fmt::Display for Written<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (k, (name, origin)) in self.0.iter().enumerate() {
            if k > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{name} at {origin}")?;
        }
        Ok(())
    }
}

/// The start-up parameters as one change, all or nothing. A refusal names where the refused
/// value was written (file:line:column or the `-p` argument): every value refused on its own,
/// else (a set refused only as a whole) where each value was written.
pub(super) fn prepare_startup(
    store: &ParamStore,
    settings: &std::collections::BTreeMap<String, params_file::Setting>,
    check: &dyn Fn(&Params, &SuspensionMode) -> Result<(), ModelError>,
) -> Result<Change, StartupError> {
    let updates: Vec<(String, ParameterValue)> = settings
        .iter()
        .map(|(n, s)| (n.clone(), s.value.clone()))
        .collect();
    let whole_error = match store.prepare(&updates, true, check) {
        Ok(change) => return Ok(change),
        Err(e) => e,
    };
    // Every value refused on its own, in the order they were written, so one run shows them all;
    // past the first MAX_LISTED only counted (an unknown name is known to be refused without
    // the message), so a file of 200 k unknown keys is a few lines, quickly.
    let mut in_order: Vec<(&String, &params_file::Setting)> = settings.iter().collect();
    in_order.sort_by(|a, b| a.1.origin.cmp(&b.1.origin));
    let mut refused: Vec<(Origin, ParamError)> = Vec::new();
    let mut not_listed = 0usize;
    for (name, s) in in_order {
        if refused.len() == MAX_LISTED && store.get(name).is_none() {
            not_listed += 1;
            continue;
        }
        if let Err(e) = store.prepare(&[(name.clone(), s.value.clone())], true, check) {
            if refused.len() < MAX_LISTED {
                refused.push((s.origin.clone(), e));
            } else {
                not_listed += 1;
            }
        }
    }
    if refused.len() == 1 && not_listed == 0 {
        let (origin, error) = refused.remove(0);
        return Err(StartupError::One { origin, error });
    }
    if !refused.is_empty() {
        return Err(StartupError::Many {
            refused,
            not_listed,
        });
    }
    Err(StartupError::Whole {
        written: settings
            .iter()
            .map(|(n, s)| (n.clone(), s.origin.clone()))
            .collect(),
        error: whole_error,
    })
}

/// What `run` settles from its arguments before any DDS: the step period and publish divisor,
/// the replay plan, the ROS arguments and the node's identity, the start-up parameters (the
/// recorded run's, then the command line's), the clock and when to stop.
pub(super) struct RunPlan {
    pub(super) period_ns: u64,
    /// `~/state` carries every n-th step.
    pub(super) publish_every: u64,
    pub(super) replay: Option<replay_feed::Plan>,
    pub(super) ros_args: ros_args::RosArgs,
    pub(super) identity: ros_args::NodeIdentity,
    pub(super) store: ParamStore,
    /// The model the ROS thread checks parameter sets with, at the start-up parameters.
    pub(super) checker: Model,
    pub(super) mode: ClockMode,
    /// `--steps`, `--duration` or the replay's length; `None`: until SIGINT/SIGTERM.
    pub(super) max_steps: Option<u64>,
    /// `--paused`.
    pub(super) paused: bool,
}

/// The options that have a range of their own, each refused outside it by name.
fn check_options(args: &RunArgs) -> Result<(), PlanError> {
    let d = args.diagnostics_period_s;
    if !(d.is_finite() && d >= MIN_DIAGNOSTICS_PERIOD_S) {
        return Err(PlanError::DiagnosticsPeriod(d));
    }
    let t = args.road_timeout_s;
    if !(t.is_finite() && t >= 0.0) {
        return Err(PlanError::RoadTimeout(t));
    }
    if !(1..=99).contains(&args.rt_priority) {
        return Err(PlanError::RtPriority(args.rt_priority));
    }
    Ok(())
}

/// The shortest `--diagnostics-period` [s].
pub(super) const MIN_DIAGNOSTICS_PERIOD_S: f64 = 0.01;

impl RunPlan {
    pub(super) fn new(args: &RunArgs) -> Result<Self, PlanError> {
        if !(args.rate_hz.is_finite() && args.rate_hz > 0.0 && args.rate_hz <= 1.0e6) {
            return Err(PlanError::Rate(args.rate_hz));
        }
        let period_ns = (1e9 / args.rate_hz).round() as u64;
        check_options(args)?;
        // A replay steps at the recorded rate (this program's recordings say theirs).
        let replay = match &args.replay {
            Some(path) => Some(replay_feed::Plan::read(
                path,
                args.replay_topic.as_deref(),
                args.replay_field.as_deref(),
                period_ns,
            )?),
            None => None,
        };
        let period_ns = match &replay {
            Some(plan)
                if plan.period_ns != period_ns && args.rate_hz != RunArgs::default().rate_hz =>
            {
                return Err(PlanError::RateOfReplay {
                    rate_hz: args.rate_hz,
                    replay: args.replay.clone().unwrap_or_default(),
                    recorded_hz: 1e9 / plan.period_ns as f64,
                })
            }
            Some(plan) => plan.period_ns,
            None => period_ns,
        };
        let publish_every = match args.publish_rate_hz {
            None => 1,
            Some(p) if p.is_finite() && p > 0.0 && p <= args.rate_hz => {
                (args.rate_hz / p).round().max(1.0) as u64
            }
            Some(p) => {
                return Err(PlanError::PublishRate {
                    publish_rate_hz: p,
                    rate_hz: args.rate_hz,
                })
            }
        };
        // `--params-file F` is `--ros-args --params-file F`, read before the other ROS arguments so
        // that `-p` given there still wins, as in rcl.
        let files = args
            .params_file
            .iter()
            .flat_map(|f| ["--params-file".to_string(), f.display().to_string()]);
        let parsed = ros_args::parse_ros_args(
            std::iter::once("--ros-args".to_string())
                .chain(files)
                .chain(args.ros_args.iter().cloned()),
        )
        .map_err(PlanError::RosArgs)?;
        if !parsed.other_args.is_empty() {
            return Err(PlanError::AfterRosArgs(parsed.other_args));
        }
        let ros_args = parsed.ros;
        let identity = ros_args
            .node_identity("quarter_car", "/")
            .map_err(PlanError::RosArgs)?;
        let startup_settings = ros_args.parameters_for(&identity)?;

        let mut store = ParamStore::new();
        let dt_s = period_ns as f64 * 1e-9;
        {
            let check = |p: &Params, m: &SuspensionMode| m.check(p, dt_s, Integrator::Exact);
            if let Some(plan) = &replay {
                // The recorded run's parameters first; the command line's win.
                let known: Vec<(String, ParameterValue)> = plan
                    .parameters
                    .iter()
                    .filter(|(n, _)| store.get(n).is_some())
                    .cloned()
                    .collect();
                let recorded = store
                    .prepare(&known, true, &check)
                    .map_err(PlanError::RecordedParameters)?;
                store.commit(&recorded);
            }
            let startup = prepare_startup(&store, &startup_settings, &check)?;
            store.commit(&startup);
        }
        let checker =
            Model::new(store.physical(), dt_s, Integrator::Exact).map_err(PlanError::Checker)?;
        let mode = args.clock.unwrap_or(if store.use_sim_time() {
            ClockMode::Sim
        } else {
            ClockMode::Wall
        });
        let mode = match &replay {
            Some(plan) => plan.clock(mode)?,
            None => mode,
        };
        if mode == ClockMode::Sim && !store.use_sim_time() {
            let c = store.prepare(
                &[(params::USE_SIM_TIME.into(), ParameterValue::Boolean(true))],
                true,
                &|_, _| Ok(()),
            )?;
            store.commit(&c);
        }
        let max_steps = match (args.steps, args.duration_s) {
            (Some(n), _) => Some(n),
            (None, Some(d)) if d.is_finite() && d >= 0.0 => Some((d / dt_s).round() as u64),
            (None, Some(d)) => return Err(PlanError::Duration(d)),
            (None, None) => None,
        };
        let max_steps = max_steps.or(replay.as_ref().map(|plan| plan.steps));
        if mode == ClockMode::Fast && max_steps.is_none() {
            log::info!("--clock fast without --steps or --duration runs until SIGINT/SIGTERM");
        }
        Ok(Self {
            period_ns,
            publish_every,
            replay,
            ros_args,
            identity,
            store,
            checker,
            mode,
            max_steps,
            paused: args.paused,
        })
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn record_path_names_files_in_a_folder_by_node_and_utc_start() {
        let dir = tempfile::tempdir().unwrap();
        let t = std::time::UNIX_EPOCH + std::time::Duration::from_secs(1_781_356_599);
        let p = super::record_path(dir.path(), "quarter_car", t).unwrap();
        assert_eq!(p, dir.path().join("quarter_car_20260613T131639Z.mcap"));
        let sub = dir.path().join("recordings/");
        let p = super::record_path(&sub, "qc", t).unwrap();
        assert!(sub.is_dir() && p.ends_with("qc_20260613T131639Z.mcap"));
        let file = dir.path().join("run.mcap");
        assert_eq!(super::record_path(&file, "qc", t).unwrap(), file);
    }

    #[test]
    fn options_out_of_their_range_are_refused_by_name() {
        use super::{RunArgs, RunPlan};
        let refused = |args: RunArgs| RunPlan::new(&args).err().map(|e| e.to_string());
        let cases = [
            (
                RunArgs {
                    diagnostics_period_s: 0.0,
                    ..Default::default()
                },
                "--diagnostics-period 0 s is invalid: it must be finite and at least 0.01 s",
            ),
            (
                RunArgs {
                    road_timeout_s: f64::NAN,
                    ..Default::default()
                },
                "--road-timeout NaN s is invalid: it must be finite and at least 0",
            ),
            (
                RunArgs {
                    rt_priority: 0,
                    ..Default::default()
                },
                "--rt-priority 0 is invalid: it must be in 1-99 (SCHED_FIFO's priorities)",
            ),
            (
                RunArgs {
                    rt_priority: 100,
                    realtime: true,
                    ..Default::default()
                },
                "--rt-priority 100 is invalid",
            ),
            (
                RunArgs {
                    rate_hz: -1.0,
                    ..Default::default()
                },
                "--rate -1 Hz is invalid: it must be in (0, 1e6]",
            ),
            (
                RunArgs {
                    rate_hz: 1e308,
                    ..Default::default()
                },
                "--rate 1e308 Hz is invalid",
            ),
        ];
        for (args, want) in cases {
            let e = refused(args).unwrap_or_default();
            assert!(e.starts_with(want), "{want}: {e}");
        }
    }
}
