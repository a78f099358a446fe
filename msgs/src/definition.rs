//! What a message type *is* to ROS 2 tools: its `.msg` definition and its type hash.
//!
//! Every wire type of this crate carries a [`MessageDefinition`] as
//! [`RosMessage::DEFINITION`](crate::RosMessage::DEFINITION): the `.msg` text of ROS 2 Jazzy
//! (comments dropped, constants kept — they are part of the type and of its hash), the message
//! types its fields use, and its REP-2011 type description hash (`RIHS01_…`), as rosbag2 writes
//! them into a bag (MCAP schema, `topic_type_hash`, `metadata.yaml`). The hashes are those of the
//! Jazzy packages (`share/<pkg>/msg/<Type>.json`), which `rosbags`' `hash_rihs01` reproduces.
//!
//! [`MessageDefinition::schema_text`] is the MCAP `ros2msg` schema rosbag2 stores: the type's own
//! text, then each dependency after a line of 80 `=` ([`DEPENDENCY_SEPARATOR`]) and a line
//! `MSG: pkg/Type`, depth first in order of first use, each once.

/// A line of 80 `=`: what rosbag2 puts between a type and each of its dependencies.
pub const DEPENDENCY_SEPARATOR: &str =
    "================================================================================";

/// A ROS 2 message type's definition, as rosbag2 stores it.
#[derive(Debug, PartialEq, Eq)]
pub struct MessageDefinition {
    /// ROS package, e.g. `"sensor_msgs"`.
    pub package: &'static str,
    /// Type name inside the package's `msg/` folder, e.g. `"JointState"`.
    pub name: &'static str,
    /// The `.msg` text (Jazzy, comments dropped, constants kept), each line ending in `\n`.
    pub text: &'static str,
    /// The message types its fields use, in field order, each once (direct dependencies only).
    pub uses: &'static [&'static MessageDefinition],
    /// The Jazzy type description hash (REP-2011, `RIHS01_` + 64 hex digits).
    pub type_hash: &'static str,
}

impl MessageDefinition {
    /// `pkg/msg/Type`, as ROS tools print it.
    pub fn type_name(&self) -> String {
        format!("{}/msg/{}", self.package, self.name)
    }

    /// `pkg/Type`, as field declarations and the schema's `MSG:` lines name it.
    pub fn short_name(&self) -> String {
        format!("{}/{}", self.package, self.name)
    }

