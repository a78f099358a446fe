//! Running DDS tests inside a loopback-only network namespace, on anyone's machine.
//!
//! DDS discovers peers by multicast on every interface: a test that creates a `Context` on a
//! developer's laptop talks to the office network. Put this at the top of every such test:
//!
//! ```no_run
//! #[test]
//! fn talks_dds() {
//!     if !fjr_ros::isolation::isolate_or_reexec("talks_dds") {
//!         return; // the body ran (and passed) in an isolated child process
//!     }
//!     // ... create Contexts, publish, subscribe ...
//! }
//! ```
//!
//! Outside isolation, the call re-runs the current test executable with
//! `--exact <test_name> --nocapture --test-threads=1` under `unshare -rn` (a new user and network
//! namespace, no root needed), or `unshare -n` when user namespaces are refused but we are root.
//! A small `sh -c` brings `lo` up, enables multicast on it, routes `224.0.0.0/4` to it and sets
//! `FJR_NETNS=1`; the child then runs the body. The parent asserts the child succeeded and
//! panics with its output otherwise. If no namespace can be made it panics: never a silent skip.
//!
//! `test_name` is the test's path as libtest prints it (`module::tests::name` for unit tests,
//! the bare function name at the top level of an integration test file).

use std::{
    path::Path,
    process::{Command, Output, Stdio},
};

/// Set to `1` in the isolated child.
pub const ENV_VAR: &str = "FJR_NETNS";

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

/// Runs the calling test in a loopback-only network namespace.
///
/// Returns `true` when already isolated (`FJR_NETNS=1`, checked against `/proc/net/dev`): run the
/// test body. Otherwise re-runs this one test in a fresh namespace, panics if it failed, and
/// returns `false`: return from the test.
///
/// # Panics
/// When `FJR_NETNS=1` but interfaces other than `lo` exist (so a stray variable cannot let a
/// test talk to a real network), when no namespace can be created, when the child fails, or
/// when the child ran no test (a wrong `test_name`).
pub fn isolate_or_reexec(test_name: &str) -> bool {
    if std::env::var(ENV_VAR).as_deref() == Ok("1") {
        let ifs = network_interfaces();
        assert!(
            only_loopback(),
            "{ENV_VAR}=1 but this network namespace is not loopback-only (interfaces: {ifs:?}); \
             refusing to run DDS traffic here"
        );
        return true;
    }
    let flags = match unshare_flags() {
        Ok(f) => f,
        Err(e) => panic!("cannot isolate DDS test '{test_name}': {e}"),
    };
    let exe = std::env::current_exe().expect("current test executable path");
    let out = reexec(flags, &exe, test_name);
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
    false
}

fn reexec(flags: &str, exe: &Path, test_name: &str) -> Output {
    Command::new("unshare")
        .arg(flags)
        .args(["sh", "-c", SETUP])
        .arg(exe)
        .args(["--exact", test_name, "--nocapture", "--test-threads=1"])
        .env(ENV_VAR, "1")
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
        if !isolate_or_reexec("isolation::tests::child_sees_only_loopback_with_multicast") {
            return;
        }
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
    fn proc_net_dev_parses() {
        let ifs = network_interfaces().unwrap();
        assert!(ifs.iter().any(|i| i == "lo"), "{ifs:?}");
    }
}
