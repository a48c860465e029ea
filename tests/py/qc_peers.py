"""Shared infrastructure of the Python peer tests of quarter-car.

Imported both by pytest (tests/py/test_*.py, through conftest.py) and by the peer
scripts those tests start inside a loopback-only network namespace. Three parts:

1. Network namespaces: `run_in_netns()` runs a command in a fresh namespace that
   holds only `lo`, with a timeout, and parses the JSON document a peer prints as
   its last stdout line (`emit()`). A peer script calls `assert_loopback_only()`
   first, so that it can never talk DDS on a real network by mistake.
2. Cyclone DDS IDL (Python `cyclonedds`): the three quarter_car_msgs messages as
   INTERFACE.md lays them out (types `quarter_car_msgs::msg::dds_::X_`, final,
   XCDR1), std_msgs/builtin_interfaces, and the rcl_interfaces parameter services
   in rmw_cyclonedds's service mapping, with `CycloneServiceClient` and
   `CycloneServiceServer`.
3. Peers: `NodeProcess` starts and stops the node binary (`QC_BIN`, default
   target/release/quarter-car); `rclpy_node()` makes an rclpy node (rmw_fastrtps_cpp)
   with a spinning executor and shuts it down in the order that does not abort.

The rmw_cyclonedds service mapping (rmw_cyclonedds_cpp/src/serdata.hpp,
`cdds_request_header_t`; rmw_node.cpp, rmw_send_request / rmw_send_response):
a request and its reply are ordinary samples on DDS topics
`rq/<node fqn>/<service>Request` and `rr/<node fqn>/<service>Reply`, with the plain
type names `rcl_interfaces::srv::dds_::SetParameters_Request_` /
`..._Response_`. The CDR payload is one struct: `uint64 guid`, `int64 seq`, then the
request (or response) fields, all aligned from the start of the payload after the
4-byte encapsulation header. The client sets guid to its request writer's DDS
instance handle (`dds_get_instance_handle`, a 64-bit number) and seq to a counter
(rmw: `++next_request_id`, so the first is 1); the service echoes both unchanged in
the reply, and a client keeps only replies whose guid is its own (rmw_take_response
filters on guid == its pubiid). Nothing of the request id travels in inline QoS, unlike
rmw_fastrtps's mapping (which carries it as related_sample_identity and has no
payload header); both mappings use the same topic names.

Units: seconds for every timeout.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Optional, Sequence

REPO_ROOT = Path(__file__).resolve().parents[2]
TESTS_PY = Path(__file__).resolve().parent
CYCLONE_XML = TESTS_PY / "cyclonedds.xml"

#: Shell snippet run in the new namespaces: a private /dev/shm, loopback up, then the command.
#: Fast DDS (rclpy's RMW) moves data through shared-memory ports named by UDP port number
#: (/dev/shm/fastrtps_port7413 ...), which a network namespace does not separate: two tests
#: running side by side (pytest -n) would pick the same participant ids and ports and share
#: those files. A tmpfs of its own per namespace keeps them apart, and goes with its last process
#: (no fastrtps_* files left behind by a killed peer).
_NETNS_PRELUDE = 'mount -t tmpfs -o mode=1777 qc-shm /dev/shm && ip link set lo up && exec "$@"'


# --------------------------------------------------------------------------------------
# 1. Network namespaces and peer results
# --------------------------------------------------------------------------------------

def qc_bin() -> Path:
    """The node binary: env `QC_BIN`, else target/release/quarter-car in the repo."""
    p = Path(os.environ.get("QC_BIN", REPO_ROOT / "target" / "release" / "quarter-car"))
    return p if p.is_absolute() else (REPO_ROOT / p)


def peer_env(extra: Optional[dict[str, str]] = None) -> dict[str, str]:
    """Environment for a peer: the current one plus the DDS settings the tests rely on.

    Keeps whatever `.test-env/env.sh` exported, makes sure tests/py is importable
    (so a peer can `import qc_peers`), and sets the loopback-only DDS variables.
    """
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(TESTS_PY), env.get("PYTHONPATH", "")) if p
    )
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("CYCLONEDDS_URI", CYCLONE_XML.as_uri())
    env.setdefault("QC_BIN", str(qc_bin()))
    env["PYTHONUNBUFFERED"] = "1"
    if extra:
        env.update(extra)
    return env


@dataclass
class PeerResult:
    """What a command run in a network namespace left behind."""

    cmd: list[str]
    returncode: Optional[int]  # None: killed at the timeout
    stdout: str
    stderr: str
    elapsed_s: float
    timed_out: bool
    json: Any = None  # the last non-empty stdout line, parsed; None if it is not JSON

    def describe(self, tail_chars: int = 4000) -> str:
        """A short report for assertion messages."""
        return (
            f"cmd={self.cmd!r} rc={self.returncode} timed_out={self.timed_out} "
            f"elapsed={self.elapsed_s:.1f}s\n--- stdout (tail) ---\n{self.stdout[-tail_chars:]}"
            f"\n--- stderr (tail) ---\n{self.stderr[-tail_chars:]}"
        )


def last_json_line(text: str) -> Any:
    """Parse the last non-empty line of `text` as JSON; None if there is none or it fails."""
    for line in reversed(text.splitlines()):
        line = line.strip()
        if line:
            try:
                return json.loads(line)
            except ValueError:
                return None
    return None


def run_in_netns(
    cmd: Sequence[str],
    timeout_s: float = 60.0,
    env: Optional[dict[str, str]] = None,
    cwd: Optional[Path] = None,
) -> PeerResult:
    """Run `cmd` in a fresh network namespace holding only loopback (needs root).

    `unshare -n -m` gives the command its own network and mount namespaces; a private
    /dev/shm is mounted, `lo` brought up inside and the command exec'd. Nothing in it
    can reach another host, and parallel tests cannot see each other, over the network
    or through Fast DDS's shared memory. At the timeout the whole process group is
    killed (the namespaces go with their last process). stdout/stderr are captured in full.
    """
    full = ["unshare", "-n", "-m", "--propagation", "private", "bash", "-c", _NETNS_PRELUDE,
            "_", *map(str, cmd)]
    t0 = time.monotonic()
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(
            full,
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=err,
            env=env if env is not None else peer_env(),
            cwd=str(cwd or REPO_ROOT),
            start_new_session=True,
        )
        timed_out = False
        try:
            rc: Optional[int] = proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            timed_out = True
            _kill_group(proc, grace_s=3.0)
            rc = None
        else:
            # The peer is done; end anything it left behind in its group.
            _kill_group(proc, grace_s=0.0)
        out.seek(0)
        err.seek(0)
        stdout = out.read().decode("utf-8", "replace")
        stderr = err.read().decode("utf-8", "replace")
    return PeerResult(
        cmd=list(map(str, cmd)),
        returncode=rc,
        stdout=stdout,
        stderr=stderr,
        elapsed_s=time.monotonic() - t0,
        timed_out=timed_out,
        json=last_json_line(stdout),
    )


def run_peer(script: Path | str, *args: str, timeout_s: float = 60.0,
             env: Optional[dict[str, str]] = None) -> PeerResult:
    """Run a Python peer script (path relative to tests/py or absolute) in a netns."""
    path = Path(script)
    if not path.is_absolute():
        path = TESTS_PY / path
    return run_in_netns([sys.executable, str(path), *args], timeout_s=timeout_s,
                        env=peer_env(env))


def _kill_group(proc: subprocess.Popen, grace_s: float) -> None:
    """End the process group of `proc`: SIGTERM, `grace_s` for the leader, then SIGKILL.

    With grace_s 0 (the leader has already exited) only leftovers get SIGKILL.
    """
    pgid = proc.pid  # start_new_session=True: the leader's pid is the group id
    if grace_s > 0:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(pgid, signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=grace_s)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(pgid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=2.0)


def assert_loopback_only() -> None:
    """Refuse to go on unless this process sees no network interface but `lo`.

    Every peer script calls it first: the DDS traffic of the tests must never leave
    the machine, and outside a namespace `eth0` is one hop from other hosts.
    """
    # Not /sys/class/net: sysfs shows the namespace it was mounted in, not ours.
    import socket

    ifaces = sorted(name for _idx, name in socket.if_nameindex())
    if ifaces != ["lo"]:
        raise SystemExit(
            f"refusing to run DDS outside a loopback-only network namespace "
            f"(interfaces: {ifaces}); run it through qc_peers.run_in_netns"
        )


def emit(result: Any) -> None:
    """Print a peer's result as one JSON line on stdout (the last line pytest reads)."""
    sys.stdout.write(json.dumps(result, default=_json_default) + "\n")
    sys.stdout.flush()


