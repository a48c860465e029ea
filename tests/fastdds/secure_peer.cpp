// A Fast DDS 2.9 peer of a quarter-car node, secure with an SROS2 enclave (the DDS Security
// properties rmw_fastrtps sets) or not ("none"), for tests/security.rs. It reads the node's
// state until it has WANTED states (and has done what the options ask) or DEADLINE_S have
// passed, then prints one JSON line: its own GUID prefix, participants authorized and refused by
// authentication, states, step gaps, and what the options did.
//   --road R_M          publishes road_profile samples of R_M metres every 10 ms, stamped now,
//                       and counts the states whose road_displacement is exactly R_M;
//   --set NAME VALUE    sets the double parameter NAME over rmw_fastrtps's service mapping
//                       (rq/<node>/set_parametersRequest, the request id in the sample identity,
//                       the reply reader's GUID in the related sample identity), then reads it
//                       back with get_parameters; requests are sent again every 2 s unanswered.
// Debian's libfastrtps-dev:
//   g++ -std=c++17 secure_peer.cpp -o secure_peer -lfastrtps -lfastcdr
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/log/StdoutErrConsumer.hpp>
#include <fastdds/rtps/common/WriteParams.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <iostream>
#include <sstream>
#include <thread>
#include <vector>

using namespace eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SampleIdentity;
using eprosima::fastrtps::rtps::WriteParams;

struct Raw { std::vector<uint8_t> bytes; };

// Any type, as its CDR bytes (encapsulation header included): the peer encodes and decodes by
// hand, so it needs no generated code.
class RawType : public TopicDataType {
public:
  explicit RawType(const char* name) { setName(name); m_typeSize = 4096; m_isGetKeyDefined = false; }
  bool serialize(void* data, SerializedPayload_t* p) override {
    auto* r = static_cast<Raw*>(data);
    std::memcpy(p->data, r->bytes.data(), r->bytes.size());
    p->length = static_cast<uint32_t>(r->bytes.size());
    return true;
  }
  bool deserialize(SerializedPayload_t* p, void* data) override {
    static_cast<Raw*>(data)->bytes.assign(p->data, p->data + p->length);
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    auto* r = static_cast<Raw*>(data);
    return [r] { return static_cast<uint32_t>(r->bytes.size()); };
  }
  void* createData() override { return new Raw(); }
  void deleteData(void* data) override { delete static_cast<Raw*>(data); }
  bool getKey(void*, InstanceHandle_t*, bool) override { return false; }
};

std::atomic<int> authorized{0}, unauthorized{0};

class Listener : public DomainParticipantListener {
public:
  void onParticipantAuthentication(DomainParticipant*,
      eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override {
    if (info.status == eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::AUTHORIZED_PARTICIPANT) {
      authorized++;
      std::cerr << "authorized participant " << info.guid << std::endl;
    } else {
      unauthorized++;
      std::cerr << "unauthorized participant " << info.guid << std::endl;
    }
  }
};

// XCDR1 little-endian, alignment counted from the end of the 4-byte encapsulation header.
struct CdrOut {
  std::vector<uint8_t> b{0x00, 0x01, 0x00, 0x00};
  void align(size_t n) { while ((b.size() - 4) % n) b.push_back(0); }
  template <class T> void put(T v) {
    align(sizeof(T));
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    b.insert(b.end(), p, p + sizeof(T));
  }
  void str(const std::string& s) {
    put<uint32_t>(static_cast<uint32_t>(s.size() + 1));
    b.insert(b.end(), s.begin(), s.end());
    b.push_back(0);
  }
};

struct CdrIn {
  const std::vector<uint8_t>& b;
  size_t o = 4;
  bool ok = true;
  void align(size_t n) { o = 4 + (((o - 4) + n - 1) / n) * n; }
  template <class T> T get() {
    align(sizeof(T));
    T v{};
    if (o + sizeof(T) > b.size()) { ok = false; return v; }
    std::memcpy(&v, &b[o], sizeof(T));
    o += sizeof(T);
    return v;
  }
  std::string str() {
    uint32_t n = get<uint32_t>();
    if (!ok || n == 0 || o + n > b.size()) { ok = false; return {}; }
    std::string s(reinterpret_cast<const char*>(&b[o]), n - 1);
    o += n;
    return s;
  }
};

// QuarterCarState_: Header (stamp: int32 sec, uint32 nanosec; frame_id), uint64 step, float64
// road_displacement, ...
static bool step_and_road(const std::vector<uint8_t>& b, uint64_t& step, double& road) {
  CdrIn in{b};
  in.get<int32_t>(); in.get<uint32_t>(); in.str();
  step = in.get<uint64_t>();
  road = in.get<double>();
  return in.ok;
}

static std::vector<uint8_t> road_sample(double r) {
  auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::system_clock::now().time_since_epoch()).count();
  CdrOut c;
  c.put<int32_t>(static_cast<int32_t>(ns / 1000000000));
  c.put<uint32_t>(static_cast<uint32_t>(ns % 1000000000));
  c.str("");
  c.put<double>(r);
  return c.b;
}