    /// Every type this one depends on, directly or not: depth first, in order of first use, each
    /// once (rosbag2's order of the schema's `MSG:` sections).
    pub fn dependencies(&self) -> Vec<&'static MessageDefinition> {
        fn walk(d: &MessageDefinition, out: &mut Vec<&'static MessageDefinition>) {
            for &u in d.uses {
                if !out
                    .iter()
                    .any(|o| o.package == u.package && o.name == u.name)
                {
                    out.push(u);
                    walk(u, out);
                }
            }
        }
        let mut out = Vec::new();
        walk(self, &mut out);
        out
    }

    /// The MCAP `ros2msg` schema: the definition, then per dependency (see [`Self::dependencies`])
    /// a line of 80 `=`, a line `MSG: pkg/Type` and its definition.
    pub fn schema_text(&self) -> String {
        let mut s = self.text.to_string();
        for d in self.dependencies() {
            s.push_str(DEPENDENCY_SEPARATOR);
            s.push_str("\nMSG: ");
            s.push_str(&d.short_name());
            s.push('\n');
            s.push_str(d.text);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::*;

    /// Every wire type of the crate.
    const ALL: [&MessageDefinition; 17] = [
        Time::DEFINITION,
        Duration::DEFINITION,
        Header::DEFINITION,
        StringMsg::DEFINITION,
        MultiArrayDimension::DEFINITION,
        MultiArrayLayout::DEFINITION,
        Float64MultiArray::DEFINITION,
        JointState::DEFINITION,
        Vector3::DEFINITION,
        Wrench::DEFINITION,
        WrenchStamped::DEFINITION,
        Clock::DEFINITION,
        KeyValue::DEFINITION,
        DiagnosticStatus::DEFINITION,
        DiagnosticArray::DEFINITION,
        InterfaceValue::DEFINITION,
        DynamicJointState::DEFINITION,
    ];

    /// The schema texts as `fjr record` wrote them before the definitions moved here, built the
    /// same way from the same literals: the bags stay byte-identical.
    #[test]
    fn schema_texts_are_unchanged() {
        const TIME: &str = "int32 sec\nuint32 nanosec\n";
        const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
        let sep = |name: &str, text: &str| format!("{DEPENDENCY_SEPARATOR}\nMSG: {name}\n{text}");
        let hdr = sep("std_msgs/Header", HEADER) + &sep("builtin_interfaces/Time", TIME);
        let cases = [
            (
                JointState::DEFINITION,
                "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n".to_string() + &hdr,
            ),
            (
                WrenchStamped::DEFINITION,
                "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n".to_string()
                    + &hdr
                    + &sep("geometry_msgs/Wrench", "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n")
                    + &sep("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
            ),
            (StringMsg::DEFINITION, "string data\n".to_string()),
            (
                Float64MultiArray::DEFINITION,
                "std_msgs/MultiArrayLayout layout\nfloat64[] data\n".to_string()
                    + &sep("std_msgs/MultiArrayLayout", "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n")
                    + &sep("std_msgs/MultiArrayDimension", "string label\nuint32 size\nuint32 stride\n"),
            ),
            (
                DiagnosticArray::DEFINITION,
                "std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n".to_string()
                    + &hdr
                    + &sep("diagnostic_msgs/DiagnosticStatus", "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\ndiagnostic_msgs/KeyValue[] values\n")
                    + &sep("diagnostic_msgs/KeyValue", "string key\nstring value\n"),
            ),
            (
                Clock::DEFINITION,
                "builtin_interfaces/Time clock\n".to_string() + &sep("builtin_interfaces/Time", TIME),
            ),
        ];
        for (d, want) in cases {
            assert_eq!(d.schema_text(), want, "{}", d.type_name());
        }
        assert_eq!(DEPENDENCY_SEPARATOR.len(), 80);
        assert!(DEPENDENCY_SEPARATOR.bytes().all(|b| b == b'='));
    }

    /// The hashes `fjr record` wrote before, and the Jazzy packages' own.
    #[test]
    fn type_hashes_are_jazzys() {
        let cases = [
            (
                JointState::DEFINITION,
                "a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
            ),
            (
                WrenchStamped::DEFINITION,
                "8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
            ),
            (
                StringMsg::DEFINITION,
                "df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
            ),
            (
                Float64MultiArray::DEFINITION,
                "1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
            ),
            (
                DiagnosticArray::DEFINITION,
                "5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
            ),
            (
                Clock::DEFINITION,
                "692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
            ),
            // rosbags' hash_rihs01 of Jazzy's control_msgs definitions.
            (
                DynamicJointState::DEFINITION,
                "18024c98a62697680f581108eeed40b28fb4542fa0ac5a8e36f56c62b6813d26",
            ),
        ];
        for (d, hex) in cases {
            assert_eq!(d.type_hash, format!("RIHS01_{hex}"), "{}", d.type_name());
        }
        for d in ALL {
            let hex = d
                .type_hash
                .strip_prefix("RIHS01_")
                .unwrap_or_else(|| panic!("{}", d.type_hash));
            assert!(
                hex.len() == 64
                    && hex
                        .bytes()
                        .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase()),
                "{}",
                d.type_hash
            );
        }
        let mut hashes: Vec<_> = ALL.iter().map(|d| d.type_hash).collect();
        hashes.sort();
        hashes.dedup();
        // Time and Duration have the same fields but different names: different hashes.
        assert_eq!(hashes.len(), ALL.len());
    }

    /// `uses` lists exactly the message types of the text's fields, in field order, and names
    /// and packages agree with [`RosMessage`].
    #[test]
    fn uses_match_the_field_types() {
        for d in ALL {
            let mut from_text: Vec<String> = Vec::new();
            for line in d.text.lines() {
                assert!(
                    !line.is_empty() && !line.contains('#'),
                    "{}: {line:?}",
                    d.type_name()
                );
                let ty = line.split_whitespace().next().unwrap();
                let ty = ty.split('[').next().unwrap();
                if ty.contains('/') && !from_text.iter().any(|t| t == ty) {
                    from_text.push(ty.to_string());
                }
            }
            let uses: Vec<String> = d.uses.iter().map(|u| u.short_name()).collect();
            assert_eq!(uses, from_text, "{}", d.type_name());
            assert!(d.text.ends_with('\n'));
        }
        assert_eq!(JointState::DEFINITION.package, JointState::PACKAGE);
        assert_eq!(StringMsg::DEFINITION.name, StringMsg::NAME);
        assert_eq!(
            StringMsg::DEFINITION.type_name(),
            StringMsg::ros_type_name()
        );
        let deps: Vec<String> = WrenchStamped::DEFINITION
            .dependencies()
            .iter()
            .map(|d| d.short_name())
            .collect();
        assert_eq!(
            deps,
            [
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "geometry_msgs/Wrench",
                "geometry_msgs/Vector3"
            ]
        );
    }
}
