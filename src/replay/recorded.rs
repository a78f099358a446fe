//! What a bag recorded of a run, decoded and validated with the same conversions the nodes use
//! (`fjr_msgs::convert`): the plant's states by stamp, the torque commands, the modes and the
//! controller's published terms.
//!
//! The states come from `dynamic_joint_states` (what the controller answers by default) or, per
//! stamp, from `joint_states` + `motor_states` + `fjr/wrench` together (what the plant publishes
//! for users and `state_input: separate_topics` answers; the same values with the same stamps).
//! A bag from `examples/record_bag.py` (rclpy, which has no `control_msgs`) has only the latter.

use super::bag::{resolve, Bag, BagError};
use super::Stamp;
use fjr_core::controller::{Measurement, Mode, Output};
use fjr_core::nalgebra::Vector2;
use fjr_msgs::convert::{
    joint_state_effort, joint_state_pv, mode_from_str, parse_controller_state, plant_measurement,
    wrench_force, BASE_FRAME, JOINT_NAMES,
};
use fjr_msgs::{DynamicJointState, Float64MultiArray, JointState, StringMsg, WrenchStamped};
use fjr_ros::catalogue::{self, TopicInfo};
use std::collections::BTreeMap;
use std::path::Path;

/// One recorded plant state: what the controller measured and the torque the plant applied over
/// the period before it (`motor_states` effort).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedState {
    /// q, q̇, θ, θ̇, f_e.
    pub m: Measurement,
    /// The applied torque τ (None when the source has no motor effort).
    pub tau: Option<Vector2<f64>>,
}

/// Where the states of a recording came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateSource {
    /// `dynamic_joint_states`.
    Dynamic,
    /// `joint_states` + `motor_states` + `fjr/wrench`, matched by stamp.
    Separate,
}

/// A run as a bag recorded it.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The plant's states by stamp (a resent state once).
    pub states: BTreeMap<Stamp, RecordedState>,
    /// Where they came from.
    pub source: StateSource,
    /// The absolute names of the state topics used.
    pub state_topics: Vec<String>,
    /// Every stamp any state topic holds, complete or not (a state whose `joint_states` a recorder
    /// lost still shows on `motor_states`): evidence of states the plant published.
    pub seen_stamps: Vec<Stamp>,
    /// `fjr/torque_cmd`: (stamp of the state answered, τ), in bag order.
    pub commands: Vec<(Stamp, Vector2<f64>)>,
    /// `fjr/controller/mode`, in bag order.
    pub modes: Vec<Mode>,
    /// `fjr/controller/state`: (stamp \[s\], measurement, output), in bag order.
    pub controller_states: Vec<(f64, Measurement, Output)>,
}

/// The topics a replay reads, resolved in `namespace`.
pub struct Topics {
    /// dynamic_joint_states
    pub dynamic: String,
    /// joint_states
    pub joint: String,
    /// motor_states
    pub motor: String,
    /// fjr/wrench
    pub wrench: String,
    /// fjr/torque_cmd
    pub torque_cmd: String,
    /// fjr/controller/mode
    pub mode: String,
    /// fjr/controller/state
    pub state: String,
}

impl Topics {
    /// The names in `namespace`.
    pub fn new(namespace: &str) -> Result<Self, String> {
        let r = |t: &TopicInfo| resolve(t.name, namespace);
        Ok(Topics {
            dynamic: r(&catalogue::DYNAMIC_JOINT_STATES)?,
            joint: r(&catalogue::JOINT_STATES)?,
            motor: r(&catalogue::MOTOR_STATES)?,
            wrench: r(&catalogue::WRENCH)?,
            torque_cmd: r(&catalogue::TORQUE_CMD)?,
            mode: r(&catalogue::CONTROLLER_MODE)?,
            state: r(&catalogue::CONTROLLER_STATE)?,
        })
    }

    /// Every topic a replay may read.
    pub fn all(&self) -> Vec<String> {
        [
            &self.dynamic,
            &self.joint,
            &self.motor,
            &self.wrench,
            &self.torque_cmd,
            &self.mode,
            &self.state,
        ]
        .into_iter()
        .cloned()
        .collect()
    }
}

/// A stamp in ns.
fn ns(t: &fjr_msgs::Time) -> Stamp {
    t.as_nanos()
}

/// The named interface of each joint of a `dynamic_joint_states` sample (the motor effort, which
/// `plant_measurement` does not need), None if absent.
fn joint_interface(m: &DynamicJointState, interface: &str) -> Option<Vector2<f64>> {
    let value = |joint: &str| {
        let i = m.joint_names.iter().position(|n| n == joint)?;
        let v = m.interface_values.get(i)?;
        let j = v.interface_names.iter().position(|n| n == interface)?;
        v.values.get(j).copied().filter(|x| x.is_finite())
    };
    Some(Vector2::new(value(JOINT_NAMES[0])?, value(JOINT_NAMES[1])?))
}

/// Inserts `v` for `stamp` unless a state of that stamp is there (a resent state: the same).
fn first<T>(map: &mut BTreeMap<Stamp, T>, stamp: Stamp, v: T) {
    map.entry(stamp).or_insert(v);
}

impl Recording {
    /// Reads the recording of the nodes in `namespace` from the bag at `path`. Refused (with the
    /// topics it needs) when the bag has no states or, if `need_commands`, no torque commands.
    pub fn read(path: &Path, namespace: &str, need_commands: bool) -> Result<Self, BagError> {
        let topics = Topics::new(namespace).map_err(|reason| BagError {
            path: path.to_path_buf(),
            reason,
        })?;
        let bag = Bag::read(path, &topics.all())?;
        Self::from_bag(&bag, &topics, need_commands)
    }

