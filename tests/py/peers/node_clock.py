"""Peer (Cyclone DDS): the node's clock modes.

  sim        `-p use_sim_time:=true`: this peer publishes /clock (10 ms steps from
             1000 s); states must be stamped in /clock time, one per 1 ms of it, and stop
             when /clock stops.
  lockstep   `--clock lock-step`, road from road_profile: one state per sample sent,
             stamped with the sample's stamp; run twice, the states must be
             bit-identical, and equal to the reference model.
  fast       `--clock fast --steps 20000`: as fast as possible, time from 0.
  diag       /diagnostics carries the timing statistics.
  diag_stall the loop (pinned to CPU 0) is starved for 0.3 s by a SCHED_FIFO busy loop on
             that core: the stall shows in the /diagnostics period it fell in, and the later
             periods start again without it.
  sim_switch (rclpy) `use_sim_time: true` from a params file, then switched off and on
             again through rclpy's parameter client while this peer publishes /clock.
Usage: node_clock.py MODE. Prints one JSON line.
"""

import math
import os
import struct
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import qc_peers  # noqa: E402
import node_ref  # noqa: E402


def stamp_of(m) -> int:
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def tm(T, ns: int):
    return T.Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def collect(reader, until, idle_s=None):
    rows, last_new = [], time.monotonic()
    while time.monotonic() < until:
        got = qc_peers.take_samples(reader, 1024)
        rows += got
        if got:
            last_new = time.monotonic()
        elif idle_s is not None and time.monotonic() - last_new > idle_s:
            break
        else:
            time.sleep(0.001)
    return rows


def sim(T, dp, out) -> None:
    import node_idl
    reader = qc_peers.cyclone_reader(dp, "/quarter_car/state", T.QuarterCarState, qc_peers.ros_qos(depth=5000))
    clock_w = qc_peers.cyclone_writer(dp, "/clock", node_idl.Clock, qc_peers.ros_qos(depth=10, reliable=False))
    node = qc_peers.NodeProcess("run", "--wait-for-subscriber", "15", "--json", "--ros-args",
                                "-p", "use_sim_time:=true")
    rows = []
    with node:
        qc_peers.wait_until(lambda: clock_w.get_matched_subscriptions() and reader.get_matched_publications(), 15.0)
        time.sleep(1.0)  # the node waits 0.3 s after seeing our reader
        t = 1_000_000_000_000
        out["clock_start_ns"] = t
        for _ in range(201):  # 1000.00 .. 1002.00 s
            clock_w.write(node_idl.Clock(clock=tm(T, t)))
            rows += qc_peers.take_samples(reader, 1024)
            time.sleep(0.01)
            t += 10_000_000
        out["clock_end_ns"] = t - 10_000_000
        rows += collect(reader, time.monotonic() + 1.0)
        n_before = len(rows)
        rows += collect(reader, time.monotonic() + 0.5)
        out["states_after_clock_stopped"] = len(rows) - n_before
    out["node_rc"] = node.returncode
    out["node_report"] = qc_peers.last_json_line(node.stdout)
    steps = [m.step for m in rows]
    out["received"] = len(rows)
    out["steps"] = [steps[0], steps[-1]] if steps else None
    out["gaps"] = sum(1 for a, b in zip(steps, steps[1:]) if b != a + 1)
    out["missing"] = sorted(set(range(1, 2001)) - set(steps))
    out["stamps"] = [stamp_of(rows[0]), stamp_of(rows[-1])] if rows else None
    out["stamp_is_clock_plus_step"] = all(stamp_of(m) == out["clock_start_ns"] + m.step * 1_000_000 for m in rows)


