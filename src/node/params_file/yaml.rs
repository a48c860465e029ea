//! The YAML of parameter files and `-p` values, read into a tree with each node's line, and
//! typed into ROS parameter values by rcl's rules (see [`super`]).

use ros2_client::ParameterValue;
use saphyr_parser::{Event, Parser, ScalarStyle, Span, Tag};

use super::error::{
    structure, value_error, ParamsFileError, StructureFault, ValueFault, YamlEvent,
};
use crate::node::rcl_scalar::typed_scalar;

/// Parses the YAML text of a single parameter value (the `value` of `-p name:=value`) by rcl's
/// rules (module docs); `parameter` and `origin` name it in errors.
pub fn parse_parameter_value(
    yaml: &str,
    parameter: &str,
    origin: &str,
) -> Result<ParameterValue, ParamsFileError> {
    let documents = parse_yaml(yaml, origin)?;
    match documents.as_slice() {
        [value] => typed_value(value, parameter, origin),
        [] => Err(value_error(origin, 1, parameter, ValueFault::NoValue)),
        [_, second, ..] => Err(value_error(
            origin,
            second.line(),
            parameter,
            ValueFault::SeveralDocuments,
        )),
    }
}

/// A parsed YAML node with its line (1-based).
#[derive(Debug)]
pub(super) enum Yaml {
    Scalar {
        text: String,
        style: ScalarStyle,
        tag: Option<Tag>,
        line: usize,
        /// 1-based.
        column: usize,
    },
    Seq {
        items: Vec<Yaml>,
        line: usize,
    },
    Map {
        entries: Vec<(Yaml, Yaml)>,
        line: usize,
    },
}

impl Yaml {
    pub(super) fn line(&self) -> usize {
        match self {
            Yaml::Scalar { line, .. } | Yaml::Seq { line, .. } | Yaml::Map { line, .. } => *line,
        }
    }
}

/// Deeper nesting than this is refused (it would only come from a hostile or broken file).
pub(super) const MAX_DEPTH: usize = 64;

