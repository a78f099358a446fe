//! Property tests of the wire-to-core conversions (issue 8, "Bad input"): arbitrary messages
//! (names in any order, duplicated, missing or foreign; any lengths; NaN, ±Inf, 1e300) never
//! panic; what is accepted is finite and mapped to the right joint by name; a valid message
//! round-trips through the builders; every refusal is a non-empty message naming the field or
//! the entry.

use fjr_core::controller::{Measurement, Mode, Output, Terms};
use fjr_core::nalgebra::{Vector2, Vector3, Vector4};
use fjr_msgs::convert::{
    controller_state, dynamic_joint_state, joint_state, joint_state_effort, joint_state_pv,
    mode_code, mode_from_code, parse_controller_state, plant_measurement, torque_command,
    wrench_force, wrench_stamped, PlantState, Reject, BASE_FRAME, FORCE_SENSOR, JOINT_INTERFACES,
    JOINT_NAMES, STATE_FIELDS, WRENCH_INTERFACES,
};
use fjr_msgs::{
    DynamicJointState, Float64MultiArray, Header, InterfaceValue, JointState, MultiArrayDimension,
    Time, Vector3 as WireVector3, Wrench, WrenchStamped,
};
use proptest::prelude::*;
use proptest::test_runner::Config;

/// Moderate case counts: the file runs in a few seconds (`PROPTEST_CASES=20000` searches deeper).
fn cases(n: u32) -> Config {
    Config {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(n),
        failure_persistence: None,
        ..Config::default()
    }
}

/// Doubles that matter: ordinary, huge but finite, non-finite, zeros.
fn any_f64() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        4 => -10.0..10.0f64,
        2 => any::<f64>(),
        2 => prop::sample::select(vec![
            0.0, -0.0, 1e300, -1e300, f64::MAX, f64::MIN_POSITIVE, f64::NAN, f64::INFINITY,
            f64::NEG_INFINITY,
        ]),
    ]
}

/// Finite doubles, extremes included: what a valid message may carry.
fn finite_f64() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        4 => -10.0..10.0f64,
        1 => prop::sample::select(vec![0.0, -0.0, 1e300, -1e300, f64::MAX, f64::MIN_POSITIVE]),
    ]
}

fn v2(s: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = Vector2<f64>> {
    (s.clone(), s).prop_map(|(a, b)| Vector2::new(a, b))
}

fn values(n: std::ops::Range<usize>) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(any_f64(), n)
}

/// A name from a pool of the right, the near and the foreign, or any string.
fn name(pool: &'static [&'static str]) -> impl Strategy<Value = String> {
    prop_oneof![
        5 => prop::sample::select(pool).prop_map(String::from),
        1 => "\\PC{0,10}",
    ]
}

const JOINT_POOL: &[&str] = &[
    "joint1", "joint2", "joint1", "joint2", "joint3", "Joint1", "", "joint1 ",
];

fn stamp() -> impl Strategy<Value = Time> {
    (any::<i32>(), any::<u32>()).prop_map(|(sec, nanosec)| Time { sec, nanosec })
}

fn any_joint_state() -> impl Strategy<Value = JointState> {
    (
        stamp(),
        prop::collection::vec(name(JOINT_POOL), 0..4),
        values(0..4),
        values(0..4),
        values(0..4),
    )
        .prop_map(|(stamp, name, position, velocity, effort)| JointState {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            name,
            position,
            velocity,
            effort,
        })
}

/// The message index of joint i+1, as the spec says: names empty (message order) or exactly
/// joint1 and joint2 once each, in any order.
fn expected_perm(names: &[String]) -> Option<[usize; 2]> {
    if names.is_empty() {
        return Some([0, 1]);
    }
    let once = |n: &str| {
        let hits: Vec<usize> = (0..names.len()).filter(|&i| names[i] == n).collect();
        (hits.len() == 1).then(|| hits[0])
    };
    match (names.len(), once(JOINT_NAMES[0]), once(JOINT_NAMES[1])) {
        (2, Some(a), Some(b)) => Some([a, b]),
        _ => None,
    }
}

