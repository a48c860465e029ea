//! The endpoints: the node on its own DDS participant (domain, loopback-only discovery) with
//! every topic, writer, reader and parameter service server it uses, created before any thread
//! starts, and the names they resolved to.

use std::net::Ipv4Addr;

use ros2_client::dds::{Context, Node, Publisher, ServiceMapping, Subscription};
use ros2_client::node_options::NodeOptions;
use ros2_client::parameters::raw;
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::{Name, NodeName};
use rustdds::mio1;

use super::error::EndpointError;
use super::plan::RunPlan;
use super::rt::{ClockMode, SimSync};
use super::{services, sim_control, sim_services};
use crate::msgs::{
    ActuatorCommand, Clock, DiagnosticArray, QuarterCarState, RoadProfile, RosType,
    SuspensionParams,
};

/// History depth of the node's road_profile reader (2 s at 500 Hz, 25 ms of a 40 kHz flood).
pub(super) const ROAD_READER_DEPTH: usize = 1000;

/// The ROS domain from `ROS_DOMAIN_ID` (default 0).
pub(super) fn domain_id() -> Result<u16, EndpointError> {
    domain_from(std::env::var("ROS_DOMAIN_ID").ok().as_deref())
}

/// The domain `ROS_DOMAIN_ID` holds (`None`: unset).
fn domain_from(var: Option<&str>) -> Result<u16, EndpointError> {
    match var {
        Some(s) if !s.trim().is_empty() => {
            let d: u16 = s
                .trim()
                .parse()
                .map_err(|source| EndpointError::DomainText {
                    text: s.to_string(),
                    source,
                })?;
            if d > 232 {
                return Err(EndpointError::DomainRange(d));
            }
            Ok(d)
        }
        _ => Ok(0),
    }
}

/// Whether ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST or ROS_LOCALHOST_ONLY=1 asks for loopback.
pub(super) fn localhost_only() -> bool {
    let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default();
    let old = std::env::var("ROS_LOCALHOST_ONLY").unwrap_or_default();
    range.eq_ignore_ascii_case("LOCALHOST") || old.trim() == "1"
}

pub(super) fn topic_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// The ROS name of the resolved topic name `full`.
pub(super) fn name(full: &str) -> Result<Name, EndpointError> {
    Name::parse(full).map_err(|error| EndpointError::TopicName {
        name: full.to_string(),
        error,
    })
}

/// The node on its own DDS participant with every topic, writer, reader and service server it
/// uses, created before any thread starts.
pub(super) struct Endpoints {
    pub(super) node: Node,
    pub(super) state_pub: Publisher<QuarterCarState>,
    pub(super) events: Publisher<raw::ParameterEvent>,
    pub(super) polled: Polled,
    pub(super) resolved: Resolved,
}

/// Where the endpoints are: domain, discovery range and resolved names.
pub(super) struct Resolved {
    pub(super) fqn: String,
    /// The node's own name (without namespace): `~/state`'s frame_id, the recording's node.
    pub(super) node_base: String,
    pub(super) domain: u16,
    /// ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST or ROS_LOCALHOST_ONLY=1.
    pub(super) loopback: bool,
    /// The loopback confinement of the process's UDP sockets when it was done for the node
    /// already: a fleet does it once for the participant every car shares (it scans every
    /// descriptor of the process, which a car's endpoints add to: once a car, it was N x N).
    pub(super) confined: Option<super::os::Confinement>,
    /// Full names of `~/state`, `~/road_profile`, `~/suspension_params`, `~/get_parameters`.
    pub(super) state_name: String,
    pub(super) road_name: String,
    pub(super) sp_name: String,
    /// Full name of `~/actuator_command`.
    pub(super) actuator_name: String,
    pub(super) get_parameters_name: String,
}

