// A Cyclone DDS 0.10 peer of a quarter-car node, secure with an SROS2 enclave (the DDS Security
// properties rmw_cyclonedds sets) or not ("none"), for tests/security.rs. It reads the node's
// state until it has WANTED states (and has done what the options ask) or DEADLINE_S have
// passed, then prints one JSON line: its own GUID prefix, states, step gaps, and what the options
// did.
//   --road R_M          publishes road_profile samples of R_M metres every 10 ms, stamped now,
//                       and counts the states whose road_displacement is exactly R_M;
//   --set NAME VALUE    sets the double parameter NAME over rmw_cyclonedds's service mapping
//                       (the client's id and the request's sequence number in a header before
//                       the request), then reads it back with get_parameters; requests are sent
//                       again every 2 s unanswered.
// The loopback-only configuration comes from CYCLONEDDS_URI (tests/py/cyclonedds.xml).
// Debian's cyclonedds-dev and cyclonedds-tools (idlc):
//   idlc -o OUT peer_types.idl && cc -I OUT secure_peer.c OUT/peer_types.c -o secure_peer -lddsc
#include <dds/dds.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "peer_types.h"

// Where Debian's libddsc0debian keeps the security plugins (not on the loader's path).
#define PLUGINS "/usr/lib/x86_64-linux-gnu/libddsc0debian/"

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void sleep_ms(long ms) {
  struct timespec t = {0, ms * 1000000L};
  nanosleep(&t, NULL);
}

static void json_str(const char* s) {
  putchar('"');
  for (; s && *s; ++s) {
    if (*s == '"' || *s == '\\') printf("\\%c", *s);
    else if ((unsigned char)*s < 0x20) putchar(' ');
    else putchar(*s);
  }
  putchar('"');
}

static dds_entity_t topic_of(dds_entity_t dp, const dds_topic_descriptor_t* d, const char* prefix,
                             const char* node, const char* suffix) {
  char name[256];
  snprintf(name, sizeof name, "%s%s%s", prefix, node, suffix);
  dds_entity_t t = dds_create_topic(dp, d, name, NULL, NULL);
  if (t < 0) fprintf(stderr, "create_topic %s: %s\n", name, dds_strretcode(t));
  return t;
}

// A client of one service in rmw_cyclonedds's mapping.
struct client {
  dds_entity_t writer, reader;
  int64_t seq;
  double sent_at;
  int pending;
};

static int matched(const struct client* c) {
  dds_publication_matched_status_t w;
  dds_subscription_matched_status_t r;
  if (dds_get_publication_matched_status(c->writer, &w) < 0) return 0;
  if (dds_get_subscription_matched_status(c->reader, &r) < 0) return 0;
  return w.current_count > 0 && r.current_count > 0;
}

// rmw_cyclonedds numbers a client's requests 1, 2, ...; the 8-byte client id is its own.
static const uint64_t CLIENT_ID = 0x51c0ffee0ddba11ULL;

