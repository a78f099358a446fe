//! The plant's loops over the memory port: every clock mode, the handshake, the watchdog and its
//! actions, latency and missed answers, a second publisher, a paused machine, bad messages,
//! parameter changes, the end of a run. No network: the controller is a closure answering the
//! published states (usually the paper's controller from `fjr_core`).

use super::*;
use crate::port::{Inbound, MemoryPlant, Published, Responder};
use fjr_core::config::{controller_config, ScenarioParams};
use fjr_core::controller::{Controller, Measurement};
use fjr_core::params::{ParamSources, ParamValue};
use fjr_core::sim::{self, Scenario};
use fjr_msgs::convert::{torque_command, wrench_stamped};
use fjr_ros::port::Level;
use std::path::PathBuf;

const A: u128 = 0xa;
const B: u128 = 0xb;

fn ms(x: f64) -> Duration {
    Duration::from_secs_f64(x * 1e-3)
}

/// The paper's parameters (config/paper.yaml) with plant parameters set.
fn params(plant: &[(&str, ParamValue)]) -> ScenarioParams {
    let paper = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/paper.yaml");
    let src = ParamSources::from_files(&[paper]).unwrap();
    let mut p = ScenarioParams::resolve(&src, "/").unwrap();
    for (name, v) in plant {
        p.plant.set(name, v).unwrap();
    }
    p
}

fn lockstep() -> (&'static str, ParamValue) {
    ("clock_mode", ParamValue::String("lockstep".into()))
}

fn s(v: &str) -> ParamValue {
    ParamValue::String(v.into())
}

/// The paper's controller answering each published state after `delay`, as publisher `who`,
/// while `answers(published)` says so.
fn controller(
    p: &ScenarioParams,
    delay: Duration,
    who: u128,
    answers: impl Fn(&Published) -> bool + 'static,
) -> Responder {
    let mut c = Controller::new(controller_config(&p.controller).unwrap());
    Box::new(move |s: &Published| {
        if !answers(s) {
            return Vec::new();
        }
        let m = Measurement {
            q: s.state.q,
            dq: s.state.dq,
            theta: s.state.theta,
            dtheta: s.state.dtheta,
            f_e: s.state.f_e,
        };
        let tau = c.update(&m).tau;
        let cmd = torque_command(s.stamp, &tau);
        vec![(delay, Inbound::Command(Received::ok(cmd, who)))]
    })
}

fn plant(p: &ScenarioParams, responder: Option<Responder>) -> PlantLoop<MemoryPlant> {
    PlantLoop::new(MemoryPlant::new(responder), p.plant_settings().unwrap())
}

/// Published states of a time window (by publication time).
fn during(port: &MemoryPlant, from: f64, to: f64) -> Vec<Published> {
    port.published
        .iter()
        .filter(|s| s.at >= ms(from * 1e3) && s.at < ms(to * 1e3))
        .copied()
        .collect()
}

fn value<'a>(s: &'a fjr_msgs::DiagnosticStatus, key: &str) -> &'a str {
    &s.values.iter().find(|v| v.key == key).unwrap().value
}

#[test]
fn lockstep_equals_the_offline_simulator_bit_for_bit() {
    let p = params(&[lockstep()]);
    let mut run = plant(&p, Some(controller(&p, ms(0.05), A, |_| true)));
    let summary = run.run(Some(2.0)).unwrap();
    let sc = Scenario::from_params(&p, 2.0).unwrap();
    let (samples, div) = sim::run_collect(&sc);
    assert!(div.is_none());
    assert_eq!(summary.counters.steps as usize, samples.len());
    let published = &run.port().published;
    // Every state once (no resend was needed), plus the final one.
    assert_eq!(published.len(), samples.len() + 1);
    for (k, (s, x)) in samples.iter().zip(published).enumerate() {
        assert_eq!(x.stamp.as_nanos(), (k as f64 * 1e6).round() as i64);
        assert_eq!(x.state.q, s.state.q, "q at k = {k}");
        assert_eq!(x.state.theta, s.state.theta, "θ at k = {k}");
        assert_eq!(
            x.state.tau,
            if k == 0 {
                x.state.tau
            } else {
                samples[k - 1].out.tau
            }
        );
    }
    assert!(run.port().base.logged(Level::Warn, "").is_empty());
}

