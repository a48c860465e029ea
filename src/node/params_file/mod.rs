//! ROS 2 parameter YAML files (`--params-file`, the `/**: ros__parameters:` format) and the
//! YAML values of `-p name:=value`, read the way rcl reads them.
//!
//! A parameter file maps node names to their parameters:
//!
//! ```yaml
//! /**:                      # every node
//!   ros__parameters:
//!     use_sim_time: true
//! quarter_car:              # the node /quarter_car (a leading '/' is implied)
//!   ros__parameters:
//!     sprung_mass: 290.0
//!     road:                 # nested keys join with '.': road.kind
//!       kind: sine
//! /car1/quarter_car:        # or nested: `car1: quarter_car: ros__parameters:`
//!   ros__parameters:
//!     tire_stiffness: 190000
//! ```
//!
//! Node names may use `/*` (one name token) and `/**` (any number of tokens), matched against
//! the fully qualified node name as rclcpp does (`/*` becomes `(/\w+)`, then a whole-name regex
//! match). [`ParameterOverrides`] keeps the entries in rcl's order (node names in order of first
//! appearance, each with its parameters updated in place), and [`ParameterOverrides::for_node`]
//! applies every matching entry in that order, so a later entry wins. Each value keeps its
//! [`Origin`] (file, line and column, or the `-p` argument), so that a check made later, when
//! the node validates the values, can say where the refused one was written.
//!
//! **Values** are typed by rcl's rules (`rcl_yaml_param_parser`), not by the YAML 1.2 core
//! schema: a single- or double-quoted scalar (or one tagged `!!str`) is a string; otherwise
//! `y`/`yes`/`true`/`on` and `n`/`no`/`false`/`off` (lower, Capitalised or UPPER case) are
//! booleans; then whatever C's `strtol(s, 0)` reads completely is an integer (so `0x1F` is 31
//! and `010` is 8, octal, as in ROS); then whatever `strtod` reads completely is a double
//! (`20000.0`, `1e-3`, `.inf`, `-.inf`, `.nan`, `inf`, `nan`; an out-of-range value is a
//! string, as there; hexadecimal floats are not read); anything else is a string. A sequence
//! is an array whose elements must all have the same type (`[1, 2.5]` is an error, as in rcl);
//! an empty sequence or an empty value is an error. Aliases (`*name`) are refused, as rcl does.
//!
//! YAML library: [`saphyr_parser`], the event parser of the saphyr project (the maintained
//! successor of yaml-rust / yaml-rust2; serde_yaml is deprecated). Its events carry each
//! scalar's style (quoted or plain) and tag and a line/column span, which is what rcl's typing
//! rules and our error messages need; a serde-based crate would type values by its own schema
//! and lose the quoting.
//!
//! Everything is pure except [`ParameterOverrides::load_file`] and [`load_params_file`], the
//! only functions that read a file.

mod error;
mod yaml;

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use ros2_client::ParameterValue;
use saphyr_parser::ScalarStyle;

use error::{structure, value_error};
pub use error::{Key, ParamsFileError, StructureFault, ValueFault, YamlEvent};
pub use yaml::parse_parameter_value;
use yaml::{parse_yaml, typed_value, Yaml};

/// The key under a node name that holds its parameters.
pub const PARAMS_KEY: &str = "ros__parameters";
/// The node name pattern that matches every node.
pub const ALL_NODES: &str = "/**";

/// Where a parameter value was written, for error messages (ordered files first, by path,
/// line and column, then arguments).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Origin {
    /// A parameter file, at the value's key.
    File {
        /// The file path as given.
        path: String,
        /// The line (1-based).
        line: usize,
        /// The column (1-based).
        column: usize,
    },
    /// A command-line argument, e.g. `-p sprung_mass:=300`.
    Argument(String),
}

impl std::fmt::Display for Origin {
    /// `path:line:column` (as compilers write it), or ``argument `-p name:=value` ``.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Origin::File { path, line, column } => write!(f, "{path}:{line}:{column}"),
            Origin::Argument(argument) => write!(f, "argument `{argument}`"),
        }
    }
}

/// A parameter value and where it was written.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The value, typed by rcl's rules.
    pub value: ParameterValue,
    /// Where it was written.
    pub origin: Origin,
}

