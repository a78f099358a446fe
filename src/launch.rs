//! `fjr launch`: both nodes in one process over real DDS, plus a monitor node that watches what any
//! ROS 2 tool would see (`fjr/controller/state`, `fjr/controller/mode`) and reports.

use crate::output::report;
use anyhow::{Context as _, Result};
use fjr_controller_node::node::{ControllerNode, ControllerSummary};
use fjr_core::config::{ClockMode, ScenarioParams, SharedSettings, CONTROLLER_NODE, PLANT_NODE};
use fjr_core::controller::Mode;
use fjr_core::metrics::Metrics;
use fjr_core::model::FjrState;
use fjr_core::params::ParamSources;
use fjr_core::sim::{Sample, Scenario};
use fjr_msgs::convert::{mode_from_str, parse_controller_state};
use fjr_msgs::{Float64MultiArray, StringMsg};
use fjr_plant_node::node::{PlantNode, PlantSummary};
use fjr_ros::catalogue;
use fjr_ros::names::NodeIdentity;
use fjr_ros::ros_args::RosArgs;
use ros2_client::qos::History;
use ros2_client::Subscription;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tokio::sync::watch;
use tokio::task::JoinHandle;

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
    /// Print the live status line and transitions.
    pub verbose: bool,
}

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
            verbose: false,
        }
    }
}

/// What a launch observed.
#[derive(Debug, Clone)]
pub struct LaunchResult {
    /// Every controller state the monitor received, in stamp order, with t = scenario time.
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

fn identity(name: &str, ns: &str) -> Result<NodeIdentity> {
    Ok(NodeIdentity::from_args(&RosArgs::default(), name, ns)?)
}

/// Resolves both nodes' parameters as the launch will run them.
pub fn resolve(opts: &LaunchOptions) -> Result<ScenarioParams, String> {
    let files = ParamSources::from_files(&opts.params_files).map_err(|e| e.to_string())?;
    let mut plant = files.clone();
    let mut ctrl = files;
    plant.overrides = opts.plant_overrides.clone();
    ctrl.overrides = opts.controller_overrides.clone();
    if opts.lockstep {
        let lockstep = (
            SharedSettings::clock_mode.name.to_string(),
            ClockMode::Lockstep.as_str().to_string(),
        );
        plant.overrides.push(lockstep.clone());
        ctrl.overrides.push(lockstep);
    }
    ScenarioParams::resolve_each(&plant, &ctrl, &opts.namespace).map_err(|e| e.to_string())
}

/// History depth of the monitor's state subscription (about 0.15 s of lockstep states).
const MONITOR_DEPTH: usize = 1000;

/// Runs both nodes until the scenario time reaches `opts.duration` or `stop` turns true.
pub async fn launch(
    opts: &LaunchOptions,
    params: ScenarioParams,
    mut stop: watch::Receiver<bool>,
) -> Result<LaunchResult> {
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
    let ctx = match opts.domain {
        Some(d) => fjr_ros::context::create_context_in_domain(d)?,
        None => fjr_ros::context::create_context()?,
    };

    // The monitor first, so it is listening before anything is said.
    let monitor = Monitor::new(&ctx, &opts.namespace)?;
    let (stop_tx, stop_rx) = watch::channel(false);
    let controller = ControllerNode::new(
        &ctx,
        identity(CONTROLLER_NODE, &opts.namespace)?,
        params.controller.clone(),
    )?;
    // The monitor's readers exist before the controller's writers, in the same participant: they
    // match as the writers are created. (ros2-client's `wait_for_publisher` would need a spinner,
    // which fjr does not run; see fjr_ros::param_server.)
    let ctrl_task = tokio::spawn(controller.run(stop_rx.clone()));
    let plant = PlantNode::new(
        &ctx,
        identity(PLANT_NODE, &opts.namespace)?,
        params.plant.clone(),
    )?;
    let plant_task = tokio::spawn(plant.run(stop_rx.clone(), Some(opts.duration)));

    let mut collector = Collector::new(&scenario, lockstep);
    let mut console = opts.verbose.then(Console::new);
    let plant = monitor
        .run(
            &mut collector,
            console.as_mut(),
            plant_task,
            &mut stop,
            &stop_tx,
        )
        .await?;
    let _ = stop_tx.send(true);
    let controller = ctrl_task.await.context("controller task")??;
    if let Some(c) = &console {
        c.finish();
    }
    let (samples, modes) = collector.finish();
    let metrics = scenario.metrics(&samples, None);
    drop(monitor);
    let transitions = fjr_core::sim::transitions(&samples);
    Ok(LaunchResult {
        samples,
        transitions,
        mode_topic: modes,
        metrics,
        plant,
        controller,
        scenario,
    })
}

/// The monitor node: what any ROS 2 tool would see of the run.
struct Monitor {
    state_sub: Subscription<Float64MultiArray>,
    mode_sub: Subscription<StringMsg>,
    // Dropped after its subscriptions (fields drop in declaration order).
    _node: ros2_client::Node,
}

impl Monitor {
    /// Creates the monitor node and its subscriptions to `fjr/controller/{state,mode}`.
    fn new(ctx: &ros2_client::Context, namespace: &str) -> Result<Self> {
        let id = identity("fjr_launch_monitor", namespace)?;
        let mut node = ctx.new_node(
            id.node_name()?,
            ros2_client::NodeOptions::new().enable_rosout(false),
        )?;
        // A deep reader history: in lockstep the loop can outrun the monitor for a while (a loaded
        // machine), and keep-last 10 would then drop states the summary needs.
        let state_qos = catalogue::CONTROLLER_STATE
            .subscription_qos()
            .history(History::KeepLast {
                depth: MONITOR_DEPTH,
            });
        let state_sub =
            catalogue::CONTROLLER_STATE.subscription_with(&mut node, &id, &state_qos)?;
        let mode_sub = catalogue::CONTROLLER_MODE.subscription(&mut node, &id)?;
        Ok(Self {
            state_sub,
            mode_sub,
            _node: node,
        })
    }

