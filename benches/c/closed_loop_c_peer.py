"""Peer for benches/closed_loop.py: the C Cyclone controller (closed_loop_controller.c) closing
the loop with a node on the wall clock, in this peer's loopback-only namespace.

    closed_loop_c_peer.py CONTROLLER_BIN SECONDS [--open] [NODE_ARG...]

Prints one JSON line with the keys of tests/py/peers/closed_loop_cyclone.py: states taken, their
gaps, commands sent (the controller's), the node's CPU while the controller answered [% of one
core], and the node's report at exit.
"""

import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "py"))

import qc_peers  # noqa: E402
from peers.closed_loop_cyclone import cpu_s  # noqa: E402


def main() -> None:
    qc_peers.assert_loopback_only()
    controller, seconds = sys.argv[1], sys.argv[2]
    open_loop = len(sys.argv) > 3 and sys.argv[3] == "--open"
    node_args = sys.argv[4 if open_loop else 3:]
    out: dict = {"ok": False}
    with qc_peers.NodeProcess(*node_args) as node:
        ctl = subprocess.Popen([controller, seconds, *(["--open"] if open_loop else [])],
                               stdout=subprocess.PIPE, text=True, env=qc_peers.peer_env())
        cpu0 = cpu1 = None
        for line in ctl.stdout:
            line = line.strip()
            if line == "first":
                cpu0 = (cpu_s(node.proc.pid), time.monotonic())
            elif line == "end":
                cpu1 = (cpu_s(node.proc.pid), time.monotonic())
            elif line.startswith("{"):
                out.update(qc_peers.last_json_line(line))
        rc = ctl.wait()
        node.stop()
        if rc != 0 or cpu0 is None or cpu1 is None:
            out["error"] = f"controller exited {rc} (first state seen: {cpu0 is not None})"
        else:
            out["node_cpu_percent"] = 100 * (cpu1[0] - cpu0[0]) / (cpu1[1] - cpu0[1])
            out["ok"] = True
        out.update(node_rc=node.returncode, node_stderr=node.stderr[-3000:],
                   report=qc_peers.last_json_line(node.stdout))
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
