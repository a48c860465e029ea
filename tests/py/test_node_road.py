"""The node's road from road_profile (Cyclone DDS peer): the state follows a sine road
with the analytic gain and phase; NaN, infinite, out-of-order and far-future samples
and a flood of samples are rejected or absorbed by the documented rules, counted and
reported once, while the node keeps its rate and a finite state."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402


@pytest.fixture(scope="module")
def road_run():
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/node_road.py", timeout_s=150)
    print(res.describe(8000))
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    return res.json


def test_state_follows_the_road_with_the_analytic_gain_and_phase(road_run):
    r = road_run
    assert r["road_gain_m"] == pytest.approx(0.01, rel=1e-3)
    assert abs(r["road_phase_deg"]) < 0.1
    assert r["gain"] == pytest.approx(r["analytic_gain"], rel=5e-3)
    assert r["phase_deg"] == pytest.approx(r["analytic_phase_deg"], abs=0.5)


def test_no_gap_and_a_finite_state_throughout(road_run):
    assert road_run["gaps"] == 0 and road_run["all_finite"]
    assert road_run["node_rc"] == 0


def test_bad_samples_are_rejected_and_counted(road_run):
    sent, rep = road_run["sent"], road_run["node_report"]
    assert rep["road_rejected_non_finite"] == sent["nan"] + sent["inf"]
    assert rep["road_rejected_out_of_order"] == sent["out_of_order"]
    assert rep["road_rejected_future"] == sent["future"]
    assert rep["non_finite_steps"] == 0


def test_each_kind_of_bad_sample_is_reported_once(road_run):
    err = road_run["node_stderr"]
    assert err.count("rejected: not finite") == 1
    assert err.count("older than the previous sample") == 1
    assert err.count("ahead of the node's time") == 1


def test_a_flood_is_absorbed(road_run):
    r = road_run
    print("flood rate", r["flood_rate_hz"])
    # A flood is several samples a step, which the node must absorb while keeping its rate; how
    # far beyond that a Python writer gets is the machine's business (19 kHz seen on a quiet
    # host, 6.3 kHz on a slower one).
    assert r["flood_rate_hz"] > 3_000, "the peer could not flood: test inconclusive"
    assert r["node_report"]["road_accepted"] > r["sent"]["flood"] // 2


@pytest.mark.parametrize("phase", ["follow", "bad", "flood", "after", "silence"])
def test_rate_is_kept_in_every_phase(road_run, phase):
    p = road_run["phases"][phase]
    assert p["steps_per_s_by_stamp"] == pytest.approx(1000.0, rel=1e-6)
    # As received in the phase's window: within 5 % (a 1 s phase that starts with a backlog
    # delivered late after the flood saw 1031 Hz on a busy host); the stamps above are exact.
    assert p["steps_per_s_received"] == pytest.approx(1000.0, rel=0.05), p
    # Bounded delay, the loop kept up: the median state arrives within 20 ms of its stamp (0.65 ms
    # seen). Not the p99: that is the scheduler's on a shared host (143 ms seen at load 12).
    assert p["latency_ms_p50"] < 20.0, p


def test_silence_holds_the_road_and_warns(road_run):
    assert "road_profile samples stopped coming" in road_run["node_stderr"]
    assert road_run["node_report"]["road_stale_steps"] > 300
