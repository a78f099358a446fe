//! The controller's answer loop over the memory port: answers and repeats, stale states and their
//! return, a paused machine, bad messages, separate topics, a retune mid-run, diagnostics stamps,
//! stop and transport end. No network: states are scheduled on the port's clock.

use super::*;
use crate::port::{MemoryController, StateMsg};
use fjr_core::config::ScenarioParams;
use fjr_core::nalgebra::Vector2;
use fjr_core::params::{ParamSources, ParamValue};
use fjr_msgs::convert::{dynamic_joint_state, joint_state, wrench_stamped, PlantState, BASE_FRAME};
use fjr_ros::port::{Level, Received};
use std::path::PathBuf;

fn ms(x: f64) -> Duration {
    Duration::from_secs_f64(x * 1e-3)
}

fn params(ctrl: &[(&str, ParamValue)]) -> ScenarioParams {
    let paper = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/paper.yaml");
    let src = ParamSources::from_files(&[paper]).unwrap();
    let mut p = ScenarioParams::resolve(&src, "/").unwrap();
    for (name, v) in ctrl {
        p.controller.set(name, v).unwrap();
    }
    p
}

fn controller(p: &ScenarioParams) -> ControllerLoop<MemoryController> {
    ControllerLoop::new(
        MemoryController::default(),
        p.controller_settings().unwrap(),
    )
}

/// A plant state at period k: the arm moving a little, `f` at the tip.
fn state(k: i64, f: f64) -> PlantState {
    let x = k as f64 * 1e-3;
    PlantState {
        q: Vector2::new(0.1 + x, 0.2),
        dq: Vector2::new(0.5, 0.0),
        spring: Vector2::zeros(),
        theta: Vector2::new(0.12 + x, 0.21),
        dtheta: Vector2::new(0.5, 0.0),
        tau: Vector2::zeros(),
        f_e: Vector2::new(f, 0.0),
    }
}

fn stamp(k: i64) -> Time {
    Time::from_nanos_i64(k * 1_000_000)
}

fn dynamic(k: i64, f: f64) -> StateMsg {
    StateMsg::Dynamic(Received::ok(dynamic_joint_state(stamp(k), &state(k, f)), 1))
}

/// States k in `ks`, each arriving at k ms.
fn arrive_each(c: &mut ControllerLoop<MemoryController>, ks: impl Iterator<Item = i64>) {
    for k in ks {
        c.port.arrive(ms(k as f64), dynamic(k, 0.0));
    }
}

#[test]
fn each_state_is_answered_with_its_stamp_and_a_resent_state_with_the_same_command() {
    let p = params(&[]);
    let mut c = controller(&p);
    arrive_each(&mut c, 0..6);
    c.port.arrive(ms(6.5), dynamic(5, 0.0)); // the plant resends state 5
    c.port.base.stop_at = Some(ms(50.0));
    let summary = c.run().unwrap();
    let port = c.port();
    let stamps: Vec<i64> = port.commands.iter().map(|c| c.stamp.as_nanos()).collect();
    assert_eq!(stamps, [0, 1, 2, 3, 4, 5, 5].map(|k| k * 1_000_000));
    assert_eq!(port.commands[5].tau, port.commands[6].tau);
    assert_ne!(port.commands[4].tau, port.commands[5].tau);
    // Answered when the state arrived.
    assert!(port
        .commands
        .iter()
        .take(6)
        .enumerate()
        .all(|(k, c)| c.at == ms(k as f64)));
    // Users see each answer once.
    assert_eq!(port.answers.len(), 6);
    assert_eq!(summary.counters.answered, 6);
    assert_eq!(summary.counters.repeated, 1);
    assert!(port.base.entered_loop);
}

#[test]
fn a_silent_plant_makes_states_stale_and_their_return_restarts_the_observer() {
    let p = params(&[]);
    let mut c = controller(&p);
    arrive_each(&mut c, (0..300).chain(600..700));
    c.port.base.stop_at = Some(ms(800.0));
    let summary = c.run().unwrap();
    assert_eq!(summary.counters.stale_events, 1);
    assert_eq!(summary.counters.observer_restarts, 1);
    let port = c.port();
    assert_eq!(
        port.base
            .logged(Level::Warn, "no state for 0.100 s: stopped commanding")
            .len(),
        1
    );
    assert_eq!(
        port.base
            .logged(
                Level::Info,
                "states resumed: commanding again (observer restarted)"
            )
            .len(),
        1
    );
    assert_eq!(port.commands.len(), 400);
    // Stale from one state_timeout after the last state, within a housekeeping period.
    let warned = port
        .base
        .logs
        .borrow()
        .iter()
        .find(|(_, l, _)| *l == Level::Warn)
        .unwrap()
        .0;
    assert!(warned > ms(399.0) && warned <= ms(410.0), "{warned:?}");
    let status = &port
        .base
        .diagnostics
        .iter()
        .find(|(t, _, _)| *t > ms(400.0) && *t < ms(600.0));
    assert!(status.is_none() || status.unwrap().2.level == fjr_msgs::DiagnosticStatus::ERROR);
}

