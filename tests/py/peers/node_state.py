"""Peer: an rclpy node (rmw_fastrtps) watching the quarter-car node.

Starts the node (QC_BIN) with `run --wait-for-subscriber 15 --duration D`, subscribes
to /quarter_car/state, and while it runs reads the ROS graph as `ros2 node info` and
`ros2 param list/get` would. Prints one JSON line: the graph, the parameters, step
and stamp statistics of every state received, the largest difference from the
reference model (peers/node_ref.py) on the default sine road, and the node's own
statistics (its --json report).

Usage: node_state.py [duration_s] [extra node args...]
"""

import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import qc_peers  # noqa: E402
import node_ref  # noqa: E402


def main() -> None:
    qc_peers.assert_loopback_only()
    duration_s = float(sys.argv[1]) if len(sys.argv) > 1 else 5.0
    extra = sys.argv[2:]
    from quarter_car_msgs.msg import QuarterCarState
    from rclpy.parameter_client import AsyncParameterClient
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    out: dict = {"ok": False}
    rows = []
    lock = threading.Lock()

    def on_state(m, info) -> None:
        t = time.monotonic()
        with lock:
            rows.append((t, m.step, m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                         m.header.frame_id, [getattr(m, f) for f in node_ref.FIELDS],
                         info["source_timestamp"]))

    with qc_peers.rclpy_node("qc_test_state") as n:
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=10000)
        n.create_subscription(QuarterCarState, "/quarter_car/state", on_state, qos)
        from rcl_interfaces.msg import Log
        logs = []
        n.create_subscription(Log, "/rosout", lambda m: logs.append([m.name, int(m.level), m.msg]), 100)
        node = qc_peers.NodeProcess("run", "--wait-for-subscriber", "15", "--duration",
                                    str(duration_s), "--json", *extra)
        with node:
            seen = qc_peers.wait_until(
                lambda: ("quarter_car", "/") in n.get_node_names_and_namespaces(), 15.0)
            out["node_seen"] = bool(seen)
            time.sleep(0.5)
            out["topics"] = sorted([t, sorted(ty)] for t, ty in n.get_topic_names_and_types())
            out["node_publishers"] = sorted(
                [t, sorted(ty)] for t, ty in n.get_publisher_names_and_types_by_node("quarter_car", "/"))
            out["node_subscriptions"] = sorted(
                [t, sorted(ty)] for t, ty in n.get_subscriber_names_and_types_by_node("quarter_car", "/"))
            out["node_services"] = sorted(
                t for t, _ty in n.get_service_names_and_types_by_node("quarter_car", "/"))
            pc = AsyncParameterClient(n, "/quarter_car")
            out["param_services_ready"] = pc.wait_for_services(timeout_sec=10.0)
            fut = pc.list_parameters()
            qc_peers.wait_until(fut.done, 10.0)
            names = list(fut.result().result.names) if fut.done() else []
            out["param_names"] = sorted(names)
            fut = pc.get_parameters(names)
            qc_peers.wait_until(fut.done, 10.0)
            if fut.done():
                out["param_values"] = {k: qc_peers.param_value_to_py(v)
                                       for k, v in zip(names, fut.result().values)}
            fut = pc.describe_parameters(["sprung_mass", "road_source"])
            qc_peers.wait_until(fut.done, 10.0)
            if fut.done():
                out["descriptors"] = [[d.name, int(d.type), d.description]
                                      for d in fut.result().descriptors]
            node.proc.wait(timeout=duration_s + 30.0)
        out["rosout"] = list(logs)
        out["node_rc"] = node.returncode
        out["node_report"] = qc_peers.last_json_line(node.stdout)
        out["node_stderr_tail"] = node.stderr[-3000:]
        # DDS has the states; this process's callbacks may be far behind on a busy machine (0.5 s
        # was once 478 states short). Wait for the last one the node says it published.
        last = (out["node_report"] or {}).get("published", 0)

        def last_step_in() -> bool:
            with lock:
                return bool(rows) and rows[-1][1] >= last

        qc_peers.wait_until(last_step_in, 30.0)

    with lock:
        data = list(rows)
    steps = [r[1] for r in data]
    out["received"] = len(data)
    out["first_step"] = steps[0] if steps else None
    out["last_step"] = steps[-1] if steps else None
    out["gaps"] = qc_peers.step_gaps(steps)
    out["frame_ids"] = sorted({r[3] for r in data})
    if len(data) > 1:
        # The node's rate, from when it wrote each state (the DDS source timestamp): a state
        # is written at its step's time plus a latency >= 0, large while the node's threads
        # wait for a core and then catch up (the loop's deadlines are absolute). The least
        # latency in the first and in the last fifth of the run is that of a state written
        # at once, so the rate between those two is the loop's, not the machine's stalls.
        # When this process took the states in is its own scheduling: information only.
        written_ns = [r[5] for r in data]
        fifth = max(1, len(data) // 5)
        lag = [w - k * 1_000_000 for w, k in zip(written_ns, steps)]
        a = min(range(fifth), key=lambda i: lag[i])
        b = min(range(len(data) - fifth, len(data)), key=lambda i: lag[i])
        dt_s = (written_ns[b] - written_ns[a]) * 1e-9
        out["rate_hz"] = (steps[b] - steps[a]) / dt_s if dt_s > 0 else None
        span_s = data[-1][0] - data[0][0]
        out["arrival_rate_hz"] = (len(data) - 1) / span_s if span_s > 0 else None
        stamps = [r[2] for r in data]
        d = [b - a for a, b in zip(stamps, stamps[1:])]
        out["stamp_step_ns"] = [min(d), max(d)]
        # values against the reference model on the default road (every step published)
        if steps[0] >= 1 and out["gaps"] == 0:
            ref = node_ref.sine_run(node_ref.base_params(), 0.001, steps[-1])
            err = 0.0
            for r in data:
                want = ref[r[1] - 1]
                for name, got in zip(node_ref.FIELDS, r[4]):
                    scale = max(1.0, abs(want[name]))
                    err = max(err, abs(got - want[name]) / scale)
            out["max_rel_error"] = err
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
