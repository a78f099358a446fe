//! Running DDS tests inside a loopback-only network namespace, each in a DDS domain of its own, on
//! anyone's machine.
//!
//! DDS discovers peers by multicast on every interface: a test that creates a `Context` on a
//! developer's laptop talks to the office network. Put this at the top of every such test:
//!
//! ```no_run
//! #[test]
//! fn talks_dds() {
//!     let Some(iso) = fjr_ros::isolated!() else {
//!         return; // the body ran (and passed) in an isolated child process
//!     };
//!     let ctx = fjr_ros::context::create_context_in_domain(iso.domain).unwrap();
//!     // ... publish, subscribe; a child process gets ROS_DOMAIN_ID = iso.domain ...
//! }
//! ```
//!
//! [`isolated!`](crate::isolated) takes the test's libtest name from where it is written (the
//! test function's path, see [`test_name!`](crate::test_name)), so it must stand in the test
//! function itself, not in a closure or an async block (it panics there).
//!
//! Outside isolation, the call re-runs the current test executable with
//! `--exact <test_name> --nocapture --test-threads=1` under `unshare -rn` (a new user and network
//! namespace, no root needed), or `unshare -n` when user namespaces are refused but we are root.
//! A small `sh -c` brings `lo` up, enables multicast on it, routes `224.0.0.0/4` to it and sets
//! `FJR_NETNS=1`; the child then runs the body. The parent asserts the child succeeded and
//! panics with its output otherwise. If no namespace can be made it panics: never a silent skip.
//!
//! **Domains.** Each test gets [`Isolated::domain`] and [`Isolated::second_domain`], a pair of
//! `ROS_DOMAIN_ID`s no other test of the same binary gets: a process-wide counter hands out pairs
//! from [`FIRST_DOMAIN`] on, and panics when they run out (more than
//! [`MAX_TESTS_PER_BINARY`] isolated tests in one binary) rather than ever handing one out twice.
//! The parent allocates the pair when it re-executes a test and passes it to the child in
//! [`DOMAIN_ENV_VAR`]; when the whole run is already isolated (`scripts/netns cargo test`, all
//! tests of a binary in one namespace, in parallel threads), the counter of that process allocates
//! it. Test binaries run one after another, so only tests of one binary ever share a namespace.
//!
//! `test_name` (for [`isolate`]) is the test's path as libtest prints it (`module::tests::name`
//! for unit tests, the bare function name at the top level of an integration test file).

use std::{
    path::Path,
    process::{Command, Output, Stdio},
    sync::atomic::{AtomicU16, Ordering},
};

use crate::context::MAX_DOMAIN_ID;

/// Set to `1` in the isolated child.
pub const ENV_VAR: &str = "FJR_NETNS";

/// Set in a re-executed child: the first of the two domain ids its parent allocated for it.
pub const DOMAIN_ENV_VAR: &str = "FJR_TEST_DOMAIN";

/// The first domain id handed out (0, every ROS tool's default, is never used).
pub const FIRST_DOMAIN: u16 = 1;

/// How many isolated tests one test binary can have: domain ids come in pairs, up to
/// [`MAX_DOMAIN_ID`].
pub const MAX_TESTS_PER_BINARY: u16 = (MAX_DOMAIN_ID + 1 - FIRST_DOMAIN) / 2;

static NEXT_DOMAIN: AtomicU16 = AtomicU16::new(FIRST_DOMAIN);

/// Allocates a pair of domain ids no other caller in this process gets.
///
/// # Panics
/// When the ids are used up (more than [`MAX_TESTS_PER_BINARY`] calls).
pub fn allocate_domain_pair() -> u16 {
    let d = NEXT_DOMAIN.fetch_add(2, Ordering::Relaxed);
    assert!(
        (FIRST_DOMAIN..MAX_DOMAIN_ID).contains(&d),
        "more than {MAX_TESTS_PER_BINARY} isolated DDS tests in one test binary: no unique \
         ROS_DOMAIN_ID left (split the binary)"
    );
    d
}

/// What an isolated test runs with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Isolated {
    /// The test's libtest name.
    pub name: String,
    /// Its `ROS_DOMAIN_ID`: no other test of this binary uses it.
    pub domain: u16,
}

impl Isolated {
    /// A second domain of this test's own (`domain + 1`), for a test that needs two.
    pub fn second_domain(&self) -> u16 {
        self.domain + 1
    }
}

/// The libtest name of the test function a [`test_name!`](crate::test_name) stands in, from the
/// `std::any::type_name` of a marker function defined there (`crate::module::test::marker`): the
/// path without the crate and the marker.
///
/// # Panics
/// When the marker is not directly in a function (a closure or an async block in between).
pub fn test_name_from_marker(marker_path: &str) -> String {
    assert!(
        !marker_path.contains('{'),
        "fjr_ros::isolated!/test_name! must be used in the test function itself, not in a \
         closure or async block ({marker_path})"
    );
    let path = marker_path
        .rsplit_once("::")
        .map_or(marker_path, |(p, _marker)| p);
    path.split_once("::")
        .map_or(path, |(_crate, p)| p)
        .to_owned()
}

