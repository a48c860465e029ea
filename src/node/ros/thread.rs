//! The ROS thread's loop and its start: the start-up log, the wait for a subscriber.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ros2_client::builtin_interfaces::Time;
use ros2_client::log::LogLevel;
use rustdds::mio1;

use crate::node::endpoints::{Fired, Polled, Resolved};
use crate::node::error::RunError;
use crate::node::stats::{self};
use crate::node::{os, ros_args, services, sim_services};

use super::diagnostics::{
    diagnostics_message, record_diagnostics, StaleCommandWarnings, StaleRoadWarnings,
    SubscriberWatch, NON_FINITE, NOT_PUBLISHED,
};
use super::parameters::{Announce, ReplayedParams};
use super::*;

/// Logs what start-up settled: ROS options given but not supported, the names, the
/// loopback confinement of the sockets, and the node's rate, clock and road.
pub(in crate::node) fn log_start(
    ros: &Ros,
    ros_args: &ros_args::RosArgs,
    ep: &Resolved,
    rate_hz: f64,
    publish_every: u64,
) {
    let (fqn, domain, state_name, road_name, sp_name) = (
        &ep.fqn,
        ep.domain,
        &ep.state_name,
        &ep.road_name,
        &ep.sp_name,
    );
    for warning in ros_args.unsupported_options() {
        ros.log(LogLevel::Warn, &warning);
    }
    log::debug!(
        "{fqn}: topics {state_name}, {road_name}, {sp_name}; parameter services {} and five more",
        ep.get_parameters_name
    );

    let loopback_note = if ep.loopback {
        let c = ep
            .confined
            .clone()
            .unwrap_or_else(os::confine_udp_to_loopback);
        for f in &c.failed {
            ros.log(LogLevel::Warn, &format!("loopback-only: could not tie UDP socket {f} to lo (SO_BINDTODEVICE needs CAP_NET_RAW); it still listens on every interface: run inside a network namespace holding only lo"));
        }
        format!(
            "loopback only: {} UDP sockets on 127.0.0.1, {} tied to lo, {} not confined",
            c.loopback_bound,
            c.tied_to_lo,
            c.failed.len()
        )
    } else {
        "discovery on all interfaces".to_string()
    };
    let mode = ros.mode;
    ros.log(
        LogLevel::Info,
        &format!(
            "node {fqn} on domain {domain} ({loopback_note}): {:.1} Hz, clock {mode:?}, publishing {state_name} every {publish_every} step(s); road {}",
            rate_hz,
            ros.store.road().kind()
        ),
    );
}

