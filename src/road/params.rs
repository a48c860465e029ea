//! The parameters that choose and configure the road, as one static table
//! ([`ROAD_PARAMETERS`]) the node declares and describes them from as ROS parameters, and the
//! road's own value type for them ([`RoadSetting`]; the node converts ROS parameter values to
//! it, so the road does not depend on the middleware).

/// `road_source` (string, default `sine`): which road drives the model.
pub const ROAD_SOURCE: &str = "road_source";
/// `road_amplitude` [m] (double, default 0.02): amplitude of `sine`, `sweep` and `chirp`.
pub const ROAD_AMPLITUDE: &str = "road_amplitude";
/// `road_frequency` [Hz] (double, default 1.0): frequency of `sine`.
pub const ROAD_FREQUENCY: &str = "road_frequency";
/// `road_sweep_frequencies` [Hz] (double array): the frequencies of `sweep`, in order.
pub const ROAD_SWEEP_FREQUENCIES: &str = "road_sweep_frequencies";
/// `road_sweep_dwell` [s] (double, default [`DEFAULT_SWEEP_DWELL_S`]): time at each frequency of
/// `sweep`.
pub const ROAD_SWEEP_DWELL: &str = "road_sweep_dwell";
/// `road_chirp_start_frequency` [Hz] (double, default 0.5).
pub const ROAD_CHIRP_START_FREQUENCY: &str = "road_chirp_start_frequency";
/// `road_chirp_end_frequency` [Hz] (double, default 20.0).
pub const ROAD_CHIRP_END_FREQUENCY: &str = "road_chirp_end_frequency";
/// `road_chirp_duration` [s] (double, default 60.0).
pub const ROAD_CHIRP_DURATION: &str = "road_chirp_duration";
/// `road_chirp_sweep` (string, default `logarithmic`; or `linear`).
pub const ROAD_CHIRP_SWEEP: &str = "road_chirp_sweep";
/// `road_step_height` [m] (double, default 0.05).
pub const ROAD_STEP_HEIGHT: &str = "road_step_height";
/// `road_step_start` [s] (double, default 1.0).
pub const ROAD_STEP_START: &str = "road_step_start";
/// `road_bump_height` [m] (double, default 0.05).
pub const ROAD_BUMP_HEIGHT: &str = "road_bump_height";
/// `road_bump_length` [m] (double, default 2.0).
pub const ROAD_BUMP_LENGTH: &str = "road_bump_length";
/// `road_bump_shape` (string, default `one_minus_cosine`; or `half_sine`).
pub const ROAD_BUMP_SHAPE: &str = "road_bump_shape";
/// `road_bump_start` [s] (double, default 1.0).
pub const ROAD_BUMP_START: &str = "road_bump_start";
/// `road_vehicle_speed` [m/s] (double, default 20.0): speed over `bump` and `iso8608` roads.
pub const ROAD_VEHICLE_SPEED: &str = "road_vehicle_speed";
/// `road_iso8608_class` (string, default `C`): ISO 8608 class `A` .. `H`.
pub const ROAD_ISO8608_CLASS: &str = "road_iso8608_class";
/// `road_seed` (integer, default 1, >= 0): seed of the `iso8608` road.
pub const ROAD_SEED: &str = "road_seed";
/// `road_topic_capacity` [samples] (integer, default 1024, >= 2): buffer of the `topic` road.
pub const ROAD_TOPIC_CAPACITY: &str = "road_topic_capacity";
/// `road_topic_max_lead` [s] (double, default 1.0): how far ahead of now a `topic` sample's
/// stamp may be.
pub const ROAD_TOPIC_MAX_LEAD: &str = "road_topic_max_lead";

/// The words `road_source` accepts.
pub const ROAD_SOURCE_CHOICES: &str = "topic, sine, sweep, chirp, step, bump, iso8608, zero";