#[test]
fn lockstep_resends_an_unanswered_state_every_20_ms_and_steps_only_on_its_answer() {
    let p = params(&[lockstep()]);
    let seen = std::cell::Cell::new(0);
    // State 3 is lost twice on the way (its first two publications go unanswered).
    let answers = move |s: &Published| {
        if s.stamp.as_nanos() != 3_000_000 {
            return true;
        }
        seen.set(seen.get() + 1);
        seen.get() > 2
    };
    let mut run = plant(&p, Some(controller(&p, ms(0.05), A, answers)));
    let summary = run.run(Some(0.01)).unwrap();
    assert_eq!(summary.counters.steps, 10);
    let threes: Vec<_> = run
        .port()
        .published
        .iter()
        .filter(|s| s.stamp.as_nanos() == 3_000_000)
        .collect();
    assert_eq!(threes.len(), 3);
    assert_eq!(threes[1].at - threes[0].at, LOCKSTEP_RESEND);
    assert_eq!(threes[2].at - threes[1].at, LOCKSTEP_RESEND);
    // The same state each time: time stood still.
    assert!(threes.iter().all(|s| s.state == threes[0].state));
}

#[test]
fn lockstep_counts_an_answer_to_an_older_state_as_stale_and_keeps_waiting() {
    let p = params(&[lockstep()]);
    let mut good = controller(&p, ms(1.0), A, |_| true);
    let responder: Responder = Box::new(move |s: &Published| {
        let mut out = good(s);
        if s.stamp.as_nanos() == 5_000_000 {
            // An answer to state 4 arrives first.
            let old = torque_command(Time::from_nanos(4_000_000), &Vector2::new(7.0, 7.0));
            out.push((ms(0.5), Inbound::Command(Received::ok(old, A))));
        }
        out
    });
    let mut run = plant(&p, Some(responder));
    let summary = run.run(Some(0.01)).unwrap();
    assert_eq!(summary.counters.steps, 10);
    assert_eq!(run.lockstep.stale_commands(), 1);
    assert!(run.port().published.iter().all(|s| s.state.tau.x != 7.0));
}

#[test]
fn lockstep_silence_stops_time_warns_and_lets_another_controller_take_over() {
    let p = params(&[lockstep()]);
    // A answers the first 10 states, then falls silent; B answers from 0.3 s of wall time on.
    let mut a = controller(&p, ms(0.05), A, |s| s.stamp.as_nanos() < 10_000_000);
    let mut b = controller(&p, ms(0.05), B, |s| s.at >= ms(300.0));
    let responder: Responder = Box::new(move |s: &Published| {
        let mut v = a(s);
        v.extend(b(s));
        v
    });
    let mut run = plant(&p, Some(responder));
    let summary = run.run(Some(0.02)).unwrap();
    assert_eq!(summary.counters.steps, 20);
    let warned = run.port().base.logged(Level::Warn, "no torque command for");
    assert!(!warned.is_empty());
    // No step while nobody answered: state 10 went out until B answered it.
    let tens = run
        .port()
        .published
        .iter()
        .filter(|s| s.stamp.as_nanos() == 10_000_000)
        .count();
    assert!(tens > 10, "state 10 resent {tens} times");
    assert_eq!(summary.counters.foreign_commands, 0);
    assert_eq!(summary.phase, Phase::Running);
}