def _json_default(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj):
        return dataclasses.asdict(obj)
    if isinstance(obj, (bytes, bytearray)):
        return obj.hex()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def wait_until(pred: Callable[[], Any], timeout_s: float, period_s: float = 0.02) -> Any:
    """Poll `pred` until it returns a truthy value (returned) or the timeout (None)."""
    deadline = time.monotonic() + timeout_s
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() >= deadline:
            return None
        time.sleep(period_s)


# --------------------------------------------------------------------------------------
# 2. Cyclone DDS IDL
# --------------------------------------------------------------------------------------
# Imported lazily (`cyclone_types()`), so that a peer using only rclpy, or pytest
# collecting tests, does not load the Cyclone library.

_types_lock = threading.Lock()
_types: Optional[Any] = None


def cyclone_types() -> Any:
    """The Cyclone IDL module `qc_idl` (imported on first use): `T.QuarterCarState`,
    `T.Header`, `T.Parameter`, ..., `T.srv.CycloneSetParameters_Request` (see qc_idl.py)."""
    global _types
    with _types_lock:
        if _types is None:
            import qc_idl
            _types = qc_idl
        return _types


# rcl_interfaces/msg/ParameterType constants.
PARAMETER_NOT_SET = 0
PARAMETER_BOOL = 1
PARAMETER_INTEGER = 2
PARAMETER_DOUBLE = 3
PARAMETER_STRING = 4
PARAMETER_BYTE_ARRAY = 5
PARAMETER_BOOL_ARRAY = 6
PARAMETER_INTEGER_ARRAY = 7
PARAMETER_DOUBLE_ARRAY = 8
PARAMETER_STRING_ARRAY = 9

