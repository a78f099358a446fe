//! The node binaries refuse bad command lines and parameters with a clear message and exit code 2,
//! before any DDS traffic (so these tests need no network namespace). The binaries are targets of the
//! root package (`src/bin/`), where colcon installs them from; their code is in the node crates.

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn plant(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fjr_plant_node"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_parameters_exit_2_with_the_rule() {
    let cases: &[(&[&str], &str)] = &[
        (
            &[
                "--ros-args",
                "--params-file",
                "config/paper.yaml",
                "-p",
                "integration.substeps:=0",
            ],
            "parameter 'integration.substeps' = 0: must be an integer >= 1",
        ),
        (
            &["--ros-args", "-p", "model.stiffness:=[100.0]"],
            "'model.stiffness' = [100.0]: expected 2 values, got 1",
        ),
        (
            &["--ros-args", "-p", "gains.k_p:=[1.0, 1.0]"],
            "unknown parameter 'gains.k_p'",
        ),
        (
            &["--ros-args", "--params-file", "missing.yaml"],
            "missing.yaml: cannot read",
        ),
        (&["--ros-args", "-p", "clock_mode"], "clock_mode"),
        (&["--ros-args", "--bogus"], "--bogus"),
        (&["stray"], "unexpected argument 'stray'"),
        (
            &[
                "--ros-args",
                "-r",
                "__ns:=/robot1",
                "-p",
                "wrench_cmd_timeout:=-1.0",
            ],
            "/robot1/fjr_plant_node: parameter 'wrench_cmd_timeout' = -1.0: must be finite and > 0",
        ),
    ];
    for (args, expect) in cases {
        let (code, err) = plant(args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(
            err.contains(expect),
            "{args:?}: expected {expect:?} in {err:?}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn p_overrides_beat_params_files_in_any_order() {
    // An invalid -p given before a file that sets a valid value still wins (and is reported).
    let (code, err) = plant(&[
        "--ros-args",
        "-p",
        "model.gravity:=-1.0",
        "--params-file",
        "config/paper.yaml",
    ]);
    assert_eq!(code, Some(2));
    assert!(err.contains("'model.gravity' = -1.0"), "{err}");
}

#[test]
fn bad_domain_id_is_refused() {
    let out = Command::new(env!("CARGO_BIN_EXE_fjr_plant_node"))
        .args(["--ros-args", "--params-file", "config/paper.yaml"])
        .env("ROS_DOMAIN_ID", "300")
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("ROS_DOMAIN_ID"));
}

/// An RMW fjr does not speak is refused before anything is created, naming what it speaks; a bad
/// Zenoh override is named too. Neither gets as far as a middleware (no network needed).
#[test]
fn unsupported_rmw_and_bad_zenoh_config_are_refused() {
    let run = |env: &[(&str, &str)]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_fjr_controller_node"));
        c.args(["--ros-args", "--params-file", "config/paper.yaml"])
            .current_dir(root());
        for (k, v) in env {
            c.env(k, v);
        }
        let out = c.output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, err) = run(&[("RMW_IMPLEMENTATION", "rmw_connext_cpp")]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("RMW_IMPLEMENTATION='rmw_connext_cpp' is not supported"),
        "{err}"
    );
    assert!(
        err.contains("rmw_zenoh_cpp") && err.contains("rmw_fastrtps_cpp"),
        "{err}"
    );
    let (code, err) = run(&[
        ("RMW_IMPLEMENTATION", "rmw_zenoh_cpp"),
        ("ZENOH_CONFIG_OVERRIDE", "connect/endpoints"),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("ZENOH_CONFIG_OVERRIDE: 'connect/endpoints' is not key=value"),
        "{err}"
    );
}
