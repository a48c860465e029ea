"""A test harness that runs the paper's section 4.3 damping cases (10 to 200 % of critical)
against ONE running node through the ROS 2 simulation_interfaces standard, instead of
restarting the node per case: for each case it sets `suspension_damping`, resets the
simulation (the car at rest, the sine road and the time back at 0), takes exactly N steps
with StepSimulation, fits the gain of y2 against the road at 1 Hz from the states it got,
and prints it beside the closed form.

    quarter-car run --paused --clock fast            # in one shell
    python examples/sim_control_harness.py           # in another

Needs rclpy, the quarter_car_msgs and simulation_interfaces packages (docs/ros2.md) and numpy.
"""

import argparse
import json
import math
import sys
import threading
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy

from quarter_car_msgs.msg import QuarterCarState
from simulation_interfaces.msg import Result
from simulation_interfaces.srv import GetSimulationState, ResetSimulation, StepSimulation

sys.path.insert(0, str(Path(__file__).resolve().parent))
from quarter_car_theory import fit_sine, sprung_response  # noqa: E402

DAMPING_RATIOS = [0.1, 0.2, 0.4, 1.0, 2.0]  # the paper's 4.3 cases
SUSPENSION = ["sprung_mass", "unsprung_mass", "suspension_stiffness", "suspension_damping",
              "tire_stiffness"]


def wait(fut, what: str, timeout_s: float = 60.0):
    deadline = time.monotonic() + timeout_s
    while not fut.done():
        if time.monotonic() > deadline:
            raise SystemExit(f"no reply to {what} in {timeout_s} s")
        time.sleep(0.005)
    return fut.result()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--node", default="/quarter_car", help="the node's name")
    ap.add_argument("--settle", type=float, default=20.0, help="time before measuring [s]")
    ap.add_argument("--measure", type=float, default=5.0, help="measuring time [s]")
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    args = ap.parse_args()

    rclpy.init()
    node = rclpy.create_node("sim_control_harness")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    rows = []
    try:
        params = AsyncParameterClient(node, args.node)
        reset = node.create_client(ResetSimulation, f"{args.node}/reset_simulation")
        step = node.create_client(StepSimulation, f"{args.node}/step_simulation")
        get_state = node.create_client(GetSimulationState, f"{args.node}/get_simulation_state")
        for c in (reset, step, get_state):
            if not c.wait_for_service(timeout_sec=15.0):
                raise SystemExit(f"{args.node} offers no {c.srv_name}: is it running?")
        if not params.wait_for_services(timeout_sec=15.0):
            raise SystemExit(f"{args.node} has no parameter services")
        values = wait(params.get_parameters(SUSPENSION + ["road_amplitude", "road_frequency"]),
                      "get_parameters").values
        p = {k: v.double_value for k, v in zip(SUSPENSION, values)}
        f_hz = values[-1].double_value
        rate_hz = 1000.0

        lock = threading.Lock()
        states = []

        def on_state(m: QuarterCarState) -> None:
            with lock:
                states.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                               m.road_displacement, m.sprung_displacement))

        node.create_subscription(QuarterCarState, f"{args.node}/state", on_state,
                                 QoSProfile(depth=100000, reliability=ReliabilityPolicy.RELIABLE))
        while node.count_publishers(f"{args.node}/state") == 0:
            time.sleep(0.05)
        time.sleep(0.5)  # the node's writer matches our reader
        n_steps = round((args.settle + args.measure) * rate_hz)
        critical = 2.0 * math.sqrt(p["suspension_stiffness"] * p["sprung_mass"])
        for zeta in DAMPING_RATIOS:
            c = zeta * critical
            res = wait(params.set_parameters([Parameter("suspension_damping", value=c)]),
                       "set_parameters")
            if not res.results[0].successful:
                raise SystemExit(f"suspension_damping not set: {res.results[0].reason}")
            r = wait(reset.call_async(ResetSimulation.Request(
                scope=ResetSimulation.Request.SCOPE_DEFAULT)), "reset_simulation")
            if r.result.result != Result.RESULT_OK:
                raise SystemExit(f"reset refused: {r.result.error_message}")
            with lock:
                states.clear()
            r = wait(step.call_async(StepSimulation.Request(steps=n_steps)), "step_simulation")
            if r.result.result != Result.RESULT_OK:
                raise SystemExit(f"step refused: {r.result.error_message}")
            deadline = time.monotonic() + 60.0
            while time.monotonic() < deadline:
                with lock:
                    if len(states) >= n_steps:
                        break
                time.sleep(0.01)
            with lock:
                got = list(states)
            window = [s for s in got if s[0] > args.settle + 1e-9]
            ts = [s[0] for s in window]
            road = fit_sine(ts, [s[1] for s in window], f_hz)
            y2 = fit_sine(ts, [s[2] for s in window], f_hz)
            h = sprung_response(f_hz, p["sprung_mass"], p["unsprung_mass"],
                                p["suspension_stiffness"], c, p["tire_stiffness"])
            rows.append({"damping_ratio": zeta, "suspension_damping_n_s_per_m": c,
                         "states": len(got), "gain_m_per_m": abs(y2 / road),
                         "theory_gain_m_per_m": abs(h)})
            if not args.json:
                row = rows[-1]
                print(f"damping {zeta * 100:5.0f} %  C {c:9.3f} N s/m  gain at {f_hz:g} Hz "
                      f"{row['gain_m_per_m']:.6f} (theory {row['theory_gain_m_per_m']:.6f})  "
                      f"{len(got)} states", flush=True)
    finally:
        executor.shutdown(timeout_sec=1.0)
        spin.join(timeout=5.0)
        node.destroy_node()
        rclpy.shutdown()
    if args.json:
        print(json.dumps({"node": args.node, "frequency_hz": f_hz, "cases": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
