//! `fjr check-gains`: the paper's stability conditions Eqs.(46), (47), (57) for a configuration.

use crate::CheckGainsArgs;
use anyhow::Result;
use fjr_core::sim::Scenario;
use std::process::ExitCode;

/// Prints each condition with its numbers and PASS/FAIL (a failed condition is not an error).
pub fn run(args: &CheckGainsArgs) -> Result<ExitCode> {
    let p = args.params.resolve()?;
    let sc = Scenario::from_params(&p, 1.0)?;
    let conds = fjr_core::gains::check(&sc.controller, &sc.plant.model, &sc.plant.initial.q);
    print!("{}", fjr_core::gains::report(&conds));
    Ok(ExitCode::SUCCESS)
}
