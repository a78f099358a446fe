//! Every fjr topic, once: its name, message type, QoS, and who publishes and reads it.
//!
//! The nodes create their endpoints from these descriptions and `fjr record` iterates them, so a
//! name, a type or a QoS is written in one place. A [`Topic<M>`] is typed: its endpoints carry
//! the wire type `M`, so publishing the wrong message on it does not compile:
//!
//! ```no_run
//! # fn f(node: &mut fjr_ros::mw::Node, id: &fjr_ros::names::NodeIdentity) -> Result<(), fjr_ros::topics::TopicError> {
//! use fjr_ros::catalogue;
//! let states = catalogue::JOINT_STATES.resilient_publisher(node, id)?; // ResilientPublisher<JointState>
//! let commands = catalogue::TORQUE_CMD.subscription(node, id)?;         // Subscription<JointState>
//! assert!(catalogue::CONTROLLER_MODE.latched());
//! # Ok(()) }
//! ```
//!
//! Names are as the nodes use them: relative ones resolve in the node's namespace (and all go
//! through remapping, see [`NodeIdentity`]). The QoS is the profile the publisher *offers*
//! ([`QosKind::offered`], the profiles of [`crate::context`]); fjr's own subscriptions use
//! [`QosKind::subscribed`]. "Latched" is not a list of names: it is a transient-local offer.
//!
//! [`RECORDED`] is the untyped list `fjr record` records, in its order; [`ALL`] adds the
//! optional ros2_control output, whose name is the parameter `ros2_control.topic`
//! ([`ROS2_CONTROL_COMMANDS`] holds its default). Not here: `/parameter_events` and `/rosout`,
//! whose types and QoS are ros2-client's (see [`crate::param_server`]).

use std::marker::PhantomData;
use std::ops::Deref;

use crate::mw::{Node, Publisher, Subscription};
use fjr_msgs::{
    Clock, DiagnosticArray, DynamicJointState, Float64MultiArray, JointState, MessageDefinition,
    RosMessage, StringMsg, WrenchStamped,
};
use ros2_client::{qos::Durability, QosProfile};
use serde::{de::DeserializeOwned, Serialize};

use crate::{
    context::{clock_publisher_qos, clock_qos, control_qos, latched_qos, state_qos},
    names::{NameError, NodeIdentity},
    resilient::ResilientPublisher,
    topics::{self, TopicError},
};

/// The QoS a topic is published with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QosKind {
    /// A stream of states, commands or reports: [`state_qos`] (reliable, keep-last 10, volatile).
    State,
    /// A control stream of the 1 kHz loop (the plant's states, the torque command): offered as
    /// [`state_qos`], so users' reliable subscribers (`ros2 topic echo`, rosbag2) receive every
    /// sample; fjr's own subscriptions are [`control_qos`] (best-effort, keep-last 1): the loop
    /// wants the newest sample, never one held back behind a retransmission.
    Control,
    /// A latched value: [`latched_qos`] (reliable, keep-last 1, transient-local).
    Latched,
    /// `/clock`: offered with [`clock_publisher_qos`] (reliable, keep-last 1), subscribed with
    /// [`clock_qos`] (best-effort, as rclcpp and rclpy do).
    Clock,
}

impl QosKind {
    /// Every kind, once.
    pub const ALL: [QosKind; 4] = [
        QosKind::State,
        QosKind::Control,
        QosKind::Latched,
        QosKind::Clock,
    ];

    /// The profile the publisher offers (what a bag records as `offered_qos_profiles`).
    pub fn offered(self) -> QosProfile {
        match self {
            QosKind::State | QosKind::Control => state_qos(),
            QosKind::Latched => latched_qos(),
            QosKind::Clock => clock_publisher_qos(),
        }
    }

    /// The profile fjr's own subscriptions use.
    pub fn subscribed(self) -> QosProfile {
        match self {
            QosKind::State => state_qos(),
            QosKind::Control => control_qos(),
            QosKind::Latched => latched_qos(),
            QosKind::Clock => clock_qos(),
        }
    }

    /// Latched: the offer is transient-local, so a late subscriber that asks for it gets the last
    /// value.
    pub fn latched(self) -> bool {
        self.offered().durability == Durability::TransientLocal
    }
}

