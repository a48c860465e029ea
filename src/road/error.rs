//! The one error type of the road module.

use super::params::*;
use crate::model::Shown;

/// A road setting an error names, as a value: each front end (ROS parameter, command-line
/// option) says it in its own words. [`RoadQuantity::name`] (also its `Display`) is the ROS
/// parameter name of INTERFACE.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RoadQuantity {
    /// Which road drives the model.
    Source,
    /// The amplitude of a sine, sweep or chirp [m].
    Amplitude,
    /// The frequency of a sine [Hz].
    Frequency,
    /// A sweep's frequencies [Hz].
    SweepFrequencies,
    /// A sweep's time at each frequency [s].
    SweepDwell,
    /// A chirp's start frequency [Hz].
    ChirpStartFrequency,
    /// A chirp's end frequency [Hz].
    ChirpEndFrequency,
    /// A chirp's duration [s].
    ChirpDuration,
    /// A chirp's sweep law.
    ChirpSweep,
    /// A step's height [m].
    StepHeight,
    /// A step's start [s].
    StepStart,
    /// A bump's height [m].
    BumpHeight,
    /// A bump's length [m].
    BumpLength,
    /// A bump's shape.
    BumpShape,
    /// When the bump starts [s].
    BumpStart,
    /// The speed over a bump or an ISO 8608 road [m/s].
    VehicleSpeed,
    /// The ISO 8608 roughness class.
    Iso8608Class,
    /// The seed of an ISO 8608 road.
    Seed,
    /// The `topic` road's buffer [samples].
    TopicCapacity,
    /// How far ahead of now a `topic` sample's stamp may be [s].
    TopicMaxLead,
}

impl RoadQuantity {
    /// The ROS parameter name.
    pub fn name(self) -> &'static str {
        match self {
            RoadQuantity::Source => ROAD_SOURCE,
            RoadQuantity::Amplitude => ROAD_AMPLITUDE,
            RoadQuantity::Frequency => ROAD_FREQUENCY,
            RoadQuantity::SweepFrequencies => ROAD_SWEEP_FREQUENCIES,
            RoadQuantity::SweepDwell => ROAD_SWEEP_DWELL,
            RoadQuantity::ChirpStartFrequency => ROAD_CHIRP_START_FREQUENCY,
            RoadQuantity::ChirpEndFrequency => ROAD_CHIRP_END_FREQUENCY,
            RoadQuantity::ChirpDuration => ROAD_CHIRP_DURATION,
            RoadQuantity::ChirpSweep => ROAD_CHIRP_SWEEP,
            RoadQuantity::StepHeight => ROAD_STEP_HEIGHT,
            RoadQuantity::StepStart => ROAD_STEP_START,
            RoadQuantity::BumpHeight => ROAD_BUMP_HEIGHT,
            RoadQuantity::BumpLength => ROAD_BUMP_LENGTH,
            RoadQuantity::BumpShape => ROAD_BUMP_SHAPE,
            RoadQuantity::BumpStart => ROAD_BUMP_START,
            RoadQuantity::VehicleSpeed => ROAD_VEHICLE_SPEED,
            RoadQuantity::Iso8608Class => ROAD_ISO8608_CLASS,
            RoadQuantity::Seed => ROAD_SEED,
            RoadQuantity::TopicCapacity => ROAD_TOPIC_CAPACITY,
            RoadQuantity::TopicMaxLead => ROAD_TOPIC_MAX_LEAD,
        }
    }
}

impl std::fmt::Display for RoadQuantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What can go wrong building a road. Every variant names the setting, as a [`RoadQuantity`],
/// and the rejected value; its text names the setting as a ROS parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RoadError {
    /// A numeric parameter broke its rule.
    #[error("road parameter {quantity} = {} is invalid: it {rule}", Shown(*.value))]
    InvalidValue {
        /// The setting.
        quantity: RoadQuantity,
        /// The rejected value.
        value: f64,
        /// The rule it broke, e.g. "must be finite and greater than 0".
        rule: &'static str,
    },
    /// An integer parameter broke its rule.
    #[error("road parameter {quantity} = {value} is invalid: it {rule}")]
    InvalidInteger {
        /// The setting.
        quantity: RoadQuantity,
        /// The rejected value.
        value: i64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// A text parameter is not one of the accepted words.
    #[error("road parameter {quantity} = {value:?} is invalid: expected one of {expected}")]
    InvalidChoice {
        /// The setting.
        quantity: RoadQuantity,
        /// The rejected value.
        value: String,
        /// The accepted values, comma separated.
        expected: &'static str,
    },
    /// A list parameter is empty where it needs at least one element.
    #[error("road parameter {quantity} is an empty list: it needs at least one element")]
    EmptyList {
        /// The setting.
        quantity: RoadQuantity,
    },
    /// An element of a list parameter broke its rule.
    #[error("road parameter {quantity}[{index}] = {} is invalid: it {rule}", Shown(*.value))]
    InvalidElement {
        /// The setting.
        quantity: RoadQuantity,
        /// The element's index.
        index: usize,
        /// The rejected value.
        value: f64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// A ROS parameter has the wrong type.
    #[error("road parameter {quantity} has the wrong type: expected {expected}, got {got}")]
    WrongType {
        /// The setting.
        quantity: RoadQuantity,
        /// The expected type, e.g. "double".
        expected: &'static str,
        /// The value given, as text (type and value).
        got: String,
    },
}

/// Checks that `value` is finite and > 0.
pub(crate) fn positive(quantity: RoadQuantity, value: f64) -> Result<f64, RoadError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(RoadError::InvalidValue {
            quantity,
            value,
            rule: "must be finite and greater than 0",
        })
    }
}

/// Checks that `value` is finite and >= 0.
pub(crate) fn non_negative(quantity: RoadQuantity, value: f64) -> Result<f64, RoadError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(RoadError::InvalidValue {
            quantity,
            value,
            rule: "must be finite and not negative",
        })
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(quantity: RoadQuantity, value: f64) -> Result<f64, RoadError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(RoadError::InvalidValue {
            quantity,
            value,
            rule: "must be finite",
        })
    }
}
