//! ROS name validation and expansion, as rmw and rcl do them: node names, namespaces, topic
//! and service names as written (`~`, `{node}`, `{ns}` substitutions) and fully qualified.
//! Pure; used by [`super::ros_args`] (remap rules, resolution) and [`super::params_file`]
//! (the node names a parameter file's sections apply to), so neither imports the other.

/// An invalid node name, namespace or topic name, with the rule it breaks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid {what} {name:?}: {rule}")]
pub struct NameError {
    /// Which kind of name.
    pub what: NameKind,
    /// The name.
    pub name: String,
    /// The rule it breaks.
    pub rule: NameRule,
}

/// Which kind of ROS name a [`NameError`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NameKind {
    /// A node name (`quarter_car`).
    NodeName,
    /// A namespace (`/car1`).
    Namespace,
    /// A topic or service name, as written or fully qualified.
    TopicName,
}

impl std::fmt::Display for NameKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NameKind::NodeName => "node name",
            NameKind::Namespace => "namespace",
            NameKind::TopicName => "topic name",
        })
    }
}

/// The rule of rmw's and rcl's name validation that a name breaks.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NameRule {
    /// An empty name.
    #[error("it must not be empty")]
    Empty,
    /// A node name's character at this byte is not a letter, digit or `_`.
    #[error("character {0} is not a letter, digit or '_'")]
    NodeNameCharacter(usize),
    /// An absolute name's character at this byte is not a letter, digit, `_` or `/`.
    #[error("character {0} is not a letter, digit, '_' or '/'")]
    AbsoluteNameCharacter(usize),
    /// A topic name's character at this byte is not allowed.
    #[error("character {0} is not allowed in a name")]
    TopicNameCharacter(usize),
    /// A node name that starts with a digit.
    #[error("it must not start with a digit")]
    StartsWithDigit,
    /// Longer than the limit [characters].
    #[error("it is longer than {0} characters")]
    TooLong(usize),
    /// A namespace or full name that does not start with `/`.
    #[error("it must be absolute (start with '/')")]
    NotAbsolute,
    /// A trailing `/`.
    #[error("it must not end with '/'")]
    EndsWithSlash,
    /// `//`.
    #[error("it must not contain '//'")]
    DoubleSlash,
    /// A token (between `/`) that starts with a digit.
    #[error("a name token must not start with a digit")]
    TokenStartsWithDigit,
    /// `~` after the start.
    #[error("'~' may only come first")]
    TildeNotFirst,
    /// `~` followed by something else than `/`.
    #[error("'~' must be followed by '/'")]
    TildeWithoutSlash,
    /// `{` inside a substitution.
    #[error("nested '{{'")]
    NestedBrace,
    /// `}` with no `{` open.
    #[error("'}}' without '{{'")]
    CloseWithoutOpen,
    /// `{}`.
    #[error("empty substitution {{}}")]
    EmptySubstitution,
    /// A substitution that starts with a digit.
    #[error("a substitution must not start with a digit")]
    SubstitutionStartsWithDigit,
    /// `/` inside a substitution.
    #[error("'/' inside a substitution")]
    SlashInSubstitution,
    /// `{` never closed.
    #[error("'{{' without '}}'")]
    OpenWithoutClose,
    /// A substitution other than `{node}`, `{ns}` and `{namespace}`.
    #[error("unknown substitution {{{0}}}")]
    UnknownSubstitution(String),
}

/// The longest valid node name [characters] (rmw).
pub const NODE_NAME_MAX_LENGTH: usize = 255;
/// The longest valid fully qualified topic name [characters] (rmw: 255 less 8 for prefixes).
pub const TOPIC_NAME_MAX_LENGTH: usize = 247;
/// The longest valid namespace [characters] (rmw: the topic limit less 2).
pub const NAMESPACE_MAX_LENGTH: usize = TOPIC_NAME_MAX_LENGTH - 2;

fn invalid(what: NameKind, name: &str, rule: NameRule) -> NameError {
    NameError {
        what,
        name: name.to_owned(),
        rule,
    }
}

