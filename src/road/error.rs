//! The one error type of the road module.

use crate::model::Shown;

/// What can go wrong building a road. Every variant names the parameter and the rejected value,
/// with the ROS parameter name where the road is configured from ROS parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RoadError {
    /// A numeric parameter broke its rule.
    #[error("road parameter {name} = {} is invalid: it {rule}", Shown(*.value))]
    InvalidValue {
        /// The parameter's name (the ROS parameter name, e.g. `road_amplitude`).
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The rule it broke, e.g. "must be finite and greater than 0".
        rule: &'static str,
    },
    /// An integer parameter broke its rule.
    #[error("road parameter {name} = {value} is invalid: it {rule}")]
    InvalidInteger {
        /// The parameter's name.
        name: &'static str,
        /// The rejected value.
        value: i64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// A text parameter is not one of the accepted words.
    #[error("road parameter {name} = {value:?} is invalid: expected one of {expected}")]
    InvalidChoice {
        /// The parameter's name.
        name: &'static str,
        /// The rejected value.
        value: String,
        /// The accepted values, comma separated.
        expected: &'static str,
    },
    /// A list parameter is empty where it needs at least one element.
    #[error("road parameter {name} is an empty list: it needs at least one element")]
    EmptyList {
        /// The parameter's name.
        name: &'static str,
    },
    /// An element of a list parameter broke its rule.
    #[error("road parameter {name}[{index}] = {} is invalid: it {rule}", Shown(*.value))]
    InvalidElement {
        /// The parameter's name.
        name: &'static str,
        /// The element's index.
        index: usize,
        /// The rejected value.
        value: f64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// A ROS parameter has the wrong type.
    #[error("road parameter {name} has the wrong type: expected {expected}, got {got}")]
    WrongType {
        /// The parameter's name.
        name: &'static str,
        /// The expected type, e.g. "double".
        expected: &'static str,
        /// The value given, as text (type and value).
        got: String,
    },
}

/// Checks that `value` is finite and > 0.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, RoadError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(RoadError::InvalidValue {
            name,
            value,
            rule: "must be finite and greater than 0",
        })
    }
}

/// Checks that `value` is finite and >= 0.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, RoadError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(RoadError::InvalidValue {
            name,
            value,
            rule: "must be finite and not negative",
        })
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, RoadError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(RoadError::InvalidValue {
            name,
            value,
            rule: "must be finite",
        })
    }
}
