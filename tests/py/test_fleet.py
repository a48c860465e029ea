"""`quarter-car run --cars 20`: twenty cars in one process on one DDS participant, three of
them watched by rclpy (states, parameter services, /parameter_events): every car is a node to
the contract under /carK/quarter_car, its parameters (from the file and set at run time) are its
own, and a bad value on one car changes no car."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402


@pytest.fixture(scope="module")
def fleet_run():
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/fleet.py", timeout_s=180)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    return res.json


def test_every_car_is_a_node_under_its_own_namespace(fleet_run):
    assert fleet_run["graph"] == sorted(f"/car{k}/quarter_car" for k in range(1, 21))
    assert fleet_run["services_ready"] and fleet_run["started"]
    assert fleet_run["node_rc"] == 0, fleet_run["node_stderr"]
    assert sorted(fleet_run["reports"]) == sorted(f"/car{k}/quarter_car" for k in range(1, 21))


def test_the_parameter_file_gives_each_car_its_own_values(fleet_run):
    got = fleet_run["from_file"]
    for k in ("1", "7", "20"):
        assert got[k] == pytest.approx(fleet_run["start_params"][k], rel=1e-12), k
    assert got["7"]["sprung_mass"] == 280.0 and got["1"]["sprung_mass"] == 290.0
    assert got["1"]["suspension_damping"] == got["20"]["suspension_damping"] == 1400.0


def test_a_parameter_set_on_one_car_changes_that_car_only(fleet_run):
    for k in ("1", "7", "20"):
        assert fleet_run["set"][k] == [[True, ""]], fleet_run["set"]
    before, after = fleet_run["from_file"], fleet_run["after_set"]
    changed = {k: sorted(n for n in after[k] if after[k][n] != before[k][n]) for k in after}
    assert changed == {"1": ["suspension_stiffness"], "7": ["suspension_damping"],
                       "20": ["sprung_mass"]}
    # /parameter_events: one event per set, from the car that was set, naming its parameter.
    assert sorted(map(tuple, map(lambda e: (e[0], tuple(e[1])), fleet_run["events"]))) == [
        ("/car1/quarter_car", ("suspension_stiffness",)),
        ("/car20/quarter_car", ("sprung_mass",)),
        ("/car7/quarter_car", ("suspension_damping",)),
    ]


def test_every_state_of_a_watched_car_follows_its_own_parameters_with_no_gap(fleet_run):
    for k, car in fleet_run["cars"].items():
        assert car["gaps"] == 0 and car["received"] > 600, (k, car)
        # The reference model with the car's file values and its own change only: a change
        # made to another car, or the refused value, would be a mismatch here.
        assert car["mismatch"] is None, (k, car)
        assert len(car["applied_at"]) == 1 and car["max_rel_error"] < 1e-9, (k, car)
        report = fleet_run["reports"][f"/car{k}/quarter_car"]
        assert report["output_drops"] == 0 and report["params_applied"] == 1, report
    # The cars nobody set took no parameter set.
    others = {n: r for n, r in fleet_run["reports"].items()
              if n not in ("/car1/quarter_car", "/car7/quarter_car", "/car20/quarter_car")}
    assert len(others) == 17 and all(r["params_applied"] == 0 for r in others.values()), others


def test_a_bad_value_on_one_car_is_refused_and_changes_no_car(fleet_run):
    (ok, reason), = fleet_run["bad"]
    assert not ok and "tire_stiffness" in reason and "-1" in reason, reason
    assert fleet_run["after_bad"] == fleet_run["after_set"]
    reports = fleet_run["reports"]
    assert reports["/car7/quarter_car"]["params_rejected"] == 1
    assert all(r["params_rejected"] == 0 for n, r in reports.items() if n != "/car7/quarter_car")


def test_each_car_records_its_own_file_beside_the_asked_one(fleet_run):
    assert fleet_run["files"] == sorted(f"fleet.car{k}.mcap" for k in range(1, 21))
    for k, rec in fleet_run["recorded"].items():
        name = f"/car{k}/quarter_car"
        report = fleet_run["reports"][name]
        assert report["record_file"].endswith(f"fleet.car{k}.mcap")
        assert rec["states"] == report["record_states_written"] == report["steps"], (k, rec, report)
        assert rec["consecutive"] and rec["same_as_received"], (k, rec)
        assert f"{name}/state" in rec["topics"] and not any(
            t.startswith("/car") and not t.startswith(name) for t in rec["topics"]), rec["topics"]
