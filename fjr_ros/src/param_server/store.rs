//! [`ParamStore`]: the decisions of the parameter services (list, get, describe, set with its
//! rules and events), plain code tested without DDS; and the declaration → descriptor mapping.

use std::sync::{mpsc, Arc, Mutex};

use fjr_core::params::{ParamError, ParamSet, ParamSpec, ParamType, ParamValue, Rule};
use ros2_client::{parameters::raw, rcl_interfaces::ListParametersResult, ParameterValue};

use crate::node_params::{validate_runtime_set, Check, LiveParams};
use crate::params_bridge::{from_ros_value, to_ros_value};

use super::RosParameterType;

/// The ROS type constant of a declared type.
pub fn ros_type(ty: ParamType) -> u8 {
    match ty {
        ParamType::Bool => RosParameterType::BOOL,
        ParamType::Integer => RosParameterType::INTEGER,
        ParamType::Double => RosParameterType::DOUBLE,
        ParamType::String => RosParameterType::STRING,
        ParamType::DoubleArray(_) => RosParameterType::DOUBLE_ARRAY,
    }
}

/// The smallest positive double: `x >= MIN_POSITIVE_SUBNORMAL` is exactly `x > 0` for doubles.
const MIN_POSITIVE_SUBNORMAL: f64 = 5e-324;

/// The `rcl_interfaces/msg/ParameterDescriptor` of a declaration.
pub fn descriptor(spec: &ParamSpec) -> raw::ParameterDescriptor {
    let mut description = spec.doc.to_string();
    if !spec.unit.is_empty() {
        description.push_str(&format!(" Unit: {}.", spec.unit));
    }
    let rule = spec.rule.describe();
    let additional_constraints = match (spec.ty, rule.is_empty()) {
        (ParamType::DoubleArray(Some(n)), false) => format!("{n} values; each {rule}"),
        (ParamType::DoubleArray(Some(n)), true) => format!("{n} values"),
        (ParamType::DoubleArray(None), false) => format!("each value {rule}"),
        (_, _) => rule,
    };
    let numeric = matches!(spec.ty, ParamType::Double | ParamType::DoubleArray(_));
    let float_range = |from_value, to_value| raw::FloatingPointRange {
        from_value,
        to_value,
        step: 0.0,
    };
    let floating_point_range = match spec.rule {
        _ if !numeric => vec![],
        Rule::Finite => vec![float_range(-f64::MAX, f64::MAX)],
        Rule::Positive => vec![float_range(MIN_POSITIVE_SUBNORMAL, f64::MAX)],
        Rule::NonNegative => vec![float_range(0.0, f64::MAX)],
        Rule::Range(a, b) => vec![float_range(a, b)],
        _ => vec![],
    };
    let integer_range = match (spec.ty, spec.rule) {
        (ParamType::Integer, Rule::AtLeast(n)) => vec![raw::IntegerRange {
            from_value: n,
            to_value: i64::MAX,
            step: 1,
        }],
        _ => vec![],
    };
    raw::ParameterDescriptor {
        name: spec.name.to_string(),
        r#type: ros_type(spec.ty),
        description,
        additional_constraints,
        read_only: !spec.runtime,
        dynamic_typing: false,
        floating_point_range,
        integer_range,
    }
}

/// A core value as it goes on the wire.
pub fn raw_value(v: &ParamValue) -> raw::ParameterValue {
    to_ros_value(v).into()
}

/// The values of a node's parameters and the rules for changing them, shared by the services and
/// the control loop (which polls [`ParamStore::new`]'s receiver for the names that changed).
pub struct ParamStore {
    live: LiveParams,
    check: Check,
    changed: mpsc::Sender<String>,
    pub(super) node_fqn: String,
}

