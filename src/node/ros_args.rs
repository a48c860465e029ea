//! `--ros-args` parsing as rcl does it, and name resolution: the node's name and namespace,
//! remapping, on top of the name rules of [`super::names`] (validation, expansion of relative
//! and private names).
//!
//! ```
//! use quarter_car::node::ros_args::parse_ros_args;
//! let parsed = parse_ros_args([
//!     "quarter-car", "run", "--ros-args",
//!     "-r", "__ns:=/car1", "-r", "~/state:=telemetry",
//!     "-p", "suspension_stiffness:=20000", "--", "--json",
//! ])
//! .unwrap();
//! assert_eq!(parsed.other_args, ["quarter-car", "run", "--json"]);
//! let node = parsed.ros.node_identity("quarter_car", "/").unwrap();
//! assert_eq!(node.fully_qualified_name(), "/car1/quarter_car");
//! assert_eq!(parsed.ros.resolve_topic_name("~/state", &node).unwrap(), "/car1/telemetry");
//! ```
//!
//! **Arguments.** Everything between `--ros-args` and `--` (or the end) is a ROS argument; there
//! may be several such sections, and everything else is returned untouched in
//! [`ParsedArgs::other_args`]. Inside a section:
//! - `-r`/`--remap [node:]from:=to`: `from` is a topic or service name (relative, absolute or
//!   private `~/x`, with `{node}`/`{ns}` substitutions, optionally prefixed `rostopic://` or
//!   `rosservice://` to apply to one kind only), or `__ns` (the replacement must be an absolute
//!   namespace), or `__node`/`__name` (a node name). With the `node:` prefix the rule applies
//!   only to the node of that name.
//! - `-p`/`--param [node:]name:=value`: `value` is YAML typed as ROS types it
//!   ([`super::params_file`]: `20000` an integer, `20000.0` a double, `true` a bool, `[1, 2]` an
//!   integer array, quoted or other text a string).
//! - `--params-file FILE`; `--log-level [logger:=]level` (debug, info, warn, error, fatal,
//!   unset; any case); `--log-config-file FILE`, `--log-file-name NAME`;
//!   `--enable-/--disable-rosout-logs`, `-stdout-logs`, `-external-lib-logs`;
//!   `-e`/`--enclave ENCLAVE`.
//!
//! A flag without its value, an unknown argument inside a section, or a malformed rule is an
//! error naming the argument ([`RosArgsError`]). Parsing is pure: `--params-file` files are read
//! only by [`RosArgs::parameter_overrides`].
//!
//! **Resolution** ([`RosArgs::node_identity`], [`RosArgs::resolve_topic_name`]) follows rcl:
//! the node name is remapped first (the first `__node` rule for all nodes or for the original
//! name), then the namespace (the first `__ns` rule for all nodes or for the *new* name); a
//! topic name is expanded against the final name and namespace, then the first matching rule
//! (its `from` expanded the same way) replaces it with its expanded `to`.

use std::collections::BTreeMap;
use std::path::PathBuf;

use ros2_client::ParameterValue;

use super::names::{
    expand_name, validate_namespace, validate_node_name, validate_topic_name, NameError,
};
use super::params_file::{
    parse_parameter_value, Origin, ParameterOverrides, ParamsFileError, Setting, ALL_NODES,
};

/// What can go wrong parsing ROS arguments or resolving names. Each variant names the argument
/// or the name.
#[derive(Debug, thiserror::Error)]
pub enum RosArgsError {
    /// A flag that takes a value came last.
    #[error("ROS argument {flag} needs a value after it")]
    MissingValue {
        /// The flag, e.g. `-r`.
        flag: String,
    },
    /// An argument inside `--ros-args` that rcl does not know.
    #[error(
        "unknown ROS argument {argument:?} (inside --ros-args; end the ROS arguments with --)"
    )]
    UnknownArgument {
        /// The argument.
        argument: String,
    },
    /// A malformed `-r` rule.
    #[error("invalid remap rule {argument:?}: {fault}")]
    InvalidRemap {
        /// The rule as given.
        argument: String,
        /// What is wrong.
        fault: RemapFault,
    },
    /// A malformed `-p` rule.
    #[error("invalid parameter rule {argument:?}: {fault}")]
    InvalidParam {
        /// The rule as given.
        argument: String,
        /// What is wrong.
        fault: ParamRuleFault,
    },
    /// A malformed `--log-level` value.
    #[error("invalid log level {argument:?}: expected [logger:=]level with level one of debug, info, warn, error, fatal, unset")]
    InvalidLogLevel {
        /// The value as given.
        argument: String,
    },
    /// An invalid node name, namespace or topic name.
    #[error(transparent)]
    InvalidName(#[from] NameError),
}