/// The field's value by joint, if it has two entries, both finite.
fn expected_pick(v: &[f64], perm: [usize; 2]) -> Option<Vector2<f64>> {
    (v.len() == 2)
        .then(|| Vector2::new(v[perm[0]], v[perm[1]]))
        .filter(|x| x.iter().all(|x| x.is_finite()))
}

/// A refusal is a sentence that names what is wrong: the field, the entry or the names.
fn assert_named(e: &Reject) -> Result<(), TestCaseError> {
    let m = e.to_string();
    prop_assert!(!m.trim().is_empty());
    let what: Vec<String> = match e {
        Reject::Names(n) => vec!["joint names".into(), format!("{n:?}")],
        Reject::Length { field, .. }
        | Reject::NonFinite { field, .. }
        | Reject::Count { field, .. } => vec![format!("'{field}'")],
        Reject::Frame(f, _) => vec![format!("'{f}'")],
        Reject::Entries(n) => vec!["entries".into(), format!("{n:?}")],
        Reject::Interface { entry, interface } => {
            vec![format!("'{entry}'"), format!("'{interface}'")]
        }
    };
    for w in what {
        prop_assert!(m.contains(&w), "{:?} does not name {:?}", m, w);
    }
    Ok(())
}

fn all_finite(v: &[&Vector2<f64>]) -> bool {
    v.iter().all(|x| x.iter().all(|x| x.is_finite()))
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

fn plant_state() -> impl Strategy<Value = PlantState> {
    let f = || v2(finite_f64());
    (f(), f(), f(), f(), f(), f(), f()).prop_map(|(q, dq, spring, theta, dtheta, tau, f_e)| {
        PlantState {
            q,
            dq,
            spring,
            theta,
            dtheta,
            tau,
            f_e,
        }
    })
}

/// One change to a valid `dynamic_joint_states` sample.
#[derive(Debug, Clone)]
enum Edit {
    /// Swap two entries (names and values together).
    SwapEntries(usize, usize),
    /// Swap two interfaces of an entry (names and values together).
    SwapInterfaces(usize, usize, usize),
    /// Set one value.
    Value(usize, usize, f64),
    /// Rename an entry.
    RenameEntry(usize, String),
    /// Rename an interface.
    RenameInterface(usize, usize, String),
    /// Drop an entry's name (not its values), or its values (not its name).
    DropEntryName(usize),
    DropEntryValues(usize),
    /// Drop an interface name, or a value.
    DropInterfaceName(usize, usize),
    DropValue(usize, usize),
    /// Append a foreign entry.
    Extra(String, Vec<String>, Vec<f64>),
    /// Another frame.
    Frame(String),
}

fn edit() -> impl Strategy<Value = Edit> {
    let i = || 0..4usize;
    let j = || 0..7usize;
    let entry_pool: &'static [&'static str] =
        &["joint1", "joint2", FORCE_SENSOR, "gripper", "", "joint3"];
    let iface_pool: &'static [&'static str] = &[
        "position",
        "velocity",
        "effort",
        "motor_position",
        "motor_velocity",
        "motor_effort",
        "force.x",
        "force.y",
        "force.z",
        "torque.x",
        "torque.y",
        "torque.z",
        "temperature",
    ];
    prop_oneof![
        (i(), i()).prop_map(|(a, b)| Edit::SwapEntries(a, b)),
        (i(), j(), j()).prop_map(|(e, a, b)| Edit::SwapInterfaces(e, a, b)),
        (i(), j(), any_f64()).prop_map(|(e, k, x)| Edit::Value(e, k, x)),
        (i(), name(entry_pool)).prop_map(|(e, n)| Edit::RenameEntry(e, n)),
        (i(), j(), name(iface_pool)).prop_map(|(e, k, n)| Edit::RenameInterface(e, k, n)),
        i().prop_map(Edit::DropEntryName),
        i().prop_map(Edit::DropEntryValues),
        (i(), j()).prop_map(|(e, k)| Edit::DropInterfaceName(e, k)),
        (i(), j()).prop_map(|(e, k)| Edit::DropValue(e, k)),
        (
            name(entry_pool),
            prop::collection::vec(name(iface_pool), 0..3),
            values(0..3)
        )
            .prop_map(|(n, i, v)| Edit::Extra(n, i, v)),
        prop::sample::select(vec!["", BASE_FRAME, "tool0", "world"])
            .prop_map(|f| Edit::Frame(f.into())),
    ]
}

