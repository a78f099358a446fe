//! `fjr launch`: both nodes in one process over real DDS, plus a monitor that takes every answer of
//! the controller in process and reads the latched `fjr/controller/mode` as any ROS 2 tool does,
//! and reports them to a [`LaunchObserver`] (`fjr launch` prints it; this module prints nothing).

use fjr_controller_node::node::{Answered, ControllerNode, ControllerSummary};
use fjr_core::config::{ClockMode, ScenarioParams, SharedSettings, CONTROLLER_NODE, PLANT_NODE};
use fjr_core::controller::Mode;
use fjr_core::metrics::Metrics;
use fjr_core::model::FjrState;
use fjr_core::params::ParamError;
use fjr_core::sim::{Sample, Scenario};
use fjr_msgs::convert::mode_from_str;
use fjr_msgs::StringMsg;
use fjr_plant_node::node::{PlantNode, PlantSummary};
use fjr_ros::catalogue;
use fjr_ros::context::{
    create_mw_context_on, create_node_context, ContextError, ToolNode, ToolNodeError,
};
use fjr_ros::mw::Middleware;
use fjr_ros::mw::Subscription;
use fjr_ros::names::{NameError, NodeIdentity};
use fjr_ros::ros_args::RosArgs;
use fjr_ros::topics::TopicError;
use std::error::Error;
use std::path::PathBuf;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};
use tokio::sync::watch;
use tokio::task::JoinHandle;

