"""Simulation control the ROS 2 way (issue 14): a real rclpy harness (its own service and
action clients, the simulation_interfaces package built by scripts/test-env) drives one
node per clock mode through every service and the SimulateSteps action: steps taken while
paused are exactly the ones asked for and equal the model stepped from rest (node_ref.py,
independent of the node's code), a reset puts the car back at rest while `step` goes on,
a pause holds, and every bad input answers the standard's result code with a reason."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402

OK, FEATURE_UNSUPPORTED, INCORRECT_STATE, OPERATION_FAILED = 1, 0, 3, 4
ALREADY_IN_TARGET_STATE, STATE_TRANSITION_ERROR, INCORRECT_TRANSITION = 101, 102, 103
STOPPED, PLAYING, PAUSED = 0, 1, 2
# action_msgs/GoalStatus
SUCCEEDED, CANCELED, ABORTED = 4, 5, 6


def harness(clock: str) -> dict:
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/node_sim_control.py", clock, timeout_s=240)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    return res.json


@pytest.fixture(scope="module", params=["wall", "fast"])
def run(request):
    return harness(request.param)


def code(run, label):
    return run["calls"][label][0]


def test_rclpy_sees_the_services_and_the_action_with_the_standard_types(run):
    got = dict((t, ty) for t, ty in run["node_services"])
    for name, ty in [("get_simulator_features", "GetSimulatorFeatures"),
                     ("get_simulation_state", "GetSimulationState"),
                     ("set_simulation_state", "SetSimulationState"),
                     ("reset_simulation", "ResetSimulation"),
                     ("step_simulation", "StepSimulation")]:
        assert got[f"/quarter_car/{name}"] == [f"simulation_interfaces/srv/{ty}"]
    for part in ("send_goal", "cancel_goal", "get_result"):
        assert f"/quarter_car/simulate_steps/_action/{part}" in got, got


def test_features_list_exactly_what_works(run):
    want = [20, 22, 24, 25, 26, 31, 32, 33]
    if run["clock"] == "fast":
        want.insert(1, 21)  # SIMULATION_RESET_TIME where the node owns time
    assert run["features"] == want
    assert run["spawn_formats"] == []


def test_paused_at_start_takes_no_step(run):
    assert run["state_at_start"] == PAUSED
    assert run["states_while_paused_at_start"] == 0


def test_step_1000_gives_exactly_1000_states_equal_to_the_model(run):
    assert code(run, "step 1000") == OK
    assert run["after step 1000"] == {"count": 1000, "steps": [1, 1000], "gaps": 0}
    assert run["step_1000_max_rel_error"] < 1e-9


def test_reset_puts_the_car_at_rest_while_step_goes_on(run):
    assert code(run, "reset state") == OK and code(run, "step 500 after reset") == OK
    assert run["after reset step 500"] == {"count": 500, "steps": [1001, 1500], "gaps": 0}
    # the same states as the first 500 after the start from rest, bit for bit
    assert run["after_reset_equal_to_first_run"] and run["after_reset_max_abs_diff"] == 0.0


@pytest.mark.parametrize("label,want,words", [
    ("zero steps", OPERATION_FAILED, "0"),
    ("2^64-1 steps", OPERATION_FAILED, "18446744073709551615"),
    ("scope unknown bit 8", OPERATION_FAILED, "unknown bits 0x08"),
    ("scope unknown bits 0x42", OPERATION_FAILED, "unknown bits 0x40"),
    ("scope spawned", FEATURE_UNSUPPORTED, "SPAWNED"),
    ("pause while paused", ALREADY_IN_TARGET_STATE, "PAUSED"),
    ("to NO_WORLD", FEATURE_UNSUPPORTED, "STATE_NO_WORLD"),
    ("to LOADING_WORLD", FEATURE_UNSUPPORTED, "STATE_LOADING_WORLD"),
    ("to 9", OPERATION_FAILED, "9"),
    ("step by a second harness mid-goal", INCORRECT_STATE, "in progress"),
    ("reset mid-goal", INCORRECT_STATE, "in progress"),
    ("play mid-goal", STATE_TRANSITION_ERROR, "in progress"),
    ("second goal mid-goal", INCORRECT_STATE, "in progress"),
    ("step while playing", OPERATION_FAILED, "PLAYING"),
    ("goal while playing", OPERATION_FAILED, "PLAYING"),
    ("play while playing", ALREADY_IN_TARGET_STATE, "PLAYING"),
    ("pause while stopped", INCORRECT_TRANSITION, "STOPPED"),
])
def test_bad_input_answers_the_standard_code_and_why(run, label, want, words):
    got, why = run["calls"][label]
    assert got == want and words in why, (label, got, why)


def test_bad_input_changes_nothing(run):
    assert run["state_after_bad_input"] == PAUSED and run["states_after_bad_input"] == 0
    assert run["state_after_cancel"] == PAUSED


def test_scope_time_only_where_the_node_owns_time(run):
    if run["clock"] == "wall":
        got, why = run["calls"]["scope time"]
        assert got == FEATURE_UNSUPPORTED and "wall clock" in why
    else:
        assert code(run, "scope time") == OK and code(run, "reset time") == OK
        # the next state is stamped one period after 0, its step goes on
        assert run["after_time_reset_stamps_ns"] == [1_000_000, 2_000_000, 3_000_000]
        last = run["after_time_reset_steps"][0]
        assert run["after_time_reset_steps"] == [last, last + 1, last + 2]


def test_simulate_steps_goal_with_feedback(run):
    assert run["goal_2000_accepted"] and code(run, "goal 2000") == OK
    assert run["goal_2000_status"] == SUCCEEDED
    assert run["after goal 2000"] == {"count": 2000, "steps": [1501, 3500], "gaps": 0}
    # Feedback as the node sent it on the action's feedback topic (rclpy's ActionClient drops
    # the feedback that comes after the result, which on a busy machine can be the last ones).
    fb = run["goal_2000_feedback"]
    assert fb["count"] >= 1 and fb["monotonic"] and fb["sums"] == [2000]
    assert fb["last"] == [2000, 0]


def test_a_cancelled_goal_stops_and_says_what_it_did(run):
    assert run["goal_long_accepted"] and run["cancel_goals_canceling"] == 1
    assert run["long_goal_status"] == CANCELED and code(run, "long goal cancelled") == OK
    taken = run["long_goal_taken"]
    assert 0 < taken < 10**6
    assert run["long_goal_new_states"] == taken
    assert run["after long goal"]["gaps"] == 0
    assert run["second_goal_status"] == ABORTED


def test_a_pause_holds_and_play_goes_on_without_a_gap(run):
    assert code(run, "play") == OK and code(run, "pause") == OK
    assert run["states_in_2s_pause"] == 0 and run["state_in_pause"] == PAUSED
    held, first_after = run["first_step_after_pause"]
    assert first_after == held + 1


def test_stopped_is_paused_and_reset(run):
    assert code(run, "stop") == OK and run["state_stopped"] == STOPPED
    assert code(run, "step 1 from stopped") == OK
    assert run["step_from_stopped_equal_to_first"]
    assert run["state_after_step_from_stopped"] == PAUSED


def test_twenty_cases_against_one_node_with_a_reset_between(run):
    assert run["cases_calls_ok"]
    assert run["cases"] == [[100 + 10 * i, True] for i in range(20)]


def test_no_step_ever_skipped_and_quitting_ends_the_node_cleanly(run):
    assert run["gaps_overall"] == 0 and run["received"] == run["last_step"]
    assert code(run, "quit") == OK
    assert run["node_exited_by_itself"] and run["node_rc"] == 0
    rep = run["node_report"]
    assert rep["steps"] == run["last_step"] and rep["published"] == run["last_step"]


def test_every_service_answers_in_the_rmw_cyclonedds_mapping():
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/node_sim_cyclone.py", timeout_s=120)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    r = res.json
    assert r["services_matched"]
    assert r["features"] == [20, 21, 22, 24, 25, 26, 31, 32, 33]
    assert r["state_at_start"] == PAUSED
    assert r["after_step_300"] == [300, [1], [300]]
    c = {k: v[0] for k, v in r["calls"].items()}
    assert c == {"get state": OK, "step 300": OK, "reset all": OK, "zero steps": OPERATION_FAILED,
                 "scope 8": OPERATION_FAILED, "to NO_WORLD": FEATURE_UNSUPPORTED,
                 "pause while paused": ALREADY_IN_TARGET_STATE, "step 50": OK, "quit": OK}
    # each request answered once, in its own mapping: 350 states, no gap
    assert r["after_step_50"] == [350, [350], 0]
    assert r["node_exited_by_itself"] and r["node_rc"] == 0


def test_the_recording_says_what_simulation_control_did(run):
    ev = run["recorded_events"]
    assert ev[:3] == [
        ["StepSimulation: 1000 of 1000 steps taken, steps 1 to 1000", 1000, "PAUSED"],
        ["reset: state", 1000, "PAUSED"],
        ["StepSimulation: 500 of 500 steps taken, steps 1001 to 1500", 1500, "PAUSED"],
    ]
    whats = [e[0] for e in ev]
    taken = run["long_goal_taken"]
    assert (f"SimulateSteps: {taken} of 1000000 steps taken (cancelled), steps 3501 to "
            f"{3500 + taken}") in whats
    both = run["clock"] == "fast"  # where the node owns time, a full reset includes it
    full = "reset: state and time" if both else "reset: state"
    # the stop and the twenty cases' resets (under `wall` also the SCOPE_STATE one above)
    assert whats.count(full) == (21 if both else 22)
    assert whats.count("paused") == 2 and whats.count("playing") == 2
    assert whats[-1] == "quitting"
    steps = [e[1] for e in ev]
    assert steps == sorted(steps)
