//! The `fjr` binary: bad configurations give clear errors and exit codes, never a panic.

use std::path::PathBuf;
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

fn tmp_yaml(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("fjr-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

fn assert_config_error(out: &Output, expect: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for e in expect {
        assert!(err.contains(e), "expected {e:?} in {err:?}");
    }
}

#[test]
fn each_invalid_config_class_names_parameter_value_and_rule() {
    let cases: &[(&str, &str, &[&str])] = &[
        ("unknown", "/**/fjr_controller_node:\n  ros__parameters:\n    gains:\n      k_q: [1.0, 1.0]\n", &["fjr_controller_node", "unknown parameter 'gains.k_q'"]),
        ("type", "/**/fjr_controller_node:\n  ros__parameters:\n    law: 3\n", &["'law' = 3", "expected string, got integer"]),
        ("length", "/**/fjr_plant_node:\n  ros__parameters:\n    model:\n      stiffness: [100.0]\n", &["fjr_plant_node", "'model.stiffness' = [1", "expected 2 values, got 1"]),
        ("nonfinite", "/**/fjr_controller_node:\n  ros__parameters:\n    gains:\n      k_d: [2.0, .inf]\n", &["'gains.k_d[1]' = inf", "must be finite and > 0"]),
        ("range", "/**/fjr_controller_node:\n  ros__parameters:\n    mode:\n      compliance_below: 1.5\n", &["'mode.compliance_below' = 1.5", "must be within [0, 1]"]),
        ("choice", "/**/fjr_controller_node:\n  ros__parameters:\n    law: pid\n", &["'law' = \"pid\"", "must be one of unified, unified_no_s, motor_pd"]),
        ("cross", "/**/fjr_plant_node:\n  ros__parameters:\n    force_events:\n      start: [1.0, 2.0]\n", &["force_events.end", "as many entries as force_events.start (2)"]),
        ("section", "/**/fjr_plant_node:\n  parameters:\n    x: 1\n", &["only `ros__parameters` is allowed"]),
        ("yaml", "/**/fjr_plant_node: [\n", &["not valid YAML"]),
        ("shared", "/**:\n  ros__parameters:\n    control_rat: 1000.0\n", &["unknown parameter 'control_rat'"]),
    ];
    for (name, text, expect) in cases {
        let f = tmp_yaml(&format!("{name}.yaml"), text);
        let out = fjr(&[
            "sim",
            "--params-file",
            "config/paper.yaml",
            "--params-file",
            &f,
            "--duration",
            "0.01",
        ]);
        assert_config_error(&out, expect);
    }
}

#[test]
fn missing_file_and_bad_overrides_are_clear_errors() {
    assert_config_error(
        &fjr(&["sim", "--params-file", "no/such.yaml"]),
        &["no/such.yaml", "cannot read"],
    );
    assert_config_error(
        &fjr(&["sim", "-p", "controller:gains.k_p:=[1.0, -2.0]"]),
        &["'gains.k_p[1]' = -2.0", "must be finite and > 0"],
    );
    assert_config_error(
        &fjr(&["sim", "-p", "robot:gains.k_p:=1"]),
        &["unknown node 'robot'"],
    );
    assert_config_error(&fjr(&["sim", "--duration=-1"]), &["--duration"]);
    assert_config_error(
        &fjr(&["check-gains", "-p", "plant:integration.substeps:=0"]),
        &["'integration.substeps' = 0", "must be an integer >= 1"],
    );
}

/// `sim` and `launch` resolve parameters the same way, and an error names its cause once (the
/// node's error quotes the parameter's; the chain printed does not repeat it). `launch` refuses
/// before it creates any DDS participant, and a bad `ROS_DOMAIN_ID` is a bad argument too.
#[test]
fn sim_and_launch_report_a_bad_parameter_alike_and_once() {
    let rule = "parameter 'gains.k_p' = -1: expected double array of length 2, got integer";
    for cmd in ["sim", "launch"] {
        let out = fjr(&[cmd, "-p", "controller:gains.k_p:=-1", "--duration", "1"]);
        assert_config_error(&out, &["/fjr_controller_node: ", rule]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.matches(rule).count(), 1, "{cmd}: {err}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_fjr"))
        .args(["launch", "--lockstep", "--duration", "1"])
        .env("ROS_DOMAIN_ID", "300")
        .current_dir(root())
        .output()
        .unwrap();
    assert_config_error(&out, &["ROS_DOMAIN_ID='300'"]);
}

#[test]
fn divergence_stops_the_run_with_exit_code_3() {
    let csv = std::env::temp_dir().join(format!("fjr-div-{}.csv", std::process::id()));
    let out = fjr(&[
        "sim",
        "--params-file",
        "config/paper.yaml",
        "--params-file",
        "config/scenarios/paper_literal.yaml",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("diverged at t ="), "{err}");
    // The CSV holds the run up to the divergence, not the full 12 s.
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert!(rows > 10 && rows < 12_000, "{rows}");
}

/// `--delay-periods`: the same scenario with every command acting later. Three periods leave the
/// paper's run as it was (back in the band after the push); seven make it ring.
#[test]
fn sim_delay_periods_shows_what_a_delay_does() {
    let dir = std::env::temp_dir().join(format!("fjr-sim-delay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The worst |q2 - q_d2| from 14 s to 16 s, from the CSV.
    let worst_after_push = |delay: &str| {
        let csv = dir.join(format!("run{delay}.csv"));
        let out = fjr(&[
            "sim",
            "--duration",
            "16",
            "--delay-periods",
            delay,
            "--csv",
            csv.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(&csv).unwrap();
        let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
        let (t, q2, qd2) = (col("t"), col("q2"), col("qd2"));
        text.lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|r| r[t].parse::<f64>().unwrap() >= 14.0)
            .map(|r| (r[q2].parse::<f64>().unwrap() - r[qd2].parse::<f64>().unwrap()).abs())
            .fold(0.0, f64::max)
    };
    let band = 0.02 * 30f64.to_radians(); // 2 % of joint 2's 30° step
    let (none, three, seven) = (
        worst_after_push("0"),
        worst_after_push("3"),
        worst_after_push("7"),
    );
    assert!(none < band && three < band, "{none} {three}");
    assert!(seven > 2.0 * band, "{seven}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sim_writes_csv_metrics_and_plot() {
    let dir = std::env::temp_dir().join(format!("fjr-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (csv, json, png) = (dir.join("run.csv"), dir.join("m.json"), dir.join("run.png"));
    let out = fjr(&[
        "sim",
        "--params-file",
        "config/paper.yaml",
        "--duration",
        "9",
        "--csv",
        csv.to_str().unwrap(),
        "--metrics-json",
        json.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let header = text.lines().next().unwrap();
    assert!(header.starts_with(
        "t,q1,q2,dq1,dq2,theta1,theta2,dtheta1,dtheta2,tau1,tau2,fx,fy,omega,e_o1,e_o2"
    ));
    assert_eq!(text.lines().count(), 9001);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(m["omega_first_below_half"].as_f64().unwrap() > 7.0);
    assert!(m["diverged"].is_null());
    let png = std::fs::read(&png).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("mode -> compliance") && stdout.contains("settling time"),
        "{stdout}"
    );
}

#[test]
fn check_gains_reports_the_papers_failures_honestly() {
    let out = fjr(&["check-gains"]);
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.contains("FAIL Eq.(47) at ω = 1")
            && s.contains("FAIL Eq.(57) line 1")
            && s.contains("PASS Eq.(57) line 2"),
        "{s}"
    );
}

#[test]
fn readme_parameter_reference_is_current() {
    // The README's parameter tables are `fjr params`; regenerate them when a declaration changes.
    let out = fjr(&["params"]);
    assert!(out.status.success());
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let reference = String::from_utf8_lossy(&out.stdout);
    for line in reference.lines().filter(|l| l.starts_with("| `")) {
        assert!(
            readme.contains(line),
            "README.md is missing or has an outdated row:\n{line}\n(regenerate with `fjr params`)"
        );
    }
}
