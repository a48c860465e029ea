#!/usr/bin/env python3
"""CPU per car of `quarter-car run --cars N` (one process, one DDS participant, one loop thread)
at 1 kHz for N = 10 and 100, beside one single-car node (`quarter-car run`), in the same run;
and whether every state reaches a subscriber, counted by two kinds of subscriber side by side.

    cd /work/main && source .test-env/env.sh
    cargo build --release --locked
    python benches/fleet.py [--seconds 10] [--cars 10,100] [--subscribers rclpy,cyclone]
                            [--depth 1000] [--capture DIR] [--json]

For each configuration, one after the other in one loopback-only network namespace: the node
starts; subscribers take `~/state` of a sample of cars (the first, the middle and the last), one
process per car and kind: `rclpy` (rmw_fastrtps_cpp) and `cyclone` (Cyclone DDS's reader), both
reliable, keep-last `--depth` (1000). Once each of them gets states, CPU (user and system time of every
thread, from /proc/PID/task/*/stat) is measured over `--seconds`; then SIGINT, and the statistics
at exit (`--json`, one document per car) give every car's steps, published states, dropped
samples (output_drops, publish_errors) and overruns. Each subscriber counts the gaps in the steps
it received, the steps missing in them, and the samples its DDS reader reports lost (rclpy's
message_lost event, Cyclone's sample-lost status). The namespace's UDP counters and each process's
sockets' drops (/proc/net/udp) say whether datagrams were dropped for a full receive buffer;
`--capture` also records the traffic (tcpdump) and counts the node's GAPs and the readers' ACKNACK
requests (tshark). Every state of every car is published (no --publish-rate).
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
from typing import Callable

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "py"))
sys.path.insert(0, str(REPO / "benches"))

import qc_peers  # noqa: E402
from node_cpu import measure  # noqa: E402

RATE_HZ = 1000
# The subscribers' reader history (keep-last; `--depth`): a subscriber that falls further behind
# than this loses the oldest states from its own history, a gap the node did not cause.
SUB_DEPTH = 1000


def _gap_counter() -> tuple[dict, threading.Lock, Callable[[int], None]]:
    """What a subscriber counts, and the function that counts one received step."""
    got = {"received": 0, "gaps": 0, "missing": 0, "dds_lost": 0, "last": None, "first_at": None,
           "matched_at": None}
    lock = threading.Lock()

    def on_step(step: int) -> None:
        with lock:
            if got["last"] is not None and step != got["last"] + 1:
                got["gaps"] += 1
                got["missing"] += max(0, step - got["last"] - 1)
            got["last"] = step
            got["received"] += 1
            if got["first_at"] is None:
                got["first_at"] = time.time()

    return got, lock, on_step


def _write_loop(got: dict, lock: threading.Lock, out_file: str, refresh=None) -> None:
    tmp = out_file + ".tmp"
    while True:
        if refresh is not None:
            refresh()
        with lock:
            Path(tmp).write_text(json.dumps(got))
        os.replace(tmp, out_file)
        time.sleep(0.2)


def subscribe(kind: str, topic: str, out_file: str, depth: int) -> None:
    """A subscriber process: takes `topic`'s states, and every 0.2 s writes what it took
    (count, gaps and missing steps, samples its DDS reader reports lost, when the first came)
    to `out_file`. `kind`: `rclpy` (rmw_fastrtps_cpp, keep-last `depth`), `cyclone` (Cyclone
    DDS's reader, keep-last `depth`, taken on a thread of its own)."""
    got, lock, on_step = _gap_counter()
    if kind == "cyclone":
        T = qc_peers.cyclone_types()
        dp = qc_peers.cyclone_participant()
        reader = qc_peers.cyclone_reader(dp, topic, T.QuarterCarState, qc_peers.ros_qos(depth))

        def on_samples(samples, _arrival_ns) -> None:
            for m in samples:
                on_step(m.step)

        def refresh() -> None:
            lost = reader.get_sample_lost_status().total_count
            matched = reader.get_subscription_matched_status().current_count > 0
            with lock:
                got["dds_lost"] = lost
                if matched and got["matched_at"] is None:
                    got["matched_at"] = time.time()

        with qc_peers.TakeThread(reader, on_samples):
            _write_loop(got, lock, out_file, refresh)
        return
    from quarter_car_msgs.msg import QuarterCarState
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    def on_lost(status) -> None:
        with lock:
            got["dds_lost"] = status.total_count

    def on_matched(status) -> None:
        with lock:
            if status.current_count > 0 and got["matched_at"] is None:
                got["matched_at"] = time.time()

    with qc_peers.rclpy_node(f"qc_fleet_sub_{os.getpid()}") as n:
        n.create_subscription(QuarterCarState, topic, lambda m: on_step(m.step),
                              QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE),
                              event_callbacks=SubscriptionEventCallbacks(message_lost=on_lost,
                                                                       matched=on_matched))
        _write_loop(got, lock, out_file)


