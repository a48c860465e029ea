"""A reliable reader that stops acknowledging (issue 16): a Cyclone reader of ~/state whose
process is SIGSTOPped (its lease outlasting the run, so it stays matched) beside a healthy
Cyclone reader. ~/state is keep-last 10 (INTERFACE.md): the stalled reader must not hold the
writer back, so the healthy reader gets every state of the stall, and the node's statistics
say every step was published. Before the fix (vendor/rustdds/PATCHED.md, 4) the writer's
8192-sample window filled in 8.2 s at 1 kHz and every later state was refused for all readers
(counted only as publish_errors; the exit line said "0 dropped")."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402

# Steps after the stall: past the 8192-sample window, with margin.
AFTER_STEPS = 11000


@pytest.fixture(scope="module")
def stall_run():
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/node_stall.py", str(AFTER_STEPS), timeout_s=180)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    assert res.json["child_ready"], "the reader to be stalled never got a state"
    return res.json


def test_a_healthy_reader_gets_every_state_while_another_reader_is_stalled(stall_run):
    after = stall_run["healthy_after_stall"]
    assert stall_run["healthy_reached_target"], after
    assert after["count"] >= AFTER_STEPS
    assert after["gaps"] == 0 and after["count"] == after["span"], after


def test_the_node_says_every_step_was_published(stall_run):
    rep = stall_run["node_report"]
    assert stall_run["node_rc"] == 0
    assert rep["publish_errors"] == 0 and rep["output_drops"] == 0, rep
    assert rep["published"] == rep["steps"], rep
    assert "not published" not in stall_run["node_stderr_tail"]
    diag = stall_run["diagnostics"]
    assert diag["count"] > 0, diag
    assert diag["warn_not_published"] == 0 and diag["period_publish_errors_sum"] == 0, diag
