//! Running the real `quarter-car` binary as a user does, shared by the integration tests.
//! Each test crate uses only some of these.
#![allow(dead_code)]

use std::process::{Command, Output};

use serde_json::Value;

/// Runs the binary with `args` and returns what it did.
pub fn quarter_car(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quarter-car"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Runs a command that must succeed.
pub fn ok(args: &[&str]) -> Output {
    let out = quarter_car(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs a command that must succeed and print one JSON document on stdout.
pub fn json(args: &[&str]) -> Value {
    serde_json::from_slice(&ok(args).stdout).expect("one JSON document on stdout")
}

/// Runs a command that must fail cleanly (no output, no panic), and returns its stderr.
pub fn fails(args: &[&str]) -> String {
    let out = quarter_car(args);
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!out.status.success(), "{args:?} should fail");
    assert!(
        out.stdout.is_empty(),
        "{args:?}: nothing on stdout on error"
    );
    assert!(
        !stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"),
        "{args:?}: {stderr}"
    );
    stderr
}