/// What is wrong with a `-r from:=to` rule.
#[derive(Debug, thiserror::Error)]
pub enum RemapFault {
    /// No `:=`.
    #[error("expected from:=to")]
    NoSeparator,
    /// The `node:` prefix is not a node name.
    #[error("node prefix: {0}")]
    NodePrefix(NameError),
    /// Nothing after `:=`.
    #[error("the replacement is empty")]
    EmptyReplacement,
    /// `__ns:=` without a valid absolute namespace.
    #[error("__ns needs an absolute namespace: {0}")]
    Namespace(NameError),
    /// The new node name, or the matched or replacing name, is not valid.
    #[error(transparent)]
    Name(NameError),
    /// A `*` in the matched name.
    #[error("wildcards in the matched name are not supported (nor by rcl)")]
    Wildcard,
    /// A `__name` other than `__ns`, `__node` and `__name`.
    #[error("unknown special name {0:?}: expected __ns, __node or __name")]
    UnknownSpecial(String),
}

/// What is wrong with a `-p name:=value` rule.
#[derive(Debug, thiserror::Error)]
pub enum ParamRuleFault {
    /// No `:=`.
    #[error("expected name:=value")]
    NoSeparator,
    /// The `node:` prefix is not a node name (pattern).
    #[error("node prefix {0:?} is not a node name")]
    NodePrefix(String),
    /// The parameter name is not dot-separated tokens.
    #[error("parameter name {0:?} must be tokens of letters, digits and '_' separated by '.'")]
    Name(String),
    /// The value is not a parameter value (positions are the value's: `value:1:3`).
    #[error(transparent)]
    Value(Box<ParamsFileError>),
}

/// The result of [`parse_ros_args`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParsedArgs {
    /// The ROS arguments.
    pub ros: RosArgs,
    /// The other arguments, in order (the program name included, if it was passed).
    pub other_args: Vec<String>,
}

/// What a remap rule renames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RemapKind {
    /// `__node:=` / `__name:=`: the node name.
    NodeName,
    /// `__ns:=`: the node namespace.
    Namespace,
    /// A topic or service name.
    Name,
    /// `rostopic://name`: a topic name only.
    Topic,
    /// `rosservice://name`: a service name only.
    Service,
}

/// One `-r` rule.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RemapRule {
    /// The node it is limited to (`node:` prefix), if any.
    pub node: Option<String>,
    /// What it renames.
    pub kind: RemapKind,
    /// The name matched (without a `rostopic://`/`rosservice://` prefix; empty for `__node`
    /// and `__ns`).
    pub from: String,
    /// The replacement.
    pub to: String,
}

/// A parameter source, in command-line order.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamSource {
    /// `-p [node:]name:=value`.
    Override {
        /// The node prefix, if any.
        node: Option<String>,
        /// The parameter name.
        name: String,
        /// The value.
        value: ParameterValue,
        /// The argument as given (`-p name:=value`), for errors about the value.
        argument: String,
    },
    /// `--params-file FILE`.
    File(PathBuf),
}

/// A logger severity level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogSeverity {
    /// `unset`.
    Unset,
    /// `debug`.
    Debug,
    /// `info`.
    Info,
    /// `warn`.
    Warn,
    /// `error`.
    Error,
    /// `fatal`.
    Fatal,
}

/// One `--log-level` argument.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogLevel {
    /// The logger it sets (`name:=level`), or `None` for the default level.
    pub logger: Option<String>,
    /// The level.
    pub severity: LogSeverity,
}