#[test]
fn realtime_watchdog_brakes_on_silence_and_recovers_when_commands_return() {
    let p = params(&[]);
    let silent = |s: &Published| s.at < ms(500.0) || s.at >= ms(1000.0);
    let mut run = plant(&p, Some(controller(&p, ms(0.1), A, silent)));
    let summary = run.run(Some(1.5)).unwrap();
    assert_eq!(summary.counters.watchdog_trips, 1);
    assert_eq!(summary.phase, Phase::Running);
    let port = run.port();
    assert_eq!(
        port.base
            .logged(Level::Warn, "watchdog: controller silent")
            .len(),
        1
    );
    assert_eq!(port.base.logged(Level::Info, "running (t = ").len(), 2);
    // Braked: the motors stand still from the trip (0.1 s after the last answer) to the return.
    let braked = during(port, 0.62, 0.99);
    assert!(!braked.is_empty());
    assert!(braked.iter().all(|s| s.state.dtheta == Vector2::zeros()));
    assert!(braked
        .windows(2)
        .all(|w| w[0].state.theta == w[1].state.theta));
    assert!(port.base.entered_loop);
}

#[test]
fn realtime_watchdog_damping_and_zero_torque_apply_their_torques() {
    for action in ["damping", "zero_torque"] {
        let p = params(&[("watchdog.action", s(action))]);
        let mut run = plant(&p, Some(controller(&p, ms(0.1), A, |s| s.at < ms(500.0))));
        let summary = run.run(Some(1.0)).unwrap();
        assert_eq!(summary.counters.watchdog_trips, 1, "{action}");
        assert_eq!(summary.phase, Phase::Watchdog, "{action}");
        let d = p.plant.vec2("watchdog.damping");
        let states = during(run.port(), 0.65, 1.0);
        // Each state carries the torque applied over the period before it, from the state before.
        for w in states.windows(2) {
            let want = match action {
                "damping" => -d.component_mul(&w[0].state.dtheta),
                _ => Vector2::zeros(),
            };
            assert_eq!(w[1].state.tau, want, "{action}");
        }
    }
}

#[test]
fn late_answers_are_measured_and_the_status_says_answers_late() {
    let p = params(&[]);
    let mut run = plant(&p, Some(controller(&p, ms(3.5), A, |_| true)));
    let summary = run.run(Some(2.0)).unwrap();
    let l = summary.latency;
    assert_eq!(l.median_us, Some(3500.0));
    assert_eq!(l.max_us, Some(3500.0));
    // Every answer came after the next state went out (but the first: the plant braked and
    // published no second state before it).
    assert!(
        l.missed + 1 >= l.judged() && l.missed <= l.judged(),
        "{l:?}"
    );
    let last = &run.port().base.diagnostics.last().unwrap().2;
    assert_eq!(last.level, fjr_msgs::DiagnosticStatus::WARN);
    assert!(last.message.contains("answers late"), "{}", last.message);
    assert_eq!(value(last, "latency_median_us"), "3500.0");
    assert_eq!(summary.counters.watchdog_trips, 0);
}

#[test]
fn lost_answers_are_counted_as_missed_periods() {
    let p = params(&[]);
    // Every fifth state is never answered.
    let lossy = |s: &Published| (s.stamp.as_nanos() / 1_000_000) % 5 != 0;
    let mut run = plant(&p, Some(controller(&p, ms(0.1), A, lossy)));
    let summary = run.run(Some(1.0)).unwrap();
    let lost = run.port().published.iter().filter(|s| !lossy(s)).count() as u64;
    let l = summary.latency;
    assert!(lost > 150);
    assert_eq!(l.answered + lost, l.states);
    assert!(
        l.missed == lost || l.missed + 1 == lost,
        "{} of {lost}",
        l.missed
    );
    assert_eq!(summary.counters.watchdog_trips, 0);
}