/// The libtest name of the enclosing test function (e.g. `isolation::tests::name` in a unit test,
/// `name` at the top of an integration test file).
#[macro_export]
macro_rules! test_name {
    () => {{
        fn __fjr_test_name_marker() {}
        $crate::isolation::test_name_from_marker(::std::any::type_name_of_val(
            &__fjr_test_name_marker,
        ))
    }};
}

/// `Some(`[`Isolated`]`)`: run the test body, in a loopback-only namespace, with the test's own
/// domain; `None`: the body already ran (and passed) in an isolated child, return. See
/// [`isolate`] (this is `isolate(&test_name!())`) and the [module](crate::isolation) docs.
#[macro_export]
macro_rules! isolated {
    () => {
        $crate::isolation::isolate(&$crate::test_name!())
    };
}

/// The network interfaces of the current network namespace, from `/proc/net/dev`.
///
/// `/proc/net` follows the caller's network namespace, unlike `/sys/class/net`, which shows the
/// namespace of whoever mounted `/sys` (so after a bare `unshare -n` it still lists `eth0`).
pub fn network_interfaces() -> std::io::Result<Vec<String>> {
    let text = std::fs::read_to_string("/proc/net/dev")?;
    Ok(text
        .lines()
        .skip(2)
        .filter_map(|l| l.split_once(':').map(|(name, _)| name.trim().to_owned()))
        .collect())
}

/// True when the only network interface is `lo`.
pub fn only_loopback() -> bool {
    matches!(network_interfaces(), Ok(ifs) if ifs == ["lo"])
}

/// The shell snippet run inside the new namespace before exec'ing the test.
const SETUP: &str = "ip link set lo up && ip link set lo multicast on && \
                     ip route replace 224.0.0.0/4 dev lo && exec \"$0\" \"$@\"";

fn euid_is_root() -> bool {
    // /proc/self/status: "Uid:\treal\teffective\t...". No libc dependency needed.
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .and_then(|l| l.split_whitespace().nth(2).map(|e| e == "0"))
        })
        .unwrap_or(false)
}