/// The ROS arguments of a command line, as parsed by [`parse_ros_args`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `-r` rules, in order (the first match wins).
    pub remap_rules: Vec<RemapRule>,
    /// `-p` and `--params-file`, in order (later wins).
    pub param_sources: Vec<ParamSource>,
    /// `--log-level`, in order.
    pub log_levels: Vec<LogLevel>,
    /// `--log-config-file`.
    pub log_config_file: Option<PathBuf>,
    /// `--log-file-name`.
    pub log_file_name: Option<String>,
    /// `--enable-rosout-logs` (true) / `--disable-rosout-logs` (false), the last one given.
    pub rosout_logs: Option<bool>,
    /// `--enable-stdout-logs` / `--disable-stdout-logs`.
    pub stdout_logs: Option<bool>,
    /// `--enable-external-lib-logs` / `--disable-external-lib-logs`.
    pub external_lib_logs: Option<bool>,
    /// `-e` / `--enclave`: the SROS2 security enclave.
    pub enclave: Option<String>,
}

/// A node's resolved name and namespace.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    /// The node name, e.g. `quarter_car`.
    pub name: String,
    /// The absolute namespace, e.g. `/` or `/car1`.
    pub namespace: String,
}

impl NodeIdentity {
    /// The fully qualified name: `/quarter_car`, `/car1/quarter_car`.
    pub fn fully_qualified_name(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace, self.name)
        }
    }
}

/// Parses a command line (`args` may include the program name; it is returned in
/// [`ParsedArgs::other_args`] like any other non-ROS argument).
pub fn parse_ros_args<I, S>(args: I) -> Result<ParsedArgs, RosArgsError>
where
    I: IntoIterator<Item = S>,
    S: AsRef<str>,
{
    let mut out = ParsedArgs::default();
    let mut args = args.into_iter().map(|a| a.as_ref().to_owned());
    let mut in_ros = false;
    while let Some(arg) = args.next() {
        if !in_ros {
            if arg == "--ros-args" {
                in_ros = true;
            } else {
                out.other_args.push(arg);
            }
            continue;
        }
        let mut value = |flag: &str| {
            args.next().ok_or_else(|| RosArgsError::MissingValue {
                flag: flag.to_owned(),
            })
        };
        let ros = &mut out.ros;
        match arg.as_str() {
            "--" => in_ros = false,
            "--ros-args" => {}
            "-r" | "--remap" => {
                let rule = value(&arg)?;
                ros.remap_rules.push(parse_remap_rule(&rule)?);
            }
            "-p" | "--param" => {
                let rule = value(&arg)?;
                ros.param_sources.push(parse_param_rule(&rule)?);
            }
            "--params-file" => ros
                .param_sources
                .push(ParamSource::File(PathBuf::from(value(&arg)?))),
            "--log-level" => {
                let level = value(&arg)?;
                ros.log_levels.push(parse_log_level(&level)?);
            }
            "--log-config-file" => ros.log_config_file = Some(PathBuf::from(value(&arg)?)),
            "--log-file-name" => ros.log_file_name = Some(value(&arg)?),
            "-e" | "--enclave" => ros.enclave = Some(value(&arg)?),
            "--enable-rosout-logs" => ros.rosout_logs = Some(true),
            "--disable-rosout-logs" => ros.rosout_logs = Some(false),
            "--enable-stdout-logs" => ros.stdout_logs = Some(true),
            "--disable-stdout-logs" => ros.stdout_logs = Some(false),
            "--enable-external-lib-logs" => ros.external_lib_logs = Some(true),
            "--disable-external-lib-logs" => ros.external_lib_logs = Some(false),
            _ => return Err(RosArgsError::UnknownArgument { argument: arg }),
        }
    }
    Ok(out)
}

