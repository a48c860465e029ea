"""Recordings as the ecosystem's real readers see them (no DDS here: batch recordings).

Each reader is the one a user's tool is built on: the `mcap` Python reader (every CRC and the
summary), `mcap-ros2-support` (decoding with the schema stored in the file), `rosbags` (a bare
.mcap as a rosbag2 bag), `rerun mcap convert` (Rerun), and @mcap/core with
@foxglove/rosmsg2-serialization (Foxglove, in tests/js). Values are checked against physics,
not against our own reader: the road is the sine asked for, travel and tyre deflection are the
differences of the displacements, the accelerations obey the paper's equations of motion, and
the steady state has the analytic gain.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader, NonSeekingReader
from mcap_ros2.decoder import DecoderFactory

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("QC_BIN", REPO / "target/release/quarter-car"))
STATE = "/quarter_car/state"
PARAMS = "/quarter_car/suspension_params"


def qc(*args, check=True, **kw):
    return subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True, check=check, **kw)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A two-frequency batch recording: 1 Hz then 9 Hz, each from rest."""
    path = tmp_path_factory.mktemp("rec") / "sweep.mcap"
    qc("simulate", "--frequency", "1,9", "--amplitude", "0.02", "--out", path)
    return path


def decoded(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(c.topic, m.log_time, m.publish_time, d) for _, c, m, d in reader.iter_decoded_messages()]


def test_mcap_reader_checks_every_crc_and_the_summary(sweep):
    with open(sweep, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        summary = reader.get_summary()
        counts = {}
        for _, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert header.profile == "ros2"
    stats = summary.statistics
    assert stats.message_count == sum(counts.values())
    by_id = {c.id: c.topic for c in summary.channels.values()}
    assert {by_id[i]: n for i, n in stats.channel_message_counts.items()} == counts
    assert counts[PARAMS] == 1
    assert stats.chunk_count == len(summary.chunk_indexes) > 1
    assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        qos = channel.metadata["offered_qos_profiles"]
        assert "reliability: 1" in qos and "durability: 2" in qos and "depth: 10" in qos
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        assert schema.name.count("/msg/") == 1
        assert "MSG: std_msgs/msg/" not in schema.data.decode()
    names = [m.name for m in reader.iter_metadata()] if False else None
    with open(sweep, "rb") as f:
        names = [m.name for m in make_reader(f).iter_metadata()]
    assert "quarter_car" in names and "rosbag2" in names


def test_every_message_decodes_to_the_physics_asked_for(sweep):
    messages = decoded(sweep)
    params = [d for t, _, _, d in messages if t == PARAMS][0]
    states = [(lt, pt, d) for t, lt, pt, d in messages if t == STATE]
    m2, m1 = params.sprung_mass, params.unsprung_mass
    ks, c, kw = params.suspension_stiffness, params.suspension_damping, params.tire_stiffness
    with open(sweep, "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}["quarter_car"]
    segments = json.loads(meta["segments"])
    assert [s["frequency_hz"] for s in segments] == [1.0, 9.0]
    steps = np.array([d.step for _, _, d in states])
    assert steps[0] == 1 and np.all(np.diff(steps) == 1), "no gap in step"
    for log_time, publish_time, d in states:
        t_ns = d.header.stamp.sec * 1_000_000_000 + d.header.stamp.nanosec
        assert log_time == publish_time == t_ns == d.step * 1_000_000
        assert d.header.frame_id == "quarter_car"
    y2 = np.array([d.sprung_displacement for _, _, d in states])
    y1 = np.array([d.unsprung_displacement for _, _, d in states])
    v2 = np.array([d.sprung_velocity for _, _, d in states])
    v1 = np.array([d.unsprung_velocity for _, _, d in states])
    r = np.array([d.road_displacement for _, _, d in states])
    a2 = np.array([d.sprung_acceleration for _, _, d in states])
    a1 = np.array([d.unsprung_acceleration for _, _, d in states])
    assert np.array_equal(np.array([d.suspension_travel for _, _, d in states]), y2 - y1)
    assert np.array_equal(np.array([d.tire_deflection for _, _, d in states]), y1 - r)
    # The paper's equations of motion, from the recorded parameters.
    assert np.allclose(m2 * a2, -ks * (y2 - y1) - c * (v2 - v1), rtol=0, atol=1e-9)
    assert np.allclose(m1 * a1, ks * (y2 - y1) + c * (v2 - v1) - kw * (y1 - r), rtol=0, atol=1e-9)
    for seg in segments:
        f = seg["frequency_hz"]
        idx = (steps >= seg["first_step"]) & (steps <= seg["last_step"])
        t_local = (steps[idx] - seg["first_step"] + 1) * 1e-3
        assert np.allclose(r[idx], 0.02 * np.sin(2 * np.pi * f * t_local), rtol=0, atol=1e-14)
        # Steady state against the closed-form gain, computed here independently.
        fit = (steps >= seg["fit_first_step"]) & (steps <= seg["last_step"])
        t = (steps[fit] - seg["first_step"] + 1) * 1e-3
        basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)])
        coef, *_ = np.linalg.lstsq(basis, y2[fit], rcond=None)
        s = 2j * np.pi * f
        d_s = m1 * m2 * s**4 + c * (m1 + m2) * s**3 + (ks * (m1 + m2) + kw * m2) * s**2 + c * kw * s + ks * kw
        gain = abs(kw * (c * s + ks) / d_s)
        assert math.hypot(coef[0], coef[1]) / 0.02 == pytest.approx(gain, rel=1e-5)


