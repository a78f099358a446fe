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

use futures::FutureExt;
use ros2_client::dds::{Publisher, Server, ServiceMapping};
use ros2_client::{
    parameters::raw,
    rcl_interfaces::{
        DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
        GetParameterTypesResponse, GetParametersRequest, GetParametersResponse,
        ListParametersRequest, ListParametersResponse, SetParametersAtomicallyResponse,
        SetParametersRequest, SetParametersResponse,
    },
    MessageTypeName, Name, QosProfile, ServiceTypeName,
};
use tokio::sync::oneshot;

mod store;
pub use store::{descriptor, raw_value, ros_type, ParamStore, SetOutcome};

/// `rcl_interfaces/msg/ParameterType` constants.
pub use raw::ParameterType as RosParameterType;

/// One parameter service on either middleware (six per node, made once: sizes do not matter).
#[allow(clippy::large_enum_variant)]
enum Srv<Req: ros2_client::Message, Resp: ros2_client::Message> {
    Dds(Server<Req, Resp>),
    Zenoh(ros2_client::zenoh::Server<Req, Resp>),
}

impl<Req, Resp> Srv<Req, Resp>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    /// The next request.
    async fn next(&self) -> Result<(ros2_client::RmwRequestId, Req), String> {
        match self {
            Srv::Dds(s) => s
                .async_receive_request()
                .await
                .map_err(|e| format!("{e:?}")),
            Srv::Zenoh(s) => s
                .async_receive_request()
                .await
                .map_err(|e| format!("{e:?}")),
        }
    }

    /// Answers request `id`.
    async fn reply(&self, id: ros2_client::RmwRequestId, r: Resp) -> Result<(), String> {
        match self {
            Srv::Dds(s) => s
                .async_send_response(id, r)
                .await
                .map_err(|e| format!("{e:?}")),
            Srv::Zenoh(s) => s.send_response(id, r).map_err(|e| format!("{e:?}")),
        }
    }
}

/// `/parameter_events` on either middleware.
enum Events {
    Dds(Publisher<raw::ParameterEvent>),
    Zenoh(ros2_client::zenoh::Publisher<raw::ParameterEvent>),
}

/// The six parameter services and the `/parameter_events` publisher of one node, created on the
/// node and then served by a task ([`ParamServer::spawn`]). Over DDS with ros2-client's DDS
/// services (`ServiceMapping::Enhanced`, as rmw_fastrtps), over Zenoh with its queryables
/// (rmw_zenoh's service keys, with the `rcl_interfaces` type hashes ros2-client knows).
pub struct ParamServer {
    store: ParamStore,
    get: Srv<GetParametersRequest, GetParametersResponse>,
    get_types: Srv<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Srv<SetParametersRequest, SetParametersResponse>,
    set_atomically: Srv<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Srv<ListParametersRequest, ListParametersResponse>,
    describe: Srv<DescribeParametersRequest, DescribeParametersResponse>,
    events: Events,
}

/// The QoS of the service topics: reliable, keep-last 10, volatile (rclcpp's services default).
fn service_qos() -> QosProfile {
    crate::context::state_qos()
}

fn service_name(fqn: &str, service: &str) -> Result<Name, ros2_client::CreateError> {
    Name::new(fqn, service).map_err(|e| ros2_client::CreateError::BadParameter {
        reason: format!("service name {fqn}/{service}: {e:?}"),
    })
}