/// Why a launch failed.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// The parameters do not make a valid scenario (a bad argument: `fjr launch` exits 2).
    #[error(transparent)]
    Params(#[from] ParamError),
    /// A node's name or namespace breaks the ROS 2 rules (a bad argument too).
    #[error(transparent)]
    Name(#[from] NameError),
    /// The monitor's context or node.
    #[error("the monitor node")]
    Monitor(#[source] ToolNodeError),
    /// SROS2: a node's secured participant (its enclave's files).
    #[error("the {node} node's participant")]
    Context {
        /// Which node.
        node: &'static str,
        /// Cause.
        source: ContextError,
    },
    /// The monitor's subscriptions.
    #[error("the monitor's subscriptions")]
    MonitorTopic(#[source] TopicError),
    /// A node could not be created or stopped with an error.
    #[error("the {node} node")]
    Node {
        /// Which node.
        node: &'static str,
        /// Cause (the node crates report `anyhow` errors, with their context).
        source: Box<dyn Error + Send + Sync>,
    },
    /// A node's task panicked or was cancelled.
    #[error("the {node} task")]
    Task {
        /// Which node.
        node: &'static str,
        /// Cause.
        source: tokio::task::JoinError,
    },
}

impl LaunchError {
    /// Whether this is a bad argument or parameter, found before anything ran.
    pub fn is_bad_config(&self) -> bool {
        match self {
            Self::Params(_) | Self::Name(_) => true,
            // The domain id, the SROS2 files.
            Self::Monitor(ToolNodeError::Context(e)) | Self::Context { source: e, .. } => {
                e.is_bad_config()
            }
            _ => false,
        }
    }

    fn node(node: &'static str) -> impl FnOnce(anyhow::Error) -> Self {
        move |e| Self::Node {
            node,
            source: e.into(),
        }
    }

    fn task(node: &'static str) -> impl FnOnce(tokio::task::JoinError) -> Self {
        move |source| Self::Task { node, source }
    }
}

/// What a launch tells while it runs: `fjr launch` prints it (the status line, the modes, the
/// summary); the default methods ignore it.
pub trait LaunchObserver {
    /// The monitor's loop went round once (a message arrived or 50 ms passed); `latest` is the
    /// newest state so far.
    fn tick(&mut self, _latest: Option<&Sample>) {}
    /// A mode arrived on `fjr/controller/mode`, at scenario time `t` (that of the latest state).
    fn mode(&mut self, _t: f64, _mode: Mode) {}
    /// The run is over and both nodes have stopped; `result` is what [`launch_observed`] returns.
    fn finished(&mut self, _result: &LaunchResult) {}
}

/// The observer that ignores everything (what [`launch`] uses).
impl LaunchObserver for () {}

/// What to launch.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// Params files, in order.
    pub params_files: Vec<PathBuf>,
    /// `-p` overrides for the plant (name, raw value).
    pub plant_overrides: Vec<(String, String)>,
    /// `-p` overrides for the controller.
    pub controller_overrides: Vec<(String, String)>,
    /// Force `clock_mode` to lockstep.
    pub lockstep: bool,
    /// Scenario duration \[s\].
    pub duration: f64,
    /// Namespace of both nodes.
    pub namespace: String,
    /// DDS domain (None: `ROS_DOMAIN_ID`).
    pub domain: Option<u16>,
    /// The control stream (states, commands) also straight from node to node in this process
    /// ([`fjr_ros::intra`], as rclcpp's `use_intra_process_comms`); every topic stays on DDS.
    /// Unsecured only (secured, each node has a participant of its own and stays on DDS).
    pub intra_process: bool,
}

/// The SROS2 enclaves of a secured `fjr launch` (`ROS_SECURITY_ENABLE=true`): the plant, the
/// controller and the monitor each get a participant of their own, in these enclaves (the launch
/// files' enclaves, and the read-only observer of config/security/fjr.policy.xml);
/// `ROS_SECURITY_ENCLAVE_OVERRIDE` puts all three in one. Unsecured, the three nodes share one
/// participant, as before. Why: RustDDS 0.15.1 with security delivers nothing between a writer and
/// a reader of the same participant (measured, docs/SECURITY.md).
pub const PLANT_ENCLAVE: &str = "/fjr/fjr_plant_node";
/// The controller's enclave (see [`PLANT_ENCLAVE`]).
pub const CONTROLLER_ENCLAVE: &str = "/fjr/fjr_controller_node";
/// The monitor's enclave (see [`PLANT_ENCLAVE`]).
pub const MONITOR_ENCLAVE: &str = "/fjr/observer";

impl Default for LaunchOptions {
    fn default() -> Self {
        Self {
            params_files: vec![PathBuf::from("config/paper.yaml")],
            plant_overrides: Vec::new(),
            controller_overrides: Vec::new(),
            lockstep: false,
            duration: 12.0,
            namespace: "/".into(),
            domain: None,
            intra_process: true,
        }
    }
}

/// What a launch observed.
#[derive(Debug, Clone)]
pub struct LaunchResult {
    /// Every answer of the controller (its state and output), in stamp order, with t = scenario
    /// time.
    pub samples: Vec<Sample>,
    /// Mode transitions of the observed states (exact scenario times).
    pub transitions: Vec<(f64, Mode)>,
    /// The modes published on `fjr/controller/mode`, in order of arrival.
    pub mode_topic: Vec<Mode>,
    /// Metrics of the observed run.
    pub metrics: Metrics,
    /// The plant's report.
    pub plant: PlantSummary,
    /// The controller's report.
    pub controller: ControllerSummary,
    /// The scenario (configuration) that ran.
    pub scenario: Scenario,
}

fn identity(name: &str, ns: &str) -> Result<NodeIdentity, NameError> {
    NodeIdentity::from_args(&RosArgs::default(), name, ns)
}

/// The override that `--lockstep` adds to both nodes' `-p` overrides (after them: it wins).
pub fn lockstep_override() -> (String, String) {
    (
        SharedSettings::clock_mode.name.to_string(),
        ClockMode::Lockstep.as_str().to_string(),
    )
}

/// Resolves both nodes' parameters as the launch will run them
/// ([`ScenarioParams::from_files`], with [`lockstep_override`] if `opts.lockstep`).
pub fn resolve(opts: &LaunchOptions) -> Result<ScenarioParams, ParamError> {
    let (mut plant, mut ctrl) = (
        opts.plant_overrides.clone(),
        opts.controller_overrides.clone(),
    );
    if opts.lockstep {
        plant.push(lockstep_override());
        ctrl.push(lockstep_override());
    }
    ScenarioParams::from_files(&opts.params_files, &plant, &ctrl, &opts.namespace)
}

/// Runs both nodes until the scenario time reaches `opts.duration` or `stop` turns true
/// ([`launch_observed`] with no observer).
pub async fn launch(
    opts: &LaunchOptions,
    params: ScenarioParams,
    stop: watch::Receiver<bool>,
) -> Result<LaunchResult, LaunchError> {
    launch_observed(opts, params, stop, &mut ()).await
}

/// Runs both nodes until the scenario time reaches `opts.duration` or `stop` turns true, telling
/// `observer` what the monitor sees.
pub async fn launch_observed(
    opts: &LaunchOptions,
    params: ScenarioParams,
    mut stop: watch::Receiver<bool>,
    observer: &mut dyn LaunchObserver,
) -> Result<LaunchResult, LaunchError> {
    let scenario = Scenario::from_params(&params, opts.duration)?;
    let shared = params.plant_settings()?.shared;
    let lockstep = shared.clock_mode == ClockMode::Lockstep;
    // One process: the smaller of the two nodes' requests, held for the run.
    let latency = [
        shared.realtime_cpu_dma_latency,
        params
            .controller_settings()?
            .shared
            .realtime_cpu_dma_latency,
    ]
    .into_iter()
    .filter(|&us| us >= 0)
    .min()
    .unwrap_or(-1);
    let _cpu_latency = fjr_ros::realtime::hold_cpu_latency(latency, "fjr launch");

    // The monitor first, so it is listening before anything is said.
    let secured = fjr_ros::security::SecurityEnv::from_env().enable;
    let monitor = Monitor::new(
        opts.domain,
        &opts.namespace,
        secured.then_some(MONITOR_ENCLAVE),
    )?;
    // DDS unsecured: one participant for the three nodes. Secured: one each (see PLANT_ENCLAVE).
    // Zenoh: a session each, as separate processes have, so the control stream goes from peer to
    // peer over the loopback (nodes of one session would hand samples over inside it).
    let middleware = monitor.tool.context.middleware();
    let node_context = |node: &'static str, enclave: &str| -> Result<_, LaunchError> {
        match middleware {
            Middleware::Dds if secured => create_node_context(opts.domain, Some(enclave), node)
                .map(|(c, _)| c.into())
                .map_err(|source| LaunchError::Context { node, source }),
            Middleware::Dds => Ok(monitor.tool.context.clone()),
            Middleware::Zenoh => create_mw_context_on(middleware, opts.domain, None, node)
                .map(|(c, _)| c)
                .map_err(|source| LaunchError::Context { node, source }),
        }
    };
    let ctrl_ctx = node_context(CONTROLLER_NODE, CONTROLLER_ENCLAVE)?;
    let plant_ctx = node_context(PLANT_NODE, PLANT_ENCLAVE)?;
    let (stop_tx, stop_rx) = watch::channel(false);
    let mut controller = ControllerNode::new(
        &ctrl_ctx,
        identity(CONTROLLER_NODE, &opts.namespace)?,
        params.controller.clone(),
    )
    .map_err(LaunchError::node(CONTROLLER_NODE))?;
    // Every answer in process (see Monitor); the mode reader exists before the controller's
    // writer, in the same participant: they match as the writer is created. (ros2-client's
    // `wait_for_publisher` would need a spinner, which fjr does not run; see
    // fjr_ros::param_server.)
    let answers = controller.answers();
    let mut plant = PlantNode::new(
        &plant_ctx,
        identity(PLANT_NODE, &opts.namespace)?,
        params.plant.clone(),
    )
    .map_err(LaunchError::node(PLANT_NODE))?;
    if opts.intra_process && !secured {
        if let (Some(commands), Some(states)) = (plant.intra_commands(), controller.intra_states())
        {
            let (plant_id, controller_id) = (
                plant.state_publisher_id(),
                controller.command_publisher_id(),
            );
            plant.connect_intra(states, controller_id);
            controller.connect_intra(commands, plant_id);
        }
    }
    let ctrl_task = tokio::spawn(controller.run(stop_rx.clone()));
    let plant_task = tokio::spawn(plant.run(stop_rx.clone(), Some(opts.duration)));

    let mut collector = Collector::new(&scenario, lockstep);
    // Half the controller's `state_timeout`: the answers to the plant's last states are in by
    // then, and the controller stops before it could take the plant's normal end for a silence.
    let controller_grace =
        Duration::from_secs_f64(params.controller_settings()?.state_timeout / 2.0);
    let plant = monitor
        .run(
            &mut collector,
            &answers,
            observer,
            plant_task,
            (&mut stop, &stop_tx),
            controller_grace,
        )
        .await?;
    let _ = stop_tx.send(true);
    let controller = ctrl_task
        .await
        .map_err(LaunchError::task(CONTROLLER_NODE))?
        .map_err(LaunchError::node(CONTROLLER_NODE))?;
    let (samples, modes) = collector.finish();
    let metrics = scenario.metrics(&samples, None);
    drop(monitor);
    let transitions = fjr_core::sim::transitions(&samples);
    let result = LaunchResult {
        samples,
        transitions,
        mode_topic: modes,
        metrics,
        plant,
        controller,
        scenario,
    };
    observer.finished(&result);
    Ok(result)
}

/// The monitor: every answer of the controller, taken in process ([`ControllerNode::answers`]),
/// and the latched mode topic as any ROS 2 tool sees it. The answers used to come over DDS
/// (`fjr/controller/state`, a reader in the nodes' participant): its event-loop thread then
/// delivered every state a second time, on the round trip's path, and the monitor parsed each
/// one; and `user_topics.rate` may now leave only some of them on the topic.
struct Monitor {
    mode_sub: Subscription<StringMsg>,
    // Dropped after its subscriptions (fields drop in declaration order).
    tool: ToolNode,
}

impl Monitor {
    /// Creates the context, the monitor node in it and its subscription to
    /// `fjr/controller/mode`.
    fn new(
        domain: Option<u16>,
        namespace: &str,
        enclave: Option<&str>,
    ) -> Result<Self, LaunchError> {
        let id = identity("fjr_launch_monitor", namespace)?;
        let mut tool =
            ToolNode::new_in_enclave(domain, &id, enclave).map_err(LaunchError::Monitor)?;
        let mode_sub = catalogue::CONTROLLER_MODE
            .subscription(&mut tool.node, &id)
            .map_err(LaunchError::MonitorTopic)?;
        Ok(Self { mode_sub, tool })
    }

    /// Collects what the nodes publish into `c` (reporting to `observer`) until the plant has
    /// stopped and the answers still in flight are in; passes `stop` on to the nodes (`stop_tx`),
    /// and stops them itself `controller_grace` after the plant's own end (the controller would
    /// otherwise run on without states). Returns the plant's report.
    async fn run(
        &self,
        c: &mut Collector,
        answers: &Receiver<Answered>,
        observer: &mut dyn LaunchObserver,
        plant_task: JoinHandle<anyhow::Result<PlantSummary>>,
        (stop, stop_tx): (&mut watch::Receiver<bool>, &watch::Sender<bool>),
        controller_grace: Duration,
    ) -> Result<PlantSummary, LaunchError> {
        tokio::pin!(plant_task);
        let mut plant_result = None;
        // After the plant stops: collect the answers still in flight until the run is complete or
        // nothing has arrived for `drain_idle` (a fixed deadline would cut the tail on a loaded
        // machine).
        let mut last_rx = Instant::now();
        let drain_idle = Duration::from_millis(if c.lockstep { 500 } else { 200 });
        let mut stop_controller_at: Option<Instant> = None;
        loop {
            let tick = Duration::from_millis(50);
            let timeout = tokio::time::sleep(stop_controller_at.map_or(tick, |at| {
                at.saturating_duration_since(Instant::now()).min(tick)
            }));
            tokio::select! {
                r = self.mode_sub.async_take() => {
                    if let Ok((s, _)) = r {
                        // The answers so far first: the mode's time is the latest state's.
                        if c.drain(answers) {
                            last_rx = Instant::now();
                        }
                        if let Some((t, m)) = c.mode(&s.data) {
                            observer.mode(t, m);
                        }
                    }
                }
                r = &mut plant_task, if plant_result.is_none() => {
                    let plant = r
                        .map_err(LaunchError::task(PLANT_NODE))?
                        .map_err(LaunchError::node(PLANT_NODE))?;
                    plant_result = Some(plant);
                    last_rx = Instant::now();
                    stop_controller_at = Some(last_rx + controller_grace);
                }
                _ = stop.changed() => {
                    if *stop.borrow() { let _ = stop_tx.send(true); }
                }
                _ = timeout => {}
            }
            // The answers since the last look, every tick: nothing wakes per answer.
            if c.drain(answers) {
                last_rx = Instant::now();
            }
            observer.tick(c.latest());
            if stop_controller_at.is_some_and(|at| Instant::now() >= at) {
                let _ = stop_tx.send(true);
                stop_controller_at = None;
            }
            let done = |_: &mut PlantSummary| {
                c.complete() || last_rx.elapsed() >= drain_idle || *stop.borrow()
            };
            if let Some(plant) = plant_result.take_if(done) {
                return Ok(plant);
            }
        }
    }
}

/// The states and modes the monitor received, with scenario times.
struct Collector {
    lockstep: bool,
    /// Control period \[s\].
    dt: f64,
    /// The last period of the scenario.
    last_k: f64,
    /// Stamp of the first state (realtime: scenario time 0).
    t0: Option<f64>,
    samples: Vec<Sample>,
    modes: Vec<Mode>,
}

impl Collector {
    fn new(scenario: &Scenario, lockstep: bool) -> Self {
        Self {
            lockstep,
            dt: scenario.controller.dt,
            last_k: scenario.steps() as f64,
            t0: None,
            samples: Vec::with_capacity(scenario.steps() + 1),
            modes: Vec::new(),
        }
    }

    /// Records every answer waiting in `answers`; true if there was one.
    fn drain(&mut self, answers: &Receiver<Answered>) -> bool {
        let mut any = false;
        while let Ok(a) = answers.try_recv() {
            self.answer(&a);
            any = true;
        }
        any
    }

    /// Records an answer of the controller.
    fn answer(&mut self, a: &Answered) {
        // Seconds, as `fjr/controller/state` carries them.
        let stamp = a.stamp.as_secs_f64();
        let (m, out) = (a.measurement, a.output);
        let t0 = *self.t0.get_or_insert(stamp);
        // Scenario time: exact k·dt in lockstep (stamps are sim time), the stamp offset from the
        // first answered state in realtime.
        let t = if self.lockstep {
            (stamp / self.dt).round() * self.dt
        } else {
            stamp - t0
        };
        let state = FjrState {
            q: m.q,
            dq: m.dq,
            theta: m.theta,
            dtheta: m.dtheta,
        };
        self.samples.push(Sample {
            t,
            state,
            f_e: m.f_e,
            out,
        });
    }

    /// Records a `fjr/controller/mode` message: the mode and the scenario time of the latest
    /// state, or None if it names no mode.
    fn mode(&mut self, data: &str) -> Option<(f64, Mode)> {
        let m = mode_from_str(data)?;
        let t = self.latest().map_or(0.0, |s| s.t);
        self.modes.push(m);
        Some((t, m))
    }

    /// The latest state received.
    fn latest(&self) -> Option<&Sample> {
        self.samples.last()
    }

    /// Whether the last period's state is in (lockstep only: realtime has no exact last period).
    fn complete(&self) -> bool {
        self.lockstep
            && self
                .latest()
                .is_some_and(|s| (s.t / self.dt).round() >= self.last_k)
    }

    /// The states in time order, one per time, and the modes in order of arrival.
    fn finish(mut self) -> (Vec<Sample>, Vec<Mode>) {
        self.samples.sort_by(|a, b| a.t.total_cmp(&b.t));
        self.samples.dedup_by(|a, b| a.t == b.t);
        (self.samples, self.modes)
    }
}
