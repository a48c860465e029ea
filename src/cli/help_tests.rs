//! `--help` explains every option: walks every subcommand of [`super::Cli`] (clap's
//! `Command`, so no option can be missed) and checks each argument's help text by one rule:
//!
//! 1. every argument (option, flag, positional) has help text;
//! 2. a numeric option (its value parses to a Rust number type) states its unit in brackets,
//!    `[Hz]`, `[s]`, `[N s/m]`, unless it is dimensionless by its value name: a count `N`, a
//!    `RATIO`, a `SEED`, a `CORE` index, a `PRIO`rity or an `ID` (a ROS domain);
//! 3. a numeric option has a default: clap's `[default: ...]`, or its help says what happens
//!    without it ("Default: from the natural frequency", "default: every step").

use std::any::TypeId;

use clap::CommandFactory as _;

/// Value names that mean a number without a unit.
const DIMENSIONLESS_VALUE_NAMES: [&str; 6] = ["N", "RATIO", "SEED", "CORE", "PRIO", "ID"];

fn is_numeric(arg: &clap::Arg) -> bool {
    let id = arg.get_value_parser().type_id();
    [
        TypeId::of::<f64>(),
        TypeId::of::<f32>(),
        TypeId::of::<u8>(),
        TypeId::of::<u16>(),
        TypeId::of::<u32>(),
        TypeId::of::<u64>(),
        TypeId::of::<usize>(),
        TypeId::of::<i32>(),
        TypeId::of::<i64>(),
    ]
    .iter()
    .any(|t| id == *t)
}

/// Whether `help` holds a bracketed unit: `[...]` that is not clap's `[default: ...]` or
/// `[possible values: ...]`.
fn has_unit(help: &str) -> bool {
    help.match_indices('[').any(|(i, _)| {
        let rest = &help[i + 1..];
        let inside = rest.split(']').next().unwrap_or("");
        !inside.is_empty()
            && rest.contains(']')
            && !inside.starts_with("default")
            && !inside.starts_with("possible")
    })
}

/// Every problem of `command`'s arguments and its subcommands', as "cmd --opt: what".
fn problems(command: &clap::Command, path: &str, out: &mut Vec<String>) {
    for arg in command.get_arguments() {
        let id = arg.get_id().as_str();
        if id == "help" || id == "version" {
            continue;
        }
        let name = match arg.get_long() {
            Some(long) => format!("{path} --{long}"),
            None => format!("{path} <{id}>"),
        };
        let help = [arg.get_help(), arg.get_long_help()]
            .into_iter()
            .flatten()
            .map(|h| h.to_string())
            .collect::<Vec<_>>()
            .join(" ");
        if help.trim().is_empty() {
            out.push(format!("{name}: no help text"));
            continue;
        }
        if !is_numeric(arg) {
            continue;
        }
        let value_names: Vec<&str> = arg
            .get_value_names()
            .map(|v| v.iter().map(|s| s.as_str()).collect())
            .unwrap_or_default();
        let dimensionless = value_names
            .iter()
            .any(|v| DIMENSIONLESS_VALUE_NAMES.contains(v));
        if !dimensionless && !has_unit(&help) {
            out.push(format!(
                "{name} (value {value_names:?}): numeric, but no [unit] in its help and not dimensionless by name: {help:?}"
            ));
        }
        let has_default =
            !arg.get_default_values().is_empty() || help.to_lowercase().contains("default");
        if !has_default {
            out.push(format!(
                "{name}: numeric, but neither a default nor what happens without it: {help:?}"
            ));
        }
    }
    for sub in command.get_subcommands() {
        problems(sub, &format!("{path} {}", sub.get_name()), out);
    }
}

#[test]
fn every_option_of_every_subcommand_has_help_with_unit_and_default() {
    let command = super::Cli::command();
    let mut out = Vec::new();
    problems(&command, "quarter-car", &mut out);
    assert!(
        out.is_empty(),
        "{} problems:\n{}",
        out.len(),
        out.join("\n")
    );
    // The numeric check sees the derived options' types (run's f64 --rate, u64 --steps).
    let run = command.find_subcommand("run").expect("run");
    for long in ["rate", "steps", "cpu"] {
        let arg = run.get_arguments().find(|a| a.get_long() == Some(long));
        assert!(arg.is_some_and(is_numeric), "--{long} not seen as numeric");
    }
}

#[test]
fn the_rule_itself() {
    assert!(has_unit("Step rate [Hz] (the model's step)"));
    assert!(has_unit("Damping [N s/m]. Default: from the ratio"));
    assert!(!has_unit("Grid points [default: 61]"));
    assert!(!has_unit("Road [possible values: a, b]"));
    assert!(!has_unit("no brackets at all"));
    // The walk sees nested subcommands' options (run's --rate).
    let mut out = Vec::new();
    let bare = clap::Command::new("x").subcommand(
        clap::Command::new("y").arg(
            clap::Arg::new("rate")
                .long("rate")
                .value_parser(clap::value_parser!(f64)),
        ),
    );
    problems(&bare, "x", &mut out);
    assert_eq!(out, ["x y --rate: no help text"]);
    let mut out = Vec::new();
    let unitless = clap::Command::new("x").arg(
        clap::Arg::new("gain")
            .long("gain")
            .value_name("G")
            .help("A gain")
            .value_parser(clap::value_parser!(f64)),
    );
    problems(&unitless, "x", &mut out);
    assert_eq!(out.len(), 2, "{out:?}");
    assert!(
        out[0].contains("no [unit]") && out[1].contains("neither a default"),
        "{out:?}"
    );
}
