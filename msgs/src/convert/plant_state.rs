//! The plant's whole measurement in one `control_msgs/DynamicJointState` (`dynamic_joint_states`),
//! the way ros2_control's `joint_state_broadcaster` publishes every state interface by name.
//!
//! One sample per period carries what the controller needs (q, q̇, θ, θ̇, f_e), so answering a
//! period takes one DDS sample, not the three of `joint_states`, `motor_states` and `fjr/wrench`
//! (which the plant still publishes for users). The layout:
//!
//! | entry | interfaces |
//! |---|---|
//! | `joint1`, `joint2` | `position`, `velocity`, `effort` (link side, as in `joint_states`: q, q̇, spring torque K(θ−q)); `motor_position`, `motor_velocity`, `motor_effort` (motor side, as in `motor_states`: θ, θ̇, applied τ) |
//! | [`FORCE_SENSOR`] | `force.x`, `force.y`, `force.z`, `torque.x`, `torque.y`, `torque.z` (the tip wrench in `header.frame_id`, the base frame, as in `fjr/wrench`) |
//!
//! Reading it ([`plant_measurement`]) finds entries and interfaces by name, in any order, and
//! ignores entries and interfaces it does not need (a ros2_control robot may publish more); what it
//! needs must be there once, with as many values as names, finite.

use super::{Reject, BASE_FRAME, JOINT_NAMES};
use crate::{DynamicJointState, Header, InterfaceValue, Time};
use fjr_core::controller::Measurement;
use fjr_core::nalgebra::Vector2;

/// The entry of the tip force/torque sensor.
pub const FORCE_SENSOR: &str = "tip_fts_sensor";
/// Each joint's interfaces, in the order the plant publishes them: link side, then motor side.
pub const JOINT_INTERFACES: [&str; 6] = [
    "position",
    "velocity",
    "effort",
    "motor_position",
    "motor_velocity",
    "motor_effort",
];
/// The force sensor's interfaces (ros2_control's force/torque sensor names).
pub const WRENCH_INTERFACES: [&str; 6] = [
    "force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z",
];

/// What the plant publishes on `dynamic_joint_states` for one period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Link positions q \[rad\].
    pub q: Vector2<f64>,
    /// Link velocities q̇ \[rad/s\].
    pub dq: Vector2<f64>,
    /// Spring torques K(θ−q) \[N·m\].
    pub spring: Vector2<f64>,
    /// Motor positions θ \[rad\].
    pub theta: Vector2<f64>,
    /// Motor velocities θ̇ \[rad/s\].
    pub dtheta: Vector2<f64>,
    /// Applied motor torques τ \[N·m\].
    pub tau: Vector2<f64>,
    /// Tip force f_e, base frame \[N\].
    pub f_e: Vector2<f64>,
}

/// The `DynamicJointState` of one period (see the module's table).
pub fn dynamic_joint_state(stamp: Time, s: &PlantState) -> DynamicJointState {
    let names = |list: &[&str]| list.iter().map(|n| n.to_string()).collect::<Vec<_>>();
    let joint = |i: usize| InterfaceValue {
        interface_names: names(&JOINT_INTERFACES),
        values: vec![
            s.q[i],
            s.dq[i],
            s.spring[i],
            s.theta[i],
            s.dtheta[i],
            s.tau[i],
        ],
    };
    DynamicJointState {
        header: Header {
            stamp,
            frame_id: BASE_FRAME.to_string(),
        },
        joint_names: names(&[JOINT_NAMES[0], JOINT_NAMES[1], FORCE_SENSOR]),
        interface_values: vec![
            joint(0),
            joint(1),
            InterfaceValue {
                interface_names: names(&WRENCH_INTERFACES),
                values: vec![s.f_e.x, s.f_e.y, 0.0, 0.0, 0.0, 0.0],
            },
        ],
    }
}

/// The index of the one entry of `list` named `name`.
fn once(list: &[String], name: &str) -> Option<usize> {
    let mut hits = list.iter().enumerate().filter(|(_, n)| *n == name);
    match (hits.next(), hits.next()) {
        (Some((i, _)), None) => Some(i),
        _ => None,
    }
}

/// The value of `interface` of entry `entry`, checked.
fn value(v: &InterfaceValue, entry: &str, interface: &'static str) -> Result<f64, Reject> {
    let i = once(&v.interface_names, interface).ok_or_else(|| Reject::Interface {
        entry: entry.to_string(),
        interface,
    })?;
    let x = v.values[i];
    if !x.is_finite() {
        return Err(Reject::NonFinite {
            field: interface,
            value: x,
        });
    }
    Ok(x)
}

