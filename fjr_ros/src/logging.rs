//! Logging for fjr binaries: ROS-style lines on stderr, with the DDS stack's per-datagram noise
//! filtered out (RustDDS warns on every UDP datagram over 1500 bytes and on every refused write).

/// Default filter: our crates at `info`, the DDS stack only at `error`.
///
/// The level of our crates comes from `--ros-args --log-level LEVEL`, else from a bare
/// `RUST_LOG=LEVEL`; either way the DDS stack stays filtered (a bare level must not unleash
/// RustDDS's per-datagram and per-discovery-event lines). A `RUST_LOG` with module directives
/// (`RUST_LOG=rustdds=info`, `RUST_LOG=debug,rustdds=debug`) is used as given.
pub fn init(ros_log_levels: &[String]) {
    let env_log = std::env::var("RUST_LOG").ok();
    let _ = env_logger::Builder::new()
        .parse_filters(&filter_spec(ros_log_levels, env_log.as_deref()))
        .format(|buf, record| {
            use std::io::Write;
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap_or_default();
            writeln!(
                buf,
                "[{}] [{}.{:09}] [{}]: {}",
                record.level(),
                now.as_secs(),
                now.subsec_nanos(),
                record.target(),
                record.args()
            )
        })
        .try_init();
}

const LEVELS: [&str; 6] = ["trace", "debug", "info", "warn", "error", "off"];

fn bare_level(s: &str) -> Option<String> {
    let l = s.trim().to_ascii_lowercase();
    // ROS's FATAL has no Rust counterpart: the most severe Rust level, error, is the closest.
    let l = if l == "fatal" { "error".to_string() } else { l };
    LEVELS.contains(&l.as_str()).then_some(l)
}

/// The env_logger filter for the given `--log-level` arguments and `RUST_LOG` value.
fn filter_spec(ros_log_levels: &[String], rust_log: Option<&str>) -> String {
    let from_ros = ros_log_levels
        .iter()
        .rev()
        .find_map(|l| bare_level(l.rsplit(":=").next().unwrap_or(l)));
    let rust_log = rust_log.map(str::trim).filter(|s| !s.is_empty());
    if let (None, Some(spec)) = (&from_ros, rust_log) {
        if bare_level(spec).is_none() {
            return spec.to_string();
        }
    }
    let level = from_ros
        .or_else(|| rust_log.and_then(bare_level))
        .unwrap_or_else(|| "info".into());
    // discovery_db: warns on every discovery update where another program's endpoint names a topic
    // with another type (as ros2-client's spinner did on /clock); dds::pubsub: teardown-order noise.
    format!(
        "{level},rustdds=error,rustdds::discovery::discovery_db=off,rustdds::dds::pubsub=off,ros2_client=error,mio=error"
    )
}

/// Logs a rejected message: the first ten, then every thousandth (a flood of bad messages must not
/// flood the log; the diagnostics carry the exact count).
pub fn log_rejected(what: &str, e: &dyn std::fmt::Display, count: u64) {
    if count <= 10 || count % 1000 == 0 {
        log::warn!("rejected {what} #{count}: {e}");
    }
}

/// Log lines of one node: each starts with the node's fully qualified name, as rclcpp's
/// `[node]` prefix.
#[derive(Debug, Clone)]
pub struct NodeLog {
    name: String,
}

impl NodeLog {
    /// Lines for the node `fqn`.
    pub fn new(fqn: impl Into<String>) -> Self {
        Self { name: fqn.into() }
    }

    /// The node's fully qualified name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// `fqn: msg` at info level.
    pub fn info(&self, msg: std::fmt::Arguments<'_>) {
        log::info!("{}: {msg}", self.name);
    }

    /// `fqn: msg` at warn level.
    pub fn warn(&self, msg: std::fmt::Arguments<'_>) {
        log::warn!("{}: {msg}", self.name);
    }

    /// `fqn: msg` at error level.
    pub fn error(&self, msg: std::fmt::Arguments<'_>) {
        log::error!("{}: {msg}", self.name);
    }
}

#[cfg(test)]
mod tests {
    use super::filter_spec;

    #[test]
    fn default_is_info_with_the_dds_stack_filtered() {
        let f = filter_spec(&[], None);
        assert!(f.starts_with("info,rustdds=error,"), "{f}");
    }

    #[test]
    fn a_bare_rust_log_level_keeps_the_dds_filter() {
        let f = filter_spec(&[], Some("INFO"));
        assert!(f.starts_with("info,rustdds=error,"), "{f}");
        let f = filter_spec(&[], Some("debug"));
        assert!(f.starts_with("debug,rustdds=error,"), "{f}");
    }

    #[test]
    fn module_directives_in_rust_log_are_used_as_given() {
        assert_eq!(filter_spec(&[], Some("rustdds=info")), "rustdds=info");
    }

    #[test]
    fn ros_log_level_wins_over_rust_log() {
        let f = filter_spec(&["warn".into()], Some("rustdds=info"));
        assert!(f.starts_with("warn,rustdds=error,"), "{f}");
        let f = filter_spec(&["fjr_plant_node:=debug".into()], None);
        assert!(f.starts_with("debug,"), "{f}");
        let f = filter_spec(&["FATAL".into()], None);
        assert!(f.starts_with("error,"), "{f}");
    }
}
