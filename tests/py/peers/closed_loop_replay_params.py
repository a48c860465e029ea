"""Peer: what a node replaying a closed-loop recording says its parameters are, step by step.

    closed_loop_replay_params.py RECORD_PATH STEPS...

Starts `quarter-car run --replay RECORD_PATH --paused --json` and, through rclpy: asks
~/get_parameters for suspension_mode and command_timeout, then for each STEPS (cumulative
step counts) steps the paused replay there with ~/step_simulation and asks again (polling
until the answer changes or 5 s pass: the node announces a replayed change once its loop has
stepped with it). Prints one JSON line: the answers, in order, and the /parameter_events seen.
"""

import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import qc_peers  # noqa: E402

NAMES = ["suspension_mode", "command_timeout"]


def main() -> None:
    qc_peers.assert_loopback_only()
    record, targets = sys.argv[1], [int(a) for a in sys.argv[2:]]
    out: dict = {"ok": False, "answers": [], "events": []}
    node = qc_peers.NodeProcess("run", "--replay", record, "--paused", "--json").start()
    try:
        with qc_peers.rclpy_node("qc_replay_params") as n:
            from rcl_interfaces.msg import ParameterEvent
            from rcl_interfaces.srv import GetParameters
            from simulation_interfaces.srv import StepSimulation

            lock = threading.Lock()

            def on_event(e):
                if e.node != "/quarter_car":
                    return
                with lock:
                    for p in e.changed_parameters:
                        if p.name in NAMES:
                            out["events"].append([p.name, qc_peers.param_value_to_py(p.value)])

            n.create_subscription(ParameterEvent, "/parameter_events", on_event, 100)
            get = n.create_client(GetParameters, "/quarter_car/get_parameters")
            step = n.create_client(StepSimulation, "/quarter_car/step_simulation")
            for c in (get, step):
                if not c.wait_for_service(timeout_sec=20.0):
                    raise SystemExit("no service")
            time.sleep(1.0)  # both ways matched before the one (not idempotent) step request

            def ask():
                # Idempotent: asked again every second until answered.
                for _ in range(20):
                    fut = get.call_async(GetParameters.Request(names=NAMES))
                    if qc_peers.wait_until(fut.done, 1.0) is not None:
                        return [qc_peers.param_value_to_py(v) for v in fut.result().values]
                raise SystemExit("no reply from get_parameters")

            before = ask()
            out["answers"].append([0, before])
            done = 0
            for target in targets:
                fut = step.call_async(StepSimulation.Request(steps=target - done))
                if qc_peers.wait_until(fut.done, 60.0) is None:
                    raise SystemExit("no reply from step_simulation")
                done = target
                deadline = time.monotonic() + 5.0
                now = ask()
                while now == before and time.monotonic() < deadline:
                    time.sleep(0.05)
                    now = ask()
                out["answers"].append([target, now])
                before = now
            time.sleep(0.3)
    finally:
        node.stop()
        out.update(node_rc=node.returncode, node_stderr=node.stderr[-3000:])
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
