//! What a bag says about a message type, and how a message is stored: the MCAP `ros2msg` schema
//! and type hash (from the wire type's definition in `fjr_msgs`, see
//! [`fjr_msgs::definition`]), and the serialized bytes ([`to_cdr`]).

use fjr_ros::catalogue::MsgKind;
use serde::Serialize;

pub use fjr_ros::cdr::CDR_LE_HEADER;

/// The MCAP schema encoding rosbag2 uses for `.msg` definitions.
pub const SCHEMA_ENCODING: &str = "ros2msg";

/// The MCAP message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "cdr";

/// The MCAP `ros2msg` schema text of `kind`: its `.msg` definition followed by each dependency
/// after a line of 80 `=` and `MSG: pkg/Type` (rosbag2's layout).
pub fn schema_text(kind: MsgKind) -> String {
    kind.definition().schema_text()
}

/// Serializes a message as it travels on the wire and as rosbag2 stores it: [`CDR_LE_HEADER`],
/// little-endian CDR, then zero bytes up to a multiple of 4.
///
/// The final padding is what RustDDS appends to every DATA payload (RTPS submessages are 4-byte
/// aligned) and what an rclpy `raw=True` subscription to an fjr topic hands out, so the bag holds
/// the bytes a `ros2 bag record` of the same topic would. CDR readers ignore it (rosbags'
/// `serialize_cdr` and rclpy's `serialize_message` leave it out).
pub fn to_cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>, cdr_encoding::Error> {
    let mut buf = fjr_ros::cdr::encode(msg)?;
    buf.resize(buf.len().next_multiple_of(4), 0);
    Ok(buf)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fjr_msgs::definition::DEPENDENCY_SEPARATOR as SEP;
    use fjr_msgs::{Header, JointState, StringMsg, Time};

    fn hex(b: &[u8]) -> String {
        b.iter().map(|x| format!("{x:02x}")).collect()
    }

    #[test]
    fn cdr_matches_rosbags_serialize_cdr() {
        // Reference bytes from rosbags' typestore.serialize_cdr (Jazzy store), plus the zero
        // padding to 4 bytes that the wire carries.
        assert_eq!(
            hex(&to_cdr(&StringMsg::from("ab")).unwrap()),
            "000100000300000061620000"
        );
        assert_eq!(
            hex(&to_cdr(&StringMsg::from("abc")).unwrap()),
            "000100000400000061626300"
        );
        let js = JointState {
            header: Header::new(Time { sec: 1, nanosec: 2 }, "base"),
            name: vec!["joint1".into(), "joint2".into()],
            position: vec![1.0, 2.0],
            velocity: vec![],
            effort: vec![-0.5, 3.25],
        };
        assert_eq!(
            hex(&to_cdr(&js).unwrap()),
            "00010000010000000200000005000000626173650000000002000000070000006a6f696e74310000\
             070000006a6f696e743200000200000000000000000000000000f03f0000000000000040000000000\
             2000000000000000000e0bf0000000000000a40"
        );
    }

    #[test]
    fn definitions_have_rosbag2_layout() {
        let d = schema_text(MsgKind::Clock);
        assert_eq!(
            d,
            format!("builtin_interfaces/Time clock\n{SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
        );
        assert_eq!(SEP.len(), 80);
        assert!(schema_text(MsgKind::DiagnosticArray)
            .contains("byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n"));
        for k in MsgKind::ALL {
            assert!(k.type_hash().starts_with("RIHS01_") && k.type_hash().len() == 71);
        }
    }
}
