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
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap_or_default();
            write_line(buf, record, now)
        })
        .try_init();
}

/// One log line as fjr's binaries write it: `[LEVEL] [secs.nanos] [target]: message` (rclcpp's
/// layout). The target is the Rust module that logged, not a ROS logger name: a node's own lines
/// come from [`NodeLog`] (target `fjr_ros::logging`) and carry the node's fully qualified name at
/// the start of the message instead, so `ros2 launch` shows
/// `[fjr_plant_node-1] [INFO] [...] [fjr_ros::logging]: /fjr_plant_node: running (t = 0.001 s)`
/// (not rclcpp's `[fjr_plant_node]: running ...`).
fn write_line(
    buf: &mut dyn std::io::Write,
    record: &log::Record<'_>,
    since_epoch: std::time::Duration,
) -> std::io::Result<()> {
    writeln!(
        buf,
        "[{}] [{}.{:09}] [{}]: {}",
        record.level(),
        since_epoch.as_secs(),
        since_epoch.subsec_nanos(),
        record.target(),
        record.args()
    )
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
    use super::{filter_spec, write_line, NodeLog};
    use std::sync::Mutex;
    use std::time::Duration;

    /// Every record logged in this test binary, written as [`write_line`] writes it (at a fixed
    /// time).
    struct Capture(Mutex<Vec<String>>);

    impl log::Log for Capture {
        fn enabled(&self, _: &log::Metadata<'_>) -> bool {
            true
        }
        fn log(&self, record: &log::Record<'_>) {
            let mut line = Vec::new();
            write_line(&mut line, record, Duration::new(1_797_943_556, 666_624_013)).unwrap();
            self.0
                .lock()
                .unwrap()
                .push(String::from_utf8(line).unwrap());
        }
        fn flush(&self) {}
    }

    static CAPTURE: Capture = Capture(Mutex::new(Vec::new()));

    /// What the interop tests (and a user's grep) must look for in `ros2 launch`'s output: the
    /// plant's "running" line is `[fjr_ros::logging]: /fjr_plant_node: running (t = …`. The secured
    /// `ros2 launch` test waited for rclcpp's `[fjr_plant_node]: running (t = `, which fjr never
    /// writes, and timed out while the loop ran (issue 19).
    #[test]
    fn a_node_line_is_the_module_target_then_the_fully_qualified_name() {
        // The only logger of this test binary (no other unit test of fjr_ros sets one).
        log::set_logger(&CAPTURE).expect("no logger set before");
        log::set_max_level(log::LevelFilter::Info);
        NodeLog::new("/fjr_plant_node").info(format_args!("running (t = {:.3} s)", 0.001));
        NodeLog::new("/robot1/fjr_controller_node").warn(format_args!("stale state"));
        let lines = CAPTURE.0.lock().unwrap().clone();
        let mine: Vec<&String> = lines
            .iter()
            .filter(|l| l.contains("running (t = 0.001 s)") || l.contains("stale state"))
            .collect();
        assert_eq!(
            mine,
            [
                "[INFO] [1797943556.666624013] [fjr_ros::logging]: /fjr_plant_node: running (t = 0.001 s)\n",
                "[WARN] [1797943556.666624013] [fjr_ros::logging]: /robot1/fjr_controller_node: stale state\n",
            ]
        );
        assert!(!mine[0].contains("[fjr_plant_node]: "), "{}", mine[0]);
    }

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
