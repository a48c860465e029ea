//! The `rcl_interfaces` parameter services (get, get_types, set, set_atomically, list,
//! describe), served once per service mapping: rmw_fastrtps's (ros2-client's `Enhanced`, no
//! header, the request id in the RTPS sample identity) and rmw_cyclonedds's (a 16-byte
//! guid+sequence header before the request; ros2-client's `Cyclone`). Both sets listen on the
//! same DDS topics, so each request reaches both; the one that cannot read it drops it (see
//! [`plausible_cyclone_request`]).
//!
//! A reply written before the client's reply reader is matched is lost for good (reliable,
//! volatile), and a client that was just created often asks before that (rclpy's
//! `wait_for_service` only waits for the request side). So, as rmw_fastrtps does, a reply to
//! a client whose reply reader has not been discovered yet is held back (the change itself is
//! applied at once) and sent once the reader is known, or after [`REPLY_HOLD_LIMIT`] anyway.

use std::time::{Duration, Instant};

use ros2_client::dds::{Node, Server, ServiceMapping};
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, SetParametersAtomicallyResponse, SetParametersRequest,
    SetParametersResponse,
};
use ros2_client::request_id::RmwRequestId;
use ros2_client::{Name, ServiceTypeName};

use super::error::EndpointError;

/// Answers parameter requests (the node's parameter logic).
pub trait ParamHandler {
    /// GetParameters.
    fn get(&mut self, req: GetParametersRequest) -> GetParametersResponse;
    /// GetParameterTypes.
    fn get_types(&mut self, req: GetParameterTypesRequest) -> GetParameterTypesResponse;
    /// SetParameters (each parameter on its own).
    fn set(&mut self, req: SetParametersRequest) -> SetParametersResponse;
    /// SetParametersAtomically (all or nothing).
    fn set_atomically(&mut self, req: SetParametersRequest) -> SetParametersAtomicallyResponse;
    /// ListParameters.
    fn list(&mut self, req: ListParametersRequest) -> ListParametersResponse;
    /// DescribeParameters.
    fn describe(&mut self, req: DescribeParametersRequest) -> DescribeParametersResponse;
    /// A request that could not be read or answered (counted, reported once).
    fn service_error(&mut self, what: String);
}

/// The longest a reply is held back waiting for the client's reply reader. Measured
/// (benches/param_first_reply.py, BENCHMARKS.md): rclpy clients' reply readers are known 2-4 ms
/// after the client is made; only a lost SEDP announcement delays that, and Fast DDS repairs it
/// within about 1.2 s (its SEDP heartbeat is 1 s). The 3 s first replies users saw came from
/// the request side instead: a request that arrives before rustdds has matched the client's
/// writer is dropped, and Fast DDS sent it again only on its next heartbeat, 3 s later; the
/// vendored rustdds's preemptive ACKNACK now gets it at once (vendor/rustdds/PATCHED.md).
pub const REPLY_HOLD_LIMIT: Duration = Duration::from_secs(2);
/// How long after the client's reply reader is discovered the reply is sent (the writer
/// matches it a moment after discovery).
const MATCH_GRACE: Duration = Duration::from_millis(30);
/// At most this many replies go to one client within [`REPLY_BURST_WINDOW`]. A ROS 2 client's
/// reply reader is keep-last 10 by default (rmw_qos_profile_services_default): it keeps only
/// the newest 10 replies its executor has not taken yet and silently drops older ones. An
/// rclpy client that sends a burst of requests takes replies slowly while it is still sending
/// (one Python thread at a time), so 500 replies sent as fast as the requests came reached it
/// as 69 (rclpy's own, slower server: 244 in the same run); paced to about rclpy's rate, as
/// many arrive as from rclpy's server, or more (benches/param_burst.py, BENCHMARKS.md, "Replies
/// under a burst of requests"). The node applies every request at once either way.
const REPLY_BURST: usize = 3;
/// See [`REPLY_BURST`]: 3 replies in 6 ms, 500 a second to one client, evenly rather than in
/// bursts of 10 (which kept fewer). A client asking less often than that never waits.
const REPLY_BURST_WINDOW: Duration = Duration::from_millis(6);
/// How often the ROS thread looks at held replies (its poll timeout while any are held).
pub const REPLY_FLUSH_PERIOD: Duration = Duration::from_millis(1);

struct Pending<Resp> {
    id: RmwRequestId,
    resp: Resp,
    since: Instant,
    discovered: Option<Instant>,
    /// Whether a flush has looked for the client's reply reader yet.
    looked: bool,
}

