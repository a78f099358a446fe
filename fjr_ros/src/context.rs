//! Creating a `ros2_client::dds::Context` the ROS way, and the QoS profiles fjr uses.
//!
//! ros2-client's `Context::new()` always joins DDS domain 0 and ignores `ROS_DOMAIN_ID`;
//! [`create_context`] reads the variable like rcl does. [`ToolNode`] is the context and node of a
//! tool that only watches (`fjr launch`'s monitor, `fjr record`).
//!
//! Its default QoS is not ROS's either (subscriptions best-effort depth 1; publishers reliable
//! depth 1 that may block `publish()` for 100 ms when the send window is full), so every fjr
//! topic uses one of the profiles below explicitly; [`crate::catalogue`] says which topic uses
//! which ([`crate::catalogue::QosKind`]).

use crate::names::{NodeIdentity, ResolveError};
use crate::security::{Security, SecurityEnv, SecurityError};
use ros2_client::dds::{Context, ContextOptions};
use ros2_client::{
    qos::{Durability, History, WhenFull},
    NodeOptions, QosProfile,
};

/// The environment variable that selects the DDS domain.
pub const ROS_DOMAIN_ID: &str = "ROS_DOMAIN_ID";

/// The largest domain id ROS 2 accepts on Linux (higher ids overflow the RTPS port formula).
pub const MAX_DOMAIN_ID: u16 = 232;

/// Context creation failed.
#[derive(Debug, thiserror::Error)]
pub enum ContextError {
    /// `ROS_DOMAIN_ID` is not an integer in `0..=232`.
    #[error("{ROS_DOMAIN_ID}='{value}' is invalid: expected an integer in 0..={MAX_DOMAIN_ID} (or unset/empty for 0)")]
    BadDomainId {
        /// The variable's value.
        value: String,
    },
    /// RustDDS could not create the participant.
    #[error("creating the DDS participant for domain {domain_id}: {source}")]
    Dds {
        /// Domain id used.
        domain_id: u16,
        /// Cause.
        source: ros2_client::CreateError,
    },
    /// `RMW_IMPLEMENTATION`, or the Zenoh session's configuration.
    #[error(transparent)]
    Rmw(#[from] crate::rmw::RmwError),
    /// `ROS_SECURITY_ENABLE=true` with `RMW_IMPLEMENTATION=rmw_zenoh_cpp`.
    #[error(
        "ROS_SECURITY_ENABLE=true: fjr's SROS2 is DDS Security, and rmw_zenoh secures the session \
         with Zenoh's TLS and access control instead (configure those through \
         ZENOH_SESSION_CONFIG_URI, and unset ROS_SECURITY_ENABLE), or use a DDS RMW"
    )]
    SecurityOverZenoh,
    /// SROS2: the enclave's files are missing (under Enforce) or invalid.
    #[error("SROS2: {0}")]
    Security(#[from] SecurityError),
    /// SROS2: RustDDS refused the enclave's files (after [`crate::security::check_enclave`] passed).
    #[error("SROS2: creating the secured DDS participant for domain {domain_id} from the enclave {enclave} ({}): {source}", dir.display())]
    SecuredDds {
        /// Domain id used.
        domain_id: u16,
        /// The enclave.
        enclave: String,
        /// Its directory.
        dir: std::path::PathBuf,
        /// Cause.
        source: ros2_client::CreateError,
    },
}

impl ContextError {
    /// Whether this is the user's configuration (the domain id, the RMW choice, the SROS2 or
    /// Zenoh files), not a failure of the middleware: the binaries exit 2 for it.
    pub fn is_bad_config(&self) -> bool {
        !matches!(
            self,
            ContextError::Dds { .. } | ContextError::Rmw(crate::rmw::RmwError::ZenohOpen { .. })
        )
    }
}

/// The context of a node on the middleware `RMW_IMPLEMENTATION` selects ([`crate::rmw`]), as
/// [`create_node_context`] makes it on DDS. SROS2 is a DDS feature here: asked for over Zenoh
/// (`ROS_SECURITY_ENABLE=true`), it is refused rather than silently dropped.
pub fn create_mw_context(
    domain: Option<u16>,
    enclave: Option<&str>,
    who: &str,
) -> Result<(crate::mw::Context, Security), ContextError> {
    create_mw_context_on(crate::rmw::middleware_from_env()?, domain, enclave, who)
}

