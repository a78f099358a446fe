//! `fjr launch` (and `fjr` alone): both ROS 2 nodes in this process over DDS ([`fjr::launch`]),
//! with the live status line, the mode transitions and the summary printed here ([`Console`]);
//! Ctrl-C / SIGTERM stops it cleanly.

use super::{check_duration, BadConfig};
use crate::LaunchArgs;
use anyhow::Result;
use fjr::launch::{self, LaunchObserver, LaunchOptions, LaunchResult};
use fjr::output::report;
use fjr_core::controller::Mode;
use fjr_core::sim::Sample;
use std::io::Write as _;
use std::process::ExitCode;
use std::time::{Duration, Instant};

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
        intra_process: !args.no_intra_process,
    };
    let p = launch::resolve(&opts).map_err(BadConfig::new)?;
    fjr_ros::context::domain_id_from_env().map_err(BadConfig::new)?;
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
    let mut console = Console::new();
    fjr_ros::cli::run_until_signal(|stop| launch::launch_observed(&opts, p, stop, &mut console))?
        .map_err(|e| match e {
        e if e.is_bad_config() => BadConfig::new(e).into(),
        e => anyhow::Error::new(e),
    })?;
    Ok(ExitCode::SUCCESS)
}

/// What `fjr launch` prints while it runs: on stderr a status line twice a second and the modes
/// as they arrive; on stdout, once both nodes have stopped, the summary (the text is
/// [`report`]'s).
struct Console {
    started: Instant,
    last_print: Instant,
}

impl Console {
    const PERIOD: Duration = Duration::from_millis(500);

    fn new() -> Self {
        Self {
            started: Instant::now(),
            last_print: Instant::now(),
        }
    }
}

impl LaunchObserver for Console {
    /// Redraws the status line with `latest` if the last redraw is `PERIOD` ago.
    fn tick(&mut self, latest: Option<&Sample>) {
        if self.last_print.elapsed() >= Self::PERIOD {
            if let Some(s) = latest {
                eprint!("{}", report::live_status(s));
                let _ = std::io::stderr().flush();
            }
            self.last_print = Instant::now();
        }
    }

    fn mode(&mut self, t: f64, m: Mode) {
        eprintln!("{}", report::live_mode(t, m));
    }

    /// Ends the status line, prints the summary.
    fn finished(&mut self, result: &LaunchResult) {
        eprintln!();
        let wall = self.started.elapsed().as_secs_f64();
        print!("{}", report::launch_summary(result, wall));
    }
}