/// Replies held back until the client's reply reader is matched, for one server in one mapping
/// (also the servers inside an action server, which it does not own).
pub struct Held<Resp> {
    mapping: ServiceMapping,
    reply_topic: String,
    pending: Vec<Pending<Resp>>,
    /// Per client (its request writer's GUID), when its latest replies went, oldest first
    /// (at most [`REPLY_BURST`]; clients with none in the last window are forgotten).
    sent: Vec<([u8; 16], std::collections::VecDeque<Instant>)>,
}

impl<Resp: ros2_client::Message + 'static> Held<Resp> {
    /// For the service `full` (resolved name) in `mapping`.
    pub fn new(mapping: ServiceMapping, full: &str) -> Self {
        Self {
            mapping,
            reply_topic: format!("rr{full}Reply"),
            pending: Vec::new(),
            sent: Vec::new(),
        }
    }

    /// Queues the reply to `id`, sent by [`Held::flush`] once the client can hear it.
    pub fn reply(&mut self, id: RmwRequestId, resp: Resp) {
        self.pending.push(Pending {
            id,
            resp,
            since: Instant::now(),
            discovered: None,
            looked: false,
        });
    }

    /// Whether one more reply may go to `client` now ([`REPLY_BURST`]); if so, counts it.
    fn take_turn(&mut self, client: [u8; 16], now: Instant) -> bool {
        let i = match self.sent.iter().position(|(c, _)| *c == client) {
            Some(i) => i,
            None => {
                self.sent.push((client, Default::default()));
                self.sent.len() - 1
            }
        };
        let times = &mut self.sent[i].1;
        while times
            .front()
            .is_some_and(|&t| now >= t + REPLY_BURST_WINDOW)
        {
            times.pop_front();
        }
        if times.len() >= REPLY_BURST {
            return false;
        }
        times.push_back(now);
        true
    }

    /// Sends through `server` the replies whose client's reply reader is now matched (or that
    /// waited [`REPLY_HOLD_LIMIT`]), in the order the requests came and at most
    /// [`REPLY_BURST`] a [`REPLY_BURST_WINDOW`] to one client; a failed send is described to
    /// `on_error`.
    pub fn flush<Req: ros2_client::Message + 'static>(
        &mut self,
        server: &Server<Req, Resp>,
        readers: &mut Readers<'_>,
        on_error: &mut dyn FnMut(String),
        label: &str,
    ) {
        let now = Instant::now();
        // In the order the requests came, so a client sees its replies in the order it asked.
        for mut p in std::mem::take(&mut self.pending) {
            if p.discovered.is_none() && readers.known(&self.reply_topic, &p.id) {
                // Known at the first look: matched long ago.
                p.discovered = Some(if p.looked { now } else { now - MATCH_GRACE });
            }
            p.looked = true;
            let due = p.discovered.is_some_and(|d| now >= d + MATCH_GRACE)
                || now >= p.since + REPLY_HOLD_LIMIT;
            if !due || !self.take_turn(p.id.writer_gid.to_bytes16(), now) {
                self.pending.push(p);
            } else if let Err(e) = server.send_response(p.id, p.resp) {
                on_error(format!(
                    "{label} response ({:?} mapping) failed: {e:?}",
                    self.mapping
                ));
            }
        }
        self.sent
            .retain(|(_, times)| times.back().is_some_and(|&t| now < t + REPLY_BURST_WINDOW));
    }

    /// Replies still held back.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }
}

/// One service server in one mapping, its replies held back ([`Held`]).
pub struct One<Req: ros2_client::Message + Clone + 'static, Resp: ros2_client::Message + 'static> {
    server: Server<Req, Resp>,
    held: Held<Resp>,
}

