"""Every parameter file in launch_configs/params is loaded by the real node, with
`quarter-car run --params-file FILE` and with `--ros-args --params-file FILE`, and the
values rclpy's parameter client reads back are exactly what `quarter-car design --json`
computes for the case (the command named in the file's header) and the road the paper
gives. A malformed file, an unknown parameter, a wrong type, an invalid value or a missing
file stop the node before it starts, with an error naming the file, the line and the
parameter (or the `-p` argument).

The launch file (launch_configs/two_cars.launch.py) is checked in test_launch_file.py.
"""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import node_support  # noqa: E402
import qc_peers  # noqa: E402

PARAMS_DIR = qc_peers.REPO_ROOT / "launch_configs" / "params"
FILES = sorted(PARAMS_DIR.glob("*.yaml"))
PAPER_44_ROAD_FREQUENCY_HZ = 3.14 / (2 * math.pi)  # the road 0.02 sin(3.14 t) of 4.4

#: (file stem, design options): the paper's cases, independently of the generator.
CASES = {
    "base_case": ["--natural-frequency", "1", "--damping-ratio", "0.2"],
    **{f"natural_frequency_{s}hz": ["--natural-frequency", f, "--damping-ratio", "0.2"]
       for s, f in [("1_00", "1"), ("1_16", "1.16"), ("1_25", "1.25"), ("1_50", "1.5"),
                    ("1_75", "1.75"), ("2_00", "2")]},
    **{f"damping_{p:03d}pct": ["--natural-frequency", "1", "--damping-ratio", str(p / 100)]
       for p in (10, 20, 40, 100, 200)},
    "stiffness_ratio_05": ["--suspension-stiffness", "38000", "--damping-ratio", "0.2"],
    "stiffness_ratio_20": ["--suspension-stiffness", "9500", "--damping-ratio", "0.2"],
}


