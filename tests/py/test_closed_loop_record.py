"""Closed-loop recordings read back (INTERFACE.md "Closing the loop", issue 13 item 4): `info`,
`metrics --recording` and `analyze` say which mode ran from which step, how many commands,
the force or damping applied and the loop delay; `run --replay` repeats the run bit for bit,
a run-time switch of suspension_mode included.

Recordings are made by the node closed over DDS by a real rclpy controller
(examples/closed_loop.py, or tests/py/peers/closed_loop_switch.py for the switches), in
lock-step. Independent truth: the files as the PyPI mcap readers read them (mcap,
mcap-ros2-support), and the node's loop rules computed here from those: a command whose
log_time is the stamp of state k applies from step k + 1, held until the next one; its delay
is its first applied step minus the step it answers; a mode switch forgets the held command.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages

sys.path.insert(0, str(Path(__file__).resolve().parent))
import qc_peers  # noqa: E402
from test_examples import run_example  # noqa: E402

FIELDS = ["road_displacement", "sprung_displacement", "unsprung_displacement",
          "sprung_velocity", "unsprung_velocity", "sprung_acceleration",
          "unsprung_acceleration", "suspension_travel", "tire_deflection"]
MIN_DAMPING, MAX_DAMPING = 300.0, 5000.0  # the node's defaults


def qc(*args):
    p = subprocess.run([str(qc_peers.qc_bin()), *map(str, args)], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return p.stdout


def qc_json(*args):
    return json.loads(qc(*args, "--json"))


def recorded(path, topic):
    return [(m.log_time_ns, m.ros_msg) for m in read_ros2_messages(str(path), topics=[topic])]


def stamp_ns(m):
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def mode_records(path):
    with open(path, "rb") as f:
        return [m.metadata for m in make_reader(f).iter_metadata() if m.name == "suspension_mode"]


def expected_closed_loop(path):
    """The loop's rules over the file as the PyPI readers read it (lock-step: nothing stale)."""
    states = [m for _, m in recorded(path, "/quarter_car/state")]
    commands = recorded(path, "/quarter_car/actuator_command")
    modes = sorted(((int(m["from_step"]), m["mode"]) for m in mode_records(path)))
    step_of_stamp = {stamp_ns(s): s.step for s in states}
    taken_after = [step_of_stamp.get(t, 0) for t, _ in commands]
    delays, force, damping = [], [], []
    ci, latest, measured, mode, mi = 0, None, False, None, 0
    for s in states:
        while mi < len(modes) and modes[mi][0] <= s.step:
            if mode is not None and mode != modes[mi][1]:
                latest, measured = None, False
            mode = modes[mi][1]
            mi += 1
        while ci < len(commands) and taken_after[ci] < s.step:
            latest, measured = commands[ci][1], False
            ci += 1
        if latest is None:
            continue
        if not measured:
            measured = True
            if latest.step != 0:  # 0: "not known", taken without a delay
                delays.append(s.step - latest.step)
        if mode == "semi_active":
            damping.append(min(max(latest.damping, MIN_DAMPING), MAX_DAMPING))
        else:
            force.append(latest.force)
    return states, commands, modes, delays, force, damping


def check_info(path):
    states, commands, modes, delays, force, damping = expected_closed_loop(path)
    info = qc_json("info", path)
    cl = info["closed_loop"]
    assert [(m["from_step"], m["mode"]) for m in cl["modes"]] == modes, cl["modes"]
    assert cl["commands"] == len(commands), cl
    d = sorted(delays)
    rank = lambda q: d[max(math.ceil(q * len(d)), 1) - 1]  # noqa: E731 (the node's rule)
    assert cl["delay"]["commands_measured"] == len(d), cl["delay"]
    assert (cl["delay"]["p50_steps"], cl["delay"]["p99_steps"], cl["delay"]["max_steps"]) \
        == (rank(0.5), rank(0.99), d[-1]), cl["delay"]
    assert cl["delay"]["one_step"] == d.count(1) and cl["delay"]["two_steps"] == d.count(2)
    assert cl["delay"]["one_step_share"] == pytest.approx(d.count(1) / len(d))
    for key, values in (("force_n", force), ("damping_n_s_per_m", damping)):
        if not values:
            assert cl[key] is None, cl
            continue
        rms = math.sqrt(sum(v * v for v in values) / len(values))
        got = cl[key]
        assert got["steps"] == len(values), (key, got)
        assert (got["min"], got["max"]) == (min(values), max(values)), (key, got)
        assert got["rms"] == pytest.approx(rms, rel=1e-12), (key, got)
    text = qc("info", path)
    assert "closed loop" in text and "delay      p50" in text, text
    return states, cl


