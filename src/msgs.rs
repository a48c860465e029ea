//! Rust mirrors of the ROS 2 messages the node speaks: the package `quarter_car_msgs` (the files
//! in `msg/`, which stay the one source of truth: a unit test parses them and checks these
//! structs field by field), plus the standard messages the node publishes or reads
//! (`std_msgs/Header`, `diagnostic_msgs/DiagnosticArray`, `rosgraph_msgs/Clock`).
//!
//! CDR is positional, so field order is the wire format; names follow the `.msg` files (and so
//! carry no unit suffix: the unit is in the `.msg` comment and in each field's doc here, SI
//! throughout, REP 103).
//!
//! ```
//! use quarter_car::msgs::{Header, RoadProfile, RosType};
//! use ros2_client::builtin_interfaces::Time;
//! let sample = RoadProfile { header: Header::new(Time::from_nanos(1_000_000), ""), displacement: 0.01 };
//! assert_eq!(RoadProfile::TYPE_NAME, "RoadProfile");
//! ```

use ros2_client::builtin_interfaces::Time;
use ros2_client::{Message, MessageTypeName};
use serde::{Deserialize, Serialize};

/// The ROS package of the node's own messages.
pub const PACKAGE: &str = "quarter_car_msgs";

/// A message type with its ROS package and name (for creating topics).
pub trait RosType {
    /// The ROS package, e.g. `quarter_car_msgs`.
    const PACKAGE: &'static str;
    /// The type name within the package, e.g. `QuarterCarState`.
    const TYPE_NAME: &'static str;
    /// The ros2-client type name (DDS name `pkg::msg::dds_::Type_`).
    fn type_name() -> MessageTypeName {
        MessageTypeName::new(Self::PACKAGE, Self::TYPE_NAME)
    }
}

/// `std_msgs/Header`: a stamp and a coordinate frame (the node puts its name there).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time the data applies at (ROS time: system clock or `/clock`).
    pub stamp: Time,
    /// Frame id.
    pub frame_id: String,
}

impl Header {
    /// A header with this stamp and frame.
    pub fn new(stamp: Time, frame_id: &str) -> Self {
        Self {
            stamp,
            frame_id: frame_id.to_string(),
        }
    }
}

/// `quarter_car_msgs/QuarterCarState`: the outputs of one integration step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QuarterCarState {
    /// stamp: simulation time of the sample; frame_id: node name.
    pub header: Header,
    /// Step index since start; a gap means a lost sample.
    pub step: u64,
    /// r [m].
    pub road_displacement: f64,
    /// y2 [m].
    pub sprung_displacement: f64,
    /// y1 [m].
    pub unsprung_displacement: f64,
    /// y2' [m/s].
    pub sprung_velocity: f64,
    /// y1' [m/s].
    pub unsprung_velocity: f64,
    /// y2'' [m/s^2].
    pub sprung_acceleration: f64,
    /// y1'' [m/s^2].
    pub unsprung_acceleration: f64,
    /// y2 - y1 [m].
    pub suspension_travel: f64,
    /// y1 - r [m].
    pub tire_deflection: f64,
}
impl Message for QuarterCarState {}
impl RosType for QuarterCarState {
    const PACKAGE: &'static str = PACKAGE;
    const TYPE_NAME: &'static str = "QuarterCarState";
}

impl QuarterCarState {
    /// The message for the model outputs `o` of step `step` stamped `stamp`.
    pub fn from_outputs(header: Header, step: u64, o: &crate::model::Outputs) -> Self {
        Self {
            header,
            step,
            road_displacement: o.road_displacement_m,
            sprung_displacement: o.sprung_displacement_m,
            unsprung_displacement: o.unsprung_displacement_m,
            sprung_velocity: o.sprung_velocity_m_per_s,
            unsprung_velocity: o.unsprung_velocity_m_per_s,
            sprung_acceleration: o.sprung_acceleration_m_per_s2,
            unsprung_acceleration: o.unsprung_acceleration_m_per_s2,
            suspension_travel: o.suspension_travel_m,
            tire_deflection: o.tire_deflection_m,
        }
    }
}

