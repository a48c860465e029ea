"""The live node's recording, read back by the real readers and replayed.

- Every state the node published is in the file (the step counter proves it: no gap, as many as
  the node counted), with the road samples it took and both parameter sets.
- Replaying the file through the model gives the recorded states bit for bit.
- A node killed with SIGKILL leaves a file that `recover` turns into a valid one holding all but
  at most the last second.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("QC_BIN", REPO / "target/release/quarter-car"))


def qc(*args, check=True):
    return subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True, check=check)


def test_recording_holds_every_published_state_and_replays_bit_identically(run_peer, tmp_path):
    path = tmp_path / "node.mcap"
    result = run_peer("peers/node_record.py", str(path), "stop", timeout_s=90)
    out = result.json
    stats = out["node"]
    assert stats["record_drops"] == 0 and stats["record_dropped_after_error"] == 0
    assert stats["record_states_written"] == stats["published"] == stats["steps"]
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
        by_topic = {}
        for _, channel, message, decoded in reader.iter_decoded_messages():
            by_topic.setdefault(channel.topic, []).append((message, decoded))
    steps = [d.step for _, d in by_topic["/quarter_car/state"]]
    assert steps == list(range(1, stats["steps"] + 1)), "every step, no gap"
    assert out["received_gaps"] == 0 and out["received"] >= len(steps) - 20  # DDS to the peer after the subscriber matched
    assert len(by_topic["/quarter_car/road_profile"]) == stats["road_accepted"] > 1000
    sets = [d for _, d in by_topic["/quarter_car/suspension_params"]]
    assert [s.suspension_damping for s in sets] == [sets[0].suspension_damping, 1503.7]
    assert len(by_topic["/diagnostics"]) >= 2
    replay = json.loads(qc("replay", path, "--json").stdout)
    assert replay["compared_states"] == len(steps)
    assert replay["bit_identical_states"] == len(steps), replay


def test_killed_node_loses_at_most_the_last_second(run_peer, tmp_path):
    path = tmp_path / "killed.mcap"
    out = run_peer("peers/node_record.py", str(path), "kill", timeout_s=90).json
    assert "truncated" in qc("info", path, check=False).stderr
    fixed = tmp_path / "fixed.mcap"
    report = json.loads(qc("recover", path, fixed, "--json").stdout)
    with open(fixed, "rb") as f:
        states = [d for _, c, _, d in make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True).iter_decoded_messages()
                  if c.topic == "/quarter_car/state"]
    assert report["messages_per_topic"]["/quarter_car/state"] == len(states) > 1000
    steps = [s.step for s in states]
    assert steps == list(range(1, len(steps) + 1))
    last_ns = states[-1].header.stamp.sec * 10**9 + states[-1].header.stamp.nanosec
    lost_s = (out["kill_ns"] - last_ns) * 1e-9
    assert lost_s <= 1.1, f"the recovered file ends {lost_s:.3f} s before the kill"


def test_disk_full_mid_run_keeps_the_node_running_and_the_file_readable(run_in_netns, tmp_path):
    """A 200 KiB disk fills after about two seconds of recording: the node keeps stepping and
    publishing every state, says so once, exits non-zero (the recording asked for is not there)
    and its statistics count the states really in the file: what `recover` gets back."""
    mount_dir = tmp_path / "small_disk"
    mount_dir.mkdir()
    copy = tmp_path / "full.mcap"
    peer = Path(__file__).resolve().parent / "peers" / "node_disk_full.py"
    script = f'mount -t tmpfs -o size=200k tmpfs "{mount_dir}" && exec "{sys.executable}" "{peer}" "{mount_dir}" "{copy}"'
    res = run_in_netns(["unshare", "-m", "sh", "-c", script], timeout_s=90)
    out = res.json
    stats = out["node"]
    assert stats["steps"] == stats["published"] == 4000, "the node kept its rate and published every step"
    assert out["gaps"] == 0
    assert 0 < stats["record_states_written"] < 4000 and stats["record_dropped_after_error"] > 0
    # Every state handed to the recorder is either in the file or counted lost.
    handed = stats["record_states_written"] + stats["record_states_lost"]
    assert 4000 - stats["record_drops"] <= handed <= 4000, stats
    assert out["rc"] == 1, out["stderr"]
    assert "error: the recording failed (" in out["stderr"] and "No space left on device" in out["stderr"]
    # Said once when it happened (the exit report repeats it among the statistics).
    live = [l for l in out["stderr"].splitlines() if l.startswith("[ERROR] recording:")]
    assert len(live) == 1 and "No space left on device" in live[0], out["stderr"]
    assert "No space left on device" in stats["record_error"]
    fixed = tmp_path / "fixed.mcap"
    report = json.loads(qc("recover", copy, fixed, "--json").stdout)
    states = report["messages_per_topic"]["/quarter_car/state"]
    assert 500 < states == stats["record_states_written"]


def test_record_replaces_nothing_unless_forced_and_never_its_own_input(run_in_netns, tmp_path):
    """`--record` onto an existing file (a typo: `--record victim.yaml`) is refused and the file
    is left as it was; `--force` replaces it. The `--replay` input is never written over, by its
    name, a symlink or with `--force`."""
    import hashlib

    victim = tmp_path / "victim.yaml"
    victim.write_text("precious: true\n")
    res = run_in_netns([str(BIN), "run", "--record", str(victim), "--duration", "0.5"], timeout_s=30)
    assert res.returncode == 1, res.describe()
    assert f"{victim} already exists; it is not replaced without --force" in res.stderr, res.stderr
    assert victim.read_text() == "precious: true\n"
    res = run_in_netns([str(BIN), "run", "--record", str(victim), "--force", "--duration", "0.5"],
                       timeout_s=30)
    assert res.returncode == 0, res.describe()
    assert victim.read_bytes().startswith(b"\x89MCAP0\r\n"), "replaced by the recording"

    source = REPO / "tests" / "data" / "node_150_steps.mcap"
    replayed = tmp_path / "in.mcap"
    replayed.write_bytes(source.read_bytes())
    link = tmp_path / "link.mcap"
    link.symlink_to(replayed)
    digest = hashlib.sha256(replayed.read_bytes()).hexdigest()
    for out, force in [(replayed, []), (replayed, ["--force"]), (link, ["--force"])]:
        res = run_in_netns([str(BIN), "run", "--replay", str(replayed), "--clock", "fast",
                            "--record", str(out), *force], timeout_s=30)
        assert res.returncode == 1, res.describe()
        assert f"{out} is the input {replayed}: a run never writes over what it reads" in res.stderr, \
            res.stderr
        assert hashlib.sha256(replayed.read_bytes()).hexdigest() == digest, "the input is untouched"