/// [`create_mw_context`] on `middleware`.
pub fn create_mw_context_on(
    middleware: crate::mw::Middleware,
    domain: Option<u16>,
    enclave: Option<&str>,
    who: &str,
) -> Result<(crate::mw::Context, Security), ContextError> {
    match middleware {
        crate::mw::Middleware::Dds => {
            create_node_context(domain, enclave, who).map(|(c, s)| (c.into(), s))
        }
        crate::mw::Middleware::Zenoh => {
            if SecurityEnv::from_env().enable {
                return Err(ContextError::SecurityOverZenoh);
            }
            let ctx = crate::rmw::create_zenoh_context(domain_or_env(domain)?, who)?;
            Ok((
                crate::mw::Context::Zenoh(crate::mw::ZenohContext::new(ctx)),
                Security::Off,
            ))
        }
    }
}

/// Parses a `ROS_DOMAIN_ID` value: `None` or empty (after trimming) means 0, as in rcl.
pub fn parse_domain_id(value: Option<&str>) -> Result<u16, ContextError> {
    let Some(raw) = value else { return Ok(0) };
    let v = raw.trim();
    if v.is_empty() {
        return Ok(0);
    }
    match v.parse::<u16>() {
        Ok(d) if d <= MAX_DOMAIN_ID => Ok(d),
        _ => Err(ContextError::BadDomainId {
            value: raw.to_owned(),
        }),
    }
}

/// The domain id from the environment (`ROS_DOMAIN_ID`).
pub fn domain_id_from_env() -> Result<u16, ContextError> {
    match std::env::var(ROS_DOMAIN_ID) {
        Ok(v) => parse_domain_id(Some(&v)),
        Err(std::env::VarError::NotPresent) => Ok(0),
        Err(std::env::VarError::NotUnicode(v)) => Err(ContextError::BadDomainId {
            value: v.to_string_lossy().into_owned(),
        }),
    }
}

/// `domain`, or when it is `None` the one `ROS_DOMAIN_ID` names.
fn domain_or_env(domain: Option<u16>) -> Result<u16, ContextError> {
    domain.map_or_else(domain_id_from_env, Ok)
}

/// A Context in the domain given by `ROS_DOMAIN_ID` (never secured: see [`create_node_context`]).
pub fn create_context() -> Result<Context, ContextError> {
    create_context_in_domain(domain_id_from_env()?)
}

/// The Context of a node with `--enclave` value `enclave` (`None`: `/` or
/// `ROS_SECURITY_ENCLAVE_OVERRIDE`), in `domain` or the `ROS_DOMAIN_ID` one, secured as the
/// `ROS_SECURITY_*` variables say ([`crate::security`]). Under Permissive, missing files give an
/// unsecured context and a warning (logged here). Returns whether it is secured.
pub fn create_node_context(
    domain: Option<u16>,
    enclave: Option<&str>,
    who: &str,
) -> Result<(Context, Security), ContextError> {
    create_node_context_with(&SecurityEnv::from_env(), domain, enclave, who)
}

/// [`create_node_context`] with the security variables given.
pub fn create_node_context_with(
    env: &SecurityEnv,
    domain: Option<u16>,
    enclave: Option<&str>,
    who: &str,
) -> Result<(Context, Security), ContextError> {
    let domain_id = domain_or_env(domain)?;
    let security = env.resolve(enclave, domain_id)?;
    let ctx = match &security {
        Security::Off => create_context_in_domain(domain_id)?,
        Security::Unsecured { warning } => {
            log::warn!("{who}: SROS2: {warning}");
            create_context_in_domain(domain_id)?
        }
        Security::On { enclave, dir } => {
            create_secured_context(domain_id, dir).map_err(|source| ContextError::SecuredDds {
                domain_id,
                enclave: enclave.clone(),
                dir: dir.clone(),
                source,
            })?
        }
    };
    Ok((ctx, security))
}