/// `quarter_car_msgs/RoadProfile`: one road sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoadProfile {
    /// stamp: the time the sample applies at.
    pub header: Header,
    /// r [m].
    pub displacement: f64,
}
impl Message for RoadProfile {}
impl RosType for RoadProfile {
    const PACKAGE: &'static str = PACKAGE;
    const TYPE_NAME: &'static str = "RoadProfile";
}

/// `quarter_car_msgs/ActuatorCommand`: a controller's or a bench's command closing the loop
/// (INTERFACE.md "Closing the loop").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActuatorCommand {
    /// stamp: when the command was made (ROS time); frame_id: free.
    pub header: Header,
    /// The `step` of the state this command answers (0: not known).
    pub step: u64,
    /// Force between the masses [N]: +force on the body, -force on the wheel.
    pub force: f64,
    /// Damping coefficient for a controllable damper [N s/m].
    pub damping: f64,
}
impl Message for ActuatorCommand {}
impl RosType for ActuatorCommand {
    const PACKAGE: &'static str = PACKAGE;
    const TYPE_NAME: &'static str = "ActuatorCommand";
}

/// `quarter_car_msgs/SuspensionParams`: a whole parameter set, applied atomically.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SuspensionParams {
    /// m2 [kg].
    pub sprung_mass: f64,
    /// m1 [kg].
    pub unsprung_mass: f64,
    /// Ks [N/m].
    pub suspension_stiffness: f64,
    /// C [N s/m].
    pub suspension_damping: f64,
    /// Kw [N/m].
    pub tire_stiffness: f64,
}
impl Message for SuspensionParams {}

impl SuspensionParams {
    /// The parameter set this message carries, validated as every set is.
    pub fn params(&self) -> Result<crate::model::Params, crate::model::ModelError> {
        crate::model::Params::new(
            self.sprung_mass,
            self.unsprung_mass,
            self.suspension_stiffness,
            self.suspension_damping,
            self.tire_stiffness,
        )
    }
}
impl RosType for SuspensionParams {
    const PACKAGE: &'static str = PACKAGE;
    const TYPE_NAME: &'static str = "SuspensionParams";
}

impl SuspensionParams {
    /// The values in the order of [`crate::model::PARAM_NAMES`].
    pub fn to_array(&self) -> [f64; 5] {
        [
            self.sprung_mass,
            self.unsprung_mass,
            self.suspension_stiffness,
            self.suspension_damping,
            self.tire_stiffness,
        ]
    }
}

/// `diagnostic_msgs/KeyValue`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `diagnostic_msgs/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// OK = 0, WARN = 1, ERROR = 2, STALE = 3.
    pub level: u8,
    /// Name of the component.
    pub name: String,
    /// Summary.
    pub message: String,
    /// Hardware id.
    pub hardware_id: String,
    /// Named values.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Level OK.
    pub const OK: u8 = 0;
    /// Level WARN.
    pub const WARN: u8 = 1;
    /// Level ERROR.
    pub const ERROR: u8 = 2;
}

/// `diagnostic_msgs/DiagnosticArray`, published on `/diagnostics`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp of the report.
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}
impl Message for DiagnosticArray {}
impl RosType for DiagnosticArray {
    const PACKAGE: &'static str = "diagnostic_msgs";
    const TYPE_NAME: &'static str = "DiagnosticArray";
}

/// `rosgraph_msgs/Clock`, read from `/clock` under `use_sim_time`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The simulation time.
    pub clock: Time,
}
impl Message for Clock {}
impl RosType for Clock {
    const PACKAGE: &'static str = "rosgraph_msgs";
    const TYPE_NAME: &'static str = "Clock";
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::de::{self, Deserializer, Visitor};