/// Default `road_sweep_frequencies` [Hz]: through the body (about 1 Hz) and wheel-hop (about
/// 9 Hz) resonances of the paper's base case.
pub const DEFAULT_SWEEP_FREQUENCIES_HZ: &[f64] = &[
    0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 9.0, 10.0, 12.0, 15.0, 20.0,
];

/// Default `road_sweep_dwell` [s]: long enough at every default frequency for the paper's base
/// case to settle by `analyze`'s model rule (its slowest mode decays by 1e-8 in 16.0 s) and leave
/// at least two whole cycles at 0.5 Hz to fit, so each segment is measured to better than 1e-6.
pub const DEFAULT_SWEEP_DWELL_S: f64 = 25.0;

/// A road parameter's value as the road reads it. The types a road parameter can have, and
/// the others (a bool, say) so that a wrong type is refused with the value it had.
#[derive(Debug, Clone, PartialEq)]
pub enum RoadSetting {
    /// A double.
    Double(f64),
    /// An integer (taken for a double when it converts exactly).
    Integer(i64),
    /// A string.
    String(String),
    /// A double array.
    DoubleArray(Vec<f64>),
    /// An integer array (taken for a double array when each converts exactly).
    IntegerArray(Vec<i64>),
    /// A bool (no road parameter is one).
    Boolean(bool),
    /// A value of a type no road parameter has, as its text (type and value).
    Other(String),
}

/// A parameter's default value (a `const`-friendly [`RoadSetting`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RoadParameterDefault {
    /// A double.
    Double(f64),
    /// An integer.
    Integer(i64),
    /// A string.
    String(&'static str),
    /// A double array.
    DoubleArray(&'static [f64]),
}

impl RoadParameterDefault {
    /// The default as a setting.
    pub fn to_setting(self) -> RoadSetting {
        match self {
            RoadParameterDefault::Double(v) => RoadSetting::Double(v),
            RoadParameterDefault::Integer(v) => RoadSetting::Integer(v),
            RoadParameterDefault::String(v) => RoadSetting::String(v.to_owned()),
            RoadParameterDefault::DoubleArray(v) => RoadSetting::DoubleArray(v.to_vec()),
        }
    }

    /// The ROS type name: `double`, `integer`, `string`, `double_array`.
    pub fn type_name(self) -> &'static str {
        match self {
            RoadParameterDefault::Double(_) => "double",
            RoadParameterDefault::Integer(_) => "integer",
            RoadParameterDefault::String(_) => "string",
            RoadParameterDefault::DoubleArray(_) => "double_array",
        }
    }
}

/// One road parameter: name, default (which fixes the type), unit and description.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadParameter {
    /// The ROS parameter name.
    pub name: &'static str,
    /// The default value.
    pub default: RoadParameterDefault,
    /// The SI unit (empty when the value has none).
    pub unit: &'static str,
    /// What it does, for the parameter descriptor.
    pub description: &'static str,
}

