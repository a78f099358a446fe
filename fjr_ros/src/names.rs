//! ROS 2 name rules and topic-name resolution (expansion + remapping), as rcl does them.
//!
//! ros2-client's `Name` knows neither `~`, `{node}` substitution nor remapping, so node crates
//! resolve every topic here first and hand ros2-client an absolute name:
//!
//! ```
//! # use fjr_ros::names::*;
//! let remaps = vec![("joint_states".to_string(), "/robot/joint_states".to_string())];
//! assert_eq!(resolve_topic_name("joint_states", "plant", "/sim", &remaps).unwrap(), "/robot/joint_states");
//! assert_eq!(resolve_topic_name("~/terms", "plant", "/sim", &remaps).unwrap(), "/sim/plant/terms");
//! assert_eq!(split_absolute("/sim/plant/terms"), ("/sim/plant", "terms"));
//! ```

/// A name that breaks the ROS 2 naming rules.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid {kind} '{name}': {reason}")]
pub struct NameError {
    /// "node name", "namespace" or "topic name".
    pub kind: &'static str,
    /// The offending name.
    pub name: String,
    /// The rule it breaks.
    pub reason: String,
}

fn err(kind: &'static str, name: &str, reason: impl Into<String>) -> NameError {
    NameError {
        kind,
        name: name.to_owned(),
        reason: reason.into(),
    }
}

/// Checks a slash-separated token list (no leading slash): tokens non-empty, `[A-Za-z0-9_]`, not
/// starting with a digit, no `__` (rcl allows `__` in topic names, ros2-client's `Name` does not).
fn check_tokens(kind: &'static str, full: &str, body: &str) -> Result<(), NameError> {
    for tok in body.split('/') {
        if tok.is_empty() {
            return Err(err(kind, full, "empty token (repeated or trailing '/')"));
        }
        if let Some(c) = tok
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
        {
            return Err(err(
                kind,
                full,
                format!("character {c:?} is not allowed (only A-Z a-z 0-9 _ /)"),
            ));
        }
        if tok.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(err(
                kind,
                full,
                format!("token '{tok}' starts with a digit"),
            ));
        }
        if tok.contains("__") {
            return Err(err(kind, full, "repeated underscores '__' are not allowed"));
        }
    }
    Ok(())
}