def udp_counters() -> dict:
    """The namespace's UDP counters (/proc/net/snmp): datagrams dropped for a full receive or
    send buffer, across every socket of the namespace."""
    lines = [l.split() for l in Path("/proc/net/snmp").read_text().splitlines() if l.startswith("Udp:")]
    row = dict(zip(lines[0][1:], map(int, lines[1][1:])))
    return {k: row.get(k, 0) for k in ("InDatagrams", "InErrors", "RcvbufErrors", "SndbufErrors")}


def socket_drops(pids: dict) -> dict:
    """Datagrams each process's UDP sockets dropped (their receive buffer was full), from the
    `drops` column of /proc/net/udp, by owner (`pids`: name -> pid)."""
    inode_owner = {}
    for name, pid in pids.items():
        try:
            for fd in Path(f"/proc/{pid}/fd").iterdir():
                try:
                    t = os.readlink(fd)
                except OSError:
                    continue
                if t.startswith("socket:["):
                    inode_owner[t[8:-1]] = name
        except OSError:
            continue
    out = {name: 0 for name in pids}
    for l in Path("/proc/net/udp").read_text().splitlines()[1:]:
        f = l.split()
        if f[9] in inode_owner:
            out[inode_owner[f[9]]] += int(f[12])
    return out


def read_sub(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {"received": 0, "gaps": 0, "missing": 0, "dds_lost": 0, "first_at": None,
                "matched_at": None}


# RTPS vendor ids (the header of every datagram).
VENDORS = {"0x0112": "rustdds", "0x010f": "fastdds", "0x0110": "cyclone"}


def rtps_submessages(pcap: Path) -> dict:
    """RTPS submessages in a capture, by sender (the datagram's vendor id: the node is rustdds,
    rclpy Fast DDS) and kind (tshark's RTPS dissector). GAPs are what a writer sends for samples
    it no longer has (or will not send); datagrams with an ACKNACK whose bitmap is not empty are a
    reader asking for samples it missed. The capture keeps 512 bytes of each datagram: what lies
    past them (in a datagram of several samples) is not counted."""
    kinds = {"0x08": "gap", "0x06": "acknack", "0x07": "heartbeat", "0x15": "data"}

    def tshark(*args: str) -> list[str]:
        return subprocess.run(["tshark", "-r", str(pcap), *args], capture_output=True, text=True,
                              check=True).stdout.splitlines()

    counts = {v: {k: 0 for k in [*kinds.values(), "datagrams_with_acknack_requesting"]}
              for v in VENDORS.values()}
    for line in tshark("-T", "fields", "-e", "rtps.vendorId", "-e", "rtps.sm.id"):
        vendor, _, ids = line.partition("\t")
        c = counts.get(VENDORS.get(vendor.split(",")[0]))
        if c is None:
            continue
        for i in ids.split(","):
            if i in kinds:
                c[kinds[i]] += 1
    for line in tshark("-Y", "rtps.sm.id == 0x06 && rtps.bitmap.num_bits > 0", "-T", "fields",
                       "-e", "rtps.vendorId"):
        c = counts.get(VENDORS.get(line.split(",")[0]))
        if c is not None:
            c["datagrams_with_acknack_requesting"] += 1
    return counts


def run_config(cars: int, seconds: float, tmp: Path, kinds: list[str], depth: int,
               capture: Path | None = None) -> dict:
    if cars == 1:
        args, names = ["run", "--json"], ["/quarter_car"]
    else:
        args = ["run", "--cars", str(cars), "--json"]
        names = [f"/car{k}/quarter_car" for k in sorted({1, (cars + 1) // 2, cars})]
    subs_of = {kind: [(name, tmp / f"sub_{cars}_{kind}_{i}.json") for i, name in enumerate(names)]
               for kind in kinds}
    files = [f for kind in kinds for _, f in subs_of[kind]]
    out: dict = {"cars": cars, "subscribed": names, "kinds": kinds}
    udp0 = udp_counters()
    dump = None
    if capture is not None:
        pcap = capture / f"fleet_{cars}.pcap"
        dump = subprocess.Popen(["tcpdump", "-i", "lo", "-s", "512", "-B", "65536", "-U", "-w", str(pcap),
                                 "udp"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = out["t0"] = time.time()  # the subscribers' matched_at and first_at count from here
    # One subscriber process per sampled car and kind (one rclpy process takes some 3000 states
    # a second at most here: more would be the subscriber's limit, not the node's).
    subs = {(kind, name): subprocess.Popen(
                [sys.executable, __file__, "--subscribe", kind, f"{name}/state", str(f), str(depth)],
                stdin=subprocess.DEVNULL)
            for kind in kinds for name, f in subs_of[kind]}
    try:
        with qc_peers.NodeProcess(*args) as node:
            ok = qc_peers.wait_until(
                lambda: all(read_sub(f)["received"] > 200 for f in files), 180.0, period_s=0.2)
            firsts = [read_sub(f)["first_at"] for f in files]
            out["all_subscribers_receiving_s"] = (max(firsts) - t0) if ok else None
            matched = [read_sub(f)["matched_at"] for f in files]
            out["all_subscribers_matched_s"] = (max(matched) - t0) if ok and all(matched) else None
            counts = lambda: sum(read_sub(f)["received"] for f in files)  # noqa: E731
            before = {kind: [read_sub(f) for _, f in subs_of[kind]] for kind in kinds}
            res = measure(node.proc.pid, seconds, counts)
            out.update({k: res[k] for k in ("wall_s", "user_s", "system_s", "cpu_pct_of_core",
                                             "received")})
            out["by_kind"] = {}
            for kind in kinds:
                after = [read_sub(f) for _, f in subs_of[kind]]
                out["by_kind"][kind] = {
                    "gaps_while_measured": sum(x["gaps"] - y["gaps"] for x, y in zip(after, before[kind])),
                    "missing_while_measured": sum(x["missing"] - y["missing"]
                                                  for x, y in zip(after, before[kind])),
                }
            out["threads"] = len(res["threads"])
            out["per_thread_cpu_s"] = {k: round(v["utime_s"] + v["stime_s"], 2)
                                       for k, v in res["threads"].items()
                                       if v["utime_s"] + v["stime_s"] >= 0.05}
            out["alive"] = node.alive()
            owners = {"node": node.proc.pid}
            owners.update({f"{kind} {name}": p.pid for (kind, name), p in subs.items()})
            out["socket_drops"] = socket_drops(owners)
            node.grace_s = 30.0
            t_stop = time.time()
            node.stop()
            out["rc"] = node.returncode
            reports = [json.loads(line) for line in node.stdout.splitlines() if line.startswith("{")]
    finally:
        for p in subs.values():
            p.terminate()
            p.wait(timeout=10)
        if dump is not None:
            dump.terminate()
            dump.wait(timeout=30)
    if dump is not None:
        out["rtps"] = rtps_submessages(pcap)
    udp1 = udp_counters()
    out["udp"] = {k: udp1[k] - udp0[k] for k in udp1}
    for kind in kinds:
        final = {name: read_sub(f) for name, f in subs_of[kind]}
        out["by_kind"][kind].update({
            "gaps_total": sum(x["gaps"] for x in final.values()),
            "missing_total": sum(x["missing"] for x in final.values()),
            "dds_lost": sum(x["dds_lost"] for x in final.values()),
            "received": sum(x["received"] for x in final.values()),
            "per_car": final,
        })
    out["reports"] = len(reports)
    for key in ("steps", "published", "output_drops", "publish_errors", "overruns", "missed_ticks"):
        out[key] = sum(int(r.get(key, 0) or 0) for r in reports)
    run_s = max((r.get("wall_time_s", 0) or 0 for r in reports), default=0)
    out["run_s"] = run_s
    # From the node's start to its cars stepping: the node's own start-up (creating every car's
    # DDS entities), before any discovery by a subscriber can complete.
    out["node_startup_s"] = (t_stop - t0) - run_s if run_s else None
    out["published_per_s"] = out["published"] / run_s if run_s else 0
    out["cpu_pct_per_car"] = out["cpu_pct_of_core"] / cars
    return out


def inner(seconds: float, cars: list[int], kinds: list[str], depth: int,
          capture: Path | None) -> dict:
    qc_peers.assert_loopback_only()
    load = Path("/proc/loadavg").read_text().split()[:3]
    with tempfile.TemporaryDirectory() as d:
        runs = [run_config(n, seconds, Path(d), kinds, depth, capture) for n in [1] + cars]
    return {"seconds": seconds, "depth": depth, "load_before": load,
            "load_after": Path("/proc/loadavg").read_text().split()[:3], "runs": runs}


def fmt_s(x) -> str:
    return "-" if x is None else f"{x:.1f} s"


def report(res: dict) -> str:
    kinds = res["runs"][0]["kinds"]
    lines = [f"load average before {' '.join(res['load_before'])}, after {' '.join(res['load_after'])}; "
             f"{res['seconds']} s each at {RATE_HZ} Hz; subscribers keep-last {res['depth']}", "",
             "| node | % of a core | % per car | steps | published (per s) | dropped | overruns | "
             + " | ".join(f"{k}: gaps (measured / all), missing, DDS lost" for k in kinds)
             + " | UDP receive-buffer drops (node / subscribers) | node started, matched, receiving in |",
             "|---|---|---|---|---|---|---|" + "---|" * len(kinds) + "---|---|"]
    single = res["runs"][0]["cpu_pct_per_car"]
    for r in res["runs"]:
        name = "run (single node)" if r["cars"] == 1 else f"run --cars {r['cars']}"
        up = r["all_subscribers_receiving_s"]
        node_drops = r["socket_drops"].get("node", 0)
        sub_drops = sum(v for k, v in r["socket_drops"].items() if k != "node")
        per_kind = " | ".join(
            f"{b['gaps_while_measured']} / {b['gaps_total']}, {b['missing_total']}, {b['dds_lost']}"
            for b in (r["by_kind"][k] for k in kinds))
        lines.append(
            f"| {name} | {r['cpu_pct_of_core']:.1f} | {r['cpu_pct_per_car']:.2f} "
            f"({r['cpu_pct_per_car'] / single:.2f} x single) | {r['steps']} | {r['published']} "
            f"({r['published_per_s']:.0f}) | {r['output_drops'] + r['publish_errors']} | {r['overruns']} | "
            f"{per_kind} | {node_drops} / {sub_drops} | "
            f"{fmt_s(r['node_startup_s'])}, {fmt_s(r['all_subscribers_matched_s'])}, {fmt_s(up)} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--cars", default="10,100")
    ap.add_argument("--subscribers", default="rclpy,cyclone",
                    help="subscriber kinds on each sampled car, each a process: rclpy, cyclone")
    ap.add_argument("--depth", type=int, default=SUB_DEPTH,
                    help="the subscribers' keep-last depth")
    ap.add_argument("--capture", type=Path,
                    help="capture each configuration's traffic (tcpdump) into this folder and count "
                         "its RTPS GAPs and ACKNACK requests (tshark)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--inner", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--subscribe", nargs=4, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.subscribe:
        kind, topic, out_file, depth = a.subscribe
        subscribe(kind, topic, out_file, int(depth))
        return
    cars = [int(c) for c in a.cars.split(",") if c]
    kinds = [k for k in a.subscribers.split(",") if k]
    if not kinds or any(k not in ("rclpy", "cyclone") for k in kinds):
        sys.exit(f"--subscribers {a.subscribers!r}: name rclpy and/or cyclone, comma-separated")
    if a.inner:
        qc_peers.emit(inner(a.seconds, cars, kinds, a.depth, a.capture))
        return
    cmd = [sys.executable, __file__, "--inner", "--seconds", str(a.seconds), "--cars", a.cars,
           "--subscribers", a.subscribers, "--depth", str(a.depth)] + (["--capture", str(a.capture.resolve())] if a.capture else [])
    res = qc_peers.run_in_netns(cmd, timeout_s=60 + (len(cars) + 1) * (a.seconds + 260),
                                env=qc_peers.peer_env())
    if res.json is None:
        sys.exit("benchmark failed:\n" + res.describe())
    print(report(res.json))
    if a.json:
        print(json.dumps(res.json))


if __name__ == "__main__":
    main()
