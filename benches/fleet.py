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
(output_drops, publish_errors) and overruns. Each sampled car's subscriber is an rclpy process
of its own (rmw_fastrtps_cpp); it counts the gaps in the steps it received. Every state of every
car is published (no --publish-rate).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "py"))
sys.path.insert(0, str(REPO / "benches"))

import qc_peers  # noqa: E402
from node_cpu import measure  # noqa: E402

RATE_HZ = 1000


def subscribe(topic: str, out_file: str) -> None:
    """A subscriber process: takes `topic`'s states, and every 0.2 s writes what it took
    (count, gaps in the steps, when the first came) to `out_file`."""
    from quarter_car_msgs.msg import QuarterCarState
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    got = {"received": 0, "gaps": 0, "last": None, "first_at": None}
    lock = threading.Lock()

    def on_state(m) -> None:
        with lock:
            if got["last"] is not None and m.step != got["last"] + 1:
                got["gaps"] += 1
            got["last"] = m.step
            got["received"] += 1
            if got["first_at"] is None:
                got["first_at"] = time.time()

    with qc_peers.rclpy_node(f"qc_fleet_sub_{os.getpid()}") as n:
        n.create_subscription(QuarterCarState, topic, on_state,
                              QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        tmp = out_file + ".tmp"
        while True:
            with lock:
                Path(tmp).write_text(json.dumps(got))
            os.replace(tmp, out_file)
            time.sleep(0.2)


def read_sub(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {"received": 0, "gaps": 0, "first_at": None}


def run_config(cars: int, seconds: float, tmp: Path) -> dict:
    if cars == 1:
        args, names = ["run", "--json"], ["/quarter_car"]
    else:
        args = ["run", "--cars", str(cars), "--json"]
        names = [f"/car{k}/quarter_car" for k in sorted({1, (cars + 1) // 2, cars})]
    files = [tmp / f"sub_{cars}_{i}.json" for i in range(len(names))]
    out: dict = {"cars": cars, "subscribed": names}
    t0 = time.time()
    # One subscriber process per sampled car (one rclpy process takes some 3000 states a second
    # at most here: more would be the subscriber's limit, not the node's).
    subs = [subprocess.Popen([sys.executable, __file__, "--subscribe", f"{name}/state", str(f)],
                             stdin=subprocess.DEVNULL) for name, f in zip(names, files)]
    try:
        with qc_peers.NodeProcess(*args) as node:
            ok = qc_peers.wait_until(
                lambda: all(read_sub(f)["received"] > 200 for f in files), 180.0, period_s=0.2)
            firsts = [read_sub(f)["first_at"] for f in files]
            out["all_subscribers_receiving_s"] = (max(firsts) - t0) if ok else None
            counts = lambda: sum(read_sub(f)["received"] for f in files)  # noqa: E731
            gaps0 = sum(read_sub(f)["gaps"] for f in files)
            res = measure(node.proc.pid, seconds, counts)
            out.update({k: res[k] for k in ("wall_s", "user_s", "system_s", "cpu_pct_of_core",
                                             "received")})
            out["gaps_while_measured"] = sum(read_sub(f)["gaps"] for f in files) - gaps0
            out["threads"] = len(res["threads"])
            out["per_thread_cpu_s"] = {k: round(v["utime_s"] + v["stime_s"], 2)
                                       for k, v in res["threads"].items()
                                       if v["utime_s"] + v["stime_s"] >= 0.05}
            out["alive"] = node.alive()
            node.grace_s = 30.0
            node.stop()
            out["rc"] = node.returncode
            reports = [json.loads(line) for line in node.stdout.splitlines() if line.startswith("{")]
    finally:
        for p in subs:
            p.terminate()
            p.wait(timeout=10)
    out["gaps_total"] = sum(read_sub(f)["gaps"] for f in files)
    out["reports"] = len(reports)
    for key in ("steps", "published", "output_drops", "publish_errors", "overruns", "missed_ticks"):
        out[key] = sum(int(r.get(key, 0) or 0) for r in reports)
    run_s = max((r.get("wall_time_s", 0) or 0 for r in reports), default=0)
    out["run_s"] = run_s
    out["published_per_s"] = out["published"] / run_s if run_s else 0
    out["cpu_pct_per_car"] = out["cpu_pct_of_core"] / cars
    return out


def inner(seconds: float, cars: list[int]) -> dict:
    qc_peers.assert_loopback_only()
    load = Path("/proc/loadavg").read_text().split()[:3]
    with tempfile.TemporaryDirectory() as d:
        runs = [run_config(1, seconds, Path(d))] + [run_config(n, seconds, Path(d)) for n in cars]
    return {"seconds": seconds, "load_before": load,
            "load_after": Path("/proc/loadavg").read_text().split()[:3], "runs": runs}


def report(res: dict) -> str:
    lines = [f"load average before {' '.join(res['load_before'])}, after {' '.join(res['load_after'])}; "
             f"{res['seconds']} s each at {RATE_HZ} Hz", "",
             "| node | % of a core | % per car | steps | published (per s) | dropped | overruns | gaps seen (measured / all) | subscribers up in |",
             "|---|---|---|---|---|---|---|---|---|"]
    single = res["runs"][0]["cpu_pct_per_car"]
    for r in res["runs"]:
        name = "run (single node)" if r["cars"] == 1 else f"run --cars {r['cars']}"
        up = r["all_subscribers_receiving_s"]
        lines.append(
            f"| {name} | {r['cpu_pct_of_core']:.1f} | {r['cpu_pct_per_car']:.2f} "
            f"({r['cpu_pct_per_car'] / single:.2f} x single) | {r['steps']} | {r['published']} "
            f"({r['published_per_s']:.0f}) | {r['output_drops'] + r['publish_errors']} | {r['overruns']} | "
            f"{r['gaps_while_measured']} / {r['gaps_total']} | "
            f"{'-' if up is None else f'{up:.1f} s'} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--cars", default="10,100")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--inner", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--subscribe", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.subscribe:
        subscribe(*a.subscribe)
        return
    cars = [int(c) for c in a.cars.split(",") if c]
    if a.inner:
        qc_peers.emit(inner(a.seconds, cars))
        return
    cmd = [sys.executable, __file__, "--inner", "--seconds", str(a.seconds), "--cars", a.cars]
    res = qc_peers.run_in_netns(cmd, timeout_s=60 + (len(cars) + 1) * (a.seconds + 260),
                                env=qc_peers.peer_env())
    if res.json is None:
        sys.exit("benchmark failed:\n" + res.describe())
    print(report(res.json))
    if a.json:
        print(json.dumps(res.json))


if __name__ == "__main__":
    main()
