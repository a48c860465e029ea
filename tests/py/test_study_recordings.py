"""The study's default recordings, as the PyPI `mcap` reader sees them: small, valid MCAP files
that keep exactly the windows their metadata states, and from which an independent sine fit
(numpy, not our estimator) gives the steady amplitudes the report states.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("QC_BIN", REPO / "target/release/quarter-car"))
STATE = "/quarter_car/state"


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The default study, run once (about 15 s on a quiet machine)."""
    out = tmp_path_factory.mktemp("study") / "out"
    run = subprocess.run([str(BIN), "study", "--out", str(out), "--json"], capture_output=True, text=True, check=True)
    return out, json.loads(run.stdout)


def metadata_of(reader):
    return {m.name: m.metadata for m in reader.iter_metadata()}["quarter_car"]


def test_every_recording_is_valid_mcap_keeping_exactly_its_stated_windows(study):
    out, summary = study
    files = sorted(out.glob("*.mcap"))
    # 6 cases of 4.2, 5 of 4.3, 24 runs of 4.4.
    assert len(files) == 35, [f.name for f in files]
    assert sum(f.stat().st_size for f in files) == summary["recorded_bytes"]
    for path in files:
        with open(path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            meta = metadata_of(reader)
            assert meta["recorded"] == "fit_windows", path.name
            windows = json.loads(meta["recorded_windows"])
            segments = json.loads(meta["segments"])
            # In order, apart, and each segment's fit (with the state before it) inside one.
            assert all(a <= b for a, b in windows) and all(w[1] + 1 < v[0] for w, v in zip(windows, windows[1:]))
            for s in segments:
                lo = max(s["first_step"], s["fit_first_step"] - 1)
                assert any(a <= lo and s["last_step"] <= b for a, b in windows), (path.name, s, windows)
            if path.name.startswith("4_4"):
                # The start-up from rest is kept too: its largest values are the report's.
                assert windows[0][0] == segments[0]["first_step"] == 1
            # Every message CRC-checked; the states are exactly the windows' steps.
            stats = reader.get_summary().statistics
            channel = next(c for c in reader.get_summary().channels.values() if c.topic == STATE)
            kept = sum(b - a + 1 for a, b in windows)
            assert stats.channel_message_counts[channel.id] == kept, path.name
            total = segments[-1]["last_step"]
            assert kept < total, path.name


def states(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        rows = [
            (m.step, m.road_displacement, m.sprung_acceleration, m.suspension_travel)
            for _, c, _, m in reader.iter_decoded_messages(topics=[STATE])
        ]
    return np.array(rows)


def test_the_kept_steps_and_an_independent_fit_of_a_4_4_file(study):
    out, summary = study
    rows = summary["section_4_4"]["runs"]
    for row in (rows[0], rows[-1]):
        path = out / row["file"]
        with open(path, "rb") as f:
            reader = make_reader(f)
            meta = metadata_of(reader)
        windows = json.loads(meta["recorded_windows"])
        (segment,) = json.loads(meta["segments"])
        s = states(path)
        steps = s[:, 0].astype(np.int64)
        want = np.concatenate([np.arange(a, b + 1) for a, b in windows])
        assert np.array_equal(steps, want), path.name
        # The start-up's largest values, as the report states them, are in the file.
        assert np.max(np.abs(s[:, 2])) == row["startup_max_acceleration_m_per_s2"]
        assert np.max(np.abs(s[:, 3])) == row["startup_max_travel_m"]
        # A least-squares sine fit over the fit window, against the closed form.
        fit = (steps >= segment["fit_first_step"]) & (steps <= segment["last_step"])
        t = steps[fit] * 1e-3
        w = 2 * np.pi * segment["frequency_hz"]
        basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
        amplitude = lambda y: float(np.hypot(*np.linalg.lstsq(basis, y, rcond=None)[0][:2]))
        assert amplitude(s[fit, 1]) == pytest.approx(0.02, rel=1e-9)
        assert amplitude(s[fit, 2]) == pytest.approx(row["exact_acceleration_amplitude_m_per_s2"], rel=1e-6)
        assert amplitude(s[fit, 3]) == pytest.approx(row["exact_travel_amplitude_m"], rel=1e-6)
