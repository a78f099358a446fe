//! One run's parameters, resolved the way `fjr sim` resolves them: the declared defaults, then the
//! params files in order, then the `NODE:NAME:=VALUE` overrides (NODE = plant, controller or all),
//! which beat every file. `fjr`'s command line calls [`split_overrides`] and [`resolve`] too, so a
//! bad value gives the same message everywhere: the parameter, the value and the rule.

use fjr_core::config::ScenarioParams;
use fjr_core::params::{ParamError, ParamSources};
use std::fmt;
use std::path::PathBuf;

/// `(name, raw value)` overrides of one node.
pub type Overrides = Vec<(String, String)>;

/// A bad override or parameter: the message the command line prints after `error:`.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigError {
    /// An override that is not `NODE:NAME:=VALUE` or names an unknown node.
    Override(String),
    /// A params file that cannot be read or holds a bad value, or a bad override value.
    Param(ParamError),
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigError::Override(m) => f.write_str(m),
            ConfigError::Param(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ConfigError {}

impl From<ParamError> for ConfigError {
    fn from(e: ParamError) -> Self {
        ConfigError::Param(e)
    }
}

/// Splits `NODE:NAME:=VALUE` overrides into (plant, controller) lists; `all` goes to both.
pub fn split_overrides(params: &[String]) -> Result<(Overrides, Overrides), ConfigError> {
    let (mut plant, mut ctrl) = (Vec::new(), Vec::new());
    for p in params {
        let malformed = || ConfigError::Override(format!("-p {p}: expected NODE:NAME:=VALUE"));
        let (node, rest) = p.split_once(':').ok_or_else(malformed)?;
        let (name, value) = rest.split_once(":=").ok_or_else(malformed)?;
        let ov = (name.to_string(), value.to_string());
        match node {
            "plant" => plant.push(ov),
            "controller" => ctrl.push(ov),
            "all" => {
                plant.push(ov.clone());
                ctrl.push(ov);
            }
            other => {
                return Err(ConfigError::Override(format!(
                    "-p {p}: unknown node '{other}' (plant, controller or all)"
                )))
            }
        }
    }
    Ok((plant, ctrl))
}

/// Both nodes' parameters (root namespace) from params files already read and overrides.
pub fn resolve(files: &ParamSources, overrides: &[String]) -> Result<ScenarioParams, ConfigError> {
    let (plant, ctrl) = split_overrides(overrides)?;
    Ok(ScenarioParams::from_sources(files, &plant, &ctrl, "/")?)
}

/// A configuration as `fjr sim --params-file … -p …` gives it: the files' texts (read once) and the
/// overrides, kept so that runs can add overrides of their own.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParamInput {
    /// (file name, contents), lowest precedence first.
    pub files: ParamSources,
    /// `NODE:NAME:=VALUE` overrides, in order (a later one wins).
    pub overrides: Vec<String>,
}

impl ParamInput {
    /// Reads the params files from disk (an unreadable file is the CLI's error) and keeps the
    /// overrides.
    pub fn from_paths(paths: &[PathBuf], overrides: Vec<String>) -> Result<Self, ConfigError> {
        Ok(Self {
            files: ParamSources::from_files(paths)?,
            overrides,
        })
    }

    /// Resolves both nodes' parameters.
    pub fn resolve(&self) -> Result<ScenarioParams, ConfigError> {
        resolve(&self.files, &self.overrides)
    }

    /// Resolves with `extra` overrides after this input's own (they win).
    pub fn resolve_with(&self, extra: &[String]) -> Result<ScenarioParams, ConfigError> {
        let mut all = self.overrides.clone();
        all.extend_from_slice(extra);
        resolve(&self.files, &all)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_split_by_node_and_refuse_what_the_cli_refuses() {
        let (p, c) = split_overrides(&[
            "plant:model.gravity:=9.0".into(),
            "all:control_rate:=500.0".into(),
            "controller:law:=motor_pd".into(),
        ])
        .unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(c[1], ("law".to_string(), "motor_pd".to_string()));
        let e = split_overrides(&["robot:x:=1".into()]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "-p robot:x:=1: unknown node 'robot' (plant, controller or all)"
        );
        let e = split_overrides(&["plant:x=1".into()]).unwrap_err();
        assert_eq!(e.to_string(), "-p plant:x=1: expected NODE:NAME:=VALUE");
    }

    #[test]
    fn a_bad_value_names_node_parameter_value_and_rule() {
        let e = ParamInput::default()
            .resolve_with(&["controller:gains.k_p:=[1.0, -2.0]".into()])
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "/fjr_controller_node: parameter 'gains.k_p[1]' = -2.0: must be finite and > 0"
        );
    }
}
