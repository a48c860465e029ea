//! Why `quarter-car run` cannot start a node, or ended without success: [`RunError`], with the
//! DDS set-up's refusals in [`EndpointError`]. Each case names what failed (the thread, the
//! topic, the service, the variable) and holds the error it got as a value; the messages are
//! built here, in Display.

use std::path::PathBuf;

use ros2_client::dds::ServiceMapping;

use super::plan::PlanError;
use super::ros::DDS_LOST;
use super::ros_args::RosArgsError;
use super::rt::ClockMode;
use super::security::ConfigureError;
use crate::model::ModelError;
use crate::record::RecordError;

/// A thread the node spawns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeThread {
    /// The writer of `--record`.
    Recorder,
    /// The writer of `~/state`.
    Publisher,
    /// The loop that steps the model.
    Loop,
    /// The feeder of `--replay`.
    ReplayFeeder,
    /// `--cars`: the one writer of every car's `~/state`.
    FleetPublisher,
    /// `--cars`: the one loop that steps every car.
    FleetLoop,
}

impl std::fmt::Display for NodeThread {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NodeThread::Recorder => "the recorder thread",
            NodeThread::Publisher => "the publisher thread",
            NodeThread::Loop => "the loop thread",
            NodeThread::ReplayFeeder => "the replay feeder",
            NodeThread::FleetPublisher => "the fleet's publisher thread",
            NodeThread::FleetLoop => "the fleet's loop thread",
        })
    }
}

/// Why the node cannot run, or its run did not succeed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A run option or start-up value refused.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The node's DDS participant, topics or services cannot be made.
    #[error(transparent)]
    Endpoint(#[from] EndpointError),
    /// The signal handlers cannot be installed.
    #[error("installing SIGINT/SIGTERM handlers")]
    Signals(#[source] std::io::Error),
    /// A thread cannot be spawned.
    #[error("spawning {thread}")]
    Spawn {
        /// Which.
        thread: NodeThread,
        /// The operating system's refusal.
        source: std::io::Error,
    },
    /// `--record` names the file `--replay` reads.
    #[error("--record")]
    RecordOwnInput(#[source] RecordError),
    /// The `--record` file cannot be created.
    #[error("--record {}", .path.display())]
    Record {
        /// The file.
        path: PathBuf,
        /// Why.
        source: RecordError,
    },
    /// A car's loop or publishing cannot be handed to the fleet's thread: it has ended.
    #[error("{0} has ended")]
    FleetThreadEnded(NodeThread),
    /// The loop cannot be built from the start-up values.
    #[error("the loop: {0}")]
    Loop(#[source] ModelError),
    /// The ROS thread's poll of the DDS readers failed.
    #[error("polling DDS readers")]
    Poll(#[source] std::io::Error),
    /// rustdds's threads ended (a stop and continue of the process).
    #[error("{DDS_LOST}")]
    DdsLost,
    /// The run went on, but its recording is not what was asked for.
    #[error("the recording failed ({error}): it holds the record_states_written states of the statistics; `quarter-car recover` makes it a valid file")]
    RecordingFailed {
        /// The recorder's first error (written in the message, so not also a cause).
        error: RecordError,
    },
    /// `--cars` out of its range.
    #[error("--cars {cars} is invalid: it must be in 1-{max}")]
    Cars {
        /// `--cars`.
        cars: usize,
        /// The most cars a fleet runs.
        max: usize,
    },
    /// `--replay` with `--cars`.
    #[error(
        "--replay with --cars {0}: a replay drives one node; replay each car's recording \
         (run.carK.mcap) with its own `quarter-car run --replay`"
    )]
    FleetReplay(usize),
    /// A fleet asked for another clock than the wall clock.
    #[error(
        "--cars {cars} steps every car on the wall clock: --clock {} (or use_sim_time) is not \
         carried by a fleet; run such cars as separate nodes",
        clap::ValueEnum::to_possible_value(.clock).map_or_else(String::new, |v| v.get_name().to_owned())
    )]
    FleetClock {
        /// `--cars`.
        cars: usize,
        /// The clock asked for.
        clock: ClockMode,
    },
    /// A car's own parameters set `use_sim_time`.
    #[error("car {car} of {cars}: its parameters set use_sim_time, and a fleet steps every car on the wall clock")]
    CarSimTime {
        /// The car (1, 2, ...).
        car: usize,
        /// `--cars`.
        cars: usize,
    },
    /// A car of a fleet cannot start or did not end well.
    #[error("car {car} of {cars}")]
    Car {
        /// The car (1, 2, ...).
        car: usize,
        /// `--cars`.
        cars: usize,
        /// Why.
        source: Box<RunError>,
    },
    /// A car's thread cannot be spawned.
    #[error("spawning the thread of car {car}")]
    SpawnCar {
        /// The car (1, 2, ...).
        car: usize,
        /// The operating system's refusal.
        source: std::io::Error,
    },
    /// A car's thread panicked.
    #[error("the thread panicked")]
    Panicked,
}

