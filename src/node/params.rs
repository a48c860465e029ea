//! The node's ROS 2 parameters: their declared types, descriptions and validation, and the
//! change sets they produce. Pure logic (no DDS): the service handlers in
//! [`super::services`] and the `suspension_params` subscription call it, and send what it
//! accepts to the real-time loop.
//!
//! Rules (INTERFACE.md):
//! - the five physical parameters are doubles; an integer value is accepted when it converts
//!   to a double exactly (`-p suspension_stiffness:=20000` parses as an integer in ROS 2);
//! - a rejected update answers `successful = false` with a reason naming the parameter and the
//!   value, and changes nothing; a set atomically changes all or nothing;
//! - unknown names and wrong types are rejected, never declared on the fly.

use std::collections::BTreeMap;

use ros2_client::parameters::{raw, ParameterValue};

use crate::model::{
    damper_mode, ModelError, Params, Shown, SuspensionMode, DAMPER_PARAMETERS, PARAM_NAMES,
};
use crate::param_value::road_setting;
use crate::road::{RoadError, RoadParameterDefault, RoadSource, ROAD_PARAMETERS};

/// The five physical parameters as updates, from the five numbers in [`PARAM_NAMES`] order (a
/// `suspension_params` message, a replayed set, a replay's start-up parameters).
pub(crate) fn physical_updates(values: [f64; 5]) -> Vec<(String, ParameterValue)> {
    PARAM_NAMES
        .iter()
        .zip(values)
        .map(|(n, v)| (n.to_string(), ParameterValue::Double(v)))
        .collect()
}

pub use crate::road::params::{ROAD_SOURCE, ROAD_TOPIC_MAX_LEAD};

/// The built-in clock switch.
pub const USE_SIM_TIME: &str = "use_sim_time";

pub use crate::model::{
    is_damper_parameter, COMMAND_TIMEOUT, COMMAND_TIMEOUT_DEFAULT_S, SUSPENSION_MODE,
};

/// A road parameter's default as a ROS parameter value.
fn parameter_value(default: RoadParameterDefault) -> ParameterValue {
    match default {
        RoadParameterDefault::Double(v) => ParameterValue::Double(v),
        RoadParameterDefault::Integer(v) => ParameterValue::Integer(v),
        RoadParameterDefault::String(v) => ParameterValue::String(v.to_owned()),
        RoadParameterDefault::DoubleArray(v) => ParameterValue::DoubleArray(v.to_vec()),
    }
}

/// The plausible range of each numeric parameter, [low, high] in its unit: refused outside it
/// with the range in the message, after the model's and the road's own rules (so a negative
/// mass keeps its message). Wide enough for any car, rig or test bench; narrow enough that
/// every accepted set integrates to finite states at every step the node takes (a test steps
/// the corners), far from overflow. docs/ros2.md lists them.
pub const PLAUSIBLE_RANGES: [(&str, f64, f64, &str); 12] = [
    ("sprung_mass", 1.0, 1e5, "kg"),
    ("unsprung_mass", 0.1, 1e4, "kg"),
    ("suspension_stiffness", 1.0, 1e8, "N/m"),
    ("suspension_damping", 0.0, 1e6, "N s/m"),
    ("tire_stiffness", 100.0, 1e9, "N/m"),
    ("min_damping", 0.0, 1e7, "N s/m"),
    ("max_damping", 0.0, 1e7, "N s/m"),
    ("sky_damping", 0.0, 1e7, "N s/m"),
    ("ground_damping", 0.0, 1e7, "N s/m"),
    ("road_amplitude", 0.0, ROAD_DISPLACEMENT_LIMIT_M, "m"),
    (
        "road_step_height",
        -ROAD_DISPLACEMENT_LIMIT_M,
        ROAD_DISPLACEMENT_LIMIT_M,
        "m",
    ),
    (
        "road_bump_height",
        -ROAD_DISPLACEMENT_LIMIT_M,
        ROAD_DISPLACEMENT_LIMIT_M,
        "m",
    ),
];

/// The largest road displacement the node takes, from a road parameter or a `road_profile`
/// sample [m].
pub const ROAD_DISPLACEMENT_LIMIT_M: f64 = 10.0;

