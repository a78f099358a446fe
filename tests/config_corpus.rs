//! The corpus of invalid configurations (issue 8, "Bad input"): every case under
//! `tests/configs/invalid/` makes both node binaries exit 2 with exactly one error line that names
//! the node, the parameter, the offending value and the rule (as far as the case has them), and
//! never panics; the same values are refused at runtime by the parameter services' decision code
//! (`ros2 param set`), keeping the old value.
//!
//! A case is a params file whose header says what it expects:
//! ```text
//! # <what is wrong>
//! # nodes: plant controller        (the binaries it is run on)
//! # expect: <substring> | <substring> | …   (all in the one error line)
//! # runtime: <substring> | …       (optional: what `ros2 param set` of the same values says, when
//! #                                 it differs; `n/a` when the file is refused as a whole)
//! ```
//! or a command line in `cli.cases` (a missing file, bad `-p`, the empty file, which cannot carry a
//! header). `README.md` there lists every case.
//!
//! The binaries are run with `ROS_DOMAIN_ID=300` (out of range): the parameters are checked before
//! the DDS context is created, so a case that were wrongly accepted exits 2 with a ROS_DOMAIN_ID
//! error instead of joining a DDS domain; the test tells the two apart. No network namespace is
//! needed, as in tests/node_cli.rs, whose way of running the binaries this follows.

use fjr_core::params::{parse_params_file, ParamSet, ParamSpec};
use fjr_ros::param_server::{raw_value, ParamStore};
use fjr_ros::shell::NodeDecl;
use ros2_client::parameters::raw;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

const DIR: &str = "tests/configs/invalid";

#[derive(Debug, Clone, Copy, PartialEq)]
enum Node {
    Plant,
    Controller,
}

impl Node {
    fn parse(s: &str) -> Node {
        match s {
            "plant" => Node::Plant,
            "controller" => Node::Controller,
            other => panic!("unknown node '{other}' in a case header"),
        }
    }

    fn exe(self) -> &'static str {
        match self {
            Node::Plant => env!("CARGO_BIN_EXE_fjr_plant_node"),
            Node::Controller => env!("CARGO_BIN_EXE_fjr_controller_node"),
        }
    }

    fn decl(self) -> NodeDecl {
        match self {
            Node::Plant => fjr_plant_node::node::DECL,
            Node::Controller => fjr_controller_node::node::DECL,
        }
    }

    fn fqn(self) -> String {
        format!("/{}", self.decl().name)
    }
}

/// One case: what to run, on which nodes, and what the error line must hold.
#[derive(Debug)]
struct Case {
    label: String,
    nodes: Vec<Node>,
    args: Vec<String>,
    expect: Vec<String>,
    /// The params file, for the runtime check.
    file: Option<PathBuf>,
    /// What the runtime path must say: `None` = the same as `expect`; `Some(empty)` = n/a.
    runtime: Option<Vec<String>>,
}

fn substrings(s: &str) -> Vec<String> {
    s.split(" | ")
        .map(|p| p.trim().to_string())
        .filter(|p| !p.is_empty())
        .collect()
}

fn header<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    let tag = format!("# {key}:");
    text.lines()
        .take_while(|l| l.starts_with('#'))
        .find_map(|l| l.strip_prefix(&tag))
        .map(str::trim)
}

fn case_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join(DIR))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    files.sort();
    files
}

fn file_cases() -> Vec<Case> {
    case_files()
        .into_iter()
        .filter_map(|path| {
            let text = std::fs::read_to_string(&path).unwrap();
            let expect = header(&text, "expect")?;
            let rel = Path::new(DIR).join(path.file_name().unwrap());
            let nodes = header(&text, "nodes")
                .unwrap_or_else(|| panic!("{}: no `# nodes:` line", rel.display()))
                .split_whitespace()
                .map(Node::parse)
                .collect();
            let runtime = header(&text, "runtime").map(|r| {
                if r == "n/a" {
                    Vec::new()
                } else {
                    substrings(r)
                }
            });
            Some(Case {
                label: rel.display().to_string(),
                nodes,
                args: vec![
                    "--ros-args".into(),
                    "--params-file".into(),
                    rel.display().to_string(),
                ],
                expect: substrings(expect),
                file: Some(path),
                runtime,
            })
        })
        .collect()
}