// SetParameters_Request_: Parameter[] {string name; ParameterValue value}, one double.
static std::vector<uint8_t> set_request(const std::string& name, double value) {
  CdrOut c;
  c.put<uint32_t>(1);
  c.str(name);
  c.put<uint8_t>(3);  // PARAMETER_DOUBLE
  c.put<uint8_t>(0);  // bool_value
  c.put<int64_t>(0);  // integer_value
  c.put<double>(value);
  c.str("");          // string_value
  for (int i = 0; i < 5; ++i) c.put<uint32_t>(0);  // the five array values, empty
  return c.b;
}

// GetParameters_Request_: string[] names.
static std::vector<uint8_t> get_request(const std::string& name) {
  CdrOut c;
  c.put<uint32_t>(1);
  c.str(name);
  return c.b;
}

static std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') { o += '\\'; o += ch; }
    else if (static_cast<unsigned char>(ch) < 0x20) o += ' ';
    else o += ch;
  }
  return o + "\"";
}

// A client of one service in rmw_fastrtps's mapping: a request writer and a reply reader.
struct Client {
  DataWriter* writer = nullptr;
  DataReader* reader = nullptr;
  SampleIdentity sent;
  std::chrono::steady_clock::time_point sent_at;
  bool pending = false;

  // How many of the node's request readers and reply writers this client is matched with.
  std::pair<int, int> counts() {
    PublicationMatchedStatus w; SubscriptionMatchedStatus r;
    writer->get_publication_matched_status(w);
    reader->get_subscription_matched_status(r);
    return {w.current_count, r.current_count};
  }
  bool matched() {
    auto c = counts();
    return c.first > 0 && c.second > 0;
  }
  // Sends `req` (again after 2 s without a reply).
  void send(const std::vector<uint8_t>& req) {
    auto now = std::chrono::steady_clock::now();
    if (pending && now - sent_at < std::chrono::seconds(2)) return;
    Raw r{req};
    WriteParams wp;
    wp.related_sample_identity().writer_guid(reader->guid());
    if (writer->write(&r, wp)) {
      sent = wp.sample_identity();
      sent_at = now;
      pending = true;
    }
  }
  // The reply to the last request sent, if it has come.
  bool reply(std::vector<uint8_t>& out) {
    Raw r; SampleInfo info;
    while (reader->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
      // As rmw_fastrtps's server does, the reply names the request's sequence number and the
      // reply reader's GUID the request carried (or, without it, the request writer's).
      const auto& rel = info.related_sample_identity;
      bool ours = rel.sequence_number() == sent.sequence_number() &&
                  (rel.writer_guid() == reader->guid() || rel.writer_guid() == sent.writer_guid());
      if (info.valid_data && pending && ours) {
        out = r.bytes;
        pending = false;
        return true;
      }
    }
    return false;
  }
};