def every_command_counted(rep):
    """Every command the node received (or a replay took from its recording) is counted once:
    applied, superseded, refused, dropped in a flood, or never applied."""
    assert rep["commands_received"] + rep["commands_replayed"] == rep["commands_applied"] \
        + rep["commands_superseded"] + rep["commands_rejected"] \
        + rep["commands_dropped_queue_full"] + rep["commands_never_applied"], rep


def changed(path, name):
    """The values of parameter `name` in the file's /parameter_events, in order."""
    out = []
    for _, e in recorded(path, "/parameter_events"):
        for p in e.changed_parameters:
            if p.name == name:
                v = p.value
                out.append(v.string_value if v.type == 4 else v.double_value)
    return out


def replaying_node_parameters(path, *steps):
    """What a node replaying `path` (paused, stepped to each of `steps` in turn through
    ~/step_simulation) answers to get_parameters for suspension_mode and command_timeout, and
    the changes of them it announced on /parameter_events (an rclpy peer asks)."""
    res = qc_peers.run_peer("peers/closed_loop_replay_params.py", str(path),
                            *map(str, steps), timeout_s=180)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    return res.json["answers"], res.json["events"]


def log_time_span_is_the_steps(path, states, diagnostics=True):
    """info's time line runs from the loop's start (its first parameter set, at the stamp
    before state 1) to the last state: /diagnostics and /parameter_events are logged at the
    loop's time under `--clock fast` and lock-step, not at the wall clock's."""
    info = qc_json("info", path)
    stamps = sorted(stamp_ns(s) for s in states)
    period_ns = stamps[1] - stamps[0]
    topics = {t["topic"]: t["message_count"] for t in info["topics"]}
    if diagnostics:  # (a run shorter than --diagnostics-period has none)
        assert topics.get("/diagnostics", 0) >= 1, topics
    assert info["start_time_s"] == pytest.approx((stamps[0] - period_ns) * 1e-9, abs=1e-9), info
    assert info["end_time_s"] == pytest.approx(stamps[-1] * 1e-9, abs=1e-9), info
    for log_ns, _ in recorded(path, "/diagnostics"):
        assert stamps[0] - period_ns <= log_ns <= stamps[-1], log_ns


def replayed_states_bit_for_bit(tmp_path, path, states):
    again = tmp_path / "again.mcap"
    res = qc_peers.run_in_netns([str(qc_peers.qc_bin()), "run", "--replay", str(path), "--clock",
                                 "fast", "--record", str(again), "--json"], timeout_s=180,
                                env=qc_peers.peer_env())
    assert res.returncode == 0, res.describe()
    assert res.json["replay_late_inputs"] == 0, res.json
    every_command_counted(res.json)
    assert res.json["commands_replayed"] == len(recorded(path, "/quarter_car/actuator_command"))
    got = {m.step: tuple(getattr(m, f) for f in FIELDS)
           for _, m in recorded(again, "/quarter_car/state")}
    want = {s.step: tuple(getattr(s, f) for f in FIELDS) for s in states}
    assert got == want  # every field, bit for bit (floats compared with ==)
    return again


