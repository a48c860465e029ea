"""The closed loop (INTERFACE.md "Closing the loop"), against real peers: examples/closed_loop.py,
an rclpy controller or damper bench, closes the loop over DDS with the node, each in its own
process on a loopback-only network, as a user runs them.

Independent truth: the exact zero-order-hold discretisation of the linear quarter car,
x' = A x + E u (E = [0, 0, 1/m2, -1/m1]), computed here with SciPy's matrix exponential; the
analytic passive response (`quarter-car response`).
"""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.reader import read_ros2_messages
from scipy.linalg import expm

sys.path.insert(0, str(Path(__file__).resolve().parent))
import qc_peers  # noqa: E402
from test_examples import response, run_example  # noqa: E402

M2, M1, KS, C, KW = 290.0, 59.0, 12000.0, 750.0, 190000.0
PARAMS = [f"sprung_mass:={M2}", f"unsprung_mass:={M1}", f"suspension_stiffness:={KS}",
          f"suspension_damping:={C}", f"tire_stiffness:={KW}"]
DT = 0.001
E = np.array([0.0, 0.0, 1.0 / M2, -1.0 / M1])


def node_args(*extra, clock=None, ros=()):
    args = ["run", "--json", *map(str, extra)]
    if clock:
        args += ["--clock", clock]
    args += ["--ros-args"]
    for p in [*PARAMS, *ros]:
        args += ["-p", p]
    return args


def never_applied(rep):
    """Commands received that no step applied and no later command replaced, as the node counts
    them, after checking that every command received is counted once: applied, superseded,
    rejected, dropped (a flood) or never applied. The node applies each command from its next
    step, unless it is already older than `command_timeout` then (INTERFACE.md: the fallback);
    a stale command stays the latest until the next one supersedes it, so only the last command
    of a run (or one a mode switch forgets) can end up never applied."""
    assert rep["commands_received"] + rep["commands_replayed"] == rep["commands_applied"] \
        + rep["commands_superseded"] + rep["commands_rejected"] \
        + rep["commands_dropped_queue_full"] + rep["commands_never_applied"], rep
    # Each applied command answering a known step has one delay (step 0: "not known").
    delays = rep["command_delay_one_step"] + rep["command_delay_two_steps"] \
        + rep["command_delay_more_steps"]
    assert delays <= rep["commands_applied"] <= delays + 1, rep
    return rep["commands_never_applied"]


def zoh(damping):
    """(phi, gamma): x_{k+1} = phi x_k + gamma u_k over one step, u held, no road."""
    a = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-KS / M2, KS / M2, -damping / M2, damping / M2],
                  [KS / M1, -(KS + KW) / M1, damping / M1, -damping / M1]])
    aug = np.zeros((5, 5))
    aug[:4, :4], aug[:4, 4] = a, E
    m = expm(aug * DT)
    return a, m[:4, :4], m[:4, 4]


def state_matrix(rows):
    return np.array([[r["sprung_displacement"], r["unsprung_displacement"],
                      r["sprung_velocity"], r["unsprung_velocity"]] for r in rows])


def read_csv(path):
    data = np.genfromtxt(path, delimiter=",", names=True)
    return [dict(zip(data.dtype.names, row)) for row in data]