#: The parameter services every ROS 2 node offers: service name -> rcl_interfaces type.
PARAMETER_SERVICES = {
    "describe_parameters": "DescribeParameters",
    "get_parameters": "GetParameters",
    "get_parameter_types": "GetParameterTypes",
    "list_parameters": "ListParameters",
    "set_parameters": "SetParameters",
    "set_parameters_atomically": "SetParametersAtomically",
}


def param_value(value: Any):
    """An rcl_interfaces ParameterValue (Cyclone IDL) from a Python value."""
    T = cyclone_types()
    if isinstance(value, bool):
        return T.ParameterValue(type=PARAMETER_BOOL, bool_value=value)
    if isinstance(value, int):
        return T.ParameterValue(type=PARAMETER_INTEGER, integer_value=value)
    if isinstance(value, float):
        return T.ParameterValue(type=PARAMETER_DOUBLE, double_value=value)
    if isinstance(value, str):
        return T.ParameterValue(type=PARAMETER_STRING, string_value=value)
    raise TypeError(f"no ParameterValue mapping for {value!r}")


def param_value_to_py(v: Any) -> Any:
    """The Python value held by a ParameterValue (Cyclone IDL or rclpy message)."""
    return {
        PARAMETER_NOT_SET: lambda: None,
        PARAMETER_BOOL: lambda: bool(v.bool_value),
        PARAMETER_INTEGER: lambda: int(v.integer_value),
        PARAMETER_DOUBLE: lambda: float(v.double_value),
        PARAMETER_STRING: lambda: str(v.string_value),
        PARAMETER_BYTE_ARRAY: lambda: bytes(v.byte_array_value),
        PARAMETER_BOOL_ARRAY: lambda: list(v.bool_array_value),
        PARAMETER_INTEGER_ARRAY: lambda: list(v.integer_array_value),
        PARAMETER_DOUBLE_ARRAY: lambda: list(v.double_array_value),
        PARAMETER_STRING_ARRAY: lambda: list(v.string_array_value),
    }[int(v.type)]()