fn cli_cases() -> Vec<Case> {
    let text = std::fs::read_to_string(root().join(DIR).join("cli.cases")).unwrap();
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let parts: Vec<&str> = l.split(" :: ").collect();
            assert_eq!(parts.len(), 3, "cli.cases: bad line {l:?}");
            Case {
                label: format!("cli.cases: {}", parts[1]),
                nodes: parts[0].split_whitespace().map(Node::parse).collect(),
                args: parts[1].split_whitespace().map(String::from).collect(),
                expect: substrings(parts[2]),
                file: None,
                runtime: Some(Vec::new()),
            }
        })
        .collect()
}

/// Runs a node binary on `args` (out-of-range domain id, see the module docs); (exit code, stderr).
fn run(node: Node, args: &[String]) -> (Option<i32>, String) {
    let child = Command::new(node.exe())
        .args(args)
        .current_dir(root())
        .env("ROS_DOMAIN_ID", "300")
        .env_remove("RUST_LOG")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(Duration::from_secs(30)) {
        Ok(out) => {
            let out = out.unwrap();
            (
                out.status.code(),
                String::from_utf8_lossy(&out.stderr).into_owned(),
            )
        }
        Err(_) => {
            // Ours, by its id: a binary that hangs must not outlive the test.
            let _ = Command::new("kill")
                .args(["-KILL", &pid.to_string()])
                .status();
            (None, format!("timed out after 30 s: {node:?} {args:?}"))
        }
    }
}

/// What is wrong with one run, if anything.
fn judge(case: &Case, node: Node, code: Option<i32>, stderr: &str) -> Option<String> {
    let what = format!("{} [{node:?}]", case.label);
    if stderr.contains("panicked") {
        return Some(format!("{what}: panicked: {stderr}"));
    }
    if stderr.contains("ROS_DOMAIN_ID") {
        return Some(format!(
            "{what}: accepted (it got as far as the DDS context): {stderr}"
        ));
    }
    if code != Some(2) {
        return Some(format!("{what}: exit code {code:?}, not 2: {stderr}"));
    }
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
    let others: Vec<&str> = stderr
        .lines()
        .filter(|l| !l.starts_with("error") && !l.starts_with("usage:"))
        .filter(|l| !l.starts_with("Parameters: later --params-file"))
        .collect();
    if errors.len() != 1 || !others.is_empty() {
        return Some(format!(
            "{what}: expected exactly one error line (and the usage), got: {stderr}"
        ));
    }
    let line = errors[0];
    let name = node.decl().name;
    if !(line.starts_with(&format!("error: /{name}: "))
        || line.starts_with(&format!("error: {name}: "))
        || line.starts_with(&format!("error: /robot1/{name}: ")))
    {
        return Some(format!("{what}: the error does not name the node: {line}"));
    }
    let missing: Vec<&String> = case.expect.iter().filter(|e| !line.contains(*e)).collect();
    if !missing.is_empty() {
        return Some(format!("{what}: {missing:?} not in: {line}"));
    }
    None
}

