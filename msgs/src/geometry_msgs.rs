//! `geometry_msgs`: [`Vector3`], [`Wrench`], [`WrenchStamped`].

use serde::{Deserialize, Serialize};

use crate::{ros_message, std_msgs::Header};

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

ros_message!(Vector3, VECTOR3, "geometry_msgs", "Vector3");

impl Vector3 {
    /// `(x, y, z)`.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vector3 { x, y, z }
    }
}

/// `geometry_msgs/msg/Wrench`: force (N) and torque (N·m).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3,
    /// Torque, N·m.
    pub torque: Vector3,
}

ros_message!(Wrench, WRENCH, "geometry_msgs", "Wrench");

/// `geometry_msgs/msg/WrenchStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Stamp and the frame the wrench is expressed in.
    pub header: Header,
    /// The wrench.
    pub wrench: Wrench,
}

ros_message!(
    WrenchStamped,
    WRENCH_STAMPED,
    "geometry_msgs",
    "WrenchStamped"
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_order_matches_msg() {
        let w = Wrench {
            force: Vector3::new(1.0, 2.0, 3.0),
            torque: Vector3::new(4.0, 5.0, 6.0),
        };
        assert_eq!(
            serde_json::to_string(&w).unwrap(),
            r#"{"force":{"x":1.0,"y":2.0,"z":3.0},"torque":{"x":4.0,"y":5.0,"z":6.0}}"#
        );
    }
}
