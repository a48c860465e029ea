"""Peer: bad actuator commands against a node in `active` on the wall clock (1 kHz).

A Cyclone reader counts the states (the rate, gaps) in each phase; a Cyclone writer sends:
non-finite forces, a step in the future, one out of order, a flood (as fast as the writer
goes, 5 s), commands while the mode is passive, a negative damping in semi_active, a negative damping of
1e8 N s/m (the state runs away). Each phase waits for the node to have counted it. Prints one
JSON line: per phase the states received and their gaps, what was sent, and the node's report.
"""

import json
import math
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import qc_peers  # noqa: E402


def main() -> None:
    qc_peers.assert_loopback_only()
    T = qc_peers.cyclone_types()
    out: dict = {"ok": False, "phases": {}}
    args = ["run", "--json", "--diagnostics-period", "0.5", "--ros-args",
            "-p", "suspension_mode:=active", "-p", "road_amplitude:=0.0"]
    with qc_peers.NodeProcess(*args) as node, qc_peers.rclpy_node("qc_bad_commands") as n:
        dp = qc_peers.cyclone_participant()
        states = qc_peers.cyclone_reader(dp, "/quarter_car/state", T.QuarterCarState,
                                         qc_peers.ros_qos(depth=2000))
        cmd = qc_peers.cyclone_writer(dp, "/quarter_car/actuator_command", T.ActuatorCommand,
                                      qc_peers.ros_qos(depth=1000))
        lock = threading.Lock()
        seen: list = []

        def on_states(batch, _arrival):
            with lock:
                seen.extend((s.step, s.sprung_displacement, s.sprung_velocity) for s in batch)

        def latest_step():
            with lock:
                return seen[-1][0] if seen else 0

        def command(step, force=0.0, damping=0.0):
            now = time.time_ns()
            h = T.Header(stamp=T.Time(sec=now // 1_000_000_000, nanosec=now % 1_000_000_000))
            cmd.write(T.ActuatorCommand(header=h, step=step, force=force, damping=damping))

        with qc_peers.TakeThread(states, on_states):
            qc_peers.wait_until(lambda: len(seen) > 200, 30.0)
            time.sleep(1.0)  # the command writer matched too

            def phase(name, send, settle_s=0.5):
                with lock:
                    start = len(seen)
                t0 = time.monotonic()
                sent = send()
                time.sleep(settle_s)
                with lock:
                    got = seen[start:]
                wall = time.monotonic() - t0
                steps = [s for s, _, _ in got]
                out["phases"][name] = {
                    "sent": sent, "states": len(got), "wall_s": wall,
                    "step_gaps": qc_peers.step_gaps(steps),
                    "finite": all(math.isfinite(y) for _, y, _ in got),
                    "max_abs_sprung_displacement_m": max((abs(y) for _, y, _ in got), default=0.0)}

            def good():
                for _ in range(200):
                    command(latest_step(), force=50.0)
                    time.sleep(0.002)
                return 200
            phase("good", good)

            def non_finite():
                for f in (math.nan, math.inf, -math.inf):
                    command(latest_step(), force=f)
                return 3
            phase("non_finite", non_finite)

            def future():
                command(latest_step() + 100_000, force=10.0)
                return 1
            phase("future", future)

            def out_of_order():
                s = latest_step()
                command(s, force=10.0)
                time.sleep(0.05)
                command(s - 20, force=10.0)
                return 2
            phase("out_of_order", out_of_order)

            def flood():
                k, t_end = 0, time.monotonic() + 5.0
                while time.monotonic() < t_end:
                    command(latest_step(), force=20.0)
                    k += 1
                return k
            phase("flood", flood, settle_s=1.0)

            def passive():
                qc_peers.rclpy_set_parameters(n, "/quarter_car", {"suspension_mode": "passive"})
                time.sleep(0.1)
                for _ in range(5):
                    command(latest_step(), force=10.0)
                return 5
            phase("passive", passive)

            def negative_damping():
                qc_peers.rclpy_set_parameters(n, "/quarter_car",
                                              {"suspension_mode": "semi_active"})
                time.sleep(0.1)
                command(latest_step(), damping=-5.0)
                command(latest_step(), damping=math.nan)
                return 2
            phase("negative_damping", negative_damping)

            def runaway():
                qc_peers.rclpy_set_parameters(n, "/quarter_car", {"suspension_mode": "active"})
                time.sleep(0.1)
                # Negative damping of 1e8 N s/m on the body: the state grows 300-fold a step
                # until it overflows (a constant force, however large, only deflects the car).
                for _ in range(400):
                    with lock:
                        step, _, v2 = seen[-1]
                    if math.isfinite(1e8 * v2):
                        command(step, force=1e8 * v2 if v2 != 0.0 else 1.0)
                    time.sleep(0.002)
                return 400
            phase("runaway", runaway)
        node.stop()
        out["node_rc"] = node.returncode
        out["node_stderr"] = node.stderr[-6000:]
        out["report"] = qc_peers.last_json_line(node.stdout)
        out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
