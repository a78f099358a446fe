//! Logging for fjr binaries: ROS-style lines on stderr, with the DDS stack's per-datagram noise
//! filtered out (RustDDS warns on every UDP datagram over 1500 bytes and on every refused write).

/// Default filter: our crates at `info`, the DDS stack only at `error`. `RUST_LOG` overrides it;
/// `--ros-args --log-level LEVEL` sets the level of our crates.
pub fn init(ros_log_levels: &[String]) {
    let level = ros_log_levels
        .iter()
        .rev()
        .find_map(|l| {
            let l = l.rsplit(":=").next().unwrap_or(l).to_ascii_lowercase();
            ["trace", "debug", "info", "warn", "error"]
                .contains(&l.as_str())
                .then_some(l)
        })
        .unwrap_or_else(|| "info".into());
    // discovery_db: the spinner's built-in /clock reader (builtin_interfaces/Time) clashes with the real
    // rosgraph_msgs/Clock type on every discovery update; dds::pubsub: teardown-order noise at exit.
    let default = format!("{level},rustdds=error,rustdds::discovery::discovery_db=off,rustdds::dds::pubsub=off,ros2_client=error,mio=error");
    let env = env_logger::Env::default().default_filter_or(default);
    let _ = env_logger::Builder::from_env(env)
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

/// Logs a rejected message: the first ten, then every thousandth (a flood of bad messages must not
/// flood the log; the diagnostics carry the exact count).
pub fn log_rejected(what: &str, e: &dyn std::fmt::Display, count: u64) {
    if count <= 10 || count % 1000 == 0 {
        log::warn!("rejected {what} #{count}: {e}");
    }
}
