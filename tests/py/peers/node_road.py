"""Peer (Cyclone DDS, the role of an rclpy node on rmw_cyclonedds): drive the node's
road through road_profile, with good and bad input, while watching its state stream.

Phases, with the node on `road_source:=topic`:
  follow  8 s  a sine road r = A sin(2 pi f t), samples every 2 ms, sent 200 ms ahead
  bad     1.5 s the same, plus NaN, infinite, out-of-order and far-future samples
  flood   2 s  samples as fast as this process can write them (target >= 20 kHz)
  after   1 s  the sine again
  silence 0.6 s no samples: the road holds, the node warns once
Prints one JSON line with, per phase, the state latency (receive time - stamp) and
rate, the fitted gain and phase of y2 against the road in `follow`, and what was sent.
"""

import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import qc_peers  # noqa: E402
import node_ref  # noqa: E402

A_M = 0.01
F_HZ = 2.0
PERIOD_NS = 2_000_000
# Sent this far ahead of their stamps: a busy host can hold this Python peer back by tens of
# milliseconds, and a sample that arrives after its step is a stale road, not a test of the node.
LEAD_NS = 200_000_000


def flood(last_stamp: int, t0: int, seconds: float) -> None:
    """Writes road samples as fast as it can for `seconds`, in order after `last_stamp`."""
    T = qc_peers.cyclone_types()
    dp = qc_peers.cyclone_participant()
    w = qc_peers.cyclone_writer(dp, "/quarter_car/road_profile", T.RoadProfile)
    qc_peers.wait_until(lambda: w.get_matched_subscriptions(), 15.0)
    time.sleep(0.2)
    s = time.time_ns()
    n = 0
    while time.time_ns() < s + int(seconds * 1e9):
        stamp = max(last_stamp + 1000, time.time_ns() + 20_000_000)
        w.write(T.RoadProfile(header=T.Header(stamp=T.Time(sec=stamp // 1_000_000_000,
                                                           nanosec=stamp % 1_000_000_000)),
                              displacement=A_M * math.sin(2 * math.pi * F_HZ * (stamp - t0) / 1e9)))
        last_stamp = stamp
        n += 1
    qc_peers.emit({"start_ns": s, "end_ns": time.time_ns(), "sent": n, "last_stamp_ns": last_stamp})