def test_rosbags_opens_the_bare_file_as_a_rosbag2_bag(sweep):
    from rosbags.highlevel import AnyReader

    reference = {(t, lt): d for t, lt, _, d in decoded(sweep)}
    with AnyReader([sweep]) as reader:
        types = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        assert types[STATE][0] == "quarter_car_msgs/msg/QuarterCarState"
        assert types[PARAMS] == ("quarter_car_msgs/msg/SuspensionParams", 1)
        n = 0
        for connection, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            ref = reference[(connection.topic, timestamp)]
            if connection.topic == STATE:
                assert msg.step == ref.step
                assert msg.sprung_acceleration == ref.sprung_acceleration
                assert msg.header.frame_id == ref.header.frame_id
            n += 1
        assert n == len(reference) == reader.message_count


def test_rerun_converts_with_every_topic_decoded(sweep, tmp_path):
    rerun = shutil.which("rerun")
    assert rerun, "rerun-sdk's CLI is part of the test environment (scripts/test-env)"
    rrd = tmp_path / "sweep.rrd"
    out = subprocess.run([rerun, "mcap", "convert", str(sweep), "-o", str(rrd)], capture_output=True, text=True)
    # rerun mcap convert exits 0 even on files it cannot read: check what it produced.
    assert rrd.exists() and rrd.stat().st_size > 0, out.stderr
    verify = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert verify.returncode == 0, verify.stderr
    printed = subprocess.run([rerun, "rrd", "print", str(rrd)], capture_output=True, text=True, check=True).stdout
    rows = {}
    for line in printed.splitlines():
        # "Chunk(...) with 1000 rows (147 KiB) - /quarter_car/state - data columns: [quarter_car_msgs.msg.QuarterCarState:message]"
        if ":message]" in line and " rows " in line:
            n = int(line.split(" with ")[1].split(" rows")[0])
            entity = line.split(" - ")[1].strip()
            column = line.split("data columns: [")[1].rstrip("]")
            rows[(entity, column)] = rows.get((entity, column), 0) + n
    counts = {}
    for t, _, _, _ in decoded(sweep):
        counts[t] = counts.get(t, 0) + 1
    assert rows == {
        (STATE, "quarter_car_msgs.msg.QuarterCarState:message"): counts[STATE],
        (PARAMS, "quarter_car_msgs.msg.SuspensionParams:message"): counts[PARAMS],
    }