/// Why a parameter update was refused. Each case names the parameter (its declared name, the
/// ROS parameter of INTERFACE.md) and the value refused; the text is the reason a ROS client
/// gets back, and a start-up refusal prefixes where the value was written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// A physical or damper parameter broke the model's rule (or the set failed the caller's
    /// check, e.g. an unstable step).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A road parameter broke the road's rule.
    #[error(transparent)]
    Road(#[from] RoadError),
    /// A number outside its [`PLAUSIBLE_RANGES`] entry.
    #[error("parameter {name} = {} is out of range: it must be in [{}, {}] {unit}", Shown(*.value), Shown(*.low), Shown(*.high))]
    OutOfRange {
        /// The parameter.
        name: &'static str,
        /// The refused value.
        value: f64,
        /// The range's low end.
        low: f64,
        /// The range's high end.
        high: f64,
        /// The range's unit.
        unit: &'static str,
    },
    /// `suspension_mode` is not one of the modes.
    #[error("parameter {SUSPENSION_MODE} = {} is invalid: it must be passive, skyhook, groundhook, active, semi_active or damper_in_loop", show(.value))]
    UnknownMode {
        /// The refused value.
        value: ParameterValue,
    },
    /// A name this node does not declare.
    #[error("unknown parameter {name} = {}{}", show(.value), Nearest(*.nearest, *.declared))]
    Unknown {
        /// The name given.
        name: String,
        /// The value given.
        value: ParameterValue,
        /// The nearest declared name and whether it is a near miss (a typo: at most two edits).
        nearest: Option<(&'static str, bool)>,
        /// How many parameters the node declares.
        declared: usize,
    },
    /// A read-only parameter set after start-up.
    #[error("parameter {name} = {} is read-only: set it at start-up", show(.value))]
    ReadOnly {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: ParameterValue,
    },
    /// An integer for a double (or an element of a double array) that no double holds exactly.
    #[error("parameter {name}{} = {value} (integer) is invalid: it has no exact double", Index(*.index))]
    NoExactDouble {
        /// The parameter.
        name: &'static str,
        /// The array element, when the value is an array.
        index: Option<usize>,
        /// The integer given.
        value: i64,
    },
    /// A value of another type than the declared one.
    #[error("parameter {name} = {} has the wrong type: it must be {expected}", show(.value))]
    WrongType {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: ParameterValue,
        /// The declared type, as a reason says it ("a double (or an integer)").
        expected: &'static str,
    },
    /// `min_damping` set alone above `max_damping`.
    #[error("parameter min_damping = {} is invalid: it must be at most max_damping = {}", Shown(*.min_n_s_per_m), Shown(*.max_n_s_per_m))]
    MinAboveMax {
        /// The refused `min_damping` [N s/m].
        min_n_s_per_m: f64,
        /// The `max_damping` it exceeds [N s/m].
        max_n_s_per_m: f64,
    },
    /// `command_timeout` not a finite positive number.
    #[error("parameter {COMMAND_TIMEOUT} = {} is invalid: it must be finite and greater than 0", show(.value))]
    InvalidTimeout {
        /// The refused value.
        value: ParameterValue,
    },
}

/// The tail of an unknown-name reason: the nearest declared name, as a question for a near miss.
struct Nearest(Option<(&'static str, bool)>, usize);

impl std::fmt::Display for Nearest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Nearest(Some((near, true)), _) => write!(f, ": did you mean {near}?"),
            Nearest(Some((near, false)), declared) => write!(
                f,
                ": the nearest of this node's {declared} parameters is {near}"
            ),
            Nearest(None, _) => Ok(()),
        }
    }
}

/// An array element's index as a reason writes it after the name (`[2]`), or nothing.
struct Index(Option<usize>);

impl std::fmt::Display for Index {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(k) => write!(f, "[{k}]"),
            None => Ok(()),
        }
    }
}

/// The value of `name` refused when outside its [`PLAUSIBLE_RANGES`] entry.
fn check_plausible(name: &str, value: f64) -> Result<(), ParamError> {
    match PLAUSIBLE_RANGES.iter().find(|(n, ..)| *n == name) {
        Some(&(name, low, high, unit)) if !(low..=high).contains(&value) => {
            Err(ParamError::OutOfRange {
                name,
                value,
                low,
                high,
                unit,
            })
        }
        _ => Ok(()),
    }
}

/// The declared kind of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Double,
    Integer,
    Str,
    Bool,
    DoubleArray,
}

#[derive(Debug, Clone)]
struct Decl {
    name: &'static str,
    kind: Kind,
    description: String,
    read_only: bool,
    default: ParameterValue,
}

