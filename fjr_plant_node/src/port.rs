//! What the plant's loops need of their surroundings ([`PlantPort`]), and that port in memory
//! ([`MemoryPlant`]): a manual clock, commands, wrenches and `/clock` samples scheduled at given
//! times, every published state recorded, and a controller played by a closure. The loops
//! (`crate::run`) run over it as over DDS (`crate::node`), without a network.

use fjr_msgs::convert::PlantState;
use fjr_msgs::{JointState, Time, WrenchStamped};
use fjr_ros::port::{BasePort, Inbox, MemoryBase, NodePort, Received};
use std::time::Duration;

/// The plant's inputs and outputs.
pub trait PlantPort: NodePort {
    /// The next pending torque command (`fjr/torque_cmd`).
    fn take_command(&mut self) -> Option<Received<JointState>>;
    /// The next pending injected wrench (`fjr/wrench_cmd`).
    fn take_wrench(&mut self) -> Option<Received<WrenchStamped>>;
    /// The next pending `/clock` time (use_sim_time); it becomes [`PlantPort::clock`].
    fn take_clock(&mut self) -> Option<Time>;
    /// The newest `/clock` time taken (`None` before the first, or when not following one).
    fn clock(&self) -> Option<Time>;
    /// Publishes state `stamp`: the controller's sample (`dynamic_joint_states`) at once, and
    /// `/clock` in lockstep; the users' topics (`joint_states`, `motor_states`, `fjr/wrench`) when
    /// `users` (`user_topics.rate`), in the loop's order when `in_order`, else handed on without
    /// waiting. Some(total dropped) when the users' topics fell behind (first drop and every
    /// 1000th).
    fn publish_state(
        &mut self,
        stamp: Time,
        state: &PlantState,
        in_order: bool,
        users: bool,
    ) -> Option<u64>;
    /// Every state handed on is published; the users' topics stop.
    fn finish(&mut self) {}
}

/// An input of the memory plant.
#[derive(Debug, Clone, PartialEq)]
pub enum Inbound {
    /// A torque command.
    Command(Received<JointState>),
    /// An injected wrench.
    Wrench(Received<WrenchStamped>),
    /// A `/clock` time.
    Clock(Time),
}

/// A state the memory plant published.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Published {
    /// When, on the port's clock.
    pub at: Duration,
    /// Its stamp.
    pub stamp: Time,
    /// The state.
    pub state: PlantState,
    /// Also on the users' topics.
    pub users: bool,
}

/// The peer in memory: what arrives, and after how long, in answer to each published state.
pub type Responder = Box<dyn FnMut(&Published) -> Vec<(Duration, Inbound)>>;

/// The plant's port in memory.
pub struct MemoryPlant {
    /// Clock, logs, statuses, parameters, stops.
    pub base: MemoryBase,
    /// Inputs scheduled to arrive.
    pub inbox: Inbox<Inbound>,
    /// Every state published, resends included.
    pub published: Vec<Published>,
    responder: Option<Responder>,
    clock: Option<Time>,
    /// The loop waits on `/clock` samples (use_sim_time), as the DDS port registers them.
    pub wakes_for_clock: bool,
}

impl MemoryPlant {
    /// A plant port whose controller is `responder` (None: nobody answers).
    pub fn new(responder: Option<Responder>) -> Self {
        Self {
            base: MemoryBase::new("/fjr_plant_node"),
            inbox: Inbox::default(),
            published: Vec::new(),
            responder,
            clock: None,
            wakes_for_clock: false,
        }
    }

    /// Schedules `input` to arrive at `at`.
    pub fn arrive(&mut self, at: Duration, input: Inbound) {
        self.inbox.push(at, input);
    }
}

fjr_ros::memory_node_port!(MemoryPlant, base, inbox, |me: &MemoryPlant| {
    let clock = me.wakes_for_clock;
    move |i: &Inbound| match i {
        Inbound::Command(_) => true,
        Inbound::Clock(_) => clock,
        Inbound::Wrench(_) => false,
    }
});

impl PlantPort for MemoryPlant {
    fn take_command(&mut self) -> Option<Received<JointState>> {
        match self
            .inbox
            .take(self.base.now(), |i| matches!(i, Inbound::Command(_)))
        {
            Some(Inbound::Command(c)) => Some(c),
            _ => None,
        }
    }

    fn take_wrench(&mut self) -> Option<Received<WrenchStamped>> {
        match self
            .inbox
            .take(self.base.now(), |i| matches!(i, Inbound::Wrench(_)))
        {
            Some(Inbound::Wrench(w)) => Some(w),
            _ => None,
        }
    }

    fn take_clock(&mut self) -> Option<Time> {
        match self
            .inbox
            .take(self.base.now(), |i| matches!(i, Inbound::Clock(_)))
        {
            Some(Inbound::Clock(t)) => {
                self.clock = Some(t);
                Some(t)
            }
            _ => None,
        }
    }

    fn clock(&self) -> Option<Time> {
        self.clock
    }

    fn publish_state(
        &mut self,
        stamp: Time,
        state: &PlantState,
        _in_order: bool,
        users: bool,
    ) -> Option<u64> {
        let p = Published {
            at: self.base.now(),
            stamp,
            state: *state,
            users,
        };
        self.published.push(p);
        if let Some(r) = self.responder.as_mut() {
            for (delay, input) in r(&p) {
                self.inbox.push(p.at + delay, input);
            }
        }
        None
    }
}
