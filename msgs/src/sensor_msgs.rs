//! `sensor_msgs`: [`JointState`].

use serde::{Deserialize, Serialize};

use crate::{ros_message, std_msgs::Header};

/// `sensor_msgs/msg/JointState`. Arrays are either empty or as long as `name` (REP-103 units:
/// rad, rad/s, N·m for revolute joints).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp and frame.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions.
    pub position: Vec<f64>,
    /// Velocities.
    pub velocity: Vec<f64>,
    /// Efforts.
    pub effort: Vec<f64>,
}

ros_message!(
    JointState,
    JOINT_STATE,
    "sensor_msgs",
    "JointState",
    text: "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    uses: [Header],
    hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_order_matches_msg() {
        let js = JointState {
            name: vec!["j".into()],
            position: vec![1.0],
            ..Default::default()
        };
        assert_eq!(
            serde_json::to_string(&js).unwrap(),
            r#"{"header":{"stamp":{"sec":0,"nanosec":0},"frame_id":""},"name":["j"],"position":[1.0],"velocity":[],"effort":[]}"#
        );
    }
}
