//! Glue between fjr_core's parameter values and ros2-client's parameter machinery.
//!
//! # How ros2-client 0.12.1 (DDS backend) handles parameters
//! - **Declaring**: `NodeOptions::declare_parameter(name: &str, value: ParameterValue)`, once
//!   per parameter, before `Context::new_node`. No descriptor can be given: `describe_parameters`
//!   always answers `description: "(description missing, not implemented)"`, `read_only:
//!   false`, no ranges. Read-only and bounds must therefore be enforced by the validator.
//!   A duplicate name silently keeps the last value (we refuse duplicates instead).
//! - **Validator**: `NodeOptions::parameter_validator(Box<dyn Fn(&str, &ParameterValue) ->
//!   Result<(), String> + Send + Sync>)`. Called
//!   1. at node creation for every declared parameter (in name order, not declaration order);
//!      the first `Err(reason)` makes `new_node` fail with `NodeCreateError::BadParameter(reason)`;
//!   2. on every set, local (`Node::set_parameter`) or remote (`set_parameters`,
//!      `set_parameters_atomically`; atomically: all are validated before any is applied),
//!      after ros2-client's own checks: undeclared names are refused ("Setting undeclared
//!      parameter 'x' is not allowed.") and so is a type change ("Cannot change type of
//!      parameter 'x' from Double to Integer." — so `ros2 param set /n gain 10` on a double is
//!      refused, as in rclcpp; use `10.0`), unless `allow_undeclared_parameters(true)`.
//!
//!   It is never called for the built-in `use_sim_time` (which must be a Boolean).
//! - **Set action**: `NodeOptions::parameter_set_action(...)`, same signature; called after the
//!   validator accepted, before the value is stored; also once per declared parameter at node
//!   creation. An `Err` refuses the set too (but in an atomic set cannot be rolled back).
//! - Both closures run under a mutex on the spinner task (remote sets) or the caller's thread
//!   (local sets): keep them quick, and never call `Node` parameter methods from inside them.
//! - **Refusal reason**: `Err(reason)` becomes `SetParametersResult { successful: false, reason }`
//!   in the service response: rclpy's `set_parameters` result carries it, and `ros2 param set`
//!   prints `Setting parameter failed: <reason>`. Accepted sets publish `/parameter_events`.
//! - The parameter services exist only while a `Spinner` runs (`tokio::spawn(node.spinner()?.spin())`).

use std::collections::BTreeSet;
use std::sync::mpsc;

use fjr_core::params::ParamValue;
use ros2_client::{NodeOptions, ParameterValue};

/// Converts a core value to ros2-client's.
pub fn to_ros_value(v: &ParamValue) -> ParameterValue {
    match v {
        ParamValue::Bool(b) => ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ParameterValue::Integer(*i),
        ParamValue::Double(d) => ParameterValue::Double(*d),
        ParamValue::String(s) => ParameterValue::String(s.clone()),
        ParamValue::BoolArray(a) => ParameterValue::BooleanArray(a.clone()),
        ParamValue::IntegerArray(a) => ParameterValue::IntegerArray(a.clone()),
        ParamValue::DoubleArray(a) => ParameterValue::DoubleArray(a.clone()),
        ParamValue::StringArray(a) => ParameterValue::StringArray(a.clone()),
    }
}

/// Converts ros2-client's value to the core's. `NotSet` (a deletion request) and byte arrays
/// have no core counterpart and are refused with a reason fit for a `SetParametersResult`.
pub fn from_ros_value(v: &ParameterValue) -> Result<ParamValue, String> {
    Ok(match v {
        ParameterValue::Boolean(b) => ParamValue::Bool(*b),
        ParameterValue::Integer(i) => ParamValue::Integer(*i),
        ParameterValue::Double(d) => ParamValue::Double(*d),
        ParameterValue::String(s) => ParamValue::String(s.clone()),
        ParameterValue::BooleanArray(a) => ParamValue::BoolArray(a.clone()),
        ParameterValue::IntegerArray(a) => ParamValue::IntegerArray(a.clone()),
        ParameterValue::DoubleArray(a) => ParamValue::DoubleArray(a.clone()),
        ParameterValue::StringArray(a) => ParamValue::StringArray(a.clone()),
        ParameterValue::NotSet => {
            return Err("parameters of this node cannot be unset or deleted".into())
        }
        ParameterValue::ByteArray(_) => {
            return Err("byte array parameters are not supported".into())
        }
    })
}

