//! The DDS shell of the controller node: its topics and the answer loop, wiring messages to
//! [`ControllerLogic`] (what to answer) and [`crate::diagnostics`] (what to report).

use crate::diagnostics::{self, ControllerReport, PublishTimes};
use crate::logic::{Answer, ControllerLogic, Part, Stamp};
use anyhow::Result;
use fjr_core::config::{
    controller_config, ControllerSettings, StateInput, CONTROLLER_NODE, CONTROLLER_PARAMS,
    PLANT_PARAMS,
};
use fjr_core::controller::Measurement;
use fjr_core::params::ParamSet;
use fjr_msgs::convert::{
    controller_state, joint_state_pv, plant_measurement, torque_command, wrench_force, BASE_FRAME,
};
use fjr_msgs::{DynamicJointState, Float64MultiArray, JointState, StringMsg, Time, WrenchStamped};
use fjr_ros::catalogue;
use fjr_ros::logging::log_rejected;
use fjr_ros::names::{NameError, NodeIdentity};
use fjr_ros::realtime::Realtime;
use fjr_ros::resilient::{PublisherHealth, ResilientPublisher};
use fjr_ros::sentinel::{Sentinel, Watched};
use fjr_ros::shell::{NodeDecl, NodeShell};
use fjr_ros::topics::take_one;
use fjr_ros::wait::{on_own_thread, ReadyWait};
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

/// Where the states come from (`state_input`): the subscriptions the loop waits on.
enum Inputs {
    /// `dynamic_joint_states`: one sample per period.
    Dynamic(Subscription<DynamicJointState>),
    /// `joint_states`, `motor_states`, `fjr/wrench`, matched by stamp.
    Separate {
        joint: Subscription<JointState>,
        motor: Subscription<JointState>,
        wrench: Subscription<WrenchStamped>,
    },
}

/// One validated input.
enum Input {
    Whole(Measurement),
    Part(Part),
}

impl Inputs {
    fn new(shell: &mut NodeShell, input: StateInput) -> Result<Self> {
        Ok(match input {
            StateInput::DynamicJointStates => {
                Inputs::Dynamic(shell.subscription(&catalogue::DYNAMIC_JOINT_STATES)?)
            }
            StateInput::SeparateTopics => Inputs::Separate {
                joint: shell.subscription(&catalogue::JOINT_STATES)?,
                motor: shell.subscription(&catalogue::MOTOR_STATES)?,
                wrench: shell.subscription(&catalogue::WRENCH)?,
            },
        })
    }

    /// The topic the controller announces it waits on.
    fn first_topic(&self) -> &'static str {
        match self {
            Inputs::Dynamic(_) => catalogue::DYNAMIC_JOINT_STATES.name,
            Inputs::Separate { .. } => catalogue::JOINT_STATES.name,
        }
    }

    /// The inputs, for the sentinel (publishers of another type on them).
    fn watched(&self, id: &NodeIdentity) -> Result<Vec<Watched>, NameError> {
        Ok(match self {
            Inputs::Dynamic(_) => vec![catalogue::DYNAMIC_JOINT_STATES.watched(id)?],
            Inputs::Separate { .. } => vec![
                catalogue::JOINT_STATES.watched(id)?,
                catalogue::MOTOR_STATES.watched(id)?,
                catalogue::WRENCH.watched(id)?,
            ],
        })
    }

    /// Registers each subscription with `wait`, by index.
    fn register(&mut self, wait: &mut ReadyWait) -> std::io::Result<()> {
        match self {
            Inputs::Dynamic(s) => wait.register(s, 0),
            Inputs::Separate {
                joint,
                motor,
                wrench,
            } => {
                wait.register(joint, 0)?;
                wait.register(motor, 1)?;
                wait.register(wrench, 2)
            }
        }
    }

    fn release(&mut self, wait: &ReadyWait) {
        match self {
            Inputs::Dynamic(s) => wait.release(s),
            Inputs::Separate {
                joint,
                motor,
                wrench,
            } => {
                wait.release(joint);
                wait.release(motor);
                wait.release(wrench);
            }
        }
    }

    /// The next pending sample of subscription `index` (its topic, and the input or why not).
    fn take(&self, index: usize) -> Option<(&'static str, Result<(Time, Input), String>)> {
        match (self, index) {
            (Inputs::Dynamic(s), _) => take_one(s, |m| {
                plant_measurement(m).map(|x| (m.header.stamp, Input::Whole(x)))
            })
            .map(|r| (catalogue::DYNAMIC_JOINT_STATES.name, r)),
            (Inputs::Separate { joint, .. }, 0) => take_one(joint, |m| {
                joint_state_pv(m).map(|(q, dq)| (m.header.stamp, Input::Part(Part::Link(q, dq))))
            })
            .map(|r| (catalogue::JOINT_STATES.name, r)),
            (Inputs::Separate { motor, .. }, 1) => take_one(motor, |m| {
                joint_state_pv(m)
                    .map(|(th, dth)| (m.header.stamp, Input::Part(Part::Motor(th, dth))))
            })
            .map(|r| (catalogue::MOTOR_STATES.name, r)),
            (Inputs::Separate { wrench, .. }, _) => take_one(wrench, |m| {
                wrench_force(m, BASE_FRAME).map(|f| (m.header.stamp, Input::Part(Part::Wrench(f))))
            })
            .map(|r| (catalogue::WRENCH.name, r)),
        }
    }
}