/// Every road parameter, in the order the node should declare them.
pub static ROAD_PARAMETERS: &[RoadParameter] = &[
    RoadParameter {
        name: ROAD_SOURCE,
        default: RoadParameterDefault::String("sine"),
        unit: "",
        description: "Road input: topic (samples on road_profile), sine, sweep (stepped sine), chirp, step, bump, iso8608 (random road) or zero",
    },
    RoadParameter {
        name: ROAD_AMPLITUDE,
        default: RoadParameterDefault::Double(0.02),
        unit: "m",
        description: "Amplitude of the sine, sweep and chirp roads [m]",
    },
    RoadParameter {
        name: ROAD_FREQUENCY,
        default: RoadParameterDefault::Double(1.0),
        unit: "Hz",
        description: "Frequency of the sine road [Hz]",
    },
    RoadParameter {
        name: ROAD_SWEEP_FREQUENCIES,
        default: RoadParameterDefault::DoubleArray(DEFAULT_SWEEP_FREQUENCIES_HZ),
        unit: "Hz",
        description: "Frequencies of the stepped-sine sweep road, in order [Hz]; phase is continuous across steps",
    },
    RoadParameter {
        name: ROAD_SWEEP_DWELL,
        default: RoadParameterDefault::Double(DEFAULT_SWEEP_DWELL_S),
        unit: "s",
        description: "Time the sweep road stays at each frequency [s]",
    },
    RoadParameter {
        name: ROAD_CHIRP_START_FREQUENCY,
        default: RoadParameterDefault::Double(0.5),
        unit: "Hz",
        description: "Chirp road: frequency at t = 0 [Hz]",
    },
    RoadParameter {
        name: ROAD_CHIRP_END_FREQUENCY,
        default: RoadParameterDefault::Double(20.0),
        unit: "Hz",
        description: "Chirp road: frequency at the end of the sweep [Hz]; it stays there afterwards",
    },
    RoadParameter {
        name: ROAD_CHIRP_DURATION,
        default: RoadParameterDefault::Double(60.0),
        unit: "s",
        description: "Chirp road: sweep duration [s]",
    },
    RoadParameter {
        name: ROAD_CHIRP_SWEEP,
        default: RoadParameterDefault::String("logarithmic"),
        unit: "",
        description: "Chirp road: logarithmic (equal time per octave) or linear frequency sweep",
    },
    RoadParameter {
        name: ROAD_STEP_HEIGHT,
        default: RoadParameterDefault::Double(0.05),
        unit: "m",
        description: "Step road: height of the (ideal) step [m]",
    },
    RoadParameter {
        name: ROAD_STEP_START,
        default: RoadParameterDefault::Double(1.0),
        unit: "s",
        description: "Step road: time of the step [s]",
    },
    RoadParameter {
        name: ROAD_BUMP_HEIGHT,
        default: RoadParameterDefault::Double(0.05),
        unit: "m",
        description: "Bump road: height of the bump [m] (negative for a dip)",
    },
    RoadParameter {
        name: ROAD_BUMP_LENGTH,
        default: RoadParameterDefault::Double(2.0),
        unit: "m",
        description: "Bump road: length of the bump along the road [m]",
    },
    RoadParameter {
        name: ROAD_BUMP_SHAPE,
        default: RoadParameterDefault::String("one_minus_cosine"),
        unit: "",
        description: "Bump road: one_minus_cosine (smooth) or half_sine",
    },
    RoadParameter {
        name: ROAD_BUMP_START,
        default: RoadParameterDefault::Double(1.0),
        unit: "s",
        description: "Bump road: time the tyre meets the bump [s]",
    },
    RoadParameter {
        name: ROAD_VEHICLE_SPEED,
        default: RoadParameterDefault::Double(20.0),
        unit: "m/s",
        description: "Vehicle speed over the bump and iso8608 roads [m/s]",
    },
    RoadParameter {
        name: ROAD_ISO8608_CLASS,
        default: RoadParameterDefault::String("C"),
        unit: "",
        description: "ISO 8608 road class A (very good) .. H; Gd(0.1 cycles/m) = 16e-6 m^3 times 4 per class",
    },
    RoadParameter {
        name: ROAD_SEED,
        default: RoadParameterDefault::Integer(1),
        unit: "",
        description: "Seed of the iso8608 road (>= 0); the same seed gives the same road on every machine",
    },
    RoadParameter {
        name: ROAD_TOPIC_CAPACITY,
        default: RoadParameterDefault::Integer(1024),
        unit: "samples",
        description: "Topic road: how many road_profile samples are buffered (>= 2)",
    },
    RoadParameter {
        name: ROAD_TOPIC_MAX_LEAD,
        default: RoadParameterDefault::Double(1.0),
        unit: "s",
        description: "Topic road: a sample stamped more than this ahead of now is rejected [s]",
    },
];

/// The table entry of parameter `name`, if it is a road parameter.
pub fn road_parameter(name: &str) -> Option<&'static RoadParameter> {
    ROAD_PARAMETERS.iter().find(|p| p.name == name)
}