def test_lock_step_skyhook_controller_reproduces_the_model_state_for_state_bit_identically(
        tmp_path):
    c_sky, force_n, f_hz, n = 2500.0, 200.0, 1.5, 2001
    runs = []
    for i in range(2):
        csv, rec = tmp_path / f"sky{i}.csv", tmp_path / f"sky{i}.mcap"
        node = node_args("--record", rec, clock="lock-step",
                         ros=["suspension_mode:=active", "road_amplitude:=0.0"])
        r = run_example(node, "closed_loop.py", "--law", "skyhook", "--sky-damping", c_sky,
                        "--test-force", force_n, "--test-frequency", f_hz, "--states", n,
                        "--json", "--csv", csv)
        runs.append((r, read_csv(csv)))
    (a, rows), (b, _) = runs
    out = a["result"]
    assert out["states"] == n and out["steps"] == [0, n - 1] and out["step_gaps"] == 0, out
    assert out["digest"] == b["result"]["digest"], "two lock-step runs of the same law differ"
    # The model: state k out, its command u_k = -c_sky y2'_k + F sin(2 pi f k dt) held over step
    # k+1 (one step of delay), from rest.
    a_mat, phi, gamma = zoh(C)
    x = np.zeros(4)
    want, acc = [x], [np.zeros(2)]
    for k in range(n - 1):
        u = -c_sky * x[2] + force_n * math.sin(2 * math.pi * f_hz * k * DT)
        x = phi @ x + gamma * u
        want.append(x)
        acc.append((a_mat @ x + E * u)[2:])
    got = state_matrix(rows)
    assert np.max(np.abs(got - np.array(want))) < 1e-12
    got_acc = np.array([[r["sprung_acceleration"], r["unsprung_acceleration"]] for r in rows])
    assert np.max(np.abs(got_acc - np.array(acc))) < 1e-9
    assert np.max(np.abs(got[:, 0])) > 1e-4  # it moved: the comparison is not of zeros
    rep = a["node_report"]
    assert rep["commands_received"] >= n - 1 and rep["commands_rejected"] == 0, rep
    assert rep["command_delay_max_steps"] == 1 and rep["command_stale_steps"] == 0, rep
    # Lock-step, exact: each step applied the answer to the state before, none was replaced;
    # only an answer the node had not stepped with when it was stopped is never applied.
    assert rep["commands_superseded"] == 0 and rep["commands_applied"] >= n - 1, rep
    assert never_applied(rep) == rep["commands_received"] - rep["commands_applied"] <= 1, rep
    # The recording replays bit for bit (the commands re-applied at their steps).
    batch = subprocess.run([str(qc_peers.qc_bin()), "replay", str(tmp_path / "sky0.mcap"),
                            "--json"], capture_output=True, text=True, check=True)
    b = json.loads(batch.stdout)
    assert b["compared_states"] >= n - 1 and b["bit_identical_states"] == b["compared_states"], b


def recorded(path, topic):
    return [(m.log_time_ns, m.ros_msg) for m in read_ros2_messages(str(path), topics=[topic])]


