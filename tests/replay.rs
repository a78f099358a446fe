//! `fjr replay` on bags written here with fjr's own bag writer from an offline run (the lockstep
//! contract: what the nodes publish in lockstep is what `fjr sim` computes, tests/dds.rs): it
//! replays bit for bit through the controller and the plant, other gains change the commands, and
//! a bag it cannot use (topics missing, truncated, damaged, not a bag) is refused with exit code 2
//! and a message, never a panic. The same on real recordings: tests/interop/test_fjr_replay.py.

use fjr::record::{to_cdr, BagWriter};
use fjr_core::config::ScenarioParams;
use fjr_core::params::ParamSources;
use fjr_core::sim::{self, Sample, Scenario};
use fjr_msgs::convert::{
    controller_state, dynamic_joint_state, joint_state, torque_command, wrench_stamped, PlantState,
    BASE_FRAME,
};
use fjr_msgs::{StringMsg, Time};
use fjr_ros::catalogue::{self, TopicInfo};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fjr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fjr"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run fjr")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fjr-replay-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The paper's scenario offline, `seconds` long.
fn offline_run(seconds: f64) -> (Scenario, Vec<Sample>) {
    let src = ParamSources::from_files(&[root().join("config/paper.yaml")]).unwrap();
    let p = ScenarioParams::resolve(&src, "/").unwrap();
    let sc = Scenario::from_params(&p, seconds).unwrap();
    let (samples, div) = sim::run_collect(&sc);
    assert!(div.is_none());
    (sc, samples)
}

#[derive(Clone, Copy, PartialEq)]
enum States {
    /// dynamic_joint_states, as `fjr record` records it.
    Dynamic,
    /// joint_states + motor_states + fjr/wrench, as an rclpy recorder without control_msgs does.
    Separate,
}

/// Writes the run as the lockstep nodes in `ns` publish it: state k stamped k·dt with the torque
/// applied over the period before it, the command answering it, the controller's state, the mode
/// on change; state 0 resent once (the lockstep plant's resend before the controller answers).
/// `unanswered`: the first answers are missing from the bag (commands and controller states), as
/// when a recorder matched the controller only after its first answers.
fn write_bag(dir: &Path, ns: &str, states: States, samples: &[Sample], unanswered: usize) {
    let name = |t: &TopicInfo| {
        if t.name.starts_with('/') {
            t.name.to_string()
        } else {
            format!("{}/{}", ns.trim_end_matches('/'), t.name)
        }
    };
    let mut topics = vec![
        catalogue::TORQUE_CMD.info,
        catalogue::CONTROLLER_MODE.info,
        catalogue::CONTROLLER_STATE.info,
    ];
    match states {
        States::Dynamic => topics.push(catalogue::DYNAMIC_JOINT_STATES.info),
        States::Separate => topics.extend([
            catalogue::JOINT_STATES.info,
            catalogue::MOTOR_STATES.info,
            catalogue::WRENCH.info,
        ]),
    }
    let named: Vec<(TopicInfo, String)> = topics.iter().map(|t| (*t, name(t))).collect();
    let mut bag = BagWriter::create(dir, &named).unwrap();
    let mut recv = 1_700_000_000_000_000_000u64;
    let mut write = |bag: &mut BagWriter, idx: usize, data: Vec<u8>| {
        recv += 1000;
        bag.write(idx, recv, &data).unwrap();
    };
    let mut applied = fjr_core::nalgebra::Vector2::zeros();
    let mut mode = None;
    for (k, s) in samples.iter().enumerate() {
        let stamp = Time::from_nanos((s.t * 1e9).round() as u64);
        let ps = PlantState {
            q: s.state.q,
            dq: s.state.dq,
            spring: Default::default(),
            theta: s.state.theta,
            dtheta: s.state.dtheta,
            tau: applied,
            f_e: s.f_e,
        };
        for _ in 0..if k == 0 { 2 } else { 1 } {
            match states {
                States::Dynamic => write(
                    &mut bag,
                    3,
                    to_cdr(&dynamic_joint_state(stamp, &ps)).unwrap(),
                ),
                States::Separate => {
                    let js = joint_state(stamp, &ps.q, &ps.dq, &ps.spring);
                    let ms = joint_state(stamp, &ps.theta, &ps.dtheta, &ps.tau);
                    write(&mut bag, 3, to_cdr(&js).unwrap());
                    write(&mut bag, 4, to_cdr(&ms).unwrap());
                    write(
                        &mut bag,
                        5,
                        to_cdr(&wrench_stamped(stamp, BASE_FRAME, &ps.f_e)).unwrap(),
                    );
                }
            }
            if k >= unanswered {
                let cmd = torque_command(stamp, &s.out.tau);
                write(&mut bag, 0, to_cdr(&cmd).unwrap());
            }
        }
        if k >= unanswered {
            let m = fjr_core::controller::Measurement {
                q: s.state.q,
                dq: s.state.dq,
                theta: s.state.theta,
                dtheta: s.state.dtheta,
                f_e: s.f_e,
            };
            let st = controller_state(stamp, &m, &s.out);
            write(&mut bag, 2, to_cdr(&st).unwrap());
        }
        if mode != Some(s.out.mode) {
            mode = Some(s.out.mode);
            write(
                &mut bag,
                1,
                to_cdr(&StringMsg::from(s.out.mode.as_str())).unwrap(),
            );
        }
        applied = s.out.tau;
    }
    bag.finish().unwrap();
}