def ros_qos(depth: int = 10, reliable: bool = True):
    """Cyclone QoS of the ROS 2 defaults (and of INTERFACE.md's topics):
    reliable, volatile, keep-last `depth`."""
    from cyclonedds.qos import Policy, Qos
    from cyclonedds.util import duration

    rel = (Policy.Reliability.Reliable(duration(milliseconds=100)) if reliable
           else Policy.Reliability.BestEffort)
    return Qos(rel, Policy.Durability.Volatile, Policy.History.KeepLast(depth))


def cyclone_participant(domain_id: Optional[int] = None):
    """A Cyclone DomainParticipant on `domain_id` (default: ROS_DOMAIN_ID or 0).

    Cyclone reads CYCLONEDDS_URI (set by env.sh and `peer_env()`) when the first
    participant is created.
    """
    from cyclonedds.domain import DomainParticipant

    if domain_id is None:
        domain_id = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    if not os.environ.get("CYCLONEDDS_URI"):
        os.environ["CYCLONEDDS_URI"] = CYCLONE_XML.as_uri()
    return DomainParticipant(domain_id)


def ros_topic_name(name: str) -> str:
    """DDS topic name of an absolute ROS topic name: `/quarter_car/state` -> `rt/quarter_car/state`."""
    if not name.startswith("/"):
        raise ValueError(f"need an absolute ROS name, got {name!r}")
    return "rt" + name


def service_topic_names(node_fqn: str, service: str) -> tuple[str, str]:
    """(request topic, reply topic) of `service` of the node `node_fqn` (e.g. `/quarter_car`)."""
    base = node_fqn.rstrip("/") + "/" + service
    if not base.startswith("/"):
        base = "/" + base
    return "rq" + base + "Request", "rr" + base + "Reply"


def cyclone_reader(participant: Any, ros_name: str, idl_type: Any, qos: Any = None) -> Any:
    """A Cyclone DataReader of the ROS topic `ros_name` (absolute, e.g. `/quarter_car/state`)."""
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    qos = qos or ros_qos()
    return DataReader(participant, Topic(participant, ros_topic_name(ros_name), idl_type, qos=qos),
                      qos=qos)


def cyclone_writer(participant: Any, ros_name: str, idl_type: Any, qos: Any = None) -> Any:
    """A Cyclone DataWriter of the ROS topic `ros_name` (absolute)."""
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    qos = qos or ros_qos()
    return DataWriter(participant, Topic(participant, ros_topic_name(ros_name), idl_type, qos=qos),
                      qos=qos)


def take_samples(reader: Any, n: int = 256) -> list[Any]:
    """Take up to `n` valid samples; drops the InvalidSample entries Cyclone returns
    when a remote writer goes away. Each sample has `.sample_info` (source_timestamp [ns] ...)."""
    from cyclonedds.internal import InvalidSample

    return [s for s in reader.take(N=n) if not isinstance(s, InvalidSample)]


class TakeThread:
    """Takes every sample of a Cyclone `reader` on a background thread, as fast as they come,
    and hands each batch to `on_samples(samples, arrival_ns)` (arrival: time.time_ns() when
    taken). A 1 kHz stream read from the main thread, between other work, would overflow
    the reader's history. Use as a context manager, or start() and stop()."""

    def __init__(self, reader: Any, on_samples: Callable[[list[Any], int], None], batch: int = 2048):
        self._reader, self._on_samples, self._batch = reader, on_samples, batch
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="take", daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            got = take_samples(self._reader, self._batch)
            if got:
                self._on_samples(got, time.time_ns())
            else:
                time.sleep(0.0005)

    def start(self) -> "TakeThread":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def __enter__(self) -> "TakeThread":
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()


def step_gaps(steps: list[int]) -> int:
    """How many times the `step` counter does not go up by exactly one: lost samples."""
    return sum(1 for a, b in zip(steps, steps[1:]) if b != a + 1)


