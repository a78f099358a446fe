//! The DDS port of the controller node: its topics, and the translation between them and the
//! answer loop of [`crate::run`], which runs here on a thread of its own.

use crate::logic::Answer;
use crate::port::{ControllerPort, StateMsg};
use crate::run::ControllerLoop;
use anyhow::Result;
use fjr_core::config::{
    controller_config, ControllerSettings, StateInput, CONTROLLER_NODE, CONTROLLER_PARAMS,
    PLANT_PARAMS,
};
use fjr_core::controller::{Measurement, Output};
use fjr_core::nalgebra::Vector2;
use fjr_core::params::ParamSet;
use fjr_msgs::convert::{controller_state, torque_command};
use fjr_msgs::{DynamicJointState, Float64MultiArray, JointState, StringMsg, Time, WrenchStamped};
use fjr_ros::catalogue;
use fjr_ros::intra::{Link, Outbox};
use fjr_ros::mw::{Context, Subscription};
use fjr_ros::names::{NameError, NodeIdentity};
use fjr_ros::port::Received;
use fjr_ros::realtime::Realtime;
use fjr_ros::resilient::{PublisherHealth, ResilientPublisher};
use fjr_ros::sentinel::Watched;
use fjr_ros::shell::{run_loop, DdsBase, NodeDecl, NodeShell};
use fjr_ros::topics::received;
use std::sync::mpsc::{channel, Receiver, Sender};
use tokio::sync::watch;

pub use crate::run::ControllerSummary;

/// The controller node's declaration: name, parameters, cross-parameter check.
pub const DECL: NodeDecl = NodeDecl {
    name: CONTROLLER_NODE,
    params: CONTROLLER_PARAMS,
    others: &[PLANT_PARAMS],
    check: |p| controller_config(p).map(|_| ()),
};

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

/// Where the states come from (`state_input`): the subscriptions the loop waits on. One value per
/// node, made once: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
enum Inputs {
    /// `dynamic_joint_states`: one sample per period.
    Dynamic(Subscription<DynamicJointState>),
    /// `joint_states`, `motor_states`, `fjr/wrench`, matched by stamp.
    Separate(Separate),
}

/// The three state topics of `state_input: separate_topics`.
struct Separate {
    joint: Subscription<JointState>,
    motor: Subscription<JointState>,
    wrench: Subscription<WrenchStamped>,
}

impl Inputs {
    fn new(shell: &mut NodeShell, input: StateInput) -> Result<Self> {
        Ok(match input {
            StateInput::DynamicJointStates => {
                Inputs::Dynamic(shell.subscription(&catalogue::DYNAMIC_JOINT_STATES)?)
            }
            StateInput::SeparateTopics => Inputs::Separate(Separate {
                joint: shell.subscription(&catalogue::JOINT_STATES)?,
                motor: shell.subscription(&catalogue::MOTOR_STATES)?,
                wrench: shell.subscription(&catalogue::WRENCH)?,
            }),
        })
    }

    /// The topic the controller announces it waits on.
    fn first_topic(&self) -> &'static str {
        match self {
            Inputs::Dynamic(_) => catalogue::DYNAMIC_JOINT_STATES.name,
            Inputs::Separate(_) => catalogue::JOINT_STATES.name,
        }
    }

    /// The inputs, for the sentinel (publishers of another type on them).
    fn watched(&self, id: &NodeIdentity) -> Result<Vec<Watched>, NameError> {
        Ok(match self {
            Inputs::Dynamic(_) => vec![catalogue::DYNAMIC_JOINT_STATES.watched(id)?],
            Inputs::Separate(_) => vec![
                catalogue::JOINT_STATES.watched(id)?,
                catalogue::MOTOR_STATES.watched(id)?,
                catalogue::WRENCH.watched(id)?,
            ],
        })
    }

    /// Wakes the base's wait for each subscription's samples.
    fn register(&mut self, base: &mut DdsBase) {
        match self {
            Inputs::Dynamic(s) => base.register(s, 0),
            Inputs::Separate(s) => {
                base.register(&mut s.joint, 0);
                base.register(&mut s.motor, 1);
                base.register(&mut s.wrench, 2);
            }
        }
    }

    /// The next pending sample of any input.
    fn take(&self) -> Option<StateMsg> {
        match self {
            Inputs::Dynamic(s) => received(s).map(StateMsg::Dynamic),
            Inputs::Separate(s) => received(&s.joint)
                .map(StateMsg::Joint)
                .or_else(|| received(&s.motor).map(StateMsg::Motor))
                .or_else(|| received(&s.wrench).map(StateMsg::Wrench)),
        }
    }
}

