//! Both nodes in-process over real DDS, in lockstep, each test in its own loopback-only network
//! namespace (re-executed under `unshare`) and its own ROS_DOMAIN_ID, both from
//! `fjr_ros::isolated!()` (see `fjr_ros::isolation`).

use fjr::launch::{launch, resolve, LaunchOptions, LaunchResult};
use fjr_core::controller::Mode;
use fjr_core::nalgebra::Vector2;
use fjr_core::sim;
use fjr_msgs::convert::wrench_stamped;
use fjr_msgs::{Clock, Time, WrenchStamped};
use fjr_ros::context::{clock_qos, state_qos};
use fjr_ros::names::NodeIdentity;
use fjr_ros::ros_args::RosArgs;
use fjr_ros::topics;
use std::path::PathBuf;
use tokio::sync::watch;

fn config(overlays: &[&str]) -> Vec<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut v = vec![root.join("config/paper.yaml")];
    v.extend(
        overlays
            .iter()
            .map(|o| root.join("config/scenarios").join(format!("{o}.yaml"))),
    );
    v
}

fn opts(overlays: &[&str], duration: f64, domain: u16) -> LaunchOptions {
    LaunchOptions {
        params_files: config(overlays),
        lockstep: true,
        duration,
        domain: Some(domain),
        ..Default::default()
    }
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

/// A helper node of the test itself (a user's script, a fake peer), in the root namespace.
fn side_node(ctx: &fjr_ros::mw::Context, name: &str) -> (NodeIdentity, fjr_ros::mw::Node) {
    let id = NodeIdentity::from_args(&RosArgs::default(), name, "/").unwrap();
    let node = ctx
        .new_node(
            id.node_name().unwrap(),
            ros2_client::NodeOptions::new().enable_rosout(false),
        )
        .unwrap();
    (id, node)
}

fn run(o: &LaunchOptions) -> LaunchResult {
    let p = resolve(o).unwrap();
    let rt = runtime();
    let (_tx, rx) = watch::channel(false);
    rt.block_on(launch(o, p, rx)).unwrap()
}

/// Runs `o` while a user's node `name` (a participant of its own) takes every `M` on `topic`
/// (reliable), until none has come for 1 s.
fn run_with_listener<M>(o: &LaunchOptions, name: &str, topic: &str) -> (LaunchResult, Vec<M>)
where
    M: fjr_msgs::RosMessage + serde::de::DeserializeOwned + Send + Sync + 'static,
{
    let p = resolve(o).unwrap();
    let rt = runtime();
    rt.block_on(async {
        let ctx: fjr_ros::mw::Context =
            fjr_ros::context::create_context_in_domain(o.domain.unwrap())
                .unwrap()
                .into();
        let (id, mut node) = side_node(&ctx, name);
        let sub = topics::subscription::<M>(&mut node, &id, topic, &state_qos()).unwrap();
        let collector = tokio::spawn(async move {
            let mut got = Vec::new();
            while let Ok(Ok((m, _))) =
                tokio::time::timeout(std::time::Duration::from_secs(1), sub.async_take()).await
            {
                got.push(m);
            }
            got
        });
        let (_tx, rx) = watch::channel(false);
        let r = launch(o, p, rx).await.unwrap();
        let got = collector.await.unwrap();
        drop(node);
        (r, got)
    })
}

#[test]
fn lockstep_regulation_converges_to_q_d() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let r = run(&opts(&["regulation"], 6.0, iso.domain));
    let missing: Vec<usize> = (0..=6000)
        .filter(|&k| !r.samples.iter().any(|s| (s.t / 1e-3).round() as usize == k))
        .collect();
    assert!(
        missing.is_empty() && r.samples.len() == 6001,
        "every state answered and observed: {} samples, missing k = {missing:?}",
        r.samples.len()
    );
    assert!(r.metrics.final_error_norm < 1e-3, "{}", r.metrics.table());
    assert!(
        r.metrics
            .settling_time
            .iter()
            .all(|t| t.is_some_and(|t| t < 4.0)),
        "{}",
        r.metrics.table()
    );
    assert_eq!(r.mode_topic, vec![Mode::VibrationSuppression]);
    assert_eq!(r.plant.counters.rejected_commands, 0);
    // A plant starved past `state_timeout` on a loaded machine makes the states stale on the
    // controller's clock, but lockstep goes on with the next period: never an observer restart.
    assert_eq!(
        r.controller.counters.observer_restarts, 0,
        "{:?}",
        r.controller
    );
}

