"""Clock modes of the live node (Cyclone DDS peer): sim time from /clock, lock-step
(one step per road sample, bit-identical reruns), as fast as possible; the timing
statistics on /diagnostics; road sources switched at run time."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402


def run(mode):
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/node_clock.py", mode, timeout_s=120)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    return res.json


def test_sim_time_steps_follow_clock():
    r = run("sim")
    # The node published every state of the 2 s of /clock, each stamped with the clock's time.
    assert r["node_report"]["published"] == 2000 and r["node_report"]["publish_errors"] == 0
    assert r["steps"][-1] == 2000 and r["stamps"][-1] == r["clock_end_ns"]
    assert r["stamp_is_clock_plus_step"]
    assert r["states_after_clock_stopped"] == 0, "steps went on without /clock"
    assert r["node_report"]["clock"] == "sim" and r["node_rc"] == 0
    # Every state arrived, the first /clock tick's burst of 10 too (a Cyclone reader took the
    # first HEARTBEAT it saw, piggybacked on that burst, as its start: vendor/rustdds/PATCHED.md).
    assert not r["missing"], f"states never arrived: steps {r['missing']}"
    assert r["received"] == 2000 and r["steps"] == [1, 2000] and r["gaps"] == 0


def test_lock_step_is_one_step_per_sample_and_deterministic():
    r = run("lockstep")
    assert r["received"] == [500, 500] and r["steps"] == [1, 2, 3]
    assert r["stamps_are_sample_stamps"]
    assert r["identical"], "two runs on the same input differ"
    ok, reason = r["use_sim_time_under_lock_step"]
    assert not ok and "use_sim_time = true" in reason and "lock-step" in reason, reason
    assert r["max_rel_error"] < 1e-9
    assert r["node_rc"] == [0, 0]


def test_fast_runs_all_steps_well_ahead_of_real_time():
    r = run("fast")
    rep = r["node_report"]
    assert rep["steps"] == 20000 and rep["published"] == 20000 and rep["output_drops"] == 0
    assert float(rep["wall_time_s"]) < 10.0, "20 s of simulated time must take far less"
    assert r["received"] > 0 and r["in_order"] and r["stamps_from_zero"]
    assert r["node_rc"] == 0


def test_diagnostics_carry_the_timing_statistics():
    r = run("diag")
    assert r["diagnostics"] >= 4  # every 0.5 s
    assert r["name"] == "/quarter_car: loop"
    for key in ("wake_latency_p50_us", "wake_latency_p99_us", "wake_latency_max_us", "overruns",
                "output_queue_max", "road_queue_max", "publish_latency_p99_us", "output_drops"):
        assert key in r["keys"]
    assert int(r["values"]["steps"]) > 2000


def test_road_source_switches_at_run_time():
    r = run("switch")
    ok = {label: (good, reason) for label, good, reason, _t, _tb in r["marks"]}
    assert ok["step"][0] and ok["zero"][0] and ok["iso8608"][0]
    assert not ok["bad"][0] and "road_iso8608_class" in ok["bad"][1] and "Z" in ok["bad"][1]
    seg = r["segments"]
    assert seg["step"][:2] == [0.05, 0.05]
    assert seg["zero"][:2] == [0.0, 0.0]
    lo, hi, n = seg["iso8608"]
    assert n > 100 and lo < hi and max(abs(lo), abs(hi)) < 0.2
    # the rejected change left the iso8608 road running
    lo, hi, _n = seg["bad"]
    assert lo < hi


def test_diagnostics_per_period_show_a_stall_once_beside_the_totals(realtime_lock):
    r = run("diag_stall")
    msgs = r["messages"]
    assert len(msgs) >= 8, len(msgs)  # 5.4 s at one per 0.5 s
    for _t, v in msgs:
        for key in ("period_s", "period_steps", "period_wake_latency_p50_us", "period_wake_latency_p99_us",
                    "period_wake_latency_max_us", "period_overruns", "period_output_queue_max",
                    "period_road_queue_max", "period_publish_latency_p99_us", "steps", "overruns"):
            assert key in v, key
    after = [v for t, v in msgs if t > r["stall_to"]]
    # The stall (0.3 s at 1 kHz, about 300 ticks) falls in one period: the one the loop caught
    # up in, the first message after it or the second (the first may be the period before, in
    # flight while the loop was starved) ...
    stalled = [i for i, v in enumerate(after[:2]) if v["period_missed_ticks"] >= 250]
    assert stalled, [v["period_missed_ticks"] for v in after]
    hit = after[stalled[0]]
    assert hit["period_overruns"] >= 1 and hit["period_wake_latency_max_us"] >= 250_000
    assert stalled[0] == 0 or after[0]["period_missed_ticks"] < 250, "counted in two periods"
    # ... the later ones start again without it: each counts only its own missed ticks, exactly
    # what the total grew by in it (a machine busy with other work may add stalls of its own,
    # which is why no size is asserted for them), while the totals keep it.
    later = after[stalled[0] + 1:]
    assert len(later) >= 3
    for a, b in zip([hit] + later, later):
        assert b["period_missed_ticks"] == b["missed_ticks"] - a["missed_ticks"], (a, b)
        assert b["wake_latency_max_us"] >= max(hit["period_wake_latency_max_us"],
                                               b["period_wake_latency_max_us"]), b
    print("period overruns after the stall:", [v["period_overruns"] for v in later])
    # Each period's step count is the loop rate times its length (catch-up keeps every tick).
    for v in later[1:]:
        assert abs(v["period_steps"] - 1000 * v["period_s"]) < 30, v
    # Consecutive periods add up to the totals.
    for a, b in zip(later, later[1:]):
        assert b["steps"] - a["steps"] == b["period_steps"]
        assert b["overruns"] - a["overruns"] == b["period_overruns"]


def test_use_sim_time_switches_the_clock_at_run_time():
    r = run("sim_switch")
    assert r["services_ready"]
    assert r["set_false"] == [True, ""] and r["set_true"] == [True, ""]
    rows = r["rows"]
    steps = [s for s, _stamp, _t in rows]
    assert steps == list(range(1, len(rows) + 1)), "a gap or a step back"
    sim1 = [(s, st) for s, st, _t in rows if st < 1500 * 10**9]
    wall = [(s, st, t) for s, st, t in rows if st > 10**18]
    sim2 = [(s, st) for s, st, _t in rows if 1500 * 10**9 < st < 10**18]
    assert len(sim1) + len(wall) + len(sim2) == len(rows)
    # from the params file: /clock time from 1000 s, one state per 1 ms of it, none without it
    assert len(sim1) == r["after_sim"] == 500 and r["while_clock_stopped"] == 0
    assert all(st == 1000 * 10**9 + s * 1_000_000 for s, st in sim1)
    # use_sim_time false: the wall clock, at 1 kHz from where sim time left off
    assert wall[0][0] == 501 and 450 <= len(wall) <= 2000, len(wall)
    # on the wall clock: read between the peer's clock before the switch and after the switch
    # back (how late a busy machine delivers them is not the node's to promise)
    assert all(r["wall_from_ns"] <= st <= r["wall_to_ns"] for _s, st, _t in wall), \
        ("stamps not on the wall clock", r["wall_from_ns"], wall[0], wall[-1], r["wall_to_ns"])
    assert all(b[1] - a[1] == 1_000_000 for a, b in zip(wall, wall[1:]))
    # true again: /clock time (from 2000 s), stepping with it, the step count going on
    offsets = {st - s * 1_000_000 for s, st in sim2}
    assert len(offsets) == 1 and len(sim2) >= 200, (offsets, len(sim2))
    first = sim2[0][1]
    assert 2000 * 10**9 < first < 2001 * 10**9 and (first - 2000 * 10**9) % 1_000_000 == 0
    assert r["node_rc"] == 0 and r["node_report"]["steps"] >= len(rows)
