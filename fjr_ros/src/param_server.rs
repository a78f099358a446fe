//! The node's parameter services, served by fjr instead of ros2-client's `Spinner`.
//!
//! # Why not the Spinner
//! ros2-client 0.12.1 serves parameters only from `Spinner::spin`, which also always creates a
//! `/clock` subscription typed `builtin_interfaces/msg/Time`: every fjr node then put a second
//! type on `/clock`, so `ros2 topic echo /clock` and `ros2 topic hz /clock` refused to run next to
//! a real `rosgraph_msgs/msg/Clock` (fjr's lockstep plant, Gazebo, `ros2 bag play --clock`). Its
//! describe service answers "(description missing, not implemented)" with no constraints, too.
//! fjr's nodes therefore run no spinner: the node announces itself through `ros_discovery_info`
//! as its endpoints are created, and this module serves the six `rcl_interfaces` services and
//! publishes `/parameter_events`, from the node's one declaration table ([`ParamSpec`]).
//!
//! # Semantics (as rclcpp, except where noted)
//! - `list_parameters`, `get_parameters`, `get_parameter_types`: as rclcpp (prefixes and depth
//!   with `.` as separator; unknown names get `NOT_SET`).
//! - `describe_parameters`: the declaration's description with its unit, the type, the rule in
//!   words (`additional_constraints`), `read_only` for structural parameters, and a
//!   `floating_point_range`/`integer_range` for every numeric rule. The ranges are exact:
//!   "finite and > 0" is `[5e-324, 1.7976931348623157e308]` (the smallest positive double), "finite"
//!   is `[-max, max]`, ranges of the params file rules as written.
//! - `set_parameters` (`ros2 param set`, `ros2 param load`): **all or nothing per request**. Each
//!   parameter gets its own result as usual, but if any one is refused, none is applied and the
//!   others say why; a `ros2 param load` of a file therefore changes everything it asks or
//!   nothing (rclcpp would apply the valid half). Then the node's cross-parameter check runs on
//!   the whole candidate set.
//! - `set_parameters_atomically`: the same, with one result.
//! - Read-only parameters are refused with "parameter 'x' is read-only …" when the value would
//!   change; setting one to its current value succeeds and changes nothing, so a file written by
//!   `ros2 param dump` loads back (rclcpp refuses that too).
//! - A value of another type is refused, as in rclcpp (`ros2 param set /n gain 10` on a double:
//!   write `10.0`); params files and `-p` at start-up do accept integers for doubles.
//! - Every accepted change is published as one `ParameterEvent` per request (`changed_parameters`,
//!   `node` = the fully qualified node name), as `ros2 param` and rqt expect; at start-up one
//!   event lists every parameter as `new_parameters`. Stamps are wall-clock ROS time.
//!
//! The decisions are made by [`ParamStore`], plain code tested without DDS; [`ParamServer`] only
//! moves requests and answers.

use std::sync::{mpsc, Arc, Mutex};

use fjr_core::params::{ParamError, ParamSet, ParamSpec, ParamType, ParamValue, Rule};
use futures::{FutureExt, StreamExt};
use ros2_client::{
    parameters::raw,
    rcl_interfaces::{
        DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
        GetParameterTypesResponse, GetParametersRequest, GetParametersResponse,
        ListParametersRequest, ListParametersResponse, ListParametersResult,
        SetParametersAtomicallyResponse, SetParametersRequest, SetParametersResponse,
    },
    service::Server,
    MessageTypeName, Name, Node, ParameterValue, Publisher, QosProfile, ServiceMapping,
    ServiceTypeName,
};
use tokio::sync::oneshot;

use crate::node_params::{validate_runtime_set, Check, LiveParams};
use crate::params_bridge::{from_ros_value, to_ros_value};

/// `rcl_interfaces/msg/ParameterType` constants.
pub use raw::ParameterType as RosParameterType;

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
    node_fqn: String,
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