/// Every latency quantile is there, positive, and median ≤ p99 ≤ p99.9 ≤ max.
fn assert_quantiles_ordered(l: &fjr_plant_node::latency::LatencySummary) {
    let q = [l.median_us, l.p99_us, l.p999_us, l.max_us].map(Option::unwrap);
    assert!(q[0] > 0.0 && q.windows(2).all(|w| w[0] <= w[1]), "{l:?}");
}

/// The plant measures, in the loop, the time from publishing each state to receiving the command
/// that answers it. Lockstep never steps unanswered: every state of the run is answered and none
/// misses its period; the quantiles are ordered.
#[test]
fn lockstep_measures_state_to_command_latency_of_every_state() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let r = run(&opts(&["regulation"], 1.0, iso.domain));
    let l = r.plant.latency;
    // states k = 0..=1000, the final one included (its answer is awaited at the end)
    assert_eq!((l.states, l.answered, l.missed), (1001, 1001, 0), "{l:?}");
    assert_quantiles_ordered(&l);
}

/// In realtime the same figures come from the wall-clock loop, counted from the first answer on
/// (before it the plant is braked): every state is published once, answered states are at most
/// the states, and a state whose answer was not there when the next went out is counted missed.
#[test]
fn realtime_measures_state_to_command_latency_and_missed_periods() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let mut o = opts(&["regulation"], 2.0, iso.domain);
    o.lockstep = false;
    let r = run(&o);
    let l = r.plant.latency;
    // counted from the first answer (the brake release) on: one state per step, and the state
    // that was answered first
    assert_eq!(l.states, r.plant.counters.steps + 1, "{l:?}");
    assert!(l.answered > 0 && l.answered <= l.states, "{l:?}");
    assert!(l.missed < l.states, "{l:?}");
    assert_quantiles_ordered(&l);
    // The launch stops the controller with the plant's normal end, before it could take the end
    // for a silent plant ("no state for 0.100 s").
    assert_eq!(r.controller.counters.stale_events, 0, "{:?}", r.controller);
}

#[test]
fn lockstep_force_event_switches_to_compliance_and_back() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let r = run(&opts(&[], 11.0, iso.domain));
    let m = &r.metrics;
    let exceed = m.force_first_exceeds_radius.unwrap();
    let comp = r
        .transitions
        .iter()
        .find(|(_, m)| *m == Mode::Compliance)
        .expect("never compliant")
        .0;
    assert!(
        comp >= exceed && comp - exceed <= 0.1,
        "compliance at {comp}, |f| > R at {exceed}"
    );
    let inside = m.force_last_back_inside.unwrap();
    let back = r
        .transitions
        .iter()
        .rev()
        .find(|(_, m)| *m == Mode::VibrationSuppression)
        .unwrap()
        .0;
    assert!(
        back > inside && back - inside <= 0.2,
        "back at {back}, force inside at {inside}"
    );
    // The mode topic told the same story.
    let seq: Vec<Mode> = r
        .mode_topic
        .iter()
        .copied()
        .filter(|m| *m != Mode::Transition)
        .collect();
    assert_eq!(
        seq,
        vec![
            Mode::VibrationSuppression,
            Mode::Compliance,
            Mode::VibrationSuppression
        ]
    );
    // Pushed away, then returning towards q_d.
    let err = |t: f64| {
        r.samples
            .iter()
            .find(|s| s.t >= t)
            .map(|s| (s.state.q - r.scenario.controller.q_d).norm())
            .unwrap()
    };
    assert!(m.max_excursion_during_events.unwrap() > 0.2);
    let peak_after = r
        .samples
        .iter()
        .filter(|s| s.t > 8.5)
        .map(|s| (s.state.q - r.scenario.controller.q_d).norm())
        .fold(0.0, f64::max);
    assert!(
        err(11.0) < 0.5 * peak_after,
        "error {} at the end vs peak {peak_after} after the event",
        err(11.0)
    );
}

#[test]
fn lockstep_over_dds_matches_the_offline_simulator() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let o = opts(&[], 12.0, iso.domain);
    let r = run(&o);
    let (offline, div) = sim::run_collect(&r.scenario);
    assert!(div.is_none());
    assert!(r.samples.len() >= offline.len());
    let mut max_dq = 0.0f64;
    for (a, b) in offline.iter().zip(&r.samples) {
        assert_eq!(a.t, b.t, "the same sample times");
        max_dq = max_dq
            .max((a.state.q - b.state.q).amax())
            .max((a.state.theta - b.state.theta).amax());
        assert_eq!(a.out.mode, b.out.mode, "mode at t = {}", a.t);
    }
    assert!(max_dq < 1e-9, "max |Δq|, |Δθ| = {max_dq:e}");
}

