//! `--ros-args` parsing, the way rcl does it (ros2-client has none).
//!
//! ```text
//! fjr_plant_node --config x.yaml --ros-args -p plant.dt:=0.001 --params-file p.yaml \
//!     -r joint_states:=/robot/joint_states -r __ns:=/sim -- --more-user-args
//! ```
//!
//! Everything after `--ros-args` up to a lone `--` (or the end) is a ROS argument; several
//! `--ros-args` blocks may appear. All other arguments (with `argv[0]` first) are returned in
//! [`RosArgs::user_args`] for clap. Values are kept as raw strings: `-p gain:=[1, 2]` yields
//! `("gain", "[1, 2]")`, to be YAML-parsed by the parameter layer, like rcl does.
//!
//! Supported inside a ROS block (rcl, Jazzy):
//! - `-p NAME:=VALUE`, `--param NAME:=VALUE`
//! - `--params-file FILE` (repeatable, order kept; later files override earlier ones)
//! - `-r FROM:=TO`, `--remap FROM:=TO`, including `__node:=NAME` (alias `__name`) and `__ns:=/NS`,
//!   each optionally prefixed by a node name (`fjr_plant_node:__ns:=/x`, `fjr_plant_node:a:=b`)
//!   so that the rule only applies to that node.
//! - `--log-level [LOGGER:=]LEVEL`: the log level of the node's output (`debug`, `info`, `warn`,
//!   `error`, `fatal` = error; see [`crate::logging`]; a logger name is accepted and ignored).
//! - `-e E`, `--enclave E`: the SROS2 enclave (the last one wins; see [`crate::security`]).
//! - accepted and recorded, but not acted on: `--log-config-file F`, `--log-file-name N`,
//!   `--{enable,disable}-{rosout,stdout,external-lib}-logs`.
//!
//! Anything else starting with `-` inside a ROS block is an error, as in rcl.

use crate::names::{self, NameError, NodeIdentity};
use std::path::PathBuf;

/// A `-r FROM:=TO` rule.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// The node this rule is limited to (`node:from:=to`), or `None` for all nodes.
    pub node: Option<String>,
    /// Name to match (may be relative or private; expanded before matching).
    pub from: String,
    /// Replacement.
    pub to: String,
}

/// The parsed command line.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RosArgs {
    /// `--params-file` paths, in command-line order.
    pub params_files: Vec<PathBuf>,
    /// `-p name:=value` overrides, in order; values are raw (unparsed YAML) strings.
    pub param_overrides: Vec<(String, String)>,
    /// Topic/service remap rules, in order (first matching rule wins).
    pub remaps: Vec<Remap>,
    /// `__node:=NAME` rules: `(node prefix, new name)`, in order.
    pub node_name_rules: Vec<(Option<String>, String)>,
    /// `__ns:=NS` rules: `(node prefix, namespace)`, in order.
    pub namespace_rules: Vec<(Option<String>, String)>,
    /// `--log-level` values, raw (`debug`, `fjr_plant_node:=debug`).
    pub log_levels: Vec<String>,
    /// `-e/--enclave` (the last one given): the SROS2 enclave of the node's participant.
    pub enclave: Option<String>,
    /// The other recognised but unused flags, verbatim (e.g. `--disable-rosout-logs`).
    pub other_ros_flags: Vec<String>,
    /// Non-ROS arguments, `argv[0]` first, for clap.
    pub user_args: Vec<String>,
}

/// What is wrong with the command line. Every variant names the offending argument.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RosArgsError {
    /// A flag that needs a value was last.
    #[error("--ros-args: '{0}' needs a value")]
    MissingValue(String),
    /// A `-p`/`-r` value without `:=`.
    #[error("--ros-args: '{flag} {value}' must have the form NAME:=VALUE")]
    NoAssign {
        /// The flag.
        flag: String,
        /// Its value.
        value: String,
    },
    /// A flag rcl does not know.
    #[error("--ros-args: unknown ROS argument '{0}'")]
    Unknown(String),
    /// A rule with an empty side, a bad node prefix or a bad parameter name.
    #[error("--ros-args: '{flag} {value}': {reason}")]
    Invalid {
        /// The flag.
        flag: String,
        /// Its value.
        value: String,
        /// What is wrong.
        reason: String,
    },
}

