//! The DDS shell of the controller node: its topics and the answer loop, wiring messages to
//! [`ControllerLogic`] (what to answer) and [`crate::diagnostics`] (what to report).

use crate::diagnostics::{self, ControllerReport, PublishTimes};
use crate::logic::{Answer, ControllerLogic, Part, Stamp};
use anyhow::Result;
use fjr_core::config::{
    controller_config, ControllerSettings, CONTROLLER_NODE, CONTROLLER_PARAMS, PLANT_PARAMS,
};
use fjr_core::params::ParamSet;
use fjr_msgs::convert::{
    controller_state, joint_state_pv, torque_command, wrench_force, BASE_FRAME,
};
use fjr_msgs::{Float64MultiArray, JointState, StringMsg, Time, WrenchStamped};
use fjr_ros::catalogue;
use fjr_ros::logging::log_rejected;
use fjr_ros::names::NodeIdentity;
use fjr_ros::resilient::{PublisherHealth, ResilientPublisher};
use fjr_ros::shell::{NodeDecl, NodeShell};
use fjr_ros::topics::accept;
use ros2_client::{Context, Subscription};
use std::time::{Duration, Instant};
use tokio::sync::watch;

/// The controller node's declaration: name, parameters, cross-parameter check.
pub const DECL: NodeDecl = NodeDecl {
    name: CONTROLLER_NODE,
    params: CONTROLLER_PARAMS,
    others: &[PLANT_PARAMS],
    check: |p| controller_config(p).map(|_| ()),
};

/// What a finished run reports.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSummary {
    /// Counters.
    pub counters: crate::logic::Counters,
    /// Samples refused and writers replaced, over every publisher (see [`ResilientPublisher`]).
    pub publishers: PublisherHealth,
}

/// The topics the controller publishes.
struct Outputs {
    cmd: ResilientPublisher<JointState>,
    mode: ResilientPublisher<StringMsg>,
    state: ResilientPublisher<Float64MultiArray>,
    ros2_control: Option<ResilientPublisher<Float64MultiArray>>,
}

fjr_ros::repair_fields!(Outputs {
    cmd,
    mode,
    state,
    ros2_control
});

/// The controller node. Its endpoints are declared before the shell, which holds the DDS node:
/// fields drop in order, and endpoints must go first.
pub struct ControllerNode {
    out: Outputs,
    joint_sub: Subscription<JointState>,
    motor_sub: Subscription<JointState>,
    wrench_sub: Subscription<WrenchStamped>,
    shell: NodeShell,
    logic: ControllerLogic,
    last_stamp: Time,
    publish_times: PublishTimes,
}

impl ControllerNode {
    /// Creates the node, its topics and its parameter services.
    pub fn new(ctx: &Context, id: NodeIdentity, params: ParamSet) -> Result<Self> {
        let settings = ControllerSettings::from_params(&params)?;
        let ros2_control = settings.ros2_control.clone();
        let logic = ControllerLogic::from_settings(settings);
        let mut shell = NodeShell::new(ctx, &DECL, id, params)?;
        let out = Outputs {
            cmd: shell.publisher(&catalogue::TORQUE_CMD)?,
            mode: shell.publisher(&catalogue::CONTROLLER_MODE)?,
            state: shell.publisher(&catalogue::CONTROLLER_STATE)?,
            ros2_control: match ros2_control {
                Some(t) => Some(shell.publisher_on(&catalogue::ROS2_CONTROL_COMMANDS, &t)?),
                None => None,
            },
        };
        Ok(Self {
            out,
            joint_sub: shell.subscription(&catalogue::JOINT_STATES)?,
            motor_sub: shell.subscription(&catalogue::MOTOR_STATES)?,
            wrench_sub: shell.subscription(&catalogue::WRENCH)?,
            shell,
            logic,
            last_stamp: Time::ZERO,
            publish_times: PublishTimes::default(),
        })
    }