#[test]
fn wrench_injected_by_a_third_node_causes_the_transition() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let mut o = opts(&["regulation"], 8.0, iso.domain);
    // The pusher paces itself on the /clock ticks it sees. With the intra-process control stream
    // a lockstep second passes in about 70 ms, and under the load of the other tests the pusher
    // once saw too few ticks of [4, 5) s; the DDS-only pair (half as fast) leaves it time.
    o.intra_process = false;
    let p = resolve(&o).unwrap();
    let rt = runtime();
    let r = rt.block_on(async {
        // A third node, like a user's script: it follows /clock and pushes the tip with 3 N from
        // t = 4 s to 5 s of simulated time.
        let ctx: fjr_ros::mw::Context = fjr_ros::context::create_context_in_domain(iso.domain)
            .unwrap()
            .into();
        let (id, mut node) = side_node(&ctx, "pusher");
        let clock = topics::subscription::<Clock>(&mut node, &id, "/clock", &clock_qos()).unwrap();
        let push =
            topics::publisher::<WrenchStamped>(&mut node, &id, "fjr/wrench_cmd", &state_qos())
                .unwrap();
        let (_tx, rx) = watch::channel(false);
        let pusher = tokio::spawn(async move {
            let mut last_sent = -1.0;
            let mut sent = 0u32;
            loop {
                let Ok((c, _)) = clock.async_take().await else {
                    continue;
                };
                let t = c.clock.as_secs_f64();
                if (4.0..5.0).contains(&t) && t - last_sent >= 0.01 {
                    push.publish(wrench_stamped(Time::ZERO, "", &Vector2::new(0.0, -3.0)))
                        .unwrap();
                    last_sent = t;
                    sent += 1;
                }
                if t >= 7.9 {
                    return sent;
                }
            }
        });
        let r = launch(&o, p, rx).await.unwrap();
        let sent = pusher.await.unwrap();
        drop(node);
        (r, sent)
    });
    let (r, sent) = r;
    assert!(sent > 50, "the pusher sent {sent} wrenches");
    assert!(r.plant.counters.wrenches > 50, "{:?}", r.plant.counters);
    let comp = r
        .transitions
        .iter()
        .find(|(_, m)| *m == Mode::Compliance)
        .expect("never compliant")
        .0;
    assert!((4.0..4.2).contains(&comp), "compliance at {comp}");
    let back = r
        .transitions
        .iter()
        .rev()
        .find(|(_, m)| *m == Mode::VibrationSuppression)
        .unwrap()
        .0;
    assert!(
        back > 5.0 && back < 6.0,
        "back to vibration suppression at {back}"
    );
    // The measured force seen by the controller is the injected one.
    let s = r.samples.iter().find(|s| s.t >= 4.5).unwrap();
    assert_eq!(s.f_e, Vector2::new(0.0, -3.0));
    assert!(r.metrics.final_error_norm < 0.2, "{}", r.metrics.table());
}

#[test]
fn plant_with_use_sim_time_follows_an_external_clock() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let mut o = opts(&["regulation"], 2.0, iso.domain);
    o.lockstep = false;
    o.plant_overrides = vec![("use_sim_time".into(), "true".into())];
    let p = resolve(&o).unwrap();
    let rt = runtime();
    let (r, published) = rt.block_on(async {
        // An external clock (as Gazebo or `ros2 bag play --clock` would be) starting at 100 s and
        // advancing in 10 ms ticks.
        let ctx: fjr_ros::mw::Context = fjr_ros::context::create_context_in_domain(iso.domain)
            .unwrap()
            .into();
        let (id, mut node) = side_node(&ctx, "external_clock");
        let mut clock = fjr_ros::sim_clock::ClockPublisher::new(&mut node, &id).unwrap();
        let (stop_tx, mut stop_rx) = watch::channel(false);
        let ticker = tokio::spawn(async move {
            let mut k = 0u64;
            let mut iv = tokio::time::interval(std::time::Duration::from_millis(2));
            loop {
                tokio::select! {
                    _ = iv.tick() => {}
                    _ = stop_rx.changed() => break,
                }
                assert!(clock.publish(Time::from_nanos(100_000_000_000 + k * 10_000_000)));
                k += 1;
            }
            drop(clock); // endpoints before their node
            drop(node);
            k
        });
        let (_tx, rx) = watch::channel(false);
        let r = launch(&o, p, rx).await.unwrap();
        stop_tx.send(true).unwrap();
        let k = ticker.await.unwrap();
        (r, k)
    });
    assert!(
        (r.plant.t - 2.0).abs() < 1e-9,
        "the plant reached t = {}",
        r.plant.t
    );
    assert!(published > 200, "{published} clock ticks");
    // Every observed state carries an external clock time: 100 s + a multiple of 10 ms.
    assert!(r.samples.len() > 100);
    for s in &r.samples {
        let ticks = s.t / 0.01;
        assert!(
            (ticks - ticks.round()).abs() < 1e-6,
            "stamp offset {} is not on the external clock's 10 ms grid",
            s.t
        );
    }
}