/// Splits `a:=b`, or `None` when there is no `:=`.
fn split_assign(s: &str) -> Option<(&str, &str)> {
    s.split_once(":=")
}

/// Splits an optional `node:` prefix off the left side of a rule. A `:` that is part of
/// a name cannot occur (ROS names have none), so the first `:` separates the prefix.
fn split_node_prefix(lhs: &str) -> (Option<&str>, &str) {
    match lhs.split_once(':') {
        Some((node, rest)) => (Some(node), rest),
        None => (None, lhs),
    }
}

/// The value of `flag`: the next argument, or [`RosArgsError::MissingValue`] when `flag` was last.
fn value_of(args: &mut impl Iterator<Item = String>, flag: &str) -> Result<String, RosArgsError> {
    args.next()
        .ok_or_else(|| RosArgsError::MissingValue(flag.to_owned()))
}

fn invalid(flag: &str, value: &str, reason: impl Into<String>) -> RosArgsError {
    RosArgsError::Invalid {
        flag: flag.into(),
        value: value.into(),
        reason: reason.into(),
    }
}

const VALUELESS_FLAGS: &[&str] = &[
    "--enable-rosout-logs",
    "--disable-rosout-logs",
    "--enable-stdout-logs",
    "--disable-stdout-logs",
    "--enable-external-lib-logs",
    "--disable-external-lib-logs",
];

const VALUED_IGNORED_FLAGS: &[&str] = &["--log-config-file", "--log-file-name"];

impl RosArgs {
    /// Parses `std::env::args()`.
    pub fn from_env() -> Result<Self, RosArgsError> {
        Self::parse(std::env::args())
    }