/// The outcome of one set request: a result per parameter and, when something changed, the event.
#[derive(Debug, Clone)]
pub struct SetOutcome {
    /// One result per requested parameter, in request order.
    pub results: Vec<raw::SetParametersResult>,
    /// The `ParameterEvent` to publish (`None` when nothing changed or the request was refused).
    pub event: Option<raw::ParameterEvent>,
    /// Index of the first result refused for a reason of its own (not for its request's sake).
    first_refusal: Option<usize>,
}

impl SetOutcome {
    /// One result for the whole request (`set_parameters_atomically`): the first refusal's own
    /// reason.
    pub fn combined(&self) -> raw::SetParametersResult {
        self.first_refusal
            .map_or_else(ok, |i| self.results[i].clone())
    }
}

fn ok() -> raw::SetParametersResult {
    raw::SetParametersResult {
        successful: true,
        reason: String::new(),
    }
}

fn refused(reason: String) -> raw::SetParametersResult {
    raw::SetParametersResult {
        successful: false,
        reason,
    }
}

impl ParamStore {
    /// A store for the node `node_fqn` holding `set`, changed only through requests that pass
    /// [`validate_runtime_set`] and `check`. The receiver gets the name of every parameter whose
    /// value an accepted request changed.
    pub fn new(
        set: ParamSet,
        check: Check,
        node_fqn: impl Into<String>,
    ) -> (Self, LiveParams, mpsc::Receiver<String>) {
        let live = LiveParams {
            current: Arc::new(Mutex::new(set)),
        };
        let (changed, rx) = mpsc::channel();
        (
            Self {
                live: live.clone(),
                check,
                changed,
                node_fqn: node_fqn.into(),
            },
            live,
            rx,
        )
    }

    fn current(&self) -> ParamSet {
        self.live.snapshot()
    }