    /// Answers states until `stop` turns true.
    pub async fn run(mut self, mut stop: watch::Receiver<bool>) -> Result<ControllerSummary> {
        self.shell.start();
        self.shell.log().info(format_args!(
            "{} controller, waiting for states on {}",
            self.logic.controller().config().law.as_str(),
            self.shell
                .id()
                .resolve(catalogue::JOINT_STATES.name)
                .unwrap_or_default()
        ));
        let start = Instant::now();
        let now = || start.elapsed().as_secs_f64();
        let mut tick = tokio::time::interval(Duration::from_millis(10));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut next_diag = 0.0;
        loop {
            let input = tokio::select! {
                biased;
                _ = stop.changed() => if *stop.borrow() { break } else { continue },
                r = self.joint_sub.async_take() => (catalogue::JOINT_STATES.name, accept(r, |m| {
                    joint_state_pv(m).map(|(q, dq)| (m.header.stamp, Part::Link(q, dq)))
                })),
                r = self.motor_sub.async_take() => (catalogue::MOTOR_STATES.name, accept(r, |m| {
                    joint_state_pv(m).map(|(th, dth)| (m.header.stamp, Part::Motor(th, dth)))
                })),
                r = self.wrench_sub.async_take() => (catalogue::WRENCH.name, accept(r, |m| {
                    wrench_force(m, BASE_FRAME).map(|f| (m.header.stamp, Part::Wrench(f)))
                })),
                _ = tick.tick() => {
                    self.housekeeping(now(), &mut next_diag);
                    continue;
                }
            };
            match input {
                (_, Ok((stamp, part))) => self.feed(stamp, part, now()),
                (topic, Err(e)) => {
                    self.logic.reject();
                    let n = self.logic.counters().rejected;
                    log_rejected(&format!("message on {topic}"), &e, n);
                }
            }
        }
        let summary = ControllerSummary {
            counters: self.logic.counters(),
            publishers: self.shell.health(&self.out),
        };
        self.shell.stop_services().await;
        Ok(summary)
    }

    /// Every 10 ms: parameter changes, stale states, diagnostics.
    fn housekeeping(&mut self, t: f64, next_diag: &mut f64) {
        if let Some(p) = self.shell.param_changes() {
            if let Err(e) = self.logic.retune(&p) {
                self.shell
                    .log()
                    .error(format_args!("parameters accepted but not applied: {e}"));
            }
        }
        if self.logic.check_stale(t) {
            self.shell.log().warn(format_args!(
                "no state for {:.3} s: stopped commanding until states resume",
                self.logic.settings().state_timeout
            ));
        }
        self.shell.repair(&mut self.out);
        if t >= *next_diag {
            self.publish_diagnostics();
            *next_diag = t + self.logic.settings().shared.diagnostics_period;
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
            self.shell.log().info(format_args!(
                "states resumed: commanding again (observer restarted)"
            ));
        }
        self.answer(stamp, &a);
    }

    fn answer(&mut self, stamp: Time, a: &Answer) {
        let started = Instant::now();
        self.last_stamp = stamp;
        self.shell.repair(&mut self.out);
        self.out.cmd.publish(torque_command(stamp, &a.output.tau));
        if !a.repeated {
            if let Some(p) = &mut self.out.ros2_control {
                p.publish(Float64MultiArray {
                    data: a.output.tau.as_slice().to_vec(),
                    ..Default::default()
                });
            }
            self.out
                .state
                .publish(controller_state(stamp, &a.measurement, &a.output));
            if let Some(mode) = a.mode_changed {
                self.out.mode.publish(StringMsg::from(mode.as_str()));
                self.shell.log().info(format_args!(
                    "mode -> {} (ω = {:.3}, t = {:.3} s)",
                    mode.as_str(),
                    a.output.terms.omega,
                    stamp.as_secs_f64()
                ));
            }
        }
        self.publish_times.record(started.elapsed().as_secs_f64());
    }

    fn publish_diagnostics(&mut self) {
        let report = ControllerReport {
            law: self.logic.controller().config().law.as_str(),
            mode: self.logic.mode(),
            omega: self.logic.controller().state().omega,
            stale: self.logic.is_stale(),
            counters: self.logic.counters(),
            publishers: self.shell.health(&self.out),
            publish_times: &self.publish_times,
        };
        let status = diagnostics::status(&report, self.shell.log().name().to_string());
        self.publish_times.new_window();
        // On simulated time, stamp with it (the time of the last state answered), as every topic.
        let sim_time = self
            .logic
            .settings()
            .shared
            .sim_time()
            .then_some(self.last_stamp);
        self.shell.publish_diagnostics(sim_time, status);
    }
}