impl<Req: ros2_client::Message + Clone + 'static, Resp: ros2_client::Message + 'static>
    One<Req, Resp>
{
    /// The server of `full` (a resolved service name) of type `pkg/srv/ty` in `mapping`, with
    /// the QoS of ROS 2 services ([`service_qos`]).
    pub fn new(
        node: &mut Node,
        mapping: ServiceMapping,
        full: &str,
        pkg: &str,
        ty: &str,
    ) -> Result<Self, EndpointError> {
        Self::with_qos(node, mapping, full, pkg, ty, service_qos())
    }

    /// [`One::new`] with the QoS `qos` for both the request reader and the reply writer.
    pub fn with_qos(
        node: &mut Node,
        mapping: ServiceMapping,
        full: &str,
        pkg: &str,
        ty: &str,
        qos: QosProfile,
    ) -> Result<Self, EndpointError> {
        Ok(Self {
            server: node
                .create_server(
                    mapping,
                    &Name::parse(full).map_err(|error| EndpointError::ServiceName {
                        name: full.to_string(),
                        error,
                    })?,
                    &ServiceTypeName::new(pkg, ty),
                    qos.clone(),
                    qos,
                )
                .map_err(|error| EndpointError::Service {
                    name: full.to_string(),
                    mapping,
                    error,
                })?,
            held: Held::new(mapping, full),
        })
    }

    /// The next request of this mapping, if any (the other mapping's requests, which reach
    /// this reader too, are skipped when they do not parse as ours or fail the header check).
    pub fn receive(&mut self) -> Option<(RmwRequestId, Req)> {
        loop {
            match self.server.receive_request() {
                Ok(Some((id, req))) => {
                    if self.held.mapping == ServiceMapping::Cyclone
                        && !plausible_cyclone_request(&id)
                    {
                        continue; // a request of the other mapping, answered there
                    }
                    return Some((id, req));
                }
                Ok(None) => return None,
                Err(_) => continue, // expected for the other mapping's requests
            }
        }
    }

    /// Queues the reply to `id` ([`Held::reply`]).
    pub fn reply(&mut self, id: RmwRequestId, resp: Resp) {
        self.held.reply(id, resp);
    }

    /// Sends the replies whose client can now hear them ([`Held::flush`]).
    pub fn flush(
        &mut self,
        readers: &mut Readers<'_>,
        on_error: &mut dyn FnMut(String),
        label: &str,
    ) {
        self.held.flush(&self.server, readers, on_error, label);
    }

    /// Replies still held back.
    pub fn pending(&self) -> usize {
        self.held.pending()
    }

    /// The server, to register with a poll.
    pub fn server_mut(&mut self) -> &mut Server<Req, Resp> {
        &mut self.server
    }
}

/// The six servers of one mapping.
pub struct ParamServers {
    get: One<GetParametersRequest, GetParametersResponse>,
    get_types: One<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: One<SetParametersRequest, SetParametersResponse>,
    set_atomically: One<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: One<ListParametersRequest, ListParametersResponse>,
    describe: One<DescribeParametersRequest, DescribeParametersResponse>,
}

/// Knows which reply readers the participant has discovered (looked up lazily, once per
/// round).
pub struct Readers<'a> {
    participant: &'a rustdds::DomainParticipant,
    snapshot: Option<Vec<(String, [u8; 16])>>,
}

impl<'a> Readers<'a> {
    /// For `participant`.
    pub fn new(participant: &'a rustdds::DomainParticipant) -> Self {
        Self {
            participant,
            snapshot: None,
        }
    }

    /// Whether a reader of `topic` in the client's participant is known. Compares the first 8
    /// bytes of the GUID (Cyclone's mapping carries only the last 8 of the client's id, so the
    /// request id's first 8 are those of its participant).
    fn known(&mut self, topic: &str, client: &RmwRequestId) -> bool {
        let snap = self.snapshot.get_or_insert_with(|| {
            self.participant
                .discovered_readers()
                .into_iter()
                .map(|r| {
                    (
                        r.subscription_topic_data.topic_name.clone(),
                        r.reader_proxy.remote_reader_guid.to_bytes(),
                    )
                })
                .collect()
        });
        let want = client.writer_gid.to_bytes16();
        snap.iter().any(|(t, g)| t == topic && g[..8] == want[..8])
    }
}

/// The QoS of ROS 2 services (rmw_qos_profile_services_default): reliable, volatile,
/// keep-last 10.
pub fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// The QoS of ROS 2 parameter services (rmw_qos_profile_parameters, what rclcpp's and rclpy's
/// parameter services use): reliable, volatile, keep-last 1000. The depth is the node's own
/// (peers do not match on it): the request reader holds a burst of requests the ROS thread has
/// not taken yet instead of dropping all but the newest 10 (a burst of 500 was all taken at
/// depth 10 on a quiet machine, with nothing to spare under load).
pub fn parameter_qos() -> QosProfile {
    service_qos().history(History::KeepLast { depth: 1000 })
}

/// Whether a request read with the Cyclone mapping really had a Cyclone header: rmw_cyclonedds
/// numbers requests 1, 2, ... as a 64-bit integer, which ros2-client reads as (high, low) 32-bit
/// halves in swapped order, so a genuine header has a zero `low` half (up to 2^31 requests).
/// A request of rmw_fastrtps misread as one has payload bytes there.
pub fn plausible_cyclone_request(id: &RmwRequestId) -> bool {
    id.sequence_number & 0xffff_ffff == 0 && id.sequence_number != 0
}