#[test]
fn every_invalid_configuration_exits_2_with_one_error_naming_it() {
    let cases: Vec<Case> = file_cases().into_iter().chain(cli_cases()).collect();
    assert!(
        cases.len() >= 30,
        "the corpus has {} cases, fewer than 30",
        cases.len()
    );
    let mut failures = Vec::new();
    let mut runs = 0;
    for case in &cases {
        assert!(!case.nodes.is_empty(), "{}: no nodes", case.label);
        assert!(!case.expect.is_empty(), "{}: expects nothing", case.label);
        for &node in &case.nodes {
            let (code, stderr) = run(node, &case.args);
            runs += 1;
            failures.extend(judge(case, node, code, &stderr));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {runs} runs failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// The guard the corpus relies on: a valid configuration gets past the parameters and stops at the
/// out-of-range domain id, so an invalid case that were accepted would be seen as such.
#[test]
fn a_valid_configuration_reaches_the_domain_id_check() {
    for node in [Node::Plant, Node::Controller] {
        let (code, stderr) = run(
            node,
            &[
                "--ros-args".into(),
                "--params-file".into(),
                "config/paper.yaml".into(),
            ],
        );
        assert_eq!(code, Some(2), "{stderr}");
        assert!(
            stderr.contains("ROS_DOMAIN_ID='300' is invalid"),
            "{stderr}"
        );
    }
}

/// Every case file is in the corpus (a header, or a line of cli.cases) and in its README.
#[test]
fn every_case_is_run_and_listed() {
    let readme = std::fs::read_to_string(root().join(DIR).join("README.md")).unwrap();
    let cli = std::fs::read_to_string(root().join(DIR).join("cli.cases")).unwrap();
    for path in case_files() {
        let name = path.file_name().unwrap().to_str().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            header(&text, "expect").is_some() || cli.contains(&format!("{DIR}/{name}")),
            "{name} has no `# expect:` header and no line in cli.cases"
        );
        assert!(
            readme.contains(&format!("`{name}`")),
            "{name} is not in README.md"
        );
    }
}

/// The node's raw values of a case file, as the node reads them (shared values of the other node
/// skipped), or None when the file is refused as a whole.
fn raw_values(text: &str, file: &str, node: Node) -> Option<Vec<fjr_core::params::RawParam>> {
    let decl = node.decl();
    let own = |n: &str| decl.params.iter().any(|s| s.name == n);
    let other = |n: &str| {
        decl.others
            .iter()
            .any(|o: &&[ParamSpec]| o.iter().any(|s| s.name == n))
    };
    let raw = parse_params_file(text, file, &node.fqn()).ok()?;
    Some(
        raw.into_iter()
            .filter(|r| own(&r.name) || !(r.shared && other(&r.name)))
            .collect(),
    )
}

/// The same values through `ros2 param set`, one parameter at a time as a user sets them, on the
/// parameter services' decision code (`ParamStore`, no DDS) of a node running on its defaults:
/// the first refusal gives the same rule (or, for structural parameters, says they are
/// read-only), a refused set changes nothing and announces nothing.
#[test]
fn the_runtime_path_refuses_the_same_values_keeping_the_old_ones() {
    let mut failures = Vec::new();
    let mut checked = 0;
    for case in file_cases() {
        let runtime = case.runtime.as_ref().unwrap_or(&case.expect);
        let text = std::fs::read_to_string(case.file.as_ref().unwrap()).unwrap();
        for &node in &case.nodes {
            let what = format!("{} [{node:?}] at runtime", case.label);
            let Some(raw) = raw_values(&text, &case.label, node) else {
                if !runtime.is_empty() {
                    failures.push(format!(
                        "{what}: the file is refused as a whole; mark it `# runtime: n/a`"
                    ));
                }
                continue;
            };
            if runtime.is_empty() {
                failures.push(format!("{what}: marked n/a but has values to set: {raw:?}"));
                continue;
            }
            let decl = node.decl();
            let (store, live, changes) =
                ParamStore::new(ParamSet::defaults(decl.params), decl.check, node.fqn());
            let mut refusal = None;
            for r in &raw {
                let before = live.snapshot();
                let out = store.set(
                    &[raw::Parameter {
                        name: r.name.clone(),
                        value: raw_value(&r.value),
                    }],
                    ros2_client::builtin_interfaces::Time::ZERO,
                );
                let result = out.combined();
                if result.successful {
                    continue;
                }
                if live.snapshot() != before || out.event.is_some() {
                    failures.push(format!(
                        "{what}: a refused set of '{}' changed the values",
                        r.name
                    ));
                }
                refusal = Some(result.reason);
                break;
            }
            // Whatever was accepted before the refusal was announced; nothing else.
            while changes.try_recv().is_ok() {}
            checked += 1;
            match refusal {
                None => failures.push(format!("{what}: every value was accepted: {raw:?}")),
                Some(reason) => {
                    let missing: Vec<&String> =
                        runtime.iter().filter(|e| !reason.contains(*e)).collect();
                    if !missing.is_empty() {
                        failures.push(format!("{what}: {missing:?} not in: {reason}"));
                    }
                    if reason.contains('\n') || reason.trim().is_empty() {
                        failures.push(format!("{what}: not one line: {reason:?}"));
                    }
                }
            }
            // The values the node runs on are still valid.
            if let Err(e) = (decl.check)(&live.snapshot()) {
                failures.push(format!("{what}: the store holds an invalid set: {e}"));
            }
        }
    }
    assert!(checked >= 30, "only {checked} runtime checks");
    assert!(
        failures.is_empty(),
        "{} runtime checks failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