impl RosArgs {
    /// The node's name and namespace after `__node` and `__ns` remapping, from the defaults the
    /// program gives (`default_namespace` may be relative or empty: `/` is prepended, as rclcpp
    /// does). Both are validated.
    pub fn node_identity(
        &self,
        default_name: &str,
        default_namespace: &str,
    ) -> Result<NodeIdentity, RosArgsError> {
        validate_node_name(default_name)?;
        let namespace = if default_namespace.starts_with('/') {
            default_namespace.to_owned()
        } else {
            format!("/{default_namespace}")
        };
        let namespace = if namespace.len() > 1 {
            namespace.trim_end_matches('/').to_owned()
        } else {
            namespace
        };
        validate_namespace(&namespace)?;
        let applies = |rule: &RemapRule, node: &str| rule.node.as_deref().is_none_or(|n| n == node);
        let name = self
            .remap_rules
            .iter()
            .find(|r| r.kind == RemapKind::NodeName && applies(r, default_name))
            .map_or_else(|| default_name.to_owned(), |r| r.to.clone());
        let namespace = self
            .remap_rules
            .iter()
            .find(|r| r.kind == RemapKind::Namespace && applies(r, &name))
            .map_or(namespace, |r| r.to.clone());
        Ok(NodeIdentity { name, namespace })
    }

    /// The topic name `name` (as written in the code: `~/state`, `state`, `/abs`) resolved for
    /// `node`: expanded, then remapped by the first matching topic rule.
    pub fn resolve_topic_name(
        &self,
        name: &str,
        node: &NodeIdentity,
    ) -> Result<String, RosArgsError> {
        self.resolve(name, node, RemapKind::Topic)
    }

    /// As [`RosArgs::resolve_topic_name`], for a service name (rules without a prefix and
    /// `rosservice://` rules apply).
    pub fn resolve_service_name(
        &self,
        name: &str,
        node: &NodeIdentity,
    ) -> Result<String, RosArgsError> {
        self.resolve(name, node, RemapKind::Service)
    }

    fn resolve(
        &self,
        name: &str,
        node: &NodeIdentity,
        kind: RemapKind,
    ) -> Result<String, RosArgsError> {
        let expanded = expand_name(name, &node.name, &node.namespace)?;
        for rule in &self.remap_rules {
            let kind_matches = rule.kind == RemapKind::Name || rule.kind == kind;
            let node_matches = rule.node.as_deref().is_none_or(|n| n == node.name);
            if kind_matches
                && node_matches
                && expand_name(&rule.from, &node.name, &node.namespace)? == expanded
            {
                return Ok(expand_name(&rule.to, &node.name, &node.namespace)?);
            }
        }
        Ok(expanded)
    }

    /// All parameter sources merged in command-line order (`-p` without a node prefix applies
    /// to every node); reads the `--params-file` files.
    pub fn parameter_overrides(&self) -> Result<ParameterOverrides, ParamsFileError> {
        let mut overrides = ParameterOverrides::new();
        for source in &self.param_sources {
            match source {
                ParamSource::Override {
                    node,
                    name,
                    value,
                    argument,
                } => overrides.set(
                    node.as_deref().unwrap_or(ALL_NODES),
                    name,
                    Setting {
                        value: value.clone(),
                        origin: Origin::Argument(argument.clone()),
                    },
                ),
                ParamSource::File(path) => overrides.load_file(path)?,
            }
        }
        Ok(overrides)
    }

    /// The parameters that apply to the node `node` (see [`RosArgs::parameter_overrides`]).
    pub fn parameters_for(
        &self,
        node: &NodeIdentity,
    ) -> Result<BTreeMap<String, Setting>, ParamsFileError> {
        Ok(self
            .parameter_overrides()?
            .for_node(&node.fully_qualified_name()))
    }

    /// The options given that this crate accepts but cannot honour, as messages for a warning:
    /// `--enclave` when built without the `security` feature, and `--log-config-file` (no external logging
    /// configuration). The node decides about the other logging options.
    pub fn unsupported_options(&self) -> Vec<String> {
        let mut out = Vec::new();
        #[cfg(not(feature = "security"))]
        if let Some(enclave) = &self.enclave {
            out.push(format!("--enclave {enclave}: this node has no DDS security (SROS2); the enclave is ignored"));
        }
        if let Some(file) = &self.log_config_file {
            out.push(format!(
                "--log-config-file {}: external logging configuration is not supported; ignored",
                file.display()
            ));
        }
        out
    }
}

fn split_rule(rule: &str) -> Option<(&str, &str)> {
    let i = rule.find(":=")?;
    Some((&rule[..i], &rule[i + 2..]))
}