/// Waits (with a deadline) until the plant's /diagnostics message satisfies `pred`.
async fn wait_for_plant_diag(
    sub: &fjr_ros::mw::Subscription<fjr_msgs::DiagnosticArray>,
    what: &str,
    pred: impl Fn(&fjr_msgs::DiagnosticStatus) -> bool,
) -> fjr_msgs::DiagnosticStatus {
    let deadline = std::time::Duration::from_secs(20);
    tokio::time::timeout(deadline, async {
        loop {
            let Ok((d, _)) = sub.async_take().await else {
                continue;
            };
            if let Some(s) = d
                .status
                .into_iter()
                .find(|s| s.name.starts_with("fjr_plant_node") && pred(s))
            {
                return s;
            }
        }
    })
    .await
    .unwrap_or_else(|_| panic!("plant diagnostics never showed: {what}"))
}

fn diag_value<'a>(s: &'a fjr_msgs::DiagnosticStatus, key: &str) -> &'a str {
    s.values
        .iter()
        .find(|kv| kv.key == key)
        .map(|kv| kv.value.as_str())
        .unwrap_or("")
}

#[test]
fn plant_watchdog_brakes_when_the_controller_dies_and_recovers_when_it_returns() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let mut o = opts(&["regulation"], 60.0, iso.domain);
    o.lockstep = false;
    o.plant_overrides = vec![("diagnostics_period".into(), "0.05".into())];
    let p = resolve(&o).unwrap();
    let rt = runtime();
    rt.block_on(async {
        use fjr_controller_node::node::ControllerNode;
        use fjr_plant_node::node::PlantNode;
        let ctx: fjr_ros::mw::Context = fjr_ros::context::create_context_in_domain(iso.domain)
            .unwrap()
            .into();
        let id = |n: &str| NodeIdentity::from_args(&RosArgs::default(), n, "/").unwrap();
        let (_, mut obs) = side_node(&ctx, "observer");
        let diag = topics::subscription::<fjr_msgs::DiagnosticArray>(
            &mut obs,
            &id("observer"),
            "/diagnostics",
            &state_qos(),
        )
        .unwrap();

        let (plant_stop_tx, plant_stop) = watch::channel(false);
        let plant = PlantNode::new(&ctx, id("fjr_plant_node"), p.plant.clone()).unwrap();
        let plant_task = tokio::spawn(plant.run(plant_stop, None));
        wait_for_plant_diag(&diag, "braked before any command", |s| {
            diag_value(s, "phase").starts_with("braked")
        })
        .await;

        // A controller comes, runs a while, and dies.
        let (c1_tx, c1_rx) = watch::channel(false);
        let c1 = tokio::spawn(
            ControllerNode::new(&ctx, id("fjr_controller_node"), p.controller.clone())
                .unwrap()
                .run(c1_rx),
        );
        let running = wait_for_plant_diag(&diag, "running", |s| {
            diag_value(s, "phase") == "running"
                && diag_value(s, "steps").parse::<u64>().unwrap_or(0) > 200
        })
        .await;
        assert_eq!(diag_value(&running, "watchdog_trips"), "0");
        c1_tx.send(true).unwrap();
        c1.await.unwrap().unwrap();
        let tripped = wait_for_plant_diag(&diag, "watchdog", |s| {
            diag_value(s, "phase").starts_with("watchdog")
        })
        .await;
        assert_eq!(tripped.level, fjr_msgs::DiagnosticStatus::ERROR);
        assert_eq!(diag_value(&tripped, "watchdog_trips"), "1");

        // Another controller takes over: the plant runs again.
        let (c2_tx, c2_rx) = watch::channel(false);
        let c2 = tokio::spawn(
            ControllerNode::new(&ctx, id("fjr_controller_node"), p.controller.clone())
                .unwrap()
                .run(c2_rx),
        );
        wait_for_plant_diag(&diag, "running again", |s| {
            diag_value(s, "phase") == "running"
        })
        .await;
        c2_tx.send(true).unwrap();
        c2.await.unwrap().unwrap();
        wait_for_plant_diag(&diag, "second trip", |s| {
            diag_value(s, "watchdog_trips") == "2"
        })
        .await;
        plant_stop_tx.send(true).unwrap();
        let summary = plant_task.await.unwrap().unwrap();
        assert_eq!(summary.counters.watchdog_trips, 2, "{summary:?}");
        assert_eq!(summary.phase, fjr_plant_node::logic::Phase::Watchdog);
        drop(diag);
        drop(obs);
    });
}