def test_lock_step_closed_loop_recording_is_understood_and_replays_bit_for_bit(tmp_path):
    rec = tmp_path / "sky.mcap"
    node = ["run", "--json", "--record", str(rec), "--clock", "lock-step", "--ros-args",
            "-p", "suspension_mode:=active", "-p", "road_amplitude:=0.0"]
    r = run_example(node, "closed_loop.py", "--law", "skyhook", "--sky-damping", 2500.0,
                    "--test-force", 300.0, "--test-frequency", 1.5, "--states", 3001, "--json")
    assert r["result"]["states"] == 3001, r["result"]
    states, cl = check_info(rec)
    rep = r["node_report"]
    every_command_counted(rep)
    # The node's own statistics of the run say the same.
    assert cl["delay"]["max_steps"] == rep["command_delay_max_steps"] == 1, (cl, rep)
    assert cl["delay"]["one_step"] == rep["command_delay_one_step"], (cl, rep)
    assert cl["force_n"]["max"] > 100.0, cl  # the force moved: not a comparison of zeros

    # metrics: the comfort and road-holding figures of the states, and the actuator's.
    m = qc_json("metrics", "--recording", rec, "--settle", 0.5)
    assert m["states"] == len(states) and m["closed_loop"] == cl, m
    assert m["metrics"]["rms_sprung_acceleration_m_per_s2"] > 0, m
    assert "Closed loop" in qc("metrics", "--recording", rec, "--settle", 0.5)

    # analyze: no road gain on a flat road, but no refusal: the closed loop and its plots.
    plots = tmp_path / "plots"
    a = qc_json("analyze", rec, "--plot", plots)
    assert a["closed_loop"] == cl, a
    for stem in ("closed_loop_states", "closed_loop_force"):
        assert (plots / f"{stem}.png").stat().st_size > 0 and (plots / f"{stem}.svg").exists()
    assert "closed loop" in qc("analyze", rec)

    again = replayed_states_bit_for_bit(tmp_path, rec, states)
    # The replay recorded the same commands at the same steps: its info agrees.
    assert qc_json("info", again)["closed_loop"] == cl
    # Lock-step, and its replay under --clock fast: the time line is the steps'.
    log_time_span_is_the_steps(rec, states)
    log_time_span_is_the_steps(again, states, diagnostics=False)


@pytest.mark.parametrize("clock", ["lock-step", "wall"])
def test_run_time_switches_of_suspension_mode_are_recorded_understood_and_replayed(
        tmp_path, clock):
    rec = tmp_path / "switch.mcap"
    res = qc_peers.run_peer("peers/closed_loop_switch.py", str(rec),
                            "semi_active,damper_in_loop", clock, timeout_s=300)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    out = res.json
    assert out["node_rc"] == 0, out["node_stderr"]
    assert [ok for _, replies in out["switches"] for ok, _ in replies] == [True, True], out
    records = mode_records(rec)
    assert [m["mode"] for m in records] == ["active", "semi_active", "damper_in_loop"], records
    # The switches took effect where the controller asked, give or take the loop's wait.
    assert 1 < int(records[1]["from_step"]) < int(records[2]["from_step"]), records
    assert float(records[1]["max_damping"]) == MAX_DAMPING, records
    if clock == "lock-step":
        states, cl = check_info(rec)  # (the check computes no staleness)
    else:
        states = [m for _, m in recorded(rec, "/quarter_car/state")]
        cl = qc_json("info", rec)["closed_loop"]
        rep = out["node_report"]
        assert cl["stale_steps"] == rep["command_stale_steps"], (cl, rep)
        assert cl["delay"]["max_steps"] == rep["command_delay_max_steps"], (cl, rep)
    assert cl["damping_n_s_per_m"]["steps"] > 0 and cl["force_n"]["steps"] > 0, cl
    every_command_counted(out["node_report"])
    batch = qc_json("replay", rec)
    assert batch["compared_states"] == len(states) == batch["bit_identical_states"], batch
    again = replayed_states_bit_for_bit(tmp_path, rec, states)
    # The replay announced each damper change on /parameter_events as the live node did (so
    # its parameter store holds it: the same code commits and announces).
    assert changed(again, "suspension_mode") == changed(rec, "suspension_mode") \
        == ["semi_active", "damper_in_loop"]
    assert changed(again, "max_damping") == changed(rec, "max_damping")
    # ... and answers get_parameters with the mode the replay runs at each step.
    f1, f2 = int(records[1]["from_step"]), int(records[2]["from_step"])
    answers, events = replaying_node_parameters(rec, f1 + 5, f2 + 5)
    assert answers == [[0, ["active", 0.05]], [f1 + 5, ["semi_active", 0.05]],
                       [f2 + 5, ["damper_in_loop", 0.05]]], answers
    assert events == [["suspension_mode", "semi_active"],
                      ["suspension_mode", "damper_in_loop"]], events