/// Splits off a `node:` prefix (a ':' not starting `://`).
fn split_node_prefix(left: &str) -> (Option<&str>, &str) {
    match left.find(':') {
        Some(i) if !left[i..].starts_with("://") => (Some(&left[..i]), &left[i + 1..]),
        _ => (None, left),
    }
}

fn parse_remap_rule(rule: &str) -> Result<RemapRule, RosArgsError> {
    let bad = |fault| RosArgsError::InvalidRemap {
        argument: rule.to_owned(),
        fault,
    };
    let (left, to) = split_rule(rule).ok_or_else(|| bad(RemapFault::NoSeparator))?;
    let (node, from) = split_node_prefix(left);
    if let Some(node) = node {
        validate_node_name(node).map_err(|e| bad(RemapFault::NodePrefix(e)))?;
    }
    let node = node.map(str::to_owned);
    if to.is_empty() {
        return Err(bad(RemapFault::EmptyReplacement));
    }
    let (kind, from) = if let Some(rest) = from.strip_prefix("rostopic://") {
        (RemapKind::Topic, rest)
    } else if let Some(rest) = from.strip_prefix("rosservice://") {
        (RemapKind::Service, rest)
    } else {
        match from {
            "__ns" => {
                validate_namespace(to).map_err(|e| bad(RemapFault::Namespace(e)))?;
                return Ok(RemapRule {
                    node,
                    kind: RemapKind::Namespace,
                    from: String::new(),
                    to: to.to_owned(),
                });
            }
            "__node" | "__name" => {
                validate_node_name(to).map_err(|e| bad(RemapFault::Name(e)))?;
                return Ok(RemapRule {
                    node,
                    kind: RemapKind::NodeName,
                    from: String::new(),
                    to: to.to_owned(),
                });
            }
            _ => (RemapKind::Name, from),
        }
    };
    if from.contains('*') {
        return Err(bad(RemapFault::Wildcard));
    }
    if from.starts_with("__") {
        return Err(bad(RemapFault::UnknownSpecial(from.to_owned())));
    }
    validate_topic_name(from).map_err(|e| bad(RemapFault::Name(e)))?;
    validate_topic_name(to).map_err(|e| bad(RemapFault::Name(e)))?;
    Ok(RemapRule {
        node,
        kind,
        from: from.to_owned(),
        to: to.to_owned(),
    })
}

fn parse_param_rule(rule: &str) -> Result<ParamSource, RosArgsError> {
    let bad = |fault| RosArgsError::InvalidParam {
        argument: rule.to_owned(),
        fault,
    };
    let (left, value_text) = split_rule(rule).ok_or_else(|| bad(ParamRuleFault::NoSeparator))?;
    let (node, name) = split_node_prefix(left);
    if let Some(node) = node {
        let ok = !node.is_empty()
            && node
                .bytes()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, b'_' | b'/' | b'*'));
        if !ok {
            return Err(bad(ParamRuleFault::NodePrefix(node.to_owned())));
        }
    }
    let valid_name = !name.is_empty()
        && name
            .split('.')
            .all(|t| !t.is_empty() && t.bytes().all(|c| c.is_ascii_alphanumeric() || c == b'_'));
    if !valid_name {
        return Err(bad(ParamRuleFault::Name(name.to_owned())));
    }
    // The error names the rule already; inside it, positions are the value's ("value:1:3").
    let value = parse_parameter_value(value_text, name, "value")
        .map_err(|e| bad(ParamRuleFault::Value(Box::new(e))))?;
    let argument = format!("-p {rule}");
    Ok(ParamSource::Override {
        node: node.map(str::to_owned),
        name: name.to_owned(),
        value,
        argument,
    })
}