#[test]
fn a_second_command_publisher_is_ignored_counted_and_warned_about_once() {
    let p = params(&[]);
    let mut a = controller(&p, ms(0.1), A, |_| true);
    let responder: Responder = Box::new(move |s: &Published| {
        let mut v = a(s);
        let bogus = torque_command(s.stamp, &Vector2::new(9.0, 9.0));
        v.push((ms(0.2), Inbound::Command(Received::ok(bogus, B))));
        v
    });
    let mut run = plant(&p, Some(responder));
    let summary = run.run(Some(0.5)).unwrap();
    let port = run.port();
    assert!(summary.counters.foreign_commands >= 499);
    assert_eq!(
        summary.counters.foreign_commands + summary.counters.commands,
        2 * summary.latency.answered
    );
    assert_eq!(port.base.logged(Level::Warn, "second publisher").len(), 1);
    assert!(port.published.iter().all(|s| s.state.tau.x != 9.0));
    let status = &port.base.diagnostics.last().unwrap().2;
    assert!(status.message.contains("from a second publisher ignored"));
}

#[test]
fn a_paused_machine_is_not_a_silent_controller_but_a_gone_one_still_trips() {
    // The whole machine stops for 150 ms (> watchdog.timeout) at 0.5 s: no trip.
    let p = params(&[]);
    let mut run = plant(&p, Some(controller(&p, ms(0.1), A, |_| true)));
    run.port_mut().base.pauses.push((ms(500.0), ms(150.0)));
    let summary = run.run(Some(1.0)).unwrap();
    assert_eq!(summary.counters.watchdog_trips, 0);
    assert!(run.window.max_lateness() >= 0.149 || summary.t >= 0.99);
    // The same pause with a controller gone at 0.4 s: tripped, 0.1 s of running time later.
    let mut run = plant(&p, Some(controller(&p, ms(0.1), A, |s| s.at < ms(400.0))));
    run.port_mut().base.pauses.push((ms(450.0), ms(150.0)));
    let summary = run.run(Some(1.0)).unwrap();
    assert_eq!(summary.counters.watchdog_trips, 1);
    let trip = run
        .port()
        .base
        .logs
        .borrow()
        .iter()
        .find(|(_, l, s)| *l == Level::Warn && s.contains("watchdog"))
        .map(|(t, _, _)| *t)
        .unwrap();
    // Silent since 0.4 s; 0.05 s ran before the pause, 0.05 s after it (at 0.65 s).
    assert!(trip >= ms(649.0) && trip < ms(655.0), "{trip:?}");
}

#[test]
fn bad_commands_are_rejected_counted_and_never_applied() {
    let p = params(&[]);
    let mut good = controller(&p, ms(0.1), A, |_| true);
    let responder: Responder = Box::new(move |s: &Published| {
        let k = s.stamp.as_nanos() / 1_000_000;
        let mut v = good(s);
        if (100..120).contains(&k) {
            let mut cmd = torque_command(s.stamp, &Vector2::new(f64::NAN, 0.0));
            if k >= 110 {
                cmd.effort.push(1.0); // wrong length
                cmd.effort[0] = 0.5;
            }
            v = vec![(ms(0.1), Inbound::Command(Received::ok(cmd, A)))];
        }
        if k == 130 {
            v.push((
                ms(0.2),
                Inbound::Command(Received {
                    msg: Err("unreadable sample".into()),
                    publisher: 0,
                }),
            ));
        }
        v
    });
    let mut run = plant(&p, Some(responder));
    let summary = run.run(Some(1.1)).unwrap();
    assert_eq!(summary.counters.rejected_commands, 21);
    let port = run.port();
    assert!(port
        .published
        .iter()
        .all(|s| s.state.tau.iter().all(|t| t.is_finite())));
    assert!(port.published.iter().all(|s| s.state.tau.x != 0.5));
    // Rate-limited: the first ten are logged.
    assert_eq!(
        port.base
            .logged(Level::Warn, "rejected torque command")
            .len(),
        10
    );
    let status = &port.base.diagnostics.last().unwrap().2;
    assert_eq!(value(status, "rejected_torque_commands"), "21");
}

