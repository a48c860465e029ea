"""Peer: a recording made under simulation control, driven by an rclpy harness, then replayed
by the live node.

Starts the node (QC_BIN) with `run --paused --clock fast --record REC --json` and, with
rclpy's own clients (the simulation_interfaces package built by scripts/test-env and rclpy's
parameter client), drives it as a test harness does:

  step 30000; reset SCOPE_STATE; step 30000; set suspension_damping (40 %);
  reset SCOPE_DEFAULT (state and time: the node owns time under `fast`); step 30000;
  play for a moment; pause; step 1000; quit.

Then runs `quarter-car run --replay REC --clock fast --record AGAIN` until it ends by itself.
Prints one JSON line: each call's [result code, message], and both nodes' exit status.

Usage: node_sim_record.py REC AGAIN
"""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import qc_peers  # noqa: E402

SRV_TIMEOUT_S = 60.0
DAMPING_40_PERCENT_N_S_PER_M = 1503.7069099557384


def main() -> None:
    qc_peers.assert_loopback_only()
    record, again = sys.argv[1], sys.argv[2]
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from simulation_interfaces.msg import SimulationState
    from simulation_interfaces.srv import ResetSimulation, SetSimulationState, StepSimulation

    out: dict = {"ok": False, "calls": []}
    with qc_peers.rclpy_node("qc_sim_record") as n:
        node = qc_peers.NodeProcess("run", "--paused", "--clock", "fast", "--record", record,
                                    "--json")
        with node:
            step = n.create_client(StepSimulation, "/quarter_car/step_simulation")
            reset = n.create_client(ResetSimulation, "/quarter_car/reset_simulation")
            set_state = n.create_client(SetSimulationState, "/quarter_car/set_simulation_state")
            params = AsyncParameterClient(n, "/quarter_car")
            for c in (step, reset, set_state):
                if not c.wait_for_service(timeout_sec=20.0):
                    raise SystemExit(f"no service {c.srv_name}")
            if not params.wait_for_services(timeout_sec=20.0):
                raise SystemExit("no parameter services")

            def call(label: str, client, request) -> None:
                fut = client.call_async(request)
                if qc_peers.wait_until(fut.done, SRV_TIMEOUT_S) is None:
                    raise SystemExit(f"no reply to {label}")
                r = fut.result().result
                out["calls"].append([label, int(r.result), r.error_message])

            def state(s: int):
                return SetSimulationState.Request(state=SimulationState(state=s))

            call("step 30000", step, StepSimulation.Request(steps=30000))
            call("reset state", reset, ResetSimulation.Request(scope=2))
            call("step 30000", step, StepSimulation.Request(steps=30000))
            fut = params.set_parameters([Parameter("suspension_damping",
                                                   value=DAMPING_40_PERCENT_N_S_PER_M)])
            qc_peers.wait_until(fut.done, SRV_TIMEOUT_S)
            res = fut.result().results[0]
            out["calls"].append(["set damping", int(res.successful), res.reason])
            call("reset default", reset, ResetSimulation.Request(scope=0))
            call("step 30000", step, StepSimulation.Request(steps=30000))
            call("play", set_state, state(1))
            time.sleep(0.3)  # a moment of play: under `fast` some thousand steps (any number will do)
            call("pause", set_state, state(2))
            call("step 1000", step, StepSimulation.Request(steps=1000))
            call("quit", set_state, state(3))
            try:
                node.proc.wait(timeout=30.0)
            except Exception:
                pass
            out["node_exited_by_itself"] = not node.alive()
        out["node_rc"] = node.returncode
        out["node_report"] = qc_peers.last_json_line(node.stdout)
        out["node_stderr_tail"] = node.stderr[-3000:]

    # The live node replays the recording, as fast as it goes, and ends by itself.
    replay = qc_peers.NodeProcess("run", "--replay", record, "--clock", "fast", "--record", again,
                                  "--json")
    with replay:
        try:
            replay.proc.wait(timeout=120.0)
        except Exception:
            pass
        out["replay_exited_by_itself"] = not replay.alive()
    out["replay_rc"] = replay.returncode
    out["replay_report"] = qc_peers.last_json_line(replay.stdout)
    out["replay_stderr_tail"] = replay.stderr[-3000:]
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
