"""A semi-active (skyhook) damper in the live node, selected at start with `-p`, against
a batch `simulate --suspension skyhook` of the same sine road and damper (read with the
mcap-ros2 reader), through a real rclpy peer; refused damper changes through the parameter
services change nothing; an accepted switch to passive keeps the state (the passive
reference model of peers/node_ref.py, started from the node's last skyhook state,
reproduces every later state)."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.reader import read_ros2_messages

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402
import node_ref  # noqa: E402
import node_semi_active as peer  # noqa: E402

DT_S = 1e-3
# The node's road is A sin(2 pi f t) at each step's start, middle and end; the batch sine
# rotates a phasor (agreeing with sin to ~1e-12 relative, src/sim.rs), so the two runs
# differ by road rounding only: the states agree to that rounding, amplified by the
# dynamics (measured: see the test's print), far inside this bar.
TOLERANCE = 1e-11  # relative to each field's largest magnitude over the run (measured 1.1e-13)


@pytest.fixture(scope="module")
def run():
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/node_semi_active.py", timeout_s=150)
    print(res.describe(tail_chars=1500))
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    return res.json


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    import qc_peers

    path = tmp_path_factory.mktemp("semi") / "skyhook.mcap"
    d = peer.DAMPER
    cmd = [str(qc_peers.qc_bin()), "simulate", "--suspension", d["suspension_mode"],
           "--min-damping", str(d["min_damping"]), "--max-damping", str(d["max_damping"]),
           "--sky-damping", str(d["sky_damping"]), "--frequency", "1", "--amplitude", "0.02",
           "--settle", "0", "--cycles", str(peer.STEPS // 1000), "--out", str(path)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=60)
    states = {}
    for m in read_ros2_messages(str(path), topics=["/quarter_car/state"]):
        states[m.ros_msg.step] = [getattr(m.ros_msg, f) for f in node_ref.FIELDS]
    assert len(states) == peer.STEPS
    return states


def test_start_parameters_select_the_skyhook_damper(run):
    assert run["at_start"] == peer.DAMPER


def test_refused_damper_changes_name_parameter_and_value_and_change_nothing(run):
    want = {"mode=moon": ("suspension_mode", "moon"), "c_max<c_min": ("max_damping", "100"),
            "c_max unstable": ("max_damping", "10000000"), "c_sky<0": ("sky_damping", "-1"),
            "atomic: groundhook with c_min<0": ("min_damping", "-5")}
    assert [label for label, _ in run["calls"]] == list(want)
    for label, results in run["calls"]:
        (ok, reason), = results
        name, value = want[label]
        assert not ok and name in reason and value in reason, (label, reason)
    assert "unstable" in dict(run["calls"])["c_max unstable"][0][1]
    assert run["after_refused"] == peer.DAMPER


def test_node_skyhook_states_are_the_batch_skyhook_run(run, batch):
    sw = run["switch"]
    assert sw["results"] == [[True, ""]] and run["after_switch"] == {"suspension_mode": "passive"}
    rows = {r[0]: r[2:] for r in run["rows"]}
    t0_ns = run["rows"][0][1] - run["rows"][0][0] * 1_000_000
    # Steps stamped before the switch request was sent ran with skyhook throughout, and
    # with every refused change in between.
    before = [k for k in rows if t0_ns + k * 1_000_000 < sw["t_before_ns"]]
    assert len(before) > 6000, len(before)
    node = np.array([rows[k] for k in before])
    ref = np.array([batch[k] for k in before])
    scale = np.abs(ref).max(axis=0)
    worst = (np.abs(node - ref).max(axis=0) / scale).max()
    print(f"node vs batch skyhook over {len(before)} steps: worst {worst:.2e} of each field's range")
    assert worst < TOLERANCE


def test_the_switch_to_passive_keeps_the_state(run, batch):
    rows = {r[0]: r[2:] for r in run["rows"]}
    steps = sorted(rows)
    assert steps == list(range(steps[0], steps[-1] + 1)), "a gap in the received steps"
    params = node_ref.base_params()
    road = lambda t: 0.02 * math.sin(2 * math.pi * t)  # noqa: E731
    f = {name: i for i, name in enumerate(node_ref.FIELDS)}

    # One model (its matrix exponential is the slow part), its state set for each step.
    m = node_ref.RefModel(params, DT_S)

    def passive_step_reproduces(k):
        prev = rows[k - 1]
        m.x = np.array([prev[f["sprung_displacement"]], prev[f["unsprung_displacement"]],
                        prev[f["sprung_velocity"]], prev[f["unsprung_velocity"]]])
        want = m.step(road((k - 1) * DT_S), road((k - 0.5) * DT_S), road(k * DT_S))
        return all(abs(want[n] - rows[k][f[n]]) <= 1e-9 * max(1.0, abs(want[n])) for n in node_ref.FIELDS)

    # The first step stepped passively: every step before it is the skyhook run's, every
    # one from it on is one passive step from the node's previous state.
    passive = {k: passive_step_reproduces(k) for k in steps[1:]}
    first = next(k for k in steps[1:] if passive[k])
    assert all(passive[k] for k in steps if k > first)
    assert all(not passive[k] for k in steps[1:] if k < first)
    skyhook = np.array([rows[k] for k in steps if k < first])
    ref = np.array([batch[k] for k in steps if k < first])
    assert (np.abs(skyhook - ref).max(axis=0) / np.abs(ref).max(axis=0)).max() < TOLERANCE
    print(f"switched to passive at step {first} of {steps[-1]}")
    assert 7000 < first < steps[-1]


def test_a_skyhook_node_recording_replays_bit_identically(run_in_netns, tmp_path):
    """`replay` and `run --replay` take the damper from the recording's parameter metadata."""
    import json
    import qc_peers

    rec, again = tmp_path / "skyhook.mcap", tmp_path / "again.mcap"
    args = ["--ros-args"] + [a for k, v in peer.DAMPER.items() for a in ("-p", f"{k}:={v}")]
    res = run_in_netns([qc_peers.qc_bin(), "run", "--clock", "fast", "--steps", "5000", "--record", rec, "--json", *args])
    assert res.returncode == 0, res.describe()
    out = subprocess.run([str(qc_peers.qc_bin()), "replay", str(rec), "--json"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["compared_states"] == 5000 and report["bit_identical_states"] == 5000, report
    # The live node replaying it runs the same damper.
    res = run_in_netns([qc_peers.qc_bin(), "run", "--replay", rec, "--clock", "fast", "--record", again, "--json"])
    assert res.returncode == 0, res.describe()
    states = lambda p: {m.ros_msg.step: [getattr(m.ros_msg, f) for f in node_ref.FIELDS]  # noqa: E731
                        for m in read_ros2_messages(str(p), topics=["/quarter_car/state"])}
    assert states(again) == states(rec)