fn paper_bag(name: &str, ns: &str, states: States) -> PathBuf {
    paper_bag_unanswered(name, ns, states, 0)
}

fn paper_bag_unanswered(name: &str, ns: &str, states: States, unanswered: usize) -> PathBuf {
    // 8.6 s: the push at 7 s, compliance, and back to vibration suppression.
    let (_, samples) = offline_run(8.6);
    let dir = tmp(name);
    write_bag(&dir, ns, states, &samples, unanswered);
    dir
}

fn assert_refused(out: &Output, expect: &[&str]) {
    let (o, e) = text(out);
    assert_eq!(out.status.code(), Some(2), "stdout: {o}\nstderr: {e}");
    assert!(!e.contains("panicked"), "{e}");
    for x in expect {
        assert!(e.contains(x), "expected {x:?} in {e:?}");
    }
}

#[test]
fn a_lockstep_bag_replays_bit_for_bit_through_controller_and_plant() {
    let bag = paper_bag("lockstep", "/", States::Dynamic);
    let b = bag.to_str().unwrap();
    let csv = bag.join("replay.csv");
    let json = bag.join("replay.json");
    let out = fjr(&[
        "replay",
        b,
        "--csv",
        csv.to_str().unwrap(),
        "--metrics-json",
        json.to_str().unwrap(),
    ]);
    let (o, e) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{o}\n{e}");
    assert!(
        o.contains(
            "8600 answered states replayed (8601 recorded commands, 8600 controller states)"
        ),
        "{o}"
    );
    assert!(
        o.contains("identical: 8600 of 8600 periods equal bit for bit"),
        "{o}"
    );
    assert!(
        o.contains("unsaturated τ): 8600 of 8600 answers identical"),
        "{o}"
    );
    assert!(o.contains("modes recorded (fjr/controller/state): vibration_suppression (0.0000 s) -> transition (7.0320 s) -> compliance (7.0330 s) -> transition (8.4730 s) -> vibration_suppression (8.5830 s)"), "{o}");
    assert!(o.contains("— the same"), "{o}");
    assert!(o.contains("reproduced bit for bit"), "{o}");
    // The CSV and the metrics of `fjr sim`: the replayed rows are the offline run's rows.
    let sim_csv = bag.join("sim.csv");
    let sim_json = bag.join("sim.json");
    let sim = fjr(&[
        "sim",
        "--duration",
        "8.6",
        "--csv",
        sim_csv.to_str().unwrap(),
        "--metrics-json",
        sim_json.to_str().unwrap(),
    ]);
    assert_eq!(sim.status.code(), Some(0));
    for (replayed, simulated) in [(&csv, &sim_csv), (&json, &sim_json)] {
        assert_eq!(
            std::fs::read_to_string(replayed).unwrap(),
            std::fs::read_to_string(simulated).unwrap(),
            "{}",
            replayed.display()
        );
    }

    let out = fjr(&["replay", b, "--node", "plant"]);
    let (o, e) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{o}\n{e}");
    assert!(
        o.contains("8600 recorded states replayed from the first, 0 of them braked"),
        "{o}"
    );
    assert!(
        o.contains("identical: 8600 of 8600 periods equal bit for bit"),
        "{o}"
    );
    assert!(
        o.contains("max |Δq̇| 0e0 rad/s, max |Δθ| 0e0 rad, max |Δθ̇| 0e0 rad/s"),
        "{o}"
    );
    std::fs::remove_dir_all(&bag).unwrap();
}

