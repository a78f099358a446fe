//! Conversions between the wire types and the core types, with validation.
//!
//! Incoming messages are checked here, once: wrong joint names, wrong lengths and non-finite
//! values are a [`Reject`], never integrated. The core never sees a wire type.

use crate::{Float64MultiArray, Header, JointState, Time, Vector3, Wrench, WrenchStamped};
use fjr_core::controller::{Measurement, Mode, Output};
use fjr_core::nalgebra::Vector2;

mod plant_state;
pub use plant_state::{
    dynamic_joint_state, plant_measurement, PlantState, FORCE_SENSOR, JOINT_INTERFACES,
    WRENCH_INTERFACES,
};

/// The frame of positions and wrenches (REP-103 base frame); an empty frame_id is taken to mean it.
pub const BASE_FRAME: &str = "base_link";

/// The joint names fjr publishes and expects, in order.
pub const JOINT_NAMES: [&str; 2] = ["joint1", "joint2"];

/// Why an incoming message was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Reject {
    /// The `name` field does not list joint1 and joint2 exactly once each.
    #[error("joint names {0:?}: expected [\"joint1\", \"joint2\"] (any order) or empty")]
    Names(Vec<String>),
    /// A field has the wrong number of entries.
    #[error("field '{field}' has {got} entries, expected 2")]
    Length {
        /// The field.
        field: &'static str,
        /// Its length.
        got: usize,
    },
    /// A value is NaN or infinite.
    #[error("field '{field}' holds a non-finite value {value}")]
    NonFinite {
        /// The field.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// The wrench is expressed in a frame we cannot transform from.
    #[error("wrench frame_id '{0}': expected the base frame ('' or '{1}')")]
    Frame(String, String),
    /// A `dynamic_joint_states` sample does not name joint1, joint2 and the force sensor once each.
    #[error("entries {0:?}: expected \"joint1\", \"joint2\" and \"{FORCE_SENSOR}\" once each")]
    Entries(Vec<String>),
    /// An entry of a `dynamic_joint_states` sample lacks an interface fjr needs.
    #[error("entry '{entry}' has no interface '{interface}' (or has it twice)")]
    Interface {
        /// The joint or sensor.
        entry: String,
        /// The interface.
        interface: &'static str,
    },
    /// Two fields that must be as long as each other are not.
    #[error("field '{field}' has {got} entries, expected {expected}")]
    Count {
        /// The field.
        field: &'static str,
        /// Its length.
        got: usize,
        /// The length of the field it goes with.
        expected: usize,
    },
}

/// Index map from message order to joint order: `perm[i]` is the message index of joint i+1.
fn permutation(names: &[String]) -> Result<[usize; 2], Reject> {
    if names.is_empty() {
        return Ok([0, 1]);
    }
    let find = |n: &str| names.iter().position(|x| x == n);
    match (find(JOINT_NAMES[0]), find(JOINT_NAMES[1])) {
        (Some(a), Some(b)) if names.len() == 2 => Ok([a, b]),
        _ => Err(Reject::Names(names.to_vec())),
    }
}

fn pick(field: &'static str, v: &[f64], perm: [usize; 2]) -> Result<Vector2<f64>, Reject> {
    if v.len() != 2 {
        return Err(Reject::Length {
            field,
            got: v.len(),
        });
    }
    let out = Vector2::new(v[perm[0]], v[perm[1]]);
    if let Some(&value) = out.iter().find(|x| !x.is_finite()) {
        return Err(Reject::NonFinite { field, value });
    }
    Ok(out)
}

/// Position and velocity of a JointState (joint_states or motor_states), validated.
pub fn joint_state_pv(js: &JointState) -> Result<(Vector2<f64>, Vector2<f64>), Reject> {
    let perm = permutation(&js.name)?;
    Ok((
        pick("position", &js.position, perm)?,
        pick("velocity", &js.velocity, perm)?,
    ))
}

/// The effort of a JointState (a torque command), validated.
pub fn joint_state_effort(js: &JointState) -> Result<Vector2<f64>, Reject> {
    pick("effort", &js.effort, permutation(&js.name)?)
}

/// A JointState for fjr's two joints.
pub fn joint_state(
    stamp: Time,
    position: &Vector2<f64>,
    velocity: &Vector2<f64>,
    effort: &Vector2<f64>,
) -> JointState {
    JointState {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        name: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
        position: position.as_slice().to_vec(),
        velocity: velocity.as_slice().to_vec(),
        effort: effort.as_slice().to_vec(),
    }
}

/// A torque command: effort = τ; position and velocity empty (JointState convention for "unset").
pub fn torque_command(stamp: Time, tau: &Vector2<f64>) -> JointState {
    JointState {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        name: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
        position: Vec::new(),
        velocity: Vec::new(),
        effort: tau.as_slice().to_vec(),
    }
}