/// How often the loop does its housekeeping (parameter changes, stale states, diagnostics).
const HOUSEKEEPING: Duration = Duration::from_millis(10);

/// The controller node. Its endpoints are declared before the shell, which holds the DDS node:
/// fields drop in order, and endpoints must go first.
pub struct ControllerNode {
    out: Outputs,
    inputs: Inputs,
    shell: NodeShell,
    logic: ControllerLogic,
    last_stamp: Time,
    publish_times: PublishTimes,
    started: Instant,
    sentinel: Option<Sentinel>,
}

impl ControllerNode {
    /// Creates the node, its topics and its parameter services.
    pub fn new(ctx: &Context, id: NodeIdentity, params: ParamSet) -> Result<Self> {
        let settings = ControllerSettings::from_params(&params)?;
        let ros2_control = settings.ros2_control.clone();
        let state_input = settings.state_input;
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
        let inputs = Inputs::new(&mut shell, state_input)?;
        let sentinel = Sentinel::spawn(ctx, inputs.watched(shell.id())?, shell.log().clone())
            .map_err(|e| {
                shell.log().warn(format_args!(
                    "no sentinel: not watching the inputs for publishers of another type ({e})"
                ))
            })
            .ok();
        Ok(Self {
            out,
            inputs,
            sentinel,
            shell,
            logic,
            last_stamp: Time::ZERO,
            publish_times: PublishTimes::default(),
            started: Instant::now(),
        })
    }

    /// Answers states until `stop` turns true.
    ///
    /// The answer loop runs on a thread of its own, blocked on the state subscriptions and its
    /// next housekeeping time at once ([`ReadyWait`]): a state is answered by the thread the DDS
    /// reader wakes, with no executor in between.
    pub async fn run(mut self, stop: watch::Receiver<bool>) -> Result<ControllerSummary> {
        self.shell.start();
        self.shell.log().info(format_args!(
            "{} controller, waiting for states on {}",
            self.logic.controller().config().law.as_str(),
            self.shell
                .id()
                .resolve(self.inputs.first_topic())
                .unwrap_or_default()
        ));
        let (r, mut me) = on_own_thread("fjr-controller-loop", self, move |me: &mut Self| {
            me.answer_loop(&stop)
        })
        .await?;
        let summary = r.map(|()| ControllerSummary {
            counters: me.logic.counters(),
            publishers: me.shell.health(&me.out),
        });
        me.shell.stop_services().await;
        summary
    }

    fn answer_loop(&mut self, stop: &watch::Receiver<bool>) -> Result<()> {
        let shared = self.logic.settings().shared;
        let realtime = Realtime::new(shared.realtime_priority, shared.realtime_cpu);
        if let Err(e) = realtime.enter_loop() {
            self.shell.log().warn(format_args!(
                "{}: answer loop on normal scheduling ({e})",
                realtime.describe()
            ));
        }
        self.started = Instant::now();
        let mut wait = ReadyWait::new()?;
        self.inputs.register(&mut wait)?;
        let mut next_housekeeping = Instant::now();
        let mut next_diag = 0.0;
        let result = loop {
            let waited = wait.until(next_housekeeping, |index| self.drain(index));
            if let Err(e) = waited {
                break Err(e.into());
            }
            if *stop.borrow() {
                break Ok(());
            }
            if let Some(Err(e)) = self.sentinel.as_ref().map(Sentinel::dds_alive) {
                break Err(e.into());
            }
            // Woken later than a period after the deadline: this thread was off the CPU, and a
            // state that was waiting has been taken above; the rest of that time is not the
            // plant's silence (ControllerLogic::held_off: a paused machine stopped the plant too).
            let late = Instant::now().saturating_duration_since(next_housekeeping);
            let now = self.now();
            self.logic.held_off(
                late.as_secs_f64() - self.logic.settings().controller.dt,
                now,
            );
            self.housekeeping(now, &mut next_diag);
            next_housekeeping = (next_housekeeping + HOUSEKEEPING).max(Instant::now());
        };
        self.inputs.release(&wait);
        result
    }

    /// Seconds since the loop started (the logic's clock).
    fn now(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// Takes every pending sample of subscription `index`, answering each state it completes.
    fn drain(&mut self, index: usize) {
        while let Some((topic, got)) = self.inputs.take(index) {
            match got {
                Ok((stamp, input)) => self.feed(stamp, input, self.now()),
                Err(e) => {
                    self.logic.reject();
                    let n = self.logic.counters().rejected;
                    log_rejected(&format!("message on {topic}"), &e, n);
                }
            }
        }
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

    fn feed(&mut self, stamp: Time, input: Input, t_received: f64) {
        let was_stale = self.logic.is_stale();
        let k = stamp.as_nanos() as Stamp;
        let answer = match input {
            Input::Whole(m) => self.logic.measurement(k, m, t_received),
            Input::Part(part) => self.logic.input(k, part, t_received),
        };
        let Some(a) = answer else {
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
        // The command is the answer; what follows (the state, the mode, ros2_control) is for users.
        // With both nodes on one CPU, the plant's loop is runnable once the command is through the
        // DDS threads: let it take the command before this thread builds the rest.
        std::thread::yield_now();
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
            other_type_publishers: self.sentinel.as_ref().map_or(0, Sentinel::present),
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
