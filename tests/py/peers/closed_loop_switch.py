"""Peer: a lock-step closed loop whose suspension_mode is switched at run time, recorded.

    closed_loop_switch.py RECORD_PATH [MODES [CLOCK]]

Starts the node (`--clock lock-step --record RECORD_PATH`, or CLOCK, suspension_mode active on a flat
road), and an rclpy controller answering every state it receives (a repeat again): force
-c_sky y2' + F sin(2 pi f k dt) (in damper_in_loop -C (y2' - y1') + F sin), damping
1500 + 1000 sin(2 pi f k dt) N s/m. After SWITCH_1 states it sets suspension_mode:=semi_active
through the standard SetParameters service, after SWITCH_2 damper_in_loop, and stops the node
after STATES (MODES, comma-separated, replaces the two; after a switch to an open mode, which
in lock-step waits for road samples, the node is stopped at once; the word `reset` calls
~/reset_simulation with SCOPE_DEFAULT instead, the car at rest again, the mode kept; the word
`timeout=T` sets command_timeout to T s instead, and every command is then stamped one step
before the state it answers). Prints one JSON line: the states received, the switches' replies, the node's
report.
"""

import math
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import qc_peers  # noqa: E402

SWITCH_1, SWITCH_2, STATES = 600, 1200, 1800
C_SKY, C, F, F_HZ, DT = 2500.0, 750.0, 300.0, 1.5, 0.001


def main() -> None:
    qc_peers.assert_loopback_only()
    record = sys.argv[1]
    modes = sys.argv[2].split(",") if len(sys.argv) > 2 else ["semi_active", "damper_in_loop"]
    clock = sys.argv[3] if len(sys.argv) > 3 else "lock-step"
    closed = ("active", "semi_active", "damper_in_loop")
    out: dict = {"ok": False}
    args = ["run", "--json", "--clock", clock, "--record", record, "--ros-args",
            "-p", "suspension_mode:=active", "-p", "road_amplitude:=0.0",
            "-p", f"suspension_damping:={C}"]
    node = qc_peers.NodeProcess(*args).start()
    try:
        with qc_peers.rclpy_node("qc_switching_controller") as n:
            from builtin_interfaces.msg import Time
            from quarter_car_msgs.msg import ActuatorCommand, QuarterCarState
            from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
            pub = n.create_publisher(ActuatorCommand, "/quarter_car/actuator_command", qos)
            lock = threading.Lock()
            seen: list = []
            bench = [False]
            old_stamps = any(m.startswith("timeout=") for m in modes)

            def on_state(s):
                with lock:
                    if not seen or s.step > seen[-1]:
                        seen.append(s.step)
                wave = math.sin(2 * math.pi * F_HZ * s.step * DT)
                msg = ActuatorCommand()
                if old_stamps:
                    # Stamped one step before the state it answers, as a controller working from
                    # the previous sample would: from a change of command_timeout to 1 us on,
                    # every command is stale at the step it applies to, however late the loop
                    # runs (its stamps are on the step grid; the controller's clock is not).
                    ns = s.header.stamp.sec * 1_000_000_000 + s.header.stamp.nanosec - 1_000_000
                    msg.header.stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
                else:
                    msg.header.stamp = n.get_clock().now().to_msg()
                msg.step = s.step
                if bench[0]:
                    msg.force = -C * (s.sprung_velocity - s.unsprung_velocity) + F * wave
                else:
                    msg.force = -C_SKY * s.sprung_velocity + F * wave
                msg.damping = 1500.0 + 1000.0 * wave
                pub.publish(msg)

            state_qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.VOLATILE)
            n.create_subscription(QuarterCarState, "/quarter_car/state", on_state, state_qos)

            def count():
                with lock:
                    return len(seen)

            from simulation_interfaces.srv import ResetSimulation
            reset = n.create_client(ResetSimulation, "/quarter_car/reset_simulation")
            if "reset" in modes and not reset.wait_for_service(timeout_sec=20.0):
                raise SystemExit("no service reset_simulation")
            replies = []
            for at, mode in zip((SWITCH_1, SWITCH_2), modes):
                qc_peers.wait_until(lambda: count() >= at, 120.0)
                if mode == "reset":
                    fut = reset.call_async(ResetSimulation.Request(scope=0))
                    if qc_peers.wait_until(fut.done, 20.0) is None:
                        raise SystemExit("no reply from reset_simulation")
                    r = fut.result().result
                    replies.append((count(), [(int(r.result) == 1, r.error_message)]))
                    continue
                if mode.startswith("timeout="):
                    replies.append((count(), qc_peers.rclpy_set_parameters(
                        n, "/quarter_car", {"command_timeout": float(mode[8:])})))
                    continue
                if mode == "damper_in_loop":
                    bench[0] = True
                replies.append((count(), qc_peers.rclpy_set_parameters(
                    n, "/quarter_car", {"suspension_mode": mode})))
            if modes[-1] in (*closed, "reset") or modes[-1].startswith("timeout="):
                qc_peers.wait_until(lambda: count() >= STATES, 120.0)
            out["states"] = count()
            out["switches"] = replies
            time.sleep(0.2)
    finally:
        node.stop()
        out.update(node_rc=node.returncode, node_stderr=node.stderr[-3000:],
                   node_report=qc_peers.last_json_line(node.stdout))
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
