//! Choosing the middleware the ROS way: `RMW_IMPLEMENTATION`, and for Zenoh the session
//! configuration rmw_zenoh reads (`ZENOH_SESSION_CONFIG_URI`, `ZENOH_CONFIG_OVERRIDE`) and its
//! router check (`ZENOH_ROUTER_CHECK_ATTEMPTS`).
//!
//! | `RMW_IMPLEMENTATION` | middleware |
//! |---|---|
//! | unset, empty, or a DDS RMW ([`DDS_RMWS`]) | RustDDS, which speaks RTPS with every DDS RMW |
//! | `rmw_zenoh_cpp` | Zenoh, rmw_zenoh's protocol through ros2-client's Zenoh backend |
//! | anything else | refused, naming the supported values |
//!
//! Over Zenoh, `ROS_DOMAIN_ID` is the first chunk of every key expression (as in rmw_zenoh), and
//! the session is a peer that, by default, connects to a router on `tcp/localhost:7447`
//! ([`default_zenoh_config`], the shape of rmw_zenoh's `DEFAULT_RMW_ZENOH_SESSION_CONFIG.json5`).

use crate::mw::Middleware;
use std::time::Duration;
use zenoh::Wait;

/// The variable that selects the RMW implementation.
pub const RMW_IMPLEMENTATION: &str = "RMW_IMPLEMENTATION";
/// The DDS RMW implementations of Jazzy: fjr speaks DDS (RTPS) with each of them.
pub const DDS_RMWS: &[&str] = &[
    "rmw_fastrtps_cpp",
    "rmw_fastrtps_dynamic_cpp",
    "rmw_cyclonedds_cpp",
    "rmw_connextdds",
];
/// Jazzy's Zenoh RMW.
pub const ZENOH_RMW: &str = "rmw_zenoh_cpp";
/// A JSON5 file with the Zenoh session's configuration (replaces [`default_zenoh_config`]).
pub const ZENOH_SESSION_CONFIG_URI: &str = "ZENOH_SESSION_CONFIG_URI";
/// `key=value` JSON5 assignments, `;`-separated, applied over the session's configuration.
pub const ZENOH_CONFIG_OVERRIDE: &str = "ZENOH_CONFIG_OVERRIDE";
/// How many times (1 s apart) a node checks for a router before it starts: unset or 0, once and
/// then on while it keeps looking (fjr never blocks its start on it: the plant brakes its motors
/// until a command arrives, the controller has nothing to answer); negative, no check.
pub const ZENOH_ROUTER_CHECK_ATTEMPTS: &str = "ZENOH_ROUTER_CHECK_ATTEMPTS";

/// A middleware choice or a Zenoh configuration that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RmwError {
    /// `RMW_IMPLEMENTATION` names an implementation fjr does not speak.
    #[error(
        "{RMW_IMPLEMENTATION}='{value}' is not supported: use {ZENOH_RMW} (Zenoh), one of {} \
         (DDS), or leave it unset (DDS)",
        DDS_RMWS.join(", ")
    )]
    Unsupported {
        /// The variable's value.
        value: String,
    },
    /// The Zenoh configuration (file or override) is invalid.
    #[error("Zenoh configuration: {0}")]
    ZenohConfig(String),
    /// Zenoh could not open the session.
    #[error("opening the Zenoh session for domain {domain_id}: {source}")]
    ZenohOpen {
        /// Domain id used.
        domain_id: u16,
        /// Cause.
        source: ros2_client::CreateError,
    },
}

/// The middleware an `RMW_IMPLEMENTATION` value selects.
pub fn parse_rmw(value: Option<&str>) -> Result<Middleware, RmwError> {
    match value.map(str::trim) {
        None | Some("") => Ok(Middleware::Dds),
        Some(ZENOH_RMW) => Ok(Middleware::Zenoh),
        Some(v) if DDS_RMWS.contains(&v) => Ok(Middleware::Dds),
        Some(_) => Err(RmwError::Unsupported {
            value: value.unwrap_or_default().to_owned(),
        }),
    }
}