def main() -> None:
    qc_peers.assert_loopback_only()
    if len(sys.argv) > 1 and sys.argv[1] == "flood":
        flood(int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]))
        return
    T = qc_peers.cyclone_types()
    dp = qc_peers.cyclone_participant()
    state_reader = qc_peers.cyclone_reader(dp, "/quarter_car/state", T.QuarterCarState,
                                           qc_peers.ros_qos(depth=20000))
    road_writer = qc_peers.cyclone_writer(dp, "/quarter_car/road_profile", T.RoadProfile)
    rows = []
    stop = threading.Event()

    def reader() -> None:
        while not stop.is_set():
            got = qc_peers.take_samples(state_reader, 1024)
            now = time.time_ns()
            for m in got:
                rows.append((now, m.step, m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                             m.road_displacement, m.sprung_displacement,
                             all(math.isfinite(getattr(m, f)) for f in node_ref.FIELDS)))
            if not got:
                time.sleep(0.0005)

    out: dict = {"ok": False, "sent": {}}
    phases = {}
    node = qc_peers.NodeProcess("run", "--wait-for-subscriber", "15", "--json", "--ros-args",
                                "-p", "road_source:=topic")
    with node:
        th = threading.Thread(target=reader, daemon=True)
        th.start()
        qc_peers.wait_until(lambda: road_writer.get_matched_subscriptions(), 15.0)
        qc_peers.wait_until(lambda: len(rows) > 100, 15.0)
        t0 = (time.time_ns() // PERIOD_NS + 30) * PERIOD_NS  # the road's t = 0
        k = 0
        last_stamp = 0

        def send(stamp_ns, r) -> None:
            road_writer.write(T.RoadProfile(
                header=T.Header(stamp=T.Time(sec=stamp_ns // 1_000_000_000,
                                             nanosec=stamp_ns % 1_000_000_000)),
                displacement=r))

        def sine_until(end_ns, bad=False) -> None:
            nonlocal k, last_stamp
            n = 0
            while time.time_ns() < end_ns:
                stamp = t0 + k * PERIOD_NS
                wait = (stamp - LEAD_NS - time.time_ns()) / 1e9
                if wait > 0:
                    time.sleep(wait)
                send(stamp, A_M * math.sin(2 * math.pi * F_HZ * (stamp - t0) / 1e9))
                last_stamp = stamp
                k += 1
                n += 1
                if bad and n % 10 == 0:
                    kind = ("nan", "inf", "out_of_order", "future")[(n // 10) % 4]
                    if kind == "nan":
                        send(stamp, float("nan"))
                    elif kind == "inf":
                        send(stamp, float("-inf"))
                    elif kind == "out_of_order":
                        send(stamp - 5 * PERIOD_NS, 0.5)
                    else:
                        send(time.time_ns() + 10_000_000_000, 0.5)
                    out["sent"][kind] = out["sent"].get(kind, 0) + 1

        def mark(name, start, end) -> None:
            phases[name] = [start, end]

        s = time.time_ns()
        sine_until(s + 8_000_000_000)
        mark("follow", s, time.time_ns())
        s = time.time_ns()
        sine_until(s + 1_500_000_000, bad=True)
        mark("bad", s, time.time_ns())
        # flood: in-order stamps just ahead of now, the sine's values, from a second process
        # (so that this one's state reader does not compete with it for the GIL)
        flooder = subprocess.Popen([sys.executable, __file__, "flood", str(last_stamp), str(t0), "2.0"],
                                 stdout=subprocess.PIPE, text=True, env=dict(os.environ))
        fl_out, _ = flooder.communicate(timeout=60)
        fl = qc_peers.last_json_line(fl_out)
        s, e = fl["start_ns"], fl["end_ns"]
        last_stamp = fl["last_stamp_ns"]
        mark("flood", s, e)
        out["sent"]["flood"] = fl["sent"]
        out["flood_rate_hz"] = fl["sent"] / ((e - s) / 1e9)
        k = (last_stamp - t0) // PERIOD_NS + 1
        s = time.time_ns()
        sine_until(s + 1_000_000_000)
        mark("after", s, time.time_ns())
        s = time.time_ns()
        time.sleep(0.6)
        mark("silence", s, time.time_ns())
        node.stop()
        stop.set()
        th.join(timeout=5)
    out["node_rc"] = node.returncode
    out["node_report"] = qc_peers.last_json_line(node.stdout)
    out["node_stderr"] = node.stderr[-6000:]

    data = sorted(rows, key=lambda r: r[1])
    steps = [r[1] for r in data]
    out["received"] = len(data)
    out["gaps"] = qc_peers.step_gaps(steps)
    out["all_finite"] = all(r[5] for r in data)
    for name, (ps, pe) in phases.items():
        sel = [r for r in data if ps <= r[2] < pe]
        if len(sel) < 2:
            continue
        lat = np.array([(r[0] - r[2]) / 1e6 for r in sel])
        span = (sel[-1][2] - sel[0][2]) / 1e9
        recv_span = (sel[-1][0] - sel[0][0]) / 1e9
        phases[name] = {
            "states": len(sel),
            "steps_per_s_by_stamp": (sel[-1][1] - sel[0][1]) / span if span > 0 else None,
            "steps_per_s_received": (sel[-1][1] - sel[0][1]) / recv_span if recv_span > 0 else None,
            "latency_ms_p50": float(np.percentile(lat, 50)),
            "latency_ms_p99": float(np.percentile(lat, 99)),
            "latency_ms_max": float(lat.max()),
        }
    # gain and phase of y2 over the last 4 s of `follow`
    ps, pe = phases["follow"]["states"] and (t0 + 4_000_000_000, t0 + 8_000_000_000)
    sel = [r for r in data if ps <= r[2] < pe]
    if sel:
        t = np.array([(r[2] - t0) / 1e9 for r in sel])
        basis = np.column_stack([np.sin(2 * np.pi * F_HZ * t), np.cos(2 * np.pi * F_HZ * t),
                                 np.ones_like(t)])
        (a, b, _c), *_ = np.linalg.lstsq(basis, np.array([r[4] for r in sel]), rcond=None)
        (ra, rb, _rc), *_ = np.linalg.lstsq(basis, np.array([r[3] for r in sel]), rcond=None)
        out["road_gain_m"] = math.hypot(ra, rb)
        out["road_phase_deg"] = math.degrees(math.atan2(rb, ra))
        out["gain"] = math.hypot(a, b) / A_M
        out["phase_deg"] = math.degrees(math.atan2(b, a))
        am, bm = node_ref.state_space(node_ref.base_params())
        w = 2 * math.pi * F_HZ
        h = np.linalg.solve(1j * w * np.eye(4) - am, bm)[0]
        out["analytic_gain"] = abs(h)
        out["analytic_phase_deg"] = math.degrees(np.angle(h))
    out["phases"] = phases
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
