//! `fjr launch`: both nodes in one process over real DDS, plus a monitor node that watches what any
//! ROS 2 tool would see (`fjr/controller/state`, `fjr/controller/mode`) and reports.

use anyhow::{anyhow, Context as _, Result};
use fjr_controller_node::node::{ControllerNode, ControllerSummary};
use fjr_core::config::{ScenarioParams, CONTROLLER_NODE, PLANT_NODE};
use fjr_core::controller::Mode;
use fjr_core::metrics::Metrics;
use fjr_core::params::ParamSources;
use fjr_core::sim::{Sample, Scenario};
use fjr_msgs::convert::{mode_from_str, parse_controller_state};
use fjr_msgs::{Float64MultiArray, StringMsg};
use fjr_plant_node::node::{PlantNode, PlantSummary};
use fjr_ros::context::{latched_qos, state_qos};
use fjr_ros::names::NodeIdentity;
use fjr_ros::ros_args::RosArgs;
use fjr_ros::topics;
use ros2_client::qos::History;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tokio::sync::watch;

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
        plant
            .overrides
            .push(("clock_mode".into(), "lockstep".into()));
        ctrl.overrides
            .push(("clock_mode".into(), "lockstep".into()));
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
    let scenario = Scenario::from_params(&params, opts.duration).map_err(|e| anyhow!("{e}"))?;
    let lockstep = params.plant.str("clock_mode") == "lockstep";
    let ctx = match opts.domain {
        Some(d) => fjr_ros::context::create_context_in_domain(d)?,
        None => fjr_ros::context::create_context()?,
    };

    // The monitor first, so it is listening before anything is said.
    let mon_id = identity("fjr_launch_monitor", &opts.namespace)?;
    let mut mon = ctx.new_node(
        mon_id.node_name()?,
        ros2_client::NodeOptions::new().enable_rosout(false),
    )?;
    // A deep reader history: in lockstep the loop can outrun the monitor for a while (a loaded
    // machine), and keep-last 10 would then drop states the summary needs.
    let state_sub = topics::subscription::<Float64MultiArray>(
        &mut mon,
        &mon_id,
        "fjr/controller/state",
        &state_qos().history(History::KeepLast {
            depth: MONITOR_DEPTH,
        }),
    )?;
    let mode_sub = topics::subscription::<StringMsg>(
        &mut mon,
        &mon_id,
        "fjr/controller/mode",
        &latched_qos(),
    )?;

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
    tokio::pin!(plant_task);

    let dt = scenario.controller.dt;
    let mut samples: Vec<Sample> = Vec::with_capacity(scenario.steps() + 1);
    let mut modes: Vec<Mode> = Vec::new();
    let mut t0: Option<f64> = None;
    let mut last_print = Instant::now();
    let mut plant_result = None;
    // After the plant stops: collect the answers still in flight until the run is complete or
    // nothing has arrived for `drain_idle` (a fixed deadline would cut the tail on a loaded machine).
    let mut draining = false;
    let mut last_rx = Instant::now();
    let drain_idle = Duration::from_millis(if lockstep { 500 } else { 200 });
    let last_k = scenario.steps() as f64;
    loop {
        let timeout = tokio::time::sleep(Duration::from_millis(50));
        tokio::select! {
            r = state_sub.async_take() => {
                if let Ok((a, _)) = r {
                    if let Some((stamp, m, out)) = parse_controller_state(&a) {
                        let t0 = *t0.get_or_insert(stamp);
                        // Scenario time: exact k·dt in lockstep (stamps are sim time), the stamp
                        // offset from the first answered state in realtime.
                        let t = if lockstep { (stamp / dt).round() * dt } else { stamp - t0 };
                        let x = fjr_core::model::FjrState { q: m.q, dq: m.dq, theta: m.theta, dtheta: m.dtheta };
                        samples.push(Sample { t, state: x, f_e: m.f_e, out });
                        last_rx = Instant::now();
                    }
                }
            }
            r = mode_sub.async_take() => {
                if let Ok((s, _)) = r {
                    if let Some(m) = mode_from_str(&s.data) {
                        let t = samples.last().map_or(0.0, |s| s.t);
                        if opts.verbose {
                            eprintln!("\r  t = {t:8.3} s  mode -> {}{}", m.as_str(), " ".repeat(30));
                        }
                        modes.push(m);
                    }
                }
            }
            r = &mut plant_task, if plant_result.is_none() => {
                plant_result = Some(r.context("plant task")??);
                draining = true;
                last_rx = Instant::now();
            }
            _ = stop.changed() => {
                if *stop.borrow() { let _ = stop_tx.send(true); }
            }
            _ = timeout => {}
        }
        if opts.verbose && last_print.elapsed() >= Duration::from_millis(500) {
            if let Some(s) = samples.last() {
                let e = s.out.terms.e_q;
                eprint!(
                    "\r  t = {:8.3} s  mode {:<21} ω {:.3}  q ({:+.4}, {:+.4})  e_q ({:+.4}, {:+.4})",
                    s.t, s.out.mode.as_str(), s.out.terms.omega, s.state.q.x, s.state.q.y, e.x, e.y
                );
                let _ = std::io::stderr().flush();
            }
            last_print = Instant::now();
        }
        if draining {
            let complete = lockstep && samples.last().is_some_and(|s| (s.t / dt).round() >= last_k);
            if complete || last_rx.elapsed() >= drain_idle {
                break;
            }
        }
        if *stop.borrow() && plant_result.is_some() {
            break;
        }
    }
    let _ = stop_tx.send(true);
    let plant = match plant_result {
        Some(p) => p,
        None => plant_task.await.context("plant task")??,
    };
    let controller = ctrl_task.await.context("controller task")??;
    if opts.verbose {
        eprintln!();
    }
    samples.sort_by(|a, b| a.t.total_cmp(&b.t));
    samples.dedup_by(|a, b| a.t == b.t);
    let metrics = scenario.metrics(&samples, None);
    drop(state_sub);
    drop(mode_sub);
    drop(mon);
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
