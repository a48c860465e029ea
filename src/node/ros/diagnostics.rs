//! `/diagnostics` and the warnings of a stale road or command, once per episode.

use std::time::{Duration, Instant};

use ros2_client::builtin_interfaces::Time;
use ros2_client::log::LogLevel;

use crate::msgs::{DiagnosticArray, DiagnosticStatus, Header, KeyValue};
use crate::node::rt::{ClockMode, Command};
use crate::node::stats::{self, Stats};

use super::*;

/// Queues a /diagnostics message for the recording, if there is one.
pub(super) fn record_diagnostics(ros: &mut Ros, stats: &Stats, msg: &DiagnosticArray) {
    let stamp_ns = ros.record_stamp_ns();
    if let Some(r) = ros.record.as_mut() {
        let item = crate::record::RecordItem::Diagnostics {
            stamp_ns,
            array: msg.clone(),
        };
        if r.try_push(item).is_err() {
            stats.record_drops.inc();
        }
    }
}

/// Stale road: warn on the first episode, then at most every 10 s (a peer that stutters must
/// not flood the log); /diagnostics shows the state every period.
#[derive(Default)]
pub(super) struct StaleRoadWarnings {
    pub(super) was_stale: bool,
    pub(super) episodes: u64,
    pub(super) last_warning: Option<Instant>,
}

impl StaleRoadWarnings {
    pub(super) fn update(&mut self, stale: bool, ros: &Ros) {
        if stale != self.was_stale {
            self.was_stale = stale;
            if stale {
                self.episodes += 1;
                let stale_episodes = self.episodes;
                if self
                    .last_warning
                    .is_none_or(|t: Instant| t.elapsed() >= Duration::from_secs(10))
                {
                    self.last_warning = Some(Instant::now());
                    ros.log(
                        LogLevel::Warn,
                        &format!("road_profile samples stopped coming: the road holds the last sample's value (episode {stale_episodes})"),
                    );
                }
            }
        }
    }
}

/// A lock-step loop publishes its first state once `~/state` has a subscriber: this watches
/// for one (discovered, then given a moment to match) and tells the loop.
#[derive(Default)]
pub(super) struct SubscriberWatch {
    seen: Option<Instant>,
    signalled: bool,
}

impl SubscriberWatch {
    /// Discovered is not yet matched: the loop is told this long after.
    const MATCH_GRACE: Duration = Duration::from_millis(200);

    pub(super) fn signalled(&self) -> bool {
        self.signalled
    }

    pub(super) fn update(&mut self, ros: &mut Ros) {
        if ros.mode != ClockMode::LockStep {
            return;
        }
        match self.seen {
            None if ros.node.subscription_count(&ros.state_name) > 0 => {
                self.seen = Some(Instant::now())
            }
            Some(t)
                if t.elapsed() >= Self::MATCH_GRACE
                    && ros.commands.try_push(Command::StateSubscribed).is_ok() =>
            {
                self.signalled = true;
                ros.wake_loop();
            }
            _ => {}
        }
    }
}

/// Stale actuator commands: one line per episode (the first, then at most one every 10 s,
/// numbered, so a controller that stutters does not flood the log); /diagnostics shows the
/// state every period and counts the episodes.
#[derive(Default)]
pub(super) struct StaleCommandWarnings {
    was_stale: bool,
    last_warning: Option<Instant>,
}

impl StaleCommandWarnings {
    pub(super) fn update(&mut self, stale: bool, ros: &Ros) {
        if stale == self.was_stale {
            return;
        }
        self.was_stale = stale;
        if stale
            && self
                .last_warning
                .is_none_or(|t: Instant| t.elapsed() >= Duration::from_secs(10))
        {
            self.last_warning = Some(Instant::now());
            let episode = ros.stats.commands.stale_episodes.get();
            let timeout = ros.store.command_timeout_s();
            ros.log(
                LogLevel::Warn,
                &format!("actuator_command stopped coming: the latest is older than command_timeout ({timeout} s), the car runs passive until the next (stale episode {episode})"),
            );
        }
    }
}

/// One /diagnostics message: the period's statistics beside the totals; WARN while the road or
/// the actuator command is stale or when the period had overruns or dropped samples.
pub(super) fn diagnostics_message(
    fqn: &str,
    stale: bool,
    command_stale: bool,
    period: &stats::PeriodReport,
    report: &stats::Report,
) -> DiagnosticArray {
    let worse = period.period_overruns > 0 || period.period_output_drops > 0;
    let non_finite = period.period_non_finite_steps > 0;
    let refused = period.period_publish_errors > 0;
    let level = if stale || command_stale || worse || non_finite || refused {
        DiagnosticStatus::WARN
    } else {
        DiagnosticStatus::OK
    };
    let message = if non_finite {
        NON_FINITE.to_string()
    } else if refused {
        format!("states not published: {NOT_PUBLISHED}")
    } else if stale {
        "road samples stale".to_string()
    } else if command_stale {
        "actuator commands stale: running passive".to_string()
    } else if worse {
        "overruns or dropped samples in the last period".to_string()
    } else {
        "running".to_string()
    };
    DiagnosticArray {
        header: Header {
            stamp: Time::now(),
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: format!("{fqn}: loop"),
            message,
            hardware_id: fqn.to_string(),
            values: stats::pairs(period)
                .into_iter()
                .chain(
                    stats::pairs(&period.commands)
                        .into_iter()
                        .map(|(k, v)| (format!("period_{k}"), v)),
                )
                .chain(report.pairs())
                .map(|(key, value)| KeyValue { key, value })
                .collect(),
        }],
    }
}

/// What `/diagnostics` and the log say of a period with a non-finite state.
pub(super) const NON_FINITE: &str =
    "non-finite state in the last period: each such step was reset to the last finite state";

/// Why a state was not published: rustdds refuses a write while the reliable send window is full.
pub(in crate::node) const NOT_PUBLISHED: &str = "the DDS writer refused them, its send window full of states a reliable reader has not acknowledged";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_period_with_a_non_finite_step_is_a_warning() {
        let stats = Stats::default();
        let mut periods = stats::PeriodStats::new(&stats);
        let (period, report) = periods.next(&stats);
        let quiet = diagnostics_message("/qc", false, false, &period, &report);
        assert_eq!(quiet.status[0].level, DiagnosticStatus::OK);
        stats.non_finite_steps.inc();
        let (period, report) = periods.next(&stats);
        assert_eq!(period.period_non_finite_steps, 1);
        let msg = diagnostics_message("/qc", false, false, &period, &report);
        assert_eq!(msg.status[0].level, DiagnosticStatus::WARN);
        assert_eq!(msg.status[0].message, NON_FINITE);
        // Only in that period.
        let (period, report) = periods.next(&stats);
        let after = diagnostics_message("/qc", false, false, &period, &report);
        assert_eq!(after.status[0].level, DiagnosticStatus::OK);
    }

    #[test]
    fn a_period_with_states_not_published_is_a_warning_that_says_so() {
        let stats = Stats::default();
        let mut periods = stats::PeriodStats::new(&stats);
        stats.publish_errors.add(3);
        let (period, report) = periods.next(&stats);
        assert_eq!(period.period_publish_errors, 3);
        let msg = diagnostics_message("/qc", false, false, &period, &report);
        assert_eq!(msg.status[0].level, DiagnosticStatus::WARN);
        assert!(msg.status[0].message.contains("not published"));
        let (period, report) = periods.next(&stats);
        let after = diagnostics_message("/qc", false, false, &period, &report);
        assert_eq!(after.status[0].level, DiagnosticStatus::OK);
    }
}