/// The controller's DDS port. Its endpoints are declared before the base, which holds the DDS
/// node: fields drop in order, and endpoints must go first.
struct DdsController {
    out: Outputs,
    /// States from a plant in this process, commands to it ([`fjr_ros::intra`]).
    intra: Option<Link<DynamicJointState, JointState>>,
    inputs: Inputs,
    /// Every new answer, in process ([`ControllerNode::answers`]).
    tap: Option<Sender<Answered>>,
    base: DdsBase,
}

/// A new answer as [`ControllerNode::answers`] gives it: the stamp of the state answered, the
/// state and the output, all of them (whatever `user_topics.rate` leaves on
/// `fjr/controller/state`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Answered {
    /// The stamp of the state (and of the command).
    pub stamp: Time,
    /// The state answered.
    pub measurement: Measurement,
    /// The controller's output.
    pub output: Output,
}

/// The controller node: its DDS port and its loop's settings.
pub struct ControllerNode {
    port: DdsController,
    settings: ControllerSettings,
}

impl ControllerNode {
    /// Creates the node, its topics and its parameter services.
    pub fn new(ctx: &Context, id: NodeIdentity, params: ParamSet) -> Result<Self> {
        let settings = ControllerSettings::from_params(&params)?;
        let shared = settings.shared;
        let mut shell = NodeShell::new(ctx, &DECL, id, params)?;
        let out = Outputs {
            cmd: shell.publisher(&catalogue::TORQUE_CMD)?,
            mode: shell.publisher(&catalogue::CONTROLLER_MODE)?,
            state: shell.publisher(&catalogue::CONTROLLER_STATE)?,
            ros2_control: match &settings.ros2_control {
                Some(t) => Some(shell.publisher_on(&catalogue::ROS2_CONTROL_COMMANDS, t)?),
                None => None,
            },
        };
        let mut inputs = Inputs::new(&mut shell, settings.state_input)?;
        let watched = inputs.watched(shell.id())?;
        let realtime = Realtime::new(shared.realtime_priority, shared.realtime_cpu);
        let mut base = DdsBase::new(ctx, shell, watched, "inputs", realtime);
        inputs.register(&mut base);
        Ok(Self {
            port: DdsController {
                out,
                intra: None,
                inputs,
                tap: None,
                base,
            },
            settings,
        })
    }

    /// Every new answer from now on, in the process that runs the node (`fjr launch`'s monitor):
    /// no DDS reader, no parsing, nothing on the answer's way but a channel send, and every
    /// answer whatever `user_topics.rate` leaves on the topic. Repeats are not sent.
    pub fn answers(&mut self) -> Receiver<Answered> {
        let (tx, rx) = channel();
        self.port.tap = Some(tx);
        rx
    }

    /// Intra-process delivery ([`fjr_ros::intra`]): the outbox through which a plant in this
    /// process sends its states straight to this controller's loop (they stay on DDS too), or
    /// None where the loop cannot wait on it or reads the separate state topics
    /// (`state_input: separate_topics`). Connect the commands with
    /// [`ControllerNode::connect_intra`].
    pub fn intra_states(&mut self) -> Option<Outbox<Received<DynamicJointState>>> {
        if !matches!(self.port.inputs, Inputs::Dynamic(_)) {
            return None;
        }
        let (states, outbox) = self.port.base.inbox(3)?;
        self.port.intra = Some(Link::new(states));
        Some(outbox)
    }

