"""Peer: the node under hostile but realistic use (issue 16, node side).

  signals   `run --rate 0.01 --record F` (a 100 s period): SIGINT, SIGTERM and SIGHUP each
            stop it at once, with rc 0, its report and a finished recording.
  options   bad start-up options and absurd parameters: refused by name, with the range.
Prints one JSON line."""

import signal
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import qc_peers  # noqa: E402


def signals(out) -> None:
    from mcap.reader import make_reader

    out["runs"] = {}
    with tempfile.TemporaryDirectory() as d:
        for sig in ("SIGINT", "SIGTERM", "SIGHUP"):
            path = Path(d) / f"{sig}.mcap"
            node = qc_peers.NodeProcess("run", "--rate", "0.01", "--record", str(path), "--json")
            with node:
                # The loop thread has started (it says what it got) and sleeps a 100 s period.
                up = qc_peers.wait_until(lambda: "loop thread:" in node.read_stderr(), 30.0)
                t0 = time.monotonic()
                node.proc.send_signal(getattr(signal, sig))
                node.proc.wait(timeout=60)
                stopped_s = time.monotonic() - t0
            summary = None
            try:
                with open(path, "rb") as f:
                    s = make_reader(f).get_summary()
                    summary = s is not None and s.statistics is not None
            except Exception as e:  # noqa: BLE001 - reported, asserted by the test
                summary = f"unreadable: {e}"
            out["runs"][sig] = {
                "up": bool(up), "stopped_s": stopped_s, "rc": node.returncode,
                "report": qc_peers.last_json_line(node.stdout), "finished_recording": summary,
                "stderr": node.stderr[-1500:],
            }


def options(out) -> None:
    import subprocess

    cases = {
        "diag0": ["--diagnostics-period", "0"],
        "timeout_nan": ["--road-timeout", "nan"],
        "prio_no_rt": ["--rt-priority", "150"],
        "rate_neg": ["--rate", "-1"],
        "mass_huge": ["--ros-args", "-p", "sprung_mass:=1e308"],
        "mass_tiny": ["--ros-args", "-p", "sprung_mass:=5e-324"],
        "amp_huge": ["--ros-args", "-p", "road_amplitude:=1e308"],
        "min_above_max": ["--ros-args", "-p", "min_damping:=6000.0"],
    }
    out["refused"] = {}
    for key, args in cases.items():
        p = subprocess.run([str(qc_peers.qc_bin()), "run", "--steps", "10", *args],
                           capture_output=True, text=True, timeout=60)
        out["refused"][key] = {"rc": p.returncode, "stderr": p.stderr[-800:]}
    # --cpu without --realtime: the refusal is --cpu's, and the node runs on.
    p = subprocess.run([str(qc_peers.qc_bin()), "run", "--steps", "50", "--cpu", "99"],
                       capture_output=True, text=True, timeout=60)
    out["cpu"] = {"rc": p.returncode, "stderr": p.stderr[-3000:]}


def main() -> None:
    out = {"mode": sys.argv[1]}
    {"signals": signals, "options": options}[sys.argv[1]](out)
    out["ok"] = True
    qc_peers.emit(out)


if __name__ == "__main__":
    main()
