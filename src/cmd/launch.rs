//! `fjr launch` (and `fjr` alone): both ROS 2 nodes in this process over DDS, with the live status
//! line (printed by [`fjr::launch`]) and the summary; Ctrl-C / SIGTERM stops it cleanly.

use super::{check_duration, BadConfig};
use crate::LaunchArgs;
use anyhow::Result;
use fjr::launch::{self, LaunchOptions};
use fjr::output::report;
use std::process::ExitCode;
use std::time::Instant;

/// Runs the launch until the scenario ends or a signal arrives, then prints the summary.
pub fn run(args: &LaunchArgs) -> Result<ExitCode> {
    let (plant_overrides, controller_overrides) = args.params.split_overrides()?;
    check_duration(args.duration)?;
    let opts = LaunchOptions {
        params_files: args.params.params_file.clone(),
        plant_overrides,
        controller_overrides,
        lockstep: args.lockstep,
        duration: args.duration,
        namespace: args.namespace.clone(),
        domain: None,
        verbose: true,
    };
    let p = launch::resolve(&opts).map_err(BadConfig::new)?;
    // The status line reports modes; the nodes' own info lines would repeat them.
    fjr_ros::logging::init(&["warn".to_string()]);
    // Checked by `resolve`: these cannot fail.
    let clock_mode = p
        .plant_settings()
        .map_err(BadConfig::new)?
        .shared
        .clock_mode;
    let law = p
        .controller_settings()
        .map_err(BadConfig::new)?
        .controller
        .law;
    print!(
        "{}",
        report::launch_header(
            law.as_str(),
            &args.params.files_label(),
            clock_mode.as_str(),
            args.duration
        )
    );
    let started = Instant::now();
    let result = fjr_ros::cli::run_until_signal(|stop| launch::launch(&opts, p, stop))??;
    let wall = started.elapsed().as_secs_f64();
    print!("{}", report::launch_summary(&result, wall));
    Ok(ExitCode::SUCCESS)
}
