#!/usr/bin/env python3
"""How long `quarter-car run --cars N` takes to start, phase by phase, and whether a peer with a
short participant lease that was there before it is lost meanwhile; binaries side by side.

    cd /work/main && source .test-env/env.sh && cargo build --release --locked
    python benches/fleet_start.py [--cars 10,30,100] [--bin PATH ...] [--lease 1.0]
                                  [--runs 1] [--hold 5] [--perf DIR] [--json]

For each run, each N and each binary (the binaries alternate, so that they share the load),
in one loopback-only network namespace: a Cyclone DDS participant with a participant lease of
`--lease` seconds and reliable readers of car 1's and car N's `~/state` starts first; then
the node (`run --cars N`, `RUST_LOG=quarter_car=info,rustdds::discovery=info`). Measured:
- the node's own phases, from its log line "fleet start-up": the DDS participant, every car's
  endpoints (node, topics, writers, readers, service servers: about 50 a car) in all, and
  car 1's, the middle car's and car N's alone (a time that grows with the car's number is
  work per endpoint that grows with the endpoints already made: quadratic in all);
- from the node's start: both Cyclone readers matched (SEDP done for them) and their first
  states;
- how often rustdds declared the peer lost (its lease ran out: "deleting participant proxy")
  and rediscovered it, and the states both readers took in the last second of `--hold`
  seconds after they matched (a reader cut off for good takes none).
`--perf DIR` also samples the node's threads (`perf record`, 199 Hz, from its start until both
readers have held states for `--hold` s) into DIR/perf_<binary>_<N>.data, and the node's log
beside it,, for `perf report -s comm,sym`. (Not gdb:
attaching stops the process, and rustdds's event loop and discovery threads end for good at a
stop, FIELD_NOTES.md.)
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "py"))
sys.path.insert(0, str(REPO / "tests" / "py" / "peers"))

import qc_peers  # noqa: E402

STARTUP_RE = re.compile(
    r"fleet start-up: participant (?P<participant_s>[\d.]+) s, \d+ cars' endpoints "
    r"(?P<endpoints_s>[\d.]+) s \(car 1 (?P<first_ms>[\d.]+) ms, car \d+ (?P<middle_ms>[\d.]+) ms, "
    r"car \d+ (?P<last_ms>[\d.]+) ms\)")


def label(binary: str) -> str:
    """A short name for a binary: its worktree's (`.../lease9/target/release/quarter-car`), else
    its folder's."""
    p = Path(binary)
    return p.parents[2].name if p.parent.name == "release" else p.parent.name


