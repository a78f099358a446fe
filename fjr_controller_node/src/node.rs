//! The DDS shell of the controller node: parameters, topics, the answer loop, diagnostics.

use crate::logic::{Answer, ControllerLogic, Part, Stamp};
use anyhow::{Context as _, Result};
use fjr_core::config::{controller_config, CONTROLLER_NODE, CONTROLLER_PARAMS, PLANT_PARAMS};
use fjr_core::params::{ParamError, ParamSet};
use fjr_msgs::convert::{
    controller_state, joint_state_pv, torque_command, wrench_force, BASE_FRAME,
};
use fjr_msgs::{
    DiagnosticArray, DiagnosticStatus, Float64MultiArray, Header, JointState, KeyValue, StringMsg,
    Time, WrenchStamped,
};
use fjr_ros::context::{latched_qos, state_qos};
use fjr_ros::logging::log_rejected;
use fjr_ros::names::NodeIdentity;
use fjr_ros::node_params::{self, LiveParams};
use fjr_ros::param_server::{self, ParamServer, ParamStore};
use fjr_ros::resilient::{PublisherHealth, ResilientPublisher};
use fjr_ros::topics;
use ros2_client::{Context, Node, Subscription};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tokio::sync::watch;

/// A received message turned into one part of a measurement, or why it was refused.
fn read<M>(
    r: ros2_client::ReadResult<(M, ros2_client::MessageInfo)>,
    convert: impl FnOnce(&M) -> Result<(Time, Part), fjr_msgs::convert::Reject>,
) -> Result<(Time, Part), String> {
    let (m, _) = r.map_err(|e| format!("unreadable: {e:?}"))?;
    convert(&m).map_err(|e| e.to_string())
}

fn check(p: &ParamSet) -> Result<(), ParamError> {
    controller_config(p).map(|_| ())
}

/// Resolves the controller's parameters from its command line (params files, then `-p`).
pub fn resolve_params(
    args: &fjr_ros::ros_args::RosArgs,
    id: &NodeIdentity,
) -> Result<ParamSet, ParamError> {
    node_params::resolve_checked(args, id, CONTROLLER_PARAMS, &[PLANT_PARAMS], check)
}

/// What a finished run reports.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSummary {
    /// Counters.
    pub counters: crate::logic::Counters,
    /// Samples refused and writers replaced, over every publisher (see [`ResilientPublisher`]).
    pub publishers: PublisherHealth,
}

/// The controller node (endpoints declared before the node: they must be dropped first).
pub struct ControllerNode {
    param_server: Option<ParamServer>,
    cmd_pub: ResilientPublisher<JointState>,
    mode_pub: ResilientPublisher<StringMsg>,
    state_pub: ResilientPublisher<Float64MultiArray>,
    diag_pub: ResilientPublisher<DiagnosticArray>,
    ros2_control_pub: Option<ResilientPublisher<Float64MultiArray>>,
    joint_sub: Subscription<JointState>,
    motor_sub: Subscription<JointState>,
    wrench_sub: Subscription<WrenchStamped>,
    node: Node,
    id: NodeIdentity,
    logic: ControllerLogic,
    live: LiveParams,
    param_rx: mpsc::Receiver<String>,
    diag_period: f64,
    sim_time: bool,
    last_stamp: Time,
    latency_sum: f64,
    latency_max: f64,
    latency_n: u64,
}