def lockstep_once(T, dp, samples, out=None):
    reader = qc_peers.cyclone_reader(dp, "/quarter_car/state", T.QuarterCarState, qc_peers.ros_qos(depth=5000))
    writer = qc_peers.cyclone_writer(dp, "/quarter_car/road_profile", T.RoadProfile, qc_peers.ros_qos(depth=5000))
    node = qc_peers.NodeProcess("run", "--clock", "lock-step", "--wait-for-subscriber", "15", "--json",
                                "--ros-args", "-p", "road_source:=topic")
    with node:
        qc_peers.wait_until(lambda: writer.get_matched_subscriptions() and reader.get_matched_publications(), 15.0)
        if out is not None:  # no clock drives lock-step: use_sim_time is refused
            setp = qc_peers.CycloneServiceClient(dp, "/quarter_car", "set_parameters", "SetParameters")
            setp.wait_for_service(15.0)
            rep = setp.call(timeout_s=10.0, parameters=[T.Parameter(name="use_sim_time", value=qc_peers.param_value(True))])
            out["use_sim_time_under_lock_step"] = [bool(rep.results[0].successful), rep.results[0].reason]
        time.sleep(1.0)
        rows = []
        for stamp, r in samples:
            writer.write(T.RoadProfile(header=T.Header(stamp=tm(T, stamp)), displacement=r))
            rows += qc_peers.take_samples(reader, 1024)
            time.sleep(0.0005)
        rows += collect(reader, time.monotonic() + 5.0, idle_s=1.0)
    return rows, node


def lockstep(T, dp, out) -> None:
    base = 5_000_000_000
    samples = [(base + k * 1_000_000, 0.02 * math.sin(2 * math.pi * 3.0 * k / 1000.0)) for k in range(1, 501)]
    runs = []
    for k in range(2):
        rows, node = lockstep_once(T, dp, samples, out if k == 0 else None)
        runs.append([(m.step, stamp_of(m), tuple(struct.pack("<d", getattr(m, f)) for f in node_ref.FIELDS))
                     for m in rows])
        out.setdefault("node_rc", []).append(node.returncode)
    out["received"] = [len(r) for r in runs]
    out["identical"] = runs[0] == runs[1]
    out["stamps_are_sample_stamps"] = [s for _st, s, _v in runs[0]] == [s for s, _r in samples][:len(runs[0])]
    out["steps"] = [st for st, _s, _v in runs[0]][:3]
    # against the reference: the road goes linearly from the previous sample to this one
    ref = node_ref.RefModel(node_ref.base_params(), 0.001)
    prev = samples[0][1]
    err = 0.0
    for (_st, _s, vals), (_stamp, r) in zip(runs[0], samples):
        want = ref.step(prev, 0.5 * (prev + r), r)
        prev = r
        got = [struct.unpack("<d", v)[0] for v in vals]
        err = max(err, max(abs(g - want[f]) / max(1.0, abs(want[f])) for f, g in zip(node_ref.FIELDS, got)))
    out["max_rel_error"] = err


def fast(T, dp, out) -> None:
    reader = qc_peers.cyclone_reader(dp, "/quarter_car/state", T.QuarterCarState, qc_peers.ros_qos(depth=30000))
    node = qc_peers.NodeProcess("run", "--clock", "fast", "--steps", "20000", "--wait-for-subscriber", "15", "--json")
    with node:
        t0 = time.monotonic()
        node.proc.wait(timeout=60)
        out["node_wall_s"] = time.monotonic() - t0
        rows = collect(reader, time.monotonic() + 3.0, idle_s=1.0)
    out["node_rc"] = node.returncode
    out["node_report"] = qc_peers.last_json_line(node.stdout)
    out["received"] = len(rows)
    steps = [m.step for m in rows]
    out["in_order"] = steps == sorted(steps)
    out["stamps_from_zero"] = all(stamp_of(m) == m.step * 1_000_000 for m in rows)


def diag(T, dp, out) -> None:
    import node_idl
    reader = qc_peers.cyclone_reader(dp, "/diagnostics", node_idl.DiagnosticArray)
    node = qc_peers.NodeProcess("run", "--diagnostics-period", "0.5")
    with node:
        got = collect(reader, time.monotonic() + 4.0)
    out["diagnostics"] = len(got)
    if got:
        st = got[-1].status[0]
        out["name"] = st.name
        out["level"] = int(st.level)
        out["keys"] = sorted(kv.key for kv in st.values)
        out["values"] = {kv.key: kv.value for kv in st.values}
    out["node_rc"] = node.returncode