    /// Parses a full argv (`argv[0]` first).
    pub fn parse<I, S>(args: I) -> Result<Self, RosArgsError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = RosArgs::default();
        let mut it = args.into_iter().map(Into::into);
        let mut in_ros = false;
        while let Some(arg) = it.next() {
            if !in_ros {
                if arg == "--ros-args" {
                    in_ros = true;
                } else {
                    out.user_args.push(arg);
                }
                continue;
            }
            match arg.as_str() {
                "--" => in_ros = false,
                "--ros-args" => {} // a new block while in one: harmless, as in rcl
                "-p" | "--param" => {
                    let v = value_of(&mut it, &arg)?;
                    let (name, value) = split_assign(&v).ok_or_else(|| RosArgsError::NoAssign {
                        flag: arg.clone(),
                        value: v.clone(),
                    })?;
                    if name.is_empty() {
                        return Err(invalid(&arg, &v, "empty parameter name"));
                    }
                    if name.contains(':') {
                        return Err(invalid(&arg, &v, "parameter names cannot contain ':' (node-prefixed -p is not supported; use a params file)"));
                    }
                    out.param_overrides
                        .push((name.to_owned(), value.to_owned()));
                }
                "--params-file" => {
                    let v = value_of(&mut it, &arg)?;
                    out.params_files.push(PathBuf::from(v));
                }
                "-r" | "--remap" => {
                    let v = value_of(&mut it, &arg)?;
                    let (lhs, to) = split_assign(&v).ok_or_else(|| RosArgsError::NoAssign {
                        flag: arg.clone(),
                        value: v.clone(),
                    })?;
                    let (node, from) = split_node_prefix(lhs);
                    if let Some(n) = node {
                        names::validate_node_name(n)
                            .map_err(|e| invalid(&arg, &v, format!("node prefix: {e}")))?;
                    }
                    if from.is_empty() || to.is_empty() {
                        return Err(invalid(&arg, &v, "both sides of := must be non-empty"));
                    }
                    let node = node.map(str::to_owned);
                    match from {
                        "__node" | "__name" => {
                            names::validate_node_name(to)
                                .map_err(|e| invalid(&arg, &v, e.to_string()))?;
                            out.node_name_rules.push((node, to.to_owned()));
                        }
                        "__ns" => {
                            let ns = names::absolute_namespace(to);
                            names::validate_namespace(&ns)
                                .map_err(|e| invalid(&arg, &v, e.to_string()))?;
                            out.namespace_rules.push((node, ns));
                        }
                        f if f.starts_with("__") => {
                            return Err(invalid(
                                &arg,
                                &v,
                                format!(
                                    "unsupported special remap '{f}' (only __node, __name, __ns)"
                                ),
                            ));
                        }
                        _ => out.remaps.push(Remap {
                            node,
                            from: from.to_owned(),
                            to: to.to_owned(),
                        }),
                    }
                }
                "--log-level" => {
                    let v = value_of(&mut it, &arg)?;
                    out.log_levels.push(v);
                }
                "-e" | "--enclave" => {
                    let v = value_of(&mut it, &arg)?;
                    crate::security::validate_enclave_name(&v)
                        .map_err(|e| invalid(&arg, &v, e.to_string()))?;
                    out.enclave = Some(v);
                }
                f if VALUELESS_FLAGS.contains(&f) => out.other_ros_flags.push(arg),
                f if VALUED_IGNORED_FLAGS.contains(&f) => {
                    let v = value_of(&mut it, &arg)?;
                    out.other_ros_flags.push(arg);
                    out.other_ros_flags.push(v);
                }
                _ => return Err(RosArgsError::Unknown(arg)),
            }
        }
        Ok(out)
    }

    /// The node name for a node created in code as `default_name`: the first `__node` rule that
    /// is unprefixed or prefixed with `default_name`, else `default_name`.
    pub fn node_name(&self, default_name: &str) -> String {
        self.node_name_rules
            .iter()
            .find(|(prefix, _)| prefix.as_deref().map_or(true, |p| p == default_name))
            .map_or_else(|| default_name.to_owned(), |(_, n)| n.clone())
    }

    /// The namespace for a node created in code as `default_name` with `default_ns`: the first
    /// `__ns` rule that is unprefixed or prefixed with `default_name`, else `default_ns` (made
    /// absolute).
    pub fn namespace(&self, default_name: &str, default_ns: &str) -> String {
        self.namespace_rules
            .iter()
            .find(|(prefix, _)| prefix.as_deref().map_or(true, |p| p == default_name))
            .map_or_else(|| names::absolute_namespace(default_ns), |(_, n)| n.clone())
    }

    /// Remap rules that apply to the node whose (final) name is `node_name`, in order.
    pub fn remaps_for(&self, node_name: &str) -> Vec<(String, String)> {
        self.remaps
            .iter()
            .filter(|r| r.node.as_deref().map_or(true, |p| p == node_name))
            .map(|r| (r.from.clone(), r.to.clone()))
            .collect()
    }
}