fn apply(m: &mut DynamicJointState, e: &Edit) {
    let n = m.joint_names.len().min(m.interface_values.len());
    match e.clone() {
        Edit::SwapEntries(a, b) if a < n && b < n => {
            m.joint_names.swap(a, b);
            m.interface_values.swap(a, b);
        }
        Edit::SwapInterfaces(e, a, b) if e < m.interface_values.len() => {
            let v = &mut m.interface_values[e];
            let k = v.interface_names.len().min(v.values.len());
            if a < k && b < k {
                v.interface_names.swap(a, b);
                v.values.swap(a, b);
            }
        }
        Edit::Value(e, k, x) => {
            if let Some(v) = m
                .interface_values
                .get_mut(e)
                .and_then(|v| v.values.get_mut(k))
            {
                *v = x;
            }
        }
        Edit::RenameEntry(e, s) => {
            if let Some(n) = m.joint_names.get_mut(e) {
                *n = s;
            }
        }
        Edit::RenameInterface(e, k, s) => {
            if let Some(n) = m
                .interface_values
                .get_mut(e)
                .and_then(|v| v.interface_names.get_mut(k))
            {
                *n = s;
            }
        }
        Edit::DropEntryName(e) if e < m.joint_names.len() => {
            m.joint_names.remove(e);
        }
        Edit::DropEntryValues(e) if e < m.interface_values.len() => {
            m.interface_values.remove(e);
        }
        Edit::DropInterfaceName(e, k) => {
            if let Some(v) = m.interface_values.get_mut(e) {
                if k < v.interface_names.len() {
                    v.interface_names.remove(k);
                }
            }
        }
        Edit::DropValue(e, k) => {
            if let Some(v) = m.interface_values.get_mut(e) {
                if k < v.values.len() {
                    v.values.remove(k);
                }
            }
        }
        Edit::Extra(n, interface_names, values) => {
            m.joint_names.push(n);
            m.interface_values.push(InterfaceValue {
                interface_names,
                values,
            });
        }
        Edit::Frame(f) => m.header.frame_id = f,
        _ => {}
    }
}

/// The index of the one entry of `list` named `name`.
fn once(list: &[String], name: &str) -> Option<usize> {
    let hits: Vec<usize> = (0..list.len()).filter(|&i| list[i] == name).collect();
    (hits.len() == 1).then(|| hits[0])
}

/// What the spec (plant_state.rs's module docs) says a sample means: None if it must be refused.
fn expected_measurement(m: &DynamicJointState) -> Option<Measurement> {
    if !(m.header.frame_id.is_empty() || m.header.frame_id == BASE_FRAME) {
        return None;
    }
    if m.interface_values.len() != m.joint_names.len() {
        return None;
    }
    let entry = |name: &str| {
        let v = &m.interface_values[once(&m.joint_names, name)?];
        (v.values.len() == v.interface_names.len()).then_some(v)
    };
    let (j1, j2, fs) = (
        entry(JOINT_NAMES[0])?,
        entry(JOINT_NAMES[1])?,
        entry(FORCE_SENSOR)?,
    );
    if fs.values.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let get = |v: &InterfaceValue, i: &str| {
        let x = v.values[once(&v.interface_names, i)?];
        x.is_finite().then_some(x)
    };
    let pair = |i: &str| Some(Vector2::new(get(j1, i)?, get(j2, i)?));
    Some(Measurement {
        q: pair(JOINT_INTERFACES[0])?,
        dq: pair(JOINT_INTERFACES[1])?,
        theta: pair(JOINT_INTERFACES[3])?,
        dtheta: pair(JOINT_INTERFACES[4])?,
        f_e: Vector2::new(
            get(fs, WRENCH_INTERFACES[0])?,
            get(fs, WRENCH_INTERFACES[1])?,
        ),
    })
}