/// Each command's stamp and torque.
fn commanded(c: &ControllerLoop<MemoryController>) -> Vec<(Time, Vector2<f64>)> {
    c.port().commands.iter().map(|c| (c.stamp, c.tau)).collect()
}

/// A lockstep plant held off the CPU for 0.2 s while the controller ran (a loaded machine): the
/// controller goes stale on its own clock, but the stream goes on with the next period, so the
/// observer is kept and every command equals that of a run without the silence, bit for bit. The
/// same when the plant, its answer late, resends the last state first.
#[test]
fn a_stream_that_goes_on_with_the_next_period_after_a_silence_keeps_the_observer() {
    let p = params(&[]);
    let mut steady = controller(&p);
    arrive_each(&mut steady, 0..400);
    steady.port.base.stop_at = Some(ms(700.0));
    steady.run().unwrap();
    for resend in [false, true] {
        let mut held = controller(&p);
        arrive_each(&mut held, 0..300);
        if resend {
            held.port.arrive(ms(499.5), dynamic(299, 0.0));
        }
        for k in 300..400 {
            held.port.arrive(ms(k as f64 + 200.0), dynamic(k, 0.0));
        }
        held.port.base.stop_at = Some(ms(700.0));
        let s = held.run().unwrap();
        assert_eq!(
            (s.counters.stale_events, s.counters.observer_restarts),
            (1, 0)
        );
        assert_eq!(s.counters.repeated, u64::from(resend));
        let mut expected = commanded(&steady);
        if resend {
            expected.insert(300, expected[299]);
        }
        assert_eq!(commanded(&held), expected, "resend {resend}");
        let kept = "states resumed: commanding again (observer kept";
        assert_eq!(held.port().base.logged(Level::Info, kept).len(), 1);
    }
}

#[test]
fn a_paused_machine_does_not_make_states_stale() {
    let p = params(&[]);
    let mut c = controller(&p);
    // The machine stops for 150 ms (> state_timeout) at 0.2 s; states resume after it.
    c.port.base.pauses.push((ms(200.5), ms(150.0)));
    arrive_each(&mut c, (0..=200).chain(351..500));
    c.port.base.stop_at = Some(ms(600.0));
    let summary = c.run().unwrap();
    assert_eq!(summary.counters.stale_events, 0);
    assert!(c.port().base.logged(Level::Warn, "no state").is_empty());
    assert_eq!(summary.counters.answered, 201 + 149);
}

#[test]
fn bad_states_are_rejected_counted_and_never_answered() {
    let p = params(&[]);
    let mut c = controller(&p);
    arrive_each(&mut c, 0..5);
    let mut nan = dynamic_joint_state(stamp(5), &state(5, 0.0));
    nan.interface_values[0].values[0] = f64::NAN;
    let mut short = dynamic_joint_state(stamp(6), &state(6, 0.0));
    short.joint_names.pop();
    c.port
        .arrive(ms(5.0), StateMsg::Dynamic(Received::ok(nan, 1)));
    c.port
        .arrive(ms(6.0), StateMsg::Dynamic(Received::ok(short, 1)));
    c.port.arrive(
        ms(7.0),
        StateMsg::Joint(Received {
            msg: Err("unreadable sample".into()),
            publisher: 0,
        }),
    );
    c.port.base.stop_at = Some(ms(20.0));
    let summary = c.run().unwrap();
    assert_eq!(summary.counters.rejected, 3);
    assert_eq!(c.port().commands.len(), 5);
    let logged = c.port().base.logged(Level::Warn, "rejected message on ");
    assert_eq!(logged.len(), 3);
    assert!(logged[0].contains("dynamic_joint_states"), "{}", logged[0]);
    assert!(
        logged[2].contains("joint_states #3: unreadable sample"),
        "{}",
        logged[2]
    );
}