/// A node name: non-empty, letters, digits and `_` only, not starting with a digit, at most
/// 255 characters (rmw_validate_node_name).
pub fn validate_node_name(name: &str) -> Result<(), NameError> {
    const WHAT: NameKind = NameKind::NodeName;
    if name.is_empty() {
        return Err(invalid(WHAT, name, NameRule::Empty));
    }
    if let Some(i) = name
        .bytes()
        .position(|c| !(c.is_ascii_alphanumeric() || c == b'_'))
    {
        return Err(invalid(WHAT, name, NameRule::NodeNameCharacter(i)));
    }
    if name.as_bytes()[0].is_ascii_digit() {
        return Err(invalid(WHAT, name, NameRule::StartsWithDigit));
    }
    if name.len() > NODE_NAME_MAX_LENGTH {
        return Err(invalid(WHAT, name, NameRule::TooLong(NODE_NAME_MAX_LENGTH)));
    }
    Ok(())
}

/// Checks the tokens of an absolute name (shared by namespaces and full topic names).
fn validate_absolute(
    what: NameKind,
    name: &str,
    max_len: usize,
    allow_root: bool,
) -> Result<(), NameError> {
    if name.is_empty() {
        return Err(invalid(what, name, NameRule::Empty));
    }
    if !name.starts_with('/') {
        return Err(invalid(what, name, NameRule::NotAbsolute));
    }
    if name == "/" {
        return if allow_root {
            Ok(())
        } else {
            Err(invalid(what, name, NameRule::EndsWithSlash))
        };
    }
    if name.ends_with('/') {
        return Err(invalid(what, name, NameRule::EndsWithSlash));
    }
    if let Some(i) = name
        .bytes()
        .position(|c| !(c.is_ascii_alphanumeric() || c == b'_' || c == b'/'))
    {
        return Err(invalid(what, name, NameRule::AbsoluteNameCharacter(i)));
    }
    if name.contains("//") {
        return Err(invalid(what, name, NameRule::DoubleSlash));
    }
    if name
        .split('/')
        .any(|t| t.as_bytes().first().is_some_and(u8::is_ascii_digit))
    {
        return Err(invalid(what, name, NameRule::TokenStartsWithDigit));
    }
    if name.len() > max_len {
        return Err(invalid(what, name, NameRule::TooLong(max_len)));
    }
    Ok(())
}

/// A namespace: absolute, `/` alone or tokens of letters, digits and `_` (not starting with a
/// digit) separated by single `/`, no trailing `/`, at most 245 characters
/// (rmw_validate_namespace).
pub fn validate_namespace(namespace: &str) -> Result<(), NameError> {
    validate_absolute(NameKind::Namespace, namespace, NAMESPACE_MAX_LENGTH, true)
}

/// A fully qualified (expanded) topic or service name: as a namespace but not `/` alone, at
/// most 247 characters (rmw_validate_full_topic_name).
pub fn validate_full_topic_name(name: &str) -> Result<(), NameError> {
    validate_absolute(NameKind::TopicName, name, TOPIC_NAME_MAX_LENGTH, false)
}

/// A topic or service name as written, before expansion (rcl_validate_topic_name): letters,
/// digits, `_`, `/`, a leading `~` (alone or followed by `/`), `{substitutions}`; no `//`, no
/// trailing `/`, no token starting with a digit.
pub fn validate_topic_name(name: &str) -> Result<(), NameError> {
    const WHAT: NameKind = NameKind::TopicName;
    if name.is_empty() {
        return Err(invalid(WHAT, name, NameRule::Empty));
    }
    if name.ends_with('/') {
        return Err(invalid(WHAT, name, NameRule::EndsWithSlash));
    }
    let bytes = name.as_bytes();
    let mut in_substitution = None;
    for (i, &c) in bytes.iter().enumerate() {
        match c {
            b'~' if i != 0 => return Err(invalid(WHAT, name, NameRule::TildeNotFirst)),
            b'~' if bytes.len() > 1 && bytes[1] != b'/' => {
                return Err(invalid(WHAT, name, NameRule::TildeWithoutSlash))
            }
            b'~' => {}
            b'{' if in_substitution.is_some() => {
                return Err(invalid(WHAT, name, NameRule::NestedBrace))
            }
            b'{' => in_substitution = Some(i),
            b'}' => match in_substitution.take() {
                None => return Err(invalid(WHAT, name, NameRule::CloseWithoutOpen)),
                Some(start) if start + 1 == i => {
                    return Err(invalid(WHAT, name, NameRule::EmptySubstitution))
                }
                Some(start) if bytes[start + 1].is_ascii_digit() => {
                    return Err(invalid(WHAT, name, NameRule::SubstitutionStartsWithDigit))
                }
                Some(_) => {}
            },
            b'/' if in_substitution.is_some() => {
                return Err(invalid(WHAT, name, NameRule::SlashInSubstitution))
            }
            c if c.is_ascii_alphanumeric() || c == b'_' || c == b'/' => {}
            _ => return Err(invalid(WHAT, name, NameRule::TopicNameCharacter(i))),
        }
    }
    if in_substitution.is_some() {
        return Err(invalid(WHAT, name, NameRule::OpenWithoutClose));
    }
    if name.contains("//") {
        return Err(invalid(WHAT, name, NameRule::DoubleSlash));
    }
    if name
        .split('/')
        .any(|t| t.as_bytes().first().is_some_and(u8::is_ascii_digit))
    {
        return Err(invalid(WHAT, name, NameRule::TokenStartsWithDigit));
    }
    Ok(())
}

