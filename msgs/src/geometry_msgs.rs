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

ros_message!(
    Vector3,
    VECTOR3,
    "geometry_msgs",
    "Vector3",
    text: "float64 x\nfloat64 y\nfloat64 z\n",
    uses: [],
    hash: "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
);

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

ros_message!(
    Wrench,
    WRENCH,
    "geometry_msgs",
    "Wrench",
    text: "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n",
    uses: [Vector3],
    hash: "RIHS01_018e8519d57c16adbe97c9fe1460ef21fec7e31bc541de3d653a35895677ce52",
);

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
    "WrenchStamped",
    text: "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n",
    uses: [Header, Wrench],
    hash: "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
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
