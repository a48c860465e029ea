"""Peer: what docs/ros2.md shows of a running node, produced with real rclpy (the calls the
`ros2` CLI makes, which has no wheel here): the topic names and types (`ros2 topic list -t`),
every parameter and its value (`ros2 param dump`), and the replies to the three
`ros2 param set` calls the page shows.

Prints one JSON line: {"ok": true, "topics": [...], "params": [...], "set_replies": [...]}.
"""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import qc_peers  # noqa: E402

#: The page's `ros2 param set` calls, in its order: (name, value).
SETS = [("suspension_damping", 1503.7069099557384), ("suspension_damping", -1.0),
        ("sprung_mass", "heavy")]


def main() -> None:
    qc_peers.assert_loopback_only()
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
    from rclpy.parameter_client import AsyncParameterClient

    out: dict = {"ok": False}
    with qc_peers.NodeProcess("run") as node, qc_peers.rclpy_node("qc_docs_peer") as n:
        pc = AsyncParameterClient(n, "/quarter_car")
        if not pc.wait_for_services(timeout_sec=30.0):
            out["error"] = f"no parameter services; node stderr: {node.read_stderr()[-800:]}"
            qc_peers.emit(out)
            return
        wanted = {"/quarter_car/state", "/quarter_car/road_profile",
                  "/quarter_car/suspension_params", "/diagnostics", "/parameter_events"}
        deadline = time.monotonic() + 20.0
        topics: list = []
        while time.monotonic() < deadline:
            topics = sorted(n.get_topic_names_and_types())
            if wanted <= {t for t, _ in topics}:
                break
            time.sleep(0.2)
        # `ros2 topic list` leaves out hidden names (a part starting with "_", such as an
        # action's `_action/feedback`) unless asked with --include-hidden-topics.
        out["topics"] = [f"{t} {types}" for t, types in topics
                         if not topic_or_service_is_hidden(t)]
        fut = pc.list_parameters()
        qc_peers.wait_until(fut.done, 10.0)
        names = sorted(fut.result().result.names)
        fut = pc.get_parameters(names)
        qc_peers.wait_until(fut.done, 10.0)
        out["params"] = [f"{k}: {qc_peers.param_value_to_py(v)}"
                         for k, v in zip(names, fut.result().values)]
        out["set_replies"] = [
            [list(r) for r in qc_peers.rclpy_set_parameters(n, "/quarter_car", {k: v})]
            for k, v in SETS]
        out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
