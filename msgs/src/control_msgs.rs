//! `control_msgs` (ros2_control): [`InterfaceValue`], [`DynamicJointState`].
//!
//! `DynamicJointState` is what ros2_control's `joint_state_broadcaster` publishes on
//! `/dynamic_joint_states`: every state interface of every joint (and sensor) by name, in one
//! sample. fjr's plant publishes its whole measurement this way once per period — link and motor
//! sides of each flexible joint and the tip force — so the controller needs one sample, not three,
//! to answer a period (see `fjr_msgs::convert::plant_state`).

use serde::{Deserialize, Serialize};

use crate::{ros_message, std_msgs::Header};

/// `control_msgs/msg/InterfaceValue`: the values of one joint's (or sensor's) interfaces, by name.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct InterfaceValue {
    /// Interface names, e.g. `["position", "velocity", "effort"]`.
    pub interface_names: Vec<String>,
    /// Their values, in the same order.
    pub values: Vec<f64>,
}

ros_message!(
    InterfaceValue,
    INTERFACE_VALUE,
    "control_msgs",
    "InterfaceValue",
    text: "string[] interface_names\nfloat64[] values\n",
    uses: [],
    hash: "RIHS01_74a12144ef6b7af67533195cb30f7f607d3301b66950208a72d280695f3e190c",
);

/// `control_msgs/msg/DynamicJointState`: `interface_values[i]` belongs to `joint_names[i]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DynamicJointState {
    /// Stamp and frame.
    pub header: Header,
    /// Joint (and sensor) names.
    pub joint_names: Vec<String>,
    /// Their interfaces, one entry per name.
    pub interface_values: Vec<InterfaceValue>,
}

// Jazzy's DynamicJointState.msg says `InterfaceValue[] interface_values` (the package-relative
// spelling); the qualified one here is the same type and the same hash.
ros_message!(
    DynamicJointState,
    DYNAMIC_JOINT_STATE,
    "control_msgs",
    "DynamicJointState",
    text: "std_msgs/Header header\nstring[] joint_names\ncontrol_msgs/InterfaceValue[] interface_values\n",
    uses: [Header, InterfaceValue],
    hash: "RIHS01_18024c98a62697680f581108eeed40b28fb4542fa0ac5a8e36f56c62b6813d26",
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_order_matches_msg() {
        let m = DynamicJointState {
            joint_names: vec!["j".into()],
            interface_values: vec![InterfaceValue {
                interface_names: vec!["position".into()],
                values: vec![1.0],
            }],
            ..Default::default()
        };
        assert_eq!(
            serde_json::to_string(&m).unwrap(),
            r#"{"header":{"stamp":{"sec":0,"nanosec":0},"frame_id":""},"joint_names":["j"],"interface_values":[{"interface_names":["position"],"values":[1.0]}]}"#
        );
    }
}