int main(int argc, char** argv) {
  if (argc < 5) {
    std::cerr << "usage: secure_peer ENCLAVE_DIR|none NODE WANTED DEADLINE_S [--road R_M] "
                 "[--set NAME VALUE]" << std::endl;
    return 2;
  }
  std::string dir = argv[1], node = argv[2];
  uint64_t wanted = std::strtoull(argv[3], nullptr, 10);
  double seconds = std::atof(argv[4]);
  bool road = false, set = false;
  double road_m = 0, set_value = 0;
  std::string set_name;
  for (int i = 5; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--road" && i + 1 < argc) { road = true; road_m = std::atof(argv[++i]); }
    else if (a == "--set" && i + 2 < argc) { set = true; set_name = argv[++i]; set_value = std::atof(argv[++i]); }
    else { std::cerr << "unknown option " << a << std::endl; return 2; }
  }
  Log::SetVerbosity(Log::Kind::Warning);
  // Fast DDS's own lines go to stderr: stdout holds only the JSON line the test reads (its log
  // thread could print after it otherwise).
  Log::ClearConsumers();
  Log::RegisterConsumer(std::unique_ptr<LogConsumer>(new StdoutErrConsumer));
  DomainParticipantQos pq;
  pq.name("fastdds_secure_peer");
  if (dir != "none") {
    auto& props = pq.properties().properties();
    // The properties rmw_fastrtps sets for an SROS2 enclave.
    auto f = [&](const char* n) { return "file://" + dir + "/" + n; };
    props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", f("identity_ca.cert.pem"));
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", f("cert.pem"));
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", f("key.pem"));
    props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", f("permissions_ca.cert.pem"));
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", f("governance.p7s"));
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", f("permissions.p7s"));
    props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  }
  pq.transport().use_builtin_transports = false;
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList.push_back("127.0.0.1");
  pq.transport().user_transports.push_back(udp);
  // Loopback only: unicast discovery to the first participants' metatraffic ports of domain 0.
  for (int pid = 0; pid < 8; ++pid) {
    eprosima::fastrtps::rtps::Locator_t l;
    eprosima::fastrtps::rtps::IPLocator::setIPv4(l, 127, 0, 0, 1);
    l.port = 7400 + 10 + 2 * pid;
    pq.wire_protocol().builtin.initialPeersList.push_back(l);
  }
  Listener listener;
  auto* dp = DomainParticipantFactory::get_instance()->create_participant(0, pq, &listener, StatusMask::none());
  if (!dp) { std::cerr << "create_participant failed" << std::endl; return 1; }
  std::ostringstream guid;
  guid << dp->guid().guidPrefix;
  auto* sub = dp->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
  auto* pubr = dp->create_publisher(PUBLISHER_QOS_DEFAULT);
  // The contract's QoS: reliable, volatile, keep-last 10 (a deeper reader history for the state:
  // history depth is local).
  DataReaderQos rq = DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = RELIABLE_RELIABILITY_QOS;
  rq.durability().kind = VOLATILE_DURABILITY_QOS;
  rq.history().kind = KEEP_LAST_HISTORY_QOS;
  rq.history().depth = 10;
  DataWriterQos wq = DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = RELIABLE_RELIABILITY_QOS;
  wq.durability().kind = VOLATILE_DURABILITY_QOS;
  wq.history().kind = KEEP_LAST_HISTORY_QOS;
  wq.history().depth = 10;
  auto topic = [&](const std::string& name, const char* type) -> Topic* {
    TypeSupport ts(new RawType(type));
    ts.register_type(dp);
    auto* t = dp->create_topic(name, ts.get_type_name(), TOPIC_QOS_DEFAULT);
    if (!t) std::cerr << "create_topic " << name << " refused" << std::endl;
    return t;
  };
  auto reader_of = [&](Topic* t, int depth) -> DataReader* {
    DataReaderQos q = rq;
    q.history().depth = depth;
    auto* r = t ? sub->create_datareader(t, q) : nullptr;
    if (!r) std::cerr << "create_datareader refused" << std::endl;
    return r;
  };
  auto writer_of = [&](Topic* t) -> DataWriter* {
    auto* w = t ? pubr->create_datawriter(t, wq) : nullptr;
    if (!w) std::cerr << "create_datawriter refused" << std::endl;
    return w;
  };
  auto* state_reader = reader_of(topic("rt" + node + "/state", "quarter_car_msgs::msg::dds_::QuarterCarState_"), 2000);
  if (!state_reader) return 1;
  DataWriter* road_writer = nullptr;
  if (road) {
    road_writer = writer_of(topic("rt" + node + "/road_profile", "quarter_car_msgs::msg::dds_::RoadProfile_"));
    if (!road_writer) return 1;
  }
  Client set_client, get_client;
  if (set) {
    set_client.writer = writer_of(topic("rq" + node + "/set_parametersRequest", "rcl_interfaces::srv::dds_::SetParameters_Request_"));
    set_client.reader = reader_of(topic("rr" + node + "/set_parametersReply", "rcl_interfaces::srv::dds_::SetParameters_Response_"), 10);
    get_client.writer = writer_of(topic("rq" + node + "/get_parametersRequest", "rcl_interfaces::srv::dds_::GetParameters_Request_"));
    get_client.reader = reader_of(topic("rr" + node + "/get_parametersReply", "rcl_interfaces::srv::dds_::GetParameters_Response_"), 10);
    if (!set_client.writer || !set_client.reader || !get_client.writer || !get_client.reader) return 1;
  }

  auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  auto next_road = std::chrono::steady_clock::now();
  uint64_t states = 0, gaps = 0, last = 0, first = 0, road_written = 0, road_states = 0;
  double last_road = 0;
  // set: 0 not yet answered, 1 answered; get likewise.
  bool set_done = !set, get_done = !set, set_ok = false, got_double = false;
  std::string set_reason;
  double got_value = 0;
  Raw r; SampleInfo info;
  auto done = [&] {
    return states >= wanted && set_done && get_done && (!road || road_states > 0);
  };
  while (std::chrono::steady_clock::now() < end && !done()) {
    while (state_reader->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      uint64_t s; double rd;
      if (!step_and_road(r.bytes, s, rd)) continue;
      if (states == 0) first = s; else if (s != last + 1) gaps++;
      last = s; states++; last_road = rd;
      if (road && rd == road_m) road_states++;
    }
    auto now = std::chrono::steady_clock::now();
    if (road && now >= next_road) {
      Raw sample{road_sample(road_m)};
      if (road_writer->write(&sample)) road_written++;
      next_road = now + std::chrono::milliseconds(10);
    }
    std::vector<uint8_t> reply;
    if (!set_done && set_client.matched()) {
      set_client.send(set_request(set_name, set_value));
      if (set_client.reply(reply)) {
        // SetParameters_Response_: SetParametersResult[] {bool successful; string reason}.
        CdrIn in{reply};
        uint32_t n = in.get<uint32_t>();
        set_ok = n == 1 && in.get<uint8_t>() != 0;
        set_reason = in.str();
        set_done = true;
      }
    }
    if (set_done && !get_done && get_client.matched()) {
      get_client.send(get_request(set_name));
      if (get_client.reply(reply)) {
        // GetParameters_Response_: ParameterValue[] values {uint8 type; bool; int64; double; ...}.
        CdrIn in{reply};
        uint32_t n = in.get<uint32_t>();
        uint8_t type = in.get<uint8_t>();
        in.get<uint8_t>(); in.get<int64_t>();
        double v = in.get<double>();
        got_double = in.ok && n == 1 && type == 3;
        got_value = v;
        get_done = true;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  Log::Flush();
  std::cout.precision(17);
  std::cout << "{\"guid_prefix\":" << json_str(guid.str()) << ",\"authorized\":" << authorized
            << ",\"unauthorized\":" << unauthorized << ",\"states\":" << states
            << ",\"gaps\":" << gaps << ",\"first_step\":" << first << ",\"last_step\":" << last;
  if (road) {
    std::cout << ",\"road_written\":" << road_written << ",\"road_states\":" << road_states
              << ",\"last_road_m\":" << last_road;
  }
  if (set) {
    std::cout << ",\"set_answered\":" << (set_done ? "true" : "false")
              << ",\"set_successful\":" << (set_ok ? "true" : "false")
              << ",\"set_reason\":" << json_str(set_reason)
              << ",\"get_answered\":" << (get_done ? "true" : "false");
    // [request readers, reply writers] of the node each client is matched with at the end.
    auto sc = set_client.counts(), gc = get_client.counts();
    std::cout << ",\"set_matched\":[" << sc.first << "," << sc.second << "]"
              << ",\"get_matched\":[" << gc.first << "," << gc.second << "]";
    if (got_double) std::cout << ",\"got_value\":" << got_value;
  }
  std::cout << "}" << std::endl;
  dp->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(dp);
  return 0;
}
