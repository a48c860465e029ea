"""A peer with a short participant lease keeps its readers while a 100-car fleet starts.

`quarter-car run --cars 100` creates some 5000 DDS entities and then starts 100 cars' threads;
a Cyclone DDS peer with a 1 s lease was there before it. What ran the lease out (main, lost in
2 of 3 runs at 100 cars, 6 times in one run): every car's thread, at its start, scanned every
descriptor of the process to keep the UDP sockets on loopback, 100 threads at once over
thousands of descriptors, which starved rustdds's threads of the CPU for seconds. The fleet
now does it once (src/node/fleet.rs). Should the lease still run out (a machine loaded beyond
this), rustdds rediscovers the peer from its next SPDP with the readers it had
(vendor/rustdds/PATCHED.md, change 7): the readers must still get states at the end.
"""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402

CARS, LEASE_S, SECONDS = 100, 1.0, 20.0


@pytest.fixture(scope="module")
def lease_run():
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/fleet_lease.py", str(CARS), str(LEASE_S), str(SECONDS),
                            timeout_s=240)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    return res.json


def test_a_cyclone_reader_with_a_short_lease_gets_states_until_the_end(lease_run):
    print("participants lost:", lease_run["participants_lost"],
          "rediscovered:", lease_run["participants_rediscovered"])
    assert lease_run["node_rc"] == 0, lease_run["node_stderr_tail"]
    for car in ("1", str(CARS)):
        assert lease_run["states"][car] > 0, lease_run
        # Still delivered at the end of the window: the reader was not dropped for good.
        assert lease_run["late_states"][car] > 0, lease_run
    if lease_run["participants_lost"]:
        assert lease_run["participants_rediscovered"] >= 1, lease_run["node_stderr_tail"]