#[test]
fn bad_torque_commands_are_rejected_counted_and_never_integrated() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let mut o = opts(&["regulation"], 60.0, iso.domain);
    o.plant_overrides = vec![("diagnostics_period".into(), "0.05".into())];
    let p = resolve(&o).unwrap();
    let rt = runtime();
    rt.block_on(async {
        use fjr_msgs::JointState;
        use fjr_plant_node::node::PlantNode;
        let ctx: fjr_ros::mw::Context = fjr_ros::context::create_context_in_domain(iso.domain)
            .unwrap()
            .into();
        let id = |n: &str| NodeIdentity::from_args(&RosArgs::default(), n, "/").unwrap();
        // The test plays the controller.
        let (_, mut me) = side_node(&ctx, "fake_controller");
        let states = topics::subscription::<JointState>(
            &mut me,
            &id("fake_controller"),
            "joint_states",
            &state_qos(),
        )
        .unwrap();
        let cmd = topics::publisher::<JointState>(
            &mut me,
            &id("fake_controller"),
            "fjr/torque_cmd",
            &state_qos(),
        )
        .unwrap();
        let diag = topics::subscription::<fjr_msgs::DiagnosticArray>(
            &mut me,
            &id("fake_controller"),
            "/diagnostics",
            &state_qos(),
        )
        .unwrap();
        let (stop_tx, stop) = watch::channel(false);
        let plant = PlantNode::new(&ctx, id("fjr_plant_node"), p.plant.clone()).unwrap();
        let task = tokio::spawn(plant.run(stop, None));
        let (first, _) = states.async_take().await.unwrap();
        let stamp = first.header.stamp;
        assert_eq!(stamp, Time::ZERO, "lockstep starts at t = 0");
        // Every bad command must reach the plant, but a volatile sample written before our writer
        // has matched the plant's reader is lost. So first prove the link: a well-formed command
        // for another period is counted as stale and otherwise ignored; repeat it until the plant
        // reports one.
        let probe =
            fjr_msgs::convert::torque_command(Time::from_nanos(999_000_000), &Vector2::zeros());
        tokio::time::timeout(std::time::Duration::from_secs(20), async {
            loop {
                cmd.publish(probe.clone()).unwrap();
                let got =
                    tokio::time::timeout(std::time::Duration::from_millis(100), diag.async_take());
                if let Ok(Ok((d, _))) = got.await {
                    let plant = d
                        .status
                        .iter()
                        .find(|s| s.name.starts_with("fjr_plant_node"));
                    if plant.is_some_and(|s| !matches!(diag_value(s, "stale_commands"), "" | "0")) {
                        return;
                    }
                }
            }
        })
        .await
        .expect("the plant never heard our command writer");
        let good = fjr_msgs::convert::torque_command(stamp, &Vector2::new(24.0, 3.0));
        let mut nan = good.clone();
        nan.effort[1] = f64::NAN;
        let mut short = good.clone();
        short.effort.pop();
        let mut names = good.clone();
        names.name = vec!["shoulder".into(), "elbow".into()];
        let mut inf = good.clone();
        inf.effort[0] = f64::INFINITY;
        for bad in [nan, short, names, inf] {
            cmd.publish(bad).unwrap();
        }
        let s = wait_for_plant_diag(&diag, "4 rejected commands", |s| {
            diag_value(s, "rejected_torque_commands") == "4"
        })
        .await;
        assert_eq!(
            diag_value(&s, "steps"),
            "0",
            "a rejected command must not advance the plant"
        );
        assert_eq!(diag_value(&s, "torque_commands"), "0");
        assert!(
            diag_value(&s, "phase").starts_with("braked"),
            "still braked: {}",
            diag_value(&s, "phase")
        );
        // The valid answer is applied: the plant advances to t = 1 ms.
        cmd.publish(good).unwrap();
        loop {
            let (js, _) = states.async_take().await.unwrap();
            if js.header.stamp > stamp {
                assert_eq!(js.header.stamp, Time::from_nanos(1_000_000));
                assert!(js.position.iter().all(|x| x.is_finite()));
                break;
            }
        }
        stop_tx.send(true).unwrap();
        let summary = task.await.unwrap().unwrap();
        assert_eq!(summary.counters.rejected_commands, 4);
        assert_eq!(summary.counters.commands, 1);
        drop((states, cmd, diag));
        drop(me);
    });
}