def _take_raw(reader: Any, n: int = 64) -> list[tuple[bytes, Any]]:
    """Take up to `n` samples as (serialized bytes incl. encapsulation header, SampleInfo)."""
    from cyclonedds._clayer import ddspy_take
    from cyclonedds.core import DDSException, InstanceState, SampleState, ViewState

    ret = ddspy_take(reader._ref, SampleState.Any | ViewState.Any | InstanceState.Any, n)
    if isinstance(ret, int):
        raise DDSException(ret, "ddspy_take")
    return [(data, info) for data, info in ret if info.valid_data]


class CycloneServiceClient:
    """A client of one ROS 2 service in rmw_cyclonedds's mapping.

    >>> c = CycloneServiceClient(dp, "/quarter_car", "set_parameters", "SetParameters")
    >>> c.wait_for_service(5.0)
    >>> reply = c.call(parameters=[T.Parameter("sprung_mass", param_value(300.0))])
    >>> reply.results[0].successful

    `call` sends one request (guid = this client's id, seq = next counter value) and
    waits for the reply with the same guid and seq; replies to other clients, and
    samples that do not decode as the Cyclone reply type (a reply in rmw_fastrtps's
    mapping on the same topic, say), are skipped and counted in `skipped`.
    """

    def __init__(self, participant: Any, node_fqn: str, service: str, srv_type: str,
                 qos: Any = None, client_guid: Optional[int] = None):
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        T = cyclone_types()
        self.req_type = getattr(T.srv, f"Cyclone{srv_type}_Request")
        self.rep_type = getattr(T.srv, f"Cyclone{srv_type}_Response")
        rq, rr = service_topic_names(node_fqn, service)
        self.request_topic_name, self.reply_topic_name = rq, rr
        qos = qos or ros_qos()
        self._req_topic = Topic(participant, rq, self.req_type, qos=qos)
        self._rep_topic = Topic(participant, rr, self.rep_type, qos=qos)
        self._reader = DataReader(participant, self._rep_topic, qos=qos)
        self._writer = DataWriter(participant, self._req_topic, qos=qos)
        # rmw_cyclonedds uses its request writer's instance handle (a random-looking
        # 64-bit number) and keeps only replies carrying it; so do we.
        # (The binding returns handles as signed 64-bit; the header field is a uint64.)
        self.client_guid = (client_guid if client_guid is not None
                            else self._writer.get_instance_handle() & (2**64 - 1))
        self._seq = 0
        self.skipped = 0

    def service_matched(self) -> bool:
        """True when a service's request reader and reply writer are both matched."""
        return bool(self._writer.get_matched_subscriptions()) and bool(
            self._reader.get_matched_publications())

    def wait_for_service(self, timeout_s: float = 10.0) -> bool:
        return bool(wait_until(self.service_matched, timeout_s))

    def call(self, timeout_s: float = 5.0, **fields_: Any) -> Any:
        """Send a request with `fields_` and return the matching reply (TimeoutError if none)."""
        self._seq += 1
        seq = self._seq
        req = self.req_type(client_guid=self.client_guid, sequence_number=seq, **fields_)
        self._writer.write(req)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for data, _info in _take_raw(self._reader):
                try:
                    rep = self.rep_type.deserialize(data)
                except Exception:  # noqa: BLE001 - another mapping's reply, or garbage
                    self.skipped += 1
                    continue
                if rep.client_guid == self.client_guid and rep.sequence_number == seq:
                    return rep
                self.skipped += 1
            time.sleep(0.005)
        raise TimeoutError(
            f"no reply to {self.request_topic_name} seq {seq} within {timeout_s} s")

    def request_bytes(self, sequence_number: int, **fields_: Any) -> bytes:
        """The serialized payload (encapsulation header first) a request would have."""
        return self.req_type(client_guid=self.client_guid, sequence_number=sequence_number,
                             **fields_).serialize()