macro_rules! serve {
    ($self:ident, $h:ident, $readers:ident, $one:ident, $method:ident, $label:literal) => {{
        let one = &mut $self.$one;
        while let Some((id, req)) = one.receive() {
            let resp = $h.$method(req);
            one.reply(id, resp);
        }
        one.flush($readers, &mut |what| $h.service_error(what), $label);
    }};
}

impl ParamServers {
    /// Creates the six servers in `mapping`; `resolve` gives a service's full name from its
    /// name relative to the node (`get_parameters` -> `/rig/car/get_parameters`), with the
    /// node's remapping applied, as rcl does for every service.
    pub fn new(
        node: &mut Node,
        resolve: &dyn Fn(&'static str) -> Result<String, EndpointError>,
        mapping: ServiceMapping,
    ) -> Result<Self, EndpointError> {
        macro_rules! server {
            ($name:literal, $ty:literal) => {
                One::with_qos(
                    node,
                    mapping,
                    &resolve($name)?,
                    "rcl_interfaces",
                    $ty,
                    parameter_qos(),
                )?
            };
        }
        Ok(Self {
            get: server!("get_parameters", "GetParameters"),
            get_types: server!("get_parameter_types", "GetParameterTypes"),
            set: server!("set_parameters", "SetParameters"),
            set_atomically: server!("set_parameters_atomically", "SetParametersAtomically"),
            list: server!("list_parameters", "ListParameters"),
            describe: server!("describe_parameters", "DescribeParameters"),
        })
    }

    /// Registers the servers' readers with `registry` under consecutive tokens from `first`.
    pub fn register(
        &mut self,
        registry: &rustdds::mio1::Registry,
        first: usize,
    ) -> std::io::Result<usize> {
        use rustdds::mio1::{Interest, Token};
        registry.register(&mut self.get.server, Token(first), Interest::READABLE)?;
        registry.register(
            &mut self.get_types.server,
            Token(first + 1),
            Interest::READABLE,
        )?;
        registry.register(&mut self.set.server, Token(first + 2), Interest::READABLE)?;
        registry.register(
            &mut self.set_atomically.server,
            Token(first + 3),
            Interest::READABLE,
        )?;
        registry.register(&mut self.list.server, Token(first + 4), Interest::READABLE)?;
        registry.register(
            &mut self.describe.server,
            Token(first + 5),
            Interest::READABLE,
        )?;
        Ok(first + 6)
    }

    /// Answers every new request, and sends the replies whose client is now matched.
    pub fn serve(&mut self, h: &mut impl ParamHandler, readers: &mut Readers<'_>) {
        serve!(self, h, readers, get, get, "GetParameters");
        serve!(self, h, readers, get_types, get_types, "GetParameterTypes");
        serve!(self, h, readers, set, set, "SetParameters");
        serve!(
            self,
            h,
            readers,
            set_atomically,
            set_atomically,
            "SetParametersAtomically"
        );
        serve!(self, h, readers, list, list, "ListParameters");
        serve!(self, h, readers, describe, describe, "DescribeParameters");
    }

    /// Replies still held back.
    pub fn pending(&self) -> usize {
        self.get.pending()
            + self.get_types.pending()
            + self.set.pending()
            + self.set_atomically.pending()
            + self.list.pending()
            + self.describe.pending()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::gid::Gid;

    #[test]
    fn replies_to_one_client_are_paced_and_other_clients_are_not_held_up() {
        let mut held: Held<SetParametersResponse> =
            Held::new(ServiceMapping::Enhanced, "/quarter_car/set_parameters");
        let (a, b) = ([1u8; 16], [2u8; 16]);
        let t0 = Instant::now();
        for _ in 0..REPLY_BURST {
            assert!(held.take_turn(a, t0));
        }
        assert!(
            !held.take_turn(a, t0),
            "one more than REPLY_BURST in the window"
        );
        assert!(held.take_turn(b, t0), "another client has its own turns");
        assert!(!held.take_turn(a, t0 + REPLY_BURST_WINDOW - Duration::from_micros(1)));
        assert!(held.take_turn(a, t0 + REPLY_BURST_WINDOW));
    }

    #[test]
    fn cyclone_header_plausibility() {
        let gid = Gid::from(rustdds::GUID::GUID_UNKNOWN);
        let genuine = RmwRequestId {
            writer_gid: gid,
            sequence_number: 7 << 32,
        };
        let misread = RmwRequestId {
            writer_gid: gid,
            sequence_number: (1 << 32) | 0x6d72_7073,
        };
        assert!(plausible_cyclone_request(&genuine));
        assert!(!plausible_cyclone_request(&misread));
    }
}