#[test]
fn ros2_control_output_carries_the_commanded_torque() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    // Realtime, 2 s: the stub, a participant of its own, matches the controller's writer only
    // after discovery, and a lockstep second of scenario time can be over by then (70 ms with the
    // intra-process control stream; once only 6 of its commands arrived).
    let mut o = opts(&["regulation"], 2.0, iso.domain);
    o.lockstep = false;
    o.controller_overrides = vec![("ros2_control.enabled".into(), "true".into())];
    let (r, got) = run_with_listener::<fjr_msgs::Float64MultiArray>(
        &o,
        "forward_command_controller_stub",
        "/effort_controller/commands",
    );
    let got: Vec<Vec<f64>> = got.into_iter().map(|m| m.data).collect();
    assert!(got.len() > 100, "received {} commands", got.len());
    let sent: Vec<[f64; 2]> = r
        .samples
        .iter()
        .map(|s| [s.out.tau.x, s.out.tau.y])
        .collect();
    for d in &got {
        assert_eq!(d.len(), 2);
        assert!(
            sent.contains(&[d[0], d[1]]),
            "{d:?} is not a torque the controller commanded"
        );
    }
}

#[test]
fn intra_process_lockstep_equals_the_dds_only_run_sample_for_sample() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let mut o = opts(&[], 8.0, iso.domain);
    let intra = run(&o);
    o.intra_process = false;
    let dds = run(&o);
    assert_eq!(intra.samples.len(), dds.samples.len());
    for (a, b) in intra.samples.iter().zip(&dds.samples) {
        assert_eq!(a.t, b.t);
        assert_eq!(a.state, b.state, "state at t = {}", a.t);
        assert_eq!(a.out.tau, b.out.tau, "command at t = {}", a.t);
        assert_eq!(a.out.mode, b.out.mode, "mode at t = {}", a.t);
    }
    assert_eq!(intra.transitions, dds.transitions);
    // Each command was taken once: its DDS copy was dropped, not counted as a second publisher's
    // or a repeat.
    let c = intra.plant.counters;
    assert_eq!(c.commands, c.steps, "{c:?}");
    assert_eq!((c.foreign_commands, c.rejected_commands), (0, 0), "{c:?}");
    assert_eq!(c, dds.plant.counters);
    assert_eq!(intra.controller.counters, dds.controller.counters);
}

#[test]
fn intra_process_keeps_the_control_stream_on_dds_for_everyone_else() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    // Realtime, 2 s: a user's subscriber in a participant of its own sees the commands once
    // discovery has matched it (see ros2_control_output_carries_the_commanded_torque).
    let mut o = opts(&["regulation"], 2.0, iso.domain);
    o.lockstep = false;
    assert!(o.intra_process, "the default");
    let (r, got) =
        run_with_listener::<fjr_msgs::JointState>(&o, "torque_cmd_listener", "/fjr/torque_cmd");
    assert!(got.len() > 100, "received {} commands", got.len());
    let sent: Vec<[f64; 2]> = r
        .samples
        .iter()
        .map(|s| [s.out.tau.x, s.out.tau.y])
        .collect();
    for m in &got {
        assert!(
            sent.contains(&[m.effort[0], m.effort[1]]),
            "{:?} is not a torque the controller commanded",
            m.effort
        );
    }
    let c = r.plant.counters;
    assert_eq!((c.foreign_commands, c.rejected_commands), (0, 0), "{c:?}");
}
