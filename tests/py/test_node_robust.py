"""The node under hostile but realistic use (issue 16, node side): signals stop it at any
rate with its recording finished; bad options and absurd parameters are refused by name with
the range. Every node runs in its own loopback-only network namespace (run_peer)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402


def peer(mode):
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/node_robust.py", mode, timeout_s=240)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    return res.json


def test_sigint_sigterm_and_sighup_stop_a_slow_node_at_once_with_its_recording():
    runs = peer("signals")["runs"]
    for sig, r in runs.items():
        print(sig, f"stopped in {r['stopped_s'] * 1000:.0f} ms")
        assert r["up"], r["stderr"]
        # The period is 100 s: a stop that waited for the next tick would take that long.
        # 100 ms is what the node takes on a quiet machine; 5 s leaves room for a busy one.
        assert r["stopped_s"] < 5.0, (sig, r)
        assert r["rc"] == 0, (sig, r["stderr"])
        assert r["report"] is not None and r["report"]["steps"] == 0, (sig, r["report"])
        assert "stopping (signal)" in r["stderr"], (sig, r["stderr"])
        assert r["finished_recording"] is True, (sig, r["finished_recording"])


def test_bad_options_and_absurd_parameters_are_refused_by_name():
    r = peer("options")
    want = {
        "diag0": "--diagnostics-period 0 s is invalid: it must be finite and at least 0.01 s",
        "timeout_nan": "--road-timeout NaN s is invalid: it must be finite and at least 0",
        "prio_no_rt": "--rt-priority 150 is invalid: it must be in 1-99",
        "rate_neg": "--rate -1 Hz is invalid: it must be in (0, 1e6]",
        "mass_huge": "sprung_mass = 1e308 is out of range: it must be in [1, 100000] kg",
        "mass_tiny": "sprung_mass = 5e-324 is out of range: it must be in [1, 100000] kg",
        "amp_huge": "road_amplitude = 1e308 is out of range: it must be in [0, 10] m",
        "min_above_max": "min_damping = 6000 is invalid: it must be at most max_damping = 5000",
    }
    for key, text in want.items():
        got = r["refused"][key]
        assert got["rc"] != 0 and text in got["stderr"], (key, got)
        assert "0000000000" not in got["stderr"], (key, got)  # no 309-digit numbers
    cpu = r["cpu"]
    assert cpu["rc"] == 0, cpu["stderr"]
    assert "--cpu: pinning to CPU 99 refused" in cpu["stderr"], cpu["stderr"]
    assert "--realtime" not in cpu["stderr"], cpu["stderr"]
