#!/usr/bin/env python3
"""Drive the quarter-car node through a stepped-sine sweep on `road_profile` and measure the
sprung-mass gain at each frequency, beside the closed-form gain of the node's parameters.

Start the node, then this script (both with the same ROS_DOMAIN_ID):

    quarter-car run
    python3 examples/stepped_sine_sweep.py --frequencies 0.5,1,2,5,9 --settle 4 --measure 2

What it does, with nothing but rclpy:
1. reads the node's suspension parameters (GetParameters, as `ros2 param get` does);
2. switches the node's road to `topic` (SetParameters, as `ros2 param set` does);
3. for each frequency, publishes r(t) = A sin(2 pi f t) on `<node>/road_profile` at
   `--publish-rate` Hz, each sample stamped (ROS clock) with the time it applies at and sent
   `--lead` s ahead of it, waits `--settle` s for the transient to die out, then collects
   `<node>/state` for `--measure` s (at least two cycles) and fits a sine at f to the road
   the node used and to y2: the ratio is the gain and phase;
4. sets `road_source` back to what it was, prints a table (or `--json`, `--csv FILE`).
"""

import argparse
import json
import math
import sys
import threading
import time
from pathlib import Path

import rclpy
from builtin_interfaces.msg import Time
from quarter_car_msgs.msg import QuarterCarState, RoadProfile
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from quarter_car_theory import fit_sine, sprung_response  # noqa: E402

SUSPENSION = ["sprung_mass", "unsprung_mass", "suspension_stiffness", "suspension_damping",
              "tire_stiffness"]


def call(request, timeout_s=3.0, attempts=5):
    """Send a service request (`request()` returns its future) and wait for the reply; send
    it again if none comes: a request sent before the service has matched us is lost."""
    for _ in range(attempts):
        future = request()
        deadline = time.monotonic() + timeout_s
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        if future.done() and future.result() is not None:
            return future.result()
    raise TimeoutError("no reply from the node")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--node", default="/quarter_car", help="the node's full name")
    ap.add_argument("--frequencies", default="0.5,1,1.5,2,3,5,9,12",
                    help="road frequencies [Hz], comma-separated")
    ap.add_argument("--amplitude", type=float, default=0.02, help="road amplitude [m]")
    ap.add_argument("--settle", type=float, default=6.0, help="time before measuring [s]")
    ap.add_argument("--measure", type=float, default=2.0,
                    help="measuring time [s] (at least two cycles are taken)")
    ap.add_argument("--publish-rate", type=float, default=500.0, help="road samples per second")
    ap.add_argument("--lead", type=float, default=0.05,
                    help="how long before its time each sample is sent [s] (the node takes up "
                         "to road_topic_max_lead, 1 s by default)")
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    ap.add_argument("--csv", type=Path, help="also write the table to this CSV file")
    args = ap.parse_args()
    freqs = [float(f) for f in args.frequencies.split(",")]

    rclpy.init()
    node = rclpy.create_node("stepped_sine_sweep")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    rows = []
    try:
        params = AsyncParameterClient(node, args.node)
        if not params.wait_for_services(timeout_sec=15.0):
            raise SystemExit(f"{args.node} is not running (no parameter services)")
        values = call(lambda: params.get_parameters(SUSPENSION + ["road_source"])).values
        p = {k: v.double_value for k, v in zip(SUSPENSION, values)}
        old_road = values[-1].string_value
        res = call(lambda: params.set_parameters([Parameter("road_source", value="topic")]))
        if not res.results[0].successful:
            raise SystemExit(f"road_source not set: {res.results[0].reason}")

        lock = threading.Lock()
        window = {"t0": math.inf, "t1": -math.inf, "samples": []}

        def on_state(m: QuarterCarState) -> None:
            t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            with lock:
                if window["t0"] <= t <= window["t1"]:
                    window["samples"].append((t, m.road_displacement, m.sprung_displacement))

        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(QuarterCarState, f"{args.node}/state", on_state, qos)
        road = node.create_publisher(RoadProfile, f"{args.node}/road_profile", 10)
        while road.get_subscription_count() == 0:
            time.sleep(0.05)

        # Samples on a fixed grid of stamps, each sent `--lead` s before its time: the node
        # always holds the sample it needs, however late this script wakes up.
        phase = 0.0
        period_ns = round(1e9 / args.publish_rate)
        lead_ns = round(args.lead * 1e9)
        stamp_ns = node.get_clock().now().nanoseconds + lead_ns
        for f in freqs:
            measure = max(args.measure, 2.0 / f)
            start = stamp_ns * 1e-9
            with lock:
                window.update(t0=start + args.settle, t1=start + args.settle + measure, samples=[])
            end_ns = stamp_ns + round((args.settle + measure) * 1e9)
            late = 0  # samples sent after their own time: the node had to do without them
            while stamp_ns <= end_ns:
                wait_s = (stamp_ns - lead_ns - node.get_clock().now().nanoseconds) * 1e-9
                if wait_s > 0:
                    time.sleep(wait_s)
                late += wait_s < -args.lead
                msg = RoadProfile()
                msg.header.stamp = Time(sec=stamp_ns // 1_000_000_000,
                                        nanosec=stamp_ns % 1_000_000_000)
                msg.displacement = args.amplitude * math.sin(phase)
                road.publish(msg)
                phase = (phase + 2 * math.pi * f * period_ns * 1e-9) % (2 * math.pi)
                stamp_ns += period_ns
            time.sleep(args.lead + 0.05)  # the last states of the window
            with lock:
                samples = list(window["samples"])
            ts = [s[0] for s in samples]
            r = fit_sine(ts, [s[1] for s in samples], f)
            y2 = fit_sine(ts, [s[2] for s in samples], f)
            h = sprung_response(f, p["sprung_mass"], p["unsprung_mass"],
                                p["suspension_stiffness"], p["suspension_damping"],
                                p["tire_stiffness"])
            rows.append({
                "frequency_hz": f,
                "samples": len(samples),
                "late_road_samples": late,
                "road_amplitude_m": abs(r),
                "gain_m_per_m": abs(y2 / r),
                "phase_deg": math.degrees(math.atan2((y2 / r).imag, (y2 / r).real)),
                "theory_gain_m_per_m": abs(h),
                "theory_phase_deg": math.degrees(math.atan2(h.imag, h.real)),
            })
            if not args.json:
                row = rows[-1]
                print(f"{f:6.2f} Hz  gain {row['gain_m_per_m']:.4f} (theory "
                      f"{row['theory_gain_m_per_m']:.4f})  phase {row['phase_deg']:8.2f} deg "
                      f"(theory {row['theory_phase_deg']:8.2f})  {len(samples)} states",
                      flush=True)
        call(lambda: params.set_parameters([Parameter("road_source", value=old_road)]))
    finally:
        executor.shutdown(timeout_sec=1.0)
        spin.join(timeout=5.0)
        node.destroy_node()
        rclpy.shutdown()

    if args.csv:
        keys = list(rows[0])
        args.csv.write_text(",".join(keys) + "\n" + "".join(
            ",".join(repr(r[k]) for k in keys) + "\n" for r in rows))
    if args.json:
        print(json.dumps({"node": args.node, "parameters": p, "sweep": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