    /// A deserializer that only records the field list serde asks for: the struct's field names
    /// in declaration order, which is the CDR wire order.
    struct FieldNames(Option<&'static [&'static str]>);

    #[derive(Debug)]
    struct Stop;
    impl std::fmt::Display for Stop {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "stop")
        }
    }
    impl std::error::Error for Stop {}
    impl de::Error for Stop {
        fn custom<T: std::fmt::Display>(_: T) -> Self {
            Stop
        }
    }

    impl<'de> Deserializer<'de> for &mut FieldNames {
        type Error = Stop;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
            Err(Stop)
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Stop> {
            self.0 = Some(fields);
            Err(Stop)
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
            option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
            ignored_any
        }
    }

    fn field_names<T: for<'de> Deserialize<'de>>() -> Vec<&'static str> {
        let mut d = FieldNames(None);
        let _ = T::deserialize(&mut d);
        d.0.expect("a struct").to_vec()
    }

    /// (type, name) of each field of a `.msg` file, comments and blank lines skipped.
    fn parse_msg(text: &str) -> Vec<(String, String)> {
        text.lines()
            .map(|l| l.split('#').next().unwrap_or("").trim())
            .filter(|l| !l.is_empty())
            .map(|l| {
                let mut parts = l.split_whitespace();
                let ty = parts.next().unwrap().to_string();
                let name = parts.next().expect("a field name").to_string();
                (ty, name)
            })
            .collect()
    }

    fn msg_file(name: &str) -> String {
        let path = format!("{}/msg/{name}.msg", env!("CARGO_MANIFEST_DIR"));
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
    }

    /// Checks names and order against the `.msg` file, and each value's JSON kind against its
    /// `.msg` type.
    fn check<T: for<'de> Deserialize<'de> + Serialize + RosType>(sample: &T) {
        let fields = parse_msg(&msg_file(T::TYPE_NAME));
        let names: Vec<&str> = fields.iter().map(|(_, n)| n.as_str()).collect();
        assert_eq!(
            field_names::<T>(),
            names,
            "{} field names/order",
            T::TYPE_NAME
        );
        let json = serde_json::to_value(sample).unwrap();
        for (ty, name) in &fields {
            let v = &json[name.as_str()];
            let ok = match ty.as_str() {
                "float64" => v.is_f64(),
                "uint64" => v.is_u64(),
                "std_msgs/Header" => {
                    v["stamp"]["sec"].is_i64()
                        && v["stamp"]["nanosec"].is_u64()
                        && v["frame_id"].is_string()
                }
                other => panic!("type {other} of {name} not covered by this test"),
            };
            assert!(ok, "{}.{name}: {v} is not a {ty}", T::TYPE_NAME);
        }
    }

    fn header() -> Header {
        Header::new(Time::from_nanos(1_500_000_000), "quarter_car")
    }

    #[test]
    fn quarter_car_state_matches_msg_file() {
        let o = crate::model::Outputs {
            road_displacement_m: 0.5,
            ..Default::default()
        };
        check(&QuarterCarState::from_outputs(header(), 7, &o));
    }

    #[test]
    fn road_profile_matches_msg_file() {
        check(&RoadProfile {
            header: header(),
            displacement: 0.25,
        });
    }

    #[test]
    fn actuator_command_matches_msg_file() {
        check(&ActuatorCommand {
            header: header(),
            step: 3,
            force: 0.5,
            damping: 0.25,
        });
    }

    #[test]
    fn suspension_params_matches_msg_file() {
        let p = SuspensionParams {
            sprung_mass: 1.5,
            unsprung_mass: 1.5,
            suspension_stiffness: 1.5,
            suspension_damping: 1.5,
            tire_stiffness: 1.5,
        };
        check(&p);
        let names: Vec<&str> = field_names::<SuspensionParams>();
        assert_eq!(
            names,
            crate::model::PARAM_NAMES,
            "parameter names follow the message"
        );
    }

    #[test]
    fn std_message_layouts() {
        assert_eq!(field_names::<Header>(), ["stamp", "frame_id"]);
        assert_eq!(field_names::<DiagnosticArray>(), ["header", "status"]);
        assert_eq!(
            field_names::<DiagnosticStatus>(),
            ["level", "name", "message", "hardware_id", "values"]
        );
        assert_eq!(field_names::<KeyValue>(), ["key", "value"]);
        assert_eq!(field_names::<Clock>(), ["clock"]);
        assert_eq!(
            QuarterCarState::type_name().dds_msg_type(),
            "quarter_car_msgs::msg::dds_::QuarterCarState_"
        );
    }
}