#[test]
fn separate_topics_are_matched_by_stamp_and_answered_as_the_whole_state() {
    let whole = {
        let p = params(&[]);
        let mut c = controller(&p);
        arrive_each(&mut c, 0..20);
        c.port.base.stop_at = Some(ms(30.0));
        c.run().unwrap();
        c.into_port().commands
    };
    let p = params(&[("state_input", ParamValue::String("separate_topics".into()))]);
    let mut c = controller(&p);
    for k in 0..20 {
        let s = state(k, 0.0);
        let at = ms(k as f64);
        let link = joint_state(stamp(k), &s.q, &s.dq, &s.spring);
        let motor = joint_state(stamp(k), &s.theta, &s.dtheta, &s.tau);
        let wrench = wrench_stamped(stamp(k), BASE_FRAME, &s.f_e);
        // In any order; the state is answered when its last part arrives.
        if k % 2 == 0 {
            c.port.arrive(at, StateMsg::Wrench(Received::ok(wrench, 1)));
            c.port.arrive(at, StateMsg::Motor(Received::ok(motor, 1)));
            c.port
                .arrive(at + ms(0.2), StateMsg::Joint(Received::ok(link, 1)));
        } else {
            c.port.arrive(at, StateMsg::Joint(Received::ok(link, 1)));
            c.port.arrive(at, StateMsg::Wrench(Received::ok(wrench, 1)));
            c.port
                .arrive(at + ms(0.2), StateMsg::Motor(Received::ok(motor, 1)));
        }
    }
    c.port.base.stop_at = Some(ms(30.0));
    c.run().unwrap();
    let parts = &c.port().commands;
    assert_eq!(parts.len(), 20);
    for (a, b) in whole.iter().zip(parts) {
        assert_eq!(a.stamp, b.stamp);
        assert_eq!(a.tau, b.tau);
        assert_eq!(b.at, a.at + ms(0.2));
    }
}

#[test]
fn a_retune_mid_run_changes_the_commands_from_the_next_housekeeping_on() {
    let run = |change: bool| {
        let p = params(&[]);
        let mut c = controller(&p);
        arrive_each(&mut c, 0..100);
        if change {
            let mut q = p.controller.clone();
            q.set("gains.k_p", &ParamValue::DoubleArray(vec![30.0, 30.0]))
                .unwrap();
            c.port.base.param_changes.push((ms(50.5), q));
        }
        c.port.base.stop_at = Some(ms(120.0));
        c.run().unwrap();
        c.into_port()
    };
    let (same, tuned) = (run(false), run(true));
    let differs = |k: usize| same.commands[k].tau != tuned.commands[k].tau;
    assert!((0..=50).all(|k| !differs(k)));
    // Housekeeping runs every 10 ms: applied by state 61 at the latest.
    let first = (51..100).find(|&k| differs(k)).unwrap();
    assert!(first <= 61, "{first}");
    assert!(tuned.base.logged(Level::Error, "not applied").is_empty());
}

#[test]
fn diagnostics_on_simulated_time_carry_the_last_answered_stamp() {
    let p = params(&[("diagnostics_period", ParamValue::Double(0.05))]);
    let mut lock = p.clone();
    lock.controller
        .set("clock_mode", &ParamValue::String("lockstep".into()))
        .unwrap();
    for (p, sim) in [(p, false), (lock, true)] {
        let mut c = controller(&p);
        arrive_each(&mut c, 0..200);
        c.port.base.stop_at = Some(ms(200.0));
        c.run().unwrap();
        let d = &c.port().base.diagnostics;
        assert!(d.len() >= 4, "{}", d.len());
        for (at, stamp, status) in d {
            assert_eq!(status.hardware_id, "/fjr_controller_node");
            match sim {
                // The state answered last before the status, whose stamp is its period.
                true => {
                    let s = stamp.unwrap().as_nanos();
                    assert!(s <= at.as_nanos() as i64 && s > at.as_nanos() as i64 - 2_000_000);
                }
                false => assert!(stamp.is_none()),
            }
        }
    }
}

#[test]
fn the_loop_stops_when_asked_and_fails_when_the_transport_ends() {
    let p = params(&[]);
    let mut c = controller(&p);
    arrive_each(&mut c, 0..100);
    c.port.base.stop_at = Some(ms(40.0));
    let s = c.run().unwrap();
    assert!(
        (40..=51).contains(&s.counters.answered),
        "{}",
        s.counters.answered
    );
    let mut c = controller(&p);
    c.port.base.transport_ends_at = Some(ms(30.0));
    assert!(c.run().is_err());
}

/// `user_topics.rate` at 250 Hz: every state is answered and commanded, `fjr/controller/state`
/// gets the first answer of each 4 ms of the stamps (a lost state 8 leaves 9 in its place), the
/// mode still goes out with each change.
#[test]
fn controller_state_goes_out_at_user_topics_rate_and_every_command_still_goes() {
    let p = params(&[("user_topics.rate", ParamValue::Double(250.0))]);
    let mut c = controller(&p);
    arrive_each(&mut c, (0..20).filter(|&k| k != 8));
    c.port.base.stop_at = Some(ms(50.0));
    let summary = c.run().unwrap();
    assert_eq!(summary.counters.answered, 19);
    let port = c.port();
    assert_eq!(port.commands.len(), 19);
    assert_eq!(port.answers.len(), 19);
    let states: Vec<i64> = port
        .states
        .iter()
        .map(|t| t.as_nanos() / 1_000_000)
        .collect();
    assert_eq!(states, [0, 4, 9, 12, 16]);
    assert_eq!(
        port.answers[0].mode_changed,
        Some(fjr_core::controller::Mode::VibrationSuppression)
    );
}