#[test]
fn lockstep_answers_the_recorder_missed_are_fed_from_the_plants_advance() {
    let bag = paper_bag_unanswered("late", "/", States::Dynamic, 3);
    let out = fjr(&["replay", bag.to_str().unwrap()]);
    let (o, e) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{o}\n{e}");
    assert!(
        o.contains(
            "8600 answered states replayed (8597 recorded commands, 8597 controller states)"
        ),
        "{o}"
    );
    assert!(o.contains("3 of them answered by the recorded run (the lockstep plant went on) with neither command nor controller state in the bag: fed, not compared"), "{o}");
    assert!(
        o.contains("identical: 8597 of 8597 periods equal bit for bit"),
        "{o}"
    );
    std::fs::remove_dir_all(&bag).unwrap();
}

#[test]
fn other_gains_are_an_open_loop_what_if_that_differs() {
    let bag = paper_bag("whatif", "/", States::Dynamic);
    let out = fjr(&[
        "replay",
        bag.to_str().unwrap(),
        "-p",
        "controller:gains.k_p:=[12.0,12.0]",
    ]);
    let (o, e) = text(&out);
    assert_eq!(out.status.code(), Some(4), "{o}\n{e}");
    assert!(o.contains("open-loop what-if"), "{o}");
    assert!(
        o.contains("first period beyond the tolerance: #0 at t = 0.0000 s"),
        "{o}"
    );
    assert!(o.contains("DIFFERS beyond the tolerance"), "{o}");
    // A tolerance larger than every difference lets it through.
    let out = fjr(&[
        "replay",
        bag.to_str().unwrap(),
        "-p",
        "controller:gains.k_p:=[12.0,12.0]",
        "--tolerance",
        "100",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out).0);
    std::fs::remove_dir_all(&bag).unwrap();
}

#[test]
fn separate_topics_in_a_namespace_replay_with_namespace() {
    let bag = paper_bag("ns", "/robot1", States::Separate);
    let b = bag.to_str().unwrap();
    let out = fjr(&["replay", b, "--namespace", "/robot1"]);
    let (o, e) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{o}\n{e}");
    assert!(o.contains("states matched by stamp from /robot1/joint_states + /robot1/motor_states + /robot1/fjr/wrench"), "{o}");
    assert!(o.contains("reproduced bit for bit"), "{o}");
    let out = fjr(&["replay", b, "--namespace", "robot1", "--node", "plant"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out).0);
    // Without the namespace the topics are not there: refused, naming them and what the bag has.
    assert_refused(
        &fjr(&["replay", b]),
        &[
            "no plant states and no messages on /fjr/torque_cmd",
            "replay needs /dynamic_joint_states (or /joint_states + /motor_states + /fjr/wrench) and /fjr/torque_cmd",
            "the bag has: /robot1/fjr/controller/mode (std_msgs/msg/String)",
        ],
    );
    std::fs::remove_dir_all(&bag).unwrap();
}