def test_lock_step_closed_loop_with_a_reset_in_the_middle_replays_bit_for_bit(tmp_path):
    """~/reset_simulation in the middle of a lock-step closed loop: the car at rest again, the
    controller goes on; both replays (batch, and run --replay, which feeds the recorded reset
    at its step, before the command taken at that step) make the recorded states."""
    rec = tmp_path / "reset.mcap"
    res = qc_peers.run_peer("peers/closed_loop_switch.py", str(rec), "reset", "lock-step",
                            timeout_s=300)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    out = res.json
    assert out["node_rc"] == 0, out["node_stderr"]
    assert [ok for _, replies in out["switches"] for ok, _ in replies] == [True], out
    every_command_counted(out["node_report"])
    events = qc_json("info", rec)["simulation_control"]
    resets = [e for e in events if e["event"] == "reset"]
    assert len(resets) == 1 and resets[0]["state"], events
    at = resets[0]["step"]
    states = [m for _, m in recorded(rec, "/quarter_car/state")]
    by_step = {s.step: s for s in states}
    assert 1 < at < max(by_step) - 100, (at, max(by_step))
    # The car moved before; the state after the reset is one step from rest (one step of a
    # force of a few hundred N moves a body of hundreds of kg by about a micrometre).
    assert max(abs(by_step[k].sprung_displacement) for k in range(1, at + 1)) > 1e-4
    assert abs(by_step[at + 1].sprung_displacement) < 1e-5, by_step[at + 1]
    batch = qc_json("replay", rec)
    assert batch["compared_states"] == len(states) == batch["bit_identical_states"], batch
    again = replayed_states_bit_for_bit(tmp_path, rec, states)
    again_resets = [e for e in qc_json("info", again)["simulation_control"]
                    if e["event"] == "reset"]
    assert [e["step"] for e in again_resets] == [at], again_resets


def test_a_run_time_change_of_command_timeout_is_recorded_and_replayed(tmp_path):
    """On the wall clock, command_timeout set to 1 us in the middle of the run: from then on
    every command is stale at the next step (the fallback). The recording says from which step
    the timeout ran; info's stale steps are the node's; both replays make the recorded states,
    which they would not with the start-up timeout (commands applied instead of the fallback),
    and the live replay announces the change as the node did."""
    rec = tmp_path / "timeout.mcap"
    res = qc_peers.run_peer("peers/closed_loop_switch.py", str(rec), "timeout=0.000001",
                            "wall", timeout_s=300)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    out, rep = res.json, res.json["node_report"]
    assert out["node_rc"] == 0, out["node_stderr"]
    assert [ok for _, replies in out["switches"] for ok, _ in replies] == [True], out
    every_command_counted(rep)
    with open(rec, "rb") as f:
        records = [m.metadata for m in make_reader(f).iter_metadata()
                   if m.name == "command_timeout"]
    assert len(records) == 1 and records[0]["command_timeout_ns"] == "1000", records
    from_step = int(records[0]["from_step"])
    states = [m for _, m in recorded(rec, "/quarter_car/state")]
    assert 1 < from_step < len(states) - 100, (from_step, len(states))
    cl = qc_json("info", rec)["closed_loop"]
    # After the change most steps stale: the controller stamps each command a step before the
    # state it answers, so each is older than 1 us at the step it applies to, whatever the load.
    assert cl["stale_steps"] == rep["command_stale_steps"] >= (len(states) - from_step) // 2, \
        (cl, rep, from_step)
    batch = qc_json("replay", rec)
    assert batch["compared_states"] == len(states) == batch["bit_identical_states"], batch
    again = replayed_states_bit_for_bit(tmp_path, rec, states)
    assert changed(rec, "command_timeout") == changed(again, "command_timeout") == [1e-6]
    assert qc_json("info", again)["closed_loop"]["stale_steps"] == cl["stale_steps"]
    answers, events = replaying_node_parameters(rec, from_step + 5)
    assert answers == [[0, ["active", 0.05]], [from_step + 5, ["active", 1e-6]]], answers
    assert events == [["command_timeout", 1e-6]], events


