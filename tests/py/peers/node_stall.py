"""Peer: a reliable reader that stops acknowledging beside a healthy one (issue 16).

Starts the node (QC_BIN) with `run --json` at 1 kHz (further arguments go to the node), a healthy Cyclone reader of
/quarter_car/state in this process (reliable, keep-last deep enough for a slow take), and a
second Cyclone reader in a child process (`stalled` mode) that is SIGSTOPped once it has
matched and received a state: from then on it never acknowledges. Runs until the healthy
reader has seen AFTER_STEPS (argv 1) more steps than at the stall (or a deadline), stops the node and
prints one JSON line: the steps the healthy reader got (and their gaps), the node's exit
report and its stderr, and the last /diagnostics status of the state publisher.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import qc_peers  # noqa: E402


def stalled() -> None:
    """Child: one reader; says 'ready' once it has a state, then waits to be stopped."""
    T = qc_peers.cyclone_types()
    dp = qc_peers.cyclone_participant()
    reader = qc_peers.cyclone_reader(dp, "/quarter_car/state", T.QuarterCarState,
                                     qc_peers.ros_qos(depth=10))
    qc_peers.wait_until(lambda: qc_peers.take_samples(reader, 16), 60.0)
    print("ready", flush=True)
    while True:
        time.sleep(1.0)


def main(after_steps: int, node_args: list) -> None:
    qc_peers.assert_loopback_only()
    T = qc_peers.cyclone_types()
    out: dict = {"ok": False}
    node = qc_peers.NodeProcess("run", "--json", "--diagnostics-period", "0.5", *node_args)
    child = None
    with node:
        dp = qc_peers.cyclone_participant()
        reader = qc_peers.cyclone_reader(dp, "/quarter_car/state", T.QuarterCarState,
                                         qc_peers.ros_qos(depth=20000))
        import node_idl
        diag = qc_peers.cyclone_reader(dp, "/diagnostics", node_idl.DiagnosticArray,
                                       qc_peers.ros_qos(depth=1000))
        steps: list = []
        with qc_peers.TakeThread(reader, lambda got, _t: steps.extend(s.step for s in got)):
            qc_peers.wait_until(lambda: steps, 30.0)
            # A lease longer than the run: the stopped reader stays matched (as a live reader
            # that never acknowledges would), instead of being dropped when its lease ends.
            env = dict(os.environ)
            env["CYCLONEDDS_URI"] = (qc_peers.CYCLONE_XML.as_uri() + ",<Discovery>"
                                     "<LeaseDuration>120s</LeaseDuration></Discovery>")
            child = subprocess.Popen([sys.executable, __file__, "stalled"],
                                     stdout=subprocess.PIPE, text=True, env=env)
            line = child.stdout.readline()
            out["child_ready"] = line.strip() == "ready"
            os.kill(child.pid, signal.SIGSTOP)
            stall_at = steps[-1] if steps else 0
            out["stall_at_step"] = stall_at
            out["healthy_reached_target"] = bool(qc_peers.wait_until(
                lambda: steps and steps[-1] >= stall_at + after_steps, after_steps / 1000 + 15))
            out["node_alive_before_stop"] = node.alive()
            node.stop()
            # What was on the wire before the node stopped arrives within the take period.
            n = -1
            while n != len(steps):
                n = len(steps)
                time.sleep(0.3)
        statuses = [m.status[0] for m in qc_peers.take_samples(diag, 1000)]
    values = [{kv.key: kv.value for kv in st.values} for st in statuses]
    out["diagnostics"] = {
        "count": len(statuses),
        "warn_not_published": sum(1 for st in statuses
                                  if int(st.level) == 1 and "not published" in st.message),
        "period_publish_errors_sum": sum(int(v.get("period_publish_errors", 0)) for v in values),
    }
    if child is not None:
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
    first = next((i for i, s in enumerate(steps) if s > out["stall_at_step"]), len(steps))
    after = steps[first:]
    out["healthy_after_stall"] = {"count": len(after), "first": after[:1], "last": after[-1:],
                                  "gaps": qc_peers.step_gaps(after),
                                  "span": (after[-1] - after[0] + 1) if after else 0}
    out["node_rc"] = node.returncode
    out["node_report"] = qc_peers.last_json_line(node.stdout)
    out["node_stderr_tail"] = node.stderr[-3000:]
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    if sys.argv[1:2] == ["stalled"]:
        stalled()
    else:
        main(int(sys.argv[1]) if len(sys.argv) > 1 else 3000, sys.argv[2:])