#[test]
fn bags_it_cannot_use_are_refused_with_exit_code_2() {
    let bag = paper_bag("refusals", "/", States::Dynamic);
    let mcap = std::fs::read_dir(&bag)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .unwrap();
    let bytes = std::fs::read(&mcap).unwrap();
    let work = tmp("refusals-work");
    std::fs::create_dir_all(&work).unwrap();

    // Truncated: the file cut in half (a recorder killed, a copy cut short).
    let cut = work.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert_refused(
        &fjr(&["replay", cut.to_str().unwrap()]),
        &["cut.mcap", "truncated"],
    );
    // Damaged bytes in the middle of the data: the data section's checksum finds them.
    let mut bad = bytes.clone();
    let mid = bad.len() / 2;
    for b in &mut bad[mid..mid + 16] {
        *b ^= 0x5a;
    }
    let damaged = work.join("damaged.mcap");
    std::fs::write(&damaged, &bad).unwrap();
    assert_refused(
        &fjr(&["replay", damaged.to_str().unwrap()]),
        &["damaged.mcap", "corrupt"],
    );
    // Not MCAP at all.
    let junk = work.join("junk.mcap");
    std::fs::write(&junk, b"this is not a bag, just some bytes of text\n").unwrap();
    assert_refused(
        &fjr(&["replay", junk.to_str().unwrap()]),
        &["junk.mcap", "not an MCAP file"],
    );
    // A folder that is not a bag, and a path that does not exist.
    let empty = work.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    assert_refused(
        &fjr(&["replay", empty.to_str().unwrap()]),
        &["not a rosbag2 bag"],
    );
    assert_refused(
        &fjr(&["replay", work.join("nope").to_str().unwrap()]),
        &["no such file or folder"],
    );
    // A bag without commands cannot show what the controller answered; the plant replays it.
    let states_only = tmp("states-only");
    {
        let mut w = BagWriter::create(
            &states_only,
            &[(catalogue::DIAGNOSTICS.info, "/diagnostics".to_string())],
        )
        .unwrap();
        w.write(
            0,
            1,
            &to_cdr(&fjr_msgs::DiagnosticArray::default()).unwrap(),
        )
        .unwrap();
        w.finish().unwrap();
    }
    assert_refused(
        &fjr(&["replay", states_only.to_str().unwrap()]),
        &[
            "no plant states and no messages on /fjr/torque_cmd",
            "the bag has: /diagnostics (diagnostic_msgs/msg/DiagnosticArray)",
        ],
    );
    assert_refused(
        &fjr(&["replay", states_only.to_str().unwrap(), "--node", "plant"]),
        &["no plant states: replay needs /dynamic_joint_states (or /joint_states + /motor_states + /fjr/wrench);"],
    );
    // A topic of another type, and a message an fjr node would reject (a NaN in the state).
    let odd = tmp("odd-type");
    let mut w = BagWriter::create(
        &odd,
        &[(
            catalogue::CONTROLLER_MODE.info,
            "/fjr/torque_cmd".to_string(),
        )],
    )
    .unwrap();
    w.write(0, 1, &to_cdr(&StringMsg::from("x")).unwrap())
        .unwrap();
    w.finish().unwrap();
    assert_refused(
        &fjr(&["replay", odd.to_str().unwrap()]),
        &["topic /fjr/torque_cmd has type std_msgs/msg/String, expected sensor_msgs/msg/JointState"],
    );
    let nan = tmp("nan");
    let mut w = BagWriter::create(
        &nan,
        &[(
            catalogue::DYNAMIC_JOINT_STATES.info,
            "/dynamic_joint_states".to_string(),
        )],
    )
    .unwrap();
    let state = PlantState {
        q: fjr_core::nalgebra::Vector2::new(f64::NAN, 0.0),
        dq: Default::default(),
        spring: Default::default(),
        theta: Default::default(),
        dtheta: Default::default(),
        tau: Default::default(),
        f_e: Default::default(),
    };
    w.write(
        0,
        1,
        &to_cdr(&dynamic_joint_state(Time::ZERO, &state)).unwrap(),
    )
    .unwrap();
    w.finish().unwrap();
    assert_refused(
        &fjr(&["replay", nan.to_str().unwrap(), "--node", "plant"]),
        &[
            "message 1 of /dynamic_joint_states is not a valid fjr message",
            "non-finite",
        ],
    );
    for d in [&odd, &nan] {
        std::fs::remove_dir_all(d).unwrap();
    }
    // Bad arguments.
    let b = bag.to_str().unwrap();
    assert_refused(
        &fjr(&["replay", b, "--tolerance=-1"]),
        &["--tolerance -1: must be finite and >= 0"],
    );
    assert_refused(
        &fjr(&["replay", b, "--namespace", "/9x"]),
        &["--namespace /9x"],
    );
    assert_refused(
        &fjr(&["replay", b, "-p", "controller:gains.k_p:=[-1.0,1.0]"]),
        &["gains.k_p[0]"],
    );
    std::fs::remove_dir_all(&bag).unwrap();
    std::fs::remove_dir_all(&work).unwrap();
    std::fs::remove_dir_all(&states_only).unwrap();
}
