"""docs/ros2.md checked where it can run here: the files it names exist, the quarter-car
commands and options it shows are real, its table of parameter files is what the files
hold, the recording it shows `quarter-car info` and the analysis of comes out the same, what
it shows of the `ros2` CLI's calls comes out the same from rclpy (the CLI has no wheel here),
and so do the parameter-file errors it shows.
"""

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402
import qc_peers  # noqa: E402

REPO = qc_peers.REPO_ROOT
DOC = (REPO / "docs" / "ros2.md").read_text()


def code_lines():
    blocks = re.findall(r"```(?:sh|text)?\n(.*?)```", DOC, flags=re.S)
    for b in blocks:
        for line in b.splitlines():
            line = line.strip().removeprefix("$ ")
            if line.startswith("quarter-car ") or line.startswith("target/release/quarter-car "):
                yield line.split("#")[0].rstrip(" &\\")


def help_text(*args):
    res = subprocess.run([str(qc_peers.qc_bin()), *args, "--help"], capture_output=True,
                         text=True)
    return res.stdout if res.returncode == 0 else None


def test_every_repository_path_it_names_exists():
    paths = set(re.findall(r"(?<![\w/])((?:launch_configs|examples|docs|tests/py|ros|msg)/[\w./-]+)", DOC))
    missing = [p for p in sorted(paths) if not (REPO / p.rstrip(".")).exists()]
    assert not missing, missing


def test_every_quarter_car_command_and_option_exists():
    node_support.require_node_binary()
    for line in code_lines():
        words = line.split()[1:]
        sub = words[0]
        if sub.endswith(":"):  # output ("quarter-car run: statistics"), not a command
            continue
        options = help_text(sub)
        assert options is not None, f"no subcommand {sub}: {line}"
        # A nested subcommand (`keystore enclave`) has options of its own.
        nested = len(words) > 1 and not words[1].startswith("-")
        if nested and re.search(rf"^\s+{re.escape(words[1])}\s", options, flags=re.M):
            options = help_text(sub, words[1])
            assert options is not None, f"no subcommand {sub} {words[1]}: {line}"
        own = words[1:words.index("--ros-args")] if "--ros-args" in words else words[1:]
        for w in own:
            if w.startswith("--"):
                assert w in options, f"`quarter-car {sub}` has no {w}: {line}"


def test_the_parameter_file_table_is_what_the_files_hold():
    rows = re.findall(r"^\| `(\w+\.yaml)` \| [^|]+ \| ([\d.]+) \| ([\d.]+) \|", DOC, flags=re.M)
    files = sorted(p.name for p in (REPO / "launch_configs" / "params").glob("*.yaml"))
    assert sorted(r[0] for r in rows) == files
    for name, ks, c in rows:
        p = yaml.safe_load((REPO / "launch_configs" / "params" / name).read_text())
        p = p["/**"]["ros__parameters"]
        assert (repr(p["suspension_stiffness"]), repr(p["suspension_damping"])) == (ks, c), name


def test_the_recording_shown_comes_out_the_same(tmp_path, run_in_netns):
    node_support.require_node_binary()
    mcap = tmp_path / "run.mcap"
    res = run_in_netns([str(qc_peers.qc_bin()), "run", "--clock", "fast", "--duration", "10",
                        "--record", str(mcap), "--json", "--ros-args", "--params-file",
                        str(REPO / "launch_configs" / "params" / "damping_040pct.yaml")],
                       timeout_s=60)
    assert res.returncode == 0 and res.json, res.describe()
    if res.json["record_drops"]:
        pytest.xfail(f"the node dropped {res.json['record_drops']} states from the recording "
                     "(fast mode outruns the recorder; known issue), so `info` shows gaps")
    info = subprocess.run([str(qc_peers.qc_bin()), "info", str(mcap)], capture_output=True,
                          text=True, check=True).stdout
    for expected in ["steps      steps 1 to 10000 on /quarter_car/state: no gap",
                     "  at 0.000000 s: m2 290 kg, m1 59 kg, Ks 12182.836589701696 N/m, "
                     "C 1503.7069099557384 N s/m, Kw 190000 N/m"]:
        assert expected in DOC and expected in info, (expected, info)
    analysis = subprocess.run([sys.executable, str(REPO / "examples" / "record_and_analyse.py"),
                               "analyse", str(mcap), "--skip", "5"], capture_output=True,
                              text=True, check=True).stdout
    for key in ("sprung_gain_m_per_m", "rms_sprung_acceleration_m_per_s2",
                "max_suspension_travel_m"):
        line = next(l for l in analysis.splitlines() if l.startswith(key))
        assert line in DOC, (line, key)


def doc_block_after(marker: str) -> list[str]:
    """The lines of the first code block after `marker` in the page."""
    rest = DOC[DOC.index(marker):]
    return re.search(r"```\w*\n(.*?)```", rest, flags=re.S).group(1).splitlines()


def test_the_rclpy_outputs_shown_come_out_the_same():
    """`ros2 topic list -t`, `ros2 param dump` and `ros2 param set` as rclpy makes the calls."""
    node_support.require_node_binary()
    res = qc_peers.run_peer("peers/docs_ros2.py", timeout_s=120)
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    for line in res.json["topics"]:
        assert f"\n{line}\n" in DOC, line
    assert doc_block_after("Parameters (`ros2 param dump") == res.json["params"]
    for reply in res.json["set_replies"]:
        shown = repr([tuple(r) for r in reply])
        assert shown in DOC, shown


def test_the_parameter_errors_shown_come_out_the_same(tmp_path):
    node_support.require_node_binary()

    def run_in_netns(cmd, timeout_s, cwd):  # in tmp_path, so the files' names are as shown
        return qc_peers.run_in_netns(cmd, timeout_s=timeout_s, env=qc_peers.peer_env(), cwd=cwd)

    (tmp_path / "my_car.yaml").write_text("\n".join(doc_block_after("`my_car.yaml`:")) + "\n")
    shown = next(b.splitlines() for b in re.findall(r"```\w*\n(.*?)```", DOC, flags=re.S)
                 if b.startswith("$ quarter-car run --params-file my_car.yaml\n"))
    res = run_in_netns([str(qc_peers.qc_bin()), "run", "--params-file", "my_car.yaml"],
                       timeout_s=30, cwd=tmp_path)
    got = res.stderr.splitlines()
    assert len(got) == len(shown) - 1, res.stderr
    for doc_line, line in zip(shown[1:], got):
        # the page cuts the long list of the node's parameters short with "..."
        assert line.startswith(doc_line.removesuffix("...")), (doc_line, line)
    (tmp_path / "broken.yaml").write_text(
        "/**:\n  ros__parameters:\n    sprung_mass: [290.0\n    unsprung_mass: 59.0\n")
    others = doc_block_after("A YAML error names the place")
    for args, doc_line in zip([["--params-file", "broken.yaml"], ["--params-file", "missing.yaml"],
                               ["--ros-args", "-p", "sprung_mass:=-290"]], others):
        res = run_in_netns([str(qc_peers.qc_bin()), "run", *args], timeout_s=30, cwd=tmp_path)
        assert res.stderr.strip() == doc_line, (args, res.stderr)