#[test]
fn injected_wrenches_are_measured_and_bad_ones_rejected() {
    let p = params(&[]);
    let mut run = plant(&p, Some(controller(&p, ms(0.1), A, |_| true)));
    let push = wrench_stamped(Time::ZERO, "base_link", &Vector2::new(3.0, 0.0));
    let bad = wrench_stamped(Time::ZERO, "base_link", &Vector2::new(f64::INFINITY, 0.0));
    let port = run.port_mut();
    port.arrive(ms(100.0), Inbound::Wrench(Received::ok(push, 7)));
    port.arrive(ms(200.0), Inbound::Wrench(Received::ok(bad, 7)));
    let summary = run.run(Some(1.0)).unwrap();
    assert_eq!(summary.counters.wrenches, 1);
    assert_eq!(summary.counters.rejected_wrenches, 1);
    // Held for wrench_cmd_timeout (0.5 s) after its arrival, then zero.
    let held = during(run.port(), 0.11, 0.59);
    assert!(held.iter().all(|s| s.state.f_e == Vector2::new(3.0, 0.0)));
    let after = during(run.port(), 0.61, 1.0);
    assert!(after.iter().all(|s| s.state.f_e == Vector2::zeros()));
}

#[test]
fn a_parameter_change_mid_run_applies_from_the_next_period() {
    let p = params(&[]);
    let mut changed = p.plant.clone();
    changed.set("watchdog.action", &s("zero_torque")).unwrap();
    changed
        .set("diagnostics_period", &ParamValue::Double(0.1))
        .unwrap();
    let mut run = plant(&p, Some(controller(&p, ms(0.1), A, |s| s.at < ms(500.0))));
    run.port_mut().base.param_changes.push((ms(300.0), changed));
    let summary = run.run(Some(1.0)).unwrap();
    assert_eq!(summary.counters.watchdog_trips, 1);
    // zero_torque, not the default brake.
    let states = during(run.port(), 0.65, 1.0);
    assert!(states.iter().all(|s| s.state.tau == Vector2::zeros()));
    assert!(states.iter().any(|s| s.state.dtheta != Vector2::zeros()));
    // One status at start, then every 0.1 s from 0.3 s.
    let n = run.port().base.diagnostics.len();
    assert!((8..=9).contains(&n), "{n} statuses");
}

#[test]
fn lockstep_waits_for_the_final_answer_and_warns_when_it_does_not_come() {
    let p = params(&[lockstep()]);
    let last = 10_000_000;
    let mut run = plant(
        &p,
        Some(controller(&p, ms(0.05), A, move |s| {
            s.stamp.as_nanos() < last
        })),
    );
    let summary = run.run(Some(0.01)).unwrap();
    assert_eq!(summary.counters.steps, 10);
    let port = run.port();
    let warned = port
        .base
        .logged(Level::Warn, "the final state (t = 0.010 s) went unanswered");
    assert_eq!(warned.len(), 1);
    let first_final = port
        .published
        .iter()
        .find(|s| s.stamp.as_nanos() == last)
        .unwrap();
    assert_eq!(port.base.now() - first_final.at, FINAL_ANSWER_TIMEOUT);
    // Answered: no warning, and the run ends at the answer.
    let mut run = plant(&p, Some(controller(&p, ms(0.05), A, |_| true)));
    run.run(Some(0.01)).unwrap();
    assert!(run
        .port()
        .base
        .logged(Level::Warn, "final state")
        .is_empty());
}