const PHYSICAL_DESCRIPTIONS: [&str; 5] = [
    "m2, sprung mass [kg]; > 0",
    "m1, unsprung mass [kg]; > 0",
    "Ks, suspension stiffness [N/m]; > 0",
    "C, suspension damping [N s/m]; >= 0",
    "Kw, tyre stiffness [N/m]; > 0",
];

fn decls() -> Vec<Decl> {
    let p = Params::paper_base_case().to_array();
    let mut out: Vec<Decl> = PARAM_NAMES
        .iter()
        .zip(p)
        .zip(PHYSICAL_DESCRIPTIONS)
        .map(|((name, v), d)| Decl {
            name,
            kind: Kind::Double,
            description: d.to_string(),
            read_only: false,
            default: ParameterValue::Double(v),
        })
        .collect();
    for r in ROAD_PARAMETERS {
        let kind = match r.default {
            RoadParameterDefault::Double(_) => Kind::Double,
            RoadParameterDefault::Integer(_) => Kind::Integer,
            RoadParameterDefault::String(_) => Kind::Str,
            RoadParameterDefault::DoubleArray(_) => Kind::DoubleArray,
        };
        out.push(Decl {
            name: r.name,
            kind,
            description: r.description.to_string(),
            read_only: false,
            default: parameter_value(r.default),
        });
    }
    out.push(Decl {
        name: SUSPENSION_MODE,
        kind: Kind::Str,
        description: "damper: passive (constant suspension_damping), skyhook or groundhook (a controllable damper between min_damping and max_damping, stepped by RK4; suspension_damping unused), or closed through ~/actuator_command: active (C plus the command's force), semi_active (the command's damping clipped to [min_damping, max_damping]) or damper_in_loop (the command's force as the whole damper force); switching keeps the state".into(),
        read_only: false,
        default: ParameterValue::String("passive".into()),
    });
    for (name, v, d) in DAMPER_PARAMETERS {
        out.push(Decl {
            name,
            kind: Kind::Double,
            description: d.to_string(),
            read_only: false,
            default: ParameterValue::Double(v),
        });
    }
    out.push(Decl {
        name: COMMAND_TIMEOUT,
        kind: Kind::Double,
        description: "age [s] (ROS time, from the command's stamp) beyond which the latest actuator command is stale: the closed loop falls back to the passive car (force 0, or the damper suspension_damping); > 0; never stale under --clock lock-step".into(),
        read_only: false,
        default: ParameterValue::Double(COMMAND_TIMEOUT_DEFAULT_S),
    });
    out.push(Decl {
        name: USE_SIM_TIME,
        kind: Kind::Bool,
        description: "stamp and step by /clock instead of the wall clock (switchable at run time, the step count goes on; refused under --clock lock-step and fast)".into(),
        read_only: false,
        default: ParameterValue::Boolean(false),
    });
    out
}

/// A value as a person reads it in a reason.
pub fn show(v: &ParameterValue) -> String {
    match v {
        ParameterValue::NotSet => "not set".into(),
        ParameterValue::Boolean(b) => format!("{b} (bool)"),
        ParameterValue::Integer(i) => format!("{i} (integer)"),
        ParameterValue::Double(d) => format!("{} (double)", Shown(*d)),
        ParameterValue::String(s) => format!("{s:?} (string)"),
        ParameterValue::DoubleArray(a) => format!("{a:?} (double array)"),
        ParameterValue::IntegerArray(a) => format!("{a:?} (integer array)"),
        other => format!("{other:?}"),
    }
}

/// An integer as a double, when it converts exactly.
fn exact_double(i: i64) -> Option<f64> {
    let d = i as f64;
    // i64 -> f64 -> i128 round trip: exact iff at most 53 significant bits (i64::MAX rounds up
    // to 2^63, which the round trip shows).
    (d as i128 == i as i128).then_some(d)
}

/// What an accepted change set does.
#[derive(Debug, Clone, Default)]
pub struct Change {
    /// New physical parameters, when any of the five changed.
    pub params: Option<Params>,
    /// New damper mode, when `suspension_mode` or a damper parameter changed.
    pub mode: Option<SuspensionMode>,
    /// New road, when a road parameter changed.
    pub road: Option<RoadSource>,
    /// New `command_timeout` [s], when it changed.
    pub command_timeout_s: Option<f64>,
    /// The parameters as stored after the change (for `/parameter_events`).
    pub changed: Vec<(String, ParameterValue)>,
}

