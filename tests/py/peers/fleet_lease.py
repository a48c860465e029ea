"""Peer: a Cyclone DDS reader on cars of a fleet that takes long to start, with a short
participant lease on the Cyclone side.

    fleet_lease.py CARS LEASE_S SECONDS [NODE_LOG]

The Cyclone participant (lease LEASE_S, from a copy of tests/py/cyclonedds.xml) exists before
the node starts, so the node discovers it during its start-up, while it creates the cars'
DDS entities. `quarter-car run --cars CARS` then runs; Cyclone reads car 1's and car CARS's
~/state. Once both readers are matched, it takes states for SECONDS and counts them per car,
and those of the last LATE_S apart (a reader the node dropped gets none there).
Prints one JSON line: states per car, when the first came, and how often rustdds (RUST_LOG
rustdds::discovery=info) declared a participant lost or rediscovered one. NODE_LOG, if given,
gets the node's whole stderr; QC_NODE_RUST_LOG adds to the node's RUST_LOG.
"""

import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import qc_peers  # noqa: E402

LATE_S = 5.0


def lease_config(lease_s: float, folder: Path) -> Path:
    """tests/py/cyclonedds.xml with `<LeaseDuration>` set."""
    text = qc_peers.CYCLONE_XML.read_text()
    discovery = "<Discovery>"
    assert discovery in text, "tests/py/cyclonedds.xml has no <Discovery> element"
    lease = f"\n      <LeaseDuration>{lease_s}s</LeaseDuration>"
    text = text.replace(discovery, discovery + lease, 1)
    path = folder / "cyclonedds-lease.xml"
    path.write_text(text)
    return path


def main() -> None:
    qc_peers.assert_loopback_only()
    cars, lease_s, seconds = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    watched = sorted({1, cars})
    tmp = tempfile.TemporaryDirectory()
    os.environ["CYCLONEDDS_URI"] = lease_config(lease_s, Path(tmp.name)).as_uri()
    T = qc_peers.cyclone_types()
    out: dict = {"ok": False, "cars": cars, "lease_s": lease_s}
    dp = qc_peers.cyclone_participant()
    readers = {k: qc_peers.cyclone_reader(dp, f"/car{k}/quarter_car/state", T.QuarterCarState,
                                          qc_peers.ros_qos(depth=1000)) for k in watched}
    env = dict(os.environ, RUST_LOG="quarter_car=info,rustdds::discovery=info,"
               + os.environ.get("QC_NODE_RUST_LOG", ""))
    node = qc_peers.NodeProcess("run", "--cars", str(cars), "--json", env=env)
    t0 = time.monotonic()
    steps: dict = {k: [] for k in watched}
    first_s: dict = {}
    late: dict = {k: 0 for k in watched}  # states taken in the window's last LATE_S
    late_from = float("inf")

    def take() -> None:
        for k, r in readers.items():
            got = [s.step for s in qc_peers.take_samples(r, 4096)]
            if got and k not in first_s:
                first_s[k] = round(time.monotonic() - t0, 1)
            if time.monotonic() >= late_from:
                late[k] += len(got)
            steps[k].extend(got)

    with node:
        matched = qc_peers.wait_until(
            lambda: all(r.get_matched_publications() for r in readers.values()), 120.0)
        out["matched_s"] = round(time.monotonic() - t0, 1) if matched else None
        end = time.monotonic() + seconds
        late_from = end - LATE_S
        while time.monotonic() < end and node.alive():
            take()
            time.sleep(0.05)
        take()
        out["still_matched"] = {k: bool(r.get_matched_publications()) for k, r in readers.items()}
        node.stop()
    out["node_rc"] = node.returncode
    err = node.stderr
    if len(sys.argv) > 4:
        Path(sys.argv[4]).write_text(err)
    out["participants_lost"] = err.count("participant cleanup - deleting participant proxy")
    out["participants_rediscovered"] = err.count("Rediscovered participant")
    out["states"] = {k: len(v) for k, v in steps.items()}
    out["first_state_s"] = first_s
    out["late_states"] = late
    out["gaps"] = {k: qc_peers.step_gaps(sorted(v)) for k, v in steps.items()}
    out["node_stderr_tail"] = "\n".join(
        line for line in err.splitlines()
        if "participant" in line.lower() or "error" in line.lower())[-4000:]
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