/// Expands topic or service name `name` for node `node_name` in `namespace` (rcl_expand_topic_name):
/// `~` is the node's fully qualified name, `{node}` the node name, `{ns}`/`{namespace}` the
/// namespace; a relative name is put under the namespace. The result is validated as a full name.
///
/// With node `quarter_car` in `/`: `~/state` becomes `/quarter_car/state`, `state` becomes
/// `/state`; in `/car1`: `/car1/quarter_car/state` and `/car1/state`.
pub fn expand_name(name: &str, node_name: &str, namespace: &str) -> Result<String, NameError> {
    validate_topic_name(name)?;
    validate_node_name(node_name)?;
    validate_namespace(namespace)?;
    let fqn = if namespace == "/" {
        format!("/{node_name}")
    } else {
        format!("{namespace}/{node_name}")
    };
    let mut expanded = if let Some(rest) = name.strip_prefix('~') {
        format!("{fqn}{rest}")
    } else {
        name.to_owned()
    };
    while let Some(start) = expanded.find('{') {
        let Some(length) = expanded[start..].find('}') else {
            return Err(invalid(
                NameKind::TopicName,
                name,
                NameRule::OpenWithoutClose,
            ));
        };
        let end = start + length;
        let key = &expanded[start + 1..end];
        let replacement = match key {
            "node" => node_name.to_owned(),
            "ns" | "namespace" => namespace.to_owned(),
            _ => {
                return Err(invalid(
                    NameKind::TopicName,
                    name,
                    NameRule::UnknownSubstitution(key.to_owned()),
                ))
            }
        };
        expanded.replace_range(start..=end, &replacement);
    }
    let expanded = expanded.replace("//", "/");
    let absolute = if expanded.starts_with('/') {
        expanded
    } else if namespace == "/" {
        format!("/{expanded}")
    } else {
        format!("{namespace}/{expanded}")
    };
    validate_full_topic_name(&absolute)?;
    Ok(absolute)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn name_validation_follows_rmw() {
        assert!(validate_node_name("quarter_car").is_ok());
        assert!(validate_node_name("_x9").is_ok());
        for bad in ["", "9x", "a-b", "a/b", "a.b", &"x".repeat(256)] {
            assert!(validate_node_name(bad).is_err(), "{bad}");
        }
        for good in ["/", "/car1", "/a/b_c"] {
            assert!(validate_namespace(good).is_ok(), "{good}");
        }
        for bad in [
            "",
            "car1",
            "/car1/",
            "//",
            "/a//b",
            "/1a",
            "/a-b",
            &format!("/{}", "x".repeat(245)),
        ] {
            assert!(validate_namespace(bad).is_err(), "{bad}");
        }
        assert!(validate_full_topic_name("/").is_err());
        assert!(validate_full_topic_name("/quarter_car/state").is_ok());
        let err = validate_namespace("car1").unwrap_err().to_string();
        assert!(
            err.contains("invalid namespace \"car1\"") && err.contains("absolute"),
            "{err}"
        );
    }
}
