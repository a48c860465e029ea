#!/usr/bin/env python3
"""A controller or a damper bench in the loop with the node: for every state the node
publishes, answer one ActuatorCommand for that state's step (INTERFACE.md "Closing the loop").

    quarter-car run --ros-args -p suspension_mode:=active
    python3 examples/closed_loop.py --law skyhook --sky-damping 2500 --states 5000

Laws (and the suspension_mode each is for):
- skyhook (active): force = -c_sky * y2' (a force between body and wheel);
- semi (semi_active): the clipped skyhook damping, c = c_sky * y2' / (y2' - y1') when that is
  at least 0, else 0 (the node clips it to [min_damping, max_damping]);
- bench (damper_in_loop): a damper bench stand-in, force = -C (y2' - y1'), optionally with a
  force sensor's noise (--noise, N rms) and answering --delay states late.
--test-force F --test-frequency f adds F sin(2 pi f k dt) [N] to the force of state k (an
excitation from the controller side, for a run on a flat road).

The same script serves `--clock lock-step` (the node waits for each answer, so the run is the
same whatever the speed of this script) and the wall clock (the node steps on; an answer
applies to the step after it arrives). --answer-first N answers only the first N states (the
node then falls back to the passive car after command_timeout) and goes on listening. A state
received again (lock-step repeats the awaited state once a second) is answered again.
Prints the comfort and road-holding figures (rms body acceleration, rms tyre deflection), the
states' steps and gaps, and a digest of every state (equal digests, equal runs).
"""

import argparse
import hashlib
import json
import math
import random
import struct
import sys
import threading
import time

import rclpy
from quarter_car_msgs.msg import ActuatorCommand, QuarterCarState
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

FIELDS = ["road_displacement", "sprung_displacement", "unsprung_displacement", "sprung_velocity",
          "unsprung_velocity", "sprung_acceleration", "unsprung_acceleration",
          "suspension_travel", "tire_deflection"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--node", default="/quarter_car", help="the node's full name")
    ap.add_argument("--law", choices=["skyhook", "semi", "bench"], default="skyhook")
    ap.add_argument("--sky-damping", type=float, default=2500.0, help="c_sky [N s/m]")
    ap.add_argument("--damping", type=float, default=751.853455, help="bench damper C [N s/m]")
    ap.add_argument("--noise", type=float, default=0.0, help="bench force noise, rms [N]")
    ap.add_argument("--delay", type=int, default=0, help="bench: answer this many states late")
    ap.add_argument("--test-force", type=float, default=0.0, help="added force amplitude [N]")
    ap.add_argument("--test-frequency", type=float, default=1.0, help="its frequency [Hz]")
    ap.add_argument("--dt", type=float, default=0.001, help="the node's step [s]")
    ap.add_argument("--states", type=int, default=5000, help="states to receive")
    ap.add_argument("--answer-first", type=int, help="answer only the first N states")
    ap.add_argument("--timeout", type=float, default=10.0, help="longest wait for a state [s]")
    ap.add_argument("--seed", type=int, default=1, help="noise seed")
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    ap.add_argument("--csv", help="also write every state to this CSV file (step, time_s, fields)")
    args = ap.parse_args()

    rng = random.Random(args.seed)
    rclpy.init()
    node = rclpy.create_node("closed_loop_controller")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    states = []
    pending = []  # the bench's answers not yet sent (--delay)
    sent = [0]
    done = threading.Event()
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    command = node.create_publisher(ActuatorCommand, f"{args.node}/actuator_command", qos)

    def law(s):
        v2, v1 = s.sprung_velocity, s.unsprung_velocity
        extra = args.test_force * math.sin(2 * math.pi * args.test_frequency * s.step * args.dt)
        if args.law == "skyhook":
            return -args.sky_damping * v2 + extra, 0.0
        if args.law == "semi":
            rel = v2 - v1
            c = args.sky_damping * v2 / rel if rel != 0.0 and v2 * rel > 0.0 else 0.0
            return 0.0, c
        return -args.damping * (v2 - v1) + args.noise * rng.gauss(0.0, 1.0) + extra, 0.0

    def on_state(s):
        if done.is_set():
            return
        if not (states and s.step <= states[-1].step):  # else a repeat: answer it again
            states.append(s)
        if args.answer_first is None or len(states) <= args.answer_first:
            force, damping = law(s)
            msg = ActuatorCommand()
            msg.header.stamp = node.get_clock().now().to_msg()
            msg.step = s.step
            msg.force, msg.damping = force, damping
            pending.append(msg)
            while len(pending) > args.delay:
                command.publish(pending.pop(0))
                sent[0] += 1
        if len(states) >= args.states:
            done.set()

    # The topic's QoS is keep-last 10; this reader keeps more (history depth is local), so a
    # burst of states (the node catching up after a late wake-up) is not lost here.
    state_qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)
    node.create_subscription(QuarterCarState, f"{args.node}/state", on_state, state_qos)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    try:
        deadline = time.monotonic() + 20.0
        while command.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise SystemExit(f"{args.node} does not subscribe to actuator_command")
            time.sleep(0.05)
        last = (0, time.monotonic())
        while not done.wait(0.1):
            if len(states) != last[0]:
                last = (len(states), time.monotonic())
            elif time.monotonic() - last[1] > args.timeout:
                raise SystemExit(f"no state for {args.timeout} s after {len(states)} states")
    finally:
        executor.shutdown(timeout_sec=1.0)
        spin.join(timeout=5.0)
        node.destroy_node()
        rclpy.shutdown()

    steps = [s.step for s in states]
    digest = hashlib.sha256()
    for s in states:
        digest.update(struct.pack("<Q9d", s.step, *(getattr(s, f) for f in FIELDS)))
    n = len(states)
    rms = lambda xs: math.sqrt(sum(x * x for x in xs) / max(len(xs), 1))  # noqa: E731
    result = {
        "law": args.law,
        "states": n,
        "steps": [steps[0], steps[-1]],
        "step_gaps": sum(1 for a, b in zip(steps, steps[1:]) if b != a + 1),
        "commands_sent": sent[0],
        "rms_body_acceleration_m_per_s2": rms([s.sprung_acceleration for s in states]),
        "rms_tire_deflection_m": rms([s.tire_deflection for s in states]),
        "rms_suspension_travel_m": rms([s.suspension_travel for s in states]),
        "all_finite": all(math.isfinite(getattr(s, f)) for s in states for f in FIELDS),
        "digest": digest.hexdigest(),
    }
    if args.csv:
        with open(args.csv, "w") as f:
            f.write(",".join(["step", "time_s", *FIELDS]) + "\n")
            for s in states:
                t = s.header.stamp.sec + s.header.stamp.nanosec * 1e-9
                f.write(",".join([str(s.step), repr(t), *(repr(getattr(s, k)) for k in FIELDS)])
                        + "\n")
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:32s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
