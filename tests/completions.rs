//! `quarter-car completions SHELL` drives real shells: the bash script completes subcommands,
//! their options and value choices; every shell's script is produced and names the subcommands.

use std::process::Command;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_quarter-car")
}

fn script(shell: &str) -> String {
    let out = Command::new(bin())
        .args(["completions", shell])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// What bash's programmable completion offers for the words `line` (the last one being typed).
fn bash_complete(script_path: &std::path::Path, words: &[&str]) -> Vec<String> {
    let cword = words.len() - 1;
    let quoted: Vec<String> = words.iter().map(|w| format!("'{w}'")).collect();
    let prev = if cword > 0 { words[cword - 1] } else { "" };
    let code = format!(
        "source '{}'; COMP_WORDS=({}); COMP_CWORD={cword}; _quarter__car quarter-car '{}' '{}'; \
         printf '%s\\n' \"${{COMPREPLY[@]}}\"",
        script_path.display(),
        quoted.join(" "),
        words[cword],
        prev
    );
    let out = Command::new("bash")
        .args(["--norc", "-c", &code])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect()
}

#[test]
fn bash_completes_subcommands_options_and_choices() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("quarter-car.bash");
    std::fs::write(&path, script("bash")).unwrap();
    assert_eq!(bash_complete(&path, &["quarter-car", "de"]), ["design"]);
    assert_eq!(
        bash_complete(&path, &["quarter-car", "design", "--natural-f"]),
        ["--natural-frequency"]
    );
    assert_eq!(
        bash_complete(&path, &["quarter-car", "run", "--clo"]),
        ["--clock"]
    );
    assert_eq!(
        bash_complete(&path, &["quarter-car", "run", "--clock", ""]),
        ["wall", "sim", "lock-step", "fast"]
    );
    let shells = bash_complete(&path, &["quarter-car", "completions", ""]);
    for s in ["bash", "zsh", "fish", "elvish", "powershell"] {
        assert!(shells.iter().any(|x| x == s), "{s} not offered: {shells:?}");
    }
}

#[test]
fn every_shell_gets_a_script_naming_the_subcommands() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let text = script(shell);
        for sub in ["design", "simulate", "info", "replay", "completions"] {
            assert!(text.contains(sub), "{shell} script lacks {sub}");
        }
    }
}

#[test]
fn an_unknown_shell_is_refused_with_the_choices() {
    let out = Command::new(bin())
        .args(["completions", "tcsh"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("tcsh") && err.contains("bash"), "{err}");
}