    /// The recording in `bag`.
    pub fn from_bag(bag: &Bag, t: &Topics, need_commands: bool) -> Result<Self, BagError> {
        let err = |reason: String| BagError {
            path: bag.path.clone(),
            reason,
        };
        for (topic, ty) in [
            (&t.dynamic, "control_msgs/msg/DynamicJointState"),
            (&t.joint, "sensor_msgs/msg/JointState"),
            (&t.motor, "sensor_msgs/msg/JointState"),
            (&t.wrench, "geometry_msgs/msg/WrenchStamped"),
            (&t.torque_cmd, "sensor_msgs/msg/JointState"),
            (&t.mode, "std_msgs/msg/String"),
            (&t.state, "std_msgs/msg/Float64MultiArray"),
        ] {
            bag.check_type(topic, ty)?;
        }
        let separate = bag.has(&t.joint) && bag.has(&t.motor) && bag.has(&t.wrench);
        let needs = || {
            let mut n = format!(
                "{} (or {} + {} + {})",
                t.dynamic, t.joint, t.motor, t.wrench
            );
            if need_commands {
                n.push_str(&format!(" and {}", t.torque_cmd));
            }
            n
        };
        let missing_states = !bag.has(&t.dynamic) && !separate;
        if missing_states || (need_commands && !bag.has(&t.torque_cmd)) {
            let mut what = Vec::new();
            if missing_states {
                what.push("no plant states".to_string());
            }
            if need_commands && !bag.has(&t.torque_cmd) {
                what.push(format!("no messages on {}", t.torque_cmd));
            }
            return Err(err(format!(
                "{}: replay needs {}; the bag has: {}",
                what.join(" and "),
                needs(),
                bag.listing()
            )));
        }
        let bad = |topic: &str, i: usize, e: &dyn std::fmt::Display| {
            err(format!(
                "message {} of {topic} is not a valid fjr message: {e}",
                i + 1
            ))
        };
        let mut states = BTreeMap::new();
        let mut seen = std::collections::BTreeSet::new();
        let (source, state_topics) = if bag.has(&t.dynamic) {
            for (i, (_, m)) in bag
                .decode_all::<DynamicJointState>(&t.dynamic)?
                .iter()
                .enumerate()
            {
                let meas = plant_measurement(m).map_err(|e| bad(&t.dynamic, i, &e))?;
                let tau = joint_interface(m, "motor_effort");
                first(
                    &mut states,
                    ns(&m.header.stamp),
                    RecordedState { m: meas, tau },
                );
            }
            (StateSource::Dynamic, vec![t.dynamic.clone()])
        } else {
            let mut link = BTreeMap::new();
            for (i, (_, m)) in bag.decode_all::<JointState>(&t.joint)?.iter().enumerate() {
                let pv = joint_state_pv(m).map_err(|e| bad(&t.joint, i, &e))?;
                first(&mut link, ns(&m.header.stamp), pv);
            }
            let mut motor = BTreeMap::new();
            for (i, (_, m)) in bag.decode_all::<JointState>(&t.motor)?.iter().enumerate() {
                let pv = joint_state_pv(m).map_err(|e| bad(&t.motor, i, &e))?;
                let tau = joint_state_effort(m).map_err(|e| bad(&t.motor, i, &e))?;
                first(&mut motor, ns(&m.header.stamp), (pv, tau));
            }
            let mut wrench = BTreeMap::new();
            for (i, (_, m)) in bag
                .decode_all::<WrenchStamped>(&t.wrench)?
                .iter()
                .enumerate()
            {
                let f = wrench_force(m, BASE_FRAME).map_err(|e| bad(&t.wrench, i, &e))?;
                first(&mut wrench, ns(&m.header.stamp), f);
            }
            seen.extend(link.keys().chain(motor.keys()).chain(wrench.keys()));
            for (stamp, (q, dq)) in link {
                if let (Some(((theta, dtheta), tau)), Some(f_e)) =
                    (motor.get(&stamp), wrench.get(&stamp))
                {
                    let m = Measurement {
                        q,
                        dq,
                        theta: *theta,
                        dtheta: *dtheta,
                        f_e: *f_e,
                    };
                    states.insert(stamp, RecordedState { m, tau: Some(*tau) });
                }
            }
            (
                StateSource::Separate,
                vec![t.joint.clone(), t.motor.clone(), t.wrench.clone()],
            )
        };
        let mut commands = Vec::new();
        for (i, (_, m)) in bag
            .decode_all::<JointState>(&t.torque_cmd)?
            .iter()
            .enumerate()
        {
            let tau = joint_state_effort(m).map_err(|e| bad(&t.torque_cmd, i, &e))?;
            commands.push((ns(&m.header.stamp), tau));
        }
        let mut modes = Vec::new();
        for (i, (_, m)) in bag.decode_all::<StringMsg>(&t.mode)?.iter().enumerate() {
            let mode = mode_from_str(&m.data)
                .ok_or_else(|| bad(&t.mode, i, &format!("unknown mode '{}'", m.data)))?;
            modes.push(mode);
        }
        let mut controller_states = Vec::new();
        for (i, (_, m)) in bag
            .decode_all::<Float64MultiArray>(&t.state)?
            .iter()
            .enumerate()
        {
            let s = parse_controller_state(m)
                .ok_or_else(|| bad(&t.state, i, &"not fjr's labelled layout"))?;
            controller_states.push(s);
        }
        Ok(Recording {
            states,
            source,
            state_topics,
            seen_stamps: seen.into_iter().collect(),
            commands,
            modes,
            controller_states,
        })
    }
}