def test_foxglove_reader_decodes_every_message_with_nothing_left_over(sweep):
    node = shutil.which("node")
    assert node, "Node.js runs the Foxglove readers (tests/js)"
    out = subprocess.run([node, str(REPO / "tests/js/read_mcap.mjs"), str(sweep)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["profile"] == "ros2"
    assert result["mismatches"] == 0, result["firstMismatch"]
    states = [d for t, _, _, d in decoded(sweep) if t == STATE]
    fox = result["topics"][STATE]
    assert fox["schema"] == "quarter_car_msgs/msg/QuarterCarState"
    assert fox["count"] == len(states)
    for mine, theirs in ((states[0], fox["first"]), (states[-1], fox["last"])):
        assert theirs["step"] == mine.step
        assert theirs["sprung_displacement"] == mine.sprung_displacement
        assert theirs["header"]["frame_id"] == "quarter_car"
    assert result["topics"][PARAMS]["first"]["suspension_stiffness"] > 12182


def test_a_killed_writer_leaves_what_streaming_readers_and_recover_read(tmp_path):
    path = tmp_path / "killed.mcap"
    # A long sweep writes for several seconds; kill it mid-way.
    proc = subprocess.Popen([str(BIN), "simulate", "--sweep-from-hz", "0.1", "--sweep-to-hz", "25", "--sweep-step-hz", "0.1",
                             "--settle", "10", "--out", str(path)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # Killed once some 150 000 states are on disk (about 100 bytes a state): a condition with a
    # deadline, not a fixed wait (a 2 s wait left 78 000 states at load 15).
    deadline = time.monotonic() + 120
    while (not path.exists() or path.stat().st_size < 15_000_000) and time.monotonic() < deadline:
        assert proc.poll() is None, "the sweep ended before it was killed"
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    size = path.stat().st_size
    assert size > 1_000_000
    info = qc("info", path, check=False)
    assert info.returncode != 0 and "truncated" in info.stderr and "recover" in info.stderr
    # A streaming reader gets every complete chunk.
    streamed = []
    with open(path, "rb") as f:
        try:
            for _, channel, message in NonSeekingReader(f).iter_messages(log_time_order=False):
                if channel.topic == STATE:
                    streamed.append(message.log_time)
        except Exception:
            pass
    assert len(streamed) > 100_000
    out = tmp_path / "recovered.mcap"
    rec = qc("recover", path, out, "--json")
    report = json.loads(rec.stdout)
    assert report["messages_per_topic"][STATE] == len(streamed)
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        times = [m.log_time for _, c, m in reader.iter_messages() if c.topic == STATE]
    assert times == streamed
    assert np.all(np.diff(times) == 1_000_000), "a prefix with no gap"
    # The flush policy: at most 1 s of log time is in the chunk that was open at the kill, and
    # the chunk before it closed at most 1 s after the previous one.
    chunk_starts = []
    with open(out, "rb") as f:
        chunk_starts = [ci.message_start_time for ci in make_reader(f).get_summary().chunk_indexes]
    spans = np.diff(sorted(chunk_starts))
    assert spans.max() <= 1_000_000_000 + 1_000_000


def test_bad_paths_and_files_give_clear_errors(tmp_path):
    missing = tmp_path / "no" / "such" / "dir" / "x.mcap"
    started = time.monotonic()
    out = qc("simulate", "--frequency", "0.1", "--out", missing, check=False)
    assert out.returncode != 0 and "folder does not exist" in out.stderr and str(missing) in out.stderr
    assert time.monotonic() - started < 5, "refused before the run"
    foreign = tmp_path / "foreign.mcap"
    foreign.write_bytes(b"PK\x03\x04 this is a zip, not an MCAP file" * 10)
    out = qc("info", foreign, check=False)
    assert out.returncode != 0 and "not an MCAP file" in out.stderr and "panicked" not in out.stderr
    out = qc("recover", foreign, tmp_path / "o.mcap", check=False)
    assert out.returncode != 0 and "not an MCAP file" in out.stderr
    readonly = tmp_path / "ro"
    readonly.mkdir()
    readonly.chmod(0o500)
    out = qc("simulate", "--frequency", "1", "--out", readonly / "x.mcap", check=False)
    if os.geteuid() != 0:  # root writes anywhere
        assert out.returncode != 0 and "Permission denied" in out.stderr


def test_disk_full_keeps_what_was_written_readable(tmp_path):
    """A 1 MiB tmpfs fills mid-run: the run says so and exits non-zero, and the file up to that
    point is readable by streaming readers and by recover (needs root for the mount)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    script = (
        'set -e; d=$(mktemp -d); mount -t tmpfs -o size=1m tmpfs "$d"; '
        f'"{BIN}" simulate --sweep-from-hz 1 --sweep-to-hz 20 --sweep-step-hz 1 --out "$d/full.mcap" '
        f'> /dev/null 2> "{tmp_path}/err.txt" || echo "exit $?" > "{tmp_path}/status.txt"; '
        f'cp "$d/full.mcap" "{tmp_path}/full.mcap"; umount "$d"'
    )
    subprocess.run(["unshare", "-m", "sh", "-c", script], check=True)
    err = (tmp_path / "err.txt").read_text()
    assert (tmp_path / "status.txt").read_text().startswith("exit "), "a full disk is an error"
    assert "No space left on device" in err and "full.mcap" in err, err
    out = tmp_path / "recovered.mcap"
    report = json.loads(qc("recover", tmp_path / "full.mcap", out, "--json").stdout)
    assert report["messages_per_topic"][STATE] > 1000
    with open(out, "rb") as f:
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) == report["messages"]


def test_topic_type_hash_is_the_one_rosidl_computed(sweep):
    """The `topic_type_hash` of each channel equals the hash rosidl wrote into the type
    description of the interface package built from msg/ (scripts/test-env)."""
    prefixes = os.environ.get("AMENT_PREFIX_PATH", "").split(":")

    def rosidl_hash(type_name):
        pkg, _, ty = type_name.split("/")
        for prefix in prefixes:
            path = Path(prefix) / "share" / pkg / "msg" / f"{ty}.json"
            if path.exists():
                return json.loads(path.read_text())["type_hashes"][0]["hash_string"]
        raise AssertionError(f"no type description of {type_name} under {prefixes}")

    with open(sweep, "rb") as f:
        summary = make_reader(f).get_summary()
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert channel.metadata["topic_type_hash"] == rosidl_hash(schema.name), schema.name


def test_a_corrupt_chunk_is_named_by_info_analyze_and_replay(sweep, tmp_path):
    """One flipped byte in the middle of a chunk: the PyPI reader's CRC check refuses the file,
    and so must ours, naming the file, instead of reporting what it could read as the whole."""
    with open(sweep, "rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[1]
    data = bytearray(sweep.read_bytes())
    data[chunk.chunk_start_offset + chunk.chunk_length // 2] ^= 0xFF
    corrupt = tmp_path / "corrupt.mcap"
    corrupt.write_bytes(bytes(data))
    with open(corrupt, "rb") as f, pytest.raises(Exception):
        list(make_reader(f, validate_crcs=True).iter_messages())
    for command in ("info", "analyze", "replay"):
        out = qc(command, corrupt, check=False)
        assert out.returncode != 0, (command, out.stdout[-500:])
        assert str(corrupt) in out.stderr, (command, out.stderr)
        assert (f"corrupt at byte {chunk.chunk_start_offset}: the chunk's CRC does not match"
                in out.stderr), (command, out.stderr)
        assert "panicked" not in out.stderr
