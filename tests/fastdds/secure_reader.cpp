// A Fast DDS 2.9 reader of a quarter-car state topic, secure with an SROS2 enclave (the DDS
// Security properties rmw_fastrtps sets) or not ("none"), for tests/security.rs: reads until it
// has WANTED states or DEADLINE_S have passed, then prints one JSON line (participants
// authorized and refused by authentication, states, step gaps). Debian's libfastrtps-dev:
//   g++ -std=c++17 secure_reader.cpp -o secure_reader -lfastrtps -lfastcdr
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/log/StdoutErrConsumer.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <atomic>
#include <chrono>
#include <cstring>
#include <iostream>
#include <thread>
#include <vector>

using namespace eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using eprosima::fastrtps::rtps::InstanceHandle_t;

struct Raw { std::vector<uint8_t> bytes; };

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

// The step of a QuarterCarState_ (XCDR1 LE): after the encapsulation, Header (stamp 8 bytes,
// frame_id string), then uint64 step aligned to 8.
static bool step_of(const std::vector<uint8_t>& b, uint64_t& step) {
  size_t o = 4 + 8;
  if (b.size() < o + 4) return false;
  uint32_t len; std::memcpy(&len, &b[o], 4); o += 4 + len;
  size_t rel = o - 4; rel = (rel + 7) & ~size_t(7); o = rel + 4;
  if (b.size() < o + 8) return false;
  std::memcpy(&step, &b[o], 8);
  return true;
}

int main(int argc, char** argv) {
  if (argc < 5) {
    std::cerr << "usage: secure_reader ENCLAVE_DIR|none TOPIC WANTED DEADLINE_S" << std::endl;
    return 2;
  }
  std::string dir = argv[1], topic_name = argv[2];
  uint64_t wanted = std::strtoull(argv[3], nullptr, 10);
  double seconds = std::atof(argv[4]);
  Log::SetVerbosity(Log::Kind::Warning);
  // Fast DDS's own lines go to stderr: stdout holds only the JSON line the test reads (its log
  // thread could print after it otherwise).
  Log::ClearConsumers();
  Log::RegisterConsumer(std::unique_ptr<LogConsumer>(new StdoutErrConsumer));
  DomainParticipantQos pq;
  pq.name("fastdds_secure_reader");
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
  TypeSupport ts(new RawType("quarter_car_msgs::msg::dds_::QuarterCarState_"));
  ts.register_type(dp);
  auto* topic = dp->create_topic(topic_name, ts.get_type_name(), TOPIC_QOS_DEFAULT);
  if (!topic) { std::cerr << "create_topic refused" << std::endl; return 1; }
  auto* sub = dp->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
  DataReaderQos rq = DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = RELIABLE_RELIABILITY_QOS;
  rq.durability().kind = VOLATILE_DURABILITY_QOS;
  rq.history().kind = KEEP_LAST_HISTORY_QOS;
  rq.history().depth = 2000;
  auto* reader = sub->create_datareader(topic, rq);
  if (!reader) { std::cerr << "create_datareader refused" << std::endl; return 1; }
  auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  uint64_t states = 0, gaps = 0, last = 0, first = 0;
  Raw r; SampleInfo info;
  while (std::chrono::steady_clock::now() < end && states < wanted) {
    while (reader->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      uint64_t s;
      if (!step_of(r.bytes, s)) continue;
      if (states == 0) first = s; else if (s != last + 1) gaps++;
      last = s; states++;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  Log::Flush();
  std::cout << "{\"authorized\":" << authorized << ",\"unauthorized\":" << unauthorized
            << ",\"states\":" << states << ",\"gaps\":" << gaps << ",\"first_step\":" << first
            << ",\"last_step\":" << last << "}" << std::endl;
  dp->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(dp);
  return 0;
}
