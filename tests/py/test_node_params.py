"""Parameters of the live node, set through both service mappings (rclpy's own client
on rmw_fastrtps; Cyclone DDS with the rmw_cyclonedds header) and through
suspension_params: accepted changes show in the state at once and match the model;
rejections say why, name parameter and value, and change nothing."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402


@pytest.fixture(scope="module")
def params_run():
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/node_params.py", timeout_s=150)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    # What the Cyclone DDS library in the peer logged (warnings go to its stderr).
    res.json["peer_stderr"] = res.stderr
    return res.json


def calls(run):
    return {label: (mapping, results, expect) for label, mapping, results, expect in run["calls"]}


def test_accepted_and_rejected_as_expected_in_both_mappings(params_run):
    c = calls(params_run)
    assert {m for m, _r, _e in c.values()} == {"fastrtps", "cyclone"}
    for label, (mapping, results, expect_ok) in c.items():
        assert all(ok == expect_ok for ok, _reason in results), (label, mapping, results)


@pytest.mark.parametrize("label,name,value", [
    ("m2=-1", "sprung_mass", "-1"),
    ("kw=nan", "tire_stiffness", "NaN"),
    ("c=-0.5", "suspension_damping", "-0.5"),
    ("ks=string", "suspension_stiffness", "stiff"),
    ("unknown", "no_such_parameter", "1"),
    ("m1=0 (cyclone)", "unsprung_mass", "0"),
    ("atomic c=900,kw=-1 (cyclone)", "tire_stiffness", "-1"),
])
def test_rejection_reason_names_parameter_and_value(params_run, label, name, value):
    _m, results, _e = calls(params_run)[label]
    (ok, reason), = results
    assert not ok and name in reason and value in reason, reason


def test_integer_value_is_converted_exactly_to_a_double(params_run):
    assert params_run["after_integer"] == {"suspension_stiffness": 20000.0}
    assert params_run["type_after_integer"] == 3  # PARAMETER_DOUBLE


def test_every_accepted_change_shows_in_the_state_and_matches_the_model(params_run):
    r = params_run
    assert r["gaps"] == 0 and r["received"] > 3000
    assert r["not_seen"] == [], "an accepted change never showed in the state"
    assert r["mismatch"] is None, f"state differs from the model at step {r['mismatch']}"
    assert r["max_rel_error"] < 1e-9
    assert [a[0] for a in r["applied"]] == [
        "m2=300", "ks=20000 (integer)", "m1=60 (cyclone)",
        "atomic c=900,kw=180000 (cyclone)", "suspension_params"]
    for label, _step, ms_after_start, ms_after_reply in r["applied"]:
        # in force in a state stamped between the call's start and its reply (+ 2 steps)
        assert ms_after_start > -1.0 and ms_after_reply < 2.0, (label, ms_after_start, ms_after_reply)


def test_rejected_atomic_set_and_bad_suspension_params_change_nothing(params_run):
    r = params_run
    assert r["cyclone_get"] == [60.0, 900.0, 180000.0]
    assert r["after_bad_suspension_params"] == r["expected_params"]


def test_parameter_events_for_each_accepted_change(params_run):
    assert params_run["events"] == [
        ["/quarter_car", ["sprung_mass"]],
        ["/quarter_car", ["suspension_stiffness"]],
        ["/quarter_car", ["unsprung_mass"]],
        ["/quarter_car", ["suspension_damping", "tire_stiffness"]],
        ["/quarter_car", ["sprung_mass", "unsprung_mass", "suspension_stiffness",
                          "suspension_damping", "tire_stiffness"]],
    ]


def test_sigint_ends_the_node_cleanly_with_its_report(params_run):
    r = params_run
    assert r["node_rc"] == 0
    rep = r["node_report"]
    assert rep["params_applied"] == 5 and rep["params_rejected"] == 8
    assert rep["steps"] >= r["received"]


def test_cyclone_finds_no_malformed_message_from_the_node(params_run):
    # rustdds's preemptive ACKNACK had base 0 for every writer, which is not a valid
    # SequenceNumberSet (DDSI-RTPS 8.3.5.5) and which Cyclone takes from eProsima and RTI
    # only: it logged "malformed packet received from vendor 1.18" at discovery and dropped
    # them (vendor/rustdds/PATCHED.md, change 1). Cyclone now gets base 1.
    assert "malformed" not in params_run["peer_stderr"], params_run["peer_stderr"][-4000:]
