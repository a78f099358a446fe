//! The DDS port of the plant node: its topics, and the translation between them and the loops of
//! [`crate::run`], which run here on a thread of their own.

use crate::diagnostics::Timing;
use crate::port::PlantPort;
use crate::run::{timing, PlantLoop};
use anyhow::Result;
use fjr_core::config::{plant_config, PlantSettings, CONTROLLER_PARAMS, PLANT_NODE, PLANT_PARAMS};
use fjr_core::params::ParamSet;
use fjr_msgs::convert::{dynamic_joint_state, PlantState};
use fjr_msgs::{DynamicJointState, JointState, Time, WrenchStamped};
use fjr_ros::catalogue;
use fjr_ros::intra::{Link, Outbox};
use fjr_ros::mw::{Context, Subscription};
use fjr_ros::names::NodeIdentity;
use fjr_ros::port::Received;
use fjr_ros::realtime::Realtime;
use fjr_ros::resilient::{PublisherHealth, ResilientPublisher};
use fjr_ros::shell::{run_loop, DdsBase, NodeDecl, NodeShell};
use fjr_ros::sim_clock::{ClockFollower, ClockPublisher};
use fjr_ros::topics::received;
use tokio::sync::watch;

mod users;

pub use crate::run::PlantSummary;
use users::{UserOutputs, UserTopics};

/// The plant node's declaration: name, parameters, cross-parameter check.
pub const DECL: NodeDecl = NodeDecl {
    name: PLANT_NODE,
    params: PLANT_PARAMS,
    others: &[CONTROLLER_PARAMS],
    check: |p| plant_config(p).map(|_| ()),
};

/// The topic the plant's loop publishes itself (the users' topics are in [`UserTopics`]).
struct Outputs {
    dynamic: ResilientPublisher<DynamicJointState>,
}

fjr_ros::repair_fields!(Outputs { dynamic });

/// The plant's DDS port. Its endpoints are declared before the base, which holds the DDS node:
/// fields drop in order, and endpoints must go first.
struct DdsPlant {
    out: Outputs,
    /// Commands from a controller in this process, states to it ([`fjr_ros::intra`]).
    intra: Option<Link<JointState, DynamicJointState>>,
    clock_follower: Option<ClockFollower>,
    torque_sub: Subscription<JointState>,
    wrench_sub: Subscription<WrenchStamped>,
    /// The users' topics, published by a thread of their own.
    users: UserTopics,
    base: DdsBase,
}

/// The plant node: its DDS port and its loop's settings.
pub struct PlantNode {
    port: DdsPlant,
    settings: PlantSettings,
}

impl PlantNode {
    /// Creates the node, its topics and its parameter services.
    pub fn new(ctx: &Context, id: NodeIdentity, params: ParamSet) -> Result<Self> {
        let settings = PlantSettings::from_params(&params)?;
        let timing = timing(&settings.shared);
        let realtime = Realtime::new(
            settings.shared.realtime_priority,
            settings.shared.realtime_cpu,
        );
        let mut shell = NodeShell::new(ctx, &DECL, id, params)?;
        let out = Outputs {
            dynamic: shell.publisher(&catalogue::DYNAMIC_JOINT_STATES)?,
        };
        let users = UserTopics::start(
            UserOutputs {
                joint: shell.publisher(&catalogue::JOINT_STATES)?,
                motor: shell.publisher(&catalogue::MOTOR_STATES)?,
                wrench: shell.publisher(&catalogue::WRENCH)?,
                clock: match timing {
                    Timing::Lockstep => {
                        let (node, id) = shell.endpoints();
                        Some(ClockPublisher::new(node, id)?)
                    }
                    _ => None,
                },
            },
            realtime,
        )?;
        let clock_follower = match timing {
            Timing::FollowingClock => {
                let (node, id) = shell.endpoints();
                Some(ClockFollower::new(node, id)?)
            }
            _ => None,
        };
        let watched = vec![
            catalogue::TORQUE_CMD.watched(shell.id())?,
            catalogue::WRENCH_CMD.watched(shell.id())?,
        ];
        let mut torque_sub = shell.subscription(&catalogue::TORQUE_CMD)?;
        let wrench_sub = shell.subscription(&catalogue::WRENCH_CMD)?;
        let mut base = DdsBase::new(ctx, shell, watched, "command topics", realtime);
        // The loops wake for each command as it arrives (its arrival is what the latency
        // measures), and for each /clock sample they follow.
        base.register(&mut torque_sub, 0);
        let mut clock_follower = clock_follower;
        if let Some(f) = clock_follower.as_mut() {
            base.register(f.subscription_mut(), 1);
        }
        Ok(Self {
            port: DdsPlant {
                out,
                intra: None,
                clock_follower,
                torque_sub,
                wrench_sub,
                users,
                base,
            },
            settings,
        })
    }

