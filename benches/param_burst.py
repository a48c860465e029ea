#!/usr/bin/env python3
"""A burst of SetParameters requests from one rclpy client: quarter-car against an rclpy
parameter server, side by side in the same run.

    cd /work/main && source .test-env/env.sh
    cargo build --release --locked
    python benches/param_burst.py [--requests 500] [--rounds 3] [--before-bin OTHER] [--json]

One rclpy client (rmw_fastrtps_cpp, `node.create_client(SetParameters, ...)`; once with rclpy's
default QoS for clients, keep-last 10, and once with keep-last 1000) sends `--requests` requests with `call_async`, without waiting between them, each setting
suspension_damping to a new valid value, then waits until every reply is in or no reply has come
for `--quiet` seconds. Targets, alternating each round: the quarter-car node (`quarter-car run
--json`) and an rclpy node in another process that declares the same parameter and is served by
rclpy's own parameter services. Counted per burst: replies received, replies with every result
successful, /parameter_events announcing the values in the order sent, the target's final value,
and for quarter-car the node's own count of applied changes (its exit report). Everything runs
in one loopback-only network namespace (the script re-executes itself through `unshare -n`).

Prints a table per target and, with `--json`, one JSON line.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "py"))

import qc_peers  # noqa: E402

BASELINE_NODE = "rclpy_baseline"
FIRST_DAMPING_NS_PER_M = 1000.0  # suspension_damping of request i is this + i [N s/m]


def inner(requests: int, rounds: int, quiet_s: float, node_args: list[str], before_bin: str) -> dict:
    qc_peers.assert_loopback_only()
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    base = subprocess.Popen([sys.executable, __file__, "--serve-rclpy"], stdout=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, text=True)
    assert base.stdout is not None and base.stdout.readline().strip() == "ready"
    targets = {"quarter_car": "/quarter_car", "rclpy": "/" + BASELINE_NODE}
    if before_bin:
        targets["quarter_car_before"] = "/quarter_car_before"
    clients = {"default": None, "depth_1000": 1000}
    out: dict = {"requests": requests, "rounds": rounds, "node_args": node_args,
                 "rows": {f"{t} {c}": [] for c in clients for t in targets}}
    events: dict[str, list[float]] = {fqn: [] for fqn in targets.values()}

    def on_event(msg) -> None:
        got = events.get(msg.node)
        if got is not None:
            got.extend(p.value.double_value for p in msg.changed_parameters
                       if p.name == "suspension_damping")

    try:
        before = contextlib.nullcontext()
        if before_bin:
            before = qc_peers.NodeProcess("run", *node_args, "--ros-args", "-r", "__node:=quarter_car_before",
                                          binary=before_bin)
        with qc_peers.rclpy_node("qc_burst_client") as n, before, \
                qc_peers.NodeProcess("run", "--json", *node_args) as node:
            n.create_subscription(ParameterEvent, "/parameter_events", on_event,
                                  QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
            values = [FIRST_DAMPING_NS_PER_M + i for i in range(requests)]
            for _ in range(rounds):
                for client, depth in clients.items():
                    for label, fqn in targets.items():
                        row = qc_peers.rclpy_set_burst(n, fqn, "suspension_damping", values, quiet_s,
                                                       reply_depth=depth, announced=events[fqn])
                        row["final_is_last"] = row["final_value"] == values[-1]
                        out["rows"][f"{label} {client}"].append(row)
            out["node_alive"] = node.alive()
        out["node_rc"] = node.returncode
        out["node_report"] = qc_peers.last_json_line(node.stdout)
        out["node_stderr_tail"] = node.stderr[-3000:]
    finally:
        base.terminate()
        try:
            base.wait(timeout=10)
        except subprocess.TimeoutExpired:
            base.kill()
    return out


def report(res: dict) -> str:
    lines = [f"{res['rounds']} bursts of {res['requests']} SetParameters requests per target, "
             f"one rclpy client, node args {res['node_args']}",
             "| target, client's reply QoS | replies received | all results successful | announced | final value is the last sent | last reply after [s] |",
             "|---|---|---|---|---|---|"]
    for k, rows in res["rows"].items():
        lines.append(f"| {k} | {' / '.join(str(r['replies']) for r in rows)} "
                     f"| {' / '.join(str(r['successful']) for r in rows)} "
                     f"| {' / '.join(str(r['announced']) + ('' if r['in_order'] else ' (not in order)') for r in rows)} "
                     f"| {' / '.join(str(r['final_is_last']) for r in rows)} "
                     f"| {' / '.join(format(r['last_reply_s'], '.2f') for r in rows)} |")
    for c in ("default", "depth_1000"):
        b = sum(r["replies"] for r in res["rows"][f"rclpy {c}"])
        for t in ("quarter_car", "quarter_car_before"):
            q = sum(r["replies"] for r in res["rows"].get(f"{t} {c}", []))
            if b and f"{t} {c}" in res["rows"]:
                lines.append(f"replies, {c} client, {t} / rclpy: {q} / {b} = {q / b:.2f}")
    rep = res.get("node_report") or {}
    lines.append(f"quarter-car's report: params_applied {rep.get('params_applied')}, "
                 f"params_rejected {rep.get('params_rejected')}, service_errors {rep.get('service_errors')}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--requests", type=int, default=500)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--quiet", type=float, default=5.0, help="stop waiting after this long without a new reply [s]")
    ap.add_argument("--json", action="store_true", help="also print the result as one JSON line")
    ap.add_argument("--before-bin", default="", help="also measure this quarter-car binary (say, main's build), as /quarter_car_before")
    ap.add_argument("--inner", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--serve-rclpy", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("node_args", nargs="*", help="extra arguments of `quarter-car run` (after --)")
    a = ap.parse_args()
    if a.serve_rclpy:
        qc_peers.serve_rclpy_damping(BASELINE_NODE)
        return
    if a.inner:
        qc_peers.emit(inner(a.requests, a.rounds, a.quiet, a.node_args, a.before_bin))
        return
    cmd = [sys.executable, __file__, "--inner", "--requests", str(a.requests), "--rounds", str(a.rounds),
           "--quiet", str(a.quiet), "--before-bin", a.before_bin, "--", *a.node_args]
    res = qc_peers.run_in_netns(cmd, timeout_s=120 + a.rounds * 2 * (60 + a.quiet), env=qc_peers.peer_env())
    if res.json is None:
        sys.exit("benchmark failed:\n" + res.describe())
    print(report(res.json))
    if a.json:
        print(json.dumps(res.json))


if __name__ == "__main__":
    main()
