#!/usr/bin/env python3
"""First reply to a NEW SetParameters client: quarter-car against an rclpy baseline.

    cd /work/main && source .test-env/env.sh
    cargo build --release --locked
    python benches/param_first_reply.py [--trials 30] [--json]

What `ros2 param set` and most rclpy scripts do: create a new SetParameters client, wait for
the service, send one request, destroy the client. Each trial does that against the
quarter-car node (`quarter-car run`, default settings; set suspension_damping to a valid
value) and, interleaved, against an rclpy node in another process that declares the same
parameter and is served by rclpy's own parameter services (rmw_fastrtps_cpp). Measured from
the client's creation: until `wait_for_service` returns, and until the reply (no retry; a
request without a reply within 10 s counts as lost). Everything runs in one loopback-only
network namespace (the script re-executes itself through `unshare -n`).

Prints p50/p90/max per target and the ratio to the baseline, and with `--json` one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "py"))

import qc_peers  # noqa: E402

REPLY_TIMEOUT_S = 10.0
BASELINE_NODE = "rclpy_baseline"


def pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    if not s:
        return float("nan")
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def summary(rows: list[dict]) -> dict:
    ws = [r["service_s"] for r in rows if r["service_s"] is not None]
    rs = [r["reply_s"] for r in rows if r["reply_s"] is not None]
    return {
        "n": len(rows),
        "no_service": sum(r["service_s"] is None for r in rows),
        "no_reply": sum(r["reply_s"] is None for r in rows),
        "service_p50_s": pct(ws, 0.5), "service_p90_s": pct(ws, 0.9), "service_max_s": max(ws, default=float("nan")),
        "reply_p50_s": pct(rs, 0.5), "reply_p90_s": pct(rs, 0.9), "reply_max_s": max(rs, default=float("nan")),
        "over_1_5_s": sum(x > 1.5 for x in rs),
    }


def inner(trials: int, pause_s: float, node_args: list[str], node_log: str = "") -> dict:
    qc_peers.assert_loopback_only()

    base = subprocess.Popen([sys.executable, __file__, "--serve-rclpy"], stdout=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, text=True)
    assert base.stdout is not None and base.stdout.readline().strip() == "ready"
    out: dict = {"trials": trials, "node_args": node_args, "rows": {"quarter_car": [], "rclpy": []}}
    try:
        with qc_peers.rclpy_node("qc_bench_client") as n, qc_peers.NodeProcess("run", *node_args) as node:
            targets = {"quarter_car": "/quarter_car", "rclpy": "/" + BASELINE_NODE}
            # Warm-up: both servers up and answering (not counted).
            for fqn in targets.values():
                qc_peers.rclpy_set_parameters(n, fqn, {"suspension_damping": 1500.0}, timeout_s=15.0)
            for i in range(trials):
                value = 1400.0 + i  # a valid damping [N s/m], new each time
                for label, fqn in targets.items():
                    if node_log:
                        print(f"{time.time():.6f} trial {i} {label} client created", file=sys.stderr, flush=True)
                    row = qc_peers.rclpy_one_new_client_set(n, fqn, "suspension_damping", value, REPLY_TIMEOUT_S, poll_s=0.001)
                    results = row.pop("results")
                    row["ok"] = None if results is None else all(ok for ok, _ in results)
                    out["rows"][label].append(row)
                    time.sleep(pause_s)
            out["node_alive"] = node.alive()
        out["node_rc"] = node.returncode
        if node_log:
            Path(node_log).write_text(node.stderr)
    finally:
        base.terminate()
        try:
            base.wait(timeout=10)
        except subprocess.TimeoutExpired:
            base.kill()
    out["summary"] = {k: summary(v) for k, v in out["rows"].items()}
    return out


def report(res: dict) -> str:
    s = res["summary"]
    lines = [f"{res['trials']} new SetParameters clients per target, node args {res['node_args']}",
             "| target | wait_for_service p50/p90/max [s] | reply p50/p90/max [s] | > 1.5 s | no reply in 10 s |",
             "|---|---|---|---|---|"]
    for k in ("quarter_car", "rclpy"):
        v = s[k]
        lines.append(f"| {k} | {v['service_p50_s']:.3f} / {v['service_p90_s']:.3f} / {v['service_max_s']:.3f} "
                     f"| {v['reply_p50_s']:.3f} / {v['reply_p90_s']:.3f} / {v['reply_max_s']:.3f} "
                     f"| {v['over_1_5_s']} | {v['no_reply']} (no service: {v['no_service']}) |")
    q, r = s["quarter_car"], s["rclpy"]
    if r["reply_p50_s"] > 0:
        lines.append(f"ratio quarter_car / rclpy, reply: p50 {q['reply_p50_s'] / r['reply_p50_s']:.1f}x, "
                     f"p90 {q['reply_p90_s'] / r['reply_p90_s']:.1f}x, max {q['reply_max_s'] / r['reply_max_s']:.1f}x")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--pause", type=float, default=0.2, help="pause between clients [s]")
    ap.add_argument("--json", action="store_true", help="also print the result as one JSON line")
    ap.add_argument("--node-log", default="", help="write the node's stderr here (set RUST_LOG to choose what it logs)")
    ap.add_argument("--inner", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--serve-rclpy", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("node_args", nargs="*", help="extra arguments of `quarter-car run` (after --)")
    a = ap.parse_args()
    if a.serve_rclpy:
        qc_peers.serve_rclpy_damping(BASELINE_NODE)
        return
    if a.inner:
        qc_peers.emit(inner(a.trials, a.pause, a.node_args, a.node_log))
        return
    cmd = [sys.executable, __file__, "--inner", "--trials", str(a.trials), "--pause", str(a.pause), "--node-log", a.node_log, "--", *a.node_args]
    res = qc_peers.run_in_netns(cmd, timeout_s=60 + a.trials * 2 * (2 * REPLY_TIMEOUT_S + a.pause),
                                env=qc_peers.peer_env())
    if a.node_log:
        Path(a.node_log + ".bench").write_text(res.stderr)
    if res.json is None:
        sys.exit("benchmark failed:\n" + res.describe())
    print(report(res.json))
    if a.json:
        print(json.dumps({k: v for k, v in res.json.items() if k != "rows"} | {"rows": res.json["rows"]}))


if __name__ == "__main__":
    main()
