"""Simulation control in the recording (issue 14, item 3), on a real node recording made under
an rclpy harness (peers/node_sim_record.py: step, reset the state, step, change the damping,
reset state and time, step, play, pause, step, quit):

- `quarter-car info` lists every pause, play, stepping request and reset, in order, in its
  text and in `--json` (new keys only);
- `quarter-car replay` and `quarter-car run --replay` reproduce it bit for bit, step for step,
  across both resets (states read with the PyPI mcap reader, independent of ours), the pause
  being no lost data;
- `quarter-car analyze` starts a new segment at each reset: the three 1 Hz segments give the
  gains of H(jw) = (jw I - A)^-1 B (NumPy) within 1e-6, the usual bar.
"""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_ref  # noqa: E402
import node_support  # noqa: E402

FIELDS = ("road_displacement", "sprung_displacement", "unsprung_displacement", "sprung_velocity",
          "unsprung_velocity", "sprung_acceleration", "unsprung_acceleration", "suspension_travel",
          "tire_deflection")
DAMPING_40_PERCENT_N_S_PER_M = 1503.7069099557384


def states(path) -> dict[int, tuple[int, bytes]]:
    """step -> (stamp [ns], the nine values as their IEEE bytes), by the PyPI mcap reader."""
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
        for _, c, _, d in reader.iter_decoded_messages():
            if c.topic == "/quarter_car/state":
                assert d.step not in out, f"step {d.step} twice"
                out[d.step] = (d.header.stamp.sec * 10**9 + d.header.stamp.nanosec,
                               struct.pack("<9d", *(getattr(d, k) for k in FIELDS)))
    return out


@pytest.fixture(scope="module")
def driven(tmp_path_factory):
    import qc_peers

    node_support.require_node_binary()
    d = tmp_path_factory.mktemp("simrec")
    rec, again = d / "driven.mcap", d / "again.mcap"
    res = qc_peers.run_peer("peers/node_sim_record.py", str(rec), str(again), timeout_s=300)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    out = res.json
    assert [c[1] for c in out["calls"]] == [1] * 10, out["calls"]
    assert out["node_exited_by_itself"] and out["node_rc"] == 0, out["node_stderr_tail"]
    return {"rec": rec, "again": again, "peer": out, "states": states(rec)}


