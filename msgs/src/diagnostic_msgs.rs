//! `diagnostic_msgs`: [`KeyValue`], [`DiagnosticStatus`], [`DiagnosticArray`].

use serde::{Deserialize, Serialize};

use crate::{ros_message, std_msgs::Header};

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct KeyValue {
    /// What is measured.
    pub key: String,
    /// Its value, as text.
    pub value: String,
}

ros_message!(
    KeyValue,
    KEY_VALUE,
    "diagnostic_msgs",
    "KeyValue",
    text: "string key\nstring value\n",
    uses: [],
    hash: "RIHS01_d68081eaa540288c5440753baecef0c4e16e81a5f78ad68902ded5100413bb42",
);

impl KeyValue {
    /// A key/value pair.
    pub fn new(key: impl Into<String>, value: impl ToString) -> Self {
        KeyValue {
            key: key.into(),
            value: value.to_string(),
        }
    }
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// One of [`DiagnosticStatus::OK`], [`WARN`](DiagnosticStatus::WARN),
    /// [`ERROR`](DiagnosticStatus::ERROR), [`STALE`](DiagnosticStatus::STALE) (`.msg` type `byte`).
    pub level: u8,
    /// Name of the test or component.
    pub name: String,
    /// Human-readable summary.
    pub message: String,
    /// Hardware identifier.
    pub hardware_id: String,
    /// Measured values.
    pub values: Vec<KeyValue>,
}

ros_message!(
    DiagnosticStatus,
    DIAGNOSTIC_STATUS,
    "diagnostic_msgs",
    "DiagnosticStatus",
    text: "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\ndiagnostic_msgs/KeyValue[] values\n",
    uses: [KeyValue],
    hash: "RIHS01_b0e3e692ea2d54a8af2f4ef1930e81556a2db55216b771f8a7d2724ed47bf0e4",
);

impl DiagnosticStatus {
    /// Level: all is well.
    pub const OK: u8 = 0;
    /// Level: degraded.
    pub const WARN: u8 = 1;
    /// Level: failed.
    pub const ERROR: u8 = 2;
    /// Level: no recent data.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray` (published on `/diagnostics`).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp.
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}

ros_message!(
    DiagnosticArray,
    DIAGNOSTIC_ARRAY,
    "diagnostic_msgs",
    "DiagnosticArray",
    text: "std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n",
    uses: [Header, DiagnosticStatus],
    hash: "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_order_matches_msg() {
        let s = DiagnosticStatus {
            level: DiagnosticStatus::WARN,
            name: "n".into(),
            message: "m".into(),
            hardware_id: "h".into(),
            values: vec![KeyValue::new("k", 1.5)],
        };
        assert_eq!(
            serde_json::to_string(&s).unwrap(),
            r#"{"level":1,"name":"n","message":"m","hardware_id":"h","values":[{"key":"k","value":"1.5"}]}"#
        );
    }
}