/// The parameter values of a running node.
#[derive(Debug, Clone)]
pub struct ParamStore {
    decls: Vec<Decl>,
    values: BTreeMap<&'static str, ParameterValue>,
}

impl ParamStore {
    /// The defaults: the paper's base case, the road table's defaults (a 0.02 m 1 Hz sine),
    /// wall time.
    pub fn new() -> Self {
        let decls = decls();
        let values = decls.iter().map(|d| (d.name, d.default.clone())).collect();
        Self { decls, values }
    }

    fn decl(&self, name: &str) -> Option<&Decl> {
        self.decls.iter().find(|d| d.name == name)
    }

    /// The value of `name`, if declared.
    pub fn get(&self, name: &str) -> Option<&ParameterValue> {
        self.values.get(name)
    }

    /// All names, sorted.
    pub fn names(&self) -> Vec<String> {
        self.values.keys().map(|k| k.to_string()).collect()
    }

    /// The physical parameters now.
    pub fn physical(&self) -> Params {
        Self::physical_of(&self.values).expect("the store holds only valid sets")
    }

    fn physical_of(values: &BTreeMap<&'static str, ParameterValue>) -> Result<Params, ModelError> {
        let mut a = [0.0; 5];
        for (i, name) in PARAM_NAMES.iter().enumerate() {
            a[i] = match values.get(name) {
                Some(ParameterValue::Double(d)) => *d,
                _ => f64::NAN,
            };
        }
        Params::from_array(a)
    }

    /// The damper mode now.
    pub fn suspension_mode(&self) -> SuspensionMode {
        Self::mode_of(&self.values).expect("the store holds only valid modes")
    }

    /// The mode the values select. Every damper value is checked, whatever the mode, so a
    /// later switch finds valid values.
    fn mode_of(
        values: &BTreeMap<&'static str, ParameterValue>,
    ) -> Result<SuspensionMode, ParamError> {
        let word = match values.get(SUSPENSION_MODE) {
            Some(ParameterValue::String(s)) => s.as_str(),
            _ => "",
        };
        let double = |name: &str| match values.get(name) {
            Some(ParameterValue::Double(d)) => Some(*d),
            _ => Some(f64::NAN),
        };
        damper_mode(word, double)?.ok_or_else(|| ParamError::UnknownMode {
            value: values
                .get(SUSPENSION_MODE)
                .cloned()
                .unwrap_or(ParameterValue::NotSet),
        })
    }

    /// The road now.
    pub fn road(&self) -> RoadSource {
        Self::road_of(&self.values).expect("the store holds only valid roads")
    }

    fn road_of(values: &BTreeMap<&'static str, ParameterValue>) -> Result<RoadSource, RoadError> {
        RoadSource::from_parameters(|name| values.get(name).and_then(road_setting))
    }

    /// `command_timeout` [s].
    pub fn command_timeout_s(&self) -> f64 {
        self.double(COMMAND_TIMEOUT)
    }

    /// Whether `use_sim_time` is set.
    pub fn use_sim_time(&self) -> bool {
        matches!(
            self.values.get(USE_SIM_TIME),
            Some(ParameterValue::Boolean(true))
        )
    }

    /// A double parameter's value (NaN when it is not a double).
    pub fn double(&self, name: &str) -> f64 {
        match self.values.get(name) {
            Some(ParameterValue::Double(d)) => *d,
            _ => f64::NAN,
        }
    }

