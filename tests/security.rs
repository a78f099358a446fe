//! SROS2: both nodes in-process (`fjr::launch`, secured: one participant per node, in the enclaves
//! of a keystore made by the real sros2 from config/security/fjr.policy.xml), under Enforce, run
//! the paper scenario in lockstep (equal to `fjr sim` bit for bit) and in realtime; an enrolled
//! node whose permissions do not grant `fjr/torque_cmd` cannot command. Each test in its own
//! loopback-only namespace and domain. The node binaries, secured, with an rclpy intruder and a
//! capture of the loopback: tests/interop/test_security.py.

#[path = "../fjr_ros/tests/sros2/mod.rs"]
mod sros2;

use fjr::launch::{launch, resolve, LaunchOptions, LaunchResult};
use fjr_core::sim;
use fjr_msgs::JointState;
use fjr_ros::context::create_node_context_with;
use fjr_ros::names::NodeIdentity;
use fjr_ros::ros_args::RosArgs;
use fjr_ros::security::{Security, SecurityEnv};
use std::path::PathBuf;
use tokio::sync::watch;

const ENCLAVES: [&str; 3] = [
    fjr::launch::PLANT_ENCLAVE,
    fjr::launch::CONTROLLER_ENCLAVE,
    fjr::launch::MONITOR_ENCLAVE,
];
const OBSERVER: &str = "/fjr/observer";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn secured(domain: u16, name: &str, enclaves: &[&str]) -> PathBuf {
    let ks = sros2::keystore(&sros2::scratch(name), domain, enclaves);
    // fjr::launch reads the variables from the environment, as a user's shell sets them; every
    // test runs in a child process of its own (fjr_ros::isolated!), so this is its environment.
    std::env::set_var("ROS_SECURITY_ENABLE", "true");
    std::env::set_var("ROS_SECURITY_STRATEGY", "Enforce");
    std::env::set_var("ROS_SECURITY_KEYSTORE", &ks);
    ks
}

fn run(lockstep: bool, duration: f64, domain: u16) -> LaunchResult {
    let o = LaunchOptions {
        params_files: vec![root().join("config/paper.yaml")],
        lockstep,
        duration,
        domain: Some(domain),
        ..Default::default()
    };
    let p = resolve(&o).unwrap();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let (_tx, rx) = watch::channel(false);
    rt.block_on(launch(&o, p, rx)).unwrap()
}

#[test]
fn secured_lockstep_equals_the_offline_simulator_bit_for_bit() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    secured(iso.domain, "lockstep", &ENCLAVES);
    let r = run(true, 12.0, iso.domain);
    let (offline, div) = sim::run_collect(&r.scenario);
    assert!(div.is_none());
    println!(
        "controller {:?}\nplant {:?}",
        r.controller.counters, r.plant.counters
    );
    // The plant stepped every period of the offline run. The observer is a participant of its own
    // here (a secured participant delivers nothing to itself) and reads `fjr/controller/state`,
    // reliable keep-last 10, while lockstep runs as fast as the round trip: a loaded machine can
    // leave it more than 10 samples behind, and those are gone for it. So every sample it did
    // observe is compared with the offline sample of the same period, bit for bit.
    assert_eq!(r.plant.counters.steps as usize, offline.len());
    let by_t: std::collections::HashMap<u64, &sim::Sample> =
        offline.iter().map(|s| (s.t.to_bits(), s)).collect();
    let final_t = r.scenario.steps() as f64 * r.scenario.controller.dt;
    let mut compared = 0;
    for b in &r.samples {
        let Some(a) = by_t.get(&b.t.to_bits()) else {
            // Only the answer to the final state has no offline twin.
            assert_eq!(
                b.t, final_t,
                "a sample at t = {} that the offline run has not",
                b.t
            );
            continue;
        };
        compared += 1;
        for (x, y) in [
            (a.state.q, b.state.q),
            (a.state.dq, b.state.dq),
            (a.state.theta, b.state.theta),
            (a.state.dtheta, b.state.dtheta),
        ] {
            assert!(
                x.iter()
                    .zip(y.iter())
                    .all(|(u, v)| u.to_bits() == v.to_bits()),
                "state at t = {}: {x:?} vs {y:?}",
                a.t
            );
        }
        assert_eq!(a.out.mode, b.out.mode, "mode at t = {}", a.t);
    }
    assert!(compared > 0, "the observer saw no state");
    println!(
        "{compared} of {} periods observed, each equal to the offline run",
        offline.len()
    );
    assert_eq!(r.plant.counters.rejected_commands, 0);
    // A loaded machine can starve the plant past `state_timeout` (a stale event), but the stream
    // goes on with the next period: the observer is never restarted.
    assert_eq!(r.controller.counters.observer_restarts, 0);
}

#[test]
fn secured_realtime_runs_the_paper_scenario() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    secured(iso.domain, "realtime", &ENCLAVES);
    let r = run(false, 12.0, iso.domain);
    // Both force events of the paper scenario were seen through the secured participant: the
    // controller went to compliance and came back.
    let modes: Vec<_> = r.transitions.iter().map(|(_, m)| *m).collect();
    assert!(
        modes.contains(&fjr_core::controller::Mode::Compliance),
        "{:?}",
        r.transitions
    );
    assert!(r.plant.counters.commands > 0 && r.plant.counters.rejected_commands == 0);
    // How well it tracks in realtime depends on the machine's load (missed periods): measured by
    // scripts/bench, not asserted here.
    assert!(
        !r.samples.is_empty() && r.plant.latency.answered > 0,
        "{:?}",
        r.plant.latency
    );
}

/// The observer's grant reads the states but does not publish `fjr/torque_cmd`: RustDDS refuses
/// it the writer (access control's local check), so nothing it could say reaches the plant.
#[test]
fn enrolled_node_without_torque_cmd_permission_cannot_command() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let ks = sros2::keystore(&sros2::scratch("observer"), iso.domain, &[OBSERVER]);
    let env = SecurityEnv {
        enable: true,
        enforce: true,
        keystore: Some(ks),
        enclave_override: None,
    };
    let (ctx, s) =
        create_node_context_with(&env, Some(iso.domain), Some(OBSERVER), "observer").unwrap();
    assert!(matches!(s, Security::On { .. }), "{s:?}");
    let id = NodeIdentity::from_args(&RosArgs::default(), "fjr_observer", "/").unwrap();
    let mut node = fjr_ros::mw::Node::Dds(
        ctx.new_node(
            id.node_name().unwrap(),
            ros2_client::NodeOptions::new().enable_rosout(false),
        )
        .unwrap(),
    );
    // Granted: a reader of the states.
    fjr_ros::catalogue::JOINT_STATES
        .subscription(&mut node, &id)
        .expect("the observer may read joint_states");
    // Not granted: the command writer.
    let e = match fjr_ros::catalogue::TORQUE_CMD.publisher(&mut node, &id) {
        Ok(_) => panic!("an observer got a fjr/torque_cmd writer"),
        Err(e) => format!("{e:#}"),
    };
    log::warn!("denied as expected: {e}");
    assert!(e.contains("security"), "{e}");
    // A topic outside every grant is refused too (default DENY).
    let p = fjr_ros::topics::publisher::<JointState>(
        &mut node,
        &id,
        "/elsewhere",
        &fjr_ros::context::state_qos(),
    );
    assert!(p.is_err());
}