fn output() -> impl Strategy<Value = (Measurement, Output)> {
    let f = || v2(finite_f64());
    let m = (f(), f(), f(), f(), f()).prop_map(|(q, dq, theta, dtheta, f_e)| Measurement {
        q,
        dq,
        theta,
        dtheta,
        f_e,
    });
    let scalars = (finite_f64(), finite_f64(), finite_f64());
    let vectors = (f(), f(), f(), f(), f(), f());
    let params = (
        prop::collection::vec(finite_f64(), 3),
        prop::collection::vec(finite_f64(), 8),
    );
    let mode = prop::sample::select(vec![
        Mode::Compliance,
        Mode::Transition,
        Mode::VibrationSuppression,
    ]);
    (m, f(), f(), mode, scalars, vectors, params).prop_map(
        |(m, tau, tau_u, mode, (omega, omega_raw, beta), (e_q, s, td, thd, e_o, e_s), (pq, pt))| {
            // Half the time unsaturated: τ = τ_unsaturated.
            let tau_unsaturated = if omega > 0.0 { tau } else { tau_u };
            let terms = Terms {
                omega,
                omega_raw,
                beta,
                e_q,
                s,
                theta_d: td,
                theta_hat_d: thd,
                e_o,
                e_s,
                p_q: Vector3::from_column_slice(&pq),
                p_theta: Vector4::from_column_slice(&pt[..4]),
                p_theta_o: Vector4::from_column_slice(&pt[4..]),
                tau_unsaturated,
                saturated: [tau.x != tau_unsaturated.x, tau.y != tau_unsaturated.y],
            };
            (m, Output { tau, mode, terms })
        },
    )
}

fn any_multi_array() -> impl Strategy<Value = Float64MultiArray> {
    let labels: Vec<&'static str> = STATE_FIELDS
        .iter()
        .map(|(l, _)| *l)
        .chain(["", "other"])
        .collect();
    let dim = (
        prop::sample::select(labels),
        0..5u32,
        prop_oneof![4 => Just(None), 1 => (0..5u32).prop_map(Some)],
    )
        .prop_map(|(label, size, stride)| MultiArrayDimension {
            label: label.into(),
            size,
            stride: stride.unwrap_or(size),
        });
    (
        prop::collection::vec(dim, 0..25),
        prop_oneof![4 => Just(0u32), 1 => any::<u32>()],
        prop_oneof![3 => Just(None), 1 => values(0..60).prop_map(Some)],
    )
        .prop_map(|(dim, data_offset, data)| {
            let n: usize = dim.iter().map(|d| d.size as usize).sum();
            let mut a = Float64MultiArray::default();
            a.layout.dim = dim;
            a.layout.data_offset = data_offset;
            a.data = data.unwrap_or_else(|| (0..n).map(|i| i as f64 * 0.5).collect());
            a
        })
}