    /// The controller's identity as a receiver of its commands sees it.
    pub fn command_publisher_id(&self) -> u128 {
        self.port.out.cmd.publisher_id()
    }

    /// Sends every command to the in-process plant through `commands` too, and takes that
    /// plant's states (DDS identity `peer`) only from [`ControllerNode::intra_states`]' inbox:
    /// their DDS copies are dropped, and no longer wake the loop.
    pub fn connect_intra(&mut self, commands: Outbox<Received<JointState>>, peer: u128) {
        if let (Some(link), Inputs::Dynamic(sub)) =
            (self.port.intra.as_mut(), &mut self.port.inputs)
        {
            link.connect(commands, self.port.out.cmd.publisher_id(), peer);
            self.port.base.release(sub);
        }
    }

    /// Answers states until `stop` turns true.
    ///
    /// The answer loop runs on a thread of its own, blocked on the state subscriptions and its
    /// next housekeeping time at once: a state is answered by the thread the DDS reader wakes,
    /// with no executor in between.
    pub async fn run(mut self, stop: watch::Receiver<bool>) -> Result<ControllerSummary> {
        self.port.base.start(stop);
        let shell = self.port.base.shell();
        shell.log().info(format_args!(
            "{} controller, waiting for states on {}",
            self.settings.controller.law.as_str(),
            shell
                .id()
                .resolve(self.port.inputs.first_topic())
                .unwrap_or_default()
        ));
        let controller = ControllerLoop::new(self.port, self.settings);
        let run = |c: &mut ControllerLoop<DdsController>| c.run();
        run_loop("fjr-controller-loop", controller, run, |c| {
            &mut c.port_mut().base
        })
        .await
    }
}

fjr_ros::dds_node_port!(DdsController, base {
    fn repair(&mut self) {
        self.base.shell_mut().repair(&mut self.out);
    }

    fn health(&self) -> PublisherHealth {
        self.base.shell().health(&self.out)
    }
});

impl ControllerPort for DdsController {
    fn take_state(&mut self) -> Option<StateMsg> {
        match (&self.intra, &self.inputs) {
            // Only with dynamic_joint_states (ControllerNode::intra_states).
            (Some(link), Inputs::Dynamic(s)) => link.take(|| received(s)).map(StateMsg::Dynamic),
            _ => self.inputs.take(),
        }
    }

    fn publish_command(&mut self, stamp: Time, tau: &Vector2<f64>) {
        let msg = torque_command(stamp, tau);
        if let Some(link) = &self.intra {
            link.send(&msg);
        }
        self.out.cmd.publish(msg);
        // The command is the answer; what follows (the state, the mode, ros2_control) is for users.
        // With both nodes on one CPU, the plant's loop is runnable once the command is through the
        // DDS threads: let it take the command before this thread builds the rest.
        std::thread::yield_now();
    }

    fn publish_answer(&mut self, stamp: Time, a: &Answer, state: bool) {
        if let Some(tap) = &self.tap {
            // A receiver that is gone only stops the copies.
            let _ = tap.send(Answered {
                stamp,
                measurement: a.measurement,
                output: a.output,
            });
        }
        if let Some(p) = &mut self.out.ros2_control {
            p.publish(Float64MultiArray {
                data: a.output.tau.as_slice().to_vec(),
                ..Default::default()
            });
        }
        if state {
            self.out
                .state
                .publish(controller_state(stamp, &a.measurement, &a.output));
        }
        if let Some(mode) = a.mode_changed {
            self.out.mode.publish(StringMsg::from(mode.as_str()));
        }
    }
}