def design(args):
    out = subprocess.run([str(qc_peers.qc_bin()), "design", *args, "--json"],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def expected(stem):
    d = design(CASES[stem])
    return {
        "sprung_mass": d["sprung_mass_kg"],
        "unsprung_mass": d["unsprung_mass_kg"],
        "suspension_stiffness": d["suspension_stiffness_n_per_m"],
        "suspension_damping": d["suspension_damping_n_s_per_m"],
        "tire_stiffness": d["tire_stiffness_n_per_m"],
        "road_source": "sine",
        "road_amplitude": 0.02,
        "road_frequency": PAPER_44_ROAD_FREQUENCY_HZ if stem.startswith("stiffness_ratio")
        else 1.0,
    }


def test_the_paper_cases_are_all_there():
    assert sorted(f.stem for f in FILES) == sorted(CASES)


def test_files_are_what_the_generator_writes():
    res = subprocess.run([sys.executable, str(PARAMS_DIR.parent / "generate.py"), "--check"],
                         capture_output=True, text=True, env=qc_peers.peer_env())
    assert res.returncode == 0, res.stderr


def test_paper_table_values_reproduced():
    """The paper's tables (4.2, 4.3, 4.4) to the digits it prints."""
    paper_42 = {"1_16": (16764.73031, 881.9770328), "1_25": (19747.94325, 957.2379887),
                "1_50": (29799.84726, 1175.888138), "1_75": (42996.07795, 1412.451067),
                "2_00": (60337.99864, 1673.225365)}
    for s, (ks, c) in paper_42.items():
        e = expected(f"natural_frequency_{s}hz")
        assert e["suspension_stiffness"] == pytest.approx(ks, rel=1e-9)
        assert e["suspension_damping"] == pytest.approx(c, rel=1e-8)  # 2 Hz: 3e-9 off
    for pct, c in [(10, 375.92), (40, 1503.70), (100, 3759.26), (200, 7518.5)]:
        assert expected(f"damping_{pct:03d}pct")["suspension_damping"] == pytest.approx(c, abs=0.05)  # the paper prints 7518.5
    assert design(CASES["stiffness_ratio_05"])["natural_frequency_hz"] == pytest.approx(1.663115105)
    assert design(CASES["stiffness_ratio_20"])["natural_frequency_hz"] == pytest.approx(0.888972417)


def _has_own_params_file_option() -> bool:
    probe = subprocess.run([str(qc_peers.qc_bin()), "run", "--help"], capture_output=True,
                           text=True, timeout=30)
    # an option line of its own, not a mention in the help of --ros-args
    return re.search(r"^\s+--params-file\b", probe.stdout, flags=re.M) is not None


@pytest.mark.parametrize("mode", ["ros", "own"])
def test_every_file_loaded_by_the_node_gives_the_design_values(mode):
    node_support.require_node_binary()
    if mode == "own" and not _has_own_params_file_option():
        pytest.skip("`quarter-car run` has no --params-file option of its own yet "
                    "(only --ros-args --params-file)")
    res = qc_peers.run_peer("peers/launch_params.py", mode, *map(str, FILES), timeout_s=240)
    print(res.describe())
    assert res.returncode == 0 and res.json and res.json["ok"], res.describe()
    for f in FILES:
        got = res.json["files"][str(f)]
        assert got["params"] is not None, (f.name, got["stderr"])
        want = expected(f.stem)
        # Exactly equal: the files hold each double's shortest round-trip decimal.
        assert got["params"] == want, f.name
        assert all(t == qc_peers.PARAMETER_DOUBLE for k, t in got["types"].items()
                   if k != "road_source"), (f.name, got["types"])
        assert got["rc"] == 0, (f.name, got["stderr"])


# --- bad files ---------------------------------------------------------------------------

BAD = {
    # name: (text or None for a file that does not exist, line, parameter or None,
    #        words the message must hold)
    "malformed": ("/**:\n  ros__parameters:\n    sprung_mass: [290.0\n    unsprung_mass: 59.0\n",
                  4, None, ["not valid YAML"]),
    "unknown_parameter": ("/**:\n  ros__parameters:\n    sprung_mass: 290.0\n"
                          "    sprung_mas: 300.0\n", 4, "sprung_mas", ["unknown parameter"]),
    "wrong_type": ("/**:\n  ros__parameters:\n    sprung_mass: 290.0\n"
                   "    suspension_stiffness: stiff\n", 4, "suspension_stiffness",
                   ["wrong type", '"stiff"', "double"]),
    "invalid_value": ("/**:\n  ros__parameters:\n    tire_stiffness: -190000.0\n", 3,
                      "tire_stiffness", ["-190000", "greater than 0"]),
    "negative_mass_nested": ("quarter_car:\n  ros__parameters:\n    road_source: sine\n"
                             "    sprung_mass: -290\n", 4, "sprung_mass", ["-290"]),
    "missing": (None, None, None, ["cannot read parameter file", "No such file"]),
}


def _never_started(res):
    """No node came up and no step was taken: the node refused before it built anything."""
    assert res.returncode not in (0, None), res.describe()
    assert "node /quarter_car on domain" not in res.stderr and "steps" not in res.stdout, \
        res.describe()


@pytest.mark.parametrize("mode", ["ros", "own"])
@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_file_stops_the_node_naming_file_line_and_parameter(tmp_path, run_in_netns,
                                                                  case, mode):
    node_support.require_node_binary()
    text, line, parameter, words = BAD[case]
    path = tmp_path / f"{case}.yaml"
    if text is not None:
        path.write_text(text)
    args = (["--params-file", str(path)] if mode == "own"
            else ["--ros-args", "--params-file", str(path)])
    res = run_in_netns([str(qc_peers.qc_bin()), "run", "--duration", "2", *args], timeout_s=30)
    _never_started(res)
    err = res.stderr
    assert err.startswith("error: "), err
    if line is not None:
        assert re.search(rf"{re.escape(str(path))}:{line}:\d+: ", err), \
            f"the error does not name the file and line {line}: {err}"
    else:
        assert str(path) in err, f"the error does not name the file: {err}"
    if parameter is not None:
        assert f"parameter {parameter} " in err, f"the error does not name {parameter}: {err}"
    for w in words:
        assert w in err, f"{w!r} not in: {err}"


def test_a_later_file_is_named_for_the_value_it_gave(tmp_path, run_in_netns):
    """Two files: the refused value is the second file's, and the error says so."""
    node_support.require_node_binary()
    good, bad = tmp_path / "good.yaml", tmp_path / "bad.yaml"
    good.write_text("/**:\n  ros__parameters:\n    sprung_mass: 300.0\n")
    bad.write_text("/**:\n  ros__parameters:\n    road_amplitude: 0.01\n\n    sprung_mass: 0\n")
    res = run_in_netns([str(qc_peers.qc_bin()), "run", "--duration", "2",
                        "--params-file", str(good), "--params-file", str(bad)], timeout_s=30)
    _never_started(res)
    assert f"error: {bad}:5:5: parameter sprung_mass = 0 " in res.stderr, res.stderr


ARGUMENT_CASES = {
    # -p rule: words the message must hold
    "suspension_stiffness:=abc": ["argument `-p suspension_stiffness:=abc`",
                                  "parameter suspension_stiffness ", "wrong type"],
    "sprung_mass:=-3": ["argument `-p sprung_mass:=-3`", "parameter sprung_mass ", "-3"],
    "sprung_mas:=3.0": ["argument `-p sprung_mas:=3.0`", "unknown parameter sprung_mas "],
    "sprung_mass:=[1": ['invalid parameter rule "sprung_mass:=[1"', "not valid YAML"],
}


@pytest.mark.parametrize("rule", sorted(ARGUMENT_CASES))
def test_a_bad_p_argument_stops_the_node_naming_the_argument(run_in_netns, rule):
    node_support.require_node_binary()
    res = run_in_netns([str(qc_peers.qc_bin()), "run", "--duration", "2",
                        "--ros-args", "-p", rule], timeout_s=30)
    _never_started(res)
    for w in ARGUMENT_CASES[rule]:
        assert w in res.stderr, f"{w!r} not in: {res.stderr}"


def test_every_refused_value_of_a_file_is_named_in_file_order(tmp_path, run_in_netns):
    """One run shows every bad value, each with its line, in the order they were written."""
    node_support.require_node_binary()
    path = tmp_path / "my_car.yaml"
    path.write_text("/**:\n  ros__parameters:\n    sprung_mass: 290.0\n"
                    "    suspension_stiffness: stiff\n    tire_stiffness: -190000.0\n"
                    "    sprung_mas: 300.0\n")
    res = run_in_netns([str(qc_peers.qc_bin()), "run", "--duration", "2",
                        "--params-file", str(path)], timeout_s=30)
    _never_started(res)
    lines = res.stderr.splitlines()
    assert lines[0] == "error: 3 start-up parameters refused:", res.stderr
    assert [l.split(": ", 2)[:2] for l in lines[1:4]] == [
        [f"  {path}:4:5", "parameter suspension_stiffness = \"stiff\" (string) has the wrong type"],
        [f"  {path}:5:5", "parameter tire_stiffness = -190000 is invalid"],
        [f"  {path}:6:5", "unknown parameter sprung_mas = 300 (double)"],
    ], res.stderr
    assert lines[3].endswith("did you mean sprung_mass?"), "a typo is named with the nearest real name"


def test_a_parameter_set_twice_in_a_file_is_refused_with_both_lines(tmp_path, run_in_netns):
    """Which of two values was meant cannot be guessed: the node says where both are."""
    node_support.require_node_binary()
    path = tmp_path / "twice.yaml"
    path.write_text("/**:\n  ros__parameters:\n    sprung_mass: 290.0\n"
                    "    tire_stiffness: 190000.0\n    sprung_mass: 300.0\n")
    res = run_in_netns([str(qc_peers.qc_bin()), "run", "--duration", "2",
                        "--params-file", str(path)], timeout_s=30)
    _never_started(res)
    assert res.stderr.startswith(
        f"error: {path}:5: parameter sprung_mass: set twice for node /**, at lines 3 and 5"), res.stderr


def test_a_file_of_many_unknown_keys_is_refused_quickly_and_briefly(tmp_path, run_in_netns):
    """200 k keys are read in linear time; each unknown key would name its nearest real name,
    and past the first 20 the refusals are counted, not listed (20 k keys printed the list of
    every parameter 20 k times: 12 MB of stderr)."""
    node_support.require_node_binary()
    path = tmp_path / "many.yaml"
    keys = 200_000
    path.write_text("/**:\n  ros__parameters:\n    sprung_mas: 300.0\n"
                    + "".join(f"    not_a_parameter_{i}: {i}\n" for i in range(keys)))
    res = run_in_netns([str(qc_peers.qc_bin()), "run", "--duration", "2",
                        "--params-file", str(path)], timeout_s=60)
    _never_started(res)
    lines = res.stderr.splitlines()
    assert lines[0] == f"error: {keys + 1} start-up parameters refused:", res.stderr[:2000]
    assert lines[1] == f"  {path}:3:5: unknown parameter sprung_mas = 300 (double): did you mean sprung_mass?"
    assert lines[2].startswith(f"  {path}:4:5: unknown parameter not_a_parameter_0 = 0 (integer): "
                               "the nearest of this node's "), lines[2]
    assert lines[21] == f"  ... and {keys + 1 - 20} more refused", lines[21]
    assert len(res.stderr) < 10_000, f"{len(res.stderr)} bytes of stderr"
    # Linear: about a second here; a search per key took over 8 s for the parse alone.
    assert res.elapsed_s < 20, res.elapsed_s