    /// `list_parameters`: names under `prefixes` (all when empty) at most `depth` levels deep
    /// (0 = any depth), and the namespaces (`a.b` of `a.b.c`) of the names listed.
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let cur = self.current();
        let levels = |s: &str| s.matches('.').count() as u64;
        let within = |rest: &str| depth == 0 || levels(rest) < depth;
        let mut names = Vec::new();
        let mut spaces: Vec<String> = Vec::new();
        for (name, _) in cur.iter() {
            let listed = if prefixes.is_empty() {
                within(name)
            } else {
                prefixes.iter().any(|p| {
                    name == p
                        || name
                            .strip_prefix(p.as_str())
                            .and_then(|r| r.strip_prefix('.'))
                            .is_some_and(within)
                })
            };
            if !listed {
                continue;
            }
            names.push(name.to_string());
            if let Some((space, _)) = name.rsplit_once('.') {
                if !spaces.iter().any(|s| s == space) {
                    spaces.push(space.to_string());
                }
            }
        }
        ListParametersResult {
            names,
            prefixes: spaces,
        }
    }

    /// `get_parameters`: the values, `NOT_SET` for names not declared.
    pub fn get(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        let cur = self.current();
        names
            .iter()
            .map(|n| match cur.spec(n) {
                Some(_) => raw_value(cur.get(n)),
                None => ParameterValue::NotSet.into(),
            })
            .collect()
    }

    /// `get_parameter_types`: the types, `NOT_SET` for names not declared.
    pub fn types(&self, names: &[String]) -> Vec<u8> {
        let cur = self.current();
        names
            .iter()
            .map(|n| {
                cur.spec(n)
                    .map_or(RosParameterType::NOT_SET, |s| ros_type(s.ty))
            })
            .collect()
    }

    /// `describe_parameters`: one descriptor per name, or none at all when a name is not declared
    /// (rclcpp answers an empty list then, too).
    pub fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        let cur = self.current();
        let specs: Option<Vec<_>> = names.iter().map(|n| cur.spec(n)).collect();
        specs
            .map(|s| s.into_iter().map(descriptor).collect())
            .unwrap_or_default()
    }

    /// The event announcing every parameter, published once at start-up.
    pub fn declaration_event(
        &self,
        stamp: ros2_client::builtin_interfaces::Time,
    ) -> raw::ParameterEvent {
        let cur = self.current();
        raw::ParameterEvent {
            stamp,
            node: self.node_fqn.clone(),
            new_parameters: cur
                .iter()
                .map(|(n, v)| raw::Parameter {
                    name: n.to_string(),
                    value: raw_value(v),
                })
                .collect(),
            changed_parameters: vec![],
            deleted_parameters: vec![],
        }
    }

    /// `set_parameters` / `set_parameters_atomically`: applies every requested value, or none
    /// (see the module docs). Accepted changes are stored, reported on the receiver and returned
    /// as the event to publish.
    pub fn set(
        &self,
        request: &[raw::Parameter],
        stamp: ros2_client::builtin_interfaces::Time,
    ) -> SetOutcome {
        let mut guard = match self.live.current.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        let before = guard.clone();
        let mut trial = before.clone();
        let mut changed: Vec<&str> = Vec::new();
        let mut results: Vec<Result<(), String>> = request
            .iter()
            .map(|p| {
                let value = from_ros_value(&ParameterValue::from(p.value.clone()))
                    .map_err(|reason| format!("parameter '{}': {reason}", p.name))?;
                if let Some(spec) = before.spec(&p.name) {
                    if ros_type(spec.ty) != p.value.ptype {
                        return Err(format!(
                            "parameter '{}' = {value}: expected {}, got {} (at runtime the type must \
                             match, as in rclcpp: write 10.0, not 10)",
                            p.name,
                            spec.ty.name(),
                            value.type_name()
                        ));
                    }
                }
                let next = validate_runtime_set(&trial, &p.name, &value, no_check)?;
                let spec = before.spec(&p.name).expect("validated names are declared");
                if next.get(spec.name) != before.get(spec.name) && !changed.contains(&spec.name) {
                    changed.push(spec.name);
                }
                trial = next;
                Ok(())
            })
            .collect();
        if results.iter().all(Result::is_ok) && !changed.is_empty() {
            if let Err(e) = (self.check)(&trial) {
                let reason = e.to_string();
                for (r, p) in results.iter_mut().zip(request) {
                    if changed.contains(&p.name.as_str()) {
                        *r = Err(reason.clone());
                    }
                }
            }
        }
        let refused_names: Vec<&str> = request
            .iter()
            .zip(&results)
            .filter(|(_, r)| r.is_err())
            .map(|(p, _)| p.name.as_str())
            .collect();
        if !refused_names.is_empty() {
            let why = format!(
                "not applied: fjr applies a request all or nothing, and {} in the same request was refused",
                refused_names
                    .iter()
                    .map(|n| format!("'{n}'"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            return SetOutcome {
                first_refusal: results.iter().position(Result::is_err),
                results: results
                    .into_iter()
                    .map(|r| match r {
                        Ok(()) => refused(why.clone()),
                        Err(reason) => refused(reason),
                    })
                    .collect(),
                event: None,
            };
        }
        let event = (!changed.is_empty()).then(|| raw::ParameterEvent {
            stamp,
            node: self.node_fqn.clone(),
            new_parameters: vec![],
            changed_parameters: changed
                .iter()
                .map(|n| raw::Parameter {
                    name: n.to_string(),
                    value: raw_value(trial.get(n)),
                })
                .collect(),
            deleted_parameters: vec![],
        });
        *guard = trial;
        drop(guard);
        for n in &changed {
            // The loop may already have stopped (shutdown): nothing to tell then.
            let _ = self.changed.send(n.to_string());
        }
        SetOutcome {
            results: results.into_iter().map(|_| ok()).collect(),
            event,
            first_refusal: None,
        }
    }
}

/// Single parameters are checked by [`validate_runtime_set`] without the node's cross-parameter
/// check; [`ParamStore::set`] runs that once on the whole candidate set.
fn no_check(_: &ParamSet) -> Result<(), ParamError> {
    Ok(())
}
