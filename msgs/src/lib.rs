//! ROS 2 Jazzy message types used by fjr, as plain serde structs.
//!
//! Every struct lists its fields in the order of the `.msg` definition, with the `.msg` types
//! mapped as ROS 2 does (`int32` → `i32`, `uint32` → `u32`, `float64` → `f64`, `byte`/`uint8` →
//! `u8`, `string` → `String`, `T[]` → `Vec<T>`). A CDR serializer walking the serde
//! representation (RustDDS / ros2-client does) then produces exactly the bytes rclpy expects;
//! that was checked against rclpy (Fast DDS) by `fjr_ros/tests/rclpy_wire.rs`.
//!
//! The crate does not depend on ros2-client: each type carries its ROS package and type name
//! through [`RosMessage`], which the transport layer turns into
//! `ros2_client::MessageTypeName::new(T::PACKAGE, T::NAME)`, and its `.msg` definition and Jazzy
//! type hash ([`RosMessage::DEFINITION`], see [`definition`]), which a bag writer stores.
//!
//! | module | types |
//! |---|---|
//! | [`definition`] | [`MessageDefinition`]: `.msg` text, dependencies, RIHS01 type hash |
//! | [`builtin_interfaces`] | [`Time`], [`Duration`] |
//! | [`std_msgs`] | [`Header`], [`StringMsg`], [`MultiArrayDimension`], [`MultiArrayLayout`], [`Float64MultiArray`] (+ [labelled layout](std_msgs::Float64MultiArray::labelled)) |
//! | [`sensor_msgs`] | [`JointState`] |
//! | [`control_msgs`] | [`InterfaceValue`], [`DynamicJointState`] (ros2_control) |
//! | [`geometry_msgs`] | [`Vector3`], [`Wrench`], [`WrenchStamped`] |
//! | [`rosgraph_msgs`] | [`Clock`] |
//! | [`diagnostic_msgs`] | [`KeyValue`], [`DiagnosticStatus`], [`DiagnosticArray`] |
#![warn(missing_docs)]

pub mod builtin_interfaces;
pub mod control_msgs;
pub mod convert;
pub mod definition;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;

pub use builtin_interfaces::{Duration, Time};
pub use control_msgs::{DynamicJointState, InterfaceValue};
pub use definition::MessageDefinition;
pub use diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
pub use geometry_msgs::{Vector3, Wrench, WrenchStamped};
pub use rosgraph_msgs::Clock;
pub use sensor_msgs::JointState;
pub use std_msgs::{Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout, StringMsg};

/// A ROS 2 message type: its package and type name, as in `sensor_msgs/msg/JointState`.
///
/// With ros2-client: `MessageTypeName::new(T::PACKAGE, T::NAME)`, which maps to the DDS type name
/// `sensor_msgs::msg::dds_::JointState_` that rmw implementations use.
pub trait RosMessage {
    /// ROS package, e.g. `"sensor_msgs"`.
    const PACKAGE: &'static str;
    /// Type name inside the package's `msg/` folder, e.g. `"JointState"`.
    const NAME: &'static str;
    /// Its `.msg` definition, dependencies and Jazzy type hash.
    const DEFINITION: &'static MessageDefinition;

    /// The name as ROS tools print it, e.g. `sensor_msgs/msg/JointState`.
    fn ros_type_name() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }
}

/// Implements [`RosMessage`] and a `(package, name)` constant for a message type:
/// `ros_message!(Type, CONST, "pkg", "Name", text: ".msg text", uses: [FieldType, ..], hash: "RIHS01_..")`,
/// `uses` listing the message types of its fields in field order.
macro_rules! ros_message {
    ($ty:ty, $konst:ident, $pkg:literal, $name:literal,
     text: $text:expr, uses: [$($dep:ty),* $(,)?], hash: $hash:literal $(,)?) => {
        impl $crate::RosMessage for $ty {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
            const DEFINITION: &'static $crate::MessageDefinition = &$crate::MessageDefinition {
                package: $pkg,
                name: $name,
                text: $text,
                uses: &[$(<$dep as $crate::RosMessage>::DEFINITION),*],
                type_hash: $hash,
            };
        }
        #[doc = concat!("`(package, type)` of `", $pkg, "/msg/", $name, "`.")]
        pub const $konst: (&str, &str) = ($pkg, $name);
    };
}
pub(crate) use ros_message;
