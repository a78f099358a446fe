//! Shared by the DDS integration tests: exact JSON views of the messages (every f64 as its bit
//! pattern, so NaN and -0.0 compare exactly) and the sample messages.
#![allow(dead_code)]

use fjr_msgs::*;
use serde_json::{json, Value};

pub fn f(x: f64) -> Value {
    json!({ "f64": x.to_bits() })
}
pub fn fs(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|x| f(*x)).collect())
}
pub fn time(t: &Time) -> Value {
    json!({ "sec": t.sec, "nanosec": t.nanosec })
}
pub fn header(h: &Header) -> Value {
    json!({ "stamp": time(&h.stamp), "frame_id": h.frame_id })
}
pub fn vector3(v: &Vector3) -> Value {
    json!({ "x": f(v.x), "y": f(v.y), "z": f(v.z) })
}
pub fn joint_state(m: &JointState) -> Value {
    json!({ "header": header(&m.header), "name": m.name, "position": fs(&m.position),
            "velocity": fs(&m.velocity), "effort": fs(&m.effort) })
}
pub fn wrench_stamped(m: &WrenchStamped) -> Value {
    json!({ "header": header(&m.header),
            "wrench": { "force": vector3(&m.wrench.force), "torque": vector3(&m.wrench.torque) } })
}
pub fn string(m: &StringMsg) -> Value {
    json!({ "data": m.data })
}
pub fn f64_multi_array(m: &Float64MultiArray) -> Value {
    let dims: Vec<Value> = m
        .layout
        .dim
        .iter()
        .map(|d| json!({ "label": d.label, "size": d.size, "stride": d.stride }))
        .collect();
    json!({ "layout": { "dim": dims, "data_offset": m.layout.data_offset }, "data": fs(&m.data) })
}
pub fn diagnostic_array(m: &DiagnosticArray) -> Value {
    let st: Vec<Value> = m
        .status
        .iter()
        .map(|s| {
            let kv: Vec<Value> = s.values.iter().map(|k| json!({ "key": k.key, "value": k.value })).collect();
            json!({ "level": s.level, "name": s.name, "message": s.message, "hardware_id": s.hardware_id, "values": kv })
        })
        .collect();
    json!({ "header": header(&m.header), "status": st })
}
pub fn clock(m: &Clock) -> Value {
    json!({ "clock": time(&m.clock) })
}

/// Distinct values in every field, extreme doubles, UTF-8.
pub fn sample_joint_state() -> JointState {
    JointState {
        header: Header::new(
            Time {
                sec: 1_700_000_000,
                nanosec: 123_456_789,
            },
            "base_link",
        ),
        name: vec!["joint_1".into(), "joint_2 ✓".into()],
        position: vec![0.25, -1.5],
        velocity: vec![f64::MAX, f64::MIN_POSITIVE],
        effort: vec![-0.0, 5e-324],
    }
}
pub fn sample_wrench() -> WrenchStamped {
    WrenchStamped {
        header: Header::new(
            Time {
                sec: -2,
                nanosec: 7,
            },
            "tool0",
        ),
        wrench: Wrench {
            force: Vector3::new(1.25, -2.5, 3.75),
            torque: Vector3::new(-4.125, 5.0625, 1e300),
        },
    }
}
pub fn sample_mode() -> StringMsg {
    StringMsg::from("RUNNING — compliant ✓")
}
pub fn sample_terms() -> Float64MultiArray {
    Float64MultiArray::labelled([
        ("omega", &[0.5][..]),
        ("s", &[1.0, -2.0][..]),
        ("θ_d", &[3.0, 4.0][..]),
    ])
}
pub fn sample_diagnostics() -> DiagnosticArray {
    DiagnosticArray {
        header: Header::new(Time { sec: 5, nanosec: 6 }, ""),
        status: vec![
            DiagnosticStatus {
                level: DiagnosticStatus::WARN,
                name: "fjr_controller: loop".into(),
                message: "overrun".into(),
                hardware_id: "fjr-sim".into(),
                values: vec![
                    KeyValue::new("overruns", 3),
                    KeyValue::new("period_us", 1000.5),
                ],
            },
            DiagnosticStatus {
                level: DiagnosticStatus::STALE,
                name: "b".into(),
                ..Default::default()
            },
        ],
    }
}
pub fn sample_clock() -> Clock {
    Clock {
        clock: Time {
            sec: 1234,
            nanosec: 567_000_000,
        },
    }
}

/// What rclpy_probe.py publishes.
pub fn rclpy_wrench() -> WrenchStamped {
    WrenchStamped {
        header: Header::new(
            Time {
                sec: -7,
                nanosec: 999_999_999,
            },
            "tool0 ✓",
        ),
        wrench: Wrench {
            force: Vector3::new(1.5, -0.0, f64::NAN),
            torque: Vector3::new(f64::MAX, 5e-324, f64::NEG_INFINITY),
        },
    }
}
pub fn rclpy_joint_state() -> JointState {
    JointState {
        header: Header::new(
            Time {
                sec: 2_000_000_000,
                nanosec: 1,
            },
            "",
        ),
        name: vec!["joint_1".into(), "gelenk_ü".into(), "".into()],
        position: vec![0.1, -0.2, 0.3],
        velocity: vec![],
        effort: vec![1e-300, f64::INFINITY, 42.0],
    }
}
