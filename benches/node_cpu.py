#!/usr/bin/env python3
"""Where a car's CPU goes: `quarter-car run` at 1 kHz with one subscriber, per thread, beside
Cyclone DDS's own publisher (`ddsperf -T OU pub 1000Hz`, Debian's cyclonedds-tools) with one
subscriber (`ddsperf -T OU sub`), measured in the same run.

    cd /work/main && source .test-env/env.sh
    cargo build --release --locked
    python benches/node_cpu.py [--seconds 10] [--rounds 2] [--before-bin OTHER] [--trace] [--json]

Each round measures, one after the other, each publisher over `--seconds` once its subscriber
gets samples: CPU (user and system time from /proc/PID/task/*/stat, per thread and in total),
wake-ups (voluntary and involuntary context switches from /proc/PID/task/*/status) per thread,
and the samples the subscriber took. The node's subscriber is an rclpy node (rmw_fastrtps_cpp)
in another process. With `--before-bin` a second quarter-car binary (say, main's build) is
measured the same way in the same run. With `--trace`, after the rounds, `perf trace -s` counts
the syscalls of each quarter-car binary per thread over `--seconds` (tracing slows the process:
its counts are per state, not its times). Everything runs in one loopback-only network
namespace (the script re-executes itself through `unshare -n`).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "py"))

import qc_peers  # noqa: E402

CLK_TCK = os.sysconf("SC_CLK_TCK")
RATE_HZ = 1000


def thread_kind(comm: str, tid: int, pid: int) -> str:
    """Groups threads by what they are (rustdds names its own; the main thread is ROS's)."""
    if tid == pid:
        return "main"
    for prefix in ("qc-loop", "qc-publish", "qc-record"):
        if comm.startswith(prefix):
            return prefix
    return comm.strip()


def sample_threads(pid: int) -> dict[str, dict[str, float]]:
    """Per thread kind: utime, stime [s], voluntary and involuntary context switches."""
    out: dict[str, dict[str, float]] = {}
    for t in Path(f"/proc/{pid}/task").iterdir():
        try:
            stat = (t / "stat").read_text()
            status = (t / "status").read_text()
            comm = (t / "comm").read_text().strip()
        except OSError:
            continue  # the thread ended
        fields = stat[stat.rindex(")") + 2:].split()
        utime_s = int(fields[11]) / CLK_TCK
        stime_s = int(fields[12]) / CLK_TCK
        vol = int(re.search(r"^voluntary_ctxt_switches:\s+(\d+)", status, re.M).group(1))
        invol = int(re.search(r"^nonvoluntary_ctxt_switches:\s+(\d+)", status, re.M).group(1))
        k = thread_kind(comm, int(t.name), pid)
        row = out.setdefault(k, {"utime_s": 0.0, "stime_s": 0.0, "vol": 0, "invol": 0, "threads": 0})
        row["utime_s"] += utime_s
        row["stime_s"] += stime_s
        row["vol"] += vol
        row["invol"] += invol
        row["threads"] += 1
    return out


def delta(a: dict, b: dict) -> dict:
    out = {}
    for k, rb in b.items():
        ra = a.get(k, {"utime_s": 0.0, "stime_s": 0.0, "vol": 0, "invol": 0})
        out[k] = {f: rb[f] - ra.get(f, 0) for f in ("utime_s", "stime_s", "vol", "invol")}
        out[k]["threads"] = rb["threads"]
    return out


def measure(pid: int, seconds: float, received) -> dict:
    a, r0, t0 = sample_threads(pid), received(), time.monotonic()
    time.sleep(seconds)
    b, r1, t1 = sample_threads(pid), received(), time.monotonic()
    d = delta(a, b)
    wall = t1 - t0
    user = sum(v["utime_s"] for v in d.values())
    system = sum(v["stime_s"] for v in d.values())
    return {"wall_s": wall, "user_s": user, "system_s": system,
            "cpu_pct_of_core": 100.0 * (user + system) / wall,
            "received": r1 - r0, "threads": d}


def measure_node(binary: str, seconds: float, node_name: str) -> dict:
    from quarter_car_msgs.msg import QuarterCarState
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    got = [0]

    def on_state(_m) -> None:
        got[0] += 1

    with qc_peers.rclpy_node("qc_cpu_sub") as n:
        with qc_peers.NodeProcess("run", "--ros-args", "-r", f"__node:={node_name}", binary=binary) as node:
            n.create_subscription(QuarterCarState, f"/{node_name}/state", on_state,
                                  QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
            assert qc_peers.wait_until(lambda: got[0] > 500, 30.0), "the subscriber got no states"
            res = measure(node.proc.pid, seconds, lambda: got[0])
            res["alive"] = node.alive()
    return res


def ddsperf(*args: str) -> subprocess.Popen:
    return subprocess.Popen(["ddsperf", *args], stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def measure_ddsperf(seconds: float) -> dict:
    # The subscriber prints a line a second with the samples it took (" ... 1000 ..." per
    # second); its count comes from those lines.
    sub = ddsperf("-T", "OU", "sub")
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(sub.stdout), daemon=True).start()
    pub = ddsperf("-T", "OU", "pub", f"{RATE_HZ}Hz")
    try:
        # Wait until the subscriber reports receiving.
        assert qc_peers.wait_until(lambda: any("rate" in l or "size" in l for l in lines), 30.0), \
            "ddsperf sub reported nothing:\n" + "".join(lines[-20:])
        time.sleep(1.0)
        res = measure(pub.pid, seconds, lambda: len(lines))
        res["sub_lines_tail"] = lines[-3:]
    finally:
        for p in (pub, sub):
            p.terminate()
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
    return res


def syscall_counts(binary: str, seconds: float, node_name: str) -> dict:
    """`perf trace -s` of the node (one subscriber) over `seconds`: syscalls per thread kind."""
    from quarter_car_msgs.msg import QuarterCarState
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    got = [0]

    def on_state(_m) -> None:
        got[0] += 1

    with qc_peers.rclpy_node("qc_cpu_trace") as n:
        with qc_peers.NodeProcess("run", "--ros-args", "-r", f"__node:={node_name}", binary=binary) as node:
            n.create_subscription(QuarterCarState, f"/{node_name}/state", on_state,
                                  QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
            assert qc_peers.wait_until(lambda: got[0] > 500, 30.0), "the subscriber got no states"
            pid = node.proc.pid
            r0 = got[0]
            p = subprocess.Popen(["perf", "trace", "-s", "-p", str(pid), "-o", "/dev/stderr"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            time.sleep(seconds)
            p.send_signal(2)
            _o, err = p.communicate(timeout=60)
            received = got[0] - r0
    kinds: dict[str, dict] = {}
    kind = None
    for line in err.splitlines():
        m = re.match(r"\s*(.+?) \((\d+)\), \d+ events", line)
        if m:
            kind = thread_kind(m.group(1), int(m.group(2)), pid)
            kinds.setdefault(kind, {"calls": {}, "threads": 0})["threads"] += 1
            continue
        m = re.match(r"\s+([a-z_0-9]+)\s+(\d+)\s+(\d+)\s+[\d.]+", line)
        if m and kind is not None:
            c = kinds[kind]["calls"]
            c[m.group(1)] = c.get(m.group(1), 0) + int(m.group(2))
    for v in kinds.values():
        v["total"] = sum(v["calls"].values())
    return {"kinds": kinds, "received": received}


def inner(seconds: float, rounds: int, before_bin: str, do_trace: bool) -> dict:
    qc_peers.assert_loopback_only()
    binary = str(qc_peers.qc_bin())
    out: dict = {"seconds": seconds, "rounds": rounds, "rows": {"quarter_car": [], "ddsperf": []}}
    if before_bin:
        out["rows"]["quarter_car_before"] = []
    for _ in range(rounds):
        out["rows"]["quarter_car"].append(measure_node(binary, seconds, "quarter_car"))
        if before_bin:
            out["rows"]["quarter_car_before"].append(measure_node(before_bin, seconds, "quarter_car"))
        out["rows"]["ddsperf"].append(measure_ddsperf(seconds))
    if do_trace:
        out["syscalls"] = {"quarter_car": syscall_counts(binary, seconds, "quarter_car")}
        if before_bin:
            out["syscalls"]["quarter_car_before"] = syscall_counts(before_bin, seconds, "quarter_car")
    out["load"] = os.getloadavg()
    return out


def report(res: dict) -> str:
    lines = [f"{res['rounds']} rounds of {res['seconds']} s each, 1 kHz, one subscriber; load average at the end {res['load']}",
             "| publisher | % of a core (each round) | user / system [s] (first round) | wake-ups a step (vol+invol, first round) |",
             "|---|---|---|---|"]
    for k, rows in res["rows"].items():
        r = rows[0]
        wakes = sum(t["vol"] + t["invol"] for t in r["threads"].values()) / (r["wall_s"] * RATE_HZ)
        lines.append(f"| {k} | {' / '.join(format(x['cpu_pct_of_core'], '.1f') for x in rows)} "
                     f"| {r['user_s']:.2f} / {r['system_s']:.2f} | {wakes:.2f} |")
    for k, rows in res["rows"].items():
        if k == "ddsperf":
            continue
        lines += ["", f"{k}, per thread (first round):",
                  "| thread | threads | user [s] | system [s] | wake-ups a step |", "|---|---|---|---|---|"]
        r = rows[0]
        for name, t in sorted(r["threads"].items(), key=lambda kv: -(kv[1]["utime_s"] + kv[1]["stime_s"])):
            lines.append(f"| {name} | {t['threads']} | {t['utime_s']:.2f} | {t['stime_s']:.2f} "
                         f"| {(t['vol'] + t['invol']) / (r['wall_s'] * RATE_HZ):.2f} |")
    q = sum(r["cpu_pct_of_core"] for r in res["rows"]["quarter_car"])
    d = sum(r["cpu_pct_of_core"] for r in res["rows"]["ddsperf"])
    if d:
        lines.append(f"\nCPU, quarter_car / ddsperf pub: {q / d:.2f}")
    if "quarter_car_before" in res["rows"]:
        b = sum(r["cpu_pct_of_core"] for r in res["rows"]["quarter_car_before"])
        lines.append(f"CPU, quarter_car / quarter_car_before: {q / b:.2f}")
    for k, st in (res.get("syscalls") or {}).items():
        lines += ["", f"{k}: syscalls per state received (perf trace -s over {res['seconds']} s, "
                  f"{st['received']} states)",
                  "| thread | syscalls a state | top calls a state |", "|---|---|---|"]
        n = max(st["received"], 1)
        for name, v in sorted(st["kinds"].items(), key=lambda kv: -kv[1]["total"]):
            top = sorted(v["calls"].items(), key=lambda kv: -kv[1])[:4]
            lines.append(f"| {name} | {v['total'] / n:.2f} | {', '.join(f'{c} {x / n:.2f}' for c, x in top)} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--before-bin", default="")
    ap.add_argument("--trace", action="store_true", help="also count syscalls per thread with perf trace")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--inner", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.inner:
        qc_peers.emit(inner(a.seconds, a.rounds, a.before_bin, a.trace))
        return
    if shutil.which("ddsperf") is None:
        sys.exit("ddsperf not found: apt-get install cyclonedds-tools")
    cmd = [sys.executable, __file__, "--inner", "--seconds", str(a.seconds), "--rounds", str(a.rounds),
           "--before-bin", a.before_bin] + (["--trace"] if a.trace else [])
    res = qc_peers.run_in_netns(cmd, timeout_s=120 + a.rounds * 3 * (a.seconds + 40) + (a.seconds + 30) * 20,
                                env=qc_peers.peer_env())
    if res.json is None:
        sys.exit("benchmark failed:\n" + res.describe())
    print(report(res.json))
    if a.json:
        print(json.dumps(res.json))


if __name__ == "__main__":
    main()
