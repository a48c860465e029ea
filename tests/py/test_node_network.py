"""Networking and start-up of the live node: ROS_DOMAIN_ID is honoured, and with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (or ROS_LOCALHOST_ONLY=1) every UDP socket of
the node is on loopback (bound to 127.0.0.1 or tied to `lo`), checked with `ss`;
remapping and parameter files; SIGTERM; --realtime granted and refused."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402


def on_loopback(local: str) -> bool:
    return local.startswith("127.") or "%lo:" in local or local.startswith("[::1]")


@pytest.mark.parametrize("style", ["range", "old"])
def test_domain_and_loopback_only_sockets(style):
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/node_network.py", style, timeout_s=90)
    print(res.describe())
    r = res.json
    assert res.returncode == 0 and r and r["ok"], res.describe()
    assert r["seen_on_domain_7"] and not r["seen_on_domain_0"]
    assert r["node_udp_sockets"], "ss found no socket of the node"
    assert all(on_loopback(s) for s in r["node_udp_sockets"]), r["node_udp_sockets"]
    assert r["node_rc"] == 0


def peer(mode):
    import qc_peers

    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/node_network.py", mode, timeout_s=90)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    return res.json


def test_remapped_name_namespace_and_params_file_then_sigterm():
    r = peer("remap")
    assert r["seen"]
    assert "/car1/qc/state" in r["publishers"]
    assert {"/car1/qc/road_profile", "/car1/qc/suspension_params"} <= set(r["subscriptions"])
    assert r["params"] == {"sprung_mass": 300.0, "tire_stiffness": 180000.0,
                           "suspension_damping": 800.0, "road_source": "chirp"}
    assert r["node_rc"] == 0, r["stderr"]
    assert r["report"]["node"] == "/car1/qc" and r["report"]["steps"] > 0
    assert "stopping (signal)" in r["stderr"]


def test_parameter_services_move_with_the_node_and_follow_service_rules():
    r = peer("remap_services")
    assert r["seen"]
    rig = {f"/rig/car/{s}" for s in ("get_parameters", "get_parameter_types", "set_parameters",
                                     "set_parameters_atomically", "list_parameters")}
    assert rig | {"/rig/describe"} <= set(r["services"]), r["services"]
    assert not any(s.startswith("/quarter_car/") or s == "/rig/car/describe_parameters" for s in r["services"])
    # rmw_fastrtps mapping (rclpy) and rmw_cyclonedds mapping (Cyclone), at the remapped names
    assert r["rclpy_set"] == [[True, ""]] and r["rclpy_get"] == [300.0]
    assert r["rclpy_describe"] == ["sprung_mass"]
    assert r["cyclone_ready"] and r["cyclone_set"] == [[True, ""]]
    assert r["cyclone_get"] == [300.0, 60.0] and r["cyclone_describe"] == ["unsprung_mass"]
    assert r["node_rc"] == 0, r["stderr"]


def test_stopped_and_continued_node_stops_with_the_reason():
    r = peer("stop_cont")
    assert r["exited_after_s"] is not None and r["exited_after_s"] < 3.0, "the node ran on mute"
    assert r["node_rc"] == 1
    assert "error: the DDS stack's threads ended" in r["stderr"] and "Ctrl-Z" in r["stderr"]
    assert r["report"]["steps"] > 1000  # the statistics are still printed


def test_realtime_says_what_it_got_and_what_was_refused(realtime_lock):
    r = peer("realtime")
    root, no_caps = r["root"], r["no_caps"]
    assert root["rc"] == 0 and no_caps["rc"] == 0, "a refusal is not fatal"
    assert "SCHED_FIFO priority 80" in root["stderr"] and "pinned to CPU 0" in root["stderr"]
    assert "--realtime: SCHED_FIFO priority 80 refused" in no_caps["stderr"]
    assert "CAP_SYS_NICE" in no_caps["stderr"] and "mlockall refused" in no_caps["stderr"]
    assert no_caps["report"]["steps"] == 1000


def test_realtime_with_a_whole_period_spin_warns_of_the_rt_throttle(run_in_netns, node_binary,
                                                                  realtime_lock):
    """`--spin` of a whole period never sleeps; under SCHED_FIFO the kernel's RT throttle then
    may stop the loop for the rest of each RT period once its runtime is used. The node says so
    at start, with the kernel's settings; without --realtime the same spin is not warned about.

    How long the stall really is belongs to the kernel, not to the program: with other work on
    the machine it was 14 ms where the RT period less the runtime (50 ms) was expected: the
    kernel lends RT runtime between cores and shares it with other RT tasks. So the statistics are
    only required to report the wake-up latency, not a size for it."""
    import json
    import os
    rt_runtime_us = int(Path("/proc/sys/kernel/sched_rt_runtime_us").read_text())
    if os.geteuid() != 0 or rt_runtime_us < 0:
        pytest.skip("needs SCHED_FIFO granted (root) and the kernel's RT throttle on")
    runs = {}
    for name, flags in {"realtime": ["--realtime"], "plain": []}.items():
        res = run_in_netns([node_binary, "run", *flags, "--spin", "1000", "--duration", "2.5", "--json"], timeout_s=60)
        assert res.returncode == 0, res.describe()
        runs[name] = (res.stderr, json.loads(res.stdout.strip().splitlines()[-1]))
    stderr, report = runs["realtime"]
    assert "--spin 1000 busy-waits the whole 1000 us period under SCHED_FIFO" in stderr, stderr
    assert f"kernel.sched_rt_runtime_us = {rt_runtime_us}" in stderr
    assert report["wake_latency_max_us"] >= 0 and report["steps"] > 0, report
    stderr, report = runs["plain"]
    assert "RT throttle" not in stderr
    assert report["wake_latency_max_us"] >= 0 and report["steps"] > 0, report