/// Declaring the parameters failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParamBridgeError {
    /// The same name was declared twice.
    #[error("parameter '{0}' is declared twice")]
    Duplicate(String),
}

/// Adds `decls` to `options`, with `validator` deciding every value (at creation and on each
/// set; its `Err(reason)` reaches the caller of `ros2 param set`) and `on_set` told about every
/// accepted value (at creation, once per declared parameter, and after each accepted set).
///
/// `use_sim_time` is declared by ros2-client itself and never reaches either closure.
pub fn with_params<V, S>(
    options: NodeOptions,
    decls: impl IntoIterator<Item = (String, ParamValue)>,
    validator: V,
    on_set: S,
) -> Result<NodeOptions, ParamBridgeError>
where
    V: Fn(&str, &ParamValue) -> Result<(), String> + Send + Sync + 'static,
    S: Fn(&str, &ParamValue) + Send + Sync + 'static,
{
    let mut options = options;
    let mut seen = BTreeSet::new();
    for (name, value) in decls {
        if !seen.insert(name.clone()) {
            return Err(ParamBridgeError::Duplicate(name));
        }
        options = options.declare_parameter(&name, to_ros_value(&value));
    }
    Ok(options
        .allow_undeclared_parameters(false)
        .parameter_validator(Box::new(move |name, value| {
            validator(name, &from_ros_value(value)?)
        }))
        .parameter_set_action(Box::new(move |name, value| {
            on_set(name, &from_ros_value(value)?);
            Ok(())
        })))
}

/// [`with_params`] on `NodeOptions::new()` (rosout on, parameter services on).
pub fn node_options_with_params<V, S>(
    decls: impl IntoIterator<Item = (String, ParamValue)>,
    validator: V,
    on_set: S,
) -> Result<NodeOptions, ParamBridgeError>
where
    V: Fn(&str, &ParamValue) -> Result<(), String> + Send + Sync + 'static,
    S: Fn(&str, &ParamValue) + Send + Sync + 'static,
{
    with_params(NodeOptions::new(), decls, validator, on_set)
}

/// [`node_options_with_params`] whose accepted values arrive on a channel, for a control loop
/// that polls `try_recv()` between steps (no locks shared with the spinner). The receiver first
/// holds one entry per declared parameter (from node creation), then one per accepted set.
pub fn node_options_with_param_channel<V>(
    decls: impl IntoIterator<Item = (String, ParamValue)>,
    validator: V,
) -> Result<(NodeOptions, mpsc::Receiver<(String, ParamValue)>), ParamBridgeError>
where
    V: Fn(&str, &ParamValue) -> Result<(), String> + Send + Sync + 'static,
{
    let (tx, rx) = mpsc::channel();
    let opts = node_options_with_params(decls, validator, move |n, v| {
        // The receiver may be gone during shutdown; nothing to do then.
        let _ = tx.send((n.to_owned(), v.clone()));
    })?;
    Ok((opts, rx))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip() {
        let all = [
            ParamValue::Bool(true),
            ParamValue::Integer(-3),
            ParamValue::Double(1.5),
            ParamValue::String("ü".into()),
            ParamValue::BoolArray(vec![true, false]),
            ParamValue::IntegerArray(vec![1, 2]),
            ParamValue::DoubleArray(vec![0.5, f64::MAX]),
            ParamValue::StringArray(vec!["a".into()]),
        ];
        for v in all {
            assert_eq!(from_ros_value(&to_ros_value(&v)).unwrap(), v);
        }
        assert!(from_ros_value(&ParameterValue::NotSet).is_err());
        assert!(from_ros_value(&ParameterValue::ByteArray(vec![1])).is_err());
    }

    #[test]
    fn duplicates_are_refused() {
        let d = vec![
            ("a".to_string(), ParamValue::Bool(true)),
            ("a".to_string(), ParamValue::Bool(false)),
        ];
        let e = node_options_with_params(d, |_, _| Ok(()), |_, _| {})
            .err()
            .unwrap();
        assert_eq!(e, ParamBridgeError::Duplicate("a".into()));
    }
}
