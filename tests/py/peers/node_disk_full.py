"""Peer: a node recording onto a disk that fills up mid-run.

    node_disk_full.py MOUNT_DIR COPY_TO

Run inside its own mount namespace with a small tmpfs on MOUNT_DIR (the test does that). The
node records there for 4 s at 1 kHz while this peer counts the states it publishes; the file is
copied to COPY_TO before the namespace goes. Prints the node's statistics, its stderr, its exit
status and the states received.
"""

import shutil
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import qc_peers  # noqa: E402


def main() -> None:
    qc_peers.assert_loopback_only()
    mount_dir, copy_to = Path(sys.argv[1]), Path(sys.argv[2])
    T = qc_peers.cyclone_types()
    dp = qc_peers.cyclone_participant()
    states = qc_peers.cyclone_reader(dp, "/quarter_car/state", T.QuarterCarState, qc_peers.ros_qos(depth=20000))
    steps = []
    with qc_peers.TakeThread(states, lambda got, _: steps.extend(m.step for m in got)):
        node = qc_peers.NodeProcess("run", "--record", str(mount_dir / "full.mcap"), "--wait-for-subscriber", "15",
                                    "--duration", "4", "--json").start()
        node.proc.wait(timeout=60)
        node.stop()
        time.sleep(0.3)
    shutil.copy(mount_dir / "full.mcap", copy_to)
    qc_peers.emit({"node": qc_peers.last_json_line(node.read_stdout()), "stderr": node.read_stderr(),
                   "rc": node.returncode, "received": len(steps), "gaps": qc_peers.step_gaps(steps)})


if __name__ == "__main__":
    main()