/// Which `unshare` flags work here, probed by running `true` with them.
fn unshare_flags() -> Result<&'static str, String> {
    let probe = |flags: &str| {
        Command::new("unshare")
            .args([flags, "true"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .output()
    };
    let user = match probe("-rn") {
        Ok(o) if o.status.success() => return Ok("-rn"),
        Ok(o) => String::from_utf8_lossy(&o.stderr).trim().to_owned(),
        Err(e) => return Err(format!("cannot run `unshare` (util-linux): {e}")),
    };
    if euid_is_root() {
        match probe("-n") {
            Ok(o) if o.status.success() => return Ok("-n"),
            Ok(o) => {
                return Err(format!(
                    "`unshare -rn` failed ({user}) and `unshare -n` as root failed ({})",
                    String::from_utf8_lossy(&o.stderr).trim()
                ))
            }
            Err(e) => return Err(format!("cannot run `unshare`: {e}")),
        }
    }
    Err(format!(
        "`unshare -rn` failed ({user}) and we are not root; enable unprivileged user namespaces \
         (sysctl kernel.unprivileged_userns_clone=1 / user.max_user_namespaces) or run the tests \
         inside a loopback-only network namespace with {ENV_VAR}=1"
    ))
}

fn describe(out: &Output) -> String {
    format!(
        "status: {}\n--- child stdout ---\n{}\n--- child stderr ---\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Runs the calling test in a loopback-only network namespace, with a domain of its own.
///
/// Returns `Some` when already isolated (`FJR_NETNS=1`, checked against `/proc/net/dev`): run the
/// test body with [`Isolated::domain`] (the parent's allocation from [`DOMAIN_ENV_VAR`], or this
/// process's). Otherwise allocates the test's domains, re-runs this one test in a fresh namespace,
/// panics if it failed, and returns `None`: return from the test.
///
/// # Panics
/// When `FJR_NETNS=1` but interfaces other than `lo` exist (so a stray variable cannot let a
/// test talk to a real network), when no namespace can be created, when the child fails, when the
/// child ran no test (a wrong `test_name`), or when the domains are used up.
pub fn isolate(test_name: &str) -> Option<Isolated> {
    if std::env::var(ENV_VAR).as_deref() == Ok("1") {
        let ifs = network_interfaces();
        assert!(
            only_loopback(),
            "{ENV_VAR}=1 but this network namespace is not loopback-only (interfaces: {ifs:?}); \
             refusing to run DDS traffic here"
        );
        let domain = match std::env::var(DOMAIN_ENV_VAR) {
            Ok(v) => match v.parse::<u16>() {
                Ok(d) if (FIRST_DOMAIN..MAX_DOMAIN_ID).contains(&d) => d,
                _ => panic!("{DOMAIN_ENV_VAR}='{v}': expected a domain id in {FIRST_DOMAIN}..{MAX_DOMAIN_ID}"),
            },
            Err(_) => allocate_domain_pair(),
        };
        eprintln!(
            "isolated DDS test '{test_name}': ROS_DOMAIN_ID {domain} (and {})",
            domain + 1
        );
        return Some(Isolated {
            name: test_name.to_owned(),
            domain,
        });
    }
    let flags = match unshare_flags() {
        Ok(f) => f,
        Err(e) => panic!("cannot isolate DDS test '{test_name}': {e}"),
    };
    let exe = std::env::current_exe().expect("current test executable path");
    let out = reexec(flags, &exe, test_name, allocate_domain_pair());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "isolated run of '{test_name}' failed\n{}",
        describe(&out)
    );
    // libtest prints "running 0 tests" when --exact matched nothing: that is not a pass.
    assert!(
        stdout.contains("running 1 test"),
        "isolated run of '{test_name}' ran no test (is the name the full libtest path?)\n{}",
        describe(&out)
    );
    None
}

/// [`isolate`] for callers that need no domain: `true` = run the body, `false` = return.
/// Prefer [`isolated!`](crate::isolated), which also names the test.
pub fn isolate_or_reexec(test_name: &str) -> bool {
    isolate(test_name).is_some()
}

fn reexec(flags: &str, exe: &Path, test_name: &str, domain: u16) -> Output {
    Command::new("unshare")
        .arg(flags)
        .args(["sh", "-c", SETUP])
        .arg(exe)
        .args(["--exact", test_name, "--nocapture", "--test-threads=1"])
        .env(ENV_VAR, "1")
        .env(DOMAIN_ENV_VAR, domain.to_string())
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("cannot start `unshare` for '{test_name}': {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Passes only inside isolation: outside it, the body cannot be reached without the re-exec,
    /// and with a forged `FJR_NETNS=1` `isolate_or_reexec` panics on the extra interfaces.
    #[test]
    fn child_sees_only_loopback_with_multicast() {
        let Some(iso) = crate::isolated!() else {
            return;
        };
        assert_eq!(
            iso.name,
            "isolation::tests::child_sees_only_loopback_with_multicast"
        );
        assert!(iso.domain >= FIRST_DOMAIN && iso.second_domain() <= MAX_DOMAIN_ID);
        assert_eq!(network_interfaces().unwrap(), ["lo"]);
        let out = Command::new("ip")
            .args(["-o", "link", "show", "lo"])
            .output()
            .unwrap();
        let link = String::from_utf8_lossy(&out.stdout);
        assert!(link.contains("MULTICAST") && link.contains("UP"), "{link}");
        let out = Command::new("ip")
            .args(["route", "show", "224.0.0.0/4"])
            .output()
            .unwrap();
        assert!(String::from_utf8_lossy(&out.stdout).contains("dev lo"));
    }

    #[test]
    fn wrong_test_name_is_not_a_pass() {
        if std::env::var(ENV_VAR).as_deref() == Ok("1") {
            return; // only meaningful from the outside
        }
        let r = std::panic::catch_unwind(|| isolate_or_reexec("isolation::tests::no_such_test"));
        let msg = r
            .expect_err("must panic")
            .downcast::<String>()
            .map(|s| *s)
            .unwrap_or_default();
        assert!(msg.contains("ran no test"), "{msg}");
    }

    #[test]
    fn test_names_come_from_the_enclosing_function() {
        assert_eq!(
            crate::test_name!(),
            "isolation::tests::test_names_come_from_the_enclosing_function"
        );
        assert_eq!(
            test_name_from_marker("dds::lockstep_regulation::__fjr_test_name_marker"),
            "lockstep_regulation"
        );
        let in_closure = std::panic::catch_unwind(|| crate::test_name!());
        assert!(in_closure.is_err());
    }

    #[test]
    fn domain_pairs_are_never_handed_out_twice() {
        let a = allocate_domain_pair();
        let b = allocate_domain_pair();
        assert!(a >= FIRST_DOMAIN && b >= FIRST_DOMAIN);
        assert!(a.abs_diff(b) >= 2, "{a} {b}");
        assert!(
            a < MAX_DOMAIN_ID && b < MAX_DOMAIN_ID,
            "{a} {b}: room for the second"
        );
        assert_eq!(MAX_TESTS_PER_BINARY, 116);
    }

    #[test]
    fn proc_net_dev_parses() {
        let ifs = network_interfaces().unwrap();
        assert!(ifs.iter().any(|i| i == "lo"), "{ifs:?}");
    }
}
