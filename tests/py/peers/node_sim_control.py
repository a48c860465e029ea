"""Peer: an rclpy test harness driving the node through the simulation_interfaces standard.

Starts the node (QC_BIN) with `run --paused [--clock CLOCK] --json`, subscribes to
/quarter_car/state and calls, with rclpy's own service and action clients (the package
built by scripts/test-env), every service and the SimulateSteps action as a harness would:
steps while paused, resets, pause and play, every bad input of issue 14, feedback and
cancel, twenty cases with a reset between, and QUITTING at the end. Prints one JSON line:
each call's [result code, message] by label, and what the states showed.

Usage: node_sim_control.py [wall|fast]
"""

import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import qc_peers  # noqa: E402
import node_ref  # noqa: E402

SRV_TIMEOUT_S = 30.0


def main() -> None:
    qc_peers.assert_loopback_only()
    clock = sys.argv[1] if len(sys.argv) > 1 else "wall"
    from quarter_car_msgs.msg import QuarterCarState
    from rclpy.action import ActionClient
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from simulation_interfaces.action import SimulateSteps
    from simulation_interfaces.srv import (GetSimulationState, GetSimulatorFeatures,
                                           ResetSimulation, SetSimulationState,
                                           StepSimulation)

    rows = []
    lock = threading.Lock()

    def on_state(m) -> None:
        with lock:
            rows.append((m.step, m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                         [getattr(m, f) for f in node_ref.FIELDS]))

    def count() -> int:
        with lock:
            return len(rows)

    def since(k: int) -> list:
        with lock:
            return rows[k:]

    out: dict = {"ok": False, "clock": clock, "calls": {}}
    calls = out["calls"]
    services = {
        "get_simulator_features": GetSimulatorFeatures,
        "get_simulation_state": GetSimulationState,
        "set_simulation_state": SetSimulationState,
        "reset_simulation": ResetSimulation,
        "step_simulation": StepSimulation,
    }
    clock_args = [] if clock == "wall" else ["--clock", clock]
    import tempfile
    record = Path(tempfile.mkdtemp(prefix="qc_simctl_")) / "run.mcap"
    with qc_peers.rclpy_node("qc_harness") as n:
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=100000)
        n.create_subscription(QuarterCarState, "/quarter_car/state", on_state, qos)
        # The action's feedback as it is on the wire. rclpy's ActionClient drops a goal's
        # feedback callback once its result has come, and the result (a service reply) and
        # the feedback (a topic) are two DDS writers with no order between them: on a busy
        # machine the last feedback can come after the result and never reach the callback.
        wire_feedback = []
        feedback_topic = "/quarter_car/simulate_steps/_action/feedback"

        def on_wire_feedback(m) -> None:
            with lock:
                wire_feedback.append((bytes(m.goal_id.uuid), int(m.feedback.completed_steps),
                                      int(m.feedback.remaining_steps)))

        n.create_subscription(SimulateSteps.Impl.FeedbackMessage, feedback_topic,
                              on_wire_feedback, qos)

        def feedback_of(goal_id) -> list:
            with lock:
                return [[a, b] for g, a, b in wire_feedback if g == bytes(goal_id.uuid)]
        node = qc_peers.NodeProcess("run", "--paused", *clock_args, "--record", str(record),
                                    "--json")
        with node:
            clients = {k: n.create_client(t, f"/quarter_car/{k}") for k, t in services.items()}
            # A second harness, as another script would be.
            other_step = n.create_client(StepSimulation, "/quarter_car/step_simulation")
            for k, c in [*clients.items(), ("other step", other_step)]:
                if not c.wait_for_service(timeout_sec=20.0):
                    raise SystemExit(f"no service {k}")
            action = ActionClient(n, SimulateSteps, "/quarter_car/simulate_steps")
            if not action.wait_for_server(timeout_sec=20.0):
                raise SystemExit("no action server")
            # The node's state writer must have matched our reader before the first step.
            qc_peers.wait_until(lambda: n.count_publishers("/quarter_car/state") > 0, 20.0)
            qc_peers.wait_until(lambda: n.count_publishers(feedback_topic) > 0, 20.0)
            time.sleep(0.5)

            def call(service: str, client=None, **fields):
                t = services[service]
                req = t.Request()
                for k, v in fields.items():
                    setattr(req, k, v)
                t0 = time.monotonic()
                fut = (client or clients[service]).call_async(req)
                if qc_peers.wait_until(fut.done, SRV_TIMEOUT_S) is None:
                    raise SystemExit(f"no reply from {service} {fields}")
                return fut.result(), time.monotonic() - t0

            def result(label: str, service: str, client=None, **fields):
                resp, dt = call(service, client, **fields)
                calls[label] = [int(resp.result.result), resp.result.error_message]
                return resp

            def set_state(label: str, s: int):
                from simulation_interfaces.msg import SimulationState
                resp, _ = call("set_simulation_state", state=SimulationState(state=s))
                calls[label] = [int(resp.result.result), resp.result.error_message]

            def get_state() -> int:
                resp, _ = call("get_simulation_state")
                return int(resp.state.state)

            def steps_run(label: str, k: int, expect: int) -> list:
                """The states that arrived since row k, once `expect` have (and a moment
                more, to see that no more come)."""
                qc_peers.wait_until(lambda: count() >= k + expect, 20.0)
                time.sleep(0.3)
                got = since(k)
                out[label] = {"count": len(got), "steps": [got[0][0], got[-1][0]] if got else None,
                              "gaps": qc_peers.step_gaps([r[0] for r in got])}
                return got

            def drain() -> None:
                """Waits until no state has come for 0.5 s: under `fast` a PLAYING node
                publishes far faster than rclpy's Python callbacks take the states, which
                DDS has already delivered into this reader's history."""
                deadline = time.monotonic() + 60.0
                last = -1
                while time.monotonic() < deadline and count() != last:
                    last = count()
                    time.sleep(0.5)

            def ref_error(got: list) -> float:
                """Largest relative difference from the model stepped len(got) times from
                rest on the sine road from t = 0."""
                ref = node_ref.sine_run(node_ref.base_params(), 0.001, len(got))
                err = 0.0
                for r, want in zip(got, ref):
                    for name, v in zip(node_ref.FIELDS, r[2]):
                        err = max(err, abs(v - want[name]) / max(1.0, abs(want[name])))
                return err

            out["node_services"] = sorted(
                [t, sorted(ty)] for t, ty in n.get_service_names_and_types_by_node("quarter_car", "/")
                if "simulat" in t)
            features, _ = call("get_simulator_features")
            out["features"] = sorted(int(f) for f in features.features.features)
            out["spawn_formats"] = list(features.features.spawn_formats)
            out["custom_info"] = features.features.custom_info
            out["state_at_start"] = get_state()
            time.sleep(1.0)  # paused from the start: nothing in a second that would hold 1000
            out["states_while_paused_at_start"] = count()

            # StepSimulation(1000): exactly 1000 states, the model's from rest.
            k = count()
            resp, out["step_1000_s"] = call("step_simulation", steps=1000)
            calls["step 1000"] = [int(resp.result.result), resp.result.error_message]
            first = steps_run("after step 1000", k, 1000)
            out["step_1000_max_rel_error"] = ref_error(first)
            out["step_1000_stamps_ns"] = [first[0][1], first[-1][1]] if first else None

            # A reset of the state: the next steps repeat the first ones bit for bit, while
            # `step` goes on.
            result("reset state", "reset_simulation", scope=2)
            k = count()
            result("step 500 after reset", "step_simulation", steps=500)
            again = steps_run("after reset step 500", k, 500)
            out["after_reset_equal_to_first_run"] = (
                len(again) == 500 and all(a[2] == b[2] for a, b in zip(again, first)))
            out["after_reset_max_abs_diff"] = max(
                (abs(x - y) for a, b in zip(again, first) for x, y in zip(a[2], b[2])),
                default=None)

            # Bad input while paused.
            result("zero steps", "step_simulation", steps=0)
            result("2^64-1 steps", "step_simulation", steps=2**64 - 1)
            result("scope unknown bit 8", "reset_simulation", scope=8)
            result("scope unknown bits 0x42", "reset_simulation", scope=0x42)
            result("scope spawned", "reset_simulation", scope=4)
            result("scope time", "reset_simulation", scope=1)
            set_state("pause while paused", 2)
            set_state("to NO_WORLD", 4)
            set_state("to LOADING_WORLD", 5)
            set_state("to 9", 9)
            out["state_after_bad_input"] = get_state()
            k = count()
            time.sleep(0.5)
            out["states_after_bad_input"] = count() - k

            # SimulateSteps(2000) with feedback.
            feedback = []
            goal = SimulateSteps.Goal(steps=2000)
            k = count()
            fut = action.send_goal_async(
                goal, feedback_callback=lambda f: feedback.append(
                    [int(f.feedback.completed_steps), int(f.feedback.remaining_steps)]))
            qc_peers.wait_until(fut.done, SRV_TIMEOUT_S)
            handle = fut.result()
            out["goal_2000_accepted"] = bool(handle.accepted)
            rfut = handle.get_result_async()
            qc_peers.wait_until(rfut.done, SRV_TIMEOUT_S)
            r = rfut.result()
            calls["goal 2000"] = [int(r.result.result.result), r.result.result.error_message]
            out["goal_2000_status"] = int(r.status)
            steps_run("after goal 2000", k, 2000)
            # The node sends the last feedback (2000 done, 0 left) before the result, reliably:
            # it comes, whatever the callback saw.
            qc_peers.wait_until(lambda: feedback_of(handle.goal_id)[-1:] == [[2000, 0]], 10.0)
            wire = feedback_of(handle.goal_id)
            out["goal_2000_feedback"] = {"count": len(wire),
                                         "first": wire[0] if wire else None,
                                         "last": wire[-1] if wire else None,
                                         "sums": sorted({a + b for a, b in wire}),
                                         "monotonic": all(a[0] < b[0] for a, b in
                                                          zip(wire, wire[1:])),
                                         "callback_count": len(feedback)}

            # A long goal, then a second harness, a reset and a play in its middle, then cancel.
            feedback.clear()
            k = count()
            fut = action.send_goal_async(SimulateSteps.Goal(steps=10**6),
                                         feedback_callback=lambda f: feedback.append(
                                             int(f.feedback.completed_steps)))
            qc_peers.wait_until(fut.done, SRV_TIMEOUT_S)
            handle = fut.result()
            out["goal_long_accepted"] = bool(handle.accepted)
            qc_peers.wait_until(lambda: feedback, 10.0)
            result("step by a second harness mid-goal", "step_simulation", other_step, steps=1)
            result("reset mid-goal", "reset_simulation", scope=2)
            set_state("play mid-goal", 1)
            # A second goal while one runs: accepted, then aborted with the reason.
            fut2 = action.send_goal_async(SimulateSteps.Goal(steps=5))
            qc_peers.wait_until(fut2.done, SRV_TIMEOUT_S)
            r2fut = fut2.result().get_result_async()
            qc_peers.wait_until(r2fut.done, SRV_TIMEOUT_S)
            r2 = r2fut.result()
            calls["second goal mid-goal"] = [int(r2.result.result.result),
                                             r2.result.result.error_message]
            out["second_goal_status"] = int(r2.status)
            cfut = handle.cancel_goal_async()
            qc_peers.wait_until(cfut.done, SRV_TIMEOUT_S)
            out["cancel_goals_canceling"] = len(cfut.result().goals_canceling)
            rfut = handle.get_result_async()
            qc_peers.wait_until(rfut.done, SRV_TIMEOUT_S)
            r = rfut.result()
            calls["long goal cancelled"] = [int(r.result.result.result),
                                            r.result.result.error_message]
            out["long_goal_status"] = int(r.status)
            # The steps taken are in the message ("cancelled after K of N steps").
            words = r.result.result.error_message.split()
            taken = int(words[words.index("after") + 1]) if "after" in words else -1
            out["long_goal_taken"] = taken
            got = steps_run("after long goal", k, max(taken, 0))
            out["long_goal_new_states"] = len(got)
            out["long_goal_last_feedback"] = feedback[-1] if feedback else None
            out["state_after_cancel"] = get_state()

            # Play, the steps flow; pause 2 s: no new state; play: no gap.
            k0 = count()
            set_state("play", 1)
            qc_peers.wait_until(lambda: count() >= k0 + 500, 10.0)
            result("step while playing", "step_simulation", steps=1)
            set_state("play while playing", 1)
            feedback.clear()
            gfut = action.send_goal_async(SimulateSteps.Goal(steps=3))
            qc_peers.wait_until(gfut.done, SRV_TIMEOUT_S)
            g = gfut.result().get_result_async()
            qc_peers.wait_until(g.done, SRV_TIMEOUT_S)
            calls["goal while playing"] = [int(g.result().result.result.result),
                                           g.result().result.result.error_message]
            set_state("pause", 2)
            drain()  # the states published before the pause was answered
            k = count()
            held_step = since(k - 1)[0][0]
            time.sleep(2.0)
            out["states_in_2s_pause"] = count() - k
            out["state_in_pause"] = get_state()
            set_state("play after pause", 1)
            qc_peers.wait_until(lambda: count() >= k + 200, 10.0)
            after = since(k)
            out["first_step_after_pause"] = [held_step, after[0][0] if after else None]
            set_state("pause again", 2)
            drain()

            # STOPPED: paused and reset; pausing it is an incorrect transition; a step leaves
            # it PAUSED, and that step is the first one from rest.
            set_state("stop", 0)
            out["state_stopped"] = get_state()
            set_state("pause while stopped", 2)
            k = count()
            result("step 1 from stopped", "step_simulation", steps=1)
            one = steps_run("after step from stopped", k, 1)
            out["step_from_stopped_equal_to_first"] = bool(one) and one[0][2] == first[0][2]
            out["state_after_step_from_stopped"] = get_state()

            # Twenty cases against one node, a reset before each.
            cases = []
            for i in range(20):
                result(f"case {i} reset", "reset_simulation", scope=0)
                k = count()
                n_steps = 100 + 10 * i
                result(f"case {i} step", "step_simulation", steps=n_steps)
                qc_peers.wait_until(lambda: count() >= k + n_steps, 20.0)
                got = since(k)[:n_steps]
                cases.append([len(got), all(a[2] == b[2] for a, b in zip(got, first))])
            time.sleep(0.3)
            out["cases"] = cases
            out["cases_calls_ok"] = all(calls[f"case {i} {w}"][0] == 1
                                        for i in range(20) for w in ("reset", "step"))
            for i in range(20):
                del calls[f"case {i} reset"], calls[f"case {i} step"]

            if clock == "fast":
                # SCOPE_TIME: the next state is stamped one period from 0, `step` goes on.
                k = count()
                result("reset time", "reset_simulation", scope=1)
                result("step 3 after time reset", "step_simulation", steps=3)
                got = steps_run("after time reset", k, 3)
                out["after_time_reset_stamps_ns"] = [r[1] for r in got]
                out["after_time_reset_steps"] = [r[0] for r in got]

            with lock:
                all_steps = [r[0] for r in rows]
            # Runs of states whose stamps go on by one period: where time was reset.
            with lock:
                segs = []
                for step, stamp, _v in rows:
                    if segs and step == segs[-1][1] + 1 and stamp == segs[-1][3] + 1_000_000:
                        segs[-1][1], segs[-1][3] = step, stamp
                    else:
                        segs.append([step, step, stamp, stamp])
            out["stamp_segments"] = segs[:50]
            out["gaps_overall"] = qc_peers.step_gaps(all_steps)
            out["received"] = len(all_steps)
            out["last_step"] = all_steps[-1] if all_steps else None

            # QUITTING ends the node cleanly.
            set_state("quit", 3)
            try:
                node.proc.wait(timeout=15.0)
            except Exception:
                pass
            out["node_exited_by_itself"] = not node.alive()
        out["node_rc"] = node.returncode
        out["node_report"] = qc_peers.last_json_line(node.stdout)
        out["node_stderr_tail"] = node.stderr[-3000:]
    # What the recording says simulation control did (its /diagnostics events), in the order
    # written: under --clock fast they are logged at the loop's time, which a time reset sends
    # back to 0 (as it does the states' stamps), so log-time order is not the order of events.
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    events = []
    with open(record, "rb") as f:
        for _s, _c, _m, msg in make_reader(f, decoder_factories=[DecoderFactory()]) \
                .iter_decoded_messages(topics=["/diagnostics"], log_time_order=False):
            for st in msg.status:
                if st.name.endswith(": simulation control"):
                    v = {kv.key: kv.value for kv in st.values}
                    events.append([st.message, int(v["step"]), v["simulation_state"]])
    out["recorded_events"] = events
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