impl NodeIdentity {
    /// Applies the `__node`, `__ns` and topic rules of `args` to a node created in code as
    /// `default_name` in `default_ns`, and validates the result.
    pub fn from_args(
        args: &RosArgs,
        default_name: &str,
        default_ns: &str,
    ) -> Result<Self, NameError> {
        let name = args.node_name(default_name);
        let namespace = args.namespace(default_name, default_ns);
        names::validate_node_name(&name)?;
        names::validate_namespace(&namespace)?;
        let remaps = args.remaps_for(&name);
        Ok(NodeIdentity {
            name,
            namespace,
            remaps,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<RosArgs, RosArgsError> {
        RosArgs::parse(s.split_whitespace())
    }

    #[test]
    fn no_ros_args_passes_everything_to_the_user() {
        let a = parse("prog --config x.yaml -p foo -- bar").unwrap();
        assert_eq!(
            a.user_args,
            ["prog", "--config", "x.yaml", "-p", "foo", "--", "bar"]
        );
        assert_eq!(
            a,
            RosArgs {
                user_args: a.user_args.clone(),
                ..Default::default()
            }
        );
    }

    #[test]
    fn full_command_line() {
        let a = parse(
            "prog --config c.yaml --ros-args -p plant.dt:=0.001 --params-file a.yaml \
             --param gains:=[1,2] --params-file b.yaml -r joint_states:=/robot/js \
             --remap __node:=plant2 -r __ns:=/sim --log-level debug --enable-rosout-logs -- --verbose",
        )
        .unwrap();
        assert_eq!(a.user_args, ["prog", "--config", "c.yaml", "--verbose"]);
        assert_eq!(
            a.params_files,
            [PathBuf::from("a.yaml"), PathBuf::from("b.yaml")]
        );
        assert_eq!(
            a.param_overrides,
            [
                ("plant.dt".to_string(), "0.001".to_string()),
                ("gains".into(), "[1,2]".into())
            ]
        );
        assert_eq!(
            a.remaps,
            [Remap {
                node: None,
                from: "joint_states".into(),
                to: "/robot/js".into()
            }]
        );
        assert_eq!(a.node_name("fjr_plant_node"), "plant2");
        assert_eq!(a.namespace("fjr_plant_node", "/"), "/sim");
        assert_eq!(a.log_levels, ["debug"]);
        assert_eq!(a.other_ros_flags, ["--enable-rosout-logs"]);
    }

    #[test]
    fn several_blocks_and_end_without_double_dash() {
        let a = parse("prog --ros-args -p a:=1 -- x --ros-args -p b:=2").unwrap();
        assert_eq!(a.user_args, ["prog", "x"]);
        assert_eq!(a.param_overrides.len(), 2);
        assert_eq!(a.param_overrides[1], ("b".into(), "2".into()));
    }

    #[test]
    fn raw_values_keep_their_text() {
        // Whitespace inside a value arrives as one argv element from the shell.
        let a = RosArgs::parse([
            "prog",
            "--ros-args",
            "-p",
            "v:=[1.0, 2.5]",
            "-p",
            "s:='a:=b'",
            "-p",
            "e:=",
        ])
        .unwrap();
        assert_eq!(a.param_overrides[0], ("v".into(), "[1.0, 2.5]".into()));
        // Only the first := splits.
        assert_eq!(a.param_overrides[1], ("s".into(), "'a:=b'".into()));
        assert_eq!(a.param_overrides[2], ("e".into(), "".into()));
    }

    #[test]
    fn node_prefixed_rules_apply_only_to_that_node() {
        let a = parse(
            "prog --ros-args -r fjr_plant_node:__ns:=/x -r other:__node:=zzz -r fjr_plant_node:a:=b -r c:=d -r __ns:=rel",
        )
        .unwrap();
        assert_eq!(a.namespace("fjr_plant_node", "/"), "/x");
        // Unprefixed rule, made absolute like rcl.
        assert_eq!(a.namespace("fjr_controller_node", "/"), "/rel");
        assert_eq!(a.node_name("fjr_plant_node"), "fjr_plant_node");
        assert_eq!(a.node_name("other"), "zzz");
        assert_eq!(
            a.remaps_for("fjr_plant_node"),
            [("a".into(), "b".into()), ("c".into(), "d".into())]
        );
        assert_eq!(
            a.remaps_for("fjr_controller_node"),
            [("c".to_string(), "d".to_string())]
        );
    }

    #[test]
    fn errors_name_the_argument() {
        let e = parse("prog --ros-args -p foo").unwrap_err();
        assert_eq!(
            e,
            RosArgsError::NoAssign {
                flag: "-p".into(),
                value: "foo".into()
            }
        );
        assert!(e.to_string().contains("'-p foo'"), "{e}");

        let e = parse("prog --ros-args --frobnicate").unwrap_err();
        assert_eq!(
            e.to_string(),
            "--ros-args: unknown ROS argument '--frobnicate'"
        );

        assert_eq!(
            parse("prog --ros-args -r").unwrap_err(),
            RosArgsError::MissingValue("-r".into())
        );
        for flag in [
            "-p",
            "--param",
            "--params-file",
            "-r",
            "--remap",
            "--log-level",
            "-e",
            "--log-file-name",
        ] {
            let e = parse(&format!("prog --ros-args {flag}")).unwrap_err();
            assert_eq!(e, RosArgsError::MissingValue(flag.into()));
            assert_eq!(e.to_string(), format!("--ros-args: '{flag}' needs a value"));
        }
        assert!(matches!(
            parse("prog --ros-args -r a:=").unwrap_err(),
            RosArgsError::Invalid { .. }
        ));
        assert!(matches!(
            parse("prog --ros-args -p :=3").unwrap_err(),
            RosArgsError::Invalid { .. }
        ));
        assert!(matches!(
            parse("prog --ros-args -p n:x:=3").unwrap_err(),
            RosArgsError::Invalid { .. }
        ));
        assert!(matches!(
            parse("prog --ros-args -r __node:=9bad").unwrap_err(),
            RosArgsError::Invalid { .. }
        ));
        assert!(matches!(
            parse("prog --ros-args -r __ns:=/a//b").unwrap_err(),
            RosArgsError::Invalid { .. }
        ));
        assert!(matches!(
            parse("prog --ros-args -r __foo:=x").unwrap_err(),
            RosArgsError::Invalid { .. }
        ));
        assert!(matches!(
            parse("prog --ros-args -r 1node:a:=b").unwrap_err(),
            RosArgsError::Invalid { .. }
        ));
        // A stray user flag after the block ended is fine.
        assert!(parse("prog --ros-args -- --frobnicate").is_ok());
    }

    #[test]
    fn ignored_flags_consume_their_value() {
        let a =
            parse("prog --ros-args --log-config-file f.conf -e /enc --disable-stdout-logs -- u")
                .unwrap();
        assert_eq!(
            a.other_ros_flags,
            ["--log-config-file", "f.conf", "--disable-stdout-logs"]
        );
        assert_eq!(a.user_args, ["prog", "u"]);
        // -e/--enclave is no longer ignored: it is the SROS2 enclave (the last one wins).
        assert_eq!(a.enclave.as_deref(), Some("/enc"));
    }

    #[test]
    fn enclave_flag() {
        let a = parse("prog --ros-args -e /a --enclave /fjr/fjr_plant_node").unwrap();
        assert_eq!(a.enclave.as_deref(), Some("/fjr/fjr_plant_node"));
        assert_eq!(parse("prog").unwrap().enclave, None);
        let e = parse("prog --ros-args --enclave fjr/x").unwrap_err();
        assert!(
            matches!(&e, RosArgsError::Invalid { flag, value, .. } if flag == "--enclave" && value == "fjr/x"),
            "{e}"
        );
    }

    #[test]
    fn identity_from_args() {
        let args = RosArgs::parse(
            "prog --ros-args -r __ns:=/sim -r fjr_plant_node:__node:=plant -r plant:js:=/j -r other:x:=/y"
                .split_whitespace(),
        )
        .unwrap();
        let id = NodeIdentity::from_args(&args, "fjr_plant_node", "/").unwrap();
        assert_eq!(id.name, "plant");
        assert_eq!(id.namespace, "/sim");
        assert_eq!(id.fully_qualified_name(), "/sim/plant");
        // Node-prefixed topic rules match the final node name.
        assert_eq!(id.resolve("js").unwrap(), "/j");
        assert_eq!(id.resolve("x").unwrap(), "/sim/x");
        assert_eq!(
            id.ros2_name("~/terms").unwrap().to_string(),
            "/sim/plant/terms"
        );
        let nn = id.node_name().unwrap();
        assert_eq!(nn.fully_qualified_name(), "/sim/plant");
    }
}