impl RunError {
    /// This error as a line of a fleet's report: each cause after the last, joined by ": ",
    /// leaving out one whose text the line already holds.
    pub fn one_line(&self) -> String {
        let mut line = self.to_string();
        let mut cause = std::error::Error::source(self);
        while let Some(c) = cause {
            let text = c.to_string();
            if !line.contains(&text) {
                line = format!("{line}: {text}");
            }
            cause = c.source();
        }
        line
    }
}

/// Why the node's DDS participant, ROS context, node, topics, readers, writers, services or
/// poll cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum EndpointError {
    /// `ROS_DOMAIN_ID` is not a number.
    #[error("ROS_DOMAIN_ID={text:?} is not a domain number")]
    DomainText {
        /// The variable's value.
        text: String,
        /// Why it does not parse.
        source: std::num::ParseIntError,
    },
    /// `ROS_DOMAIN_ID` out of ROS 2's range.
    #[error("ROS_DOMAIN_ID={0} is out of range (0-232)")]
    DomainRange(u16),
    /// DDS security refused (or cannot be had).
    #[error(transparent)]
    Security(#[from] ConfigureError),
    /// rustdds cannot make the participant.
    #[error("creating the DDS participant on domain {domain}: {error:?}")]
    Participant {
        /// The domain.
        domain: u16,
        /// rustdds's refusal.
        error: rustdds::dds::CreateError,
    },
    /// ros2-client cannot make its context on the participant.
    #[error("ROS context: {0:?}")]
    Context(ros2_client::CreateError),
    /// The node's name and namespace are not a ROS node name.
    #[error("node name {name:?} in namespace {namespace:?}: {error:?}")]
    NodeName {
        /// The node's name.
        name: String,
        /// Its namespace.
        namespace: String,
        /// Why not.
        error: ros2_client::names::NameError,
    },
    /// ros2-client cannot make the node.
    #[error("creating the node: {0}")]
    Node(#[source] ros2_client::dds::NodeCreateError),
    /// A topic's name does not resolve (a remapping).
    #[error("topic {name}: {source}")]
    TopicResolve {
        /// The name as the node asks for it (`~/state`).
        name: &'static str,
        /// Why.
        source: RosArgsError,
    },
    /// A resolved topic name is not a ROS name.
    #[error("bad ROS name {name:?}: {error:?}")]
    TopicName {
        /// The resolved name.
        name: String,
        /// Why not.
        error: ros2_client::names::NameError,
    },
    /// A topic cannot be made.
    #[error("topic {name}: {error:?}")]
    Topic {
        /// The topic.
        name: String,
        /// ros2-client's refusal.
        error: ros2_client::CreateError,
    },
    /// A topic's writer cannot be made.
    #[error("publisher {name}: {error:?}")]
    Publisher {
        /// The topic.
        name: String,
        /// ros2-client's refusal.
        error: ros2_client::CreateError,
    },
    /// A topic's reader cannot be made.
    #[error("subscription {name}: {error:?}")]
    Subscription {
        /// The topic.
        name: String,
        /// ros2-client's refusal.
        error: ros2_client::CreateError,
    },
    /// A service's name does not resolve (a remapping).
    #[error("service ~/{name}: {source}")]
    ServiceResolve {
        /// The service's private name (`get_parameters`).
        name: &'static str,
        /// Why.
        source: RosArgsError,
    },
    /// A resolved service name is not a ROS name.
    #[error("service name {name}: {error:?}")]
    ServiceName {
        /// The resolved name.
        name: String,
        /// Why not.
        error: ros2_client::names::NameError,
    },
    /// A service server cannot be made.
    #[error("creating service {name} ({mapping:?}): {error:?}")]
    Service {
        /// The service.
        name: String,
        /// The service mapping of its server.
        mapping: ServiceMapping,
        /// ros2-client's refusal.
        error: ros2_client::CreateError,
    },
    /// A resolved action name is not a ROS name.
    #[error("action name {name}: {error:?}")]
    ActionName {
        /// The resolved name.
        name: String,
        /// Why not.
        error: ros2_client::names::NameError,
    },
    /// An action server cannot be made.
    #[error("creating action {name}: {error:?}")]
    Action {
        /// The action.
        name: String,
        /// ros2-client's refusal.
        error: ros2_client::CreateError,
    },
    /// The ROS thread's poll cannot be made.
    #[error("mio poll")]
    Poll(#[source] std::io::Error),
    /// A reader or server cannot be registered with the poll.
    #[error("registering the DDS readers and service servers with the poll")]
    Register(#[source] std::io::Error),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cars_error_is_one_line_with_each_cause_once() {
        let spawn = RunError::Spawn {
            thread: NodeThread::Loop,
            source: std::io::Error::other("no threads left"),
        };
        let car = RunError::Car {
            car: 3,
            cars: 4,
            source: Box::new(spawn),
        };
        assert_eq!(car.to_string(), "car 3 of 4");
        assert_eq!(
            car.one_line(),
            "car 3 of 4: spawning the loop thread: no threads left"
        );
        // A cause already written out in the message above it is not repeated.
        let loop_error = RunError::Loop(ModelError::UnknownParameter {
            name: "mass".into(),
        });
        assert_eq!(
            loop_error.one_line(),
            "the loop: unknown parameter \"mass\": expected one of sprung_mass, unsprung_mass, \
             suspension_stiffness, suspension_damping, tire_stiffness"
        );
    }
}