/// Who is at either end of a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `fjr_plant_node`.
    Plant,
    /// `fjr_controller_node`.
    Controller,
    /// Users: scripts, `ros2 topic`, `fjr record` / rosbag2, a simulator's clock.
    User,
    /// ros2_control's `forward_command_controller`.
    Ros2Control,
}

/// The message types of fjr's topics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MsgKind {
    /// `sensor_msgs/msg/JointState`
    JointState,
    /// `control_msgs/msg/DynamicJointState`
    DynamicJointState,
    /// `geometry_msgs/msg/WrenchStamped`
    WrenchStamped,
    /// `std_msgs/msg/String`
    String,
    /// `std_msgs/msg/Float64MultiArray`
    Float64MultiArray,
    /// `diagnostic_msgs/msg/DiagnosticArray`
    DiagnosticArray,
    /// `rosgraph_msgs/msg/Clock`
    Clock,
}

/// A wire type of an fjr topic: its [`MsgKind`], known at compile time.
pub trait FjrMessage: RosMessage + Serialize + DeserializeOwned + Send + 'static {
    /// Its kind.
    const KIND: MsgKind;
}

macro_rules! fjr_message {
    ($($ty:ty => $kind:ident),* $(,)?) => {
        $(impl FjrMessage for $ty {
            const KIND: MsgKind = MsgKind::$kind;
        })*
    };
}
fjr_message!(
    JointState => JointState,
    DynamicJointState => DynamicJointState,
    WrenchStamped => WrenchStamped,
    StringMsg => String,
    Float64MultiArray => Float64MultiArray,
    DiagnosticArray => DiagnosticArray,
    Clock => Clock,
);

/// Code generic over the message type, run by [`MsgKind::visit`] with the type of a kind known
/// only at runtime (a recorder subscribing to each topic of a list, say).
pub trait KindVisitor {
    /// What the visit returns.
    type Output;
    /// Runs with `M`, the wire type of the visited kind.
    fn visit<M: FjrMessage>(self) -> Self::Output;
}

impl MsgKind {
    /// Every kind, once.
    pub const ALL: [MsgKind; 7] = [
        MsgKind::JointState,
        MsgKind::DynamicJointState,
        MsgKind::WrenchStamped,
        MsgKind::String,
        MsgKind::Float64MultiArray,
        MsgKind::DiagnosticArray,
        MsgKind::Clock,
    ];

    /// Runs `v` with this kind's wire type.
    pub fn visit<V: KindVisitor>(self, v: V) -> V::Output {
        match self {
            MsgKind::JointState => v.visit::<JointState>(),
            MsgKind::DynamicJointState => v.visit::<DynamicJointState>(),
            MsgKind::WrenchStamped => v.visit::<WrenchStamped>(),
            MsgKind::String => v.visit::<StringMsg>(),
            MsgKind::Float64MultiArray => v.visit::<Float64MultiArray>(),
            MsgKind::DiagnosticArray => v.visit::<DiagnosticArray>(),
            MsgKind::Clock => v.visit::<Clock>(),
        }
    }

    /// The wire type's `.msg` definition and type hash.
    pub fn definition(self) -> &'static MessageDefinition {
        struct Def;
        impl KindVisitor for Def {
            type Output = &'static MessageDefinition;
            fn visit<M: FjrMessage>(self) -> Self::Output {
                M::DEFINITION
            }
        }
        self.visit(Def)
    }

    /// `pkg/msg/Type`, from the wire type's [`RosMessage`] names.
    pub fn type_name(self) -> String {
        self.definition().type_name()
    }

    /// The Jazzy type hash (REP-2011 `RIHS01_…`).
    pub fn type_hash(self) -> &'static str {
        self.definition().type_hash
    }
}

/// One topic, untyped: what a list of topics holds (see [`Topic`] for the typed handle).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicInfo {
    /// The name as the nodes use it (relative names follow the node namespace).
    pub name: &'static str,
    /// Its message type.
    pub kind: MsgKind,
    /// Its QoS.
    pub qos: QosKind,
    /// Who publishes it.
    pub publishers: &'static [Role],
    /// Who subscribes to it (besides any user).
    pub subscribers: &'static [Role],
}

