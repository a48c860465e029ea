//! ROS name validation and expansion, as rmw and rcl do them: node names, namespaces, topic
//! and service names as written (`~`, `{node}`, `{ns}` substitutions) and fully qualified.
//! Pure; used by [`super::ros_args`] (remap rules, resolution) and [`super::params_file`]
//! (the node names a parameter file's sections apply to), so neither imports the other.

/// An invalid node name, namespace or topic name, with the rule it breaks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid {what} {name:?}: {reason}")]
pub struct NameError {
    /// `node name`, `namespace` or `topic name`.
    pub what: &'static str,
    /// The name.
    pub name: String,
    /// The rule it breaks.
    pub reason: String,
}

/// The longest valid node name [characters] (rmw).
pub const NODE_NAME_MAX_LENGTH: usize = 255;
/// The longest valid fully qualified topic name [characters] (rmw: 255 less 8 for prefixes).
pub const TOPIC_NAME_MAX_LENGTH: usize = 247;
/// The longest valid namespace [characters] (rmw: the topic limit less 2).
pub const NAMESPACE_MAX_LENGTH: usize = TOPIC_NAME_MAX_LENGTH - 2;

fn invalid(what: &'static str, name: &str, reason: impl Into<String>) -> NameError {
    NameError {
        what,
        name: name.to_owned(),
        reason: reason.into(),
    }
}

/// A node name: non-empty, letters, digits and `_` only, not starting with a digit, at most
/// 255 characters (rmw_validate_node_name).
pub fn validate_node_name(name: &str) -> Result<(), NameError> {
    const WHAT: &str = "node name";
    if name.is_empty() {
        return Err(invalid(WHAT, name, "it must not be empty"));
    }
    if let Some(i) = name
        .bytes()
        .position(|c| !(c.is_ascii_alphanumeric() || c == b'_'))
    {
        return Err(invalid(
            WHAT,
            name,
            format!("character {i} is not a letter, digit or '_'"),
        ));
    }
    if name.as_bytes()[0].is_ascii_digit() {
        return Err(invalid(WHAT, name, "it must not start with a digit"));
    }
    if name.len() > NODE_NAME_MAX_LENGTH {
        return Err(invalid(
            WHAT,
            name,
            format!("it is longer than {NODE_NAME_MAX_LENGTH} characters"),
        ));
    }
    Ok(())
}

/// Checks the tokens of an absolute name (shared by namespaces and full topic names).
fn validate_absolute(
    what: &'static str,
    name: &str,
    max_len: usize,
    allow_root: bool,
) -> Result<(), NameError> {
    if name.is_empty() {
        return Err(invalid(what, name, "it must not be empty"));
    }
    if !name.starts_with('/') {
        return Err(invalid(what, name, "it must be absolute (start with '/')"));
    }
    if name == "/" {
        return if allow_root {
            Ok(())
        } else {
            Err(invalid(what, name, "it must not end with '/'"))
        };
    }
    if name.ends_with('/') {
        return Err(invalid(what, name, "it must not end with '/'"));
    }
    if let Some(i) = name
        .bytes()
        .position(|c| !(c.is_ascii_alphanumeric() || c == b'_' || c == b'/'))
    {
        return Err(invalid(
            what,
            name,
            format!("character {i} is not a letter, digit, '_' or '/'"),
        ));
    }
    if name.contains("//") {
        return Err(invalid(what, name, "it must not contain '//'"));
    }
    if name
        .split('/')
        .any(|t| t.as_bytes().first().is_some_and(u8::is_ascii_digit))
    {
        return Err(invalid(
            what,
            name,
            "a name token must not start with a digit",
        ));
    }
    if name.len() > max_len {
        return Err(invalid(
            what,
            name,
            format!("it is longer than {max_len} characters"),
        ));
    }
    Ok(())
}

/// A namespace: absolute, `/` alone or tokens of letters, digits and `_` (not starting with a
/// digit) separated by single `/`, no trailing `/`, at most 245 characters
/// (rmw_validate_namespace).
pub fn validate_namespace(namespace: &str) -> Result<(), NameError> {
    validate_absolute("namespace", namespace, NAMESPACE_MAX_LENGTH, true)
}

/// A fully qualified (expanded) topic or service name: as a namespace but not `/` alone, at
/// most 247 characters (rmw_validate_full_topic_name).
pub fn validate_full_topic_name(name: &str) -> Result<(), NameError> {
    validate_absolute("topic name", name, TOPIC_NAME_MAX_LENGTH, false)
}

/// A topic or service name as written, before expansion (rcl_validate_topic_name): letters,
/// digits, `_`, `/`, a leading `~` (alone or followed by `/`), `{substitutions}`; no `//`, no
/// trailing `/`, no token starting with a digit.
pub fn validate_topic_name(name: &str) -> Result<(), NameError> {
    const WHAT: &str = "topic name";
    if name.is_empty() {
        return Err(invalid(WHAT, name, "it must not be empty"));
    }
    if name.ends_with('/') {
        return Err(invalid(WHAT, name, "it must not end with '/'"));
    }
    let bytes = name.as_bytes();
    let mut in_substitution = None;
    for (i, &c) in bytes.iter().enumerate() {
        match c {
            b'~' if i != 0 => return Err(invalid(WHAT, name, "'~' may only come first")),
            b'~' if bytes.len() > 1 && bytes[1] != b'/' => {
                return Err(invalid(WHAT, name, "'~' must be followed by '/'"))
            }
            b'~' => {}
            b'{' if in_substitution.is_some() => return Err(invalid(WHAT, name, "nested '{'")),
            b'{' => in_substitution = Some(i),
            b'}' => match in_substitution.take() {
                None => return Err(invalid(WHAT, name, "'}' without '{'")),
                Some(start) if start + 1 == i => {
                    return Err(invalid(WHAT, name, "empty substitution {}"))
                }
                Some(start) if bytes[start + 1].is_ascii_digit() => {
                    return Err(invalid(
                        WHAT,
                        name,
                        "a substitution must not start with a digit",
                    ))
                }
                Some(_) => {}
            },
            b'/' if in_substitution.is_some() => {
                return Err(invalid(WHAT, name, "'/' inside a substitution"))
            }
            c if c.is_ascii_alphanumeric() || c == b'_' || c == b'/' => {}
            _ => {
                return Err(invalid(
                    WHAT,
                    name,
                    format!("character {i} is not allowed in a name"),
                ))
            }
        }
    }
    if in_substitution.is_some() {
        return Err(invalid(WHAT, name, "'{' without '}'"));
    }
    if name.contains("//") {
        return Err(invalid(WHAT, name, "it must not contain '//'"));
    }
    if name
        .split('/')
        .any(|t| t.as_bytes().first().is_some_and(u8::is_ascii_digit))
    {
        return Err(invalid(
            WHAT,
            name,
            "a name token must not start with a digit",
        ));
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
            return Err(invalid("topic name", name, "'{' without '}'"));
        };
        let end = start + length;
        let key = &expanded[start + 1..end];
        let replacement = match key {
            "node" => node_name.to_owned(),
            "ns" | "namespace" => namespace.to_owned(),
            _ => {
                return Err(invalid(
                    "topic name",
                    name,
                    format!("unknown substitution {{{key}}}"),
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