/// `--wait-for-subscriber`: waits up to `wait_s` for a reader of `~/state` (or a stop).
pub(in crate::node) fn wait_for_subscriber(ros: &Ros, state_name: &str, wait_s: f64) {
    let until = Instant::now() + Duration::from_secs_f64(wait_s.max(0.0));
    let mut seen = false;
    while Instant::now() < until && !os::stop_requested() {
        if ros.node.subscription_count(state_name) > 0 {
            seen = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    if seen {
        // Discovered is not yet matched: give the writer a moment to match the reader.
        std::thread::sleep(Duration::from_millis(300));
    } else {
        ros.log(
            LogLevel::Warn,
            &format!("no subscriber of {state_name} after {wait_s} s; starting anyway"),
        );
    }
}

/// How the ROS thread's loop ended.
pub(in crate::node) struct RosThreadEnd {
    /// When it started: the report's wall time counts from here.
    pub(in crate::node) started: Instant,
    /// It stopped because rustdds's threads had ended ([`DDS_LOST`]).
    pub(in crate::node) dds_lost: bool,
}

/// The ROS thread's loop: takes and checks inputs, serves the parameter services, announces
/// replayed parameter sets, warns of a stale road and publishes /diagnostics every
/// `diag_period`, until a signal, the loop's end or the loss of the DDS threads.
pub(in crate::node) fn ros_thread(
    ros: &mut Ros,
    io: &mut Polled,
    mut replay_params: ReplayedParams,
    road_stale: &AtomicBool,
    loop_done: &AtomicBool,
    diag_period: Duration,
    loopback: bool,
) -> Result<RosThreadEnd, RunError> {
    let stats = Arc::clone(&ros.stats);
    let mut events = mio1::Events::with_capacity(64);
    let mut next_diag = Instant::now() + diag_period;
    let mut periods = stats::PeriodStats::new(&stats);
    // rustdds's event loop and discovery threads end for good on an interrupted poll, which
    // stopping and continuing the process (Ctrl-Z, fg; SIGSTOP, SIGCONT) causes: the node can
    // then no longer talk DDS, so it stops and says why instead of running on mute.
    let dds_threads = os::threads_named(DDS_THREAD_PREFIX);
    let mut dds_lost = false;
    // What discovery knows, logged (debug) when it changes: for a peer that sees the node but
    // gets no reply, whether the node ever learnt of that peer's endpoints.
    let mut discovered = (0, 0);
    // Publish-refusal episodes: periods in a row whose states the DDS writer refused.
    let (mut publish_refused_before, mut publish_refusals) = (false, 0u64);
    let mut stale_road = StaleRoadWarnings::default();
    let mut stale_command = StaleCommandWarnings::default();
    let mut refusals_seen = [0u64; 2];
    let mut subscribed = SubscriberWatch::default();
    let started = Instant::now();
    // The participant's status events go to one reader: car 1's in a fleet.
    let mut refused = ros
        .fleet_car
        .is_none_or(|k| k == 1)
        .then(|| crate::node::security::RefusedParticipants::new(&io.participant));
    let mut poll_timeout = Duration::from_millis(50);
    // The first round takes whatever came before the poll was set up.
    let mut first_round = true;
    loop {
        // Woken for the next /diagnostics too, so its periods keep their length.
        let timeout = poll_timeout.min(next_diag.saturating_duration_since(Instant::now()));
        match io.poll.poll(&mut events, Some(timeout)) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(RunError::Poll(e)),
        }
        // Only the readers and servers whose token fired are taken from: a take costs a
        // syscall even when empty, and some 30 of them on every wake were most of this
        // thread's syscalls (BENCHMARKS.md, "Where a car's CPU goes").
        let fired = if std::mem::take(&mut first_round) {
            Fired::ALL
        } else {
            Fired::from_tokens(events.iter().map(|e| e.token().0), io.sim_first_token)
        };
        if fired.road {
            drain(&io.road_sub, |m| ros.on_road(m));
        }
        if fired.clock {
            drain(&io.clock_sub, |m| ros.on_clock(m));
        }
        if fired.sp {
            drain(&io.sp_sub, |m| ros.on_suspension_params(m));
        }
        if fired.actuator {
            drain(&io.actuator_sub, |m| ros.on_actuator(m));
        }
        ros.report_loop_refusals(&mut refusals_seen);
        if !subscribed.signalled() {
            subscribed.update(ros);
        }
        while ros.garbage.try_pop().is_some() {}
        // A replayed parameter set is announced once the loop has stepped with it, a replayed
        // event once the loop is at its step.
        while let Some((take_at, what)) = replay_params.front() {
            let due = match what {
                Announce::Params(_) | Announce::Damper(_) | Announce::Timeout(_) => {
                    stats.steps.get() > *take_at
                }
                Announce::Sim(_) => stats.steps.get() >= *take_at,
            };
            if !due {
                break;
            }
            match replay_params.pop_front() {
                Some((_, Announce::Params(p))) => ros.announce_replayed(p),
                Some((_, Announce::Damper(mode))) => ros.announce_replayed_damper(mode),
                Some((_, Announce::Timeout(ns))) => ros.announce_replayed_timeout(ns),
                Some((_, Announce::Sim(e))) => {
                    let msg = crate::record::sim_events::to_diagnostics(&ros.fqn, &e, Time::now());
                    record_diagnostics(ros, &stats, &msg);
                    let _ = io.diag_pub.publish(msg);
                }
                None => break,
            }
        }
        // Held replies are sent as soon as their client can hear them, new request or not.
        if fired.params || io.fastrtps.pending() + io.cyclone.pending() > 0 {
            let mut readers = services::Readers::new(&io.participant);
            io.fastrtps.serve(ros, &mut readers);
            io.cyclone.serve(ros, &mut readers);
        }
        if fired.sim || io.sim.has_work() {
            let mut readers = services::Readers::new(&io.participant);
            let mut link = sim_services::LoopLink {
                commands: &mut ros.commands,
                loop_thread: ros.loop_thread.as_ref(),
                sync: &io.sim_sync,
                stats: &stats,
                publish_every: io.publish_every,
            };
            let mut errors = Vec::new();
            io.sim
                .serve(&mut link, &mut readers, &mut |e| errors.push(e));
            for e in errors {
                services::ParamHandler::service_error(ros, e);
            }
            // What simulation control did, on /diagnostics and in the recording.
            for msg in io.sim.take_events(&ros.fqn) {
                record_diagnostics(ros, &stats, &msg);
                let _ = io.diag_pub.publish(msg);
            }
        }
        // QUITTING: the node ends once its replies are out (or could not be, in time).
        if let Some(since) = io.sim.quitting_since() {
            if !io.sim.busy() || since.elapsed() > services::REPLY_HOLD_LIMIT {
                break;
            }
        }
        poll_timeout = if io.sim.busy() {
            // Steps are answered as soon as they are published.
            Duration::from_millis(1)
        } else if io.fastrtps.pending() + io.cyclone.pending() > 0 {
            services::REPLY_FLUSH_PERIOD
        } else {
            Duration::from_millis(50)
        };

        let stale = road_stale.load(Ordering::Relaxed);
        stale_road.update(stale, ros);
        let command_stale = stats.commands.stale.load(Ordering::Relaxed);
        stale_command.update(command_stale, ros);
        let now = Instant::now();
        if now >= next_diag {
            next_diag += diag_period;
            if next_diag <= now {
                next_diag = now + diag_period; // after a stall of this thread: no burst of short periods
            }
            // The process's sockets and threads are watched by one ROS thread only: in a fleet,
            // car 1's (scanned by every car, they were 85 % of a 30-car fleet's CPU).
            let watches_process = ros.fleet_car.is_none_or(|k| k == 1);
            if loopback && watches_process {
                // rustdds may open sockets later (new peers): keep them on lo too.
                let c = os::confine_udp_to_loopback();
                for f in &c.failed {
                    ros.report_once("confine", || {
                        format!("loopback-only: could not tie UDP socket {f} to lo")
                    });
                }
            }
            // (A SIGINT taken by one of those threads ends it too: that is a stop, not a loss.)
            if watches_process
                && !os::stop_requested()
                && os::threads_named(DDS_THREAD_PREFIX) < dds_threads
            {
                dds_lost = true;
                ros.log(LogLevel::Error, DDS_LOST);
                break;
            }
            for line in refused.iter_mut().flat_map(|r| r.take_new()) {
                ros.log(LogLevel::Warn, &line);
            }
            if log::log_enabled!(log::Level::Debug) {
                let now_discovered = (
                    io.participant.discovered_readers().len(),
                    io.participant.discovered_writers().len(),
                );
                if now_discovered != discovered {
                    discovered = now_discovered;
                    let fqn = &ros.fqn;
                    log::debug!(
                        "{fqn}: discovery knows {} readers and {} writers of other participants",
                        discovered.0,
                        discovered.1
                    );
                }
            }
            let (period, report) = periods.next(&stats);
            // One line an episode (periods in a row with states the writer refused); the counts
            // go to /diagnostics and the exit report.
            let refusing = period.period_publish_errors > 0;
            if refusing && !publish_refused_before {
                publish_refusals += 1;
                ros.log(
                    LogLevel::Warn,
                    &format!(
                        "{} states not published in the last {:.1} s: {NOT_PUBLISHED} (episode {publish_refusals}; publish_errors counts them)",
                        period.period_publish_errors, period.period_s
                    ),
                );
            }
            publish_refused_before = refusing;
            if period.period_non_finite_steps > 0 {
                ros.log(
                    LogLevel::Warn,
                    &format!("{NON_FINITE} ({} steps)", period.period_non_finite_steps),
                );
            }
            let mut msg = diagnostics_message(&ros.fqn, stale, command_stale, &period, &report);
            io.sim.add_diagnostics(&mut msg);
            record_diagnostics(ros, &stats, &msg);
            let _ = io.diag_pub.publish(msg);
        }
        if os::stop_requested() || loop_done.load(Ordering::Acquire) {
            break;
        }
    }
    Ok(RosThreadEnd { started, dds_lost })
}

/// How rustdds names its threads (`RustDDS Participant N event loop`, `RustDDS discovery thread`).
const DDS_THREAD_PREFIX: &str = "RustDDS";
pub(in crate::node) const DDS_LOST: &str = "the DDS stack's threads ended (rustdds ends them when the process is stopped and continued, as Ctrl-Z and fg do): the node can no longer publish or serve; stopping";