impl ControllerNode {
    /// Creates the node, its topics and its parameter services.
    pub fn new(ctx: &Context, id: NodeIdentity, params: ParamSet) -> Result<Self> {
        let logic = ControllerLogic::new(&params).map_err(|e| anyhow::anyhow!("{e}"))?;
        let diag_period = params.f64("diagnostics_period");
        let sim_time = params.str("clock_mode") == "lockstep" || params.bool("use_sim_time");
        let ros2_control = params
            .bool("ros2_control.enabled")
            .then(|| params.str("ros2_control.topic").to_string());
        let (store, live, param_rx) = ParamStore::new(params, check, id.fully_qualified_name());
        let mut node = ctx
            .new_node(id.node_name()?, param_server::node_options())
            .context("creating the controller node")?;
        let q = state_qos();
        let cmd_pub = ResilientPublisher::new(&mut node, &id, "fjr/torque_cmd", &q)?;
        let mode_pub =
            ResilientPublisher::new(&mut node, &id, "fjr/controller/mode", &latched_qos())?;
        let state_pub = ResilientPublisher::new(&mut node, &id, "fjr/controller/state", &q)?;
        let diag_pub = ResilientPublisher::new(&mut node, &id, "/diagnostics", &q)?;
        let ros2_control_pub = match ros2_control {
            Some(t) => Some(ResilientPublisher::new(&mut node, &id, &t, &q)?),
            None => None,
        };
        let joint_sub = topics::subscription(&mut node, &id, "joint_states", &q)?;
        let motor_sub = topics::subscription(&mut node, &id, "motor_states", &q)?;
        let wrench_sub = topics::subscription(&mut node, &id, "fjr/wrench", &q)?;
        let param_server = Some(ParamServer::new(&mut node, store)?);
        Ok(Self {
            param_server,
            cmd_pub,
            mode_pub,
            state_pub,
            diag_pub,
            ros2_control_pub,
            joint_sub,
            motor_sub,
            wrench_sub,
            node,
            id,
            logic,
            live,
            param_rx,
            diag_period,
            sim_time,
            last_stamp: Time::ZERO,
            latency_sum: 0.0,
            latency_max: 0.0,
            latency_n: 0,
        })
    }

    /// Answers states until `stop` turns true.
    pub async fn run(mut self, mut stop: watch::Receiver<bool>) -> Result<ControllerSummary> {
        let serving = self
            .param_server
            .take()
            .context("the node has already run")?
            .spawn();
        log::info!(
            "{}: {} controller, waiting for states on {}",
            self.id.fully_qualified_name(),
            self.logic.controller().config().law.as_str(),
            self.id.resolve("joint_states").unwrap_or_default()
        );
        let start = Instant::now();
        let mut tick = tokio::time::interval(Duration::from_millis(10));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut next_diag = 0.0;
        loop {
            let now = || start.elapsed().as_secs_f64();
            tokio::select! {
                biased;
                _ = stop.changed() => if *stop.borrow() { break },
                r = self.joint_sub.async_take() => {
                    let p = read(r, |m| joint_state_pv(m).map(|(q, dq)| (m.header.stamp, Part::Link(q, dq))));
                    self.on_input("joint_states", p, now());
                }
                r = self.motor_sub.async_take() => {
                    let p = read(r, |m| joint_state_pv(m).map(|(th, dth)| (m.header.stamp, Part::Motor(th, dth))));
                    self.on_input("motor_states", p, now());
                }
                r = self.wrench_sub.async_take() => {
                    let p = read(r, |m| wrench_force(m, BASE_FRAME).map(|f| (m.header.stamp, Part::Wrench(f))));
                    self.on_input("fjr/wrench", p, now());
                }
                _ = tick.tick() => {
                    let t = now();
                    self.apply_params();
                    if self.logic.check_stale(t) {
                        log::warn!("{}: no state for {:.3} s: stopped commanding until states resume", self.id.fully_qualified_name(), self.live.snapshot().f64("state_timeout"));
                    }
                    if t >= next_diag {
                        self.publish_diagnostics();
                        next_diag = t + self.diag_period;
                    }
                }
            }
        }
        let summary = ControllerSummary {
            counters: self.logic.counters(),
            publishers: self.publisher_health(),
        };
        fjr_ros::shutdown_node(self, serving).await;
        Ok(summary)
    }

    fn on_input(&mut self, topic: &str, part: Result<(Time, Part), String>, t_received: f64) {
        match part {
            Ok((stamp, p)) => self.feed(stamp, p, t_received),
            Err(e) => {
                self.logic.reject();
                log_rejected(
                    &format!("message on {topic}"),
                    &e,
                    self.logic.counters().rejected,
                );
            }
        }
    }

    fn apply_params(&mut self) {
        while let Ok(name) = self.param_rx.try_recv() {
            let p = self.live.snapshot();
            match self.logic.retune(&p) {
                Ok(()) => log::info!(
                    "{}: parameter '{name}' set to {}",
                    self.id.fully_qualified_name(),
                    p.get(&name)
                ),
                Err(e) => log::error!(
                    "{}: parameter '{name}' accepted but not applied: {e}",
                    self.id.fully_qualified_name()
                ),
            }
        }
    }

