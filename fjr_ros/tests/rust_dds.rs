//! Rust ↔ Rust over DDS (two Contexts in one process), each test in its own loopback-only
//! namespace and domain.

mod common;

use std::time::{Duration, Instant};

use common::*;
use fjr_msgs::{DiagnosticArray, Float64MultiArray, JointState, StringMsg, WrenchStamped};
use fjr_ros::mw::Subscription;
use fjr_ros::{
    context::{create_context, create_context_in_domain, latched_qos, state_qos},
    names::NodeIdentity,
    ros_args::RosArgs,
    sim_clock::{ClockFollower, ClockPublisher},
    topics,
};
use ros2_client::NodeOptions;

fn take_within<T: serde::de::DeserializeOwned + Send + 'static>(
    sub: &Subscription<T>,
    mut publish: impl FnMut(),
    timeout: Duration,
) -> Option<T> {
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        publish();
        if let Ok(Some((m, _))) = sub.take() {
            return Some(m);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}

#[test]
fn all_types_and_latch_between_two_contexts() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let t = Duration::from_secs(20);
    let args = RosArgs::parse([
        "t",
        "--ros-args",
        "-r",
        "__ns:=/rr",
        "-r",
        "state:=/remapped/state",
    ])
    .unwrap();
    let ctx_a = create_context_in_domain(iso.domain).unwrap();
    let ctx_b = create_context_in_domain(iso.domain).unwrap();
    let id_a = NodeIdentity::from_args(&args, "a", "/").unwrap();
    let id_b = NodeIdentity::from_args(&args, "b", "/").unwrap();
    let mut a = fjr_ros::mw::Node::Dds(
        ctx_a
            .new_node(
                id_a.node_name().unwrap(),
                NodeOptions::new().enable_rosout(false),
            )
            .unwrap(),
    );
    let mut b = fjr_ros::mw::Node::Dds(
        ctx_b
            .new_node(
                id_b.node_name().unwrap(),
                NodeOptions::new().enable_rosout(false),
            )
            .unwrap(),
    );
    let q = state_qos();

    // Latched first, subscriber created later.
    let mode_pub = topics::publisher::<StringMsg>(&mut a, &id_a, "mode", &latched_qos()).unwrap();
    mode_pub.publish(sample_mode()).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let mode_sub =
        topics::subscription::<StringMsg>(&mut b, &id_b, "mode", &latched_qos()).unwrap();
    assert_eq!(take_within(&mode_sub, || {}, t), Some(sample_mode()));

    // "state" is remapped to an absolute name for both nodes.
    let js_pub = topics::publisher::<JointState>(&mut a, &id_a, "state", &q).unwrap();
    let js_sub = topics::subscription::<JointState>(&mut b, &id_b, "/remapped/state", &q).unwrap();
    let got = take_within(&js_sub, || drop(js_pub.publish(sample_joint_state())), t).unwrap();
    assert_eq!(joint_state(&got), joint_state(&sample_joint_state()));

    let w_pub = topics::publisher::<WrenchStamped>(&mut a, &id_a, "wrench", &q).unwrap();
    let w_sub = topics::subscription::<WrenchStamped>(&mut b, &id_b, "wrench", &q).unwrap();
    assert_eq!(
        take_within(&w_sub, || drop(w_pub.publish(sample_wrench())), t),
        Some(sample_wrench())
    );

    let f_pub = topics::publisher::<Float64MultiArray>(&mut a, &id_a, "~/terms", &q).unwrap();
    let f_sub =
        topics::subscription::<Float64MultiArray>(&mut b, &id_b, "/rr/a/terms", &q).unwrap();
    let got = take_within(&f_sub, || drop(f_pub.publish(sample_terms())), t).unwrap();
    assert_eq!(got.labelled_field("θ_d"), Some(&[3.0, 4.0][..]));

    let d_pub = topics::publisher::<DiagnosticArray>(&mut a, &id_a, "/diagnostics", &q).unwrap();
    let d_sub = topics::subscription::<DiagnosticArray>(&mut b, &id_b, "/diagnostics", &q).unwrap();
    assert_eq!(
        take_within(&d_sub, || drop(d_pub.publish(sample_diagnostics())), t),
        Some(sample_diagnostics())
    );

    let mut clock_pub = ClockPublisher::new(&mut a, &id_a).unwrap();
    let mut follower = ClockFollower::new(&mut b, &id_b).unwrap();
    let end = Instant::now() + t;
    while follower.poll().is_none() && Instant::now() < end {
        assert!(clock_pub.publish(sample_clock().clock));
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(follower.latest(), Some(sample_clock().clock));
}

#[test]
fn ros_domain_id_is_honoured() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    // Single-threaded child: changing the environment is safe here.
    std::env::set_var("ROS_DOMAIN_ID", "abc");
    let e = create_context()
        .err()
        .expect("invalid ROS_DOMAIN_ID must fail");
    assert_eq!(
        e.to_string(),
        "ROS_DOMAIN_ID='abc' is invalid: expected an integer in 0..=232 (or unset/empty for 0)"
    );
    std::env::set_var("ROS_DOMAIN_ID", "233");
    assert!(create_context().is_err());
    std::env::set_var("ROS_DOMAIN_ID", iso.domain.to_string());
    let ctx = create_context().unwrap();
    assert_eq!(ctx.domain_id(), iso.domain);
    std::env::set_var("ROS_DOMAIN_ID", "");
    assert_eq!(create_context().unwrap().domain_id(), 0);

    // Domains are separate: a subscriber in another domain hears nothing.
    let id = NodeIdentity::from_args(&RosArgs::default(), "p", "/").unwrap();
    let mut p = fjr_ros::mw::Node::Dds(
        ctx.new_node(
            id.node_name().unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap(),
    );
    let other = create_context_in_domain(iso.second_domain()).unwrap();
    let id2 = NodeIdentity::from_args(&RosArgs::default(), "s", "/").unwrap();
    let mut s = fjr_ros::mw::Node::Dds(
        other
            .new_node(
                id2.node_name().unwrap(),
                NodeOptions::new().enable_rosout(false),
            )
            .unwrap(),
    );
    let same = create_context_in_domain(iso.domain).unwrap();
    let id3 = NodeIdentity::from_args(&RosArgs::default(), "s3", "/").unwrap();
    let mut s3 = fjr_ros::mw::Node::Dds(
        same.new_node(
            id3.node_name().unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap(),
    );
    let q = state_qos();
    let publ = topics::publisher::<StringMsg>(&mut p, &id, "/x", &q).unwrap();
    let sub_other = topics::subscription::<StringMsg>(&mut s, &id2, "/x", &q).unwrap();
    let sub_same = topics::subscription::<StringMsg>(&mut s3, &id3, "/x", &q).unwrap();
    let got = take_within(
        &sub_same,
        || drop(publ.publish(StringMsg::from("hi"))),
        Duration::from_secs(20),
    );
    assert_eq!(got, Some(StringMsg::from("hi")));
    // By now the same-domain reader matched long ago; the other domain must still be silent.
    std::thread::sleep(Duration::from_millis(500));
    assert!(matches!(sub_other.take(), Ok(None)));
}
