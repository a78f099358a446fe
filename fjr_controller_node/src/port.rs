//! What the controller's answer loop needs of its surroundings ([`ControllerPort`]), and that port
//! in memory ([`MemoryController`]): a manual clock, states scheduled at given times, every command
//! and answer recorded. The loop (`crate::run`) runs over it as over DDS (`crate::node`), without a
//! network.

use crate::logic::Answer;
use fjr_core::nalgebra::Vector2;
use fjr_msgs::{DynamicJointState, JointState, Time, WrenchStamped};
use fjr_ros::catalogue;
use fjr_ros::port::{BasePort, Inbox, MemoryBase, NodePort, Received};
use std::time::Duration;

/// One received sample of the controller's state inputs (`state_input`).
#[derive(Debug, Clone, PartialEq)]
pub enum StateMsg {
    /// `dynamic_joint_states`: the whole state of a period.
    Dynamic(Received<DynamicJointState>),
    /// `joint_states`: the link side.
    Joint(Received<JointState>),
    /// `motor_states`: the motor side.
    Motor(Received<JointState>),
    /// `fjr/wrench`: the tip force.
    Wrench(Received<WrenchStamped>),
}

impl StateMsg {
    /// The topic it came on (relative name).
    pub fn topic(&self) -> &'static str {
        match self {
            StateMsg::Dynamic(_) => catalogue::DYNAMIC_JOINT_STATES.name,
            StateMsg::Joint(_) => catalogue::JOINT_STATES.name,
            StateMsg::Motor(_) => catalogue::MOTOR_STATES.name,
            StateMsg::Wrench(_) => catalogue::WRENCH.name,
        }
    }
}

/// The controller's inputs and outputs.
pub trait ControllerPort: NodePort {
    /// The next pending state input, of any state topic.
    fn take_state(&mut self) -> Option<StateMsg>;
    /// Publishes the command answering the state `stamp` (`fjr/torque_cmd`): the answer itself,
    /// published first.
    fn publish_command(&mut self, stamp: Time, tau: &Vector2<f64>);
    /// Publishes what users see of a new answer: the mode on a change, the ros2_control output,
    /// and `fjr/controller/state` when `state` (`user_topics.rate`).
    fn publish_answer(&mut self, stamp: Time, answer: &Answer, state: bool);
}

/// A command the memory controller published.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// When, on the port's clock.
    pub at: Duration,
    /// The stamp of the state it answers.
    pub stamp: Time,
    /// The torque.
    pub tau: Vector2<f64>,
}

/// The controller's port in memory.
pub struct MemoryController {
    /// Clock, logs, statuses, parameters, stops.
    pub base: MemoryBase,
    /// States scheduled to arrive.
    pub inbox: Inbox<StateMsg>,
    /// Every command published, repeats included.
    pub commands: Vec<Command>,
    /// Every new answer published for users.
    pub answers: Vec<Answer>,
    /// The stamps of the answers also published on `fjr/controller/state`.
    pub states: Vec<Time>,
}

impl Default for MemoryController {
    fn default() -> Self {
        Self {
            base: MemoryBase::new("/fjr_controller_node"),
            inbox: Inbox::default(),
            commands: Vec::new(),
            answers: Vec::new(),
            states: Vec::new(),
        }
    }
}

impl MemoryController {
    /// Schedules `input` to arrive at `at`.
    pub fn arrive(&mut self, at: Duration, input: StateMsg) {
        self.inbox.push(at, input);
    }
}

fjr_ros::memory_node_port!(MemoryController, base, inbox, |_: &MemoryController| {
    |_: &StateMsg| true
});

impl ControllerPort for MemoryController {
    fn take_state(&mut self) -> Option<StateMsg> {
        self.inbox.take(self.base.now(), |_| true)
    }

    fn publish_command(&mut self, stamp: Time, tau: &Vector2<f64>) {
        self.commands.push(Command {
            at: self.base.now(),
            stamp,
            tau: *tau,
        });
    }

    fn publish_answer(&mut self, stamp: Time, answer: &Answer, state: bool) {
        self.answers.push(*answer);
        if state {
            self.states.push(stamp);
        }
    }
}
