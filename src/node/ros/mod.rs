//! The ROS thread: [`Ros`] owns the node and everything that talks DDS except the state writer
//! (input checks, the parameter handler of both service mappings, `/parameter_events`,
//! `/rosout`); its loop polls the readers and servers, announces replayed parameter sets, warns
//! of a stale road and publishes `/diagnostics`.

use std::sync::Arc;

use ros2_client::builtin_interfaces::Time;
use ros2_client::dds::{Node, Publisher, Subscription};
use ros2_client::log::LogLevel;
use ros2_client::parameters::raw;
use ros2_client::rosout;

use super::params::ParamStore;
use super::ring;
use super::rt::{ClockMode, Command, Input};
use super::stats::Stats;
use crate::model::Model;

mod clock;
mod diagnostics;
mod input;
mod parameters;
mod thread;

pub(super) use diagnostics::NOT_PUBLISHED;
pub(super) use parameters::{Announce, ReplayedParams};
pub(super) use thread::{log_start, ros_thread, wait_for_subscriber, DDS_LOST};

pub(super) fn now_ns() -> i64 {
    Time::now().to_nanos()
}

/// Capacity of the loop's input queue (road samples, `/clock`), which this thread fills.
pub(super) const INPUT_QUEUE: usize = 4096;

/// The ROS side: owns the node and everything that talks DDS except the state writer.
pub(super) struct Ros {
    pub(super) node: Node,
    pub(super) fqn: String,
    pub(super) store: ParamStore,
    pub(super) checker: Model,
    pub(super) commands: ring::Producer<Command>,
    pub(super) inputs: ring::Producer<Input>,
    pub(super) garbage: ring::Consumer<Box<crate::road::RoadSource>>,
    pub(super) loop_thread: Option<std::thread::Thread>,
    pub(super) stats: Arc<Stats>,
    pub(super) mode: ClockMode,
    pub(super) last_road_stamp_ns: Option<i64>,
    /// Driven by `--replay`: the road_profile topic is not an input.
    pub(super) replaying: bool,
    pub(super) last_clock_ns: Option<i64>,
    pub(super) reported: std::collections::BTreeSet<&'static str>,
    pub(super) events: Publisher<raw::ParameterEvent>,
    pub(super) service_errors: u64,
    pub(super) record: Option<ring::Producer<crate::record::RecordItem>>,
    /// Full name of `~/state` (a lock-step loop starts once it has a subscriber).
    pub(super) state_name: String,
    /// A car of a fleet (`run --cars`): its number (1, 2, ...); its clock stays the wall clock.
    pub(super) fleet_car: Option<usize>,
}

impl Ros {
    /// Logs through `log` (stderr, filtered by RUST_LOG) and to /rosout.
    pub(super) fn log(&self, level: LogLevel, text: &str) {
        let local = match level {
            LogLevel::Fatal | LogLevel::Error => log::Level::Error,
            LogLevel::Warn => log::Level::Warn,
            LogLevel::Info => log::Level::Info,
            LogLevel::Debug => log::Level::Debug,
        };
        log::log!(local, "{}: {text}", self.fqn);
        rosout!(self.node, level, "{text}");
    }

    /// Logs `text` the first time `kind` happens; later ones are only counted.
    pub(super) fn report_once(&mut self, kind: &'static str, text: impl FnOnce() -> String) {
        if self.reported.insert(kind) {
            let t = text();
            self.log(
                LogLevel::Warn,
                &format!("{t} (reported once; /diagnostics counts the rest)"),
            );
        }
    }

    pub(super) fn wake_loop(&self) {
        if let Some(t) = &self.loop_thread {
            t.unpark();
        }
    }
}

pub(super) fn drain<M: serde::de::DeserializeOwned + 'static>(
    sub: &Subscription<M>,
    mut f: impl FnMut(M),
) -> usize {
    let mut n = 0;
    loop {
        match sub.take() {
            Ok(Some((m, _info))) => {
                f(m);
                n += 1;
            }
            Ok(None) => break,
            Err(_) => {
                n += 1; // a sample that did not deserialize: skip it
                if n > 100_000 {
                    break;
                }
            }
        }
    }
    n
}
