//! The report at exit: the stop logged, the statistics printed (`--json`: one JSON document).

use std::time::Instant;

use ros2_client::log::LogLevel;

use super::ros::Ros;
use super::rt::ClockMode;
use super::{stats, RunArgs};

pub(super) fn print_report(
    report: &stats::Report,
    json: bool,
    extra: &[(String, serde_json::Value)],
) {
    if json {
        let mut v = serde_json::to_value(report).unwrap_or_default();
        if let serde_json::Value::Object(m) = &mut v {
            for (k, val) in extra {
                m.insert(k.clone(), val.clone());
            }
        }
        println!("{v}");
    } else {
        println!("quarter-car run: statistics");
        let extra = extra.iter().map(|(k, v)| {
            (
                k.clone(),
                v.as_str()
                    .map(str::to_string)
                    .unwrap_or_else(|| v.to_string()),
            )
        });
        for (k, v) in extra.chain(report.pairs()) {
            println!("  {k:<28} {v}");
        }
    }
}

/// Logs the stop and prints the statistics (`--json`: as one JSON document).
pub(super) fn print_exit_report(
    ros: &Ros,
    args: &RunArgs,
    mode: ClockMode,
    started: Instant,
    by_signal: bool,
    extra: Vec<(String, serde_json::Value)>,
) {
    let report = ros.stats.report();
    let wall_s = started.elapsed().as_secs_f64();
    ros.log(
        LogLevel::Info,
        &format!(
            "stopping ({}): {} steps, {} published, {} dropped, {} overruns{}",
            if by_signal { "signal" } else { "done" },
            report.steps,
            report.published,
            report.output_drops,
            report.overruns,
            // Said only when it happened, so the usual line stays as documented.
            if report.publish_errors > 0 {
                format!(
                    ", {} not published ({})",
                    report.publish_errors,
                    super::ros::NOT_PUBLISHED
                )
            } else {
                String::new()
            }
        ),
    );
    print_report(
        &report,
        args.json,
        &[
            ("node".to_string(), serde_json::Value::from(ros.fqn.clone())),
            ("clock".into(), format!("{mode:?}").to_lowercase().into()),
            ("wall_time_s".into(), ((wall_s * 1e3).round() / 1e3).into()),
            ("rate_hz".into(), args.rate_hz.into()),
        ]
        .into_iter()
        .chain(extra)
        .collect::<Vec<_>>(),
    );
}
