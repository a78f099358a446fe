//! Both nodes over Zenoh (`RMW_IMPLEMENTATION=rmw_zenoh_cpp`), through a Zenoh router this test
//! process runs (the zenoh crate in router mode, as `zenohd` runs it). Each test is in its own
//! loopback-only network namespace (`fjr_ros::isolated!()`), so the router takes rmw_zenoh's
//! default port and the nodes find it with the default session configuration, as a user's would.

use fjr::launch::{launch, resolve, LaunchOptions, LaunchResult};
use fjr_core::controller::Mode;
use fjr_core::sim;
use std::path::PathBuf;
use tokio::sync::watch;
use zenoh::Wait;

/// A Zenoh router on `tcp/127.0.0.1:7447` (where rmw_zenoh's default session looks for one), and
/// the environment of a user who chose rmw_zenoh. One per test process: tests that share a
/// process (and a network namespace) share the router, and their domains keep them apart (the
/// domain id is the first chunk of every key expression).
fn zenoh_world() {
    static ROUTER: std::sync::OnceLock<zenoh::Session> = std::sync::OnceLock::new();
    ROUTER.get_or_init(|| {
        let mut c = zenoh::Config::default();
        for (k, v) in [
            ("mode", r#""router""#),
            ("listen/endpoints", r#"["tcp/127.0.0.1:7447"]"#),
            ("scouting/multicast/enabled", "false"),
        ] {
            c.insert_json5(k, v).unwrap();
        }
        // Every test of this process sets the same value.
        std::env::set_var("RMW_IMPLEMENTATION", "rmw_zenoh_cpp");
        zenoh::open(c).wait().expect("a Zenoh router on 7447")
    });
}

fn opts(duration: f64, domain: u16) -> LaunchOptions {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    LaunchOptions {
        params_files: vec![root.join("config/paper.yaml")],
        lockstep: true,
        duration,
        domain: Some(domain),
        // The control stream over Zenoh, not handed over inside the process.
        intra_process: false,
        ..Default::default()
    }
}

fn run(o: &LaunchOptions) -> LaunchResult {
    let (_tx, rx) = watch::channel(false);
    run_until(o, rx)
}

/// `fjr launch` with `o` until its duration or `stop`.
fn run_until(o: &LaunchOptions, stop: watch::Receiver<bool>) -> LaunchResult {
    let p = resolve(o).unwrap();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(launch(o, p, stop)).unwrap()
}

/// The paper's push: position control, compliance while the force is outside the region, back.
const PUSHED_AND_BACK: [Mode; 3] = [
    Mode::VibrationSuppression,
    Mode::Compliance,
    Mode::VibrationSuppression,
];

/// The mode sequence without the transitions between modes.
fn modes(m: &[Mode]) -> Vec<Mode> {
    m.iter()
        .copied()
        .filter(|m| *m != Mode::Transition)
        .collect()
}

#[test]
fn lockstep_over_zenoh_matches_the_offline_simulator_bit_for_bit() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    zenoh_world();
    let r = run(&opts(12.0, iso.domain));
    let (offline, div) = sim::run_collect(&r.scenario);
    assert!(div.is_none());
    // every state the simulator has, answered (the launch also has the state at the end time)
    assert!(
        r.samples.len() >= offline.len(),
        "{} states",
        r.samples.len()
    );
    for (a, b) in offline.iter().zip(&r.samples) {
        assert_eq!(a.t, b.t, "the same sample times");
        assert_eq!(a.state.q, b.state.q, "q at t = {}", a.t);
        assert_eq!(a.state.theta, b.state.theta, "θ at t = {}", a.t);
        assert_eq!(a.out.tau, b.out.tau, "τ at t = {}", a.t);
        assert_eq!(a.out.mode, b.out.mode, "mode at t = {}", a.t);
    }
    // The paper's force event, and the mode topic as a subscriber on Zenoh saw it.
    assert_eq!(modes(&r.mode_topic), PUSHED_AND_BACK);
    assert_eq!(r.plant.counters.rejected_commands, 0);
    // Each step on its answer; a state whose answer was late is sent again and answered again
    // (the same command), so there may be more commands than steps, never fewer.
    assert!(r.plant.counters.commands >= r.plant.counters.steps);
}

#[test]
fn realtime_over_zenoh_reaches_compliance_and_comes_back() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    zenoh_world();
    let mut o = opts(11.0, iso.domain);
    o.lockstep = false;
    let r = run(&o);
    assert_eq!(
        modes(&r.mode_topic),
        PUSHED_AND_BACK,
        "transitions {:?}",
        r.transitions
    );
    let l = r.plant.latency;
    assert!(l.answered > 0 && l.answered <= l.states, "{l:?}");
    assert_eq!(r.plant.counters.rejected_commands, 0);
}