@pytest.mark.parametrize("law,mode", [("skyhook", "active"), ("bench", "damper_in_loop")])
def test_wall_clock_closed_loop_at_1khz_then_stale_fallback_matches_its_recorded_commands(
        tmp_path, law, mode):
    rec = tmp_path / "run.mcap"
    node = node_args("--record", rec, ros=[f"suspension_mode:={mode}", "road_amplitude:=0.0"])
    r = run_example(node, "closed_loop.py", "--law", law, "--sky-damping", 2500.0,
                    "--damping", C, "--test-force", 200.0, "--test-frequency", 1.5,
                    "--states", 3000, "--answer-first", 2000, "--json")
    out, rep = r["result"], r["node_report"]
    print(json.dumps({k: v for k, v in rep.items() if k.startswith("command")}))
    # Every step published (the recording below holds each), no command lost on the way, each
    # applied or replaced. (Whether a Python controller reads every state depends on the
    # machine keeping it fed at 1 kHz: on a quiet one it does; its gaps are printed.)
    print(f"controller: {out['states']} states, {out['step_gaps']} gaps")
    assert out["states"] == 3000 and out["all_finite"], out
    assert rep["published"] == rep["steps"] and rep["output_drops"] == 0, rep
    assert rep["commands_received"] == out["commands_sent"] == 2000, rep
    assert rep["commands_rejected"] == 0 and rep["commands_dropped_queue_full"] == 0, rep
    # (the last command applied, or stale on arrival: see never_applied)
    assert never_applied(rep) in (0, 1), rep
    assert rep["command_delay_p50_steps"] >= 1 and rep["command_round_trip_p50_us"] > 0, rep
    # The controller stopped: the node fell back once, said so once, and went on stepping.
    # (How many steps ran stale depends on when the node is stopped; which steps did is checked
    # exactly against the recording below.)
    # On a loaded machine the controller may also stall past command_timeout mid-run: another
    # episode, counted, not logged again within 10 s.
    assert rep["command_stale_episodes"] >= 1 and rep["command_stale_steps"] > 0, rep
    assert len(re.findall("actuator_command stopped coming", r["node_stderr"])) == 1
    assert rep["non_finite_steps"] == 0 and rep["output_drops"] == 0, rep

    # The recording, state for state, against the model driven by the recorded commands: each
    # applies from the step after the state whose stamp is its log_time, held, until the next
    # or until it is older than command_timeout (0.05 s) at a step's start: then the passive car.
    states = recorded(rec, "/quarter_car/state")
    commands = recorded(rec, "/quarter_car/actuator_command")
    assert len(commands) == 2000
    steps = [m.step for _, m in states]
    assert steps == list(range(1, len(steps) + 1)), "the recording has every step from 1"
    stamp = lambda m: m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec  # noqa: E731
    period_ns = 1_000_000
    closed_damping = C if mode == "active" else 0.0
    _, phi_cmd, gamma_cmd = zoh(closed_damping)
    _, phi_passive, _ = zoh(C)
    x, want = np.zeros(4), []
    ci, latest = 0, None
    for _, s in states:
        start_ns = stamp(s) - period_ns
        while ci < len(commands) and commands[ci][0] <= start_ns:
            latest = commands[ci][1]
            ci += 1
        if latest is None or start_ns - stamp(latest) > 50_000_000:
            x = phi_passive @ x
        else:
            x = phi_cmd @ x + gamma_cmd * latest.force
        want.append(x)
    got = np.array([[m.sprung_displacement, m.unsprung_displacement, m.sprung_velocity,
                     m.unsprung_velocity] for _, m in states])
    assert np.max(np.abs(got - np.array(want))) < 1e-12
    assert np.max(np.abs(got[:, 0])) > 1e-4
    modes = [m for m in read_metadata(rec) if m[0] == "suspension_mode"]
    assert modes and modes[0][1]["mode"] == mode and modes[0][1]["from_step"] == "1", modes

    # Replayed, batch and on the node (an open loop fed the recorded commands at their steps):
    # the same states bit for bit, fallback included.
    batch = subprocess.run([str(qc_peers.qc_bin()), "replay", str(rec), "--json"],
                           capture_output=True, text=True, check=True)
    b = json.loads(batch.stdout)
    assert b["compared_states"] == len(states) and b["bit_identical_states"] == len(states), b
    again = tmp_path / "again.mcap"
    res = qc_peers.run_in_netns([str(qc_peers.qc_bin()), "run", "--replay", str(rec), "--clock",
                                 "fast", "--record", str(again), "--json"], timeout_s=120,
                                env=qc_peers.peer_env())
    assert res.returncode == 0 and res.json["replay_late_inputs"] == 0, res.describe()
    replayed = {m.step: (m.sprung_displacement, m.unsprung_velocity)
                for _, m in recorded(again, "/quarter_car/state")}
    assert replayed == {m.step: (m.sprung_displacement, m.unsprung_velocity) for _, m in states}


def read_metadata(path):
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        reader = make_reader(f)
        return [(m.name, m.metadata) for m in reader.iter_metadata()]


def test_damper_in_loop_bench_gives_the_passive_gain_at_1_hz(tmp_path):
    """The bench answers f = -C (y2' - y1') from state k, applied over step k+1: the car is the
    passive car with C, one step (1 ms) late in its damper: its gain at 1 Hz within 1 %."""
    n, settle = 7001, 4000
    node = node_args(clock="lock-step", ros=["suspension_mode:=damper_in_loop"])
    csv = tmp_path / "bench.csv"
    r = run_example(node, "closed_loop.py", "--law", "bench", "--damping", C, "--states", n,
                    "--json", "--csv", csv)
    rows = read_csv(csv)[settle:]
    t = np.array([row["time_s"] for row in rows])
    y2 = np.array([row["sprung_displacement"] for row in rows])
    basis = np.column_stack([np.sin(2 * math.pi * t), np.cos(2 * math.pi * t), np.ones_like(t)])
    (s, c, _), *_ = np.linalg.lstsq(basis, y2, rcond=None)
    gain = math.hypot(s, c) / 0.02
    theory, _, _ = response(1.0, "--sprung-mass", str(M2), "--unsprung-mass", str(M1),
                            "--suspension-stiffness", str(KS), "--suspension-damping", str(C),
                            "--tire-stiffness", str(KW))
    print(f"damper in the loop: gain {gain:.6f}, passive theory {theory:.6f}")
    assert gain == pytest.approx(theory, rel=0.01)
    assert r["result"]["step_gaps"] == 0