    fn feed(&mut self, stamp: Time, part: Part, t_received: f64) {
        let was_stale = self.logic.is_stale();
        let Some(a) = self
            .logic
            .input(stamp.as_nanos() as Stamp, part, t_received)
        else {
            return;
        };
        if was_stale && !self.logic.is_stale() {
            log::info!(
                "{}: states resumed: commanding again (observer restarted)",
                self.id.fully_qualified_name()
            );
        }
        self.answer(stamp, &a);
    }

    fn answer(&mut self, stamp: Time, a: &Answer) {
        let started = Instant::now();
        self.last_stamp = stamp;
        let node = &mut self.node;
        self.cmd_pub
            .publish(node, torque_command(stamp, &a.output.tau));
        if !a.repeated {
            if let Some(p) = &mut self.ros2_control_pub {
                p.publish(
                    node,
                    Float64MultiArray {
                        data: a.output.tau.as_slice().to_vec(),
                        ..Default::default()
                    },
                );
            }
            self.state_pub
                .publish(node, controller_state(stamp, &a.measurement, &a.output));
            if let Some(mode) = a.mode_changed {
                self.mode_pub.publish(node, StringMsg::from(mode.as_str()));
                log::info!(
                    "{}: mode -> {} (ω = {:.3}, t = {:.3} s)",
                    self.id.fully_qualified_name(),
                    mode.as_str(),
                    a.output.terms.omega,
                    stamp.as_secs_f64()
                );
            }
        }
        let l = started.elapsed().as_secs_f64();
        self.latency_sum += l;
        self.latency_max = self.latency_max.max(l);
        self.latency_n += 1;
    }

    fn publish_diagnostics(&mut self) {
        let health = self.publisher_health();
        let c = self.logic.counters();
        let stale = self.logic.is_stale();
        let level = if stale {
            DiagnosticStatus::ERROR
        } else if c.answered == 0 || c.rejected > 0 {
            DiagnosticStatus::WARN
        } else {
            DiagnosticStatus::OK
        };
        let message = if stale {
            "states stale: not commanding".to_string()
        } else if c.answered == 0 {
            "waiting for the first state".to_string()
        } else {
            format!(
                "answering, mode {}",
                self.logic.mode().map_or("-", |m| m.as_str())
            )
        };
        let mean = if self.latency_n > 0 {
            self.latency_sum / self.latency_n as f64
        } else {
            0.0
        };
        let st = self.logic.controller().state();
        let status = DiagnosticStatus {
            level,
            name: format!("{CONTROLLER_NODE}: control loop"),
            message,
            hardware_id: self.id.fully_qualified_name(),
            values: [
                KeyValue::new("law", self.logic.controller().config().law.as_str()),
                KeyValue::new("mode", self.logic.mode().map_or("-", |m| m.as_str())),
                KeyValue::new("omega", format!("{:.6}", st.omega)),
                KeyValue::new("states_answered", c.answered),
                KeyValue::new("states_repeated", c.repeated),
                KeyValue::new("rejected_messages", c.rejected),
                KeyValue::new("out_of_order_states", c.out_of_order),
                KeyValue::new("saturated_periods", c.saturated),
                KeyValue::new("stale_events", c.stale_events),
                KeyValue::new("mean_publish_time_us", format!("{:.1}", mean * 1e6)),
                KeyValue::new(
                    "max_publish_time_us",
                    format!("{:.1}", self.latency_max * 1e6),
                ),
            ]
            .into_iter()
            .chain(health.key_values())
            .collect(),
        };
        self.latency_max = 0.0;
        // On simulated time, stamp with it (the time of the last state answered), as every topic.
        let stamp = if self.sim_time {
            self.last_stamp
        } else {
            Time::now()
        };
        let msg = DiagnosticArray {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            status: vec![status],
        };
        self.diag_pub.publish(&mut self.node, msg);
    }

    /// Samples refused and writers replaced, over every publisher.
    fn publisher_health(&self) -> PublisherHealth {
        [
            self.cmd_pub.health(),
            self.mode_pub.health(),
            self.state_pub.health(),
            self.diag_pub.health(),
        ]
        .into_iter()
        .chain(
            self.ros2_control_pub
                .as_ref()
                .map(ResilientPublisher::health),
        )
        .sum()
    }
}