/// A secured Context from the enclave directory `dir` (RustDDS's built-in plugins, the ROS default
/// file names, an unencrypted key), without the checks of [`crate::security::check_enclave`].
pub fn create_secured_context(
    domain_id: u16,
    dir: &std::path::Path,
) -> Result<Context, ros2_client::CreateError> {
    Context::with_options(
        ContextOptions::new()
            .domain_id(domain_id)
            .enable_security(dir, String::new()),
    )
}

/// A Context in an explicit domain (tests use distinct ids).
pub fn create_context_in_domain(domain_id: u16) -> Result<Context, ContextError> {
    if domain_id > MAX_DOMAIN_ID {
        return Err(ContextError::BadDomainId {
            value: domain_id.to_string(),
        });
    }
    Context::with_options(ContextOptions::new().domain_id(domain_id))
        .map_err(|source| ContextError::Dds { domain_id, source })
}

/// A Context in `domain`, or, when it is `None`, in the domain `ROS_DOMAIN_ID` names.
pub fn create_context_in(domain: Option<u16>) -> Result<Context, ContextError> {
    match domain {
        Some(d) => create_context_in_domain(d),
        None => create_context(),
    }
}

/// Creating a [`ToolNode`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ToolNodeError {
    /// The context (domain id, DDS participant).
    #[error(transparent)]
    Context(#[from] ContextError),
    /// ros2-client refused the node's name.
    #[error(transparent)]
    Name(#[from] ResolveError),
    /// ros2-client could not create the node.
    #[error("creating the node {node}: {reason}")]
    Create {
        /// The node's fully qualified name.
        node: String,
        /// Cause.
        reason: String,
    },
}

/// A tool's own node and its context: what `fjr launch`'s monitor and `fjr record` run on. A
/// plain ros2-client node without `/rosout` (it logs nothing), without parameter services and
/// without a spinner (fjr runs none, see [`crate::param_server`]): it only subscribes.
///
/// Fields drop in declaration order, the node before its context (the order that avoids
/// shutdown errors); endpoints made from the node must be dropped before it.
pub struct ToolNode {
    /// The node.
    pub node: crate::mw::Node,
    /// Its context (clone it for other nodes in the same participant or session).
    pub context: crate::mw::Context,
}

impl ToolNode {
    /// Creates the context on the middleware `RMW_IMPLEMENTATION` selects ([`create_mw_context`]:
    /// on DDS secured as the `ROS_SECURITY_*` variables say, in the enclave `/` or
    /// `ROS_SECURITY_ENCLAVE_OVERRIDE`) and the node `id` in it.
    pub fn new(domain: Option<u16>, id: &NodeIdentity) -> Result<Self, ToolNodeError> {
        Self::new_in_enclave(domain, id, None)
    }

    /// [`ToolNode::new`] in the SROS2 enclave `enclave` (`None`: `/`; the override wins).
    pub fn new_in_enclave(
        domain: Option<u16>,
        id: &NodeIdentity,
        enclave: Option<&str>,
    ) -> Result<Self, ToolNodeError> {
        let (context, _) = create_mw_context(domain, enclave, &id.fully_qualified_name())?;
        let node = context
            .new_node(id.node_name()?, NodeOptions::new().enable_rosout(false))
            .map_err(|reason| ToolNodeError::Create {
                node: id.fully_qualified_name(),
                reason,
            })?;
        Ok(Self { node, context })
    }
}

/// State/command streams (`joint_states`, wrenches, controller terms, diagnostics).
///
/// Reliable, keep-last 10, volatile: the same as rclpy's default `QoSProfile(depth=10)` /
/// `qos_profile_default`, so a default rclpy subscriber or `ros2 topic echo` matches, and our
/// subscription receives default rclpy publishers (a best-effort publisher would not reach it;
/// use `.reliability_best_effort()` on the subscription side for such sources).
///
/// `WhenFull::Fail` (RustDDS `max_blocking_time = 0`): when the reliable send window is full
/// because a reader is slow, `publish` returns `WriteError::WouldBlock` at once instead of
/// waiting up to 100 ms (the crate's default), so a 1 kHz loop never stalls; the caller counts
/// or logs the dropped sample. Unlike Fast DDS, RustDDS keeps every unacknowledged sample despite
/// keep-last and refuses new ones once 8192 are outstanding, so one reader that stops
/// acknowledging stalls the topic for all; publish high-rate topics through
/// [`crate::resilient::ResilientPublisher`], which replaces a stalled writer.
pub fn state_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// fjr's subscriptions to the control streams of the loop (the plant's states, the torque
/// command): best-effort, keep-last 1, volatile — ROS 2's sensor-data profile in spirit
/// (`rclpy.qos.qos_profile_sensor_data` is best-effort keep-last 5). It matches the reliable
/// [`state_qos`] offer, so users' reliable readers of the same topics keep every sample, while the
/// loop takes the newest one: a reliable reader would deliver in order and hold newer states back
/// until a lost one is repaired, and it acknowledges every sample (one more datagram each way per
/// sample, which on a 2-core machine costs more than the sample). A lost state or command is a
/// missed period (the zero-order hold), counted by the plant; in lockstep the plant resends an
/// unanswered state.
pub fn control_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}

