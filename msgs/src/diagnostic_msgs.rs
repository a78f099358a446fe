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

ros_message!(KeyValue, KEY_VALUE, "diagnostic_msgs", "KeyValue");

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
    "DiagnosticStatus"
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
    "DiagnosticArray"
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