/// The six parameter services and their descriptors over Zenoh, from ros2-client's Zenoh
/// parameter client (rmw_zenoh's service keys): list, describe, get, a change that is accepted and
/// one that is refused with its rule.
#[test]
fn parameter_services_over_zenoh() {
    use ros2_client::{NodeName, NodeOptions, Parameter, ParameterValue};
    use std::time::{Duration, Instant};
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    zenoh_world();
    let mut o = opts(30.0, iso.domain);
    o.lockstep = false;
    let (stop_tx, stop) = watch::channel(false);
    let launched = std::thread::spawn(move || run_until(&o, stop));
    let (ctx, _) = fjr_ros::context::create_mw_context(Some(iso.domain), None, "test").unwrap();
    let fjr_ros::mw::Context::Zenoh(ctx) = ctx else {
        panic!("RMW_IMPLEMENTATION=rmw_zenoh_cpp gives a Zenoh context")
    };
    let me = ctx
        .inner()
        .new_node(
            NodeName::new("/", "param_client").unwrap(),
            NodeOptions::new()
                .enable_rosout(false)
                .start_parameter_services(false),
        )
        .unwrap();
    let plant = me
        .create_parameter_client(&NodeName::new("/", "fjr_plant_node").unwrap())
        .unwrap();
    let events_topic = me.create_topic(
        &ros2_client::Name::new("/", "parameter_events").unwrap(),
        ros2_client::MessageTypeName::new("rcl_interfaces", "ParameterEvent"),
        &fjr_ros::context::latched_qos(),
    );
    let events = me
        .create_subscription::<ros2_client::parameters::raw::ParameterEvent>(&events_topic, None)
        .unwrap();
    // The services answer once the node is up and discovered.
    let deadline = Instant::now() + Duration::from_secs(60);
    let names = loop {
        match plant.list_parameters(&[]) {
            Ok(n) if !n.is_empty() => break n,
            r => assert!(Instant::now() < deadline, "no answer: {r:?}"),
        }
    };
    assert!(names.iter().any(|n| n == "diagnostics_period"), "{names:?}");
    assert!(names.iter().any(|n| n == "model.stiffness"), "{names:?}");
    let d = plant.describe_parameters(&["diagnostics_period"]).unwrap();
    assert!(d[0].description.contains("Period of /diagnostics"), "{d:?}");
    let set = |v: f64| {
        plant
            .set_parameters([Parameter {
                name: "diagnostics_period".into(),
                value: ParameterValue::Double(v),
            }])
            .unwrap()
    };
    assert_eq!(set(0.05), vec![Ok(())]);
    // The change on /parameter_events, from the plant, as `ros2 param` and rqt expect it.
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        if let Ok(Some((e, _))) = events.try_take() {
            if e.node == "/fjr_plant_node"
                && e.changed_parameters
                    .iter()
                    .any(|p| p.name == "diagnostics_period")
            {
                break;
            }
        }
        assert!(
            Instant::now() < deadline,
            "no /parameter_events for the change"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(
        plant.get_parameters(&["diagnostics_period"]).unwrap(),
        vec![ParameterValue::Double(0.05)]
    );
    let refused = set(-1.0);
    assert!(
        matches!(&refused[..], [Err(r)] if r.contains("diagnostics_period")),
        "{refused:?}"
    );
    stop_tx.send(true).unwrap();
    launched.join().unwrap();
}

/// A latched topic over Zenoh, as rmw_zenoh's: a transient-local subscription made after the
/// publisher's last two samples gets the one its cache holds (the latch's depth is 1; the
/// subscription asks for as many as `fjr record`'s) with the publisher's gid and sequence number,
/// then the live ones, and the held one only once.
#[test]
fn a_late_latched_subscription_gets_the_held_sample_then_the_live_ones() {
    use fjr_msgs::StringMsg;
    use fjr_ros::context::{latched_qos, ToolNode};
    use fjr_ros::names::NodeIdentity;
    use fjr_ros::ros_args::RosArgs;
    use fjr_ros::topics::{publisher_abs, subscription_abs};
    use std::time::{Duration, Instant};
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    zenoh_world();
    // Each node in a session of its own, as two processes would have.
    let node = |name: &str| {
        let id = NodeIdentity::from_args(&RosArgs::default(), name, "/").unwrap();
        ToolNode::new(Some(iso.domain), &id).unwrap()
    };
    let mut a = node("latcher");
    let publisher = publisher_abs::<StringMsg>(&mut a.node, "/latched", &latched_qos()).unwrap();
    publisher.publish("first".into()).unwrap();
    publisher.publish("held".into()).unwrap();
    let mut b = node("late");
    let deep = latched_qos().history(ros2_client::qos::History::KeepLast { depth: 10000 });
    let late = subscription_abs::<StringMsg>(&mut b.node, "/latched", &deep).unwrap();
    let next = |what: &str| {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            if let Some(s) = late.take().unwrap() {
                return s;
            }
            assert!(Instant::now() < deadline, "no {what}");
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    let (m, info) = next("held sample");
    assert_eq!(m.data, "held");
    assert_eq!(info.sequence_number(), 2);
    assert_eq!(info.publisher_gid(), publisher.gid());
    // Live from now on: published until one arrives, so none is sent before the subscription is
    // heard; the held one does not come again.
    let deadline = Instant::now() + Duration::from_secs(30);
    let (m, info) = loop {
        publisher.publish("live".into()).unwrap();
        if let Some(s) = late.take().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "no live sample");
        std::thread::sleep(Duration::from_millis(5));
    };
    assert_eq!(m.data, "live");
    assert!(info.sequence_number() >= 3, "{info:?}");
}