class CycloneServiceServer:
    """A server of one ROS 2 service in rmw_cyclonedds's mapping, for tests.

    `handler(request) -> dict of response fields` runs on `poll()` (or on the thread
    of `start()`); the reply echoes the request's client_guid and sequence_number.
    """

    def __init__(self, participant: Any, node_fqn: str, service: str, srv_type: str,
                 handler: Callable[[Any], dict[str, Any]], qos: Any = None):
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        T = cyclone_types()
        self.req_type = getattr(T.srv, f"Cyclone{srv_type}_Request")
        self.rep_type = getattr(T.srv, f"Cyclone{srv_type}_Response")
        rq, rr = service_topic_names(node_fqn, service)
        qos = qos or ros_qos()
        self._reader = DataReader(participant, Topic(participant, rq, self.req_type, qos=qos),
                                  qos=qos)
        self._writer = DataWriter(participant, Topic(participant, rr, self.rep_type, qos=qos),
                                  qos=qos)
        self.handler = handler
        self.requests: list[Any] = []
        self.request_payloads: list[bytes] = []
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None

    def poll(self) -> int:
        """Answer every request waiting; return how many."""
        n = 0
        for data, _info in _take_raw(self._reader):
            req = self.req_type.deserialize(data)
            self.requests.append(req)
            self.request_payloads.append(bytes(data))
            rep = self.rep_type(client_guid=req.client_guid,
                                sequence_number=req.sequence_number, **self.handler(req))
            self._writer.write(rep)
            n += 1
        return n

    def start(self) -> "CycloneServiceServer":
        def loop() -> None:
            while not self._stop.is_set():
                if not self.poll():
                    time.sleep(0.005)
        self._thread = threading.Thread(target=loop, name="cyclone-service", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread:
            self._thread.join(timeout=2.0)


# --------------------------------------------------------------------------------------
# 3. Peers: the node binary and rclpy
# --------------------------------------------------------------------------------------

class NodeProcess:
    """The quarter-car node binary as a child process of a peer script.

    >>> with NodeProcess("node", "--ros-args", "-r", "__node:=car1") as node:
    ...     ...                      # talk to it
    >>> node.returncode, node.stderr

    stdout and stderr go to temporary files (read them after `stop()`, or any time
    with `read_stdout()` / `read_stderr()`). `stop()` sends SIGINT, then SIGTERM and
    SIGKILL after `grace_s` each; leaving the `with` block stops it.
    """

    def __init__(self, *args: str, binary: Optional[Path | str] = None,
                 env: Optional[dict[str, str]] = None, grace_s: float = 5.0):
        self.binary = Path(binary) if binary else qc_bin()
        self.args = [str(a) for a in args]
        self.env = dict(os.environ if env is None else env)
        self.grace_s = grace_s
        self.proc: Optional[subprocess.Popen] = None
        self.returncode: Optional[int] = None
        self.stdout = ""
        self.stderr = ""
        self._out = tempfile.TemporaryFile()
        self._err = tempfile.TemporaryFile()

    def start(self) -> "NodeProcess":
        if not self.binary.exists():
            raise FileNotFoundError(
                f"node binary {self.binary} not found: build it (cargo build --release) "
                f"or set QC_BIN")
        self.proc = subprocess.Popen([str(self.binary), *self.args], stdin=subprocess.DEVNULL,
                                     stdout=self._out, stderr=self._err, env=self.env)
        return self

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def read_stdout(self) -> str:
        return _read_all(self._out)

    def read_stderr(self) -> str:
        return _read_all(self._err)

    def stop(self) -> Optional[int]:
        """Stop the node (SIGINT first, as Ctrl-C would) and return its exit status."""
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
                try:
                    self.proc.send_signal(sig)
                except ProcessLookupError:
                    break
                try:
                    self.proc.wait(timeout=self.grace_s)
                    break
                except subprocess.TimeoutExpired:
                    continue
        self.returncode = self.proc.wait()
        self.stdout = self.read_stdout()
        self.stderr = self.read_stderr()
        return self.returncode

    def __enter__(self) -> "NodeProcess":
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()
        self._out.close()
        self._err.close()


def _read_all(f: Any) -> str:
    pos = f.tell()
    f.seek(0)
    data = f.read()
    f.seek(pos)
    return data.decode("utf-8", "replace")


@contextlib.contextmanager
def rclpy_node(name: str = "qc_peer", namespace: str = "", domain_id: Optional[int] = None,
               spin: bool = True, **node_kwargs: Any) -> Iterator[Any]:
    """An rclpy node (rmw_fastrtps_cpp) in its own context, spun on a background thread.

    The order on exit matters: the executor thread is stopped and joined before
    `rclpy.shutdown()`, else the process aborts at exit and leaves /dev/shm/fastrtps_*
    files behind. Use the quarter_car_msgs types with
    `from quarter_car_msgs.msg import QuarterCarState` (built by scripts/test-env).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    ctx = Context()
    init_kwargs: dict[str, Any] = {"context": ctx}
    if domain_id is not None:
        init_kwargs["domain_id"] = domain_id
    rclpy.init(**init_kwargs)
    node = rclpy.create_node(name, namespace=namespace, context=ctx, **node_kwargs)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    stop = threading.Event()
    thread: Optional[threading.Thread] = None
    if spin:
        def loop() -> None:
            while not stop.is_set() and ctx.ok():
                executor.spin_once(timeout_sec=0.05)
        thread = threading.Thread(target=loop, name="rclpy-spin", daemon=True)
        thread.start()
    try:
        yield node
    finally:
        stop.set()
        if thread is not None:
            thread.join(timeout=5.0)
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def serve_rclpy_damping(name: str) -> None:
    """An rclpy node `name` declaring suspension_damping [N s/m], the baseline parameter server
    the benches measure the node beside; prints "ready" once serving, runs until SIGTERM/SIGINT."""
    assert_loopback_only()
    stop: list[int] = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    with rclpy_node(name) as n:
        n.declare_parameter("suspension_damping", 1500.0)
        print("ready", flush=True)
        while not stop:
            time.sleep(0.05)


def rclpy_call_once(node: Any, srv_type: Any, name: str, request: Any, timeout_s: float,
                    poll_s: float = 0.02) -> dict:
    """What `ros2 param set` and one-shot scripts do: a NEW client of service `name`,
    wait_for_service, ONE request (no retry), the client destroyed. Returns, timed from the
    client's creation, `service_s` (None: no service within `timeout_s`), `reply_s` (None: no
    reply within `timeout_s`) and the `response` (or None). The node must be spinning."""
    t0 = time.monotonic()
    client = node.create_client(srv_type, name)
    out: dict = {"service_s": None, "reply_s": None, "response": None}
    try:
        if client.wait_for_service(timeout_sec=timeout_s):
            out["service_s"] = time.monotonic() - t0
            fut = client.call_async(request)
            if wait_until(fut.done, timeout_s, period_s=poll_s):
                out["reply_s"] = time.monotonic() - t0
                out["response"] = fut.result()
    finally:
        node.destroy_client(client)
    return out


def rclpy_one_new_client_set(node: Any, target_fqn: str, name: str, value: Any,
                             timeout_s: float, poll_s: float = 0.005) -> dict:
    """[`rclpy_call_once`] of SetParameters for one parameter: `service_s`, `reply_s` and
    `results` [(successful, reason)] (None without a reply)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    req = SetParameters.Request()
    req.parameters = [Parameter(name, value=value).to_parameter_msg()]
    out = rclpy_call_once(node, SetParameters, target_fqn.rstrip("/") + "/set_parameters", req, timeout_s, poll_s)
    rep = out.pop("response")
    out["results"] = None if rep is None else [(r.successful, r.reason) for r in rep.results]
    return out