    /// Checks one value against its declaration; returns it as stored (integers for doubles
    /// become doubles).
    fn typed(
        &self,
        name: &str,
        value: &ParameterValue,
        at_startup: bool,
    ) -> Result<(&'static str, ParameterValue), ParamError> {
        let d = self.decl(name).ok_or_else(|| {
            // The nearest name, once: a near miss (a typo) as a question. Never the list of
            // every name (a file of 20 k unknown keys printed it 20 k times: 12 MB).
            let nearest = self
                .decls
                .iter()
                .map(|d| (strsim::damerau_levenshtein(name, d.name), d.name))
                .min()
                .map(|(distance, near)| (near, distance <= 2));
            ParamError::Unknown {
                name: name.to_owned(),
                value: value.clone(),
                nearest,
                declared: self.decls.len(),
            }
        })?;
        let name = d.name;
        if d.read_only && !at_startup {
            return Err(ParamError::ReadOnly {
                name,
                value: value.clone(),
            });
        }
        let stored = match (d.kind, value) {
            (Kind::Double, ParameterValue::Double(v)) => ParameterValue::Double(*v),
            (Kind::Double, ParameterValue::Integer(i)) => match exact_double(*i) {
                Some(v) => ParameterValue::Double(v),
                None => {
                    return Err(ParamError::NoExactDouble {
                        name,
                        index: None,
                        value: *i,
                    })
                }
            },
            (Kind::Integer, ParameterValue::Integer(i)) => ParameterValue::Integer(*i),
            (Kind::Str, ParameterValue::String(s)) => ParameterValue::String(s.clone()),
            (Kind::Bool, ParameterValue::Boolean(b)) => ParameterValue::Boolean(*b),
            (Kind::DoubleArray, ParameterValue::DoubleArray(a)) => {
                ParameterValue::DoubleArray(a.clone())
            }
            (Kind::DoubleArray, ParameterValue::IntegerArray(a)) => {
                let mut out = Vec::with_capacity(a.len());
                for (k, i) in a.iter().enumerate() {
                    out.push(exact_double(*i).ok_or(ParamError::NoExactDouble {
                        name,
                        index: Some(k),
                        value: *i,
                    })?);
                }
                ParameterValue::DoubleArray(out)
            }
            (kind, other) => {
                let expected = match kind {
                    Kind::Double => "a double (or an integer)",
                    Kind::Integer => "an integer",
                    Kind::Str => "a string",
                    Kind::Bool => "a bool",
                    Kind::DoubleArray => "a double array",
                };
                return Err(ParamError::WrongType {
                    name,
                    value: other.clone(),
                    expected,
                });
            }
        };
        Ok((d.name, stored))
    }

    /// Validates a whole set of updates together (all or nothing) and, when `check` accepts the
    /// resulting physical parameters with the resulting damper mode, returns the change without
    /// applying it.
    pub fn prepare(
        &self,
        updates: &[(String, ParameterValue)],
        at_startup: bool,
        check: &dyn Fn(&Params, &SuspensionMode) -> Result<(), ModelError>,
    ) -> Result<Change, ParamError> {
        let mut values = self.values.clone();
        let mut touched_physical = false;
        let mut touched_mode = false;
        let mut touched_road = false;
        let mut changed: Vec<(String, ParameterValue)> = Vec::new();
        for (name, value) in updates {
            let (name, stored) = self.typed(name, value, at_startup)?;
            touched_physical |= PARAM_NAMES.contains(&name);
            touched_mode |= is_damper_parameter(name);
            touched_road |= name.starts_with("road_");
            values.insert(name, stored.clone());
            changed.retain(|(n, _)| n != name);
            changed.push((name.to_string(), stored));
        }
        let (mut params, mut mode) = (None, None);
        if touched_physical || touched_mode {
            let p = Self::physical_of(&values)?;
            // Set alone above max_damping, min_damping is the one that is wrong.
            let updated = |n: &str| changed.iter().any(|(c, _)| c == n);
            if let (
                true,
                false,
                Some(ParameterValue::Double(min)),
                Some(ParameterValue::Double(max)),
            ) = (
                updated("min_damping"),
                updated("max_damping"),
                values.get("min_damping"),
                values.get("max_damping"),
            ) {
                if min > max {
                    return Err(ParamError::MinAboveMax {
                        min_n_s_per_m: *min,
                        max_n_s_per_m: *max,
                    });
                }
            }
            let m = Self::mode_of(&values)?;
            for (name, value) in &changed {
                if let ParameterValue::Double(v) = value {
                    check_plausible(name, *v)?;
                }
            }
            check(&p, &m)?;
            params = touched_physical.then_some(p);
            mode = touched_mode.then_some(m);
        }
        let road = if touched_road {
            let road = Self::road_of(&values)?;
            for (name, value) in &changed {
                if let ParameterValue::Double(v) = value {
                    check_plausible(name, *v)?;
                }
            }
            Some(road)
        } else {
            None
        };
        let command_timeout_s = match changed.iter().find(|(n, _)| n == COMMAND_TIMEOUT) {
            Some((_, ParameterValue::Double(t))) if t.is_finite() && *t > 0.0 => Some(*t),
            Some((_, v)) => return Err(ParamError::InvalidTimeout { value: v.clone() }),
            None => None,
        };
        Ok(Change {
            params,
            mode,
            road,
            command_timeout_s,
            changed,
        })
    }

