//! Keystores made by the real sros2 (`ros2 security`, Jazzy's 0.13.0) from the project's policy,
//! for the SROS2 tests. Shared by fjr_ros's and the root package's tests (`#[path]`).
//!
//! Needs the `ros2` command: the one next to `FJR_PYTHON` (the venv `scripts/test-all` makes, with
//! sros2 from the ros2-cli wheels; sros2 finds its schemas through `AMENT_PREFIX_PATH`, set to the
//! venv here), else `ros2` on `PATH` (a sourced Jazzy). Missing = failure.
#![allow(dead_code)]

use std::{
    path::{Path, PathBuf},
    process::Command,
};

/// The policy the project ships.
pub fn policy() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|d| d.join("config/security/fjr.policy.xml").is_file())
        .expect("config/security/fjr.policy.xml above the crate")
        .join("config/security/fjr.policy.xml")
}

fn ros2() -> (PathBuf, Option<PathBuf>) {
    let python = std::env::var_os("FJR_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .ancestors()
                .find(|d| d.join(".venv/bin/python").exists())
                .map(|d| d.join(".venv/bin/python"))
                .unwrap_or_else(|| PathBuf::from(".venv/bin/python"))
        });
    let bin = python.parent().map(|b| b.join("ros2"));
    match bin {
        Some(b) if b.exists() => {
            let venv = b.parent().and_then(Path::parent).map(Path::to_owned);
            (b, venv)
        }
        _ => (PathBuf::from("ros2"), None),
    }
}

/// Runs `ros2 security ARGS…` with `ROS_DOMAIN_ID=domain` (sros2 writes it into the documents).
pub fn ros2_security(domain: u16, args: &[&str]) {
    let (bin, venv) = ros2();
    let mut cmd = Command::new(&bin);
    cmd.arg("security")
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string());
    if let Some(v) = venv {
        let prefix = match std::env::var_os("AMENT_PREFIX_PATH") {
            Some(p) if !p.is_empty() => {
                let mut s = v.into_os_string();
                s.push(":");
                s.push(p);
                s
            }
            _ => v.into_os_string(),
        };
        cmd.env("AMENT_PREFIX_PATH", prefix);
    }
    let out = cmd.output().unwrap_or_else(|e| {
        panic!(
            "{}: {e} (set FJR_PYTHON to a venv with sros2)",
            bin.display()
        )
    });
    assert!(
        out.status.success(),
        "ros2 security {args:?}: {}\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A fresh keystore in `dir` for `domain`, with the given enclaves, each with the permissions
/// `ros2 security create_permission` makes from the project's policy.
pub fn keystore(dir: &Path, domain: u16, enclaves: &[&str]) -> PathBuf {
    if dir.exists() {
        std::fs::remove_dir_all(dir).unwrap();
    }
    let ks = dir.to_str().unwrap();
    ros2_security(domain, &["create_keystore", ks]);
    let policy = policy();
    for e in enclaves {
        ros2_security(domain, &["create_enclave", ks, e]);
        ros2_security(
            domain,
            &["create_permission", ks, e, policy.to_str().unwrap()],
        );
    }
    dir.to_owned()
}

/// The directory of `enclave` in the keystore `ks`.
pub fn enclave_dir(ks: &Path, enclave: &str) -> PathBuf {
    ks.join("enclaves").join(enclave.trim_start_matches('/'))
}

/// A scratch directory for one test (removed first if it exists).
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fjr-sros2-{name}-{}", std::process::id()));
    if d.exists() {
        std::fs::remove_dir_all(&d).unwrap();
    }
    std::fs::create_dir_all(&d).unwrap();
    d
}
