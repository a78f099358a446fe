//! The subcommands of `fjr`, one module each, and what they share: resolving the configuration
//! options ([`ParamArgs`]), bad-configuration errors ([`BadConfig`], exit code 2) and the exit
//! code of a command's result ([`exit`]).

pub mod check_gains;
pub mod launch;
pub mod params;
pub mod record;
pub mod replay;
pub mod sim;
pub mod sweep;

use crate::ParamArgs;
use fjr_core::config::ScenarioParams;
use std::error::Error;
use std::fmt;
use std::process::ExitCode;

/// Exit code of a bad argument, parameter or `ROS_DOMAIN_ID`.
pub const EXIT_BAD_CONFIG: u8 = 2;
/// Exit code of a simulation that diverged.
pub const EXIT_DIVERGED: u8 = 3;
/// Exit code of any other failure.
pub const EXIT_FAILURE: u8 = 1;
/// Exit code of a replay that differs from the recording beyond `--tolerance`.
pub const EXIT_DIFFERS: u8 = 4;

/// A bad argument or parameter, found before anything ran: `error: ...` and exit code 2.
#[derive(Debug)]
pub struct BadConfig(Box<dyn Error + Send + Sync>);

impl BadConfig {
    /// Wraps an error (or a message) as a configuration error.
    pub fn new(e: impl Into<Box<dyn Error + Send + Sync>>) -> Self {
        Self(e.into())
    }
}

impl fmt::Display for BadConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl Error for BadConfig {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        self.0.source()
    }
}

/// The exit code of a command's result, printing the error (with its causes) if there is one:
/// 2 for a [`BadConfig`], 1 for anything else.
pub fn exit(result: anyhow::Result<ExitCode>) -> ExitCode {
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            let bad_config = e.chain().any(|c| c.is::<BadConfig>());
            ExitCode::from(if bad_config {
                EXIT_BAD_CONFIG
            } else {
                EXIT_FAILURE
            })
        }
    }
}

/// The error and its causes, `: `-separated, each once: a cause that its error's message already
/// ends with (`"{node}: {source}"`, as several of the libraries' errors spell themselves) is not
/// repeated.
fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.ends_with(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

/// `(name, raw value)` overrides of one node.
pub use fjr_sweep::params::Overrides;

impl ParamArgs {
    /// Splits the `-p NODE:NAME:=VALUE` overrides into (plant, controller) lists.
    pub fn split_overrides(&self) -> Result<(Overrides, Overrides), BadConfig> {
        fjr_sweep::params::split_overrides(&self.param).map_err(BadConfig::new)
    }

    /// Both nodes' parameters from the files and overrides (in the root namespace), the way
    /// `fjr launch` resolves them ([`ScenarioParams::from_files`]).
    pub fn resolve(&self) -> Result<ScenarioParams, BadConfig> {
        let (plant, ctrl) = self.split_overrides()?;
        ScenarioParams::from_files(&self.params_file, &plant, &ctrl, "/").map_err(BadConfig::new)
    }

    /// The params files as the summaries name them: `a.yaml + b.yaml`.
    pub fn files_label(&self) -> String {
        let files: Vec<String> = self
            .params_file
            .iter()
            .map(|f| f.display().to_string())
            .collect();
        files.join(" + ")
    }
}

/// Checks a `--duration`.
pub fn check_duration(duration: f64) -> Result<(), BadConfig> {
    if duration.is_finite() && duration > 0.0 {
        Ok(())
    } else {
        Err(BadConfig::new(format!(
            "--duration {duration}: must be finite and > 0"
        )))
    }
}
