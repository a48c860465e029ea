#!/usr/bin/env python3
"""CPU per car of `quarter-car run --cars N` (one process, one DDS participant, one loop thread)
at 1 kHz for N = 10 and 100, beside one single-car node (`quarter-car run`), in the same run.

    cd /work/main && source .test-env/env.sh
    cargo build --release --locked
    python benches/fleet.py [--seconds 10] [--cars 10,100] [--json]

For each configuration, one after the other in one loopback-only network namespace: the node
starts; an rclpy process subscribes to `~/state` of a sample of cars (the first, the middle and
the last); once each of them gets states, CPU (user and system time of every thread, from
/proc/PID/task/*/stat) is measured over `--seconds`; then SIGINT, and the statistics at exit
(`--json`, one document per car) give every car's steps, published states, dropped samples
(output_drops, publish_errors) and overruns. The subscribers count the gaps in the steps they
received. Every state of every car is published (no --publish-rate).
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "py"))
sys.path.insert(0, str(REPO / "benches"))

import qc_peers  # noqa: E402
from node_cpu import measure  # noqa: E402

RATE_HZ = 1000


def run_config(cars: int, seconds: float) -> dict:
    from quarter_car_msgs.msg import QuarterCarState
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    if cars == 1:
        args, names = ["run", "--json"], ["/quarter_car"]
    else:
        args = ["run", "--cars", str(cars), "--json"]
        names = [f"/car{k}/quarter_car" for k in sorted({1, (cars + 1) // 2, cars})]
    steps: dict[str, list[int]] = {n: [] for n in names}
    lock = threading.Lock()

    def on_state(name):
        def cb(m) -> None:
            with lock:
                steps[name].append(m.step)
        return cb

    out: dict = {"cars": cars, "subscribed": names}
    t0 = time.monotonic()
    with qc_peers.rclpy_node("qc_fleet_bench") as n:
        for name in names:
            n.create_subscription(QuarterCarState, f"{name}/state", on_state(name),
                                  QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        with qc_peers.NodeProcess(*args) as node:
            ok = qc_peers.wait_until(lambda: all(len(v) > 200 for v in steps.values()), 120.0)
            out["all_subscribers_receiving_s"] = time.monotonic() - t0 if ok else None
            res = measure(node.proc.pid, seconds, lambda: sum(len(v) for v in steps.values()))
            out.update({k: res[k] for k in ("wall_s", "user_s", "system_s", "cpu_pct_of_core")})
            out["threads"] = {k: v["threads"] for k, v in res["threads"].items()}
            out["alive"] = node.alive()
            node.grace_s = 20.0
            node.stop()
            out["rc"] = node.returncode
            reports = [json.loads(line) for line in node.stdout.splitlines() if line.startswith("{")]
    with lock:
        out["received"] = {k: len(v) for k, v in steps.items()}
        out["gaps"] = {k: sum(1 for a, b in zip(v, v[1:]) if b != a + 1) for k, v in steps.items()}
    out["reports"] = len(reports)
    for key in ("steps", "published", "output_drops", "publish_errors", "overruns", "missed_ticks"):
        out[key] = sum(int(r.get(key, 0) or 0) for r in reports)
    out["wake_p99_us_max"] = max((r.get("wake_latency_p99_us", 0) or 0 for r in reports), default=0)
    out["cpu_pct_per_car"] = out["cpu_pct_of_core"] / cars
    return out


def inner(seconds: float, cars: list[int]) -> dict:
    qc_peers.assert_loopback_only()
    load = Path("/proc/loadavg").read_text().split()[:3]
    runs = [run_config(1, seconds)] + [run_config(n, seconds) for n in cars]
    return {"seconds": seconds, "load_before": load,
            "load_after": Path("/proc/loadavg").read_text().split()[:3], "runs": runs}


def report(res: dict) -> str:
    lines = [f"load average before {' '.join(res['load_before'])}, after {' '.join(res['load_after'])}; "
             f"{res['seconds']} s each at {RATE_HZ} Hz", "",
             "| node | % of a core | % per car | steps | published | dropped | overruns | gaps seen | up in |",
             "|---|---|---|---|---|---|---|---|---|"]
    single = res["runs"][0]["cpu_pct_per_car"]
    for r in res["runs"]:
        name = "run (single node)" if r["cars"] == 1 else f"run --cars {r['cars']}"
        up = r["all_subscribers_receiving_s"]
        lines.append(
            f"| {name} | {r['cpu_pct_of_core']:.1f} | {r['cpu_pct_per_car']:.2f} "
            f"({r['cpu_pct_per_car'] / single:.2f} x single) | {r['steps']} | {r['published']} | "
            f"{r['output_drops'] + r['publish_errors']} | {r['overruns']} | {sum(r['gaps'].values())} | "
            f"{'-' if up is None else f'{up:.1f} s'} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--cars", default="10,100")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--inner", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    cars = [int(c) for c in a.cars.split(",") if c]
    if a.inner:
        qc_peers.emit(inner(a.seconds, cars))
        return
    cmd = [sys.executable, __file__, "--inner", "--seconds", str(a.seconds), "--cars", a.cars]
    res = qc_peers.run_in_netns(cmd, timeout_s=60 + (len(cars) + 1) * (a.seconds + 200),
                                env=qc_peers.peer_env())
    if res.json is None:
        sys.exit("benchmark failed:\n" + res.describe())
    print(report(res.json))
    if a.json:
        print(json.dumps(res.json))


if __name__ == "__main__":
    main()