def diag_stall(T, dp, out) -> None:
    """Every /diagnostics message's values, with the wall time it arrived, around a stall."""
    import node_idl
    reader = qc_peers.cyclone_reader(dp, "/diagnostics", node_idl.DiagnosticArray, qc_peers.ros_qos(depth=100))
    node = qc_peers.NodeProcess("run", "--diagnostics-period", "0.5", "--cpu", "0")
    msgs = []

    def take(until):
        while time.monotonic() < until:
            for m in qc_peers.take_samples(reader, 64):
                msgs.append([time.monotonic(), {kv.key: float(kv.value) for kv in m.status[0].values
                                                if kv.value.replace(".", "", 1).isdigit()}])
            time.sleep(0.01)

    with node:
        qc_peers.wait_until(lambda: reader.get_matched_publications(), 15.0)
        take(time.monotonic() + 2.2)
        # A SCHED_FIFO busy loop on the loop's core starves it for 0.3 s. (Not SIGSTOP: after
        # SIGCONT, rustdds's event loop ends on the EINTR its epoll_wait returns.)
        out["stall_from"] = time.monotonic()
        subprocess.run(["chrt", "-f", "50", "taskset", "-c", "0", sys.executable, "-c",
                        "import time\nt = time.monotonic()\nwhile time.monotonic() - t < 0.3: pass"],
                       check=True)
        out["stall_to"] = time.monotonic()
        take(time.monotonic() + 3.2)
    out["messages"] = msgs
    out["node_rc"] = node.returncode


def sim_switch(T, dp, out) -> None:
    """The rclpy side: /clock publisher, state subscriber, parameter client."""
    import threading
    import tempfile
    from quarter_car_msgs.msg import QuarterCarState
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    rows, lock = [], threading.Lock()

    def on_state(m) -> None:
        with lock:
            rows.append([m.step, m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, time.time_ns()])

    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        f.write("/**:\n  ros__parameters:\n    use_sim_time: true\n")
        params_file = f.name
    with qc_peers.rclpy_node("qc_clock_peer") as n:
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=20000)
        n.create_subscription(QuarterCarState, "/quarter_car/state", on_state, qos)
        clock_pub = n.create_publisher(Clock, "/clock", 10)
        node = qc_peers.NodeProcess("run", "--json", "--wait-for-subscriber", "15", "--params-file", params_file)
        with node:
            pc = AsyncParameterClient(n, "/quarter_car")
            out["services_ready"] = pc.wait_for_services(timeout_sec=15.0)
            qc_peers.wait_until(lambda: clock_pub.get_subscription_count() > 0, 15.0)
            time.sleep(1.0)  # the node waits 0.3 s after seeing our reader

            def publish_clock(t0_ns, n_ticks):
                for k in range(n_ticks):
                    t = t0_ns + k * 10_000_000
                    msg = Clock()
                    msg.clock.sec, msg.clock.nanosec = t // 1_000_000_000, t % 1_000_000_000
                    clock_pub.publish(msg)
                    time.sleep(0.01)

            def set_sim_time(value):
                fut = pc.set_parameters([Parameter("use_sim_time", value=value)])
                qc_peers.wait_until(fut.done, 10.0)
                r = fut.result().results[0] if fut.done() else None
                return [bool(r.successful), r.reason] if r else None

            def count():
                with lock:
                    return len(rows)

            publish_clock(1000 * 10**9, 51)  # 1000.00 .. 1000.50 s: 500 steps
            # Every state of those steps, however late a loaded machine delivers them; then a
            # pause with /clock stopped, in which none may come.
            qc_peers.wait_until(lambda: count() >= 500, 15.0)
            out["after_sim"] = count()
            time.sleep(0.3)
            out["while_clock_stopped"] = count() - out["after_sim"]
            out["wall_from_ns"] = time.time_ns()  # the wall-clock stamps come after this
            out["set_false"] = set_sim_time(False)
            time.sleep(0.6)
            out["set_true"] = None

            # /clock from 2000 s: ignored until use_sim_time is set again, followed from then
            done = threading.Event()

            def clock_thread():
                t = 2000 * 10**9
                while not done.is_set():
                    publish_clock(t, 1)
                    t += 10_000_000

            def sim2_count():
                with lock:
                    return sum(1 for _s, st, _t in rows if 1500 * 10**9 < st < 10**18)
            th = threading.Thread(target=clock_thread, daemon=True)
            th.start()
            time.sleep(0.2)
            out["set_true"] = set_sim_time(True)
            out["wall_to_ns"] = time.time_ns()  # ... and before this (the switch back is done)
            # /clock goes on until the node has stepped with it for a while (the test wants
            # 200 states), not for a fixed time a busy machine may not give it.
            qc_peers.wait_until(lambda: sim2_count() >= 300, 15.0)
            done.set()
            th.join()
            time.sleep(0.5)
        out["node_rc"] = node.returncode
        out["node_report"] = qc_peers.last_json_line(node.stdout)
        out["node_stderr"] = node.stderr[-3000:]
    with lock:
        out["rows"] = rows