/// The six parameter services and the `/parameter_events` publisher of one node, created on the
/// node and then served by a task ([`ParamServer::spawn`]).
pub struct ParamServer {
    store: ParamStore,
    get: Server<GetParametersRequest, GetParametersResponse>,
    get_types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    events: Publisher<raw::ParameterEvent>,
}

/// The QoS of the service topics: reliable, keep-last 10, volatile (rclcpp's services default).
fn service_qos() -> QosProfile {
    crate::context::state_qos()
}

impl ParamServer {
    /// Creates the services `<node>/get_parameters` … on `node` (which must have been created
    /// with `start_parameter_services(false)`: see [`node_options`]) and its `/parameter_events`
    /// publisher.
    pub fn new(node: &mut Node, store: ParamStore) -> Result<Self, ros2_client::CreateError> {
        let fqn = node.fully_qualified_name();
        fn server<Req, Resp>(
            node: &mut Node,
            fqn: &str,
            service: &str,
            ty: &str,
        ) -> Result<Server<Req, Resp>, ros2_client::CreateError>
        where
            Req: ros2_client::Message + Clone + 'static,
            Resp: ros2_client::Message + 'static,
        {
            let name =
                Name::new(fqn, service).map_err(|e| ros2_client::CreateError::BadParameter {
                    reason: format!("service name {fqn}/{service}: {e:?}"),
                })?;
            node.create_server(
                ServiceMapping::Enhanced,
                &name,
                &ServiceTypeName::new("rcl_interfaces", ty),
                service_qos(),
                service_qos(),
            )
        }
        // Transient-local like ros2-client's own writer, so both volatile readers (rclcpp's
        // parameter event QoS) and transient-local ones match.
        let topic = node.create_topic(
            &Name::new("/", "parameter_events").expect("a valid name"),
            MessageTypeName::new("rcl_interfaces", "ParameterEvent"),
            &crate::context::latched_qos(),
        )?;
        Ok(Self {
            get: server(node, &fqn, "get_parameters", "GetParameters")?,
            get_types: server(node, &fqn, "get_parameter_types", "GetParameterTypes")?,
            set: server(node, &fqn, "set_parameters", "SetParameters")?,
            set_atomically: server(
                node,
                &fqn,
                "set_parameters_atomically",
                "SetParametersAtomically",
            )?,
            list: server(node, &fqn, "list_parameters", "ListParameters")?,
            describe: server(node, &fqn, "describe_parameters", "DescribeParameters")?,
            events: node.create_publisher(&topic, None)?,
            store,
        })
    }

    /// Serves requests on the current tokio runtime until the handle is stopped.
    pub fn spawn(self) -> ServingHandle {
        let (stop, stopped) = oneshot::channel();
        ServingHandle {
            stop: Some(stop),
            task: Some(tokio::spawn(self.serve(stopped))),
        }
    }

    fn publish(&self, event: Option<raw::ParameterEvent>) {
        if let Some(e) = event {
            if let Err(err) = self.events.publish(e) {
                log::warn!(
                    "{}: /parameter_events not published: {err:?}",
                    self.store.node_fqn
                );
            }
        }
    }