pub(super) fn parse_yaml(text: &str, origin: &str) -> Result<Vec<Yaml>, ParamsFileError> {
    let mut parser = Parser::new_from_str(text);
    let mut next = move || -> Result<Option<(Event<'_>, Span)>, ParamsFileError> {
        match parser.next_event() {
            None => Ok(None),
            Some(Ok(ev)) => Ok(Some(ev)),
            Some(Err(e)) => Err(ParamsFileError::Yaml {
                origin: origin.to_owned(),
                line: e.marker().line(),
                column: e.marker().col() + 1,
                error: e,
            }),
        }
    };
    fn node<'a>(
        first: (Event<'a>, Span),
        next: &mut dyn FnMut() -> Result<Option<(Event<'a>, Span)>, ParamsFileError>,
        origin: &str,
        depth: usize,
    ) -> Result<Yaml, ParamsFileError> {
        let line = first.1.start.line();
        let unexpected = |event| structure(origin, line, StructureFault::UnexpectedEvent(event));
        if depth > MAX_DEPTH {
            return Err(structure(
                origin,
                line,
                StructureFault::TooDeep {
                    max_depth: MAX_DEPTH,
                },
            ));
        }
        let pull = |next: &mut dyn FnMut()
            -> Result<Option<(Event<'a>, Span)>, ParamsFileError>| {
            next()?.ok_or_else(|| structure(origin, line, StructureFault::EndsInsideCollection))
        };
        match first.0 {
            Event::Scalar(text, style, _, tag) => Ok(Yaml::Scalar {
                text: text.into_owned(),
                style,
                tag: tag.map(|t| t.into_owned()),
                line,
                column: first.1.start.col() + 1,
            }),
            Event::SequenceStart(..) => {
                let mut items = Vec::new();
                loop {
                    let ev = pull(next)?;
                    if matches!(ev.0, Event::SequenceEnd) {
                        return Ok(Yaml::Seq { items, line });
                    }
                    items.push(node(ev, next, origin, depth + 1)?);
                }
            }
            Event::MappingStart(..) => {
                let mut entries = Vec::new();
                loop {
                    let ev = pull(next)?;
                    if matches!(ev.0, Event::MappingEnd) {
                        return Ok(Yaml::Map { entries, line });
                    }
                    let key = node(ev, next, origin, depth + 1)?;
                    let ev = pull(next)?;
                    let value = node(ev, next, origin, depth + 1)?;
                    entries.push((key, value));
                }
            }
            Event::Alias(_) => Err(structure(origin, line, StructureFault::Alias)),
            Event::Nothing => Err(unexpected(YamlEvent::Nothing)),
            Event::StreamStart => Err(unexpected(YamlEvent::StreamStart)),
            Event::StreamEnd => Err(unexpected(YamlEvent::StreamEnd)),
            Event::DocumentStart(_) => Err(unexpected(YamlEvent::DocumentStart)),
            Event::DocumentEnd => Err(unexpected(YamlEvent::DocumentEnd)),
            Event::SequenceEnd => Err(unexpected(YamlEvent::SequenceEnd)),
            Event::MappingEnd => Err(unexpected(YamlEvent::MappingEnd)),
        }
    }
    let mut documents = Vec::new();
    while let Some(ev) = next()? {
        match ev.0 {
            Event::StreamStart | Event::StreamEnd | Event::DocumentEnd | Event::Nothing => {}
            Event::DocumentStart(_) => {
                if let Some(ev) = next()? {
                    if matches!(ev.0, Event::DocumentEnd) {
                        continue;
                    }
                    documents.push(node(ev, &mut next, origin, 0)?);
                }
            }
            _ => documents.push(node(ev, &mut next, origin, 0)?),
        }
    }
    Ok(documents)
}

pub(super) fn typed_value(
    value: &Yaml,
    parameter: &str,
    origin: &str,
) -> Result<ParameterValue, ParamsFileError> {
    match value {
        Yaml::Scalar {
            text,
            style,
            tag,
            line,
            ..
        } => {
            if *style == ScalarStyle::Plain && text.is_empty() {
                return Err(value_error(origin, *line, parameter, ValueFault::NoValue));
            }
            Ok(typed_scalar(text, *style, tag.as_ref()))
        }
        Yaml::Seq { items, line } => typed_array(items, *line, parameter, origin),
        Yaml::Map { line, .. } => Err(value_error(origin, *line, parameter, ValueFault::Mapping)),
    }
}

fn typed_array(
    items: &[Yaml],
    line: usize,
    parameter: &str,
    origin: &str,
) -> Result<ParameterValue, ParamsFileError> {
    let mut typed = Vec::with_capacity(items.len());
    for item in items {
        match item {
            Yaml::Scalar { .. } => typed.push((typed_value(item, parameter, origin)?, item.line())),
            other => {
                return Err(value_error(
                    origin,
                    other.line(),
                    parameter,
                    ValueFault::NestedElement,
                ))
            }
        }
    }
    let Some((first, _)) = typed.first() else {
        return Err(value_error(origin, line, parameter, ValueFault::EmptyArray));
    };
    let kind = type_name(first);
    if let Some((other, other_line)) = typed.iter().find(|(v, _)| type_name(v) != kind) {
        return Err(value_error(
            origin,
            *other_line,
            parameter,
            ValueFault::MixedArray {
                first: kind,
                then: type_name(other),
                value: other.clone(),
            },
        ));
    }
    // Every element has the first's type (checked above): each keeps its value.
    fn all<T>(
        typed: Vec<(ParameterValue, usize)>,
        f: impl Fn(ParameterValue) -> Option<T>,
    ) -> Vec<T> {
        typed.into_iter().filter_map(|(v, _)| f(v)).collect()
    }
    Ok(match first {
        ParameterValue::Boolean(_) => ParameterValue::BooleanArray(all(typed, |v| {
            Some(matches!(v, ParameterValue::Boolean(true)))
        })),
        ParameterValue::Integer(_) => ParameterValue::IntegerArray(all(typed, |v| match v {
            ParameterValue::Integer(i) => Some(i),
            _ => None,
        })),
        ParameterValue::Double(_) => ParameterValue::DoubleArray(all(typed, |v| match v {
            ParameterValue::Double(d) => Some(d),
            _ => None,
        })),
        _ => ParameterValue::StringArray(all(typed, |v| match v {
            ParameterValue::String(s) => Some(s),
            _ => None,
        })),
    })
}

fn type_name(value: &ParameterValue) -> &'static str {
    match value {
        ParameterValue::Boolean(_) => "bool",
        ParameterValue::Integer(_) => "integer",
        ParameterValue::Double(_) => "double",
        _ => "string",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(text: &str) -> ParameterValue {
        parse_parameter_value(text, "p", "test").unwrap()
    }

    #[test]
    fn scalars_are_typed_as_rcl_types_them() {
        use ParameterValue::*;
        assert_eq!(value("20000"), Integer(20000));
        assert_eq!(value("-7"), Integer(-7));
        assert_eq!(value("+7"), Integer(7));
        assert_eq!(value("0x1F"), Integer(31));
        assert_eq!(value("010"), Integer(8));
        assert_eq!(value("9223372036854775807"), Integer(i64::MAX));
        assert_eq!(value("-9223372036854775808"), Integer(i64::MIN));
        assert_eq!(value("9223372036854775808"), Double(9223372036854775808.0));
        assert_eq!(value("08"), Double(8.0));
        assert_eq!(value("20000.0"), Double(20000.0));
        assert_eq!(value("1e-3"), Double(0.001));
        assert_eq!(value(".5"), Double(0.5));
        assert_eq!(value(".inf"), Double(f64::INFINITY));
        assert_eq!(value("-.Inf"), Double(f64::NEG_INFINITY));
        assert!(matches!(value(".nan"), Double(d) if d.is_nan()));
        assert!(matches!(value("nan"), Double(d) if d.is_nan()));
        assert_eq!(value("1e999"), String("1e999".into()));
        assert_eq!(value("true"), Boolean(true));
        assert_eq!(value("On"), Boolean(true));
        assert_eq!(value("y"), Boolean(true));
        assert_eq!(value("FALSE"), Boolean(false));
        assert_eq!(value("no"), Boolean(false));
        assert_eq!(value("tRUE"), String("tRUE".into()));
        assert_eq!(value("'20000'"), String("20000".into()));
        assert_eq!(value("\"true\""), String("true".into()));
        assert_eq!(value("!!str 5"), String("5".into()));
        assert_eq!(value("sine"), String("sine".into()));
        assert_eq!(value("/car1/state"), String("/car1/state".into()));
        assert_eq!(value("~"), String("~".into()));
        assert_eq!(value("a b # comment"), String("a b".into()));
    }

    #[test]
    fn sequences_are_arrays_of_one_type() {
        use ParameterValue::*;
        assert_eq!(value("[1, 2]"), IntegerArray(vec![1, 2]));
        assert_eq!(value("[1.0, 2.5]"), DoubleArray(vec![1.0, 2.5]));
        assert_eq!(value("[true, off]"), BooleanArray(vec![true, false]));
        assert_eq!(
            value("[a, 'b', \"1\"]"),
            StringArray(vec!["a".into(), "b".into(), "1".into()])
        );
        let err = parse_parameter_value("[1, 2.5]", "gains", "-p gains:=[1, 2.5]")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("parameter gains") && err.contains("integer first, then double"),
            "{err}"
        );
        let err = parse_parameter_value("[]", "gains", "arg")
            .unwrap_err()
            .to_string();
        assert!(err.contains("empty array"), "{err}");
        let err = parse_parameter_value("[[1]]", "gains", "arg")
            .unwrap_err()
            .to_string();
        assert!(err.contains("must be scalars"), "{err}");
        let err = parse_parameter_value("{a: 1}", "m", "arg")
            .unwrap_err()
            .to_string();
        assert!(err.contains("not a mapping"), "{err}");
        let err = parse_parameter_value("", "m", "arg")
            .unwrap_err()
            .to_string();
        assert!(err.contains("parameter m: has no value"), "{err}");
        let err = parse_parameter_value("[1, 2", "m", "arg")
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("arg:") && err.contains("not valid YAML"),
            "{err}"
        );
    }
}
