//! Progress bars on long batch work: drawn on stderr when it is a terminal (here a real pty,
//! made by util-linux `script`), never in stdout's `--json` and never when stderr is a pipe.

use std::process::Command;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_quarter-car")
}

/// Runs `args` with stdout into `stdout_file` and stderr on a pseudo-terminal; returns what
/// the terminal showed.
fn on_a_terminal(dir: &std::path::Path, args: &str, stdout_file: &std::path::Path) -> String {
    let log = dir.join("terminal.log");
    let command = format!("'{}' {args} > '{}'", bin(), stdout_file.display());
    let out = Command::new("script")
        .args(["-qec", &command])
        .arg(&log)
        .output()
        .expect("util-linux `script` runs the command on a pty");
    assert!(
        out.status.success(),
        "{command}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&std::fs::read(&log).unwrap()).into_owned()
}

#[test]
fn a_terminal_sees_the_bar_and_json_stays_clean() {
    let dir = tempfile::tempdir().unwrap();
    let (mcap, json) = (dir.path().join("road.mcap"), dir.path().join("out.json"));
    let args = format!(
        "simulate-road --road chirp --duration 200 --out '{}' --json",
        mcap.display()
    );
    let terminal = on_a_terminal(dir.path(), &args, &json);
    assert!(
        terminal.contains("simulate-road [") && terminal.contains("of 200,000 steps"),
        "{terminal}"
    );
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap())
        .expect("stdout is one JSON document");
    assert_eq!(doc["steps"], 200_000);
    // A spinner for work of unknown length (optimize's phases), also on the terminal only.
    let terminal = on_a_terminal(
        dir.path(),
        "optimize --grid 11 --no-semi-active --json",
        &json,
    );
    assert!(
        terminal.contains("optimize [") && terminal.contains("grid of Ks and C"),
        "{terminal}"
    );
    serde_json::from_slice::<serde_json::Value>(&std::fs::read(&json).unwrap())
        .expect("stdout is one JSON document");
}

#[test]
fn a_pipe_sees_no_bar() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("road.mcap");
    let out = Command::new(bin())
        .args([
            "simulate-road",
            "--road",
            "chirp",
            "--duration",
            "200",
            "--out",
        ])
        .arg(&mcap)
        .output()
        .unwrap();
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("steps (") && !stderr.contains('\u{1b}'),
        "{stderr}"
    );
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("recorded 200 s of chirp road"));
}