def one_start(binary: str, cars: int, lease_s: float, hold_s: float, stacks: Path | None) -> dict:
    import fleet_lease

    tmp = tempfile.TemporaryDirectory()
    os.environ["CYCLONEDDS_URI"] = fleet_lease.lease_config(lease_s, Path(tmp.name)).as_uri()
    T = qc_peers.cyclone_types()
    dp = qc_peers.cyclone_participant()
    watched = sorted({1, cars})
    readers = {k: qc_peers.cyclone_reader(dp, f"/car{k}/quarter_car/state", T.QuarterCarState,
                                          qc_peers.ros_qos(depth=1000)) for k in watched}
    env = dict(os.environ, RUST_LOG="quarter_car=info,rustdds::discovery=info")
    out: dict = {"binary": binary, "cars": cars, "lease_s": lease_s,
                 "load_before": float(Path("/proc/loadavg").read_text().split()[0])}
    matched_s: dict = {}
    first_s: dict = {}
    late: dict = {k: 0 for k in watched}
    node = qc_peers.NodeProcess("run", "--cars", str(cars), "--json", binary=binary, env=env)
    t0 = time.monotonic()
    with node:
        deadline = t0 + 240.0
        perf = None
        if stacks is not None:
            perf = subprocess.Popen(["perf", "record", "-F", "199", "-g", "-p", str(node.proc.pid),
                                     "-o", str(stacks / f"perf_{label(binary)}_{cars}.data")],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        hold_end = None
        while time.monotonic() < deadline and node.alive():
            now = time.monotonic()
            for k, r in readers.items():
                if k not in matched_s and r.get_matched_publications():
                    matched_s[k] = round(now - t0, 2)
                got = qc_peers.take_samples(r, 4096)
                if got and k not in first_s:
                    first_s[k] = round(now - t0, 2)
                if hold_end is not None and now >= hold_end - 1.0:
                    late[k] += len(got)
            if hold_end is None and len(matched_s) == len(readers):
                hold_end = now + hold_s
            if hold_end is not None and now >= hold_end:
                break
            time.sleep(0.02)
        if perf is not None:
            perf.send_signal(2)
            perf.wait(timeout=60)
        node.grace_s = 30.0
        node.stop()
    err = node.stderr
    if stacks is not None:
        (stacks / f"log_{label(binary)}_{cars}.txt").write_text(err)
    m = STARTUP_RE.search(err)
    out["startup"] = {k: float(v) for k, v in m.groupdict().items()} if m else None
    out["matched_s"] = matched_s
    out["first_state_s"] = first_s
    out["states_in_last_s"] = late
    out["peer_lost"] = err.count("participant cleanup - deleting participant proxy")
    out["peer_rediscovered"] = err.count("Rediscovered participant")
    out["node_rc"] = node.returncode
    out["load_after"] = float(Path("/proc/loadavg").read_text().split()[0])
    return out


def inner(bins: list[str], cars: list[int], lease_s: float, runs: int, hold_s: float,
          stacks: Path | None) -> dict:
    qc_peers.assert_loopback_only()
    results = []
    for run in range(runs):
        for n in cars:
            for b in bins:
                # Each start in a process of its own: one Cyclone participant a start.
                cmd = [sys.executable, __file__, "--one", b, str(n), str(lease_s), str(hold_s)]
                if stacks is not None:
                    cmd += [str(stacks)]
                p = subprocess.run(cmd, capture_output=True, text=True, timeout=400)
                r = qc_peers.last_json_line(p.stdout)
                if r is None:
                    r = {"binary": b, "cars": n, "error": p.stderr[-2000:]}
                r["run"] = run
                results.append(r)
                print(json.dumps(r), file=sys.stderr, flush=True)
    return {"results": results}


def fmt(x, unit: str = " s") -> str:
    return "-" if x is None else f"{x:.2f}{unit}"


def report(res: dict) -> str:
    lines = ["| binary | cars | load | participant | endpoints | car 1 / middle / last | "
             "readers matched | first state | peer lost / rediscovered | states in last s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["results"]:
        if "error" in r:
            lines.append(f"| {label(r['binary'])} | {r['cars']} | failed: {r['error'][-200:]!r} |")
            continue
        s = r["startup"] or {}
        m = r["matched_s"].values()
        f = r["first_state_s"].values()
        lines.append(
            f"| {label(r['binary'])} | {r['cars']} | {r['load_before']:.1f} | {fmt(s.get('participant_s'))} | "
            f"{fmt(s.get('endpoints_s'))} | {s.get('first_ms', 0):.1f} / {s.get('middle_ms', 0):.1f} / "
            f"{s.get('last_ms', 0):.1f} ms | {fmt(max(m) if m else None)} | "
            f"{fmt(max(f) if f else None)} | {r['peer_lost']} / {r['peer_rediscovered']} | "
            f"{' + '.join(str(v) for v in r['states_in_last_s'].values())} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cars", default="10,30,100")
    ap.add_argument("--bin", action="append", help="node binary (repeat to compare; default QC_BIN)")
    ap.add_argument("--lease", type=float, default=1.0, help="the peer's participant lease [s]")
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--hold", type=float, default=5.0,
                    help="seconds the readers take states after both matched")
    ap.add_argument("--perf", type=Path, dest="stacks",
                    help="sample the node's threads with perf into this folder")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--inner", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--one", nargs="+", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.one:
        b, n, lease, hold = a.one[:4]
        stacks = Path(a.one[4]) if len(a.one) > 4 else None
        qc_peers.emit(one_start(b, int(n), float(lease), float(hold), stacks))
        return
    bins = [str(Path(b).resolve()) for b in (a.bin or [str(qc_peers.qc_bin())])]
    cars = [int(c) for c in a.cars.split(",") if c]
    if a.inner:
        qc_peers.emit(inner(bins, cars, a.lease, a.runs, a.hold, a.stacks))
        return
    cmd = [sys.executable, __file__, "--inner", "--cars", a.cars, "--lease", str(a.lease),
           "--runs", str(a.runs), "--hold", str(a.hold)]
    for b in bins:
        cmd += ["--bin", b]
    if a.stacks:
        a.stacks.mkdir(parents=True, exist_ok=True)
        cmd += ["--perf", str(a.stacks.resolve())]
    res = qc_peers.run_in_netns(cmd, timeout_s=60 + a.runs * len(cars) * len(bins) * 420,
                                env=qc_peers.peer_env())
    sys.stderr.write(res.stderr)
    if res.json is None:
        sys.exit("benchmark failed:\n" + res.describe())
    print(report(res.json))
    if a.json:
        print(json.dumps(res.json))


if __name__ == "__main__":
    main()