    /// Stores an accepted change.
    pub fn commit(&mut self, change: &Change) {
        for (name, value) in &change.changed {
            if let Some(d) = self.decls.iter().find(|d| d.name == name) {
                self.values.insert(d.name, value.clone());
            }
        }
    }

    /// The descriptor of `name` (`NOT_SET` type for an unknown name).
    pub fn describe(&self, name: &str) -> raw::ParameterDescriptor {
        let (kind, description, read_only) = match self.decl(name) {
            Some(d) => (
                match d.kind {
                    Kind::Double => raw::ParameterType::DOUBLE,
                    Kind::Integer => raw::ParameterType::INTEGER,
                    Kind::Str => raw::ParameterType::STRING,
                    Kind::Bool => raw::ParameterType::BOOL,
                    Kind::DoubleArray => raw::ParameterType::DOUBLE_ARRAY,
                },
                d.description.clone(),
                d.read_only,
            ),
            None => (raw::ParameterType::NOT_SET, String::new(), false),
        };
        raw::ParameterDescriptor {
            name: name.to_string(),
            r#type: kind,
            description,
            additional_constraints: String::new(),
            read_only,
            dynamic_typing: false,
            floating_point_range: vec![],
            integer_range: vec![],
        }
    }

    /// The type code of `name` (`NOT_SET` when unknown).
    pub fn type_code(&self, name: &str) -> u8 {
        self.get(name)
            .map(ParameterValue::to_parameter_type_raw)
            .unwrap_or(raw::ParameterType::NOT_SET)
    }
}

impl Default for ParamStore {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(_: &Params, _: &SuspensionMode) -> Result<(), ModelError> {
        Ok(())
    }

    /// Sets one value; a refusal as the reason a ROS client reads.
    fn set(store: &mut ParamStore, name: &str, v: ParameterValue) -> Result<Change, String> {
        let c = store
            .prepare(&[(name.to_string(), v)], false, &ok)
            .map_err(|e| e.to_string())?;
        store.commit(&c);
        Ok(c)
    }

    #[test]
    fn implausible_values_are_refused_with_the_range_and_short_numbers() {
        let mut s = ParamStore::new();
        for (name, value, want) in [
            ("sprung_mass", 1e308, "parameter sprung_mass = 1e308 is out of range: it must be in [1, 100000] kg"),
            ("sprung_mass", 5e-324, "parameter sprung_mass = 5e-324 is out of range: it must be in [1, 100000] kg"),
            ("suspension_damping", 1e308, "parameter suspension_damping = 1e308 is out of range: it must be in [0, 1000000] N s/m"),
            ("tire_stiffness", 1e308, "parameter tire_stiffness = 1e308 is out of range"),
            ("road_amplitude", 1e308, "parameter road_amplitude = 1e308 is out of range: it must be in [0, 10] m"),
            ("road_step_height", -11.0, "parameter road_step_height = -11 is out of range: it must be in [-10, 10] m"),
            ("max_damping", 2e7, "parameter max_damping = 20000000 is out of range"),
        ] {
            let e = set(&mut s, name, ParameterValue::Double(value)).unwrap_err();
            assert!(e.starts_with(want), "{name} = {value}: {e}");
        }
        // The model's own rule keeps its message; the range's ends are accepted.
        let e = set(&mut s, "sprung_mass", ParameterValue::Double(-1.0)).unwrap_err();
        assert!(e.contains("must be finite and greater than 0"), "{e}");
        set(&mut s, "road_amplitude", ParameterValue::Double(10.0)).unwrap();
        set(&mut s, "sprung_mass", ParameterValue::Double(1.0)).unwrap();
        // A number in a message never runs to hundreds of digits.
        assert_eq!(show(&ParameterValue::Double(-1e308)), "-1e308 (double)");
        assert_eq!(show(&ParameterValue::Double(0.25)), "0.25 (double)");
    }

    #[test]
    fn min_damping_set_above_max_damping_is_the_one_blamed() {
        let mut s = ParamStore::new();
        let e = set(&mut s, "min_damping", ParameterValue::Double(6000.0)).unwrap_err();
        assert_eq!(
            e,
            "parameter min_damping = 6000 is invalid: it must be at most max_damping = 5000"
        );
        let e = set(&mut s, "max_damping", ParameterValue::Double(100.0)).unwrap_err();
        assert!(
            e.starts_with("parameter max_damping = 100 is invalid"),
            "{e}"
        );
    }