/// The middleware the environment selects ([`RMW_IMPLEMENTATION`]).
pub fn middleware_from_env() -> Result<Middleware, RmwError> {
    parse_rmw(std::env::var(RMW_IMPLEMENTATION).ok().as_deref())
}

/// rmw_zenoh's default session: a peer that connects to the router on `tcp/localhost:7447`,
/// listens on a free loopback port for other peers (the router gossips their locators), without
/// multicast scouting, with timestamps on samples.
pub fn default_zenoh_config() -> zenoh::Config {
    let mut c = zenoh::Config::default();
    for (key, value) in [
        ("mode", r#""peer""#),
        ("connect/endpoints", r#"["tcp/localhost:7447"]"#),
        ("listen/endpoints", r#"["tcp/localhost:0"]"#),
        ("scouting/multicast/enabled", "false"),
        ("scouting/gossip/enabled", "true"),
        // The latched topics' caches order their samples by timestamp (rmw_zenoh's default too).
        ("timestamping/enabled", "true"),
    ] {
        // fixed keys of zenoh's configuration schema: a failure is a bug here, not user input
        c.insert_json5(key, value)
            .unwrap_or_else(|e| panic!("zenoh config key {key}: {e}"));
    }
    c
}

/// The session's configuration from `uri` (a JSON5 file; `None`: [`default_zenoh_config`]) with
/// `overrides` (rmw_zenoh's `ZENOH_CONFIG_OVERRIDE` syntax) applied over it.
pub fn zenoh_config(uri: Option<&str>, overrides: Option<&str>) -> Result<zenoh::Config, RmwError> {
    let mut c = match uri.map(str::trim) {
        Some(path) if !path.is_empty() => zenoh::Config::from_file(path).map_err(|e| {
            RmwError::ZenohConfig(format!("{ZENOH_SESSION_CONFIG_URI}='{path}': {e}"))
        })?,
        _ => default_zenoh_config(),
    };
    for entry in overrides
        .unwrap_or_default()
        .split(';')
        .map(str::trim)
        .filter(|e| !e.is_empty())
    {
        let (key, value) = entry.split_once('=').ok_or_else(|| {
            RmwError::ZenohConfig(format!(
                "{ZENOH_CONFIG_OVERRIDE}: '{entry}' is not key=value"
            ))
        })?;
        c.insert_json5(key.trim(), value.trim()).map_err(|e| {
            RmwError::ZenohConfig(format!("{ZENOH_CONFIG_OVERRIDE}: '{entry}': {e}"))
        })?;
    }
    Ok(c)
}

/// [`zenoh_config`] from the environment.
pub fn zenoh_config_from_env() -> Result<zenoh::Config, RmwError> {
    zenoh_config(
        std::env::var(ZENOH_SESSION_CONFIG_URI).ok().as_deref(),
        std::env::var(ZENOH_CONFIG_OVERRIDE).ok().as_deref(),
    )
}

/// A Zenoh context in `domain_id` with the environment's session configuration, and the router
/// check ([`watch_router`]) for `who`.
pub fn create_zenoh_context(
    domain_id: u16,
    who: &str,
) -> Result<ros2_client::zenoh::Context, RmwError> {
    let config = zenoh_config_from_env()?;
    let endpoints = config
        .get_json("connect/endpoints")
        .unwrap_or_else(|_| "[]".into());
    let ctx = ros2_client::zenoh::Context::with_options(
        ros2_client::zenoh::ContextOptions::new()
            .domain_id(domain_id)
            .zenoh_config(config),
    )
    .map_err(|source| RmwError::ZenohOpen { domain_id, source })?;
    let attempts = std::env::var(ZENOH_ROUTER_CHECK_ATTEMPTS)
        .ok()
        .and_then(|v| v.trim().parse::<i64>().ok())
        .unwrap_or(0);
    if attempts >= 0 {
        watch_router(&ctx, who, &endpoints, attempts.max(1) as u32);
    }
    Ok(ctx)
}

/// The routers the session is connected to now.
pub fn routers(ctx: &ros2_client::zenoh::Context) -> usize {
    ctx.session().info().routers_zid().wait().count()
}

/// Checks for a router `attempts` times, 1 s apart, before returning; if none answered, says so
/// (`who` cannot reach anyone but peers its configuration names) and keeps looking on a thread of
/// its own, saying when one is found and, until then, every 10 s. Zenoh itself keeps retrying the
/// connection; this only reports it.
fn watch_router(ctx: &ros2_client::zenoh::Context, who: &str, endpoints: &str, attempts: u32) {
    for i in 0..attempts {
        if routers(ctx) > 0 {
            return;
        }
        if i + 1 < attempts {
            std::thread::sleep(Duration::from_secs(1));
        }
    }
    let missing = |waited: u64| {
        log::warn!(
            "{who}: no Zenoh router reachable at {endpoints} (after {waited} s): nothing is \
             discovered until one runs (`ros2 run rmw_zenoh_cpp rmw_zenohd`, or `zenohd`); \
             retrying"
        )
    };
    missing(u64::from(attempts.saturating_sub(1)));
    let ctx = ctx.clone();
    let who = who.to_owned();
    let endpoints = endpoints.to_owned();
    let _ = std::thread::Builder::new()
        .name("fjr-zenoh-router".into())
        .spawn(move || {
            let mut waited = 0u64;
            loop {
                std::thread::sleep(Duration::from_secs(1));
                waited += 1;
                if routers(&ctx) > 0 {
                    log::info!("{who}: connected to a Zenoh router at {endpoints}");
                    return;
                }
                if waited % 10 == 0 {
                    log::warn!(
                        "{who}: still no Zenoh router at {endpoints} ({waited} s); retrying"
                    );
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ros_way_of_choosing() {
        assert_eq!(parse_rmw(None).unwrap(), Middleware::Dds);
        assert_eq!(parse_rmw(Some("")).unwrap(), Middleware::Dds);
        assert_eq!(parse_rmw(Some("rmw_zenoh_cpp")).unwrap(), Middleware::Zenoh);
        for dds in DDS_RMWS {
            assert_eq!(parse_rmw(Some(dds)).unwrap(), Middleware::Dds);
        }
        let e = parse_rmw(Some("rmw_zenoh")).unwrap_err().to_string();
        assert!(e.contains("RMW_IMPLEMENTATION='rmw_zenoh'"), "{e}");
        assert!(
            e.contains("rmw_zenoh_cpp") && e.contains("rmw_fastrtps_cpp"),
            "{e}"
        );
        assert!(e.contains("rmw_cyclonedds_cpp"), "{e}");
    }

    #[test]
    fn the_default_session_is_rmw_zenohs_peer_on_the_local_router() {
        let c = zenoh_config(None, None).unwrap();
        assert_eq!(c.get_json("mode").unwrap(), r#""peer""#);
        assert_eq!(
            c.get_json("connect/endpoints").unwrap(),
            r#"["tcp/localhost:7447"]"#
        );
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
    }

    #[test]
    fn overrides_apply_and_bad_ones_are_named() {
        let c = zenoh_config(
            None,
            Some(r#"mode="client"; connect/endpoints=["tcp/127.0.0.1:7448"] ;"#),
        )
        .unwrap();
        assert_eq!(c.get_json("mode").unwrap(), r#""client""#);
        assert_eq!(
            c.get_json("connect/endpoints").unwrap(),
            r#"["tcp/127.0.0.1:7448"]"#
        );
        let e = zenoh_config(None, Some("mode")).unwrap_err().to_string();
        assert!(
            e.contains("ZENOH_CONFIG_OVERRIDE: 'mode' is not key=value"),
            "{e}"
        );
        let e = zenoh_config(None, Some("no/such/key=1"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'no/such/key=1'"), "{e}");
        let e = zenoh_config(Some("/nonexistent/zenoh.json5"), None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("ZENOH_SESSION_CONFIG_URI='/nonexistent/zenoh.json5'"),
            "{e}"
        );
    }
}