/// Parameter values by node name pattern, in rcl's order (see the module docs).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParameterOverrides {
    /// (node name pattern with a leading '/', parameters in order of first appearance).
    nodes: Vec<(String, Vec<(String, Setting)>)>,
    /// Where each pattern is in `nodes`, and each of its parameters in its list: a file of many
    /// keys is read in linear time (a search per key made 200 k keys take 8 s).
    index: HashMap<String, (usize, HashMap<String, usize>)>,
}

/// The largest parameter file read [bytes]: far above any real one (200 k keys are 5 MB), and a
/// bound on what `--params-file /dev/zero` or a wrong path can make the node read.
pub const MAX_FILE_BYTES: u64 = 64 << 20;

impl ParameterOverrides {
    /// No parameters.
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether there are no parameters at all.
    pub fn is_empty(&self) -> bool {
        self.nodes.iter().all(|(_, params)| params.is_empty())
    }

    /// The node name patterns, in order, each with its parameters in order.
    pub fn entries(&self) -> impl Iterator<Item = (&str, &[(String, Setting)])> {
        self.nodes.iter().map(|(n, p)| (n.as_str(), p.as_slice()))
    }

    /// Sets parameter `name` to `setting` for the nodes matching `node_pattern` (a leading '/'
    /// is added if missing; [`ALL_NODES`] for every node), replacing an earlier value under the
    /// same pattern in place.
    pub fn set(&mut self, node_pattern: &str, name: &str, setting: Setting) {
        let pattern = absolute(node_pattern);
        let nodes = &mut self.nodes;
        let (at, names) = self.index.entry(pattern.clone()).or_insert_with(|| {
            nodes.push((pattern, Vec::new()));
            (nodes.len() - 1, HashMap::new())
        });
        let params = &mut nodes[*at].1;
        match names.get(name) {
            Some(&i) => params[i].1 = setting,
            None => {
                names.insert(name.to_owned(), params.len());
                params.push((name.to_owned(), setting));
            }
        }
    }

    /// Adds the parameters of parameter-file text `yaml`; `origin` names it in errors (the file
    /// path). On error nothing is added.
    pub fn merge_yaml(&mut self, yaml: &str, origin: &str) -> Result<(), ParamsFileError> {
        let documents = parse_yaml(yaml, origin)?;
        let mut collected = Vec::new();
        for document in &documents {
            match document {
                Yaml::Map { entries, .. } => collect_nodes(entries, "", origin, &mut collected)?,
                Yaml::Scalar {
                    text,
                    style: ScalarStyle::Plain,
                    ..
                } if text.is_empty() => {}
                other => return Err(structure(origin, other.line(), StructureFault::NotNodeMap)),
            }
        }
        // A parameter set twice for one node in one file is a mistake (which line was meant?),
        // named with both lines; across entries (`/**` and a node) and files, later wins.
        let mut first: HashMap<(String, &str), &Origin> = HashMap::with_capacity(collected.len());
        for (node, name, setting) in &collected {
            if let Some(earlier) = first.insert((absolute(node), name.as_str()), &setting.origin) {
                let line = |o: &Origin| match o {
                    Origin::File { line, .. } => *line,
                    Origin::Argument(_) => 0,
                };
                return Err(value_error(
                    origin,
                    line(&setting.origin),
                    name,
                    ValueFault::SetTwice {
                        node: absolute(node),
                        first_line: line(earlier),
                        second_line: line(&setting.origin),
                    },
                ));
            }
        }
        for (node, name, setting) in collected {
            self.set(&node, &name, setting);
        }
        Ok(())
    }

    /// Reads parameter file `path` and adds its parameters (see [`ParameterOverrides::merge_yaml`]).
    /// A file larger than [`MAX_FILE_BYTES`] (or endless, as `/dev/zero`) is refused.
    pub fn load_file(&mut self, path: &Path) -> Result<(), ParamsFileError> {
        use std::io::Read;
        let io = |source| ParamsFileError::Io {
            file: path.to_owned(),
            source,
        };
        let mut text = String::new();
        std::fs::File::open(path)
            .map_err(io)?
            .take(MAX_FILE_BYTES + 1)
            .read_to_string(&mut text)
            .map_err(io)?;
        if text.len() as u64 > MAX_FILE_BYTES {
            return Err(io(std::io::Error::other(format!(
                "it holds more than {} MiB, which no parameter file does",
                MAX_FILE_BYTES >> 20
            ))));
        }
        self.merge_yaml(&text, &path.display().to_string())
    }

