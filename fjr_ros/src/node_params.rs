//! A node's parameters, end to end: resolved from `--params-file`s and `-p` overrides (which always
//! win), served on the node's parameter services ([`crate::param_server`]), validated on every
//! runtime set with the same rules and messages as the files, and read by the control loop from
//! [`LiveParams`].

use crate::ros_args::RosArgs;
use fjr_core::params::{ParamError, ParamSet, ParamSources, ParamSpec, ParamValue};
use std::sync::{Arc, Mutex};

/// Resolves a node's parameters from its command line: every `--params-file` in order (later
/// override earlier), then every `-p name:=value` (always last, so always winning).
pub fn resolve_from_args(
    args: &RosArgs,
    specs: &'static [ParamSpec],
    node_fqn: &str,
    other_nodes: &[&'static [ParamSpec]],
) -> Result<ParamSet, ParamError> {
    let mut src = ParamSources::from_files(&args.params_files)?;
    src.overrides = args.param_overrides.clone();
    src.resolve(specs, node_fqn, other_nodes)
}

/// [`resolve_from_args`] for the node `id`, then the node's cross-parameter `check`.
pub fn resolve_checked(
    args: &RosArgs,
    id: &crate::names::NodeIdentity,
    specs: &'static [ParamSpec],
    other_nodes: &[&'static [ParamSpec]],
    check: Check,
) -> Result<ParamSet, ParamError> {
    let p = resolve_from_args(args, specs, &id.fully_qualified_name(), other_nodes)?;
    check(&p)?;
    Ok(p)
}

/// Cross-parameter check run on a candidate set before a runtime change is accepted (e.g. "the
/// typed configuration still builds").
pub type Check = fn(&ParamSet) -> Result<(), ParamError>;

/// The live parameters of a running node.
#[derive(Clone)]
pub struct LiveParams {
    pub(crate) current: Arc<Mutex<ParamSet>>,
}

impl LiveParams {
    /// A snapshot of the current values.
    pub fn snapshot(&self) -> ParamSet {
        self.current
            .lock()
            .map(|g| g.clone())
            .unwrap_or_else(|p| p.into_inner().clone())
    }
}

/// Validates one runtime set request against `current` and returns the candidate set: unchanged
/// values pass (so a file written by `ros2 param dump` loads back), structural parameters are
/// refused as read-only, others must pass their declaration's rule and the node's cross-parameter
/// `check`.
pub fn validate_runtime_set(
    current: &ParamSet,
    name: &str,
    value: &ParamValue,
    check: Check,
) -> Result<ParamSet, String> {
    let spec = current
        .spec(name)
        .ok_or_else(|| format!("unknown parameter '{name}'"))?;
    let mut trial = current.clone();
    trial.set(name, value).map_err(|e| e.to_string())?;
    if trial.get(name) == current.get(name) {
        return Ok(trial);
    }
    if !spec.runtime {
        return Err(ParamError::ReadOnly {
            name: name.into(),
            reason: "it is structural (model, rates, initial state, law); restart the node with -p to change it".into(),
        }
        .to_string());
    }
    check(&trial).map_err(|e| e.to_string())?;
    Ok(trial)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fjr_core::config::{controller_config, CONTROLLER_PARAMS};

    fn check(p: &ParamSet) -> Result<(), ParamError> {
        controller_config(p).map(|_| ())
    }

    #[test]
    fn runtime_sets_follow_the_file_rules() {
        let cur = ParamSet::defaults(CONTROLLER_PARAMS);
        // Unchanged structural value: accepted (a dumped file loads back).
        assert!(
            validate_runtime_set(&cur, "control_rate", &ParamValue::Double(1000.0), check).is_ok()
        );
        // Changed structural value: refused with a reason.
        let e = validate_runtime_set(&cur, "control_rate", &ParamValue::Double(500.0), check)
            .unwrap_err();
        assert!(
            e.contains("cannot be changed while the node runs") && e.contains("structural"),
            "{e}"
        );
        // Runtime gain: accepted when valid, refused with the file's message otherwise.
        let ok = validate_runtime_set(
            &cur,
            "gains.k_p",
            &ParamValue::DoubleArray(vec![12.0, 11.0]),
            check,
        )
        .unwrap();
        assert_eq!(ok.f64s("gains.k_p"), &[12.0, 11.0]);
        let e = validate_runtime_set(
            &cur,
            "gains.k_p",
            &ParamValue::DoubleArray(vec![12.0, -1.0]),
            check,
        )
        .unwrap_err();
        assert_eq!(e, "parameter 'gains.k_p[1]' = -1.0: must be finite and > 0");
        // Cross-parameter rule.
        let e = validate_runtime_set(
            &cur,
            "mode.compliance_below",
            &ParamValue::Double(0.95),
            check,
        )
        .unwrap_err();
        assert!(
            e.contains("must be < mode.vibration_suppression_above"),
            "{e}"
        );
    }
}
