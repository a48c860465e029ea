"""Peer: simulation control in rmw_cyclonedds's service mapping (the 16-byte guid+sequence
header before each request), with Cyclone DDS's Python binding as an rclpy node on
rmw_cyclonedds would call it.

Starts the node (QC_BIN) with `run --paused --clock fast --json`, reads /quarter_car/state,
and calls each simulation_interfaces service through qc_peers.CycloneServiceClient. Prints
one JSON line: each call's [result code, message] by label, and what the states showed.
"""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import qc_peers  # noqa: E402


def main() -> None:
    qc_peers.assert_loopback_only()
    T = qc_peers.cyclone_types()
    out: dict = {"ok": False, "calls": {}}
    node = qc_peers.NodeProcess("run", "--paused", "--clock", "fast", "--json")
    with node:
        dp = qc_peers.cyclone_participant()
        reader = qc_peers.cyclone_reader(dp, "/quarter_car/state", T.QuarterCarState,
                                         qc_peers.ros_qos(depth=10000))
        clients = {name: qc_peers.CycloneServiceClient(dp, "/quarter_car", name, ty)
                   for name, ty in [("get_simulator_features", "GetSimulatorFeatures"),
                                    ("get_simulation_state", "GetSimulationState"),
                                    ("set_simulation_state", "SetSimulationState"),
                                    ("reset_simulation", "ResetSimulation"),
                                    ("step_simulation", "StepSimulation")]}
        out["services_matched"] = all(c.wait_for_service(20.0) for c in clients.values())
        qc_peers.wait_until(lambda: reader.get_matched_publications(), 20.0)
        time.sleep(0.5)
        steps: list = []

        def take() -> None:
            steps.extend(s.step for s in qc_peers.take_samples(reader, 4096))

        def call(label: str, name: str, **fields):
            rep = clients[name].call(timeout_s=20.0, **fields)
            if hasattr(rep, "result"):
                out["calls"][label] = [int(rep.result.result), rep.result.error_message]
            return rep

        f = call("features", "get_simulator_features")
        out["features"] = sorted(int(x) for x in f.features.features)
        out["state_at_start"] = int(call("get state", "get_simulation_state").state.state)
        call("step 300", "step_simulation", steps=300)
        qc_peers.wait_until(lambda: (take(), len(steps) >= 300)[1], 10.0)
        time.sleep(0.3)
        take()
        out["after_step_300"] = [len(steps), steps[:1], steps[-1:]]
        call("reset all", "reset_simulation", scope=255)
        call("zero steps", "step_simulation", steps=0)
        call("scope 8", "reset_simulation", scope=8)
        call("to NO_WORLD", "set_simulation_state", state=T.SimulationState(state=4))
        call("pause while paused", "set_simulation_state", state=T.SimulationState(state=2))
        call("step 50", "step_simulation", steps=50)
        qc_peers.wait_until(lambda: (take(), len(steps) >= 350)[1], 10.0)
        time.sleep(0.3)
        take()
        out["after_step_50"] = [len(steps), steps[-1:], qc_peers.step_gaps(steps)]
        out["skipped_replies"] = sum(c.skipped for c in clients.values())
        call("quit", "set_simulation_state", state=T.SimulationState(state=3))
        try:
            node.proc.wait(timeout=15.0)
        except Exception:  # noqa: BLE001
            pass
        out["node_exited_by_itself"] = not node.alive()
    out["node_rc"] = node.returncode
    out["node_report"] = qc_peers.last_json_line(node.stdout)
    out["node_stderr_tail"] = node.stderr[-3000:]
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