def switch(T, dp, out) -> None:
    """Road sources switched at run time through parameters (Cyclone mapping)."""
    reader = qc_peers.cyclone_reader(dp, "/quarter_car/state", T.QuarterCarState, qc_peers.ros_qos(depth=20000))
    setp = qc_peers.CycloneServiceClient(dp, "/quarter_car", "set_parameters_atomically", "SetParametersAtomically")
    node = qc_peers.NodeProcess("run", "--json")
    rows, marks = [], []
    with node:
        setp.wait_for_service(15.0)
        qc_peers.wait_until(lambda: reader.get_matched_publications(), 15.0)
        for label, params in (("step", {"road_source": "step", "road_step_height": 0.05, "road_step_start": 0.0}),
                              ("zero", {"road_source": "zero"}),
                              ("iso8608", {"road_source": "iso8608", "road_iso8608_class": "D", "road_seed": 7}),
                              ("bad", {"road_source": "iso8608", "road_iso8608_class": "Z"})):
            rows += collect(reader, time.monotonic() + 0.4)
            t_before = time.time_ns()
            rep = setp.call(parameters=[T.Parameter(name=k, value=qc_peers.param_value(v)) for k, v in params.items()])
            marks.append([label, bool(rep.result.successful), rep.result.reason, time.time_ns(), t_before])
        rows += collect(reader, time.monotonic() + 0.4)
    out["marks"] = marks
    segs = {}
    for i, (label, ok, _reason, t, _t_before) in enumerate(marks):
        end = marks[i + 1][4] if i + 1 < len(marks) else float("inf")
        # states stamped from 20 ms after the call returned until the next call began
        vals = [m.road_displacement for m in rows if t + 20_000_000 <= stamp_of(m) < end]
        segs[label] = [min(vals), max(vals), len(vals)] if vals else None
    out["segments"] = segs
    if os.environ.get("QC_DEBUG_SWITCH"):
        for label, ok, _r, t, _tb in marks:
            near = [(round((stamp_of(m) - t) / 1e6, 1), round(m.road_displacement, 4)) for m in rows
                    if abs(stamp_of(m) - t) < 60_000_000][::5]
            print(label, near, file=sys.stderr)
    out["node_rc"] = node.returncode


def main() -> None:
    qc_peers.assert_loopback_only()
    mode = sys.argv[1]
    T = qc_peers.cyclone_types()
    dp = qc_peers.cyclone_participant()
    out = {"ok": False, "mode": mode}
    modes = {"sim": sim, "lockstep": lockstep, "fast": fast, "diag": diag, "diag_stall": diag_stall,
             "sim_switch": sim_switch, "switch": switch}
    modes[mode](T, dp, out)
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
