//! fjr's own parameter services (`fjr_ros::param_server`, no ros2-client spinner) driven from rclpy
//! through the standard services, as `ros2 param set/get/list/describe` do, with the accepted changes
//! arriving on `/parameter_events` and at the node.

use std::{path::PathBuf, process::Command};

use fjr_core::params::{DefaultValue, ParamError, ParamSet, ParamSpec, ParamType, Rule};
use fjr_ros::{
    context::create_context_in_domain,
    names::NodeIdentity,
    param_server::{node_options, ParamServer, ParamStore},
    ros_args::RosArgs,
};
use serde_json::{json, Value};

static SPECS: &[ParamSpec] = &[
    ParamSpec {
        name: "gain",
        ty: ParamType::Double,
        default: DefaultValue::Double(1.0),
        rule: Rule::Positive,
        unit: "N·m",
        runtime: true,
        doc: "A gain.",
    },
    ParamSpec {
        name: "mode",
        ty: ParamType::String,
        default: DefaultValue::Str("motor_pd"),
        rule: Rule::OneOf(&["motor_pd", "unified"]),
        unit: "",
        runtime: true,
        doc: "The law.",
    },
    ParamSpec {
        name: "robot.joints",
        ty: ParamType::Integer,
        default: DefaultValue::Integer(2),
        rule: Rule::AtLeast(1),
        unit: "",
        runtime: false,
        doc: "Number of joints.",
    },
];

fn check(_: &ParamSet) -> Result<(), ParamError> {
    Ok(())
}

fn python() -> PathBuf {
    let p = std::env::var_os("FJR_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python"));
    assert!(
        p.exists(),
        "rclpy python not found at {} (set FJR_PYTHON)",
        p.display()
    );
    p
}

#[test]
fn rclpy_sets_gets_describes_and_is_refused_with_reasons() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let probe = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/rclpy_params_probe.py");
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let ctx = create_context_in_domain(iso.domain).unwrap();
    let args = RosArgs::parse(["t", "--ros-args", "-r", "__ns:=/fjr_params"]).unwrap();
    let id = NodeIdentity::from_args(&args, "param_node", "/").unwrap();
    let (store, live, changes) =
        ParamStore::new(ParamSet::defaults(SPECS), check, id.fully_qualified_name());
    let mut node = fjr_ros::mw::Node::Dds(
        ctx.new_node(id.node_name().unwrap(), node_options().enable_rosout(false))
            .unwrap(),
    );
    let serving = {
        let _guard = rt.enter();
        ParamServer::new(&mut node, store).unwrap().spawn()
    };

    let out = Command::new(python())
        .arg(&probe)
        .env("ROS_DOMAIN_ID", iso.domain.to_string())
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

    let ok = json!({"successful": true, "reason": ""});
    assert_eq!(r["set_ok"], ok);
    assert_eq!(
        r["set_bad_value"],
        json!({"successful": false, "reason": "parameter 'gain' = -1.0: must be finite and > 0"})
    );
    assert_eq!(
        r["set_wrong_type"],
        json!({"successful": false, "reason": "parameter 'gain' = \"high\": expected double, got string (at runtime the type must match, as in rclcpp: write 10.0, not 10)"})
    );
    assert_eq!(r["set_undeclared"]["successful"], json!(false));
    assert!(
        r["set_undeclared"]["reason"]
            .as_str()
            .unwrap()
            .contains("unknown parameter 'nope'"),
        "{}",
        r["set_undeclared"]
    );
    let ro = r["set_read_only"]["reason"].as_str().unwrap();
    assert!(ro.contains("'robot.joints' is read-only"), "{ro}");
    assert_eq!(r["set_read_only_unchanged"], ok);
    // One refused parameter refuses its whole request, with reasons for each.
    assert_eq!(r["set_mixed"][0]["successful"], json!(false));
    assert!(r["set_mixed"][0]["reason"]
        .as_str()
        .unwrap()
        .contains("all or nothing"));
    assert!(r["set_mixed"][1]["reason"]
        .as_str()
        .unwrap()
        .contains("must be one of motor_pd, unified"));
    assert_eq!(r["set_atomically_mixed"]["successful"], json!(false));
    let why = r["set_atomically_mixed"]["reason"].as_str().unwrap();
    assert!(why.contains("'robot.joints' is read-only"), "{why}");
    assert_eq!(r["set_atomically_ok"], ok);
    assert_eq!(r["get"][0]["double"], json!(3.0));
    assert_eq!(r["get"][1]["integer"], json!(2));
    assert_eq!(r["get"][2]["string"], json!("unified"));
    assert_eq!(
        r["get"][3]["type"],
        json!(0),
        "an undeclared name is NOT_SET"
    );
    assert_eq!(r["list"], json!(["gain", "mode", "robot.joints"]));
    // The descriptors carry the declaration: what `ros2 param describe` shows.
    let gain = &r["describe"][0];
    assert_eq!(gain["description"], json!("A gain. Unit: N·m."));
    assert_eq!(gain["read_only"], json!(false));
    assert_eq!(gain["type"], json!(3));
    assert_eq!(
        gain["additional_constraints"],
        json!("must be finite and > 0")
    );
    assert_eq!(gain["floating_point_range"][0][0], json!(5e-324));
    let joints = &r["describe"][1];
    assert_eq!(joints["read_only"], json!(true));
    assert_eq!(joints["integer_range"], json!([[1, i64::MAX, 1]]));
    // Exactly the accepted changes were announced, one event per request, and reached the node.
    assert_eq!(
        r["events"],
        json!([[["gain", 2.5]], [["gain", 3.0], ["mode", "unified"]]])
    );
    assert_eq!(
        changes.try_iter().collect::<Vec<_>>(),
        ["gain", "gain", "mode"]
    );
    assert_eq!(live.snapshot().f64("gain"), 3.0);

    rt.block_on(serving.stop()); // the services' endpoints before their node
    drop(node);
    rt.shutdown_timeout(std::time::Duration::from_secs(1));
}
