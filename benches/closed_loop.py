#!/usr/bin/env python3
"""The closed loop over DDS, for BENCHMARKS.md: a controller answering every state of the node
(`suspension_mode:=active`, skyhook force) on the wall clock; the node's own statistics of the
loop delay (steps from the state answered to the step the command applied to) and of the round
trip (a state's publication -> the node's receipt of its answer), beside the Cyclone-to-Cyclone
echo of benches/loop_network.py in the same run; the rates at which a Cyclone controller holds
a one-step delay; the node's CPU closed and open. Each part in its own loopback-only network
namespace. The same with a controller in C (benches/c/closed_loop_controller.c on Cyclone's C
API, built here with idlc and gcc: Debian's cyclonedds-dev), beside Cyclone's own C round trip
(`ddsperf ping` / `pong`, Debian's cyclonedds-tools) in the same run: the Python controller's own
wake-ups set its tail.

    apt-get install cyclonedds-dev cyclonedds-tools      # the C controller and ddsperf
    cargo build --release && source .test-env/env.sh && python benches/closed_loop.py

Prints Markdown tables.
"""

import argparse
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "py"))

import qc_peers  # noqa: E402


def peer(script, *args, timeout_s=300):
    res = qc_peers.run_peer(script, *map(str, args), timeout_s=timeout_s)
    if res.returncode != 0 or not res.json or not res.json.get("ok"):
        raise SystemExit(res.describe())
    if "report" in res.json and res.json["report"] is None:
        raise SystemExit(f"{script}: the node printed no report at exit (rc "
                         f"{res.json.get('node_rc')}):\n{res.json.get('node_stderr')}")
    return res.json


C_DIR = qc_peers.REPO_ROOT / "benches" / "c"


def build_c_controller() -> Path:
    """benches/c/closed_loop_controller.c built into target/bench-c/ (idlc for the types)."""
    if not Path("/usr/include/dds/dds.h").exists() or shutil.which("idlc") is None:
        raise SystemExit("the C controller needs Cyclone's C headers and idlc: "
                         "apt-get install cyclonedds-dev")
    out = qc_peers.REPO_ROOT / "target" / "bench-c"
    out.mkdir(parents=True, exist_ok=True)
    subprocess.run(["idlc", "-l", "c", str(C_DIR / "quarter_car.idl")], cwd=out, check=True)
    exe = out / "closed_loop_controller"
    subprocess.run(["gcc", "-O2", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                    str(C_DIR / "closed_loop_controller.c"), str(out / "quarter_car.c"),
                    f"-I{out}", "-lddsc"], check=True)
    return exe


def ddsperf_round_trip(seconds: int) -> str:
    """Cyclone's C ping/pong at 1 kHz in a namespace of its own: the last second's
    "50% / 99% / max" of its round trip [ms]."""
    if shutil.which("ddsperf") is None:
        raise SystemExit("ddsperf missing: apt-get install cyclonedds-tools")
    script = (f"ddsperf -D {seconds + 1} pong >/dev/null 2>&1 & "
              f"ddsperf -D {seconds} ping 1000Hz; wait")
    res = qc_peers.run_in_netns(["bash", "-c", script], timeout_s=seconds + 60)
    lines = [m for m in re.finditer(r"50% ([\d.]+)us 90% [\d.]+us 99% ([\d.]+)us "
                                    r"max ([\d.]+)us", res.stdout)]
    if not lines:
        raise SystemExit(res.describe())
    p50, p99, mx = (float(v) / 1000 for v in lines[-1].groups())
    return f"{p50:.3f} / {p99:.3f} / {mx:.3f}"


def node_args(rate_hz):
    return ["run", "--json", "--rate", str(rate_hz), "--ros-args", "-p", "suspension_mode:=active"]


def row(name, rate_hz, rep, states, gaps, cpu=None):
    measured = (rep["command_delay_one_step"] + rep["command_delay_two_steps"]
                + rep["command_delay_more_steps"])
    frac = lambda k: 100.0 * rep[k] / measured if measured else 0.0  # noqa: E731
    cpu_s = f" {cpu:.0f} |" if cpu is not None else " |"
    print(f"| {name} | {rate_hz} | {states} | {gaps} | {rep['commands_received']} "
          f"| {rep['commands_applied']} | {rep['commands_superseded']} "
          f"| {rep['commands_never_applied']} | {frac('command_delay_one_step'):.1f} "
          f"| {frac('command_delay_two_steps'):.1f} | {frac('command_delay_more_steps'):.1f} "
          f"| {rep['command_round_trip_p50_us'] / 1000:.3f} "
          f"/ {rep['command_round_trip_p99_us'] / 1000:.3f} "
          f"/ {rep['command_round_trip_max_us'] / 1000:.3f} |{cpu_s}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0, help="seconds per run")
    ap.add_argument("--rates", default="1000,2000,5000", help="Cyclone controller's rates [Hz]")
    a = ap.parse_args()
    print(f"node binary: {qc_peers.qc_bin()}\n")
    echo = peer("peers/node_latency.py", 3000, 2)["cyclone_echo"]
    c_controller = build_c_controller()
    print("| Cyclone -> Cyclone echo, no quarter-car in it | round trip p50 / p99 / max [ms] |")
    print("|---|---|")
    print(f"| Python both ends (3000 at 500 Hz) | {echo['p50_ms']:.3f} / {echo['p99_ms']:.3f} "
          f"/ {echo['max_ms']:.3f} |")
    print(f"| C both ends (ddsperf ping 1000Hz / pong: the last second of 5) "
          f"| {ddsperf_round_trip(5)} |\n")

    print("| controller | rate [Hz] | states | gaps | commands | applied | superseded "
          "| never applied | delay 1 step [%] | 2 steps [%] | more [%] "
          "| round trip p50 / p99 / max [ms] | node CPU [% of a core] |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|")
    for rate in [int(r) for r in a.rates.split(",")]:
        r = peer("peers/closed_loop_cyclone.py", a.seconds, *node_args(rate))
        row("Cyclone (Python)", rate, r["report"], r["states"], r["step_gaps"],
            r["node_cpu_percent"])
        r = peer(C_DIR / "closed_loop_c_peer.py", c_controller, a.seconds, *node_args(rate))
        row("Cyclone (C)", rate, r["report"], r["states"], r["step_gaps"],
            r["node_cpu_percent"])
    r = peer("peers/closed_loop_cyclone.py", a.seconds, "--open", *node_args(1000))
    print(f"| none (open loop, Cyclone reader) | 1000 | {r['states']} | {r['step_gaps']} | - | - | - "
          f"| - | - | - | - | - | {r['node_cpu_percent']:.0f} |")
    n = int(a.seconds * 1000)
    r = peer("peers/run_example.py", json.dumps(node_args(1000)),
             str(qc_peers.REPO_ROOT / "examples" / "closed_loop.py"), "--law", "skyhook",
             "--states", n, "--json")
    row("rclpy (examples/closed_loop.py)", 1000, r["node_report"], r["result"]["states"],
        r["result"]["step_gaps"])


if __name__ == "__main__":
    main()