def test_bad_commands_are_refused_counted_reported_once_and_the_rate_holds():
    res = qc_peers.run_peer("peers/closed_loop_bad_input.py", timeout_s=180)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    ph, rep, log = res.json["phases"], res.json["report"], res.json["node_stderr"]
    print(json.dumps(ph))
    print(json.dumps({k: v for k, v in rep.items() if k.startswith("command")}))
    for name, p in ph.items():
        # Every phase, flood included: every state delivered in order, and finite.
        assert p["step_gaps"] == 0 and p["finite"], (name, p)
    # The rate held through them all: the node's own steps against its own wall time (how many
    # states the peer happened to take in a phase's window is its scheduler's business: 513 in
    # 0.64 s once, beside another test file on a 2-core machine).
    assert rep["steps"] >= 0.8 * rep["rate_hz"] * rep["wall_time_s"], rep
    assert rep["commands_rejected_invalid"] == 3 + 2, rep  # nan, +-inf; -5 and nan damping
    assert rep["commands_rejected_future"] == 1, rep
    assert rep["commands_rejected_out_of_order"] >= 1, rep
    assert rep["commands_ignored_not_closed_loop"] >= 5, rep
    sent = sum(p["sent"] for p in ph.values())
    assert ph["flood"]["sent"] >= 5 * 5000, ph["flood"]  # at least 5 kHz for 5 s
    assert rep["commands_received"] + rep["commands_dropped_queue_full"] <= sent
    # Every command received is counted once: applied, superseded, refused, dropped in the
    # flood, or never applied (a mode switch forgot it, or the run ended first).
    assert rep["commands_received"] == rep["commands_applied"] + rep["commands_superseded"] \
        + rep["commands_rejected"] + rep["commands_dropped_queue_full"] \
        + rep["commands_never_applied"], rep
    # The runaway (negative damping of 1e8 N s/m until the force overflows a double): the car
    # is stable under any bounded force, so the state grows huge and stays finite.
    assert ph["runaway"]["max_abs_sprung_displacement_m"] > 1e100, ph["runaway"]
    for reason in ("actuator command force = NaN is invalid", "refused: the loop has computed only up to step",
                   "out of order", "not active, semi_active or damper_in_loop"):
        assert log.count(reason) == 1, (reason, log[-3000:])


def test_cyclone_controller_closes_the_loop_at_1khz_without_a_gap_or_a_lost_command():
    res = qc_peers.run_peer("peers/closed_loop_cyclone.py", "5", timeout_s=120)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    out, rep = res.json, res.json["report"]
    print(json.dumps({k: v for k, v in rep.items() if k.startswith("command")}))
    print(f"controller: {out['states']} states, {out['step_gaps']} gaps")
    assert out["states"] >= 2500, out
    assert rep["published"] == rep["steps"] and rep["output_drops"] == 0, rep
    assert rep["commands_received"] == out["commands_sent"], rep
    assert rep["commands_rejected"] == 0 and rep["non_finite_steps"] == 0, rep
    # Every command is applied, one step late or more, or replaced by the next before a step
    # took it (two answers within one step); how many are one step late is the machine's
    # business: BENCHMARKS.md has the figures. The peer lets the node step 1 s past its last
    # answer, so none is still on its way or waiting for a step when the node stops; the last
    # one may still be neither applied nor superseded: one that comes later than
    # `command_timeout` after its stamp (a stalled controller) is stale on arrival.
    assert out["states_after_the_last_command"] >= 1000, out
    assert never_applied(rep) in (0, 1), rep
    assert rep["command_delay_p50_steps"] >= 1, rep
