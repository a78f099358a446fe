//! A node's parameters, end to end: resolved from `--params-file`s and `-p` overrides (which always
//! win), declared on the node's parameter services, validated on every runtime set with the same
//! rules and messages as the files, and handed to the control loop through a channel.

use crate::params_bridge::{node_options_with_param_channel, ParamBridgeError};
use crate::ros_args::RosArgs;
use fjr_core::params::{ParamError, ParamSet, ParamSources, ParamSpec, ParamValue};
use ros2_client::NodeOptions;
use std::sync::{mpsc, Arc, Mutex};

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
    current: Arc<Mutex<ParamSet>>,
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

/// Validates one runtime set request against `current`: unchanged values pass (ros2-client replays
/// every declaration through the validator at start-up), structural parameters are refused with a
/// reason, others must pass their declaration's rule and the node's cross-parameter `check`.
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

/// Node options declaring every parameter of `set` with its current value, validating runtime sets
/// with [`validate_runtime_set`]. Accepted changes update [`LiveParams`] and arrive, by name, on the
/// returned receiver (the control loop rebuilds its configuration from a snapshot).
pub fn declare(
    set: ParamSet,
    check: Check,
) -> Result<(NodeOptions, LiveParams, mpsc::Receiver<String>), ParamBridgeError> {
    let decls: Vec<(String, ParamValue)> = set
        .iter()
        .map(|(n, v)| (n.to_string(), v.clone()))
        .collect();
    let live = LiveParams {
        current: Arc::new(Mutex::new(set)),
    };
    let for_validator = live.clone();
    let (opts, rx_values) = node_options_with_param_channel(decls, move |name, value| {
        let guard = for_validator
            .current
            .lock()
            .map_err(|_| "parameter store poisoned".to_string())?;
        validate_runtime_set(&guard, name, value, check).map(|_| ())
    })?;
    // Apply accepted values to the live set and forward the names; a small relay thread keeps the
    // ros2-client callbacks free of our locks' contention with the control loop.
    let (tx, rx) = mpsc::channel();
    let for_relay = live.clone();
    std::thread::Builder::new()
        .name("fjr-params".into())
        .spawn(move || {
            for (name, value) in rx_values {
                if let Ok(mut g) = for_relay.current.lock() {
                    if g.get(&name) == &coerce(&g, &name, &value) {
                        continue;
                    }
                    if g.set(&name, &value).is_ok() && tx.send(name).is_err() {
                        break;
                    }
                }
            }
        })
        .expect("spawn parameter relay thread");
    Ok((opts, live, rx))
}

fn coerce(set: &ParamSet, name: &str, v: &ParamValue) -> ParamValue {
    set.spec(name)
        .and_then(|s| fjr_core::params::validate(s, v).ok())
        .unwrap_or_else(|| v.clone())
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
        // Unchanged structural value: accepted (start-up replay).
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