impl TopicInfo {
    /// The profile its publishers offer.
    pub fn offered_qos(&self) -> QosProfile {
        self.qos.offered()
    }

    /// The profile fjr's subscriptions to it use.
    pub fn subscription_qos(&self) -> QosProfile {
        self.qos.subscribed()
    }

    /// Latched (offered transient-local)?
    pub fn latched(&self) -> bool {
        self.qos.latched()
    }
}

/// A topic with its wire type `M`: endpoints made from it are typed. Dereferences to its
/// [`TopicInfo`].
#[derive(Debug)]
pub struct Topic<M> {
    /// The untyped description (its `kind` is `M`'s).
    pub info: TopicInfo,
    _type: PhantomData<fn() -> M>,
}

impl<M> Clone for Topic<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for Topic<M> {}

impl<M> Deref for Topic<M> {
    type Target = TopicInfo;
    fn deref(&self) -> &TopicInfo {
        &self.info
    }
}

impl<M: FjrMessage> Topic<M> {
    /// A topic of `M` (its [`MsgKind`] follows from `M`).
    pub const fn new(
        name: &'static str,
        qos: QosKind,
        publishers: &'static [Role],
        subscribers: &'static [Role],
    ) -> Self {
        Topic {
            info: TopicInfo {
                name,
                kind: M::KIND,
                qos,
                publishers,
                subscribers,
            },
            _type: PhantomData,
        }
    }

    /// A plain publisher as resolved for `id`, with the offered QoS.
    pub fn publisher(
        &self,
        node: &mut Node,
        id: &NodeIdentity,
    ) -> Result<Publisher<M>, TopicError> {
        self.publisher_on(node, id, self.name)
    }

    /// The same, on another name (e.g. the ros2_control output's parameter).
    pub fn publisher_on(
        &self,
        node: &mut Node,
        id: &NodeIdentity,
        name: &str,
    ) -> Result<Publisher<M>, TopicError> {
        topics::publisher::<M>(node, id, name, &self.offered_qos())
    }

    /// A [`ResilientPublisher`] as resolved for `id`, with the offered QoS (what the nodes use).
    pub fn resilient_publisher(
        &self,
        node: &mut Node,
        id: &NodeIdentity,
    ) -> Result<ResilientPublisher<M>, TopicError> {
        self.resilient_publisher_on(node, id, self.name)
    }

    /// The same, on another name (e.g. the ros2_control output's parameter).
    pub fn resilient_publisher_on(
        &self,
        node: &mut Node,
        id: &NodeIdentity,
        name: &str,
    ) -> Result<ResilientPublisher<M>, TopicError> {
        ResilientPublisher::new(node, id, name, &self.offered_qos())
    }

    /// This input as resolved for `id`, for a [`Sentinel`](crate::sentinel::Sentinel).
    pub fn watched(&self, id: &NodeIdentity) -> Result<crate::sentinel::Watched, NameError> {
        Ok(crate::sentinel::Watched::of::<M>(&id.resolve(self.name)?))
    }

    /// A subscription as resolved for `id`, with [`TopicInfo::subscription_qos`].
    pub fn subscription(
        &self,
        node: &mut Node,
        id: &NodeIdentity,
    ) -> Result<Subscription<M>, TopicError> {
        self.subscription_with(node, id, &self.subscription_qos())
    }

    /// A subscription with another QoS (a recorder's deeper reader queue, say).
    pub fn subscription_with(
        &self,
        node: &mut Node,
        id: &NodeIdentity,
        qos: &QosProfile,
    ) -> Result<Subscription<M>, TopicError> {
        topics::subscription::<M>(node, id, self.name, qos)
    }
}

use Role::{Controller, Plant, Ros2Control, User};

/// The plant's whole measurement of a period in one sample, as ros2_control's
/// joint_state_broadcaster publishes it (link and motor interfaces of each joint, the tip
/// force/torque sensor; `fjr_msgs::convert::plant_state`). Plant → controller: what the controller
/// answers (`state_input: dynamic_joint_states`, the default).
pub const DYNAMIC_JOINT_STATES: Topic<DynamicJointState> = Topic::new(
    "dynamic_joint_states",
    QosKind::Control,
    &[Plant],
    &[Controller],
);
/// `sensor_msgs/JointState` of the links: q, q̇, effort = spring torque K(θ−q). Plant → users
/// (and the controller with `state_input: separate_topics`).
pub const JOINT_STATES: Topic<JointState> =
    Topic::new("joint_states", QosKind::Control, &[Plant], &[Controller]);