/// The controller's measurement from a `dynamic_joint_states` sample, validated (see the module).
pub fn plant_measurement(m: &DynamicJointState) -> Result<Measurement, Reject> {
    if !m.header.frame_id.is_empty() && m.header.frame_id != BASE_FRAME {
        return Err(Reject::Frame(
            m.header.frame_id.clone(),
            BASE_FRAME.to_string(),
        ));
    }
    if m.interface_values.len() != m.joint_names.len() {
        return Err(Reject::Count {
            field: "interface_values",
            got: m.interface_values.len(),
            expected: m.joint_names.len(),
        });
    }
    let entry = |name: &str| {
        once(&m.joint_names, name)
            .map(|i| &m.interface_values[i])
            .ok_or_else(|| Reject::Entries(m.joint_names.clone()))
    };
    let checked = |name: &str| {
        let v = entry(name)?;
        if v.values.len() != v.interface_names.len() {
            return Err(Reject::Count {
                field: "values",
                got: v.values.len(),
                expected: v.interface_names.len(),
            });
        }
        Ok(v)
    };
    let (j1, j2) = (checked(JOINT_NAMES[0])?, checked(JOINT_NAMES[1])?);
    let pair = |interface: &'static str| {
        Ok::<_, Reject>(Vector2::new(
            value(j1, JOINT_NAMES[0], interface)?,
            value(j2, JOINT_NAMES[1], interface)?,
        ))
    };
    let sensor = checked(FORCE_SENSOR)?;
    // Every value of the sensor must be finite, as for fjr/wrench, used or not.
    if let Some((n, &x)) = sensor
        .interface_names
        .iter()
        .zip(&sensor.values)
        .find(|(_, x)| !x.is_finite())
    {
        let field = WRENCH_INTERFACES
            .iter()
            .find(|w| **w == n.as_str())
            .copied()
            .unwrap_or("force sensor value");
        return Err(Reject::NonFinite { field, value: x });
    }
    Ok(Measurement {
        q: pair(JOINT_INTERFACES[0])?,
        dq: pair(JOINT_INTERFACES[1])?,
        theta: pair(JOINT_INTERFACES[3])?,
        dtheta: pair(JOINT_INTERFACES[4])?,
        f_e: Vector2::new(
            value(sensor, FORCE_SENSOR, WRENCH_INTERFACES[0])?,
            value(sensor, FORCE_SENSOR, WRENCH_INTERFACES[1])?,
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> PlantState {
        let v = |a, b| Vector2::new(a, b);
        PlantState {
            q: v(0.1, 0.2),
            dq: v(0.3, 0.4),
            spring: v(0.5, 0.6),
            theta: v(0.7, 0.8),
            dtheta: v(0.9, 1.0),
            tau: v(1.1, 1.2),
            f_e: v(1.3, -1.4),
        }
    }

    fn measured(s: &PlantState) -> Measurement {
        Measurement {
            q: s.q,
            dq: s.dq,
            theta: s.theta,
            dtheta: s.dtheta,
            f_e: s.f_e,
        }
    }

    #[test]
    fn round_trips_and_reads_any_order_ignoring_extras() {
        let s = sample();
        let mut m = dynamic_joint_state(Time::from_nanos(5), &s);
        assert_eq!(m.header.stamp, Time::from_nanos(5));
        assert_eq!(m.joint_names, ["joint1", "joint2", FORCE_SENSOR]);
        assert_eq!(plant_measurement(&m), Ok(measured(&s)));
        // Entries and interfaces in another order, plus a gripper and an extra interface.
        m.joint_names.reverse();
        m.interface_values.reverse();
        m.interface_values[1].interface_names.reverse();
        m.interface_values[1].values.reverse();
        m.joint_names.push("gripper".into());
        m.interface_values.push(InterfaceValue {
            interface_names: vec!["position".into()],
            values: vec![f64::NAN],
        });
        m.interface_values[0]
            .interface_names
            .push("temperature".into());
        m.interface_values[0].values.push(40.0);
        assert_eq!(plant_measurement(&m), Ok(measured(&s)));
        m.header.frame_id.clear();
        assert!(
            plant_measurement(&m).is_ok(),
            "an empty frame is the base frame"
        );
    }

    #[test]
    fn bad_samples_are_rejected_with_reasons() {
        let good = dynamic_joint_state(Time::ZERO, &sample());
        let bad = |f: &dyn Fn(&mut DynamicJointState)| {
            let mut m = good.clone();
            f(&mut m);
            plant_measurement(&m).unwrap_err()
        };
        assert!(matches!(
            bad(&|m| m.joint_names[1] = "joint1".into()),
            Reject::Entries(_)
        ));
        assert!(matches!(
            bad(&|m| m.joint_names[2] = "other".into()),
            Reject::Entries(_)
        ));
        assert_eq!(
            bad(&|m| {
                m.interface_values.pop();
            }),
            Reject::Count {
                field: "interface_values",
                got: 2,
                expected: 3
            }
        );
        assert_eq!(
            bad(&|m| {
                m.interface_values[0].values.pop();
            }),
            Reject::Count {
                field: "values",
                got: 5,
                expected: 6
            }
        );
        assert_eq!(
            bad(&|m| m.interface_values[1].interface_names[3] = "motor_pos".into()),
            Reject::Interface {
                entry: "joint2".into(),
                interface: "motor_position"
            }
        );
        assert_eq!(
            bad(&|m| m.interface_values[0].interface_names[1] = "position".into()),
            Reject::Interface {
                entry: "joint1".into(),
                interface: "position"
            },
            "an interface twice is ambiguous"
        );
        assert!(matches!(
            bad(&|m| m.interface_values[0].values[4] = f64::INFINITY),
            Reject::NonFinite {
                field: "motor_velocity",
                ..
            }
        ));
        assert!(matches!(
            bad(&|m| m.interface_values[2].values[5] = f64::NAN),
            Reject::NonFinite {
                field: "torque.z",
                ..
            }
        ));
        assert!(matches!(
            bad(&|m| m.header.frame_id = "tool0".into()),
            Reject::Frame(..)
        ));
        // Every reason reads as a sentence naming what is wrong.
        let e = bad(&|m| m.interface_values[1].interface_names[3] = "x".into());
        assert_eq!(
            e.to_string(),
            "entry 'joint2' has no interface 'motor_position' (or has it twice)"
        );
    }
}
