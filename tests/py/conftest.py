"""pytest set-up of the Python peer tests (tests/py).

Run them with the environment of scripts/test-env:

    scripts/test-env && source .test-env/env.sh && python -m pytest tests/py -q

Fixtures:
- `run_peer(script, *args, timeout_s=60, env=None) -> PeerResult`: runs a peer
  script (path relative to tests/py) in a fresh loopback-only network namespace
  (with a /dev/shm of its own) and returns its exit status, output and the JSON of
  its last stdout line. The output is printed too, so pytest shows it when the test
  fails.
- `run_in_netns(cmd, timeout_s=60, env=None) -> PeerResult`: the same for any command.
- `node_binary -> Path`: the quarter-car binary (`QC_BIN`, default
  target/release/quarter-car); fails the test if it is not built.
- `cyclone_types`: the Cyclone IDL module (qc_idl).
- `realtime_lock`: held for the whole test, so that tests running SCHED_FIFO work (a spinning
  or pinned real-time loop, a busy loop that starves a core) never run at the same time,
  whatever pytest-xdist's workers or another test run on this machine are doing.
"""

import fcntl
import os
import subprocess
import sys
import tempfile
from pathlib import Path

# One OpenBLAS thread, for the tests and every peer they start (set before NumPy loads): the
# reference models multiply 7x7 matrices, and OpenBLAS's thread pool on this 2-core machine,
# shared with a build or a CPU hog, made one RefModel 12 to 48 times slower (11.6-22 ms
# instead of 0.5-1.0 ms at load 15). A value set by the caller is kept.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import qc_peers  # noqa: E402


def pytest_sessionstart(session: pytest.Session) -> None:
    """Fail at once, with the fix, when the environment is not set up."""
    problems = []
    try:
        import quarter_car_msgs.msg  # noqa: F401
        import rclpy  # noqa: F401
    except ImportError as e:
        problems.append(f"cannot import the ROS packages ({e})")
    try:
        import cyclonedds  # noqa: F401
    except ImportError as e:
        problems.append(f"cannot import cyclonedds ({e})")
    if problems:
        raise pytest.UsageError(
            "; ".join(problems) + ": run scripts/test-env, then source .test-env/env.sh")
    probe = subprocess.run(["unshare", "-n", "-m", "--propagation", "private",
                            "mount", "-t", "tmpfs", "qc-shm", "/dev/shm"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        raise pytest.UsageError(
            "the peer tests run DDS only inside private network and mount namespaces (a "
            "/dev/shm of their own), and `unshare -n -m` with a tmpfs mount failed here "
            f"({probe.stderr.strip()}): run them as root")


@pytest.fixture
def run_peer():
    def run(script, *args, timeout_s: float = 60.0, env=None) -> qc_peers.PeerResult:
        res = qc_peers.run_peer(script, *map(str, args), timeout_s=timeout_s, env=env)
        print(res.describe())
        return res
    return run


@pytest.fixture
def run_in_netns():
    def run(cmd, timeout_s: float = 60.0, env=None) -> qc_peers.PeerResult:
        res = qc_peers.run_in_netns(cmd, timeout_s=timeout_s, env=qc_peers.peer_env(env))
        print(res.describe())
        return res
    return run


@pytest.fixture
def node_binary() -> Path:
    p = qc_peers.qc_bin()
    if not p.exists():
        pytest.fail(f"node binary {p} not found: cargo build --release, or set QC_BIN")
    return p


@pytest.fixture(scope="session")
def cyclone_types():
    return qc_peers.cyclone_types()


@pytest.fixture
def realtime_lock():
    # A SCHED_FIFO loop that spins a whole period takes about 95 % of a core (the kernel's RT
    # throttle), and one pinned to CPU 0 starves whatever else is pinned there: a test that
    # measures a stall of its own on CPU 0 would see the other's too. An advisory lock on a
    # file that every run on this machine shares keeps these tests one at a time.
    path = Path(tempfile.gettempdir()) / "quarter-car-tests-realtime.lock"
    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