def qc_json(node_binary, *args) -> dict:
    import subprocess

    p = subprocess.run([str(node_binary), *map(str, args), "--json"], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def pause_step(events) -> int:
    return next(e["step"] for e in events if e["event"] == "pause")


def test_info_lists_pauses_plays_steps_and_resets_in_order(driven, node_binary):
    import subprocess

    info = qc_json(node_binary, "info", driven["rec"])
    ev = info["simulation_control"]
    paused_at = pause_step(ev)
    assert paused_at >= 90000, "played (a moment, however many steps the machine took) then paused"
    steps = lambda first, last, asked: {"event": "steps", "request": "StepSimulation",  # noqa: E731
                                        "asked": asked, "taken": asked, "first_step": first,
                                        "last_step": last, "cancelled": False}
    got = [{k: v for k, v in e.items() if k not in ("log_time_s", "simulation_state")} for e in ev]
    assert got == [
        {"step": 30000, **steps(1, 30000, 30000)},
        {"step": 30000, "event": "reset", "state": True, "time": False},
        {"step": 60000, **steps(30001, 60000, 30000)},
        {"step": 60000, "event": "reset", "state": True, "time": True},
        {"step": 90000, **steps(60001, 90000, 30000)},
        {"step": 90000, "event": "play"},
        {"step": paused_at, "event": "pause"},
        {"step": paused_at + 1000, **steps(paused_at + 1, paused_at + 1000, 1000)},
        {"step": paused_at + 1000, "event": "quit"},
    ]
    assert [e["simulation_state"] for e in ev][:6] == ["PAUSED"] * 5 + ["PLAYING"]
    # The rest of the --json contract is untouched: the pause is no gap in `step`.
    assert info["steps"]["gap_count"] == 0 and info["steps"]["last_step"] == paused_at + 1000
    assert len(driven["states"]) == paused_at + 1000
    text = subprocess.run([str(node_binary), "info", str(driven["rec"])], capture_output=True,
                          text=True, check=True).stdout
    print(text)
    assert ("simulation control (9 events: 1 pauses, 1 plays, 4 stepping requests taking "
            "91000 steps, 2 resets)") in text
    assert "at step      30000  PAUSED    reset: state\n" in text
    assert "at step      60000  PAUSED    reset: state and time\n" in text
    assert (f"at step {paused_at + 1000:>10}  PAUSED    StepSimulation: 1000 of 1000 steps taken, "
            f"steps {paused_at + 1} to {paused_at + 1000}\n") in text


def test_the_recording_has_both_resets_in_its_states(driven):
    """What the replay has to reproduce: at rest after each reset, and after the time reset
    the stamps start again from one period (the node owns time under `fast`)."""
    s = driven["states"]
    first = s[1][1]
    assert s[30001][1] == first, "after SCOPE_STATE the first step from rest, bit for bit"
    assert s[60001][0] == 1_000_000 and s[60000][0] == 60000 * 1_000_000
    assert s[60001][1] != first, "the damping changed before this reset"


def test_batch_replay_reproduces_it_bit_for_bit(driven, node_binary, tmp_path):
    out = tmp_path / "replayed.mcap"
    r = qc_json(node_binary, "replay", driven["rec"], "--out", out)
    want = driven["states"]
    assert r["steps"] == len(want)
    assert r["compared_states"] == r["bit_identical_states"] == len(want), r
    got = states(out)
    assert sorted(got) == sorted(want)
    assert all(got[k][1] == want[k][1] for k in want), "every value, every step"


def test_the_live_replay_reproduces_it_bit_for_bit(driven):
    peer = driven["peer"]
    assert peer["replay_exited_by_itself"] and peer["replay_rc"] == 0, peer["replay_stderr_tail"]
    rep = peer["replay_report"]
    assert rep["replay_late_inputs"] == 0, rep
    want, got = driven["states"], states(driven["again"])
    assert sorted(got) == sorted(want), "every step, no gap, none more"
    assert all(got[k][1] == want[k][1] for k in want), "every value, every step"
    # The time reset too: the replaying node owns time under `fast`.
    assert got[60001][0] == want[60001][0] == 1_000_000


def test_analyze_starts_a_new_segment_at_each_reset(driven, node_binary):
    a = qc_json(node_binary, "analyze", driven["rec"])
    assert a["method"] == "stepped_sine"
    segs = a["segments"]
    assert len(segs) == 3, (a["excluded"], a["notes"])
    assert sum("reset the state after step" in n for n in a["notes"]) == 2, a["notes"]
    assert abs(a["dt_s"] - 1e-3) < 1e-12, "the time base despite the time reset"
    base = node_ref.base_params()
    for seg, damping in zip(segs, [base["suspension_damping"]] * 2 + [DAMPING_40_PERCENT_N_S_PER_M]):
        assert round(seg["frequency_hz"], 6) == 1.0
        A, B = node_ref.state_space({**base, "suspension_damping": damping})
        w = 2 * np.pi
        x = np.linalg.solve(1j * w * np.eye(4) - A, B)
        h = abs(x[0])
        gain = seg["outputs"]["sprung_displacement"]["gain_m_per_m"]
        assert abs(gain - h) < 1e-6 * h, (seg, h)


def test_the_live_replays_own_recording_marks_the_resets_and_replays_again(driven, node_binary):
    """The replaying node announces the recorded events on /diagnostics, so its own recording
    lists them and replays bit for bit in its turn (a replay of a replay)."""
    want = qc_json(node_binary, "info", driven["rec"])["simulation_control"]
    got = qc_json(node_binary, "info", driven["again"])["simulation_control"]
    strip = lambda ev: [{k: v for k, v in e.items() if k != "log_time_s"} for e in ev]  # noqa: E731
    assert strip(got) == strip(want)
    r = qc_json(node_binary, "replay", driven["again"])
    assert r["compared_states"] == r["bit_identical_states"] == len(driven["states"]), r