/// Latched topics (mode, configuration echo): reliable, transient-local, keep-last 1.
///
/// A late subscriber gets the last value, if it asks for transient-local too (rclpy:
/// `QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)`). A volatile (default)
/// rclpy subscriber still matches, but receives only samples published after it joined.
/// `publish` never blocks (see [`state_qos`]).
pub fn latched_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// `/clock` for our publisher: reliable (non-blocking), keep-last 1, volatile.
///
/// rclpy's TimeSource subscribes to `/clock` best-effort depth 1 and rclcpp's `ClockQoS` is
/// best-effort keep-last 1 too; a reliable writer reaches those *and* reliable readers such as
/// a default `ros2 topic echo /clock`, whereas a best-effort writer would reach only the
/// best-effort ones. Depth 1 because only the newest time matters.
pub fn clock_publisher_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}

/// `/clock` for our subscription: best-effort, keep-last 1, volatile — exactly rclcpp's
/// `ClockQoS` and rclpy's TimeSource profile, which matches both best-effort publishers (rclcpp
/// nodes, `ros2 bag play --clock`) and reliable ones (Gazebo, [`clock_publisher_qos`]).
pub fn clock_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::qos::Reliability;

    #[test]
    fn domain_id_parsing() {
        assert_eq!(parse_domain_id(None).unwrap(), 0);
        assert_eq!(parse_domain_id(Some("")).unwrap(), 0);
        assert_eq!(parse_domain_id(Some("  ")).unwrap(), 0);
        assert_eq!(parse_domain_id(Some("42")).unwrap(), 42);
        assert_eq!(parse_domain_id(Some(" 7 ")).unwrap(), 7);
        assert_eq!(parse_domain_id(Some("232")).unwrap(), 232);
        for bad in ["abc", "233", "-1", "1.5", "99999999"] {
            let e = parse_domain_id(Some(bad)).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains("ROS_DOMAIN_ID") && msg.contains(&format!("'{bad}'")),
                "{msg}"
            );
        }
    }

    #[test]
    fn profiles() {
        let s = state_qos();
        assert_eq!(
            s.reliability,
            Reliability::Reliable {
                when_full: WhenFull::Fail
            }
        );
        assert_eq!(s.history, History::KeepLast { depth: 10 });
        assert_eq!(s.durability, Durability::Volatile);
        let l = latched_qos();
        assert_eq!(l.durability, Durability::TransientLocal);
        assert_eq!(l.history, History::KeepLast { depth: 1 });
        assert!(matches!(l.reliability, Reliability::Reliable { .. }));
        assert_eq!(clock_qos().reliability, Reliability::BestEffort);
        assert_eq!(control_qos().reliability, Reliability::BestEffort);
        assert_eq!(control_qos().history, History::KeepLast { depth: 1 });
        assert!(matches!(
            clock_publisher_qos().reliability,
            Reliability::Reliable { .. }
        ));
    }
}
