//! ros2msg schemas for the MCAP `ros2` profile: the `.msg` text of the type followed by each
//! dependency once, each preceded by a line of 80 `=` and `MSG: pkg/Type` (the short form, which
//! Foxglove and Rerun need; FIELD_NOTES.md). The node's own types come from `msg/` itself.

/// A message type's schema as MCAP stores it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schema {
    /// `pkg/msg/Type`, the name rosbag2 and rosbags expect.
    pub name: &'static str,
    /// The `.msg` text of the type itself.
    pub text: &'static str,
    /// Dependencies, depth first, each once: (`pkg/Type`, `.msg` text).
    pub dependencies: &'static [(&'static str, &'static str)],
}

impl Schema {
    /// The schema data: the type's text, then every dependency behind its separator.
    pub fn data(&self) -> String {
        let mut out = String::from(self.text);
        for (name, text) in self.dependencies {
            if !out.ends_with('\n') {
                out.push('\n');
            }
            out.push_str(&"=".repeat(80));
            out.push('\n');
            out.push_str("MSG: ");
            out.push_str(name);
            out.push('\n');
            out.push_str(text);
        }
        out
    }

    /// The ROS 2 type hash (`RIHS01_...`) of the type, as rosidl computes it.
    pub fn type_hash(&self) -> String {
        super::dynamic::MessageLayout::parse(self.name, &self.data())
            .and_then(|layout| layout.type_hash(self.name))
            .expect("the built-in schemas parse")
    }

    /// `pkg::msg::dds_::Type_`, the DDS type name of the ROS type.
    pub fn dds_type_name(&self) -> String {
        let mut parts = self.name.split('/');
        let (pkg, kind, ty) = (
            parts.next().unwrap_or(""),
            parts.next().unwrap_or(""),
            parts.next().unwrap_or(""),
        );
        format!("{pkg}::{kind}::dds_::{ty}_")
    }
}

const TIME: (&str, &str) = ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n");
const HEADER: (&str, &str) = (
    "std_msgs/Header",
    "builtin_interfaces/Time stamp\nstring frame_id\n",
);

/// `quarter_car_msgs/msg/QuarterCarState`.
pub const QUARTER_CAR_STATE: Schema = Schema {
    name: "quarter_car_msgs/msg/QuarterCarState",
    text: include_str!("../../msg/QuarterCarState.msg"),
    dependencies: &[HEADER, TIME],
};

/// `quarter_car_msgs/msg/RoadProfile`.
pub const ROAD_PROFILE: Schema = Schema {
    name: "quarter_car_msgs/msg/RoadProfile",
    text: include_str!("../../msg/RoadProfile.msg"),
    dependencies: &[HEADER, TIME],
};

/// `quarter_car_msgs/msg/ActuatorCommand`.
pub const ACTUATOR_COMMAND: Schema = Schema {
    name: "quarter_car_msgs/msg/ActuatorCommand",
    text: include_str!("../../msg/ActuatorCommand.msg"),
    dependencies: &[HEADER, TIME],
};

/// `quarter_car_msgs/msg/SuspensionParams`.
pub const SUSPENSION_PARAMS: Schema = Schema {
    name: "quarter_car_msgs/msg/SuspensionParams",
    text: include_str!("../../msg/SuspensionParams.msg"),
    dependencies: &[],
};

/// `diagnostic_msgs/msg/DiagnosticArray`.
pub const DIAGNOSTIC_ARRAY: Schema = Schema {
    name: "diagnostic_msgs/msg/DiagnosticArray",
    text: "std_msgs/Header header\nDiagnosticStatus[] status\n",
    dependencies: &[
        HEADER,
        TIME,
        (
            "diagnostic_msgs/DiagnosticStatus",
            "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values\n",
        ),
        ("diagnostic_msgs/KeyValue", "string key\nstring value\n"),
    ],
};

/// `rcl_interfaces/msg/ParameterEvent`.
pub const PARAMETER_EVENT: Schema = Schema {
    name: "rcl_interfaces/msg/ParameterEvent",
    text: "builtin_interfaces/Time stamp\nstring node\nParameter[] new_parameters\nParameter[] changed_parameters\nParameter[] deleted_parameters\n",
    dependencies: &[
        TIME,
        ("rcl_interfaces/Parameter", "string name\nParameterValue value\n"),
        (
            "rcl_interfaces/ParameterValue",
            "uint8 type\nbool bool_value\nint64 integer_value\nfloat64 double_value\nstring string_value\nbyte[] byte_array_value\nbool[] bool_array_value\nint64[] integer_array_value\nfloat64[] double_array_value\nstring[] string_array_value\n",
        ),
    ],
};

/// Every schema this program writes.
pub const ALL: [Schema; 6] = [
    QUARTER_CAR_STATE,
    ROAD_PROFILE,
    SUSPENSION_PARAMS,
    ACTUATOR_COMMAND,
    DIAGNOSTIC_ARRAY,
    PARAMETER_EVENT,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schema_text_is_msg_then_short_form_dependencies() {
        let data = QUARTER_CAR_STATE.data();
        assert!(data.starts_with("std_msgs/Header header"));
        let sep = format!("\n{}\nMSG: std_msgs/Header\n", "=".repeat(80));
        assert!(data.contains(&sep), "{data}");
        assert!(data.contains("MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"));
        assert!(!data.contains("MSG: std_msgs/msg/Header"));
        assert_eq!(data.matches("MSG: ").count(), 2);
        assert_eq!(
            SUSPENSION_PARAMS.data(),
            include_str!("../../msg/SuspensionParams.msg")
        );
        assert_eq!(
            QUARTER_CAR_STATE.dds_type_name(),
            "quarter_car_msgs::msg::dds_::QuarterCarState_"
        );
    }

    /// The hashes rosidl wrote into the type description files of the interface package built
    /// from msg/ (and of the standard packages) by scripts/test-env; checked there by
    /// tests/py/test_type_hashes.py too, against the files themselves.
    #[test]
    fn type_hashes_are_rosidls() {
        let expected = [
            (
                QUARTER_CAR_STATE,
                "RIHS01_195cf3bdfe86000eddbc5a4d9e9645d12ee277774514484d434ba0338116b394",
            ),
            (
                ROAD_PROFILE,
                "RIHS01_b46ebb54e327a0d508e21f7528e2fb2b6262268e738a2eb3615a2483e127a4d2",
            ),
            (
                SUSPENSION_PARAMS,
                "RIHS01_e3a399d328da6c3fe8324102390b5be1eb31454005ceb23354c031a3c8dceb65",
            ),
            (
                DIAGNOSTIC_ARRAY,
                "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
            ),
            (
                PARAMETER_EVENT,
                "RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204",
            ),
        ];
        for (schema, hash) in expected {
            assert_eq!(schema.type_hash(), hash, "{}", schema.name);
        }
    }
}