    async fn serve(self, stopped: oneshot::Receiver<()>) {
        let now = ros2_client::builtin_interfaces::Time::now;
        self.publish(Some(self.store.declaration_event(now())));
        let mut get = self.get.receive_request_stream();
        let mut get_types = self.get_types.receive_request_stream();
        let mut set = self.set.receive_request_stream();
        let mut set_atomically = self.set_atomically.receive_request_stream();
        let mut list = self.list.receive_request_stream();
        let mut describe = self.describe.receive_request_stream();
        let mut stopped = stopped.fuse();
        let fqn = self.store.node_fqn.as_str();
        loop {
            // Each arm answers in place: requests are rare and answers quick.
            futures::select! {
                _ = stopped => break,
                r = get.select_next_some() => respond(fqn, "get_parameters", &self.get, r, |req| {
                    GetParametersResponse { values: self.store.get(&req.names) }
                }).await,
                r = get_types.select_next_some() => respond(fqn, "get_parameter_types", &self.get_types, r, |req| {
                    GetParameterTypesResponse { values: self.store.types(&req.names) }
                }).await,
                r = set.select_next_some() => respond(fqn, "set_parameters", &self.set, r, |req| {
                    let SetOutcome { results, event, .. } = self.store.set(&req.parameter, now());
                    for (p, r) in req.parameter.iter().zip(&results) {
                        if !r.successful {
                            log::warn!("{fqn}: refused to set '{}': {}", p.name, r.reason);
                        }
                    }
                    self.publish(event);
                    SetParametersResponse { results }
                }).await,
                r = set_atomically.select_next_some() => respond(fqn, "set_parameters_atomically", &self.set_atomically, r, |req| {
                    let out = self.store.set(&req.parameter, now());
                    let result = out.combined();
                    if !result.successful {
                        log::warn!("{fqn}: refused an atomic parameter set: {}", result.reason);
                    }
                    self.publish(out.event);
                    SetParametersAtomicallyResponse { result }
                }).await,
                r = list.select_next_some() => respond(fqn, "list_parameters", &self.list, r, |req| {
                    ListParametersResponse { result: self.store.list(&req.prefixes, req.depth) }
                }).await,
                r = describe.select_next_some() => respond(fqn, "describe_parameters", &self.describe, r, |req| {
                    DescribeParametersResponse { values: self.store.describe(&req.names) }
                }).await,
            }
        }
    }
}

/// Answers one request of `service` on `server` with `answer(request)`; a request that could not
/// be read and a response that could not be sent are logged.
async fn respond<Req, Resp>(
    fqn: &str,
    service: &str,
    server: &Server<Req, Resp>,
    request: ros2_client::ReadResult<(ros2_client::RmwRequestId, Req)>,
    answer: impl FnOnce(Req) -> Resp,
) where
    Req: ros2_client::Message + 'static,
    Resp: ros2_client::Message + 'static,
{
    match request {
        Ok((id, req)) => {
            if let Err(e) = server.async_send_response(id, answer(req)).await {
                log::warn!("{fqn}: {service} response: {e:?}");
            }
        }
        Err(e) => log::warn!("{fqn}: {service} request: {e:?}"),
    }
}

/// Options for a node whose parameters [`ParamServer`] serves: rosout on, ros2-client's own
/// parameter services off (they exist only with a spinner, which fjr does not run).
pub fn node_options() -> ros2_client::NodeOptions {
    ros2_client::NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(false)
}

/// A running [`ParamServer`].
pub struct ServingHandle {
    stop: Option<oneshot::Sender<()>>,
    task: Option<tokio::task::JoinHandle<()>>,
}