/// The planar tip force of a WrenchStamped (x, y of `force`), validated. `base_frame` is the
/// frame fjr works in; an empty frame_id is taken to mean it.
pub fn wrench_force(w: &WrenchStamped, base_frame: &str) -> Result<Vector2<f64>, Reject> {
    if !w.header.frame_id.is_empty() && w.header.frame_id != base_frame {
        return Err(Reject::Frame(
            w.header.frame_id.clone(),
            base_frame.to_string(),
        ));
    }
    let f = &w.wrench.force;
    let t = &w.wrench.torque;
    for (field, value) in [
        ("force.x", f.x),
        ("force.y", f.y),
        ("force.z", f.z),
        ("torque.x", t.x),
        ("torque.y", t.y),
        ("torque.z", t.z),
    ] {
        if !value.is_finite() {
            return Err(Reject::NonFinite { field, value });
        }
    }
    Ok(Vector2::new(f.x, f.y))
}

/// A WrenchStamped carrying a planar tip force.
pub fn wrench_stamped(stamp: Time, frame: &str, f: &Vector2<f64>) -> WrenchStamped {
    WrenchStamped {
        header: Header {
            stamp,
            frame_id: frame.to_string(),
        },
        wrench: Wrench {
            force: Vector3::new(f.x, f.y, 0.0),
            torque: Vector3::default(),
        },
    }
}

/// Mode code in the controller state array: 0 compliance, 1 transition, 2 vibration suppression.
pub fn mode_code(m: Mode) -> f64 {
    match m {
        Mode::Compliance => 0.0,
        Mode::Transition => 1.0,
        Mode::VibrationSuppression => 2.0,
    }
}

/// The mode of a [`mode_code`]: the exact codes only (NaN, 0.7 or -0.9 are no mode, where a
/// cast to an integer would read them as 0, compliance).
pub fn mode_from_code(c: f64) -> Option<Mode> {
    [
        Mode::Compliance,
        Mode::Transition,
        Mode::VibrationSuppression,
    ]
    .into_iter()
    .find(|m| mode_code(*m) == c)
}

/// Mode from its topic string ([`Mode::as_str`]'s spellings, the one list in `Mode`).
pub fn mode_from_str(s: &str) -> Option<Mode> {
    Mode::parse(s)
}

/// The labels of `fjr/controller/state`, in order, with their lengths.
pub const STATE_FIELDS: &[(&str, usize)] = &[
    ("stamp", 1),
    ("q", 2),
    ("dq", 2),
    ("theta", 2),
    ("dtheta", 2),
    ("f_e", 2),
    ("tau", 2),
    ("mode", 1),
    ("omega", 1),
    ("omega_raw", 1),
    ("beta", 1),
    ("e_q", 2),
    ("s", 2),
    ("theta_d", 2),
    ("theta_hat_d", 2),
    ("e_o", 2),
    ("e_s", 2),
    ("p_q", 3),
    ("p_theta", 4),
    ("p_theta_o", 4),
    ("tau_unsaturated", 2),
];

/// `fjr/controller/state`: the measurement, the output and every internal term, labelled.
pub fn controller_state(stamp: Time, m: &Measurement, out: &Output) -> Float64MultiArray {
    let t = &out.terms;
    Float64MultiArray::labelled([
        ("stamp", vec![stamp.as_secs_f64()]),
        ("q", m.q.as_slice().to_vec()),
        ("dq", m.dq.as_slice().to_vec()),
        ("theta", m.theta.as_slice().to_vec()),
        ("dtheta", m.dtheta.as_slice().to_vec()),
        ("f_e", m.f_e.as_slice().to_vec()),
        ("tau", out.tau.as_slice().to_vec()),
        ("mode", vec![mode_code(out.mode)]),
        ("omega", vec![t.omega]),
        ("omega_raw", vec![t.omega_raw]),
        ("beta", vec![t.beta]),
        ("e_q", t.e_q.as_slice().to_vec()),
        ("s", t.s.as_slice().to_vec()),
        ("theta_d", t.theta_d.as_slice().to_vec()),
        ("theta_hat_d", t.theta_hat_d.as_slice().to_vec()),
        ("e_o", t.e_o.as_slice().to_vec()),
        ("e_s", t.e_s.as_slice().to_vec()),
        ("p_q", t.p_q.as_slice().to_vec()),
        ("p_theta", t.p_theta.as_slice().to_vec()),
        ("p_theta_o", t.p_theta_o.as_slice().to_vec()),
        ("tau_unsaturated", t.tau_unsaturated.as_slice().to_vec()),
    ])
}