    /// The parameters that apply to the node with fully qualified name `node_fqn` (e.g.
    /// `/quarter_car`, `/car1/quarter_car`): every matching entry applied in order, a later one
    /// overriding an earlier one.
    pub fn for_node(&self, node_fqn: &str) -> BTreeMap<String, Setting> {
        let mut out = BTreeMap::new();
        for (pattern, params) in &self.nodes {
            if node_pattern_matches(pattern, node_fqn) {
                for (name, setting) in params {
                    out.insert(name.clone(), setting.clone());
                }
            }
        }
        out
    }
}

/// Reads parameter file `path` and returns the parameters that apply to the node `node_fqn`.
pub fn load_params_file(
    path: &Path,
    node_fqn: &str,
) -> Result<BTreeMap<String, Setting>, ParamsFileError> {
    let mut overrides = ParameterOverrides::new();
    overrides.load_file(path)?;
    Ok(overrides.for_node(node_fqn))
}

/// Whether node name pattern `pattern` (as in a parameter file; a leading '/' is implied)
/// matches the fully qualified node name `node_fqn`, as rclcpp matches them: `/*` stands for
/// one `/` and name token, `/**` for any number of them (none included), the rest is literal.
pub fn node_pattern_matches(pattern: &str, node_fqn: &str) -> bool {
    #[derive(Clone, Copy)]
    enum El {
        Lit(u8),
        Seg,
        SegStar,
    }
    fn word(c: u8) -> bool {
        c.is_ascii_alphanumeric() || c == b'_'
    }
    fn matches(pat: &[El], s: &[u8]) -> bool {
        match pat.first() {
            None => s.is_empty(),
            Some(El::Lit(c)) => s.first() == Some(c) && matches(&pat[1..], &s[1..]),
            Some(El::Seg) => {
                if s.first() != Some(&b'/') {
                    return false;
                }
                let run = s[1..].iter().take_while(|&&c| word(c)).count();
                (1..=run).any(|k| matches(&pat[1..], &s[1 + k..]))
            }
            Some(El::SegStar) => {
                if matches(&pat[1..], s) {
                    return true;
                }
                if s.first() != Some(&b'/') {
                    return false;
                }
                let run = s[1..].iter().take_while(|&&c| word(c)).count();
                (1..=run).any(|k| matches(pat, &s[1 + k..]))
            }
        }
    }
    let pattern = absolute(pattern);
    let bytes = pattern.as_bytes();
    let mut elements = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i..].starts_with(b"/**") {
            elements.push(El::SegStar);
            i += 3;
        } else if bytes[i..].starts_with(b"/*") {
            elements.push(El::Seg);
            i += 2;
        } else {
            elements.push(El::Lit(bytes[i]));
            i += 1;
        }
    }
    matches(&elements, node_fqn.as_bytes())
}

// ---------------------------------------------------------------------------------------------
// Parameter file structure

fn absolute(name: &str) -> String {
    if name.starts_with('/') {
        name.to_owned()
    } else {
        format!("/{name}")
    }
}

fn key_text<'y>(key: &'y Yaml, origin: &str, what: Key) -> Result<&'y str, ParamsFileError> {
    match key {
        Yaml::Scalar { text, .. } if !text.is_empty() => Ok(text),
        Yaml::Scalar { line, .. } => Err(structure(origin, *line, StructureFault::EmptyKey(what))),
        other => Err(structure(
            origin,
            other.line(),
            StructureFault::KeyNotText(what),
        )),
    }
}

/// (node name pattern, parameter name, setting).
type Collected = Vec<(String, String, Setting)>;

/// Walks node-name levels until `ros__parameters`.
fn collect_nodes(
    entries: &[(Yaml, Yaml)],
    node_ns: &str,
    origin: &str,
    out: &mut Collected,
) -> Result<(), ParamsFileError> {
    for (key, value) in entries {
        let name = key_text(key, origin, Key::NodeName)?;
        if name == PARAMS_KEY {
            if node_ns.is_empty() {
                return Err(structure(origin, key.line(), StructureFault::NoNodeName));
            }
            validate_node_pattern(node_ns).map_err(|reason| {
                structure(
                    origin,
                    key.line(),
                    StructureFault::InvalidNodeName {
                        pattern: node_ns.to_owned(),
                        reason,
                    },
                )
            })?;
            match value {
                Yaml::Map { entries, .. } => collect_params(entries, "", node_ns, origin, out)?,
                Yaml::Scalar {
                    text,
                    style: ScalarStyle::Plain,
                    ..
                } if text.is_empty() => {}
                other => {
                    return Err(structure(
                        origin,
                        other.line(),
                        StructureFault::ParametersNotMap,
                    ))
                }
            }
        } else {
            let nested = if node_ns.is_empty() {
                name.to_owned()
            } else {
                format!("{node_ns}/{name}")
            };
            match value {
                Yaml::Map { entries, .. } => collect_nodes(entries, &nested, origin, out)?,
                other => {
                    return Err(structure(
                        origin,
                        other.line(),
                        StructureFault::NodeNotMap(nested),
                    ))
                }
            }
        }
    }
    Ok(())
}

