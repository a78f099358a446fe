//! Our wire format against real ROS 2 Jazzy rclpy (Fast DDS), in a loopback-only namespace.
//!
//! Rust publishes JointState, WrenchStamped, String (transient-local, published *before* rclpy
//! starts, so only a working latch delivers it), a labelled Float64MultiArray, DiagnosticArray
//! and rosgraph_msgs/Clock; `rclpy_probe.py` subscribes with rclpy's default QoS and reports
//! every field (floats as bit patterns), and its `use_sim_time` clock must follow our /clock.
//! rclpy publishes a WrenchStamped and a JointState (NaN, ±∞, -0.0, subnormals, UTF-8) that we
//! must decode bit-exactly.
//!
//! Needs the rclpy venv: `FJR_PYTHON` (default: the repository's `.venv/bin/python`, which `scripts/test-all` creates). Missing = failure.

mod common;

use std::{
    collections::BTreeMap,
    io::{BufRead, BufReader, Read},
    path::PathBuf,
    process::{Command, Stdio},
    sync::mpsc,
    time::{Duration, Instant},
};

use common::*;
use fjr_msgs::{JointState, StringMsg, WrenchStamped};
use fjr_ros::{
    context::{create_context_in_domain, latched_qos, state_qos},
    names::NodeIdentity,
    ros_args::RosArgs,
    sim_clock::ClockPublisher,
    topics,
};
use serde_json::Value;

fn python() -> PathBuf {
    let p = std::env::var_os("FJR_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python"));
    assert!(
        p.exists(),
        "rclpy python not found at {} (set FJR_PYTHON to a python with ROS 2 Jazzy rclpy)",
        p.display()
    );
    p
}

#[test]
fn rclpy_wire_format() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let python = python();
    let probe = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/rclpy_probe.py");

    let ctx = create_context_in_domain(iso.domain).unwrap();
    let args = RosArgs::parse(["test", "--ros-args", "-r", "__ns:=/fjr_wire"]).unwrap();
    let id = NodeIdentity::from_args(&args, "wire_rust", "/").unwrap();
    let mut node = fjr_ros::mw::Node::Dds(
        ctx.new_node(
            id.node_name().unwrap(),
            ros2_client::NodeOptions::new().enable_rosout(false),
        )
        .unwrap(),
    );

    let q = state_qos();
    let js_pub = topics::publisher::<JointState>(&mut node, &id, "joint_states", &q).unwrap();
    let w_pub = topics::publisher::<WrenchStamped>(&mut node, &id, "wrench", &q).unwrap();
    let mode_pub = topics::publisher::<StringMsg>(&mut node, &id, "mode", &latched_qos()).unwrap();
    let terms_pub =
        topics::publisher::<fjr_msgs::Float64MultiArray>(&mut node, &id, "terms", &q).unwrap();
    let diag_pub =
        topics::publisher::<fjr_msgs::DiagnosticArray>(&mut node, &id, "/diagnostics", &q).unwrap();
    let mut clock_pub = ClockPublisher::new(&mut node, &id).unwrap();
    let done_pub = topics::publisher::<StringMsg>(&mut node, &id, "rust_done", &q).unwrap();
    let w_sub =
        topics::subscription::<WrenchStamped>(&mut node, &id, "from_rclpy/wrench", &q).unwrap();
    let js_sub =
        topics::subscription::<JointState>(&mut node, &id, "from_rclpy/joint_states", &q).unwrap();

    // Latched: published once, before any subscriber exists.
    mode_pub.publish(sample_mode()).unwrap();

    let mut child = Command::new(&python)
        .arg(&probe)
        .env("ROS_DOMAIN_ID", iso.domain.to_string())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", python.display()));
    let (tx, rx) = mpsc::channel::<String>();
    let stdout = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut stderr = child.stderr.take().unwrap();
    let err_thread = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });

    let mut from_probe: BTreeMap<String, Value> = BTreeMap::new();
    let (mut sim_time_ok, mut probe_done) = (false, false);
    let mut got_w: Option<WrenchStamped> = None;
    let mut got_js: Option<JointState> = None;
    let deadline = Instant::now() + Duration::from_secs(90);
    let mut status = None;
    while Instant::now() < deadline {
        // A full reliable window is not an error for us: WouldBlock just drops this sample.
        let _ = js_pub.publish(sample_joint_state());
        let _ = w_pub.publish(sample_wrench());
        let _ = terms_pub.publish(sample_terms());
        let _ = diag_pub.publish(sample_diagnostics());
        clock_pub.publish(sample_clock().clock);
        while let Ok(Some((m, _))) = w_sub.take() {
            got_w.get_or_insert(m);
        }
        while let Ok(Some((m, _))) = js_sub.take() {
            got_js.get_or_insert(m);
        }
        if got_w.is_some() && got_js.is_some() {
            let _ = done_pub.publish(StringMsg::from("done"));
        }
        while let Ok(line) = rx.try_recv() {
            let v: Value = serde_json::from_str(&line)
                .unwrap_or_else(|e| panic!("probe printed non-JSON {line:?}: {e}"));
            if let Some(t) = v.get("topic").and_then(Value::as_str) {
                from_probe.insert(t.to_owned(), v["msg"].clone());
            } else if v.get("sim_time_ns").is_some() {
                sim_time_ok = true;
            } else if v.get("done").is_some() {
                probe_done = true;
            }
        }
        if let Some(s) = child.try_wait().unwrap() {
            status = Some(s);
            // Drain what it printed before exiting.
            std::thread::sleep(Duration::from_millis(100));
            while let Ok(line) = rx.try_recv() {
                if line.contains("\"done\"") {
                    probe_done = true;
                }
            }
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let status = status.unwrap_or_else(|| {
        let _ = child.kill();
        child.wait().unwrap()
    });
    let stderr = err_thread.join().unwrap();
    assert!(
        status.success() && probe_done,
        "rclpy probe failed ({status}); stderr:\n{stderr}\nreceived: {from_probe:#?}"
    );

    eprintln!(
        "rclpy received {:?}; Rust received from rclpy: wrench {}, joint_states {}",
        from_probe.keys(),
        got_w.is_some(),
        got_js.is_some()
    );
    // Rust → rclpy, field by field.
    assert_eq!(
        from_probe["joint_states"],
        joint_state(&sample_joint_state())
    );
    assert_eq!(from_probe["wrench"], wrench_stamped(&sample_wrench()));
    assert_eq!(
        from_probe["mode"],
        string(&sample_mode()),
        "latched String via transient-local"
    );
    assert_eq!(from_probe["terms"], f64_multi_array(&sample_terms()));
    assert_eq!(
        from_probe["diagnostics"],
        diagnostic_array(&sample_diagnostics())
    );
    assert_eq!(from_probe["clock"], clock(&sample_clock()));
    assert!(
        sim_time_ok,
        "rclpy use_sim_time clock did not follow our rosgraph_msgs/Clock"
    );

    // rclpy → Rust, bit-exact.
    assert_eq!(
        wrench_stamped(&got_w.unwrap()),
        wrench_stamped(&rclpy_wrench())
    );
    assert_eq!(
        joint_state(&got_js.unwrap()),
        joint_state(&rclpy_joint_state())
    );
}