/// Reads back what [`controller_state`] wrote: (stamp seconds, measurement, output). `None` when the
/// layout is not fjr's, the mode code is none of [`mode_code`]'s, or a value is NaN or infinite
/// (fjr's controller publishes finite values only).
pub fn parse_controller_state(a: &Float64MultiArray) -> Option<(f64, Measurement, Output)> {
    if a.data.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let f = |l: &str| a.labelled_field(l);
    let v2 = |l: &str| {
        f(l).filter(|v| v.len() == 2)
            .map(Vector2::from_column_slice)
    };
    let s1 = |l: &str| f(l).and_then(|v| v.first().copied());
    let m = Measurement {
        q: v2("q")?,
        dq: v2("dq")?,
        theta: v2("theta")?,
        dtheta: v2("dtheta")?,
        f_e: v2("f_e")?,
    };
    let mut terms = fjr_core::controller::Terms {
        omega: s1("omega")?,
        omega_raw: s1("omega_raw")?,
        beta: s1("beta")?,
        e_q: v2("e_q")?,
        s: v2("s")?,
        theta_d: v2("theta_d")?,
        theta_hat_d: v2("theta_hat_d")?,
        e_o: v2("e_o")?,
        e_s: v2("e_s")?,
        tau_unsaturated: v2("tau_unsaturated")?,
        ..Default::default()
    };
    terms.p_q = fjr_core::nalgebra::Vector3::from_column_slice(f("p_q").filter(|v| v.len() == 3)?);
    terms.p_theta =
        fjr_core::nalgebra::Vector4::from_column_slice(f("p_theta").filter(|v| v.len() == 4)?);
    terms.p_theta_o =
        fjr_core::nalgebra::Vector4::from_column_slice(f("p_theta_o").filter(|v| v.len() == 4)?);
    let tau = v2("tau")?;
    terms.saturated = [
        tau.x != terms.tau_unsaturated.x,
        tau.y != terms.tau_unsaturated.y,
    ];
    let out = Output {
        tau,
        mode: mode_from_code(s1("mode")?)?,
        terms,
    };
    Some((s1("stamp")?, m, out))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn js(names: &[&str], pos: Vec<f64>) -> JointState {
        JointState {
            name: names.iter().map(|s| s.to_string()).collect(),
            position: pos,
            velocity: vec![0.1, 0.2],
            ..Default::default()
        }
    }

    #[test]
    fn names_in_any_order_are_mapped() {
        let (p, v) = joint_state_pv(&js(&["joint2", "joint1"], vec![2.0, 1.0])).unwrap();
        assert_eq!(p, Vector2::new(1.0, 2.0));
        assert_eq!(v, Vector2::new(0.2, 0.1));
        assert!(joint_state_pv(&js(&[], vec![1.0, 2.0])).is_ok());
    }

    #[test]
    fn bad_messages_are_rejected_with_reasons() {
        assert!(matches!(
            joint_state_pv(&js(&["a", "b"], vec![1.0, 2.0])),
            Err(Reject::Names(_))
        ));
        assert!(matches!(
            joint_state_pv(&js(&["joint1", "joint1"], vec![1.0, 2.0])),
            Err(Reject::Names(_))
        ));
        assert!(matches!(
            joint_state_pv(&js(&["joint1", "joint2", "joint3"], vec![1.0, 2.0, 3.0])),
            Err(Reject::Names(_))
        ));
        assert_eq!(
            joint_state_pv(&js(&[], vec![1.0])),
            Err(Reject::Length {
                field: "position",
                got: 1
            })
        );
        let e = joint_state_pv(&js(&[], vec![1.0, f64::NAN])).unwrap_err();
        assert!(
            matches!(
                e,
                Reject::NonFinite {
                    field: "position",
                    ..
                }
            ),
            "{e}"
        );
        let cmd = torque_command(Time::ZERO, &Vector2::new(1.0, f64::INFINITY));
        assert!(joint_state_effort(&cmd).is_err());
        let mut w = wrench_stamped(Time::ZERO, "base_link", &Vector2::new(1.0, 2.0));
        assert_eq!(
            wrench_force(&w, "base_link").unwrap(),
            Vector2::new(1.0, 2.0)
        );
        w.header.frame_id = "tool0".into();
        assert!(matches!(
            wrench_force(&w, "base_link"),
            Err(Reject::Frame(..))
        ));
        w.header.frame_id = String::new();
        w.wrench.torque.z = f64::NAN;
        assert!(wrench_force(&w, "base_link").is_err());
    }

    #[test]
    fn controller_state_round_trips() {
        let m = Measurement {
            q: Vector2::new(0.1, 0.2),
            dq: Vector2::new(0.3, 0.4),
            theta: Vector2::new(0.5, 0.6),
            dtheta: Vector2::new(0.7, 0.8),
            f_e: Vector2::new(1.5, -2.0),
        };
        let mut out = Output {
            tau: Vector2::new(3.0, 30.0),
            mode: Mode::Transition,
            terms: Default::default(),
        };
        out.terms.omega = 0.4;
        out.terms.tau_unsaturated = Vector2::new(3.0, 45.0);
        out.terms.p_q = fjr_core::nalgebra::Vector3::new(1.0, 2.0, 3.0);
        let a = controller_state(Time::from_secs_f64(1.25), &m, &out);
        assert_eq!(
            a.data.len(),
            STATE_FIELDS.iter().map(|(_, n)| n).sum::<usize>()
        );
        for (d, (label, n)) in a.layout.dim.iter().zip(STATE_FIELDS) {
            assert_eq!((d.label.as_str(), d.size as usize), (*label, *n));
        }
        let (t, m2, o2) = parse_controller_state(&a).unwrap();
        assert_eq!(t, 1.25);
        assert_eq!(m2, m);
        assert_eq!(o2.tau, out.tau);
        assert_eq!(o2.mode, out.mode);
        assert_eq!(o2.terms.saturated, [false, true]);
        assert_eq!(o2.terms.p_q, out.terms.p_q);
    }
}
