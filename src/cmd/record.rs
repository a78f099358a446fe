//! `fjr record`: every fjr topic into a rosbag2 MCAP bag, until `--duration` or a signal.

use super::BadConfig;
use crate::RecordArgs;
use anyhow::Result;
use fjr::output::report::{self, RecordedTopic};
use fjr::record::{self, RecordOptions};
use std::io::Write as _;
use std::process::ExitCode;

/// Checks the options and `ROS_DOMAIN_ID` (exit code 2), records, prints what the bag holds.
pub fn run(args: RecordArgs) -> Result<ExitCode> {
    let opts = RecordOptions {
        output: args.output,
        duration: args.duration,
        namespace: args.namespace,
        topics: args.topics,
        domain: None,
    };
    record::validate(&opts).map_err(BadConfig::new)?;
    fjr_ros::context::domain_id_from_env().map_err(BadConfig::new)?;
    fjr_ros::logging::init(&["warn".to_string()]);
    let summary = fjr_ros::cli::run_until_signal(|stop| {
        record::record(&opts, stop, |s| {
            print!(
                "{}",
                report::record_started(s.topics.len(), &s.mcap, opts.duration)
            );
            let _ = std::io::stdout().flush();
        })
    })?
    .map_err(|e| match e {
        e if e.is_bad_argument() => BadConfig::new(e).into(),
        e => anyhow::Error::new(e),
    })?;
    let topics: Vec<RecordedTopic<'_>> = summary
        .topics
        .iter()
        .map(|t| RecordedTopic {
            topic: &t.topic,
            count: t.count,
            type_name: t.spec.kind.type_name(),
        })
        .collect();
    print!(
        "{}",
        report::record_summary(
            summary.message_count(),
            summary.duration_ns() as f64 * 1e-9,
            &summary.bag,
            &topics,
            summary.dropped
        )
    );
    Ok(ExitCode::SUCCESS)
}
