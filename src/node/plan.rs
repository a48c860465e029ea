//! The start-up plan: what `run` settles from its arguments before any DDS (the step period,
//! the replay, the ROS arguments and the node's identity, the start-up parameters, the clock,
//! when to stop), and where `--record` writes with what metadata.

use anyhow::{anyhow, bail, Context as _};
use ros2_client::parameters::ParameterValue;

use super::params::{self, Change, ParamStore};
use super::rt::ClockMode;
use super::{params_file, replay_feed, ros_args, RunArgs};
use crate::model::{Integrator, Model, Params, SuspensionMode};

/// Where `--record` writes: the path itself, or, for a folder (an existing one, or a path ending
/// in `/`, created if missing), `<node>_<UTC start time>.mcap` inside it.
pub(super) fn record_path(
    requested: &std::path::Path,
    node: &str,
    now: std::time::SystemTime,
) -> anyhow::Result<std::path::PathBuf> {
    let text = requested.to_string_lossy();
    if !(requested.is_dir() || text.ends_with('/')) {
        return Ok(requested.to_path_buf());
    }
    std::fs::create_dir_all(requested)
        .with_context(|| format!("--record {}: cannot create the folder", requested.display()))?;
    let secs = now
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let name = format!(
        "{node}_{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z.mcap",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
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

/// The start-up parameters as one change, all or nothing. A refusal names where the refused
/// value was written (file:line:column or the `-p` argument): every value refused on its own,
/// else (a set refused only as a whole) where each value was written.
pub(super) fn prepare_startup(
    store: &ParamStore,
    settings: &std::collections::BTreeMap<String, params_file::Setting>,
    check: &dyn Fn(&Params, &SuspensionMode) -> Result<(), String>,
) -> anyhow::Result<Change> {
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
    const MAX_LISTED: usize = 20;
    let mut in_order: Vec<(&String, &params_file::Setting)> = settings.iter().collect();
    in_order.sort_by(|a, b| a.1.origin.cmp(&b.1.origin));
    let mut refused: Vec<(&params_file::Origin, String)> = Vec::new();
    let mut not_listed = 0usize;
    for (name, s) in in_order {
        if refused.len() == MAX_LISTED && store.get(name).is_none() {
            not_listed += 1;
            continue;
        }
        if let Err(e) = store.prepare(&[(name.clone(), s.value.clone())], true, check) {
            if refused.len() < MAX_LISTED {
                refused.push((&s.origin, e));
            } else {
                not_listed += 1;
            }
        }
    }
    match refused.as_slice() {
        [] => {}
        [(origin, e)] => bail!("{origin}: {e}"),
        all => {
            let mut lines: Vec<String> = all
                .iter()
                .map(|(origin, e)| format!("  {origin}: {e}"))
                .collect();
            if not_listed > 0 {
                lines.push(format!("  ... and {not_listed} more refused"));
            }
            bail!(
                "{} start-up parameters refused:\n{}",
                all.len() + not_listed,
                lines.join("\n")
            )
        }
    }
    let origins: Vec<String> = settings
        .iter()
        .map(|(n, s)| format!("{n} at {}", s.origin))
        .collect();
    bail!(
        "the start-up parameters ({}): {whole_error}",
        origins.join(", ")
    )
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
fn check_options(args: &RunArgs) -> anyhow::Result<()> {
    let d = args.diagnostics_period_s;
    if !(d.is_finite() && d >= MIN_DIAGNOSTICS_PERIOD_S) {
        bail!(
            "--diagnostics-period {} s is invalid: it must be finite and at least {MIN_DIAGNOSTICS_PERIOD_S} s",
            crate::model::Shown(d)
        );
    }
    let t = args.road_timeout_s;
    if !(t.is_finite() && t >= 0.0) {
        bail!(
            "--road-timeout {} s is invalid: it must be finite and at least 0",
            crate::model::Shown(t)
        );
    }
    if !(1..=99).contains(&args.rt_priority) {
        bail!(
            "--rt-priority {} is invalid: it must be in 1-99 (SCHED_FIFO's priorities)",
            args.rt_priority
        );
    }
    Ok(())
}

/// The shortest `--diagnostics-period` [s].
pub(super) const MIN_DIAGNOSTICS_PERIOD_S: f64 = 0.01;

impl RunPlan {
    pub(super) fn new(args: &RunArgs) -> anyhow::Result<Self> {
        if !(args.rate_hz.is_finite() && args.rate_hz > 0.0 && args.rate_hz <= 1.0e6) {
            bail!(
                "--rate {} Hz is invalid: it must be in (0, 1e6]",
                crate::model::Shown(args.rate_hz)
            );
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
                bail!(
                    "--rate {} Hz: {} steps at {} Hz, and a replay runs at the recorded rate",
                    args.rate_hz,
                    args.replay
                        .as_ref()
                        .map(|p| p.display().to_string())
                        .unwrap_or_default(),
                    1e9 / plan.period_ns as f64
                )
            }
            Some(plan) => plan.period_ns,
            None => period_ns,
        };
        let publish_every = match args.publish_rate_hz {
            None => 1,
            Some(p) if p.is_finite() && p > 0.0 && p <= args.rate_hz => {
                (args.rate_hz / p).round().max(1.0) as u64
            }
            Some(p) => bail!(
                "--publish-rate {p} Hz is invalid: it must be in (0, rate = {} Hz]",
                args.rate_hz
            ),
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
        .map_err(|e| anyhow!("--ros-args: {e}"))?;
        if !parsed.other_args.is_empty() {
            bail!(
                "arguments after --ros-args ... --: {:?}; put quarter-car's own options before --ros-args",
                parsed.other_args
            );
        }
        let ros_args = parsed.ros;
        let identity = ros_args
            .node_identity("quarter_car", "/")
            .map_err(|e| anyhow!("--ros-args: {e}"))?;
        let startup_settings = ros_args.parameters_for(&identity)?;

        let mut store = ParamStore::new();
        let dt_s = period_ns as f64 * 1e-9;
        {
            let check = |p: &Params, m: &SuspensionMode| {
                m.check(p, dt_s, Integrator::Exact)
                    .map_err(|e| e.to_string())
            };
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
                    .map_err(|e| anyhow!("--replay: the recorded start-up parameters: {e}"))?;
                store.commit(&recorded);
            }
            let startup = prepare_startup(&store, &startup_settings, &check)?;
            store.commit(&startup);
        }
        let checker =
            Model::new(store.physical(), dt_s, Integrator::Exact).context("start-up parameters")?;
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
            let c = store
                .prepare(
                    &[(params::USE_SIM_TIME.into(), ParameterValue::Boolean(true))],
                    true,
                    &|_, _| Ok(()),
                )
                .map_err(|e| anyhow!(e))?;
            store.commit(&c);
        }
        let max_steps = match (args.steps, args.duration_s) {
            (Some(n), _) => Some(n),
            (None, Some(d)) if d.is_finite() && d >= 0.0 => Some((d / dt_s).round() as u64),
            (None, Some(d)) => bail!("--duration {d} s is invalid"),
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