def rclpy_set_parameters(node: Any, target_fqn: str, values: dict[str, Any],
                         timeout_s: float = 5.0) -> list[tuple[bool, str]]:
    """Set parameters of `target_fqn` through rclpy's standard SetParameters client
    (the rmw_fastrtps mapping). Returns [(successful, reason)] in order.
    The node must be spinning (as `rclpy_node()` does)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = node.create_client(SetParameters, target_fqn.rstrip("/") + "/set_parameters")
    try:
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise TimeoutError(f"{target_fqn}/set_parameters not available")
        req = SetParameters.Request()
        req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        # A request sent by a new client before the node's DDS reader has discovered the
        # client's request writer is dropped by that reader (volatile: no resend on match),
        # although rclpy's wait_for_service is already satisfied: one-sided discovery, which
        # happens to a third of new clients or more; the patched rustdds gets it again at
        # once, published rustdds only on the writer's next heartbeat, 3 s later
        # (BENCHMARKS.md, "First reply to a new parameter client"). To be safe either way,
        # first an empty request, which
        # changes and counts nothing, asked again every 3 s until one is answered: then both
        # directions are matched, and the real request goes once (a retried real request
        # would be counted twice by the node: params_rejected 9 where 8 were sent).
        deadline = time.monotonic() + timeout_s + 10.0
        while True:
            fut = client.call_async(SetParameters.Request())
            if wait_until(fut.done, min(3.0, max(0.0, deadline - time.monotonic()))) is not None:
                break
            if time.monotonic() >= deadline:
                raise TimeoutError(f"no reply from {target_fqn}/set_parameters")
        fut = client.call_async(req)
        if wait_until(fut.done, timeout_s) is None:
            raise TimeoutError(f"no reply from {target_fqn}/set_parameters")
        return [(r.successful, r.reason) for r in fut.result().results]
    finally:
        node.destroy_client(client)


def rclpy_set_burst(node: Any, target_fqn: str, name: str, values: Sequence[float],
                    quiet_s: float, reply_depth: Optional[int] = None,
                    announced: Optional[list[float]] = None) -> dict:
    """A burst of SetParameters requests from ONE new rclpy client: each request sets the
    double parameter `name` to the next of `values`, all sent with `call_async` without
    waiting; then waits until every reply is in or none has come for `quiet_s`.

    `reply_depth`: the client's QoS history depth (None: rclpy's default for clients,
    keep-last 10, whose reply reader drops the oldest reply when the rclpy executor falls
    more than 10 behind). `announced`: a list the caller's /parameter_events callback appends
    the announced values of `name` to (emptied here before the burst). Returns `replies`,
    `successful` (replies whose results are all successful), `in_order` (the announced
    values are the sent values in order, the last one included), `final_value` (read back
    with GetParameters) and `last_reply_s` (from the first request). The node must be
    spinning."""
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, qos_profile_services_default

    qos = qos_profile_services_default if reply_depth is None else QoSProfile(depth=reply_depth)
    client = node.create_client(SetParameters, target_fqn + "/set_parameters", qos_profile=qos)
    try:
        if not client.wait_for_service(timeout_sec=15.0):
            raise TimeoutError(f"{target_fqn}/set_parameters not available")
        # Both directions matched first (see rclpy_set_parameters): an empty request, which
        # changes nothing, asked again until one is answered.
        deadline = time.monotonic() + 15.0
        while wait_until(client.call_async(SetParameters.Request()).done, 3.0) is None:
            if time.monotonic() >= deadline:
                raise TimeoutError(f"no reply from {target_fqn}/set_parameters")
        if announced is not None:
            announced.clear()
        t0 = time.monotonic()
        futs = []
        for v in values:
            req = SetParameters.Request()
            req.parameters = [Parameter(name, value=float(v)).to_parameter_msg()]
            futs.append(client.call_async(req))
        done, last_change = 0, time.monotonic()
        while done < len(futs) and time.monotonic() - last_change < quiet_s:
            time.sleep(0.01)
            now_done = sum(f.done() for f in futs)
            if now_done != done:
                done, last_change = now_done, time.monotonic()
        out: dict = {
            "requests": len(futs),
            "replies": done,
            "successful": sum(f.done() and all(r.successful for r in f.result().results) for f in futs),
            "last_reply_s": last_change - t0,
            "refusals": sorted({r.reason for f in futs if f.done() for r in f.result().results
                                if not r.successful})[:5],
        }
    finally:
        node.destroy_client(client)
    if announced is not None:
        # The announcements may trail the last reply a little.
        wait_until(lambda: len(announced) >= len(values), 5.0)
        got = list(announced)
        out["announced"] = len(got)
        out["in_order"] = got == list(values)
    get = node.create_client(GetParameters, target_fqn + "/get_parameters")
    try:
        if not get.wait_for_service(timeout_sec=10.0):
            raise TimeoutError(f"{target_fqn}/get_parameters not available")
        req = GetParameters.Request()
        req.names = [name]
        fut = get.call_async(req)
        if wait_until(fut.done, 10.0) is None:
            raise TimeoutError(f"no reply from {target_fqn}/get_parameters")
        out["final_value"] = fut.result().values[0].double_value
    finally:
        node.destroy_client(get)
    return out
