//! Parameters of a ros2-client node, declared through `fjr_ros::params_bridge`, driven from rclpy
//! through the standard services (what `ros2 param set/get/list/describe` do).

use std::{path::PathBuf, process::Command, time::Duration};

use fjr_core::params::ParamValue;
use fjr_ros::{
    context::create_context_in_domain, isolation::isolate_or_reexec, names::NodeIdentity,
    params_bridge::node_options_with_param_channel, ros_args::RosArgs,
};
use serde_json::{json, Value};

const DOMAIN: u16 = 46;

fn validator(name: &str, v: &ParamValue) -> Result<(), String> {
    match (name, v) {
        ("gain", ParamValue::Double(g)) if *g > 0.0 && g.is_finite() => Ok(()),
        ("gain", v) => Err(format!("parameter 'gain' = {v:?}: must be finite and > 0")),
        ("robot.joints", ParamValue::Integer(2)) => Ok(()),
        ("robot.joints", _) => Err("parameter 'robot.joints' is read-only".into()),
        _ => Ok(()),
    }
}

#[test]
fn rclpy_sets_gets_and_is_refused_with_reasons() {
    if !isolate_or_reexec("rclpy_sets_gets_and_is_refused_with_reasons") {
        return;
    }
    let python = PathBuf::from(
        std::env::var("FJR_PYTHON").unwrap_or_else(|_| "/work/.venv/bin/python".into()),
    );
    assert!(
        python.exists(),
        "rclpy python not found at {} (set FJR_PYTHON)",
        python.display()
    );
    let probe = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/rclpy_params_probe.py");

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let ctx = create_context_in_domain(DOMAIN).unwrap();
    let args = RosArgs::parse(["t", "--ros-args", "-r", "__ns:=/fjr_params"]).unwrap();
    let id = NodeIdentity::from_args(&args, "param_node", "/").unwrap();
    let decls = vec![
        ("gain".to_string(), ParamValue::Double(1.0)),
        ("robot.joints".to_string(), ParamValue::Integer(2)),
        ("mode".to_string(), ParamValue::String("motor_pd".into())),
    ];
    let (opts, rx) = node_options_with_param_channel(decls, validator).unwrap();
    let mut node = ctx
        .new_node(id.node_name().unwrap(), opts.enable_rosout(false))
        .unwrap();
    // The set action ran once per declared parameter at creation (name order).
    let initial: Vec<_> = rx.try_iter().collect();
    assert_eq!(
        initial,
        vec![
            ("gain".to_string(), ParamValue::Double(1.0)),
            ("mode".to_string(), ParamValue::String("motor_pd".into())),
            ("robot.joints".to_string(), ParamValue::Integer(2)),
        ]
    );
    rt.spawn(node.spinner().unwrap().spin());

    let out = Command::new(&python)
        .arg(&probe)
        .env("ROS_DOMAIN_ID", DOMAIN.to_string())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "probe failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    eprintln!("{}", serde_json::to_string_pretty(&r).unwrap());

    assert_eq!(r["set_ok"], json!({"successful": true, "reason": ""}));
    assert_eq!(
        r["set_bad_value"],
        json!({"successful": false, "reason": "parameter 'gain' = Double(-1.0): must be finite and > 0"})
    );
    assert_eq!(r["set_wrong_type"]["successful"], json!(false));
    assert_eq!(
        r["set_wrong_type"]["reason"],
        json!("Cannot change type of parameter 'gain' from Double to Integer.")
    );
    assert_eq!(
        r["set_undeclared"],
        json!({"successful": false, "reason": "Setting undeclared parameter 'nope' is not allowed."})
    );
    assert_eq!(
        r["set_read_only"],
        json!({"successful": false, "reason": "parameter 'robot.joints' is read-only"})
    );
    assert_eq!(r["get"][0]["double"], json!(2.5));
    assert_eq!(r["get"][1]["integer"], json!(2));
    assert_eq!(r["get"][2]["string"], json!("motor_pd"));
    assert_eq!(
        r["list"],
        json!(["gain", "mode", "robot.joints", "use_sim_time"])
    );
    // ros2-client cannot carry descriptors: this is what `ros2 param describe` shows.
    assert_eq!(
        r["describe_gain"]["description"],
        json!("(description missing, not implemented)")
    );
    assert_eq!(r["describe_gain"]["read_only"], json!(false));

    // Only the accepted value reached the node.
    std::thread::sleep(Duration::from_millis(50));
    let later: Vec<_> = rx.try_iter().collect();
    assert_eq!(later, vec![("gain".to_string(), ParamValue::Double(2.5))]);
    node.stop_spinner();
    drop(node);
    rt.shutdown_timeout(Duration::from_secs(1));
}