    /// Every corner of the plausible ranges that the node's start-up check accepts steps to
    /// finite states at every rate the node takes, with the road at its limit.
    #[test]
    fn every_accepted_corner_of_the_ranges_integrates_to_finite_states() {
        use crate::model::{DamperBounds, DamperLaw, Integrator, RoadSpan, Suspension};
        let range = |n: &str| {
            let (_, lo, hi, _) = PLAUSIBLE_RANGES.iter().find(|(m, ..)| *m == n).unwrap();
            [*lo, *hi]
        };
        let (mut accepted, mut refused) = (0, 0);
        for m2 in range("sprung_mass") {
            for m1 in range("unsprung_mass") {
                for ks in range("suspension_stiffness") {
                    for c in range("suspension_damping") {
                        for kw in range("tire_stiffness") {
                            let Ok(p) = Params::new(m2, m1, ks, c, kw) else {
                                refused += 1;
                                continue;
                            };
                            let modes = [
                                SuspensionMode::Passive,
                                SuspensionMode::SemiActive {
                                    law: DamperLaw::Skyhook {
                                        sky_damping_n_s_per_m: range("sky_damping")[1],
                                    },
                                    bounds: DamperBounds {
                                        min_n_s_per_m: 0.0,
                                        max_n_s_per_m: range("max_damping")[1],
                                    },
                                },
                            ];
                            // Rates 1 MHz (the fastest) down to one step a minute and slower.
                            for dt in [1e-6, 1e-4, 1e-3, 1e-2, 1.0, 60.0, 1e9] {
                                for mode in modes {
                                    let Ok(mut car) =
                                        Suspension::new(p, mode, dt, Integrator::Exact)
                                    else {
                                        refused += 1;
                                        continue;
                                    };
                                    accepted += 1;
                                    let r = ROAD_DISPLACEMENT_LIMIT_M;
                                    for k in 0..2000 {
                                        // A square wave of the largest road, the hardest input.
                                        let h = if (k / 7) % 2 == 0 { r } else { -r };
                                        let out = car.step(RoadSpan::constant(h));
                                        assert!(
                                            out.is_finite(),
                                            "{p:?} {} dt {dt}: step {k} {out:?}",
                                            mode.name()
                                        );
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        assert!(
            accepted > 100 && refused > 0,
            "{accepted} accepted, {refused} refused"
        );
    }

    #[test]
    fn defaults_are_the_paper_base_case_and_a_sine() {
        let s = ParamStore::new();
        assert_eq!(s.physical(), Params::paper_base_case());
        assert_eq!(s.road(), RoadSource::default());
        assert_eq!(s.suspension_mode(), SuspensionMode::Passive);
        // physical, road, use_sim_time, suspension_mode and its four damper values, command_timeout
        assert_eq!(s.names().len(), 5 + ROAD_PARAMETERS.len() + 1 + 5 + 1);
    }

    #[test]
    fn integer_is_converted_exactly() {
        let mut s = ParamStore::new();
        let c = set(
            &mut s,
            "suspension_stiffness",
            ParameterValue::Integer(20000),
        )
        .unwrap();
        assert_eq!(c.params.unwrap().suspension_stiffness_n_per_m(), 20000.0);
        assert_eq!(
            s.get("suspension_stiffness"),
            Some(&ParameterValue::Double(20000.0))
        );
        let e = set(&mut s, "sprung_mass", ParameterValue::Integer(i64::MAX - 1)).unwrap_err();
        assert!(
            e.contains("sprung_mass") && e.contains("9223372036854775806"),
            "{e}"
        );
    }

    #[test]
    fn rejections_name_parameter_and_value_and_change_nothing() {
        let mut s = ParamStore::new();
        let before = s.clone().values;
        for (name, v, must) in [
            ("sprung_mass", ParameterValue::Double(-1.0), "-1"),
            ("unsprung_mass", ParameterValue::Double(f64::NAN), "NaN"),
            ("tire_stiffness", ParameterValue::Double(0.0), "0"),
            ("suspension_damping", ParameterValue::Double(-0.5), "-0.5"),
            (
                "suspension_stiffness",
                ParameterValue::String("stiff".into()),
                "stiff",
            ),
            ("no_such_thing", ParameterValue::Double(3.0), "3"),
            ("road_source", ParameterValue::String("moon".into()), "moon"),
            ("use_sim_time", ParameterValue::String("yes".into()), "yes"),
        ] {
            let e = set(&mut s, name, v).unwrap_err();
            assert!(e.contains(name) && e.contains(must), "{e}");
        }
        assert_eq!(s.values, before);
    }

    #[test]
    fn atomic_set_is_all_or_nothing() {
        let mut s = ParamStore::new();
        let before = s.physical();
        let r = s.prepare(
            &[
                ("sprung_mass".into(), ParameterValue::Double(300.0)),
                ("tire_stiffness".into(), ParameterValue::Double(-5.0)),
            ],
            false,
            &ok,
        );
        assert!(r.is_err());
        assert_eq!(s.physical(), before);
        let c = s
            .prepare(
                &[
                    ("sprung_mass".into(), ParameterValue::Double(300.0)),
                    ("road_source".into(), ParameterValue::String("topic".into())),
                ],
                false,
                &ok,
            )
            .unwrap();
        s.commit(&c);
        assert_eq!(s.physical().sprung_mass_kg(), 300.0);
        assert_eq!(s.road().kind(), "topic");
    }

    #[test]
    fn road_parameters_come_from_the_road_table() {
        let mut s = ParamStore::new();
        let c = set(
            &mut s,
            "road_source",
            ParameterValue::String("chirp".into()),
        )
        .unwrap();
        assert_eq!(c.road.unwrap().kind(), "chirp");
        let e = set(
            &mut s,
            "road_chirp_sweep",
            ParameterValue::String("wobbly".into()),
        )
        .unwrap_err();
        assert!(
            e.contains("road_chirp_sweep") && e.contains("wobbly"),
            "{e}"
        );
        let c = set(
            &mut s,
            "road_sweep_frequencies",
            ParameterValue::IntegerArray(vec![1, 2]),
        )
        .unwrap();
        assert_eq!(
            s.get("road_sweep_frequencies"),
            Some(&ParameterValue::DoubleArray(vec![1.0, 2.0]))
        );
        assert!(c.road.is_some());
        let e = set(&mut s, "road_seed", ParameterValue::Double(1.5)).unwrap_err();
        assert!(e.contains("road_seed") && e.contains("1.5"), "{e}");
    }

    #[test]
    fn the_damper_mode_is_checked_whatever_the_mode() {
        let mut s = ParamStore::new();
        let c = set(
            &mut s,
            SUSPENSION_MODE,
            ParameterValue::String("skyhook".into()),
        )
        .unwrap();
        assert_eq!(c.mode.unwrap().name(), "skyhook");
        assert!(c.params.is_none());
        let c = set(&mut s, "max_damping", ParameterValue::Integer(4000)).unwrap();
        let SuspensionMode::SemiActive { bounds, .. } = c.mode.unwrap() else {
            panic!("skyhook")
        };
        assert_eq!(bounds.max_n_s_per_m, 4000.0);
        let before = s.values.clone();
        for (name, v, must) in [
            (
                SUSPENSION_MODE,
                ParameterValue::String("fullactive".into()),
                "fullactive",
            ),
            ("min_damping", ParameterValue::Double(-3.0), "-3"),
            ("max_damping", ParameterValue::Double(100.0), "100"),
            (
                "ground_damping",
                ParameterValue::Double(f64::INFINITY),
                "inf",
            ),
        ] {
            let e = set(&mut s, name, v).unwrap_err();
            assert!(e.contains(name) && e.contains(must), "{e}");
        }
        assert_eq!(s.values, before);
        set(
            &mut s,
            SUSPENSION_MODE,
            ParameterValue::String("passive".into()),
        )
        .unwrap();
        assert_eq!(s.suspension_mode(), SuspensionMode::Passive);
    }

    #[test]
    fn the_check_hook_can_refuse() {
        let s = ParamStore::new();
        let unstable = ModelError::UnstableStep {
            dt_s: 1.0,
            integrator: "exact",
            max_stable_dt_s: 0.5,
        };
        let refuse = |_: &Params, _: &SuspensionMode| Err(unstable.clone());
        let e = s
            .prepare(
                &[("sprung_mass".into(), ParameterValue::Double(1.0))],
                false,
                &refuse,
            )
            .unwrap_err();
        assert_eq!(e, ParamError::Model(unstable));
    }
}