    /// Collects what the nodes publish into `c` (reporting to `console`) until the plant has
    /// stopped and the answers still in flight are in; passes `stop` on to the nodes (`stop_tx`).
    /// Returns the plant's report.
    async fn run(
        &self,
        c: &mut Collector,
        mut console: Option<&mut Console>,
        plant_task: JoinHandle<Result<PlantSummary>>,
        stop: &mut watch::Receiver<bool>,
        stop_tx: &watch::Sender<bool>,
    ) -> Result<PlantSummary> {
        tokio::pin!(plant_task);
        let mut plant_result = None;
        // After the plant stops: collect the answers still in flight until the run is complete or
        // nothing has arrived for `drain_idle` (a fixed deadline would cut the tail on a loaded
        // machine).
        let mut last_rx = Instant::now();
        let drain_idle = Duration::from_millis(if c.lockstep { 500 } else { 200 });
        loop {
            let timeout = tokio::time::sleep(Duration::from_millis(50));
            tokio::select! {
                r = self.state_sub.async_take() => {
                    if let Ok((a, _)) = r {
                        if c.state(&a) {
                            last_rx = Instant::now();
                        }
                    }
                }
                r = self.mode_sub.async_take() => {
                    if let Ok((s, _)) = r {
                        if let Some((t, m)) = c.mode(&s.data) {
                            if let Some(console) = console.as_deref_mut() {
                                console.mode(t, m);
                            }
                        }
                    }
                }
                r = &mut plant_task, if plant_result.is_none() => {
                    plant_result = Some(r.context("plant task")??);
                    last_rx = Instant::now();
                }
                _ = stop.changed() => {
                    if *stop.borrow() { let _ = stop_tx.send(true); }
                }
                _ = timeout => {}
            }
            if let Some(console) = console.as_deref_mut() {
                console.tick(c.latest());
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

    /// Records a `fjr/controller/state` message; false if it is not a controller state.
    fn state(&mut self, a: &Float64MultiArray) -> bool {
        let Some((stamp, m, out)) = parse_controller_state(a) else {
            return false;
        };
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
        true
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

/// The live output of a verbose launch on stderr: a status line twice a second, mode changes as
/// they arrive (the text is [`report`]'s).
struct Console {
    last_print: Instant,
}

impl Console {
    const PERIOD: Duration = Duration::from_millis(500);

    fn new() -> Self {
        Self {
            last_print: Instant::now(),
        }
    }

    /// A mode arrived on `fjr/controller/mode` at scenario time `t`.
    fn mode(&self, t: f64, m: Mode) {
        eprintln!("{}", report::live_mode(t, m));
    }

    /// Redraws the status line with `latest` if the last redraw is `PERIOD` ago.
    fn tick(&mut self, latest: Option<&Sample>) {
        if self.last_print.elapsed() >= Self::PERIOD {
            if let Some(s) = latest {
                eprint!("{}", report::live_status(s));
                let _ = std::io::stderr().flush();
            }
            self.last_print = Instant::now();
        }
    }

    /// Ends the status line.
    fn finish(&self) {
        eprintln!();
    }
}
