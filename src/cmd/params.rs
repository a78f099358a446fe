//! `fjr params`: the parameter reference of both nodes as Markdown.

use anyhow::Result;
use fjr::output::report;
use std::process::ExitCode;

/// Prints the reference.
pub fn run() -> Result<ExitCode> {
    print!("{}", report::param_reference());
    Ok(ExitCode::SUCCESS)
}
