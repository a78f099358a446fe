//! Unit tests of the parameter store and descriptors (no DDS).
use super::*;
use crate::node_params::LiveParams;
use fjr_core::config::{controller_config, CONTROLLER_PARAMS, PLANT_PARAMS};
use fjr_core::params::{ParamError, ParamSet, ParamValue};
use ros2_client::ParameterValue;
use std::sync::mpsc;

fn check(p: &ParamSet) -> Result<(), ParamError> {
    controller_config(p).map(|_| ())
}

fn store() -> (ParamStore, LiveParams, mpsc::Receiver<String>) {
    ParamStore::new(
        ParamSet::defaults(CONTROLLER_PARAMS),
        check,
        "/robot1/fjr_controller_node",
    )
}

fn param(name: &str, v: ParamValue) -> raw::Parameter {
    raw::Parameter {
        name: name.into(),
        value: raw_value(&v),
    }
}

fn t() -> ros2_client::builtin_interfaces::Time {
    ros2_client::builtin_interfaces::Time::ZERO
}

#[test]
fn descriptors_carry_description_unit_ranges_and_read_only() {
    let spec = |n| CONTROLLER_PARAMS.iter().find(|s| s.name == n).unwrap();
    let kp = descriptor(spec("gains.k_p"));
    assert_eq!(kp.name, "gains.k_p");
    assert_eq!(kp.r#type, RosParameterType::DOUBLE_ARRAY);
    assert_eq!(kp.description, "K_p, Eq.(9). Unit: N·m.");
    assert_eq!(
        kp.additional_constraints,
        "2 values; each must be finite and > 0"
    );
    assert!(!kp.read_only);
    assert_eq!(kp.floating_point_range.len(), 1);
    let r = &kp.floating_point_range[0];
    // Exactly "> 0": the smallest positive double is in, 0 is out.
    assert!(r.from_value > 0.0 && r.from_value == f64::from_bits(1));
    assert_eq!(r.to_value, f64::MAX);
    let rate = descriptor(spec("control_rate"));
    assert!(rate.read_only);
    assert_eq!(rate.r#type, RosParameterType::DOUBLE);
    assert_eq!(
        (
            rate.floating_point_range[0].from_value,
            rate.floating_point_range[0].to_value
        ),
        (1.0, 100_000.0)
    );
    let mode = descriptor(spec("clock_mode"));
    assert_eq!(mode.r#type, RosParameterType::STRING);
    assert_eq!(
        mode.additional_constraints,
        "must be one of realtime, lockstep"
    );
    assert!(mode.floating_point_range.is_empty() && mode.integer_range.is_empty());
    let sub = descriptor(
        PLANT_PARAMS
            .iter()
            .find(|s| s.name == "integration.substeps")
            .unwrap(),
    );
    assert_eq!(sub.r#type, RosParameterType::INTEGER);
    assert_eq!(sub.integer_range[0].from_value, 1);
    assert_eq!(sub.integer_range[0].step, 1);
    assert!(sub.floating_point_range.is_empty());
}

#[test]
fn list_follows_prefixes_and_depth() {
    let (s, _, _) = store();
    let all = s.list(&[], 0);
    assert_eq!(all.names.len(), CONTROLLER_PARAMS.len());
    assert!(all.prefixes.contains(&"gains".to_string()));
    let top = s.list(&[], 1);
    assert!(top.names.contains(&"law".to_string()));
    assert!(
        !top.names.iter().any(|n| n.contains('.')),
        "{:?}",
        top.names
    );
    let gains = s.list(&["gains".into()], 0);
    assert!(!gains.names.is_empty());
    assert!(gains.names.iter().all(|n| n.starts_with("gains.")));
    assert_eq!(gains.prefixes, vec!["gains".to_string()]);
    // A prefix matches whole components only.
    assert!(s.list(&["gain".into()], 0).names.is_empty());
}

#[test]
fn get_types_and_describe_of_unknown_names() {
    let (s, _, _) = store();
    let names = vec!["gains.k_p".to_string(), "nope".to_string()];
    let v = s.get(&names);
    assert_eq!(v[0].double_array, vec![10.0, 10.0]);
    assert_eq!(v[1].ptype, RosParameterType::NOT_SET);
    assert_eq!(
        s.types(&names),
        vec![RosParameterType::DOUBLE_ARRAY, RosParameterType::NOT_SET]
    );
    assert!(s.describe(&names).is_empty());
    assert_eq!(s.describe(&names[..1]).len(), 1);
}

#[test]
fn an_accepted_set_is_stored_reported_and_announced() {
    let (s, live, rx) = store();
    let out = s.set(
        &[
            param("gains.k_p", ParamValue::DoubleArray(vec![12.0, 11.0])),
            param("force_region.radius", ParamValue::Double(3.0)),
            // Unchanged structural value: accepted, no change (a dumped file loads back).
            param("control_rate", ParamValue::Double(1000.0)),
        ],
        t(),
    );
    assert!(
        out.results.iter().all(|r| r.successful),
        "{:?}",
        out.results
    );
    assert_eq!(live.snapshot().f64s("gains.k_p"), &[12.0, 11.0]);
    assert_eq!(live.snapshot().f64("force_region.radius"), 3.0);
    let ev = out.event.expect("an event");
    assert_eq!(ev.node, "/robot1/fjr_controller_node");
    let names: Vec<_> = ev
        .changed_parameters
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    assert_eq!(names, ["gains.k_p", "force_region.radius"]);
    assert_eq!(ev.changed_parameters[1].value.double_value, 3.0);
    assert_eq!(
        ev.changed_parameters[1].value.ptype,
        RosParameterType::DOUBLE
    );
    assert_eq!(
        rx.try_iter().collect::<Vec<_>>(),
        ["gains.k_p", "force_region.radius"]
    );
    // Setting the same values again changes nothing and announces nothing.
    let again = s.set(
        &[param(
            "gains.k_p",
            ParamValue::DoubleArray(vec![12.0, 11.0]),
        )],
        t(),
    );
    assert!(again.results[0].successful && again.event.is_none());
    assert!(rx.try_recv().is_err());
}

#[test]
fn one_refused_parameter_refuses_the_whole_request() {
    let (s, live, rx) = store();
    let out = s.set(
        &[
            param("gains.k_p", ParamValue::DoubleArray(vec![12.0, 12.0])),
            param("gains.k_d", ParamValue::DoubleArray(vec![2.0, -1.0])),
            param("control_rate", ParamValue::Double(500.0)),
        ],
        t(),
    );
    assert!(out.event.is_none());
    assert!(!out.results[0].successful);
    assert!(
        out.results[0].reason.contains("all or nothing")
            && out.results[0]
                .reason
                .contains("'gains.k_d', 'control_rate'"),
        "{}",
        out.results[0].reason
    );
    assert_eq!(
        out.results[1].reason,
        "parameter 'gains.k_d[1]' = -1.0: must be finite and > 0"
    );
    let ro = &out.results[2].reason;
    assert!(
        ro.contains("is read-only") && ro.contains("structural"),
        "{ro}"
    );
    assert_eq!(live.snapshot().f64s("gains.k_p"), &[10.0, 10.0]);
    assert!(rx.try_recv().is_err());
    assert!(!out.combined().successful);
    assert_eq!(
        out.combined().reason,
        out.results[1].reason,
        "the refusal's own reason"
    );
}

#[test]
fn cross_parameter_rules_and_unsettable_values() {
    let (s, live, _) = store();
    let out = s.set(
        &[param("mode.compliance_below", ParamValue::Double(0.95))],
        t(),
    );
    assert!(!out.results[0].successful);
    assert!(
        out.results[0]
            .reason
            .contains("must be < mode.vibration_suppression_above"),
        "{}",
        out.results[0].reason
    );
    assert_eq!(live.snapshot(), ParamSet::defaults(CONTROLLER_PARAMS));
    let unknown = s.set(&[param("gains.kp", ParamValue::Double(1.0))], t());
    assert!(
        unknown.results[0]
            .reason
            .contains("unknown parameter 'gains.kp'"),
        "{}",
        unknown.results[0].reason
    );
    let unset = s.set(
        &[raw::Parameter {
            name: "gains.k_p".into(),
            value: ParameterValue::NotSet.into(),
        }],
        t(),
    );
    assert!(
        unset.results[0].reason.contains("cannot be unset"),
        "{}",
        unset.results[0].reason
    );
    let wrong = s.set(&[param("law", ParamValue::Double(1.0))], t());
    assert!(
        wrong.results[0]
            .reason
            .contains("expected string, got double"),
        "{}",
        wrong.results[0].reason
    );
}

#[test]
fn the_declaration_event_lists_every_parameter() {
    let (s, _, _) = store();
    let ev = s.declaration_event(t());
    assert_eq!(ev.new_parameters.len(), CONTROLLER_PARAMS.len());
    assert!(ev.changed_parameters.is_empty());
}
