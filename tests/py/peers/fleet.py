"""Peer: `quarter-car run --cars 20` in one process, three of its cars watched with rclpy.

    fleet.py

A parameter file gives every car one damping (`/**:`) and car 7 its own sprung mass
(`/car7/quarter_car:`). rclpy subscribes to the states of cars 1, 7 and 20 (from step 1:
`--wait-for-subscriber`) and to /parameter_events, sets a different parameter on each of
the three through its SetParameters client, then a bad value on car 7. Every received state is
checked against the reference model (node_ref) with that car's own parameters and its own
accepted change only: a change that reached another car would show there as a mismatch.
Prints one JSON line.
"""

import json
import math
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import node_ref  # noqa: E402
import qc_peers  # noqa: E402

CARS = 20
RATE_HZ = 500.0
WATCHED = [1, 7, 20]
FILE_DAMPING = 1400.0  # /**: every car
FILE_M2_CAR7 = 280.0  # /car7/quarter_car: only car 7
# One accepted change per watched car, each a different parameter.
CHANGES = {
    1: ("suspension_stiffness", 21000.0),
    7: ("suspension_damping", 900.0),
    20: ("sprung_mass", 310.0),
}
BAD = (7, "tire_stiffness", -1.0)
PARAMS_FILE = f"""/**:
  ros__parameters:
    suspension_damping: {FILE_DAMPING}
/car7/quarter_car:
  ros__parameters:
    sprung_mass: {FILE_M2_CAR7}
"""


def fqn(k: int) -> str:
    return f"/car{k}/quarter_car"


def start_params(k: int) -> dict:
    p = node_ref.base_params()
    p["suspension_damping"] = FILE_DAMPING
    if k == 7:
        p["sprung_mass"] = FILE_M2_CAR7
    return p


def check_states(rows, params, accepted, dt_s):
    """Steps each received state of one car through the reference model from rest (the built-in
    sine road), switching to the next accepted change at the first step that differs. Returns
    (gaps, first mismatch or None, the steps at which the changes applied, worst error)."""
    steps = [r[0] for r in rows]
    gaps = sum(1 for a, b in zip(steps, steps[1:]) if b != a + 1)
    if not rows or rows[0][0] != 1 or gaps:
        return gaps, ["not from step 1 without gaps", steps[:1]], [], None
    m = node_ref.RefModel(params, dt_s)
    r = lambda t: 0.02 * math.sin(2 * math.pi * t)  # noqa: E731
    pending = list(accepted)
    applied, mismatch, worst = [], None, 0.0
    for step, got in rows:
        k = step - 1
        x_before = m.x.copy()
        args = (r(k * dt_s), r((k + 0.5) * dt_s), r((k + 1) * dt_s))

        def err_of(w):
            return max(abs(g - w[f]) / max(1.0, abs(w[f])) for f, g in zip(node_ref.FIELDS, got))

        e = err_of(m.step(*args))
        if e > 1e-9 and pending:
            m.x = x_before
            m.set_params(pending[0])
            e = err_of(m.step(*args))
            if e <= 1e-9:
                pending.pop(0)
                applied.append(step)
        if e > 1e-9 and mismatch is None:
            mismatch = [step, e]
        worst = max(worst, e)
    if pending:
        mismatch = mismatch or ["an accepted change never showed", len(pending)]
    return gaps, mismatch, applied, worst