impl ServingHandle {
    /// Stops serving and waits until the services' endpoints are dropped (they must go before the
    /// node and its Context; RustDDS logs errors otherwise).
    pub async fn stop(mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.task.take() {
            let _ = t.await;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fjr_core::config::{controller_config, CONTROLLER_PARAMS, PLANT_PARAMS};

    fn check(p: &ParamSet) -> Result<(), ParamError> {
        controller_config(p).map(|_| ())
    }

    fn store() -> (ParamStore, LiveParams, mpsc::Receiver<String>) {
        ParamStore::new(
            ParamSet::defaults(CONTROLLER_PARAMS),
            check,
            "/robot1/fjr_controller_node",
        )
    }

    fn param(name: &str, v: ParamValue) -> raw::Parameter {
        raw::Parameter {
            name: name.into(),
            value: raw_value(&v),
        }
    }

    fn t() -> ros2_client::builtin_interfaces::Time {
        ros2_client::builtin_interfaces::Time::ZERO
    }

    #[test]
    fn descriptors_carry_description_unit_ranges_and_read_only() {
        let spec = |n| CONTROLLER_PARAMS.iter().find(|s| s.name == n).unwrap();
        let kp = descriptor(spec("gains.k_p"));
        assert_eq!(kp.name, "gains.k_p");
        assert_eq!(kp.r#type, RosParameterType::DOUBLE_ARRAY);
        assert_eq!(kp.description, "K_p, Eq.(9). Unit: N·m.");
        assert_eq!(
            kp.additional_constraints,
            "2 values; each must be finite and > 0"
        );
        assert!(!kp.read_only);
        assert_eq!(kp.floating_point_range.len(), 1);
        let r = &kp.floating_point_range[0];
        // Exactly "> 0": the smallest positive double is in, 0 is out.
        assert!(r.from_value > 0.0 && r.from_value == f64::from_bits(1));
        assert_eq!(r.to_value, f64::MAX);
        let rate = descriptor(spec("control_rate"));
        assert!(rate.read_only);
        assert_eq!(rate.r#type, RosParameterType::DOUBLE);
        assert_eq!(
            (
                rate.floating_point_range[0].from_value,
                rate.floating_point_range[0].to_value
            ),
            (1.0, 100_000.0)
        );
        let mode = descriptor(spec("clock_mode"));
        assert_eq!(mode.r#type, RosParameterType::STRING);
        assert_eq!(
            mode.additional_constraints,
            "must be one of realtime, lockstep"
        );
        assert!(mode.floating_point_range.is_empty() && mode.integer_range.is_empty());
        let sub = descriptor(
            PLANT_PARAMS
                .iter()
                .find(|s| s.name == "integration.substeps")
                .unwrap(),
        );
        assert_eq!(sub.r#type, RosParameterType::INTEGER);
        assert_eq!(sub.integer_range[0].from_value, 1);
        assert_eq!(sub.integer_range[0].step, 1);
        assert!(sub.floating_point_range.is_empty());
    }

    #[test]
    fn list_follows_prefixes_and_depth() {
        let (s, _, _) = store();
        let all = s.list(&[], 0);
        assert_eq!(all.names.len(), CONTROLLER_PARAMS.len());
        assert!(all.prefixes.contains(&"gains".to_string()));
        let top = s.list(&[], 1);
        assert!(top.names.contains(&"law".to_string()));
        assert!(
            !top.names.iter().any(|n| n.contains('.')),
            "{:?}",
            top.names
        );
        let gains = s.list(&["gains".into()], 0);
        assert!(!gains.names.is_empty());
        assert!(gains.names.iter().all(|n| n.starts_with("gains.")));
        assert_eq!(gains.prefixes, vec!["gains".to_string()]);
        // A prefix matches whole components only.
        assert!(s.list(&["gain".into()], 0).names.is_empty());
    }

    #[test]
    fn get_types_and_describe_of_unknown_names() {
        let (s, _, _) = store();
        let names = vec!["gains.k_p".to_string(), "nope".to_string()];
        let v = s.get(&names);
        assert_eq!(v[0].double_array, vec![10.0, 10.0]);
        assert_eq!(v[1].ptype, RosParameterType::NOT_SET);
        assert_eq!(
            s.types(&names),
            vec![RosParameterType::DOUBLE_ARRAY, RosParameterType::NOT_SET]
        );
        assert!(s.describe(&names).is_empty());
        assert_eq!(s.describe(&names[..1]).len(), 1);
    }

    #[test]
    fn an_accepted_set_is_stored_reported_and_announced() {
        let (s, live, rx) = store();
        let out = s.set(
            &[
                param("gains.k_p", ParamValue::DoubleArray(vec![12.0, 11.0])),
                param("force_region.radius", ParamValue::Double(3.0)),
                // Unchanged structural value: accepted, no change (a dumped file loads back).
                param("control_rate", ParamValue::Double(1000.0)),
            ],
            t(),
        );
        assert!(
            out.results.iter().all(|r| r.successful),
            "{:?}",
            out.results
        );
        assert_eq!(live.snapshot().f64s("gains.k_p"), &[12.0, 11.0]);
        assert_eq!(live.snapshot().f64("force_region.radius"), 3.0);
        let ev = out.event.expect("an event");
        assert_eq!(ev.node, "/robot1/fjr_controller_node");
        let names: Vec<_> = ev
            .changed_parameters
            .iter()
            .map(|p| p.name.as_str())
            .collect();
        assert_eq!(names, ["gains.k_p", "force_region.radius"]);
        assert_eq!(ev.changed_parameters[1].value.double_value, 3.0);
        assert_eq!(
            ev.changed_parameters[1].value.ptype,
            RosParameterType::DOUBLE
        );
        assert_eq!(
            rx.try_iter().collect::<Vec<_>>(),
            ["gains.k_p", "force_region.radius"]
        );
        // Setting the same values again changes nothing and announces nothing.
        let again = s.set(
            &[param(
                "gains.k_p",
                ParamValue::DoubleArray(vec![12.0, 11.0]),
            )],
            t(),
        );
        assert!(again.results[0].successful && again.event.is_none());
        assert!(rx.try_recv().is_err());
    }

    #[test]
    fn one_refused_parameter_refuses_the_whole_request() {
        let (s, live, rx) = store();
        let out = s.set(
            &[
                param("gains.k_p", ParamValue::DoubleArray(vec![12.0, 12.0])),
                param("gains.k_d", ParamValue::DoubleArray(vec![2.0, -1.0])),
                param("control_rate", ParamValue::Double(500.0)),
            ],
            t(),
        );
        assert!(out.event.is_none());
        assert!(!out.results[0].successful);
        assert!(
            out.results[0].reason.contains("all or nothing")
                && out.results[0]
                    .reason
                    .contains("'gains.k_d', 'control_rate'"),
            "{}",
            out.results[0].reason
        );
        assert_eq!(
            out.results[1].reason,
            "parameter 'gains.k_d[1]' = -1.0: must be finite and > 0"
        );
        let ro = &out.results[2].reason;
        assert!(
            ro.contains("is read-only") && ro.contains("structural"),
            "{ro}"
        );
        assert_eq!(live.snapshot().f64s("gains.k_p"), &[10.0, 10.0]);
        assert!(rx.try_recv().is_err());
        assert!(!out.combined().successful);
        assert_eq!(
            out.combined().reason,
            out.results[1].reason,
            "the refusal's own reason"
        );
    }

    #[test]
    fn cross_parameter_rules_and_unsettable_values() {
        let (s, live, _) = store();
        let out = s.set(
            &[param("mode.compliance_below", ParamValue::Double(0.95))],
            t(),
        );
        assert!(!out.results[0].successful);
        assert!(
            out.results[0]
                .reason
                .contains("must be < mode.vibration_suppression_above"),
            "{}",
            out.results[0].reason
        );
        assert_eq!(live.snapshot(), ParamSet::defaults(CONTROLLER_PARAMS));
        let unknown = s.set(&[param("gains.kp", ParamValue::Double(1.0))], t());
        assert!(
            unknown.results[0]
                .reason
                .contains("unknown parameter 'gains.kp'"),
            "{}",
            unknown.results[0].reason
        );
        let unset = s.set(
            &[raw::Parameter {
                name: "gains.k_p".into(),
                value: ParameterValue::NotSet.into(),
            }],
            t(),
        );
        assert!(
            unset.results[0].reason.contains("cannot be unset"),
            "{}",
            unset.results[0].reason
        );
        let wrong = s.set(&[param("law", ParamValue::Double(1.0))], t());
        assert!(
            wrong.results[0]
                .reason
                .contains("expected string, got double"),
            "{}",
            wrong.results[0].reason
        );
    }

    #[test]
    fn the_declaration_event_lists_every_parameter() {
        let (s, _, _) = store();
        let ev = s.declaration_event(t());
        assert_eq!(ev.new_parameters.len(), CONTROLLER_PARAMS.len());
        assert!(ev.changed_parameters.is_empty());
    }
}
