"""Logging of the node through `log`, filtered by RUST_LOG as every Rust program is: the
default shows this crate's info and warnings and nothing of the DDS stack; RUST_LOG=debug
adds debug lines (ours and rustdds's); RUST_LOG=error hides a warning. The statistics on
stdout are program output, printed whatever the filter."""

import json

import pytest

# --enclave without ROS_SECURITY_ENABLE=true is unused, with a warning.
RUN = ["run", "--clock", "fast", "--steps", "100", "--json", "--ros-args", "--enclave", "/secure"]
WARNING = "[WARN] /quarter_car: --enclave /secure: ROS_SECURITY_ENABLE is not true"


@pytest.fixture
def node_run(run_in_netns, node_binary):
    def run(rust_log):
        env = {} if rust_log is None else {"RUST_LOG": rust_log}
        res = run_in_netns([node_binary, *RUN], timeout_s=60, env=env)
        assert res.returncode == 0, res.describe()
        assert json.loads(res.stdout.strip().splitlines()[-1])["steps"] == 100
        return res.stderr.splitlines()
    return run


def test_default_shows_info_and_warnings_but_no_dds_chatter(node_run, monkeypatch):
    monkeypatch.delenv("RUST_LOG", raising=False)
    lines = node_run(None)
    assert any(line.startswith(WARNING) for line in lines), lines
    assert any(line.startswith("[INFO] /quarter_car: node /quarter_car on domain 0") for line in lines)
    assert not any(line.startswith("[DEBUG]") or "rustdds" in line for line in lines), lines


def test_rust_log_debug_shows_debug_lines(node_run):
    lines = node_run("debug")
    assert any(line.startswith("[DEBUG] /quarter_car: topics /quarter_car/state") for line in lines)
    assert any(line.startswith("[DEBUG] rustdds::") for line in lines)


def test_rust_log_error_hides_the_warning(node_run):
    lines = node_run("error")
    assert not any("[WARN]" in line or "[INFO]" in line for line in lines), lines