def main() -> None:
    qc_peers.assert_loopback_only()
    from quarter_car_msgs.msg import QuarterCarState
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.parameter_client import AsyncParameterClient
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    out: dict = {"ok": False}
    rows: dict = {k: [] for k in WATCHED}
    events: list = []
    lock = threading.Lock()
    tmp = tempfile.TemporaryDirectory()
    pfile = Path(tmp.name) / "fleet.yaml"
    pfile.write_text(PARAMS_FILE)
    names = sorted(node_ref.base_params())

    def on_state(k):
        def cb(m) -> None:
            with lock:
                rows[k].append((m.step, [getattr(m, f) for f in node_ref.FIELDS]))
        return cb

    def on_event(e) -> None:
        if e.changed_parameters:
            with lock:
                events.append([e.node, sorted(p.name for p in e.changed_parameters)])

    with qc_peers.rclpy_node("qc_test_fleet") as n:
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=20000)
        for k in WATCHED:
            n.create_subscription(QuarterCarState, f"{fqn(k)}/state", on_state(k), qos)
        n.create_subscription(ParameterEvent, "/parameter_events", on_event, 1000)
        # The unwatched cars start after this wait too; the watched ones once subscribed.
        node = qc_peers.NodeProcess("run", "--cars", str(CARS), "--rate", str(RATE_HZ),
                                    "--params-file", str(pfile), "--wait-for-subscriber", "10",
                                    "--record", str(Path(tmp.name) / "fleet.mcap"), "--json")
        with node:
            want = {("quarter_car", f"/car{k}") for k in range(1, CARS + 1)}
            qc_peers.wait_until(lambda: want <= set(n.get_node_names_and_namespaces()), 30.0)
            out["graph"] = sorted(f"{ns}/{name}" for name, ns in n.get_node_names_and_namespaces()
                                  if ns.startswith("/car"))
            clients = {k: AsyncParameterClient(n, fqn(k)) for k in WATCHED}
            out["services_ready"] = all(c.wait_for_services(timeout_sec=20.0)
                                        for c in clients.values())
            out["started"] = bool(qc_peers.wait_until(
                lambda: all(len(rows[k]) > 200 for k in WATCHED), 30.0))

            def get(k):
                for _ in range(5):  # a request sent before the service matched is lost
                    fut = clients[k].get_parameters(names)
                    if qc_peers.wait_until(fut.done, 3.0) and fut.result() is not None:
                        return {nm: qc_peers.param_value_to_py(v)
                                for nm, v in zip(names, fut.result().values)}
                return None

            out["from_file"] = {k: get(k) for k in WATCHED}
            accepted = {k: [] for k in WATCHED}
            out["set"] = {}
            for k, (name, value) in CHANGES.items():
                res = qc_peers.rclpy_set_parameters(n, fqn(k), {name: value})
                out["set"][k] = [list(r) for r in res]
                if all(ok for ok, _ in res):
                    p = dict(accepted[k][-1] if accepted[k] else start_params(k))
                    p[name] = value
                    accepted[k].append(p)
                qc_peers.wait_until(lambda: all(len(rows[j]) > 0 for j in WATCHED), 1.0)
            out["after_set"] = {k: get(k) for k in WATCHED}
            bk, bname, bvalue = BAD
            out["bad"] = [list(r) for r in qc_peers.rclpy_set_parameters(n, fqn(bk), {bname: bvalue})]
            out["after_bad"] = {k: get(k) for k in WATCHED}
            # States after the bad value too, so that a change it made would show.
            with lock:
                seen = {k: len(rows[k]) for k in WATCHED}
            qc_peers.wait_until(lambda: all(len(rows[k]) > seen[k] + 500 for k in WATCHED), 10.0)
            node.stop()
        out["node_rc"] = node.returncode
        out["node_stderr"] = node.stderr[-3000:]
        reports = [json.loads(line) for line in node.stdout.splitlines() if line.startswith("{")]
        out["reports"] = {r.get("node"): {k: r.get(k) for k in
                                          ("steps", "published", "output_drops", "params_rejected",
                                           "params_applied", "overruns", "record_file",
                                           "record_states_written")} for r in reports}
    # One recording per car beside the asked file, each read by the PyPI MCAP reader.
    from mcap_ros2.reader import read_ros2_messages

    out["files"] = sorted(f.name for f in Path(tmp.name).glob("*.mcap"))
    out["recorded"] = {}
    for k in WATCHED:
        topics, steps = set(), []
        for m in read_ros2_messages(str(Path(tmp.name) / f"fleet.car{k}.mcap")):
            topics.add(m.channel.topic)
            if m.channel.topic == f"{fqn(k)}/state":
                steps.append((m.ros_msg.step, [getattr(m.ros_msg, f) for f in node_ref.FIELDS]))
        out["recorded"][k] = {"topics": sorted(topics), "states": len(steps),
                              "consecutive": [s for s, _ in steps] == list(range(1, len(steps) + 1)),
                              "same_as_received": dict(steps[:len(rows[k])]) == {
                                  s: v for s, v in rows[k] if s <= len(steps)}}

    with lock:
        out["events"] = list(events)
        data = {k: sorted(v) for k, v in rows.items()}
    out["cars"] = {}
    for k in WATCHED:
        gaps, mismatch, applied, worst = check_states(data[k], start_params(k), accepted[k],
                                                      1.0 / RATE_HZ)
        out["cars"][k] = {"received": len(data[k]), "gaps": gaps, "mismatch": mismatch,
                          "applied_at": applied, "max_rel_error": worst}
    out["start_params"] = {k: start_params(k) for k in WATCHED}
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
