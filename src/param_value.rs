//! ROS parameter values (ros2-client's [`ParameterValue`]) as the library's rooms take them:
//! the node's parameters and a node recording's parameter metadata both reach the road
//! through here, so neither the road (pure, no middleware) nor the replay (below the node)
//! depends on the node.

use ros2_client::ParameterValue;

use crate::road::RoadSetting;

/// A ROS parameter value as the road takes it: `None` for not set (the road's default); a
/// type no road parameter has as its text, for the road's wrong-type message.
pub fn road_setting(value: &ParameterValue) -> Option<RoadSetting> {
    Some(match value {
        ParameterValue::NotSet => return None,
        ParameterValue::Double(v) => RoadSetting::Double(*v),
        ParameterValue::Integer(v) => RoadSetting::Integer(*v),
        ParameterValue::String(v) => RoadSetting::String(v.clone()),
        ParameterValue::DoubleArray(v) => RoadSetting::DoubleArray(v.clone()),
        ParameterValue::IntegerArray(v) => RoadSetting::IntegerArray(v.clone()),
        ParameterValue::Boolean(v) => RoadSetting::Boolean(*v),
        other => RoadSetting::Other(format!("{other:?}")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_keep_their_type_and_text() {
        assert_eq!(road_setting(&ParameterValue::NotSet), None);
        assert_eq!(
            road_setting(&ParameterValue::Integer(3)),
            Some(RoadSetting::Integer(3))
        );
        // The road's wrong-type message shows the value as ROS's type would.
        for v in [
            ParameterValue::Double(1.5),
            ParameterValue::Integer(3),
            ParameterValue::String("x".into()),
            ParameterValue::Boolean(true),
            ParameterValue::DoubleArray(vec![1.0]),
            ParameterValue::IntegerArray(vec![2]),
            ParameterValue::StringArray(vec!["a".into()]),
        ] {
            let text = match road_setting(&v).unwrap() {
                RoadSetting::Other(text) => text,
                s => format!("{s:?}"),
            };
            assert_eq!(text, format!("{v:?}"));
        }
    }
}
