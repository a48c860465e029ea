"""`quarter-car analyze` checked by an independent reader and estimator: the recordings are decoded
with `mcap-ros2-support` (the schema in the file, not our code), the gains re-estimated with NumPy
(least-squares sine fit) and SciPy (Welch H1) over the same windows, and both compared with the
binary's JSON and with the analytic response."""

import json
import subprocess

import numpy as np
from mcap_ros2.reader import read_ros2_messages
from scipy import signal


def qc(node_binary, *args):
    out = subprocess.run([str(node_binary), *args], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout


def states(path):
    rows = [(m.ros_msg.step, m.ros_msg.road_displacement, m.ros_msg.sprung_displacement, m.ros_msg.sprung_acceleration)
            for m in read_ros2_messages(str(path), topics=["/quarter_car/state"])]
    a = np.array(rows, dtype=float)
    return a[:, 0].astype(np.int64), a[:, 1], a[:, 2], a[:, 3]


def test_stepped_sine_gains_agree_with_an_independent_fit(node_binary, tmp_path):
    rec = tmp_path / "sweep.mcap"
    qc(node_binary, "simulate", "--frequency", "0.5,1,3,9,20", "--cycles", "4", "--out", str(rec))
    a = json.loads(qc(node_binary, "analyze", str(rec), "--json"))
    step, r, y2, acc = states(rec)
    dt = a["dt_s"]
    for seg in a["segments"]:
        sel = (step >= seg["fit_first_step"]) & (step <= seg["fit_last_step"])
        t = step[sel] * dt
        w = 2 * np.pi * seg["frequency_hz"]
        basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
        def phasor(y):
            c, *_ = np.linalg.lstsq(basis, y, rcond=None)
            return complex(c[0], c[1])
        h = phasor(y2[sel]) / phasor(r[sel])
        ours = seg["outputs"]["sprung_displacement"]
        assert abs(abs(h) - ours["gain_m_per_m"]) < 1e-7 * abs(h), (seg["frequency_hz"], abs(h), ours)
        assert abs(ours["relative_gain_error"]) < 1e-3
        ha = phasor(acc[sel]) / phasor(r[sel])
        assert abs(abs(ha) - seg["outputs"]["sprung_acceleration"]["gain_per_s2"]) < 1e-7 * abs(ha)


def test_chirp_h1_agrees_with_scipy(node_binary, tmp_path):
    rec = tmp_path / "chirp.mcap"
    qc(node_binary, "simulate-road", "--road", "chirp", "--duration", "400", "--out", str(rec))
    a = json.loads(qc(node_binary, "analyze", str(rec), "--json"))
    spec = a["spectra"][0]
    assert spec["skipped_s"] == 0 and spec["from_rest"]
    nperseg = round(spec["segment_s"] / a["dt_s"])
    _, r, y2, _ = states(rec)
    pad = np.zeros(nperseg // 2)
    kw = dict(fs=1 / a["dt_s"], window="hann", nperseg=nperseg, noverlap=nperseg // 2, detrend="constant")
    f, grr = signal.welch(np.concatenate([pad, r]), **kw)
    _, gry = signal.csd(np.concatenate([pad, r]), np.concatenate([pad, y2]), **kw)
    _, gyy = signal.welch(np.concatenate([pad, y2]), **kw)
    idx = np.rint(np.array(spec["frequency_hz"]) / (f[1] - f[0])).astype(int)
    ours = np.array(spec["outputs"]["sprung_displacement"]["gain_m_per_m"])
    np.testing.assert_allclose(np.abs(gry / grr)[idx], ours, rtol=1e-9)
    np.testing.assert_allclose((np.abs(gry) ** 2 / (grr * gyy))[idx], spec["outputs"]["sprung_displacement"]["coherence"], atol=1e-9)
    analytic = np.array(spec["outputs"]["sprung_displacement"]["analytic_gain_m_per_m"])
    coherent = np.array(spec["outputs"]["sprung_displacement"]["coherence"]) > 0.99
    assert coherent.sum() > 50
    assert np.max(np.abs(ours[coherent] / analytic[coherent] - 1)) < 0.02


def test_a_live_node_sweep_recording_analyses_to_the_theory(run_in_netns, node_binary, tmp_path):
    """What a user does after a HIL sweep: the node runs a stepped sine (`road_source: sweep`,
    changing frequency mid-run without a restart, so every segment starts from the previous
    one's motion), records it, and `analyze` reads the node's recording. Its gains must match
    H(jw) = (jw I - A)^-1 B of the paper's equations, computed here with NumPy, and a NumPy
    least-squares fit of the states mcap-ros2-support decodes over the window `analyze` chose."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
    import node_ref

    rec = tmp_path / "node_sweep.mcap"
    freqs_hz = [0.7, 3.0, 9.6, 15.0]
    node = run_in_netns([node_binary, "run", "--clock", "fast", "--steps", "80000", "--record", rec, "--json",
                         "--ros-args", "-p", "road_source:=sweep",
                         "-p", f"road_sweep_frequencies:={freqs_hz}", "-p", "road_sweep_dwell:=20.0"], timeout_s=120)
    assert node.returncode == 0, node.stderr
    assert node.json["record_states_written"] == 80000 and node.json["record_drops"] == 0
    a = json.loads(qc(node_binary, "analyze", str(rec), "--json"))
    assert a["method"] == "stepped_sine"
    assert [round(s["frequency_hz"], 6) for s in a["segments"]] == freqs_hz

    A, B = node_ref.state_space(node_ref.base_params())
    step, r, y2, acc = states(rec)
    dt = a["dt_s"]
    for seg in a["segments"]:
        w = 2 * np.pi * seg["frequency_hz"]
        x = np.linalg.solve(1j * w * np.eye(4) - A, B)  # [y2, y1, y2', y1'] per unit road
        theory = {"sprung_displacement": x[0], "unsprung_displacement": x[1],
                  "suspension_travel": x[0] - x[1], "tire_deflection": x[1] - 1.0,
                  "sprung_acceleration": 1j * w * x[2]}
        for name, h in theory.items():
            ours = seg["outputs"][name]
            gain = ours.get("gain_m_per_m", ours.get("gain_per_s2"))
            assert abs(gain - abs(h)) < 1e-6 * abs(h), (seg["frequency_hz"], name, gain, abs(h))
            assert abs(ours["phase_deg"] - np.degrees(np.angle(h))) < 1e-4, (seg["frequency_hz"], name)
        sel = (step >= seg["fit_first_step"]) & (step <= seg["fit_last_step"])
        t = step[sel] * dt
        basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
        phasor = lambda y: complex(*np.linalg.lstsq(basis, y, rcond=None)[0][:2])  # noqa: E731
        assert abs(abs(phasor(y2[sel]) / phasor(r[sel])) - abs(theory["sprung_displacement"])) < 1e-6 * abs(theory["sprung_displacement"])
        assert abs(abs(phasor(acc[sel]) / phasor(r[sel])) - abs(theory["sprung_acceleration"])) < 1e-6 * abs(theory["sprung_acceleration"])


def test_the_default_sweep_dwell_measures_every_segment_to_1e_6(run_in_netns, node_binary, tmp_path):
    """The node's `sweep` road at its default dwell (`road_sweep_dwell` not set), from its lowest
    default frequency (0.5 Hz, the slowest to settle) up: `analyze` settles every segment by the
    model's rule, fits at least two whole cycles, warns about none, and every gain is within 1e-6
    of H(jw) = (jw I - A)^-1 B computed here with NumPy. Stopped half-way into one more frequency,
    the recording says which frequencies it never measured."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
    import node_ref

    rec = tmp_path / "node_default_sweep.mcap"
    freqs_hz = [0.5, 1.0, 9.0, 20.0]
    dwell_s = 25.0  # the documented default (docs/ros2.md), not passed to the node
    steps = int(round(len(freqs_hz) * dwell_s / 1e-3))
    node = run_in_netns([node_binary, "run", "--clock", "fast", "--steps", str(steps), "--record", rec, "--json",
                         "--ros-args", "-p", "road_source:=sweep",
                         "-p", f"road_sweep_frequencies:={freqs_hz + [12.0]}"], timeout_s=240)
    assert node.returncode == 0, node.stderr
    assert node.json["record_drops"] == 0
    a = json.loads(qc(node_binary, "analyze", str(rec), "--json"))
    assert [round(s["frequency_hz"], 6) for s in a["segments"]] == freqs_hz, a["excluded"]
    assert a["warnings"] == [], a["warnings"]
    assert any("not measured" in n and "12" in n for n in a["notes"]), a["notes"]
    A, B = node_ref.state_space(node_ref.base_params())
    for seg in a["segments"]:
        assert seg["warning"] is None and seg["cycles"] >= 2, seg
        assert seg["settle_rule"].startswith("model"), seg["settle_rule"]
        w = 2 * np.pi * seg["frequency_hz"]
        x = np.linalg.solve(1j * w * np.eye(4) - A, B)
        for name, h in {"sprung_displacement": x[0], "sprung_acceleration": 1j * w * x[2],
                        "suspension_travel": x[0] - x[1]}.items():
            ours = seg["outputs"][name]
            gain = ours.get("gain_m_per_m", ours.get("gain_per_s2"))
            assert abs(gain - abs(h)) < 1e-6 * abs(h), (seg["frequency_hz"], name, gain, abs(h))