impl ParamServer {
    /// Creates the services `<node>/get_parameters` … on `node` (which must have been created
    /// with `start_parameter_services(false)`: see [`node_options`]) and its `/parameter_events`
    /// publisher.
    pub fn new(
        node: &mut crate::mw::Node,
        store: ParamStore,
    ) -> Result<Self, ros2_client::CreateError> {
        let fqn = store.node_fqn.clone();
        fn server<Req, Resp>(
            node: &mut crate::mw::Node,
            fqn: &str,
            service: &str,
            ty: &str,
        ) -> Result<Srv<Req, Resp>, ros2_client::CreateError>
        where
            Req: ros2_client::Message + Clone + 'static,
            Resp: ros2_client::Message + 'static,
        {
            let name = service_name(fqn, service)?;
            let ty = ServiceTypeName::new("rcl_interfaces", ty);
            Ok(match node {
                crate::mw::Node::Dds(n) => Srv::Dds(n.create_server(
                    ServiceMapping::Enhanced,
                    &name,
                    &ty,
                    service_qos(),
                    service_qos(),
                )?),
                crate::mw::Node::Zenoh(z) => Srv::Zenoh(z.inner().create_server(&name, &ty)?),
            })
        }
        // Transient-local like ros2-client's own writer, so both volatile readers (rclcpp's
        // parameter event QoS) and transient-local ones match.
        let events_name = Name::new("/", "parameter_events").expect("a valid name");
        let events_type = MessageTypeName::new("rcl_interfaces", "ParameterEvent");
        let events = match node {
            crate::mw::Node::Dds(n) => {
                let topic =
                    n.create_topic(&events_name, events_type, &crate::context::latched_qos())?;
                Events::Dds(n.create_publisher(&topic, None)?)
            }
            crate::mw::Node::Zenoh(z) => {
                let n = z.inner();
                let topic =
                    n.create_topic(&events_name, events_type, &crate::context::latched_qos());
                Events::Zenoh(n.create_publisher(&topic, None)?)
            }
        };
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
            events,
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
            let r = match &self.events {
                Events::Dds(p) => p.publish(e).map_err(|err| format!("{err:?}")),
                Events::Zenoh(p) => p.publish(e).map_err(|err| format!("{err:?}")),
            };
            if let Err(err) = r {
                log::warn!(
                    "{}: /parameter_events not published: {err}",
                    self.store.node_fqn
                );
            }
        }
    }

    async fn serve(self, stopped: oneshot::Receiver<()>) {
        let now = ros2_client::builtin_interfaces::Time::now;
        self.publish(Some(self.store.declaration_event(now())));
        let mut stopped = stopped.fuse();
        let fqn = self.store.node_fqn.as_str();
        loop {
            // Each arm answers in place: requests are rare and answers quick. The other arms'
            // waits are dropped and made again (a wait that is dropped has taken nothing).
            futures::select! {
                _ = stopped => break,
                r = self.get.next().fuse() => respond(fqn, "get_parameters", &self.get, r, |req| {
                    GetParametersResponse { values: self.store.get(&req.names) }
                }).await,
                r = self.get_types.next().fuse() => respond(fqn, "get_parameter_types", &self.get_types, r, |req| {
                    GetParameterTypesResponse { values: self.store.types(&req.names) }
                }).await,
                r = self.set.next().fuse() => respond(fqn, "set_parameters", &self.set, r, |req| {
                    let SetOutcome { results, event, .. } = self.store.set(&req.parameter, now());
                    for (p, r) in req.parameter.iter().zip(&results) {
                        if !r.successful {
                            log::warn!("{fqn}: refused to set '{}': {}", p.name, r.reason);
                        }
                    }
                    self.publish(event);
                    SetParametersResponse { results }
                }).await,
                r = self.set_atomically.next().fuse() => respond(fqn, "set_parameters_atomically", &self.set_atomically, r, |req| {
                    let out = self.store.set(&req.parameter, now());
                    let result = out.combined();
                    if !result.successful {
                        log::warn!("{fqn}: refused an atomic parameter set: {}", result.reason);
                    }
                    self.publish(out.event);
                    SetParametersAtomicallyResponse { result }
                }).await,
                r = self.list.next().fuse() => respond(fqn, "list_parameters", &self.list, r, |req| {
                    ListParametersResponse { result: self.store.list(&req.prefixes, req.depth) }
                }).await,
                r = self.describe.next().fuse() => respond(fqn, "describe_parameters", &self.describe, r, |req| {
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
    server: &Srv<Req, Resp>,
    request: Result<(ros2_client::RmwRequestId, Req), String>,
    answer: impl FnOnce(Req) -> Resp,
) where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    match request {
        Ok((id, req)) => {
            if let Err(e) = server.reply(id, answer(req)).await {
                log::warn!("{fqn}: {service} response: {e}");
            }
        }
        Err(e) => log::warn!("{fqn}: {service} request: {e}"),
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
mod tests;