    /// Intra-process delivery ([`fjr_ros::intra`]): the outbox through which a controller in this
    /// process sends its commands straight to this plant's loop (they stay on DDS too), or None
    /// where the loop cannot wait on it. Connect the states with [`PlantNode::connect_intra`].
    pub fn intra_commands(&mut self) -> Option<Outbox<Received<JointState>>> {
        let (commands, outbox) = self.port.base.inbox(2)?;
        self.port.intra = Some(Link::new(commands));
        Some(outbox)
    }

    /// The plant's identity as a receiver of its states sees it.
    pub fn state_publisher_id(&self) -> u128 {
        self.port.out.dynamic.publisher_id()
    }

    /// Sends every state to the in-process controller through `states` too, and takes that
    /// controller's commands (DDS identity `peer`) only from [`PlantNode::intra_commands`]' inbox:
    /// their DDS copies are dropped, and no longer wake the loop. Commands of any other publisher
    /// still come over DDS.
    pub fn connect_intra(&mut self, states: Outbox<Received<DynamicJointState>>, peer: u128) {
        if let Some(link) = self.port.intra.as_mut() {
            link.connect(states, self.port.out.dynamic.publisher_id(), peer);
            self.port.base.release(&mut self.port.torque_sub);
        }
    }

    /// Runs until `stop` turns true or the scenario time reaches `max_time`.
    pub async fn run(
        mut self,
        stop: watch::Receiver<bool>,
        max_time: Option<f64>,
    ) -> Result<PlantSummary> {
        self.port.base.start(stop);
        let base = &self.port.base;
        base.shell().log().info(format_args!(
            "{} mode at {} Hz; motors braked until the first command on {}",
            self.settings.shared.clock_mode.as_str(),
            self.settings.shared.control_rate,
            base.shell()
                .id()
                .resolve(catalogue::TORQUE_CMD.name)
                .unwrap_or_default()
        ));
        let plant = PlantLoop::new(self.port, self.settings);
        let run = move |p: &mut PlantLoop<DdsPlant>| p.run(max_time);
        run_loop("fjr-plant-loop", plant, run, |p| &mut p.port_mut().base).await
    }
}

fjr_ros::dds_node_port!(DdsPlant, base {
    fn repair(&mut self) {
        self.base.shell_mut().repair(&mut self.out);
        let (node, _) = self.base.shell_mut().endpoints();
        self.users.repair(node);
    }

    fn health(&self) -> PublisherHealth {
        self.base.shell().health(&self.out) + self.users.health()
    }
});

impl PlantPort for DdsPlant {
    fn take_command(&mut self) -> Option<Received<JointState>> {
        match &self.intra {
            Some(link) => link.take(|| received(&self.torque_sub)),
            None => received(&self.torque_sub),
        }
    }

    fn take_wrench(&mut self) -> Option<Received<WrenchStamped>> {
        received(&self.wrench_sub)
    }

    fn take_clock(&mut self) -> Option<Time> {
        self.clock_follower.as_mut()?.take_next()
    }

    fn clock(&self) -> Option<Time> {
        self.clock_follower.as_ref()?.latest()
    }

    /// The controller's sample from this thread, the users' topics through [`UserTopics`]' thread.
    ///
    /// On a CPU shared by both nodes' loops and DDS threads, whatever this thread publishes after
    /// the controller's sample runs while the answer is under way, and the plant's taking of the
    /// answer waits for it: so the loop publishes the controller's sample alone and hands the
    /// state to a thread of normal priority for `joint_states`, `motor_states`, `fjr/wrench` (and
    /// `/clock`), published at once where a CPU is free (the same stamps and values).
    fn publish_state(
        &mut self,
        stamp: Time,
        state: &PlantState,
        in_order: bool,
        users: bool,
    ) -> Option<u64> {
        let msg = dynamic_joint_state(stamp, state);
        if let Some(link) = &self.intra {
            link.send(&msg);
        }
        self.out.dynamic.publish(msg);
        self.users.send(stamp, *state, in_order, users)
    }

    fn finish(&mut self) {
        self.users.finish();
    }
}
