"""Peer: a Cyclone DDS controller (what an rclpy node on rmw_cyclonedds speaks) closing the loop
with a node on the wall clock: each state taken as it arrives (a WaitSet, no polling sleep) is
answered at once with the skyhook force -c_sky y2' for its step.

    closed_loop_cyclone.py SECONDS [--open] [NODE_ARG...]

--open: read the states without answering (the open loop, for the CPU beside it). Prints one
JSON line: states taken, their gaps, commands sent, the node's CPU over the run [% of one
core], and the node's report at exit (after the node has stepped 1 s past the last command).
"""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import qc_peers  # noqa: E402


def cpu_s(pid: int) -> float:
    """CPU time (user + system) of process `pid` [s]."""
    import os
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> None:
    qc_peers.assert_loopback_only()
    from cyclonedds.core import ReadCondition, SampleState, ViewState, InstanceState, WaitSet
    from cyclonedds.util import duration

    seconds = float(sys.argv[1])
    answer = not (len(sys.argv) > 2 and sys.argv[2] == "--open")
    node_args = sys.argv[3 if not answer else 2:] or ["run", "--json", "--ros-args", "-p", "suspension_mode:=active"]
    T = qc_peers.cyclone_types()
    out: dict = {"ok": False}
    c_sky = 2500.0
    with qc_peers.NodeProcess(*node_args) as node:
        dp = qc_peers.cyclone_participant()
        reader = qc_peers.cyclone_reader(dp, "/quarter_car/state", T.QuarterCarState,
                                         qc_peers.ros_qos(depth=100))
        writer = qc_peers.cyclone_writer(dp, "/quarter_car/actuator_command", T.ActuatorCommand)
        ws = WaitSet(dp)
        ws.attach(ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any))
        steps, sent = [], 0
        t_end, cpu0 = None, None
        deadline = time.monotonic() + 30.0
        while time.monotonic() < (t_end or deadline):
            ws.wait(duration(milliseconds=100))
            for s in qc_peers.take_samples(reader, 64):
                if t_end is None:
                    t_end = time.monotonic() + seconds
                steps.append(s.step)
                now = time.time_ns()
                h = T.Header(stamp=T.Time(sec=now // 1_000_000_000, nanosec=now % 1_000_000_000))
                if answer:
                    writer.write(T.ActuatorCommand(header=h, step=s.step,
                                                   force=-c_sky * s.sprung_velocity))
                    sent += 1
            if t_end is not None and cpu0 is None:
                cpu0 = (cpu_s(node.proc.pid), time.monotonic())
        cpu1 = (cpu_s(node.proc.pid), time.monotonic())
        if answer:
            # The answers still on their way reach the loop, and a step applies the last one,
            # before the node stops: read (without answering) until 1000 more states have come,
            # 1 s of the node's steps, more than a round trip on a busy machine (0.7 s at most
            # seen). Stopped at once, the node had received up to four answers it never applied.
            drained, deadline = 0, time.monotonic() + 20.0
            while drained < 1000 and time.monotonic() < deadline:
                ws.wait(duration(milliseconds=100))
                drained += len(qc_peers.take_samples(reader, 64))
            out["states_after_the_last_command"] = drained
        node.stop()
        out["node_cpu_percent"] = 100 * (cpu1[0] - cpu0[0]) / (cpu1[1] - cpu0[1])
        out.update(states=len(steps), step_gaps=qc_peers.step_gaps(steps), commands_sent=sent,
                   node_rc=node.returncode, node_stderr=node.stderr[-3000:],
                   report=qc_peers.last_json_line(node.stdout))
        out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