/// What the ROS thread's loop polls, serves and writes besides what [`Ros`] owns.
pub(super) struct Polled {
    /// Wakes the ROS thread for the three readers and the service servers.
    pub(super) poll: mio1::Poll,
    pub(super) road_sub: Subscription<RoadProfile>,
    pub(super) sp_sub: Subscription<SuspensionParams>,
    pub(super) clock_sub: Subscription<Clock>,
    pub(super) actuator_sub: Subscription<ActuatorCommand>,
    pub(super) fastrtps: services::ParamServers,
    pub(super) cyclone: services::ParamServers,
    /// Simulation control (simulation_interfaces), with what the loop tells it.
    pub(super) sim: sim_services::SimServices,
    /// The poll token of simulation control's first server (its servers have this and the
    /// following ones; the parameter servers those from [`PARAMS_FIRST_TOKEN`] to before it).
    pub(super) sim_first_token: usize,
    pub(super) sim_sync: std::sync::Arc<SimSync>,
    pub(super) publish_every: u64,
    pub(super) diag_pub: Publisher<DiagnosticArray>,
    /// For the service servers' matching and the discovery log; last, as it was made first.
    pub(super) participant: rustdds::DomainParticipant,
}

// The poll tokens of the ROS thread's readers and servers.
const ROAD_TOKEN: usize = 0;
const SP_TOKEN: usize = 1;
const CLOCK_TOKEN: usize = 2;
const ACTUATOR_TOKEN: usize = 3;
const PARAMS_FIRST_TOKEN: usize = 4;

/// Which of [`Polled`]'s readers and servers have something new: each `take` costs a syscall
/// (rustdds drains the reader's notification socket), so the ROS thread takes only from
/// those whose poll token fired. The poll is edge-triggered and rustdds notifies after the
/// sample is in the reader's cache: one that did not fire has nothing since it was drained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Fired {
    pub(super) road: bool,
    pub(super) sp: bool,
    pub(super) clock: bool,
    pub(super) actuator: bool,
    /// Any parameter server, of either mapping.
    pub(super) params: bool,
    /// Any simulation-control server.
    pub(super) sim: bool,
}

impl Fired {
    /// Everything: for the first round, which takes what came before the poll was set up.
    pub(super) const ALL: Fired = Fired {
        road: true,
        sp: true,
        clock: true,
        actuator: true,
        params: true,
        sim: true,
    };

    /// What the poll `tokens` that fired name, simulation control's being from `sim_first_token`.
    pub(super) fn from_tokens(
        tokens: impl IntoIterator<Item = usize>,
        sim_first_token: usize,
    ) -> Self {
        let mut f = Fired {
            road: false,
            sp: false,
            clock: false,
            actuator: false,
            params: false,
            sim: false,
        };
        for t in tokens {
            match t {
                ROAD_TOKEN => f.road = true,
                SP_TOKEN => f.sp = true,
                CLOCK_TOKEN => f.clock = true,
                ACTUATOR_TOKEN => f.actuator = true,
                t if t < sim_first_token => f.params = true,
                _ => f.sim = true,
            }
        }
        f
    }
}

/// The node's name and namespace from its plan.
fn node_name(plan: &RunPlan) -> Result<NodeName, EndpointError> {
    let (namespace, node_base) = (&plan.identity.namespace, &plan.identity.name);
    NodeName::new(namespace, node_base).map_err(|error| EndpointError::NodeName {
        name: node_base.clone(),
        namespace: namespace.clone(),
        error,
    })
}

