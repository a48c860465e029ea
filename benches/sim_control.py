#!/usr/bin/env python3
"""Simulation control round trips from rclpy (issue 14), beside rclpy's own parameter service.

    source .test-env/env.sh
    cargo build --release
    python benches/sim_control.py [--calls 200] [--json]

Starts `quarter-car run --paused` (wall clock, 1 kHz) and, in the same run, times from
`call_async` to the reply over `--calls` calls each (one client each, made before): a
StepSimulation of 1 step, of 1000 steps, and rclpy's GetParameters of one parameter served by
an rclpy node in the same process's graph (the ROS 2 baseline for one service round trip). No
subscriber reads `~/state` here, so the numbers are the node's, not a Python reader's. Then a
SimulateSteps goal of 20000 steps: feedback messages per second and per step. Everything runs
in one loopback-only network namespace (the script re-executes itself through `unshare -n`).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "py"))

import qc_peers  # noqa: E402


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def timed(fut_fn, n: int) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fut = fut_fn()
        if qc_peers.wait_until(fut.done, 30.0, period_s=0.0002) is None:
            raise SystemExit("no reply in 30 s")
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def bench(calls: int) -> dict:
    from rcl_interfaces.srv import GetParameters
    from rclpy.action import ActionClient
    from simulation_interfaces.action import SimulateSteps
    from simulation_interfaces.srv import StepSimulation

    res: dict = {}
    with qc_peers.rclpy_node("qc_bench_sim") as n:
        n.declare_parameter("x", 1.0)
        with qc_peers.NodeProcess("run", "--paused"):
            step = n.create_client(StepSimulation, "/quarter_car/step_simulation")
            param = n.create_client(GetParameters, "/qc_bench_sim/get_parameters")
            for c in (step, param):
                if not c.wait_for_service(timeout_sec=20.0):
                    raise SystemExit(f"no service {c.srv_name}")
            # a first call each, so discovery is done
            timed(lambda: step.call_async(StepSimulation.Request(steps=1)), 3)
            timed(lambda: param.call_async(GetParameters.Request(names=["x"])), 3)
            for label, fn in [
                ("step_1", lambda: step.call_async(StepSimulation.Request(steps=1))),
                ("step_1000", lambda: step.call_async(StepSimulation.Request(steps=1000))),
                ("rclpy_get_parameters", lambda: param.call_async(
                    GetParameters.Request(names=["x"]))),
            ]:
                ms = timed(fn, calls)
                res[label] = {"calls": calls, "p50_ms": statistics.median(ms),
                              "p99_ms": pct(ms, 0.99), "max_ms": max(ms)}
            action = ActionClient(n, SimulateSteps, "/quarter_car/simulate_steps")
            action.wait_for_server(timeout_sec=20.0)
            feedback = []
            t0 = time.perf_counter()
            fut = action.send_goal_async(SimulateSteps.Goal(steps=20000),
                                         feedback_callback=lambda f: feedback.append(
                                             (time.perf_counter(), f.feedback.completed_steps)))
            qc_peers.wait_until(fut.done, 30.0)
            r = fut.result().get_result_async()
            qc_peers.wait_until(r.done, 60.0)
            dt = time.perf_counter() - t0
            res["simulate_steps_20000"] = {
                "s": dt, "feedback_messages": len(feedback),
                "feedback_per_s": len(feedback) / dt,
                "steps_per_feedback": 20000 / max(1, len(feedback)),
            }
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if os.environ.get("QC_IN_NETNS") != "1":
        env = qc_peers.peer_env({"QC_IN_NETNS": "1"})
        cmd = [sys.executable, __file__, "--calls", str(args.calls)] + (["--json"] if args.json else [])
        return subprocess.run(["unshare", "-n", "bash", "-c", 'ip link set lo up && exec "$@"', "_",
                               *cmd], env=env).returncode
    qc_peers.assert_loopback_only()
    res = bench(args.calls)
    if args.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(k, " ".join(f"{a}={b:.3f}" if isinstance(b, float) else f"{a}={b}"
                             for a, b in v.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