fn parse_log_level(text: &str) -> Result<LogLevel, RosArgsError> {
    let bad = || RosArgsError::InvalidLogLevel {
        argument: text.to_owned(),
    };
    let (logger, level) = match split_rule(text) {
        Some((logger, level)) if !logger.is_empty() => (Some(logger.to_owned()), level),
        Some(_) => return Err(bad()),
        None => (None, text),
    };
    let severity = match level.to_ascii_lowercase().as_str() {
        "unset" => LogSeverity::Unset,
        "debug" => LogSeverity::Debug,
        "info" => LogSeverity::Info,
        "warn" | "warning" => LogSeverity::Warn,
        "error" => LogSeverity::Error,
        "fatal" => LogSeverity::Fatal,
        _ => return Err(bad()),
    };
    Ok(LogLevel { logger, severity })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<ParsedArgs, RosArgsError> {
        parse_ros_args(args.iter().copied())
    }

    fn node(args: &[&str]) -> NodeIdentity {
        parse(args)
            .unwrap()
            .ros
            .node_identity("quarter_car", "/")
            .unwrap()
    }

    #[test]
    fn sections_split_ros_and_other_arguments() {
        let p = parse(&[
            "prog",
            "run",
            "--ros-args",
            "-p",
            "a:=1",
            "--",
            "--json",
            "--ros-args",
            "-p",
            "b:=2",
        ])
        .unwrap();
        assert_eq!(p.other_args, ["prog", "run", "--json"]);
        assert_eq!(p.ros.param_sources.len(), 2);
        let p = parse(&["prog", "--", "x"]).unwrap();
        assert_eq!(p.other_args, ["prog", "--", "x"]);
        assert_eq!(p.ros, RosArgs::default());
    }

    #[test]
    fn params_are_typed_as_ros_types_them() {
        let p = parse(&[
            "--ros-args",
            "-p",
            "suspension_stiffness:=20000",
            "-p",
            "sprung_mass:=290.0",
            "--param",
            "use_sim_time:=true",
            "-p",
            "road_source:='sine'",
            "-p",
            "road_source2:=chirp",
            "-p",
            "list:=[1, 2]",
            "-p",
            "quarter_car:road.kind:=step",
            "-p",
            "t:=\"1\"",
        ])
        .unwrap();
        let got: Vec<(Option<&str>, &str, &ParameterValue)> = p
            .ros
            .param_sources
            .iter()
            .map(|s| match s {
                ParamSource::Override {
                    node, name, value, ..
                } => (node.as_deref(), name.as_str(), value),
                ParamSource::File(_) => unreachable!(),
            })
            .collect();
        use ParameterValue::*;
        assert_eq!(
            got,
            [
                (None, "suspension_stiffness", &Integer(20000)),
                (None, "sprung_mass", &Double(290.0)),
                (None, "use_sim_time", &Boolean(true)),
                (None, "road_source", &String("sine".into())),
                (None, "road_source2", &String("chirp".into())),
                (None, "list", &IntegerArray(vec![1, 2])),
                (Some("quarter_car"), "road.kind", &String("step".into())),
                (None, "t", &String("1".into())),
            ]
        );
    }

    #[test]
    fn later_sources_win_and_node_prefixes_target() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("p.yaml");
        std::fs::write(&file, "/**:\n  ros__parameters:\n    a: 1\n    b: 1\n").unwrap();
        let file_arg = file.to_str().unwrap();
        let p = parse(&[
            "--ros-args",
            "-p",
            "a:=0",
            "--params-file",
            file_arg,
            "-p",
            "b:=2",
            "-p",
            "other:c:=3",
            "-p",
            "quarter_car:d:=4",
            "-r",
            "__ns:=/car1",
        ])
        .unwrap();
        let id = p.ros.node_identity("quarter_car", "/").unwrap();
        let params = p.ros.parameters_for(&id).unwrap();
        assert_eq!(params["a"].value, ParameterValue::Integer(1));
        assert_eq!(params["b"].value, ParameterValue::Integer(2));
        // Each value says where it was written: the file's line and column, or the argument.
        assert_eq!(params["a"].origin.to_string(), format!("{file_arg}:3:5"));
        assert_eq!(params["b"].origin.to_string(), "argument `-p b:=2`");
        assert!(!params.contains_key("c"));
        // `quarter_car:` means the node /quarter_car, as in rclcpp; this one is /car1/quarter_car.
        assert!(!params.contains_key("d"));
        let id = NodeIdentity {
            name: "quarter_car".into(),
            namespace: "/".into(),
        };
        assert_eq!(
            p.ros.parameters_for(&id).unwrap()["d"].value,
            ParameterValue::Integer(4)
        );
        let missing = parse(&["--ros-args", "--params-file", "/nonexistent/x.yaml"]).unwrap();
        let err = missing.ros.parameter_overrides().unwrap_err().to_string();
        assert!(err.contains("/nonexistent/x.yaml"), "{err}");
    }

    #[test]
    fn node_name_and_namespace_remaps() {
        assert_eq!(
            node(&[]),
            NodeIdentity {
                name: "quarter_car".into(),
                namespace: "/".into()
            }
        );
        let id = node(&["--ros-args", "-r", "__ns:=/car1", "-r", "__node:=qc"]);
        assert_eq!(id.fully_qualified_name(), "/car1/qc");
        assert_eq!(node(&["--ros-args", "-r", "__name:=qc"]).name, "qc");
        // First rule wins; node-targeted rules apply only to their node.
        assert_eq!(
            node(&["--ros-args", "-r", "__node:=a", "-r", "__node:=b"]).name,
            "a"
        );
        assert_eq!(
            node(&["--ros-args", "-r", "other:__node:=a"]).name,
            "quarter_car"
        );
        assert_eq!(
            node(&["--ros-args", "-r", "quarter_car:__node:=a"]).name,
            "a"
        );
        // The namespace rule is matched against the remapped name (rcl).
        let id = node(&[
            "--ros-args",
            "-r",
            "__node:=a",
            "-r",
            "quarter_car:__ns:=/x",
            "-r",
            "a:__ns:=/y",
        ]);
        assert_eq!(id.fully_qualified_name(), "/y/a");
        // Relative or trailing-slash default namespaces are made absolute.
        let ros = RosArgs::default();
        assert_eq!(ros.node_identity("n", "car1").unwrap().namespace, "/car1");
        assert_eq!(ros.node_identity("n", "").unwrap().namespace, "/");
        assert_eq!(ros.node_identity("n", "/car1/").unwrap().namespace, "/car1");
        assert!(ros.node_identity("1n", "/").is_err());
    }

    #[test]
    fn private_and_relative_names_resolve_per_ros_rules() {
        let root = NodeIdentity {
            name: "quarter_car".into(),
            namespace: "/".into(),
        };
        let car = NodeIdentity {
            name: "quarter_car".into(),
            namespace: "/car1".into(),
        };
        let none = RosArgs::default();
        assert_eq!(
            none.resolve_topic_name("~/state", &root).unwrap(),
            "/quarter_car/state"
        );
        assert_eq!(
            none.resolve_topic_name("~/state", &car).unwrap(),
            "/car1/quarter_car/state"
        );
        assert_eq!(none.resolve_topic_name("state", &root).unwrap(), "/state");
        assert_eq!(
            none.resolve_topic_name("state", &car).unwrap(),
            "/car1/state"
        );
        assert_eq!(none.resolve_topic_name("/abs/x", &car).unwrap(), "/abs/x");
        assert_eq!(
            none.resolve_topic_name("~", &car).unwrap(),
            "/car1/quarter_car"
        );
        assert_eq!(
            none.resolve_topic_name("{node}/x", &car).unwrap(),
            "/car1/quarter_car/x"
        );
        assert_eq!(none.resolve_topic_name("{ns}/x", &car).unwrap(), "/car1/x");
        assert_eq!(none.resolve_topic_name("{ns}/x", &root).unwrap(), "/x");
        assert!(none.resolve_topic_name("{bad}/x", &car).is_err());
        assert!(none.resolve_topic_name("a//b", &car).is_err());
        assert!(none.resolve_topic_name("a/1b", &car).is_err());
        assert!(none.resolve_topic_name("a~", &car).is_err());
        assert!(none.resolve_topic_name("~x", &car).is_err());
        assert!(none.resolve_topic_name("a/", &car).is_err());
        assert!(none.resolve_topic_name("a-b", &car).is_err());
    }

    #[test]
    fn topic_remaps_apply_after_expansion() {
        let p = parse(&[
            "--ros-args",
            "-r",
            "~/state:=telemetry",
            "-r",
            "/car1/quarter_car/road_profile:=/shared/road",
            "-r",
            "other:~/suspension_params:=x",
            "-r",
            "rosservice://~/get:=/svc",
            "-r",
            "__ns:=/car1",
        ])
        .unwrap()
        .ros;
        let id = p.node_identity("quarter_car", "/").unwrap();
        assert_eq!(
            p.resolve_topic_name("~/state", &id).unwrap(),
            "/car1/telemetry"
        );
        assert_eq!(
            p.resolve_topic_name("~/road_profile", &id).unwrap(),
            "/shared/road"
        );
        assert_eq!(
            p.resolve_topic_name("~/suspension_params", &id).unwrap(),
            "/car1/quarter_car/suspension_params"
        );
        assert_eq!(
            p.resolve_topic_name("~/get", &id).unwrap(),
            "/car1/quarter_car/get"
        );
        assert_eq!(p.resolve_service_name("~/get", &id).unwrap(), "/svc");
        // A topic rule also applies to services (no prefix).
        assert_eq!(
            p.resolve_service_name("~/state", &id).unwrap(),
            "/car1/telemetry"
        );
    }

    #[test]
    fn logging_and_enclave_options_are_accepted() {
        let p = parse(&[
            "--ros-args",
            "--log-level",
            "DEBUG",
            "--log-level",
            "quarter_car:=warn",
            "--disable-rosout-logs",
            "--enable-stdout-logs",
            "-e",
            "/enclave",
            "--log-config-file",
            "log.conf",
            "--log-file-name",
            "f",
            "--disable-external-lib-logs",
        ])
        .unwrap()
        .ros;
        assert_eq!(
            p.log_levels,
            [
                LogLevel {
                    logger: None,
                    severity: LogSeverity::Debug
                },
                LogLevel {
                    logger: Some("quarter_car".into()),
                    severity: LogSeverity::Warn
                },
            ]
        );
        assert_eq!(
            (p.rosout_logs, p.stdout_logs, p.external_lib_logs),
            (Some(false), Some(true), Some(false))
        );
        assert_eq!(p.enclave.as_deref(), Some("/enclave"));
        assert_eq!(p.log_file_name.as_deref(), Some("f"));
        let unsupported = p.unsupported_options();
        // --enclave is honoured with security (node::security), ignored with a warning without.
        if cfg!(feature = "security") {
            assert_eq!(unsupported.len(), 1);
        } else {
            assert_eq!(unsupported.len(), 2);
            assert!(unsupported[0].contains("--enclave /enclave"));
        }
    }

    #[test]
    fn errors_name_the_argument() {
        let cases: &[(&[&str], &str)] = &[
            (&["--ros-args", "-r"], "ROS argument -r needs a value"),
            (
                &["--ros-args", "--params-file"],
                "--params-file needs a value",
            ),
            (
                &["--ros-args", "--bogus"],
                "unknown ROS argument \"--bogus\"",
            ),
            (
                &["--ros-args", "-r", "a=b"],
                "invalid remap rule \"a=b\": expected from:=to",
            ),
            (
                &["--ros-args", "-r", "__ns:=car1"],
                "invalid remap rule \"__ns:=car1\": __ns needs an absolute namespace",
            ),
            (
                &["--ros-args", "-r", "__node:=1x"],
                "invalid remap rule \"__node:=1x\"",
            ),
            (
                &["--ros-args", "-r", "a:=b c"],
                "invalid remap rule \"a:=b c\"",
            ),
            (&["--ros-args", "-r", "bad-node:a:=b"], "node prefix"),
            (&["--ros-args", "-r", "/a/*:=b"], "wildcards"),
            (&["--ros-args", "-r", "__foo:=b"], "unknown special name"),
            (&["--ros-args", "-r", "a:="], "the replacement is empty"),
            (
                &["--ros-args", "-p", "a"],
                "invalid parameter rule \"a\": expected name:=value",
            ),
            (&["--ros-args", "-p", "a b:=1"], "parameter name \"a b\""),
            (
                &["--ros-args", "-p", "a:=[1, 2.0]"],
                "invalid parameter rule \"a:=[1, 2.0]\"",
            ),
            (&["--ros-args", "-p", "a:="], "has no value"),
            (
                &["--ros-args", "--log-level", "loud"],
                "invalid log level \"loud\"",
            ),
        ];
        for (args, expected) in cases {
            let err = parse(args).unwrap_err().to_string();
            assert!(
                err.contains(expected),
                "{args:?}: {err:?} should contain {expected:?}"
            );
        }
    }
}
