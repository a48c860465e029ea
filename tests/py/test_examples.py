"""The rclpy examples in examples/, each run as a user runs it (`python3 examples/X.py ...`,
its own process) against the real node on a loopback-only network, and its output checked
against theory: `quarter-car response --json` (the analytic frequency response).
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402
import qc_peers  # noqa: E402

EXAMPLES = qc_peers.REPO_ROOT / "examples"


def response(f_hz, *design_args):
    """(sprung displacement gain, phase [deg], sprung acceleration gain [1/s^2]) at f_hz."""
    out = subprocess.run([str(qc_peers.qc_bin()), "response", *design_args, "--from-hz", str(f_hz),
                          "--to-hz", str(f_hz), "--step-hz", "1", "--json"],
                         capture_output=True, text=True, check=True)
    o = json.loads(out.stdout)["outputs"]
    return (o["sprung_displacement"]["gain_m_per_m"][0], o["sprung_displacement"]["phase_deg"][0],
            o["sprung_acceleration"]["gain_per_s2"][0])


def run_example(node_args, script, *args, timeout_s=240):
    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/run_example.py", json.dumps(node_args), str(EXAMPLES / script),
                            *map(str, args), timeout_s=timeout_s)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    r = res.json
    assert r["rc"] == 0, r["stderr"]
    return r


def test_stepped_sine_sweep_measures_the_analytic_gain_and_phase():
    # Samples sent 0.5 s ahead (the node takes up to 1 s): on a busy machine this script woke
    # over 50 ms late (the default lead), the node went without those samples and the road it
    # used was 1.4 % low. The road is the script's to deliver in time, not the node's to guess.
    r = run_example(["run"], "stepped_sine_sweep.py", "--frequencies", "0.5,1,3,9",
                    "--settle", "4", "--measure", "2", "--lead", "0.5", "--json")
    out = r["result"]
    assert [row["frequency_hz"] for row in out["sweep"]] == [0.5, 1.0, 3.0, 9.0]
    for row in out["sweep"]:
        f = row["frequency_hz"]
        gain, phase, _ = response(f)
        # the example's own closed form is the CLI's analytic response
        assert row["theory_gain_m_per_m"] == pytest.approx(gain, rel=1e-9)
        assert row["theory_phase_deg"] == pytest.approx(phase, abs=1e-6)
        assert row["samples"] >= 1900, row
        assert row["road_amplitude_m"] == pytest.approx(0.02, rel=0.01), row
        # measured on the live node: the transient left after 4 s is under 1 %
        assert row["gain_m_per_m"] == pytest.approx(gain, rel=0.02), row
        # samples sent ahead, the road linear between them: no hold lag (measured 0.06 deg)
        assert abs(row["phase_deg"] - phase) < 0.5, row
    # the resonance is where the paper puts it: 1 Hz beats 0.5 and 3 Hz
    g = {row["frequency_hz"]: row["gain_m_per_m"] for row in out["sweep"]}
    assert g[1.0] > g[0.5] > g[3.0]


def test_change_parameters_changes_the_ride_as_theory_says():
    c_40 = 2 * 0.4 * math.sqrt(12182.836589701696 * 290.0)  # 40 % damping, Ks of 1 Hz
    r = run_example(["run"], "change_parameters.py",
                    "--set", f"suspension_damping={c_40!r}", "--set", "suspension_stiffness=20000",
                    "--settle", "4", "--measure", "2", "--json")
    out = r["result"]
    assert [s["successful"] for s in out["set"]] == [True, True], out["set"]
    before, _, _ = response(1.0)
    after, _, _ = response(1.0, "--suspension-stiffness", "20000", "--suspension-damping", repr(c_40))
    assert out["before"]["theory_gain_m_per_m"] == pytest.approx(before, rel=1e-9)
    assert out["after"]["theory_gain_m_per_m"] == pytest.approx(after, rel=1e-9)
    assert out["before"]["gain_m_per_m"] == pytest.approx(before, rel=0.015)
    assert out["after"]["gain_m_per_m"] == pytest.approx(after, rel=0.015)
    assert out["after"]["parameters"]["suspension_stiffness"] == 20000.0  # an integer, converted
    assert out["after"]["parameters"]["suspension_damping"] == c_40
    changed = [name for e in out["parameter_events"] for name in e]
    assert "suspension_damping" in changed and "suspension_stiffness" in changed


def test_change_parameters_reports_a_refused_atomic_set_and_nothing_changes():
    r = run_example(["run"], "change_parameters.py", "--atomic",
                    "--set", "sprung_mass=300.0", "--set", "suspension_damping=-1.0",
                    "--settle", "0.5", "--measure", "0.5", "--json")
    out = r["result"]
    assert not any(s["successful"] for s in out["set"])
    reason = out["set"][0]["reason"]
    assert "suspension_damping" in reason and "-1" in reason, reason
    assert out["after"]["parameters"] == out["before"]["parameters"]
    assert out["parameter_events"] == []


def test_record_with_rclpy_then_analyse(tmp_path):
    mcap = tmp_path / "run.mcap"
    r = run_example(["run"], "record_and_analyse.py", "record", mcap, "--duration", "7", "--json")
    assert r["result"]["messages"] > 6000
    info = subprocess.run([str(qc_peers.qc_bin()), "info", str(mcap)], capture_output=True,
                          text=True)
    assert info.returncode == 0 and "/quarter_car/state" in info.stdout, info.stderr
    # rosbags reads it as a rosbag2 bag (what `ros2 bag` tools expect of an MCAP file)
    from rosbags.highlevel import AnyReader
    with AnyReader([mcap]) as bag:
        (con,) = bag.connections
        assert (con.topic, con.msgtype, con.msgcount) == (
            "/quarter_car/state", "quarter_car_msgs/msg/QuarterCarState", r["result"]["messages"])
        first = bag.deserialize(next(iter(bag.messages()))[2], con.msgtype)
        assert first.header.frame_id == "quarter_car"
    # and Foxglove's readers (@mcap/core, @foxglove/rosmsg2-serialization: tests/js) decode it
    fox = subprocess.run(["node", str(qc_peers.REPO_ROOT / "tests" / "js" / "read_mcap.mjs"),
                          str(mcap)], capture_output=True, text=True)
    assert fox.returncode == 0, fox.stderr
    fox = json.loads(fox.stdout)
    assert fox["mismatches"] == 0
    assert fox["topics"]["/quarter_car/state"]["count"] == r["result"]["messages"]
    a = json.loads(subprocess.run([sys.executable, str(EXAMPLES / "record_and_analyse.py"),
                                   "analyse", str(mcap), "--skip", "4", "--json"],
                                  capture_output=True, text=True, check=True).stdout)
    gain, phase, acc_gain = response(1.0)
    assert a["lost_steps"] == 0 and a["rate_hz"] == pytest.approx(1000, rel=0.01)
    assert a["road_frequency_hz"] == pytest.approx(1.0, rel=1e-3)
    assert a["road_amplitude_m"] == pytest.approx(0.02, rel=1e-3)
    assert a["sprung_gain_m_per_m"] == pytest.approx(gain, rel=0.015)
    assert a["rms_sprung_acceleration_m_per_s2"] == pytest.approx(acc_gain * 0.02 / math.sqrt(2),
                                                                 rel=0.02)


def test_analyse_reads_the_nodes_own_recording(tmp_path, run_in_netns):
    node_support.require_node_binary()
    mcap = tmp_path / "fast.mcap"
    res = run_in_netns([str(qc_peers.qc_bin()), "run", "--clock", "fast", "--duration", "20",
                        "--record", str(mcap), "--json"], timeout_s=60)
    assert res.returncode == 0 and res.json, res.describe()
    drops = res.json["record_drops"]
    a = json.loads(subprocess.run([sys.executable, str(EXAMPLES / "record_and_analyse.py"),
                                   "analyse", str(mcap), "--skip", "10", "--json"],
                                  capture_output=True, text=True, check=True).stdout)
    gain, phase, acc_gain = response(1.0)
    assert a["messages"] + drops == 20000 and a["lost_steps"] <= drops, (a, drops)
    if drops:
        # Known (src/node): in fast mode the loop can outrun the recorder, which then drops
        # states (counted as record_drops), so the file is not the whole run.
        pytest.xfail(f"the node dropped {drops} of 20000 states from its fast-mode recording")
    assert a["messages"] == 20000 and a["lost_steps"] == 0
    assert a["road_frequency_hz"] == pytest.approx(1.0, rel=1e-6)
    # simulated time, no transport: the model's exactness (transient e^-11.5 after 10 s)
    assert a["sprung_gain_m_per_m"] == pytest.approx(gain, rel=1e-4)
    assert a["sprung_phase_deg"] == pytest.approx(phase, abs=0.05)
    assert a["rms_sprung_acceleration_m_per_s2"] == pytest.approx(acc_gain * 0.02 / math.sqrt(2),
                                                                 rel=1e-3)


def lsim_sprung(t_s, r_m, m2=290.0, m1=59.0, ks=12182.836589701696, c=751.8534549778692,
                kw=190000.0):
    """y2 of the paper's model from rest, the road linear between samples (SciPy's lsim)."""
    import numpy as np
    from scipy.signal import lsim

    # state (y2, y1, y2', y1'), input r
    a = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-ks / m2, ks / m2, -c / m2, c / m2],
                  [ks / m1, -(ks + kw) / m1, c / m1, -c / m1]])
    b = np.array([[0], [0], [0], [kw / m1]])
    cm = np.array([[1, 0, 0, 0]])
    _t, y, _x = lsim((a, b, cm, np.zeros((1, 1))), r_m, t_s, interp=True)
    return y


def test_hil_lock_step_is_deterministic_and_matches_an_independent_simulation(tmp_path):
    import numpy as np

    node = ["run", "--clock", "lock-step", "--ros-args", "-p", "road_source:=topic"]
    runs = []
    for i in range(2):
        csv = tmp_path / f"hil{i}.csv"
        r = run_example(node, "hil_lock_step.py", "--road", "step", "--amplitude", "0.01",
                        "--steps", "3000", "--json", "--csv", csv)
        runs.append((r["result"], np.genfromtxt(csv, delimiter=",", names=True)))
    (a, data), (b, _) = runs
    assert a["states"] == 3000 and a["steps"] == [1, 3000] and a["stamps_match_samples"]
    assert a["digest"] == b["digest"], "two lock-step runs of the same input differ"
    # SciPy from rest at t = 0, the road linear between samples at k ms; over the first step
    # (no sample before it) the node holds the first sample.
    t = np.concatenate([[0.0], data["time_s"]])
    r = np.concatenate([data["road_displacement"][:1], data["road_displacement"]])
    y2 = lsim_sprung(t, r)[1:]
    assert np.max(np.abs(y2 - data["sprung_displacement"])) < 1e-12  # measured: 7e-16 m
    assert a["peak_sprung_displacement_m"] == pytest.approx(float(np.max(y2)), rel=1e-6)


def test_sim_control_harness_runs_the_damping_cases_against_one_node():
    r = run_example(["run", "--paused", "--clock", "fast"], "sim_control_harness.py", "--json")
    cases = r["result"]["cases"]
    assert [c["damping_ratio"] for c in cases] == [0.1, 0.2, 0.4, 1.0, 2.0]
    for c in cases:
        zeta = c["damping_ratio"]
        gain, _, _ = response(1.0, "--damping-ratio", repr(zeta))
        assert c["theory_gain_m_per_m"] == pytest.approx(gain, rel=1e-9), c
        assert c["states"] == 25000, c  # exactly the steps asked for, after each reset
        # each case from rest on one node: 20 s settle, 5 s measured, at 1 kHz
        assert abs(c["gain_m_per_m"] - gain) < 1e-4, c