int main(int argc, char** argv) {
  if (argc < 5) {
    fprintf(stderr, "usage: secure_peer ENCLAVE_DIR|none NODE WANTED DEADLINE_S [--road R_M] "
                    "[--set NAME VALUE]\n");
    return 2;
  }
  const char* dir = argv[1];
  const char* node = argv[2];
  unsigned long long wanted = strtoull(argv[3], NULL, 10);
  double seconds = atof(argv[4]);
  int road = 0, set = 0;
  double road_m = 0, set_value = 0;
  const char* set_name = "";
  for (int i = 5; i < argc; ++i) {
    if (!strcmp(argv[i], "--road") && i + 1 < argc) { road = 1; road_m = atof(argv[++i]); }
    else if (!strcmp(argv[i], "--set") && i + 2 < argc) {
      set = 1; set_name = argv[++i]; set_value = atof(argv[++i]);
    } else { fprintf(stderr, "unknown option %s\n", argv[i]); return 2; }
  }

  dds_qos_t* pq = dds_create_qos();
  if (strcmp(dir, "none")) {
    // The properties rmw_cyclonedds sets for an SROS2 enclave.
    char f[1024];
#define FILE_PROP(prop, file) \
  snprintf(f, sizeof f, "file:%s/%s", dir, file); \
  dds_qset_prop(pq, prop, f)
    dds_qset_prop(pq, "dds.sec.auth.library.path", PLUGINS "libdds_security_auth.so");
    dds_qset_prop(pq, "dds.sec.auth.library.init", "init_authentication");
    dds_qset_prop(pq, "dds.sec.auth.library.finalize", "finalize_authentication");
    dds_qset_prop(pq, "dds.sec.crypto.library.path", PLUGINS "libdds_security_crypto.so");
    dds_qset_prop(pq, "dds.sec.crypto.library.init", "init_crypto");
    dds_qset_prop(pq, "dds.sec.crypto.library.finalize", "finalize_crypto");
    dds_qset_prop(pq, "dds.sec.access.library.path", PLUGINS "libdds_security_ac.so");
    dds_qset_prop(pq, "dds.sec.access.library.init", "init_access_control");
    dds_qset_prop(pq, "dds.sec.access.library.finalize", "finalize_access_control");
    FILE_PROP("dds.sec.auth.identity_ca", "identity_ca.cert.pem");
    FILE_PROP("dds.sec.auth.identity_certificate", "cert.pem");
    FILE_PROP("dds.sec.auth.private_key", "key.pem");
    FILE_PROP("dds.sec.access.permissions_ca", "permissions_ca.cert.pem");
    FILE_PROP("dds.sec.access.governance", "governance.p7s");
    FILE_PROP("dds.sec.access.permissions", "permissions.p7s");
  }
  dds_entity_t dp = dds_create_participant(DDS_DOMAIN_DEFAULT, pq, NULL);
  dds_delete_qos(pq);
  if (dp < 0) { fprintf(stderr, "create_participant: %s\n", dds_strretcode(dp)); return 1; }
  dds_guid_t guid;
  dds_get_guid(dp, &guid);
  char prefix[40] = "";
  for (int i = 0; i < 12; ++i)
    snprintf(prefix + strlen(prefix), sizeof prefix - strlen(prefix), i ? ".%02x" : "%02x",
             guid.v[i]);

  // The contract's QoS: reliable, volatile, keep-last 10 (a deeper reader history for the state:
  // history depth is local).
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 10);
  dds_qos_t* deep = dds_create_qos();
  dds_copy_qos(deep, q);
  dds_qset_history(deep, DDS_HISTORY_KEEP_LAST, 2000);

  dds_entity_t st = topic_of(dp, &quarter_car_msgs_msg_dds__QuarterCarState__desc, "rt", node, "/state");
  dds_entity_t state_reader = st < 0 ? st : dds_create_reader(dp, st, deep, NULL);
  if (state_reader < 0) { fprintf(stderr, "create_reader state: %s\n", dds_strretcode(state_reader)); return 1; }
  dds_entity_t road_writer = 0;
  if (road) {
    dds_entity_t rt = topic_of(dp, &quarter_car_msgs_msg_dds__RoadProfile__desc, "rt", node, "/road_profile");
    road_writer = rt < 0 ? rt : dds_create_writer(dp, rt, q, NULL);
    if (road_writer < 0) { fprintf(stderr, "create_writer road: %s\n", dds_strretcode(road_writer)); return 1; }
  }
  struct client set_c = {0}, get_c = {0};
  if (set) {
    dds_entity_t t1 = topic_of(dp, &rcl_interfaces_srv_dds__SetParameters_Request__desc, "rq", node, "/set_parametersRequest");
    dds_entity_t t2 = topic_of(dp, &rcl_interfaces_srv_dds__SetParameters_Response__desc, "rr", node, "/set_parametersReply");
    dds_entity_t t3 = topic_of(dp, &rcl_interfaces_srv_dds__GetParameters_Request__desc, "rq", node, "/get_parametersRequest");
    dds_entity_t t4 = topic_of(dp, &rcl_interfaces_srv_dds__GetParameters_Response__desc, "rr", node, "/get_parametersReply");
    set_c.writer = t1 < 0 ? t1 : dds_create_writer(dp, t1, q, NULL);
    set_c.reader = t2 < 0 ? t2 : dds_create_reader(dp, t2, q, NULL);
    get_c.writer = t3 < 0 ? t3 : dds_create_writer(dp, t3, q, NULL);
    get_c.reader = t4 < 0 ? t4 : dds_create_reader(dp, t4, q, NULL);
    if (set_c.writer < 0 || set_c.reader < 0 || get_c.writer < 0 || get_c.reader < 0) {
      fprintf(stderr, "service endpoints refused\n");
      return 1;
    }
  }

  double end = now_s() + seconds, next_road = now_s();
  unsigned long long states = 0, gaps = 0, last = 0, first = 0, road_written = 0, road_states = 0;
  double last_road = 0;
  int set_done = !set, get_done = !set, set_ok = 0, got_double = 0;
  char set_reason[512] = "";
  double got_value = 0;
  quarter_car_msgs_msg_dds__QuarterCarState_ s;
  memset(&s, 0, sizeof s);
  while (now_s() < end &&
         !(states >= wanted && set_done && get_done && (!road || road_states > 0))) {
    void* ptr = &s;
    dds_sample_info_t info;
    while (dds_take(state_reader, &ptr, &info, 1, 1) > 0) {
      if (!info.valid_data) continue;
      if (states == 0) first = s.step; else if (s.step != last + 1) gaps++;
      last = s.step; states++; last_road = s.road_displacement;
      if (road && s.road_displacement == road_m) road_states++;
    }
    double t = now_s();
    if (road && t >= next_road) {
      struct timespec w;
      clock_gettime(CLOCK_REALTIME, &w);
      quarter_car_msgs_msg_dds__RoadProfile_ r = {
          .header = {.stamp = {.sec = (int32_t)w.tv_sec, .nanosec = (uint32_t)w.tv_nsec}, .frame_id = ""},
          .displacement = road_m};
      if (dds_write(road_writer, &r) == DDS_RETCODE_OK) road_written++;
      next_road = t + 0.010;
    }
    if (!set_done && matched(&set_c)) {
      if (!set_c.pending || t - set_c.sent_at >= 2.0) {
        rcl_interfaces_msg_dds__Parameter_ p;
        memset(&p, 0, sizeof p);
        p.name = (char*)set_name;
        p.value.type = 3;  // PARAMETER_DOUBLE
        p.value.double_value = set_value;
        p.value.string_value = "";
        rcl_interfaces_srv_dds__SetParameters_Request_ req = {
            .client_id = CLIENT_ID, .sequence_number = ++set_c.seq,
            .parameters = {._maximum = 1, ._length = 1, ._buffer = &p, ._release = false}};
        if (dds_write(set_c.writer, &req) == DDS_RETCODE_OK) { set_c.pending = 1; set_c.sent_at = t; }
      }
      void* rp = NULL;
      while (dds_take(set_c.reader, &rp, &info, 1, 1) > 0) {
        const rcl_interfaces_srv_dds__SetParameters_Response_* resp = rp;
        // rmw_cyclonedds's client takes the replies that echo its id and the request's number.
        if (info.valid_data && set_c.pending && resp->client_id == CLIENT_ID &&
            resp->sequence_number == set_c.seq) {
          set_ok = resp->results._length == 1 && resp->results._buffer[0].successful;
          if (resp->results._length == 1 && resp->results._buffer[0].reason)
            snprintf(set_reason, sizeof set_reason, "%s", resp->results._buffer[0].reason);
          set_done = 1;
          set_c.pending = 0;
        }
        dds_return_loan(set_c.reader, &rp, 1);
        rp = NULL;
      }
    }
    if (set_done && !get_done && matched(&get_c)) {
      if (!get_c.pending || t - get_c.sent_at >= 2.0) {
        char* names[1] = {(char*)set_name};
        rcl_interfaces_srv_dds__GetParameters_Request_ req = {
            .client_id = CLIENT_ID, .sequence_number = ++get_c.seq,
            .names = {._maximum = 1, ._length = 1, ._buffer = names, ._release = false}};
        if (dds_write(get_c.writer, &req) == DDS_RETCODE_OK) { get_c.pending = 1; get_c.sent_at = t; }
      }
      void* rp = NULL;
      while (dds_take(get_c.reader, &rp, &info, 1, 1) > 0) {
        const rcl_interfaces_srv_dds__GetParameters_Response_* resp = rp;
        if (info.valid_data && get_c.pending && resp->client_id == CLIENT_ID &&
            resp->sequence_number == get_c.seq) {
          got_double = resp->values._length == 1 && resp->values._buffer[0].type == 3;
          if (got_double) got_value = resp->values._buffer[0].double_value;
          get_done = 1;
          get_c.pending = 0;
        }
        dds_return_loan(get_c.reader, &rp, 1);
        rp = NULL;
      }
    }
    sleep_ms(2);
  }
  printf("{\"guid_prefix\":");
  json_str(prefix);
  printf(",\"states\":%llu,\"gaps\":%llu,\"first_step\":%llu,\"last_step\":%llu", states, gaps,
         first, last);
  if (road)
    printf(",\"road_written\":%llu,\"road_states\":%llu,\"last_road_m\":%.17g", road_written,
           road_states, last_road);
  if (set) {
    printf(",\"set_answered\":%s,\"set_successful\":%s,\"set_reason\":",
           set_done ? "true" : "false", set_ok ? "true" : "false");
    json_str(set_reason);
    printf(",\"get_answered\":%s", get_done ? "true" : "false");
    if (got_double) printf(",\"got_value\":%.17g", got_value);
  }
  printf("}\n");
  fflush(stdout);
  dds_delete(dp);
  return 0;
}