/// `sensor_msgs/JointState` of the motors: θ, θ̇, effort = applied τ. Plant → users (and the
/// controller with `state_input: separate_topics`).
pub const MOTOR_STATES: Topic<JointState> =
    Topic::new("motor_states", QosKind::Control, &[Plant], &[Controller]);
/// The external tip force the plant applies, frame `base_link`. Plant → users (and the
/// controller with `state_input: separate_topics`).
pub const WRENCH: Topic<WrenchStamped> =
    Topic::new("fjr/wrench", QosKind::Control, &[Plant], &[Controller]);
/// An injected tip force. Users → plant.
pub const WRENCH_CMD: Topic<WrenchStamped> =
    Topic::new("fjr/wrench_cmd", QosKind::State, &[User], &[Plant]);
/// The torque command, effort = τ, stamped with the state it answers. Controller → plant.
pub const TORQUE_CMD: Topic<JointState> =
    Topic::new("fjr/torque_cmd", QosKind::Control, &[Controller], &[Plant]);
/// The controller's mode, on change, latched. Controller → users.
pub const CONTROLLER_MODE: Topic<StringMsg> =
    Topic::new("fjr/controller/mode", QosKind::Latched, &[Controller], &[]);
/// The controller's labelled terms. Controller → users.
pub const CONTROLLER_STATE: Topic<Float64MultiArray> =
    Topic::new("fjr/controller/state", QosKind::State, &[Controller], &[]);
/// Both nodes' diagnostics, about 1 Hz.
pub const DIAGNOSTICS: Topic<DiagnosticArray> =
    Topic::new("/diagnostics", QosKind::State, &[Plant, Controller], &[]);
/// Simulated time: the plant publishes it in lockstep; with `use_sim_time` it follows one.
pub const CLOCK: Topic<Clock> = Topic::new("/clock", QosKind::Clock, &[Plant, User], &[Plant]);
/// τ for ros2_control's `forward_command_controller`, when `ros2_control.enabled`. The name here
/// is the default of the parameter `ros2_control.topic`: publish with
/// [`Topic::resilient_publisher_on`] and the parameter's value.
pub const ROS2_CONTROL_COMMANDS: Topic<Float64MultiArray> = Topic::new(
    "/effort_controller/commands",
    QosKind::State,
    &[Controller],
    &[Ros2Control],
);

/// The topics `fjr record` records, in its order.
pub const RECORDED: [TopicInfo; 10] = [
    JOINT_STATES.info,
    MOTOR_STATES.info,
    WRENCH.info,
    WRENCH_CMD.info,
    TORQUE_CMD.info,
    CONTROLLER_MODE.info,
    CONTROLLER_STATE.info,
    DIAGNOSTICS.info,
    CLOCK.info,
    DYNAMIC_JOINT_STATES.info,
];

/// Every fjr topic: [`RECORDED`], then the optional ros2_control output.
pub const ALL: [TopicInfo; 11] = [
    JOINT_STATES.info,
    MOTOR_STATES.info,
    WRENCH.info,
    WRENCH_CMD.info,
    TORQUE_CMD.info,
    CONTROLLER_MODE.info,
    CONTROLLER_STATE.info,
    DIAGNOSTICS.info,
    CLOCK.info,
    DYNAMIC_JOINT_STATES.info,
    ROS2_CONTROL_COMMANDS.info,
];