#[test]
fn following_clock_steps_once_per_dt_and_follows_a_jump_back() {
    let p = params(&[("use_sim_time", ParamValue::Bool(true))]);
    let mut run = plant(&p, Some(controller(&p, ms(0.1), A, |_| true)));
    let port = run.port_mut();
    port.wakes_for_clock = true;
    let t0 = 100_000_000_000i64;
    // 50 ticks of 1 ms, one of 5 ms, then the clock goes back by 1 s.
    for i in 0..50 {
        port.arrive(
            ms(i as f64),
            Inbound::Clock(Time::from_nanos_i64(t0 + i * 1_000_000)),
        );
    }
    port.arrive(
        ms(60.0),
        Inbound::Clock(Time::from_nanos_i64(t0 + 54_000_000)),
    );
    port.arrive(
        ms(70.0),
        Inbound::Clock(Time::from_nanos_i64(t0 - 1_000_000_000)),
    );
    port.arrive(
        ms(71.0),
        Inbound::Clock(Time::from_nanos_i64(t0 - 999_000_000)),
    );
    port.base.stop_at = Some(ms(200.0));
    let summary = run.run(None).unwrap();
    // 49 periods, 5 for the jump, none for the jump back, 1 after it; the first period ran braked
    // (the first state goes out after it, and its answer releases the plant): not a step.
    assert_eq!(summary.counters.steps, 49 + 5 + 1 - 1);
    let port = run.port();
    assert_eq!(port.base.logged(Level::Warn, "/clock jumped back").len(), 1);
    let stamps: Vec<i64> = port.published.iter().map(|s| s.stamp.as_nanos()).collect();
    assert_eq!(stamps.last(), Some(&(t0 - 999_000_000)));
}

#[test]
fn the_loop_stops_when_asked_and_fails_when_the_transport_ends() {
    let p = params(&[]);
    let mut run = plant(&p, Some(controller(&p, ms(0.1), A, |_| true)));
    run.port_mut().base.stop_at = Some(ms(300.0));
    let summary = run.run(None).unwrap();
    assert!((summary.t - 0.3).abs() < 2e-3, "{}", summary.t);
    let mut run = plant(&p, Some(controller(&p, ms(0.1), A, |_| true)));
    run.port_mut().base.transport_ends_at = Some(ms(200.0));
    assert!(run.run(None).is_err());
    let p = params(&[lockstep()]);
    let mut run = plant(&p, None);
    run.port_mut().base.transport_ends_at = Some(ms(200.0));
    assert!(run.run(None).is_err());
}

/// `user_topics.rate`: every state goes to the controller, the users' topics get the first of each
/// 1/rate of the stamps (lockstep at 250 Hz: k = 0, 4, 8, …); a runtime change applies from the
/// next state; the trajectory is the same (bit for bit) whatever the users get.
#[test]
fn the_users_topics_go_out_at_user_topics_rate_and_the_control_stream_at_every_period() {
    let rate = |r: f64| ("user_topics.rate", ParamValue::Double(r));
    let p = params(&[lockstep(), rate(250.0)]);
    let mut run = plant(&p, Some(controller(&p, ms(0.05), A, |_| true)));
    let mut faster = p.plant.clone();
    faster
        .set("user_topics.rate", &ParamValue::Double(0.0))
        .unwrap();
    // Parameter changes are taken with the inputs; on the manual clock lockstep runs at 0.05 ms
    // a step, so the change comes with the answer to state 201 and applies from state 202.
    run.port_mut().base.param_changes.push((ms(10.1), faster));
    run.run(Some(0.5)).unwrap();
    let published = &run.port().published;
    assert_eq!(published.len(), 501);
    let switched = published
        .iter()
        .position(|s| s.at >= ms(10.1))
        .expect("the change was due before the end");
    assert_eq!(switched, 202);
    for (k, s) in published.iter().enumerate() {
        let want = k >= switched || k % 4 == 0;
        assert_eq!(s.users, want, "k = {k} (rate changed at k = {switched})");
    }
    let mut every = plant(
        &params(&[lockstep()]),
        Some(controller(&p, ms(0.05), A, |_| true)),
    );
    every.run(Some(0.5)).unwrap();
    let states = |r: &PlantLoop<MemoryPlant>| {
        r.port()
            .published
            .iter()
            .map(|s| (s.stamp, s.state))
            .collect::<Vec<_>>()
    };
    assert_eq!(states(&run), states(&every));
    assert!(every.port().published.iter().all(|s| s.users));
}
