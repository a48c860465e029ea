"""A burst of SetParameters requests from one rclpy client, sent without waiting between
them (issue 16): the node applies every one, in the order sent, and answers every one.

The client keeps its replies (keep-last 1000): with rclpy's default for clients, keep-last 10,
the client's own reply reader drops the oldest reply whenever its executor falls more than 10
behind, whoever the server is; benches/param_burst.py measures that case beside an rclpy
parameter server (BENCHMARKS.md, "Replies under a burst of requests"). Nothing here is timed:
the burst ends when every reply is in, or when none has come for QUIET_S.

Run as a script (`--peer`), this file is the peer: it starts the node and an rclpy node in
one loopback-only network namespace and prints one JSON line.
"""

import sys
from pathlib import Path

N_REQUESTS = 500
#: The burst is over when no reply has come for this long [s].
QUIET_S = 10.0
FIRST_DAMPING_NS_PER_M = 1000.0


def peer() -> None:
    import qc_peers

    qc_peers.assert_loopback_only()
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    announced: list[float] = []

    def on_event(msg) -> None:
        if msg.node == "/quarter_car":
            announced.extend(p.value.double_value for p in msg.changed_parameters
                             if p.name == "suspension_damping")

    values = [FIRST_DAMPING_NS_PER_M + i for i in range(N_REQUESTS)]
    out: dict = {"ok": False, "values": values}
    with qc_peers.rclpy_node("qc_test_param_burst") as n, qc_peers.NodeProcess("run", "--json") as node:
        n.create_subscription(ParameterEvent, "/parameter_events", on_event,
                              QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
        out["burst"] = qc_peers.rclpy_set_burst(n, "/quarter_car", "suspension_damping", values,
                                                QUIET_S, reply_depth=1000, announced=announced)
        out["announced_values"] = list(announced)
        out["node_alive"] = node.alive()
    out["node_rc"] = node.returncode
    out["node_report"] = qc_peers.last_json_line(node.stdout)
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__" and "--peer" in sys.argv:
    peer()
    sys.exit(0)

import pytest  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402


@pytest.fixture(scope="module")
def burst_run():
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer(Path(__file__).resolve(), "--peer", timeout_s=240)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    return res.json


def test_every_request_of_the_burst_is_answered_and_accepted(burst_run):
    b = burst_run["burst"]
    assert b["replies"] == N_REQUESTS, f"{b['replies']} replies of {N_REQUESTS}: {b}"
    assert b["successful"] == N_REQUESTS, f"{b['successful']} of {N_REQUESTS} accepted; refusals: {b['refusals']}"


def test_every_request_is_applied_once_in_the_order_sent(burst_run):
    got = burst_run["announced_values"]
    assert got == burst_run["values"], (
        f"/parameter_events announced {len(got)} of {N_REQUESTS}; first difference at "
        f"{next((i for i, (a, e) in enumerate(zip(got, burst_run['values'])) if a != e), min(len(got), N_REQUESTS))}")
    assert burst_run["burst"]["final_value"] == burst_run["values"][-1]
    rep = burst_run["node_report"]
    # The empty request that matched both directions first changes nothing.
    assert rep["params_applied"] == N_REQUESTS and rep["params_rejected"] == 0, rep
    assert burst_run["node_alive"] and burst_run["node_rc"] == 0
