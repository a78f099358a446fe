//! `fjr sweep`: a bad spec is refused with exit code 2, a message naming the field and no output
//! at all; an interrupted sweep (stopped, or killed mid-run) resumes and ends with the file an
//! uninterrupted sweep writes, and until then nothing has the result's name.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fjr-sweep-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn fjr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fjr"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run fjr")
}

fn spec_file(d: &Path, body: &str) -> PathBuf {
    let f = d.join("spec.yaml");
    let paper = root().join("config/paper.yaml");
    std::fs::write(
        &f,
        format!("base: {{params_files: ['{}']}}\n{body}", paper.display()),
    )
    .unwrap();
    f
}

#[test]
fn bad_specs_exit_2_naming_the_field_and_write_nothing() {
    let cases: &[(&str, &str)] = &[
        ("design: grid\nparameters:\n  plant:model.stifness: {range: [50, 150], steps: 3}\n",
         "parameters.'plant:model.stifness': unknown parameter 'model.stifness'"),
        ("design: grid\nparameters:\n  controller:gains.k_p: {range: [20, 5], steps: 3}\n",
         "parameters.'controller:gains.k_p'.range: [20.0, 5.0] is inverted"),
        ("design: grid\nparameters:\n  controller:gains.k_p: {range: [5, 5], steps: 3}\n",
         "parameters.'controller:gains.k_p'.range: [5.0, 5.0] is empty"),
        ("design: grid\nparameters:\n  controller:gains.k_p: {range: [5, 10], steps: three}\n",
         "parameters.'controller:gains.k_p'.steps: expected an integer >= 2, got the string \"three\""),
        ("design: monte_carlo\nsamples: 0\nseed: 1\nparameters:\n  controller:gains.k_p: {range: [5, 10]}\n",
         "samples: 0: must be an integer >= 1"),
        ("design: grid\nparameters:\n  controller:gains.k_p: {range: [-1, 10], steps: 3}\n",
         "parameter 'gains.k_p[0]' = -1.0: must be finite and > 0"),
        ("design: grid\nparameters: {}\n", "parameters: empty"),
    ];
    for (body, expect) in cases {
        let d = dir("bad");
        let f = spec_file(&d, body);
        let out_csv = d.join("out.csv");
        let out = fjr(&[
            "sweep",
            f.to_str().unwrap(),
            "-o",
            out_csv.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{body}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains(&format!("sweep spec {}", f.display())),
            "{err}"
        );
        assert!(err.contains(expect), "expected {expect:?} in {err:?}");
        let left: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, ["spec.yaml"], "{body}: files left: {left:?}");
    }
    let out = fjr(&["sweep", "no/such/spec.yaml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read no/such/spec.yaml"));
}

const SPEC: &str = "duration: 1.0\ndesign: grid\nparameters:\n  all:model.stiffness: {scale: [0.5, 1.5], steps: 6}\n  controller:gains.k_p: {range: [4, 16], steps: 5}\n";

fn rows(p: &Path) -> usize {
    std::fs::read_to_string(p)
        .map(|t| t.lines().count().saturating_sub(2))
        .unwrap_or(0)
}

#[test]
fn a_killed_sweep_resumes_and_ends_as_an_uninterrupted_one() {
    let d = dir("kill");
    // 12 s runs, so that the sweep is still running when its first rows are in.
    let f = spec_file(&d, &SPEC.replace("duration: 1.0", "duration: 12.0"));
    let whole = d.join("whole.csv");
    let out = fjr(&[
        "sweep",
        f.to_str().unwrap(),
        "-o",
        whole.to_str().unwrap(),
        "-j",
        "2",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.starts_with("30 runs → "), "{summary}");

    let res = d.join("res.csv");
    let partial = d.join("res.csv.partial");
    let mut child = Command::new(env!("CARGO_BIN_EXE_fjr"))
        .args([
            "sweep",
            f.to_str().unwrap(),
            "-o",
            res.to_str().unwrap(),
            "-j",
            "1",
            "--batch",
            "1",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill it as soon as some runs are in the partial file (it runs 30 one at a time).
    let mut seen = 0;
    while seen == 0 {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        seen = rows(&partial);
        std::thread::yield_now();
    }
    let finished_early = child.try_wait().unwrap().is_some();
    child.kill().unwrap();
    child.wait().unwrap();
    if !finished_early {
        assert!(
            !res.exists(),
            "a killed sweep must not leave a complete-looking file"
        );
        let n = rows(&partial);
        assert!((1..30).contains(&n), "{n}");
    }
    let out = fjr(&["sweep", f.to_str().unwrap(), "-o", res.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    if !finished_early {
        assert!(err.contains("resuming"), "{err}");
    }
    assert!(!partial.exists());
    assert_eq!(
        std::fs::read_to_string(&res).unwrap(),
        std::fs::read_to_string(&whole).unwrap()
    );
}

#[test]
fn stop_after_leaves_a_partial_file_that_the_next_call_completes() {
    let d = dir("stop");
    let f = spec_file(&d, SPEC);
    let res = d.join("res.csv");
    let out = fjr(&[
        "sweep",
        f.to_str().unwrap(),
        "-o",
        res.to_str().unwrap(),
        "--stop-after",
        "4",
        "-j",
        "1",
        "--batch",
        "1",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("stopped after") && err.contains("of 30 runs done"),
        "{err}"
    );
    assert!(!res.exists());
    let n = rows(&d.join("res.csv.partial"));
    assert!((4..30).contains(&n), "{n}");
    // Another spec must not continue this file.
    let other = d.join("other.yaml");
    std::fs::write(
        &other,
        std::fs::read_to_string(&f)
            .unwrap()
            .replace("duration: 1.0", "duration: 0.5"),
    )
    .unwrap();
    let out = fjr(&[
        "sweep",
        other.to_str().unwrap(),
        "-o",
        res.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("holds runs of a different spec"));
    let out = fjr(&["sweep", f.to_str().unwrap(), "-o", res.to_str().unwrap()]);
    assert!(out.status.success());
    let text = std::fs::read_to_string(&res).unwrap();
    let runs: Vec<usize> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(runs, (0..30).collect::<Vec<_>>());
    // A finished result is not overwritten without --fresh.
    let out = fjr(&["sweep", f.to_str().unwrap(), "-o", res.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("exists (a finished sweep)"));
}