def test_fast_clock_recording_time_line_is_its_steps(tmp_path):
    """Under --clock fast /diagnostics is logged at the loop's time (the stamp of its latest
    state), so info's time span is the steps' (not 0 to the wall clock's 1.8e9 s)."""
    rec = tmp_path / "fast.mcap"
    res = qc_peers.run_in_netns([str(qc_peers.qc_bin()), "run", "--clock", "fast", "--steps",
                                 "20000", "--diagnostics-period", "0.01", "--record", str(rec),
                                 "--json"], timeout_s=120, env=qc_peers.peer_env())
    assert res.returncode == 0, res.describe()
    states = [m for _, m in recorded(rec, "/quarter_car/state")]
    assert len(states) == 20000
    log_time_span_is_the_steps(rec, states)


def test_wall_clock_closed_loop_info_agrees_with_the_nodes_own_statistics(tmp_path):
    """On the wall clock, with the controller stopping after 1500 answers (the stale fallback):
    info, reading the file, says what the node counted while it ran."""
    rec = tmp_path / "wall.mcap"
    node = ["run", "--json", "--record", str(rec), "--ros-args",
            "-p", "suspension_mode:=semi_active", "-p", "road_amplitude:=0.0"]
    r = run_example(node, "closed_loop.py", "--law", "semi", "--sky-damping", 2500.0,
                    "--states", 2500, "--answer-first", 1500, "--json")
    rep = r["node_report"]
    assert rep["record_drops"] == 0 and rep["commands_rejected"] == 0, rep
    cl = qc_json("info", rec)["closed_loop"]
    print(json.dumps(cl))
    assert cl["commands"] == rep["commands_received"] == 1500, (cl, rep)
    assert cl["commands_superseded"] == rep["commands_superseded"], (cl, rep)
    assert cl["stale_steps"] == rep["command_stale_steps"] > 0, (cl, rep)
    d = cl["delay"]
    assert (d["max_steps"], d["one_step"], d["two_steps"], d["more_steps"]) == (
        rep["command_delay_max_steps"], rep["command_delay_one_step"],
        rep["command_delay_two_steps"], rep["command_delay_more_steps"]), (d, rep)
    # The node's quantiles come from a histogram with one bucket per step up to 30, then one
    # for more (reported as the maximum); below that they are exact, as info's always are.
    for q in ("p50_steps", "p99_steps"):
        if d[q] <= 30:
            assert d[q] == rep[f"command_delay_{q}"], (q, d, rep)
    assert MIN_DAMPING <= cl["damping_n_s_per_m"]["min"] <= cl["damping_n_s_per_m"]["max"] \
        <= MAX_DAMPING, cl


def test_run_replay_refuses_a_lock_step_run_switched_out_of_the_closed_loop(tmp_path):
    """In lock-step, the open loop steps on road samples as they come, which the recording does
    not hold: run --replay refuses such a run, saying why."""
    rec = tmp_path / "to_passive.mcap"
    res = qc_peers.run_peer("peers/closed_loop_switch.py", str(rec), "passive", timeout_s=300)
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    assert [m["mode"] for m in mode_records(rec)] == ["active", "passive"]
    assert qc_json("info", rec)["closed_loop"]["modes"][1]["mode"] == "passive"
    p = qc_peers.run_in_netns([str(qc_peers.qc_bin()), "run", "--replay", str(rec), "--clock",
                               "fast"], timeout_s=60, env=qc_peers.peer_env())
    assert p.returncode != 0, p.describe()
    assert "switched out of the closed loop (passive from step" in p.stderr, p.describe()
    assert "cannot repeat it" in p.stderr, p.describe()


def test_run_time_switches_to_open_modes_replay_bit_for_bit_on_the_wall_clock(tmp_path):
    """active, then skyhook (the node's own semi-active law, its settings in the record), then
    passive: both replays make the recorded states, the damper changes at their steps."""
    rec = tmp_path / "open.mcap"
    res = qc_peers.run_peer("peers/closed_loop_switch.py", str(rec), "skyhook,passive", "wall",
                            timeout_s=300)
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    records = mode_records(rec)
    assert [m["mode"] for m in records] == ["active", "skyhook", "passive"], records
    assert float(records[1]["sky_damping"]) == 2500.0, records
    states = [m for _, m in recorded(rec, "/quarter_car/state")]
    batch = qc_json("replay", rec)
    assert batch["compared_states"] == len(states) == batch["bit_identical_states"], batch
    replayed_states_bit_for_bit(tmp_path, rec, states)
