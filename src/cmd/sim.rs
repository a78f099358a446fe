//! `fjr sim`: the closed loop offline (no DDS), with its CSV, metrics JSON, plot and summary.

use super::{check_duration, EXIT_DIVERGED};
use crate::SimArgs;
use anyhow::{Context as _, Result};
use fjr::output::{self, report};
use fjr_core::sim::{self, Scenario};
use std::process::ExitCode;

/// Runs the simulation, writes the requested files, prints the summary. Exit code 3 if it diverged.
pub fn run(args: &SimArgs) -> Result<ExitCode> {
    let p = args.params.resolve()?;
    check_duration(args.duration)?;
    let sc = Scenario::from_params(&p, args.duration)?;
    let mut samples = Vec::with_capacity(sc.steps());
    let div = sim::run_delayed(&sc, args.delay_periods, |s| samples.push(*s));
    let m = sc.metrics(&samples, div.as_ref());
    if let Some(path) = &args.csv {
        output::csv::write(path, &samples, &sc)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &args.metrics_json {
        output::write_json(path, &m)?;
    }
    if let Some(path) = &args.plot {
        let delay = match args.delay_periods {
            0 => String::new(),
            d => format!(", commands {d} periods late"),
        };
        let title = format!(
            "fjr sim {} ({}, {} s{delay})",
            args.params.files_label(),
            sc.controller.law.as_str(),
            args.duration
        );
        output::plot::plot_run(
            path,
            &title,
            &samples,
            [sc.controller.q_d.x, sc.controller.q_d.y],
            sc.controller.radius,
        )?;
    }
    print!(
        "{}",
        report::sim_summary(
            samples.len(),
            sc.controller.dt,
            sc.controller.law.as_str(),
            &sim::transitions(&samples),
            &m
        )
    );
    if let Some(d) = div {
        eprintln!("{}", report::diverged(&d));
        return Ok(ExitCode::from(EXIT_DIVERGED));
    }
    Ok(ExitCode::SUCCESS)
}