/// Walks the parameters under `ros__parameters`, joining nested keys with '.'.
fn collect_params(
    entries: &[(Yaml, Yaml)],
    prefix: &str,
    node: &str,
    origin: &str,
    out: &mut Collected,
) -> Result<(), ParamsFileError> {
    for (key_node, value) in entries {
        let key = key_text(key_node, origin, Key::ParameterName)?;
        let name = if prefix.is_empty() {
            key.to_owned()
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            Yaml::Map { entries, .. } => collect_params(entries, &name, node, origin, out)?,
            _ => {
                let value = typed_value(value, &name, origin)?;
                let column = match key_node {
                    Yaml::Scalar { column, .. } => *column,
                    _ => 1, // key_text accepts only scalars
                };
                let origin = Origin::File {
                    path: origin.to_owned(),
                    line: key_node.line(),
                    column,
                };
                out.push((node.to_owned(), name, Setting { value, origin }));
            }
        }
    }
    Ok(())
}

/// rcl's check of a parameter file's node name: `/**` as a whole, else the namespace (all but
/// the last token, `/**` allowed) must be a valid namespace and the last token a valid node
/// name or `*`.
fn validate_node_pattern(name: &str) -> Result<(), super::names::NameError> {
    if name == ALL_NODES || name == "**" {
        return Ok(());
    }
    let (namespace, base) = match name.rfind('/') {
        None => (None, name),
        Some(i) => (Some(absolute(&name[..i])), &name[i + 1..]),
    };
    if let Some(ns) = namespace {
        if ns != ALL_NODES && ns != "/" {
            super::names::validate_namespace(&ns)?;
        }
    }
    if base != "*" {
        super::names::validate_node_name(base)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "\
/**:
  ros__parameters:
    use_sim_time: true
    road_amplitude: 0.01
quarter_car:
  ros__parameters:
    sprung_mass: 290.0
    suspension_stiffness: 20000
    road:
      kind: sine
      list: [1.0, 2.0]
/car1/quarter_car:
  ros__parameters:
    sprung_mass: 300.0
car2:
  quarter_car:
    ros__parameters:
      sprung_mass: 310.0
/car3/*:
  ros__parameters:
    tire_stiffness: 1
";

    #[test]
    fn a_file_gives_each_node_its_parameters() {
        let mut o = ParameterOverrides::new();
        o.merge_yaml(FILE, "params.yaml").unwrap();
        let p = o.for_node("/quarter_car");
        assert_eq!(p["use_sim_time"].value, ParameterValue::Boolean(true));
        assert_eq!(p["road_amplitude"].value, ParameterValue::Double(0.01));
        assert_eq!(p["sprung_mass"].value, ParameterValue::Double(290.0));
        assert_eq!(
            p["suspension_stiffness"].value,
            ParameterValue::Integer(20000)
        );
        assert_eq!(p["road.kind"].value, ParameterValue::String("sine".into()));
        assert_eq!(
            p["road.list"].value,
            ParameterValue::DoubleArray(vec![1.0, 2.0])
        );
        assert_eq!(p.len(), 6);
        let p = o.for_node("/car1/quarter_car");
        assert_eq!(p["sprung_mass"].value, ParameterValue::Double(300.0));
        assert_eq!(p.len(), 3);
        assert_eq!(
            o.for_node("/car2/quarter_car")["sprung_mass"].value,
            ParameterValue::Double(310.0)
        );
        assert_eq!(
            o.for_node("/car3/anything")["tire_stiffness"].value,
            ParameterValue::Integer(1)
        );
        assert!(!o.for_node("/car3/a/b").contains_key("tire_stiffness"));
        assert_eq!(o.for_node("/other").len(), 2);
    }

    #[test]
    fn each_value_keeps_the_file_line_and_column_of_its_key() {
        let mut o = ParameterOverrides::new();
        o.merge_yaml(FILE, "params.yaml").unwrap();
        let p = o.for_node("/quarter_car");
        let at = |name: &str| p[name].origin.to_string();
        assert_eq!(at("suspension_stiffness"), "params.yaml:8:5");
        assert_eq!(at("road.kind"), "params.yaml:10:7");
        assert_eq!(at("use_sim_time"), "params.yaml:3:5");
        // A later file's value carries the later file's position.
        o.merge_yaml(
            "/**:\n  ros__parameters:\n\n    use_sim_time: false\n",
            "late.yaml",
        )
        .unwrap();
        assert_eq!(
            o.for_node("/quarter_car")["use_sim_time"].origin,
            Origin::File {
                path: "late.yaml".into(),
                line: 4,
                column: 5
            }
        );
    }

    #[test]
    fn later_entries_win_in_rcl_order() {
        let mut o = ParameterOverrides::new();
        o.merge_yaml(
            "/**:\n  ros__parameters:\n    a: 1\n/n:\n  ros__parameters:\n    a: 2\n",
            "one",
        )
        .unwrap();
        o.merge_yaml("/**:\n  ros__parameters:\n    a: 3\n    b: 4\n", "two")
            .unwrap();
        // '/**' was updated in place and still comes before '/n'.
        let p = o.for_node("/n");
        assert_eq!(p["a"].value, ParameterValue::Integer(2));
        assert_eq!(p["b"].value, ParameterValue::Integer(4));
        assert_eq!(o.for_node("/m")["a"].value, ParameterValue::Integer(3));
        let names: Vec<&str> = o.entries().map(|(n, _)| n).collect();
        assert_eq!(names, ["/**", "/n"]);
    }

    #[test]
    fn wildcards_match_as_in_rclcpp() {
        assert!(node_pattern_matches("/**", "/quarter_car"));
        assert!(node_pattern_matches("/**", "/a/b/c"));
        assert!(node_pattern_matches("**", "/a"));
        assert!(node_pattern_matches("/*", "/quarter_car"));
        assert!(!node_pattern_matches("/*", "/a/b"));
        assert!(node_pattern_matches("/**/quarter_car", "/quarter_car"));
        assert!(node_pattern_matches("/**/quarter_car", "/a/b/quarter_car"));
        assert!(!node_pattern_matches(
            "/**/quarter_car",
            "/a/b/quarter_car2"
        ));
        assert!(node_pattern_matches("/ns/*", "/ns/x"));
        assert!(node_pattern_matches("quarter_car", "/quarter_car"));
        assert!(!node_pattern_matches("quarter_car", "/car1/quarter_car"));
    }

    #[test]
    fn errors_name_the_file_the_line_and_the_parameter() {
        let cases = [
            ("a: [1\n", "f.yaml:", "not valid YAML"),
            (
                "quarter_car:\n  sprung_mass: 1\n",
                "f.yaml:2:",
                "before `ros__parameters`",
            ),
            (
                "ros__parameters:\n  a: 1\n",
                "f.yaml:1:",
                "no node name above it",
            ),
            (
                "n:\n  ros__parameters:\n    a:\n",
                "f.yaml:3:",
                "parameter a: has no value",
            ),
            (
                "n:\n  ros__parameters:\n    g:\n      k: [1, x]\n",
                "f.yaml:4:",
                "parameter g.k: array elements must all have one type",
            ),
            (
                "n:\n  ros__parameters: 5\n",
                "f.yaml:2:",
                "must hold a mapping",
            ),
            (
                "'1n':\n  ros__parameters:\n    a: 1\n",
                "f.yaml:2:",
                "invalid node name \"1n\"",
            ),
            (
                "n:\n  ros__parameters:\n    a: &x 1\n    b: *x\n",
                "f.yaml:4:",
                "aliases",
            ),
            ("- 1\n", "f.yaml:1:", "must be a mapping"),
        ];
        for (text, at, what) in cases {
            let err = ParameterOverrides::new()
                .merge_yaml(text, "f.yaml")
                .unwrap_err()
                .to_string();
            assert!(err.starts_with(at) && err.contains(what), "{text:?}: {err}");
        }
    }

    #[test]
    fn empty_files_and_empty_parameter_maps_are_fine() {
        let mut o = ParameterOverrides::new();
        o.merge_yaml("", "empty").unwrap();
        o.merge_yaml("# nothing\n", "comment").unwrap();
        o.merge_yaml("n:\n  ros__parameters:\n", "bare").unwrap();
        o.merge_yaml("n:\n  ros__parameters: {}\n", "braces")
            .unwrap();
        assert!(o.is_empty());
    }

    #[test]
    fn a_parameter_set_twice_for_one_node_is_refused_with_both_lines() {
        let cases = [
            (
                "n:\n  ros__parameters:\n    a: 1\n    b: 2\n    a: 3\n",
                "a",
                5,
            ),
            // The same node spelt with and without its '/', and a nested key spelt with a dot.
            (
                "n:\n  ros__parameters:\n    a: 1\n    b: 2\n/n:\n  ros__parameters:\n    a: 3\n",
                "a",
                7,
            ),
            (
                "n:\n  ros__parameters:\n    g.a: 1\n    b: 2\n    g:\n      a: 3\n",
                "g.a",
                6,
            ),
        ];
        for (text, name, second) in cases {
            let err = ParameterOverrides::new()
                .merge_yaml(text, "f.yaml")
                .unwrap_err()
                .to_string();
            let want = format!(
                "f.yaml:{second}: parameter {name}: set twice for node /n, at lines 3 and {second}"
            );
            assert!(err.starts_with(&want), "{text:?}: {err}");
        }
        // Under `/**` and under the node, or in two files: the later one wins, as in rcl.
        let mut o = ParameterOverrides::new();
        o.merge_yaml(
            "/**:\n  ros__parameters:\n    a: 1\nn:\n  ros__parameters:\n    a: 2\n",
            "one",
        )
        .unwrap();
        o.merge_yaml("n:\n  ros__parameters:\n    a: 3\n", "two")
            .unwrap();
        assert_eq!(o.for_node("/n")["a"].value, ParameterValue::Integer(3));
    }

    /// A params file of `keys` keys, read and resolved for one node; the time it took.
    fn read_keys(keys: usize) -> std::time::Duration {
        let mut text = String::from("/**:\n  ros__parameters:\n");
        for i in 0..keys {
            text.push_str(&format!("    key_{i}: {i}\n"));
        }
        let started = std::time::Instant::now();
        let mut o = ParameterOverrides::new();
        o.merge_yaml(&text, "big.yaml").unwrap();
        let p = o.for_node("/n");
        let took = started.elapsed();
        assert_eq!(p.len(), keys);
        let last = format!("key_{}", keys - 1);
        assert_eq!(p[&last].value, ParameterValue::Integer(keys as i64 - 1));
        took
    }

    #[test]
    fn a_file_of_200k_keys_is_read_in_linear_time() {
        // Twenty times the keys: linear takes about twenty times as long, a search per key
        // (quadratic) four hundred times. Measured in the same run, as a ratio, so a loaded
        // machine slows both alike; the best of three of each takes out a stall that hits only
        // one of them.
        let (mut small_s, mut big_s) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..3 {
            small_s = small_s.min(read_keys(10_000).as_secs_f64());
            big_s = big_s.min(read_keys(200_000).as_secs_f64());
        }
        let ratio = big_s / small_s;
        println!("200 k keys: {big_s:.3} s, 10 k: {small_s:.3} s, ratio {ratio:.1}");
        // Linear measured 31-43 at load 8-11 (allocation and cache effects grow with size); the
        // quadratic search took about 27 times as long as linear at 200 k keys.
        assert!(
            ratio < 100.0,
            "200 k keys took {ratio:.1} times as long as 10 k ({big_s:.3} s, {small_s:.3} s)"
        );
    }

    #[test]
    fn an_endless_or_huge_file_is_refused() {
        let err = ParameterOverrides::new()
            .load_file(Path::new("/dev/zero"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("/dev/zero") && err.contains("more than 64 MiB"),
            "{err}"
        );
    }

    #[test]
    fn load_params_file_reads_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("params.yaml");
        std::fs::write(&path, FILE).unwrap();
        let p = load_params_file(&path, "/car1/quarter_car").unwrap();
        assert_eq!(p["sprung_mass"].value, ParameterValue::Double(300.0));
        let missing = dir.path().join("missing.yaml");
        let err = load_params_file(&missing, "/n").unwrap_err();
        assert!(matches!(err, ParamsFileError::Io { .. }));
        assert!(err.to_string().contains("missing.yaml"), "{err}");
    }
}