proptest! {
    #![proptest_config(cases(500))]

    /// `joint_states`, `motor_states` and torque commands: any names, lengths and values.
    #[test]
    fn joint_states_are_read_by_name_or_refused(js in any_joint_state()) {
        let pv = joint_state_pv(&js);
        let effort = joint_state_effort(&js);
        let perm = expected_perm(&js.name);
        let want_pv = perm.and_then(|p| Some((expected_pick(&js.position, p)?, expected_pick(&js.velocity, p)?)));
        let want_effort = perm.and_then(|p| expected_pick(&js.effort, p));
        match &pv {
            Ok((p, v)) => {
                prop_assert!(all_finite(&[p, v]));
                prop_assert_eq!(Some((*p, *v)), want_pv);
            }
            Err(e) => {
                prop_assert_eq!(want_pv, None, "refused a valid message: {}", e);
                assert_named(e)?;
                if perm.is_none() {
                    prop_assert!(matches!(e, Reject::Names(_)), "{}", e);
                }
            }
        }
        match &effort {
            Ok(t) => {
                prop_assert!(all_finite(&[t]));
                prop_assert_eq!(Some(*t), want_effort);
            }
            Err(e) => {
                prop_assert_eq!(want_effort, None, "refused a valid command: {}", e);
                assert_named(e)?;
            }
        }
    }

    /// A valid message round-trips through the builders, in joint order or reordered by name.
    #[test]
    fn joint_states_round_trip(
        t in stamp(), p in v2(finite_f64()), v in v2(finite_f64()), e in v2(finite_f64()),
        reorder in any::<bool>(),
    ) {
        let mut js = joint_state(t, &p, &v, &e);
        let mut cmd = torque_command(t, &e);
        if reorder {
            for m in [&mut js, &mut cmd] {
                m.name.reverse();
                m.position.reverse();
                m.velocity.reverse();
                m.effort.reverse();
            }
        }
        prop_assert_eq!(js.header.stamp, t);
        prop_assert_eq!(joint_state_pv(&js), Ok((p, v)));
        prop_assert_eq!(joint_state_effort(&js), Ok(e));
        prop_assert_eq!(joint_state_effort(&cmd), Ok(e));
        // A command has no position: asking for one is a length error naming the field.
        prop_assert_eq!(joint_state_pv(&cmd), Err(Reject::Length { field: "position", got: 0 }));
    }

    /// `fjr/wrench` and `fjr/wrench_cmd`: any frame, any six values.
    #[test]
    fn wrenches_are_finite_or_refused(
        frame in name(&["", BASE_FRAME, "tool0", "base_link "]),
        w in prop::collection::vec(any_f64(), 6),
        t in stamp(),
    ) {
        let msg = WrenchStamped {
            header: Header { stamp: t, frame_id: frame.clone() },
            wrench: Wrench {
                force: WireVector3::new(w[0], w[1], w[2]),
                torque: WireVector3::new(w[3], w[4], w[5]),
            },
        };
        let ok = (frame.is_empty() || frame == BASE_FRAME) && w.iter().all(|x| x.is_finite());
        match wrench_force(&msg, BASE_FRAME) {
            Ok(f) => {
                prop_assert!(ok);
                prop_assert_eq!(f, Vector2::new(w[0], w[1]));
            }
            Err(e) => {
                prop_assert!(!ok, "refused a valid wrench: {}", e);
                assert_named(&e)?;
            }
        }
    }

    #[test]
    fn wrenches_round_trip(f in v2(finite_f64()), t in stamp(), empty_frame in any::<bool>()) {
        let frame = if empty_frame { "" } else { BASE_FRAME };
        let w = wrench_stamped(t, frame, &f);
        prop_assert_eq!(w.header.stamp, t);
        prop_assert_eq!(wrench_force(&w, BASE_FRAME), Ok(f));
    }

    /// `dynamic_joint_states`: a valid sample edited in every way (reordered, renamed, values
    /// dropped or made non-finite, entries added or lost, another frame).
    #[test]
    fn dynamic_joint_states_are_read_by_name_or_refused(
        s in plant_state(), t in stamp(), edits in prop::collection::vec(edit(), 0..5),
    ) {
        let mut m = dynamic_joint_state(t, &s);
        for e in &edits {
            apply(&mut m, e);
        }
        let want = expected_measurement(&m);
        match plant_measurement(&m) {
            Ok(got) => {
                prop_assert!(all_finite(&[&got.q, &got.dq, &got.theta, &got.dtheta, &got.f_e]));
                prop_assert_eq!(Some(got), want);
            }
            Err(e) => {
                prop_assert_eq!(want, None, "refused a valid sample: {}", e);
                assert_named(&e)?;
            }
        }
    }

    /// A sample of anything at all: names and lengths drawn freely.
    #[test]
    fn arbitrary_dynamic_joint_states_never_panic(
        joint_names in prop::collection::vec(name(&["joint1", "joint2", FORCE_SENSOR, "x"]), 0..5),
        entries in prop::collection::vec(
            (prop::collection::vec(name(&["position", "velocity", "motor_position", "motor_velocity", "force.x", "force.y", "torque.z"]), 0..8), values(0..8)),
            0..5,
        ),
        frame in name(&["", BASE_FRAME, "x"]),
    ) {
        let m = DynamicJointState {
            header: Header { stamp: Time::default(), frame_id: frame },
            joint_names,
            interface_values: entries
                .into_iter()
                .map(|(interface_names, values)| InterfaceValue { interface_names, values })
                .collect(),
        };
        let want = expected_measurement(&m);
        match plant_measurement(&m) {
            Ok(got) => prop_assert_eq!(Some(got), want),
            Err(e) => {
                prop_assert_eq!(want, None, "refused a valid sample: {}", e);
                assert_named(&e)?;
            }
        }
    }

    /// A valid sample round-trips, whatever the order of its entries and interfaces.
    #[test]
    fn dynamic_joint_states_round_trip(
        s in plant_state(), t in stamp(),
        entry_order in Just(vec![0usize, 1, 2]).prop_shuffle(),
        iface_order in Just((0..6usize).collect::<Vec<_>>()).prop_shuffle(),
    ) {
        let m = dynamic_joint_state(t, &s);
        prop_assert_eq!(m.header.stamp, t);
        prop_assert_eq!(plant_measurement(&m), Ok(measured(&s)));
        let mut r = m.clone();
        r.joint_names = entry_order.iter().map(|&i| m.joint_names[i].clone()).collect();
        r.interface_values = entry_order
            .iter()
            .map(|&i| {
                let v = &m.interface_values[i];
                InterfaceValue {
                    interface_names: iface_order.iter().map(|&k| v.interface_names[k].clone()).collect(),
                    values: iface_order.iter().map(|&k| v.values[k]).collect(),
                }
            })
            .collect();
        prop_assert_eq!(plant_measurement(&r), Ok(measured(&s)));
    }

    /// `fjr/controller/state` read back: any layout, any data; what is read is fjr's layout with
    /// finite values and an exact mode code.
    #[test]
    fn controller_states_of_any_layout_never_panic(a in any_multi_array()) {
        if let Some((stamp, m, out)) = parse_controller_state(&a) {
            prop_assert!(stamp.is_finite());
            prop_assert!(all_finite(&[&m.q, &m.dq, &m.theta, &m.dtheta, &m.f_e, &out.tau]));
            prop_assert!(a.data.iter().all(|x| x.is_finite()));
            prop_assert_eq!(mode_from_code(mode_code(out.mode)), Some(out.mode));
        }
    }

    /// A controller state round-trips; one non-finite value or a bad mode code makes it unread.
    #[test]
    fn controller_states_round_trip(
        (m, out) in output(), secs in 0.0..1e6f64, k in 0usize..42, bad in any_f64(), code in any_f64(),
    ) {
        let t = Time::from_secs_f64(secs);
        let a = controller_state(t, &m, &out);
        let (stamp, m2, out2) = parse_controller_state(&a).expect("a valid state is read");
        prop_assert_eq!(stamp, t.as_secs_f64());
        prop_assert_eq!(m2, m);
        prop_assert_eq!(out2, out);
        prop_assert_eq!(a.data.len(), 42);
        let slot = STATE_FIELDS.iter().take_while(|(l, _)| *l != "mode").map(|(_, n)| n).sum::<usize>();
        let is_code = |c: f64| [0.0, 1.0, 2.0].contains(&c);
        let mut broken = a.clone();
        broken.data[k] = bad;
        prop_assert_eq!(
            parse_controller_state(&broken).is_some(),
            bad.is_finite() && (k != slot || is_code(bad)),
            "{} at {}", bad, k
        );
        let mut coded = a.clone();
        coded.data[slot] = code;
        prop_assert_eq!(parse_controller_state(&coded).is_some(), is_code(code), "mode code {}", code);
    }
}

#[test]
fn mode_codes_are_exact() {
    for m in [
        Mode::Compliance,
        Mode::Transition,
        Mode::VibrationSuppression,
    ] {
        assert_eq!(mode_from_code(mode_code(m)), Some(m));
    }
    for c in [f64::NAN, 0.7, -0.9, 1.5, 3.0, -1.0, f64::INFINITY, 1e300] {
        assert_eq!(mode_from_code(c), None, "{c}");
    }
}