/// A DDS participant of its own, so that ROS_DOMAIN_ID and the loopback-only setting hold, and
/// its ROS context; `security_name` is the node name DDS security chooses the enclave by.
pub(super) fn participant(
    security_name: &str,
    plan: &RunPlan,
) -> Result<(rustdds::DomainParticipant, Context), EndpointError> {
    let domain = domain_id()?;
    let mut builder = rustdds::DomainParticipantBuilder::new(domain);
    if localhost_only() {
        builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    let enclave = plan.ros_args.enclave.as_deref();
    builder = super::security::configure(builder, security_name, enclave)?;
    let participant = builder
        .build()
        .map_err(|error| EndpointError::Participant { domain, error })?;
    let context =
        Context::from_domain_participant(participant.clone()).map_err(EndpointError::Context)?;
    Ok((participant, context))
}

impl Endpoints {
    pub(super) fn create(plan: &RunPlan) -> Result<Self, EndpointError> {
        let node_name = node_name(plan)?;
        let (participant, context) = participant(&node_name.fully_qualified_name(), plan)?;
        Self::on_context(&context, participant, plan)
    }

    /// The node of `plan` on a participant shared with other nodes (`run --cars`: one
    /// participant for every car).
    pub(super) fn on_context(
        context: &Context,
        participant: rustdds::DomainParticipant,
        plan: &RunPlan,
    ) -> Result<Self, EndpointError> {
        let (ros_args, identity) = (&plan.ros_args, &plan.identity);
        let node_base = &identity.name;
        let (domain, loopback) = (domain_id()?, localhost_only());
        let mut node = context
            .new_node(
                node_name(plan)?,
                NodeOptions::new()
                    .enable_rosout(true)
                    .start_parameter_services(false),
            )
            .map_err(EndpointError::Node)?;
        let fqn = node.fully_qualified_name();
        let resolve = |n: &'static str| -> Result<String, EndpointError> {
            ros_args
                .resolve_topic_name(n, identity)
                .map_err(|source| EndpointError::TopicResolve { name: n, source })
        };

        let qos = topic_qos();
        let state_name = resolve("~/state")?;
        let state_topic = node
            .create_topic(&name(&state_name)?, QuarterCarState::type_name(), &qos)
            .map_err(|error| EndpointError::Topic {
                name: state_name.clone(),
                error,
            })?;
        let state_qos = qos.clone().reliability_reliable(WhenFull::Fail);
        let state_pub: Publisher<QuarterCarState> = node
            .create_publisher(&state_topic, Some(state_qos))
            .map_err(|error| EndpointError::Publisher {
                name: state_name.clone(),
                error,
            })?;
        let road_name = resolve("~/road_profile")?;
        let road_topic = node
            .create_topic(&name(&road_name)?, RoadProfile::type_name(), &qos)
            .map_err(|error| EndpointError::Topic {
                name: road_name.clone(),
                error,
            })?;
        // The topic's QoS is the contract's (reliable, volatile, keep-last 10); the node's own
        // reader keeps more (history depth is local, so every writer still matches): a stall of the
        // ROS thread (tens of ms on a loaded machine) must not lose samples inside DDS, uncounted.
        let road_reader_qos = qos.clone().history(History::KeepLast {
            depth: ROAD_READER_DEPTH,
        });
        let mut road_sub: Subscription<RoadProfile> = node
            .create_subscription(&road_topic, Some(road_reader_qos))
            .map_err(|error| EndpointError::Subscription {
                name: road_name.clone(),
                error,
            })?;
        let sp_name = resolve("~/suspension_params")?;
        let sp_topic = node
            .create_topic(&name(&sp_name)?, SuspensionParams::type_name(), &qos)
            .map_err(|error| EndpointError::Topic {
                name: sp_name.clone(),
                error,
            })?;
        let mut sp_sub: Subscription<SuspensionParams> = node
            .create_subscription(&sp_topic, None)
            .map_err(|error| EndpointError::Subscription {
                name: sp_name.clone(),
                error,
            })?;
        // Like the road's reader, the node's own actuator reader keeps more than the contract's
        // keep-last 10, so a stall of the ROS thread loses no command uncounted inside DDS.
        let actuator_name = resolve("~/actuator_command")?;
        let actuator_topic = node
            .create_topic(&name(&actuator_name)?, ActuatorCommand::type_name(), &qos)
            .map_err(|error| EndpointError::Topic {
                name: actuator_name.clone(),
                error,
            })?;
        let actuator_reader_qos = qos.clone().history(History::KeepLast {
            depth: ROAD_READER_DEPTH,
        });
        let mut actuator_sub: Subscription<ActuatorCommand> = node
            .create_subscription(&actuator_topic, Some(actuator_reader_qos))
            .map_err(|error| EndpointError::Subscription {
                name: actuator_name.clone(),
                error,
            })?;
        let clock_qos = QosProfile::subscription_default().history(History::KeepLast { depth: 10 });
        let clock_topic = node
            .create_topic(&name("/clock")?, Clock::type_name(), &clock_qos)
            .map_err(|error| EndpointError::Topic {
                name: "/clock".into(),
                error,
            })?;
        let mut clock_sub: Subscription<Clock> = node
            .create_subscription(&clock_topic, None)
            .map_err(|error| EndpointError::Subscription {
                name: "/clock".into(),
                error,
            })?;
        let diag_topic = node
            .create_topic(&name("/diagnostics")?, DiagnosticArray::type_name(), &qos)
            .map_err(|error| EndpointError::Topic {
                name: "/diagnostics".into(),
                error,
            })?;
        let diag_pub: Publisher<DiagnosticArray> = node
            .create_publisher(&diag_topic, None)
            .map_err(|error| EndpointError::Publisher {
                name: "/diagnostics".into(),
                error,
            })?;
        let events_topic = context.get_parameter_events_topic();
        let events: Publisher<raw::ParameterEvent> = node
            .create_publisher(&events_topic, None)
            .map_err(|error| EndpointError::Publisher {
                name: "/parameter_events".into(),
                error,
            })?;
        // The parameter services go with the node's name and namespace and follow service rules.
        let resolve_service = |n: &'static str| -> Result<String, EndpointError> {
            ros_args
                .resolve_service_name(&format!("~/{n}"), identity)
                .map_err(|source| EndpointError::ServiceResolve { name: n, source })
        };
        let mut fastrtps =
            services::ParamServers::new(&mut node, &resolve_service, ServiceMapping::Enhanced)?;
        let mut cyclone =
            services::ParamServers::new(&mut node, &resolve_service, ServiceMapping::Cyclone)?;
        let get_parameters_name = resolve_service("get_parameters")?;
        let clock_name = match plan.mode {
            ClockMode::Wall => "wall",
            ClockMode::Sim => "sim",
            ClockMode::LockStep => "lock-step",
            ClockMode::Fast => "fast",
        };
        let owns_time = matches!(plan.mode, ClockMode::Fast | ClockMode::LockStep);
        let control = sim_control::SimControl::new(plan.paused, owns_time, clock_name);
        let mut sim = sim_services::SimServices::new(&mut node, &resolve_service, control)?;

        let poll = mio1::Poll::new().map_err(EndpointError::Poll)?;
        let registered = (|| -> std::io::Result<usize> {
            use mio1::{Interest, Token};
            let reg = poll.registry();
            reg.register(&mut road_sub, Token(ROAD_TOKEN), Interest::READABLE)?;
            reg.register(&mut sp_sub, Token(SP_TOKEN), Interest::READABLE)?;
            reg.register(&mut clock_sub, Token(CLOCK_TOKEN), Interest::READABLE)?;
            reg.register(&mut actuator_sub, Token(ACTUATOR_TOKEN), Interest::READABLE)?;
            let next = fastrtps.register(reg, PARAMS_FIRST_TOKEN)?;
            let next = cyclone.register(reg, next)?;
            sim.register(reg, next)?;
            Ok(next)
        })();
        let sim_first_token = registered.map_err(EndpointError::Register)?;
        Ok(Self {
            node,
            state_pub,
            events,
            polled: Polled {
                poll,
                road_sub,
                sp_sub,
                clock_sub,
                actuator_sub,
                fastrtps,
                cyclone,
                sim,
                sim_first_token,
                sim_sync: Default::default(),
                publish_every: plan.publish_every,
                diag_pub,
                participant,
            },
            resolved: Resolved {
                fqn,
                node_base: node_base.clone(),
                domain,
                loopback,
                confined: None,
                state_name,
                road_name,
                sp_name,
                actuator_name,
                get_parameters_name,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ros_domain_id_is_a_number_in_ros_2s_range() {
        assert_eq!(domain_from(None).unwrap(), 0);
        assert_eq!(domain_from(Some(" ")).unwrap(), 0);
        assert_eq!(domain_from(Some(" 7 ")).unwrap(), 7);
        assert_eq!(domain_from(Some("232")).unwrap(), 232);
        let e = domain_from(Some("233")).unwrap_err();
        assert_eq!(e.to_string(), "ROS_DOMAIN_ID=233 is out of range (0-232)");
        let e = domain_from(Some("seven")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "ROS_DOMAIN_ID=\"seven\" is not a domain number"
        );
        // The parser's reason follows as the cause, as `main` prints it.
        let cause = std::error::Error::source(&e).unwrap().to_string();
        assert_eq!(cause, "invalid digit found in string");
    }
}