/// The catalogue entry of `name` (an fjr name, with or without the leading `/` of a relative
/// one), from [`ALL`].
pub fn find(name: &str) -> Option<&'static TopicInfo> {
    ALL.iter()
        .find(|t| t.name == name || t.name.trim_start_matches('/') == name.trim_start_matches('/'))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::qos::{History, Reliability};

    #[test]
    fn names_are_unique_and_valid() {
        for (i, a) in ALL.iter().enumerate() {
            for b in &ALL[i + 1..] {
                assert_ne!(
                    a.name.trim_start_matches('/'),
                    b.name.trim_start_matches('/'),
                    "{a:?} / {b:?}"
                );
            }
            crate::names::to_ros2_name(&format!("/{}", a.name.trim_start_matches('/')))
                .unwrap_or_else(|e| panic!("{}: {e}", a.name));
            assert!(!a.publishers.is_empty(), "{}: nobody publishes it", a.name);
        }
        assert_eq!(&ALL[..10], &RECORDED[..]);
    }

    #[test]
    fn latched_iff_transient_local() {
        for k in QosKind::ALL {
            assert_eq!(
                k.latched(),
                k.offered().durability == Durability::TransientLocal,
                "{k:?}"
            );
            // a subscriber that asks for the latch gets it; one that does not, does not
            assert_eq!(k.subscribed().durability, k.offered().durability, "{k:?}");
        }
        let latched: Vec<&str> = ALL.iter().filter(|t| t.latched()).map(|t| t.name).collect();
        assert_eq!(latched, ["fjr/controller/mode"]);
        for t in ALL {
            assert!(matches!(
                t.offered_qos().reliability,
                Reliability::Reliable { .. }
            ));
        }
    }

    #[test]
    fn qos_is_the_context_profiles() {
        assert_eq!(JOINT_STATES.offered_qos(), state_qos());
        assert_eq!(CONTROLLER_MODE.offered_qos(), latched_qos());
        assert_eq!(CLOCK.offered_qos(), clock_publisher_qos());
        assert_eq!(CLOCK.subscription_qos(), clock_qos());
        assert_eq!(CLOCK.offered_qos().history, History::KeepLast { depth: 1 });
        assert_eq!(TORQUE_CMD.offered_qos(), state_qos());
        assert_eq!(TORQUE_CMD.subscription_qos(), control_qos());
        assert_eq!(DYNAMIC_JOINT_STATES.subscription_qos(), control_qos());
        assert_eq!(
            WRENCH_CMD.subscription_qos(),
            state_qos(),
            "every injection counts"
        );
    }

    #[test]
    fn kinds_follow_the_wire_types() {
        assert_eq!(JOINT_STATES.kind, MsgKind::JointState);
        assert_eq!(CONTROLLER_MODE.kind, MsgKind::String);
        assert_eq!(CLOCK.kind, MsgKind::Clock);
        assert_eq!(ROS2_CONTROL_COMMANDS.kind, MsgKind::Float64MultiArray);
        assert_eq!(
            DIAGNOSTICS.kind.type_name(),
            "diagnostic_msgs/msg/DiagnosticArray"
        );
        assert_eq!(WRENCH.kind.type_name(), WrenchStamped::ros_type_name());
    }

    #[test]
    fn every_recorded_kind_has_a_definition_and_a_hash() {
        for t in RECORDED {
            let d = t.kind.definition();
            assert_eq!(d.type_name(), t.kind.type_name());
            assert!(!d.text.is_empty() && d.text.ends_with('\n'), "{}", t.name);
            assert!(d.schema_text().starts_with(d.text));
            let h = t.kind.type_hash();
            assert!(h.starts_with("RIHS01_") && h.len() == 71, "{}: {h}", t.name);
        }
        for k in MsgKind::ALL {
            assert!(
                RECORDED.iter().any(|t| t.kind == k),
                "{k:?} is never recorded"
            );
        }
    }

    #[test]
    fn recorder_order_is_unchanged() {
        let names: Vec<&str> = RECORDED.iter().map(|t| t.name).collect();
        assert_eq!(
            names,
            [
                "joint_states",
                "motor_states",
                "fjr/wrench",
                "fjr/wrench_cmd",
                "fjr/torque_cmd",
                "fjr/controller/mode",
                "fjr/controller/state",
                "/diagnostics",
                "/clock",
                "dynamic_joint_states"
            ]
        );
    }

    #[test]
    fn find_accepts_both_spellings() {
        assert_eq!(find("/joint_states"), Some(&JOINT_STATES.info));
        assert_eq!(find("diagnostics"), Some(&DIAGNOSTICS.info));
        assert_eq!(find("/fjr/controller/mode"), Some(&CONTROLLER_MODE.info));
        assert_eq!(find("nope"), None);
    }
}
