//! What can go wrong reading parameters, each case with where it was written (the file and
//! line, or the `-p` argument) and what was found there.

use std::path::PathBuf;

use ros2_client::ParameterValue;

/// What can go wrong reading parameters. Each variant names where (`origin`: the file, or the
/// `-p` argument) and, where known, the line and the parameter.
#[derive(Debug, thiserror::Error)]
pub enum ParamsFileError {
    /// The file could not be read.
    #[error("cannot read parameter file {}: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid YAML.
    #[error("{origin}:{line}:{column}: not valid YAML: {}", .error.info())]
    Yaml {
        /// The file (or argument) the text came from.
        origin: String,
        /// The line (1-based).
        line: usize,
        /// The column (1-based).
        column: usize,
        /// The YAML parser's error (its text is written without its position, given above).
        error: saphyr_parser::ScanError,
    },
    /// Valid YAML, but not the structure of a ROS 2 parameter file.
    #[error("{origin}:{line}: {fault}")]
    Structure {
        /// The file (or argument).
        origin: String,
        /// The line (1-based).
        line: usize,
        /// What is wrong.
        fault: StructureFault,
    },
    /// A parameter's value cannot be a ROS parameter value.
    #[error("{origin}:{line}: parameter {parameter}: {fault}")]
    Value {
        /// The file (or argument).
        origin: String,
        /// The line (1-based).
        line: usize,
        /// The full parameter name (nested keys joined with '.').
        parameter: String,
        /// What is wrong.
        fault: ValueFault,
    },
}

/// How a file's YAML breaks the structure of a ROS 2 parameter file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StructureFault {
    /// The top level is not a mapping of node names.
    #[error("a parameter file must be a mapping from node names to `ros__parameters:`")]
    NotNodeMap,
    /// Collections nested deeper than the parser accepts.
    #[error("nesting is deeper than {max_depth} levels")]
    TooDeep {
        /// The deepest nesting accepted [levels].
        max_depth: usize,
    },
    /// The text ends before a collection closes.
    #[error("the YAML ends inside a collection")]
    EndsInsideCollection,
    /// An alias (`*name`), which rcl refuses too.
    #[error("aliases (*name) are not supported, as in rcl")]
    Alias,
    /// A YAML event a parameter file never holds where it came.
    #[error("unexpected YAML event {0:?}")]
    UnexpectedEvent(YamlEvent),
    /// An empty key.
    #[error("empty {0} key")]
    EmptyKey(Key),
    /// A collection as a key.
    #[error("a {0} key must be plain text, not a collection")]
    KeyNotText(Key),
    /// `ros__parameters` at the top level.
    #[error("`ros__parameters` has no node name above it")]
    NoNodeName,
    /// A node name (pattern) that is not a valid ROS name.
    #[error("invalid node name {pattern:?}: {reason}")]
    InvalidNodeName {
        /// The node name, nested keys joined with '/'.
        pattern: String,
        /// Why it is invalid.
        reason: crate::node::names::NameError,
    },
    /// `ros__parameters` holds something else than a mapping.
    #[error("`ros__parameters` must hold a mapping of parameter names to values")]
    ParametersNotMap,
    /// A node name holds a value instead of a mapping.
    #[error("node name {0:?} must hold a mapping with `ros__parameters:` (a value cannot come before `ros__parameters`)")]
    NodeNotMap(String),
}

/// A YAML event of the parser that never stands for a value, for
/// [`StructureFault::UnexpectedEvent`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YamlEvent {
    /// The parser's internal placeholder.
    Nothing,
    /// The start of the stream.
    StreamStart,
    /// The end of the stream.
    StreamEnd,
    /// The start of a document.
    DocumentStart,
    /// The end of a document (`...`).
    DocumentEnd,
    /// The end of a sequence.
    SequenceEnd,
    /// The end of a mapping.
    MappingEnd,
}

/// Which kind of key a [`StructureFault`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// A node name (or a namespace above one).
    NodeName,
    /// A parameter name (or a nested key of one).
    ParameterName,
}

impl std::fmt::Display for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Key::NodeName => "node name",
            Key::ParameterName => "parameter name",
        })
    }
}

/// Why a parameter's value in a file (or a `-p` argument) cannot be a ROS parameter value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValueFault {
    /// Set twice for one node in one file.
    #[error("set twice for node {node}, at lines {first_line} and {second_line} (a file sets each parameter once)")]
    SetTwice {
        /// The node name pattern, absolute.
        node: String,
        /// The line of the first setting.
        first_line: usize,
        /// The line of the second.
        second_line: usize,
    },
    /// No value at all.
    #[error("has no value")]
    NoValue,
    /// A `-p` value of several YAML documents.
    #[error("holds more than one YAML document")]
    SeveralDocuments,
    /// A mapping as a value.
    #[error("a value must be a scalar or a sequence, not a mapping")]
    Mapping,
    /// A sequence or mapping inside an array.
    #[error(
        "array elements must be scalars (nested sequences and mappings are not parameter values)"
    )]
    NestedElement,
    /// `[]`: no element to type it by.
    #[error("an empty array has no type (rcl rejects it too)")]
    EmptyArray,
    /// An array whose elements differ in type.
    #[error("array elements must all have one type: {first} first, then {then} {value:?}")]
    MixedArray {
        /// The first element's type.
        first: &'static str,
        /// The type of the first element of another type.
        then: &'static str,
        /// That element.
        value: ParameterValue,
    },
}

pub(super) fn structure(origin: &str, line: usize, fault: StructureFault) -> ParamsFileError {
    ParamsFileError::Structure {
        origin: origin.to_owned(),
        line,
        fault,
    }
}

pub(super) fn value_error(
    origin: &str,
    line: usize,
    parameter: &str,
    fault: ValueFault,
) -> ParamsFileError {
    ParamsFileError::Value {
        origin: origin.to_owned(),
        line,
        parameter: parameter.to_owned(),
        fault,
    }
}