/// Validates a node name: non-empty, `[A-Za-z0-9_]`, not starting with a digit, at most 255
/// characters (rmw_validate_node_name).
pub fn validate_node_name(name: &str) -> Result<(), NameError> {
    const KIND: &str = "node name";
    if name.is_empty() {
        return Err(err(KIND, name, "must not be empty"));
    }
    if name.len() > 255 {
        return Err(err(KIND, name, "longer than 255 characters"));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
    {
        return Err(err(
            KIND,
            name,
            format!("character {c:?} is not allowed (only A-Z a-z 0-9 _)"),
        ));
    }
    if name.starts_with(|c: char| c.is_ascii_digit()) {
        return Err(err(KIND, name, "must not start with a digit"));
    }
    Ok(())
}

/// Validates an absolute namespace: starts with `/`, then `/`-separated tokens as in a topic
/// name, no trailing `/` except for the root namespace `/` (rmw_validate_namespace).
pub fn validate_namespace(ns: &str) -> Result<(), NameError> {
    const KIND: &str = "namespace";
    let Some(body) = ns.strip_prefix('/') else {
        return Err(err(KIND, ns, "must start with '/'"));
    };
    if body.is_empty() {
        return Ok(());
    }
    check_tokens(KIND, ns, body)
}

/// Makes a namespace absolute the way rcl does for node creation: `""` → `/`, `a/b` → `/a/b`.
/// (Does not validate.)
pub fn absolute_namespace(ns: &str) -> String {
    if ns.starts_with('/') {
        ns.to_owned()
    } else {
        format!("/{ns}")
    }
}

/// Validates a fully qualified topic name: `/`, then tokens; no trailing `/`.
pub fn validate_absolute_topic(name: &str) -> Result<(), NameError> {
    const KIND: &str = "topic name";
    let Some(body) = name.strip_prefix('/') else {
        return Err(err(KIND, name, "must start with '/' after expansion"));
    };
    if body.is_empty() {
        return Err(err(KIND, name, "must not be just '/'"));
    }
    check_tokens(KIND, name, body)
}

/// Joins a namespace and a relative remainder without doubling the root slash.
fn join(ns: &str, rest: &str) -> String {
    if ns == "/" {
        format!("/{rest}")
    } else {
        format!("{ns}/{rest}")
    }
}

/// Expands a topic name for the node `node` in namespace `ns` (rcl_expand_topic_name):
/// `~` → `<ns>/<node>`, `{node}` → node name, `{ns}` / `{namespace}` → namespace, and a relative
/// name is put under `<ns>`. The result is validated.
pub fn expand_topic_name(name: &str, node: &str, ns: &str) -> Result<String, NameError> {
    const KIND: &str = "topic name";
    validate_node_name(node)?;
    validate_namespace(ns)?;
    if name.is_empty() {
        return Err(err(KIND, name, "must not be empty"));
    }
    let private = join(ns, node);
    let mut s = if name == "~" {
        private.clone()
    } else if let Some(rest) = name.strip_prefix("~/") {
        join(&private, rest)
    } else if name.starts_with('~') {
        return Err(err(KIND, name, "'~' must be followed by '/'"));
    } else {
        name.to_owned()
    };
    // Brace substitutions.
    if s.contains('{') || s.contains('}') {
        let mut out = String::with_capacity(s.len());
        let mut rest = s.as_str();
        while let Some(open) = rest.find(['{', '}']) {
            if rest.as_bytes()[open] == b'}' {
                return Err(err(KIND, name, "unbalanced '}'"));
            }
            out.push_str(&rest[..open]);
            let after = &rest[open + 1..];
            let close = after
                .find('}')
                .ok_or_else(|| err(KIND, name, "unbalanced '{'"))?;
            match &after[..close] {
                "node" => out.push_str(node),
                "ns" | "namespace" => out.push_str(ns),
                other => {
                    return Err(err(
                        KIND,
                        name,
                        format!("unknown substitution '{{{other}}}'"),
                    ))
                }
            }
            rest = &after[close + 1..];
        }
        out.push_str(rest);
        // `{ns}` of the root namespace can produce "//x".
        while out.contains("//") {
            out = out.replace("//", "/");
        }
        s = out;
    }
    let abs = if s.starts_with('/') { s } else { join(ns, &s) };
    validate_absolute_topic(&abs).map_err(|e| NameError {
        name: format!("{name} (expanded: {abs})"),
        ..e
    })?;
    Ok(abs)
}

/// Resolves a topic name: expands it ([`expand_topic_name`]), then applies `remaps`, each
/// `(from, to)` with both sides expanded the same way; the first rule whose expanded `from`
/// equals the expanded name wins (rcl semantics).
pub fn resolve_topic_name(
    name: &str,
    node: &str,
    ns: &str,
    remaps: &[(String, String)],
) -> Result<String, NameError> {
    let expanded = expand_topic_name(name, node, ns)?;
    for (from, to) in remaps {
        if expand_topic_name(from, node, ns)? == expanded {
            return expand_topic_name(to, node, ns);
        }
    }
    Ok(expanded)
}

/// Splits an absolute name into what `ros2_client::Name::new(namespace, base)` takes:
/// `/a/b/c` → `("/a/b", "c")`, `/c` → `("/", "c")`.
pub fn split_absolute(abs: &str) -> (&str, &str) {
    match abs.rsplit_once('/') {
        Some(("", base)) => ("/", base),
        Some((ns, base)) => (ns, base),
        None => ("/", abs),
    }
}

/// Error building a ros2-client name.
#[derive(Debug, thiserror::Error)]
pub enum ResolveError {
    /// The ROS rules were broken.
    #[error(transparent)]
    Name(#[from] NameError),
    /// ros2-client refused the (valid) name.
    #[error("ros2-client rejected name '{name}': {source}")]
    Ros2Client {
        /// The name.
        name: String,
        /// Its error.
        source: ros2_client::names::NameError,
    },
}

/// An absolute topic name as a `ros2_client::Name`.
pub fn to_ros2_name(abs: &str) -> Result<ros2_client::Name, ResolveError> {
    validate_absolute_topic(abs)?;
    let (ns, base) = split_absolute(abs);
    ros2_client::Name::new(ns, base).map_err(|source| ResolveError::Ros2Client {
        name: abs.to_owned(),
        source,
    })
}

/// A node's final identity after `--ros-args`: its name, namespace and remap rules.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    /// Node name after `__node` remapping.
    pub name: String,
    /// Absolute namespace after `__ns` remapping.
    pub namespace: String,
    /// The remap rules that apply to this node, in order.
    pub remaps: Vec<(String, String)>,
}

/// (`NodeIdentity::from_args`, which applies `--ros-args`, is in [`crate::ros_args`]: that module
/// builds on this one.)
impl NodeIdentity {
    /// The final absolute name of `topic` for this node.
    pub fn resolve(&self, topic: &str) -> Result<String, NameError> {
        resolve_topic_name(topic, &self.name, &self.namespace, &self.remaps)
    }

    /// The final name of `topic` as a `ros2_client::Name`.
    pub fn ros2_name(&self, topic: &str) -> Result<ros2_client::Name, ResolveError> {
        to_ros2_name(&self.resolve(topic)?)
    }

    /// This node's `ros2_client::NodeName`.
    pub fn node_name(&self) -> Result<ros2_client::NodeName, ResolveError> {
        ros2_client::NodeName::new(&self.namespace, &self.name).map_err(|source| {
            ResolveError::Ros2Client {
                name: format!("{}/{}", self.namespace, self.name),
                source,
            }
        })
    }

    /// `/ns/name`.
    pub fn fully_qualified_name(&self) -> String {
        join(&self.namespace, &self.name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rules(r: &[(&str, &str)]) -> Vec<(String, String)> {
        r.iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    }

    #[test]
    fn node_names() {
        assert!(validate_node_name("fjr_plant_node").is_ok());
        assert!(validate_node_name("_x9").is_ok());
        for bad in ["", "9x", "a-b", "a/b", "a b", "ä"] {
            assert!(validate_node_name(bad).is_err(), "{bad}");
        }
        assert!(validate_node_name(&"a".repeat(256)).is_err());
        assert!(validate_node_name("a-b")
            .unwrap_err()
            .to_string()
            .contains("'-'"));
    }

    #[test]
    fn namespaces() {
        for ok in ["/", "/a", "/a/b_2", "/_x"] {
            assert!(validate_namespace(ok).is_ok(), "{ok}");
        }
        for bad in ["", "a", "/a/", "//", "/a//b", "/1a", "/a-b", "/a__b"] {
            assert!(validate_namespace(bad).is_err(), "{bad}");
        }
        assert_eq!(absolute_namespace(""), "/");
        assert_eq!(absolute_namespace("x/y"), "/x/y");
        assert_eq!(absolute_namespace("/x"), "/x");
    }

    #[test]
    fn expansion_follows_rcl() {
        let e = |n: &str, ns: &str| expand_topic_name(n, "node", ns);
        assert_eq!(e("/abs", "/ns").unwrap(), "/abs");
        assert_eq!(e("rel", "/ns").unwrap(), "/ns/rel");
        assert_eq!(e("rel/deeper", "/").unwrap(), "/rel/deeper");
        assert_eq!(e("~/priv", "/ns").unwrap(), "/ns/node/priv");
        assert_eq!(e("~/priv", "/").unwrap(), "/node/priv");
        assert_eq!(e("~", "/a/b").unwrap(), "/a/b/node");
        assert_eq!(e("{node}/x", "/ns").unwrap(), "/ns/node/x");
        assert_eq!(e("{ns}/x", "/").unwrap(), "/x");
        assert_eq!(e("/{namespace}/{node}", "/a").unwrap(), "/a/node");
        for bad in [
            "", "~x", "a//b", "a/", "/", "1a", "a/{bad}", "a/{node", "a}b", "x-y",
        ] {
            assert!(e(bad, "/ns").is_err(), "{bad}");
        }
        assert!(expand_topic_name("x", "9bad", "/").is_err());
        assert!(expand_topic_name("x", "n", "rel").is_err());
    }

    #[test]
    fn remapping_matches_expanded_names_first_rule_wins() {
        let r = rules(&[
            ("joint_states", "/robot/js"),
            ("/ns/joint_states", "/never"),
            ("~/terms", "diag/terms"),
            ("wrench", "~/wrench_in"),
        ]);
        let res = |n: &str| resolve_topic_name(n, "node", "/ns", &r).unwrap();
        assert_eq!(res("joint_states"), "/robot/js");
        // The absolute spelling of the same topic matches the relative rule (both expand to /ns/joint_states).
        assert_eq!(res("/ns/joint_states"), "/robot/js");
        assert_eq!(res("~/terms"), "/ns/diag/terms");
        assert_eq!(res("/ns/node/terms"), "/ns/diag/terms");
        // The replacement is expanded for the node too.
        assert_eq!(res("wrench"), "/ns/node/wrench_in");
        assert_eq!(res("other"), "/ns/other");
        // A relative rule does not match the same base name in another namespace.
        assert_eq!(res("/joint_states"), "/joint_states");
    }

    #[test]
    fn split_for_ros2_client() {
        assert_eq!(split_absolute("/a/b/c"), ("/a/b", "c"));
        assert_eq!(split_absolute("/c"), ("/", "c"));
        let n = to_ros2_name("/a/b/c").unwrap();
        assert!(n.is_absolute());
        assert_eq!(n.to_string(), "/a/b/c");
        assert_eq!(to_ros2_name("/clock").unwrap().to_string(), "/clock");
        assert!(to_ros2_name("rel").is_err());
    }
}
