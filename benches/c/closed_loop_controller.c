/* A Cyclone DDS controller in C closing the loop with a node on the wall clock, for
 * benches/closed_loop.py: the Python controller's own wake-ups set the round trip's tail there
 * (its echo alone has a p99 of about 1 ms), this one answers in the time Cyclone's C API takes.
 * Each state is taken as it arrives (a waitset, no polling sleep) and answered at once with the
 * skyhook force -c_sky y2' for its step, as tests/py/peers/closed_loop_cyclone.py does.
 *
 *     closed_loop_controller SECONDS [--open]
 *
 * Prints "first" once the first state came, "end" after SECONDS of answering, and then, after
 * reading 1000 more states without answering (so the last answers reach the node's loop before
 * it is stopped), one JSON line: {"states": N, "step_gaps": G, "commands_sent": S}.
 * --open: read the states without answering. Built by benches/closed_loop.py with idlc and gcc
 * (Debian's cyclonedds-dev). Run it in a loopback-only namespace with CYCLONEDDS_URI set. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dds/dds.h"
#include "quarter_car.h"

#define BATCH 64

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void check(dds_return_t rc, const char *what) {
  if (rc < 0) {
    fprintf(stderr, "closed_loop_controller: %s: %s\n", what, dds_strretcode(-rc));
    exit(1);
  }
}

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: closed_loop_controller SECONDS [--open]\n");
    return 2;
  }
  const double seconds = atof(argv[1]);
  const int answer = !(argc > 2 && strcmp(argv[2], "--open") == 0);
  const double c_sky = 2500.0; /* [N s/m], as the Python controller */

  dds_entity_t dp = dds_create_participant(DDS_DOMAIN_DEFAULT, NULL, NULL);
  check(dp, "participant");
  /* INTERFACE.md's QoS: reliable, volatile, keep-last (100 deep on the reader, as the Python
   * controller, so a late wake-up reads every state it missed). */
  dds_qos_t *qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 100);
  dds_entity_t state_topic = dds_create_topic(
      dp, &quarter_car_msgs_msg_dds__QuarterCarState__desc, "rt/quarter_car/state", NULL, NULL);
  check(state_topic, "state topic");
  dds_entity_t reader = dds_create_reader(dp, state_topic, qos, NULL);
  check(reader, "state reader");
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 10);
  dds_entity_t command_topic = dds_create_topic(
      dp, &quarter_car_msgs_msg_dds__ActuatorCommand__desc, "rt/quarter_car/actuator_command",
      NULL, NULL);
  check(command_topic, "command topic");
  dds_entity_t writer = dds_create_writer(dp, command_topic, qos, NULL);
  check(writer, "command writer");
  dds_delete_qos(qos);

  dds_entity_t waitset = dds_create_waitset(dp);
  dds_entity_t readable = dds_create_readcondition(reader, DDS_ANY_STATE);
  check(dds_waitset_attach(waitset, readable, 0), "waitset");

  void *samples[BATCH] = {NULL};
  dds_sample_info_t infos[BATCH];
  size_t states = 0, gaps = 0, sent = 0, drained = 0;
  uint64_t last_step = 0;
  enum { WAITING, MEASURING, DRAINING } phase = WAITING;
  double t_end = 0.0;
  const double give_up = now_s() + 30.0;
  char frame_id[] = "";
  for (;;) {
    const double now = now_s();
    if (phase == WAITING && now > give_up) break;
    if (phase == MEASURING && now >= t_end) {
      phase = DRAINING;
      puts("end");
      fflush(stdout);
    }
    if (phase == DRAINING && (drained >= 1000 || now > t_end + 20.0)) break;
    check(dds_waitset_wait(waitset, NULL, 0, DDS_MSECS(100)), "wait");
    const int n = dds_take(reader, samples, infos, BATCH, BATCH);
    check(n, "take");
    for (int i = 0; i < n; i++) {
      if (!infos[i].valid_data) continue;
      const quarter_car_msgs_msg_dds__QuarterCarState_ *s = samples[i];
      if (phase == DRAINING) {
        drained++;
        continue;
      }
      if (phase == WAITING) {
        phase = MEASURING;
        t_end = now_s() + seconds;
        puts("first");
        fflush(stdout);
      } else if (s->step > last_step + 1) {
        gaps += s->step - last_step - 1;
      }
      last_step = s->step;
      states++;
      if (answer) {
        struct timespec t;
        clock_gettime(CLOCK_REALTIME, &t);
        quarter_car_msgs_msg_dds__ActuatorCommand_ cmd = {
            .header = {.stamp = {.sec = (int32_t)t.tv_sec, .nanosec = (uint32_t)t.tv_nsec},
                       .frame_id = frame_id},
            .step = s->step,
            .force = -c_sky * s->sprung_velocity,
            .damping = 0.0,
        };
        check(dds_write(writer, &cmd), "write");
        sent++;
      }
    }
    if (n > 0) check(dds_return_loan(reader, samples, n), "return loan");
  }
  printf("{\"states\": %zu, \"step_gaps\": %zu, \"commands_sent\": %zu}\n", states, gaps, sent);
  dds_delete(dp);
  return phase == WAITING ? 1 : 0;
}
