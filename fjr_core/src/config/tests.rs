//! Tests of the declarations, the typed settings and their construction.

use super::*;
use crate::controller::{Law, Mode, ObserverInit, SBracket, UnifiedGains};
use crate::model::FjrParams;
use crate::params::{ParamValue, Rule, Spelling};
use nalgebra::Vector2;

#[test]
fn defaults_are_the_paper() {
    let (plant, events) = plant_config(&ParamSet::defaults(PLANT_PARAMS)).unwrap();
    assert_eq!(plant.model, FjrParams::paper());
    assert!(events.events.is_empty());
    let c = controller_config(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
    assert_eq!(c.gains, UnifiedGains::paper());
    // Nominal p_q from Table 1 matches the declared default.
    let pq = FjrParams::paper().gravity_parameters();
    assert!((pq - c.p_q0).norm() < 1e-12, "{pq:?}");
    assert!((c.dt - 1e-3).abs() < 1e-15);
}

#[test]
fn declarations_are_unique_and_defaults_valid() {
    for specs in [PLANT_PARAMS, CONTROLLER_PARAMS] {
        for (i, s) in specs.iter().enumerate() {
            assert!(
                specs[i + 1..].iter().all(|o| o.name != s.name),
                "duplicate {}",
                s.name
            );
            let d = ParamSet::defaults(specs);
            crate::params::validate(s, d.get(s.name))
                .unwrap_or_else(|e| panic!("default of {}: {e}", s.name));
            assert!(!s.doc.is_empty(), "{} has no description", s.name);
        }
    }
}

#[test]
fn force_event_arrays_must_agree() {
    let mut p = ParamSet::defaults(PLANT_PARAMS);
    p.set(
        "force_events.start",
        &crate::params::ParamValue::DoubleArray(vec![7.0]),
    )
    .unwrap();
    let e = plant_config(&p).unwrap_err().to_string();
    assert!(
        e.contains("force_events.end") && e.contains("as many entries"),
        "{e}"
    );
    for (n, v) in [
        ("force_events.end", 6.0),
        ("force_events.ramp", 0.04),
        ("force_events.fx", 1.0),
        ("force_events.fy", 1.0),
    ] {
        p.set(n, &crate::params::ParamValue::DoubleArray(vec![v]))
            .unwrap();
    }
    let e = plant_config(&p).unwrap_err().to_string();
    assert!(
        e.contains("force_events.end[0]") && e.contains("must be > force_events.start[0]"),
        "{e}"
    );
}

#[test]
fn mismatched_shared_values_are_refused() {
    let src = ParamSources {
        files: vec![(
            "x".into(),
            "/**/fjr_plant_node:\n  ros__parameters:\n    control_rate: 500.0\n".into(),
        )],
        overrides: vec![],
    };
    let e = ScenarioParams::resolve(&src, "/").unwrap_err().to_string();
    assert!(e.contains("control_rate") && e.contains("/**"), "{e}");
}

/// Every value ↔ spelling, both ways, through `as_str`/`parse` and the parameter value.
fn round_trips<T: Spelling + TypedParam + std::fmt::Debug>(spec: &ParamSpec, names: &[&str]) {
    assert_eq!(T::NAMES, names, "the spellings of {}", spec.name);
    assert_eq!(T::ALL.len(), T::NAMES.len());
    for (&v, &name) in T::ALL.iter().zip(T::NAMES) {
        assert_eq!(v.as_str(), name);
        assert_eq!(T::parse(name), Some(v));
        assert_eq!(v.to_param(), ParamValue::String(name.into()));
        assert_eq!(T::from_param(spec, &v.to_param()), Ok(v));
    }
    assert_eq!(T::parse("bogus"), None);
    assert_eq!(
        T::parse(&names[0].to_uppercase()),
        None,
        "spellings are exact"
    );
}

#[test]
fn every_enum_spelling_round_trips() {
    let mode = ParamSpec {
        name: "mode",
        ..SharedSettings::clock_mode
    };
    round_trips::<Law>(
        &ControllerParams::law,
        &["unified", "unified_no_s", "motor_pd", "rrc"],
    );
    round_trips::<ClockMode>(&SharedSettings::clock_mode, &["realtime", "lockstep"]);
    round_trips::<WatchdogAction>(
        &PlantParams::watchdog_action,
        &["brake", "damping", "zero_torque"],
    );
    round_trips::<SBracket>(
        &ControllerParams::vibration_suppression_bracket,
        &["as_printed", "negated"],
    );
    round_trips::<ObserverInit>(
        &ControllerParams::observer_init,
        &["desired_input", "motor_position"],
    );
    round_trips::<InitialTheta>(
        &PlantParams::initial_theta_mode,
        &["equilibrium", "explicit"],
    );
    round_trips::<Mode>(
        &mode,
        &["vibration_suppression", "transition", "compliance"],
    );
    assert_eq!(CLOCK_MODES, ClockMode::NAMES);
}

#[test]
fn the_specs_one_of_list_is_the_enums_list() {
    let cases: [(&[ParamSpec], &str, &[&str]); 7] = [
        (PLANT_PARAMS, "clock_mode", ClockMode::NAMES),
        (CONTROLLER_PARAMS, "clock_mode", ClockMode::NAMES),
        (PLANT_PARAMS, "initial.theta_mode", InitialTheta::NAMES),
        (PLANT_PARAMS, "watchdog.action", WatchdogAction::NAMES),
        (CONTROLLER_PARAMS, "law", Law::NAMES),
        (
            CONTROLLER_PARAMS,
            "vibration_suppression.bracket",
            SBracket::NAMES,
        ),
        (CONTROLLER_PARAMS, "observer.init", ObserverInit::NAMES),
    ];
    for (specs, name, names) in cases {
        let spec = specs.iter().find(|s| s.name == name).unwrap();
        let Rule::OneOf(list) = spec.rule else {
            panic!("{name}: {:?}", spec.rule)
        };
        assert_eq!(list, names, "{name}");
    }
    // Every string parameter but the free-form topic is an enum.
    for spec in PLANT_PARAMS.iter().chain(CONTROLLER_PARAMS) {
        if spec.ty == crate::params::ParamType::String && spec.name != "ros2_control.topic" {
            assert!(matches!(spec.rule, Rule::OneOf(_)), "{}", spec.name);
        }
    }
}

#[test]
fn typed_settings_from_defaults_are_the_paper() {
    let shared = SharedSettings {
        control_rate: 1000.0,
        clock_mode: ClockMode::Realtime,
        use_sim_time: false,
        diagnostics_period: 1.0,
        user_topics_rate: 0.0,
        realtime_priority: 0,
        realtime_cpu: -1,
        realtime_cpu_dma_latency: -1,
    };
    let p = PlantSettings::from_params(&ParamSet::defaults(PLANT_PARAMS)).unwrap();
    assert_eq!(p.shared, shared);
    assert_eq!(p.plant.model, FjrParams::paper());
    assert_eq!(p.plant.substeps, 4);
    // initial.theta_mode = equilibrium: the springs hold gravity at q(0) = 0.
    assert_eq!(p.plant.initial.q, Vector2::zeros());
    assert_eq!(
        p.plant.initial.theta,
        FjrParams::paper().equilibrium_motor_position(&Vector2::zeros())
    );
    let limits = p.plant.joint_limits.unwrap();
    assert!((limits.upper.x - 170f64.to_radians()).abs() < 1e-15);
    assert!(p.events.events.is_empty());
    assert_eq!(
        p.runtime,
        PlantRuntime {
            wrench_cmd_timeout: 0.5,
            watchdog_timeout: 0.1,
            watchdog_action: WatchdogAction::Brake,
            watchdog_damping: Vector2::new(5.0, 5.0),
            latency_warn: 0.003,
            missed_warn: 100.0,
        }
    );

    let c = ControllerSettings::from_params(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
    assert_eq!(c.shared, shared);
    assert_eq!(c.state_timeout, 0.1);
    assert_eq!(c.ros2_control, None);
    let k = &c.controller;
    assert_eq!(k.law, Law::Unified);
    assert_eq!(k.gains, UnifiedGains::paper());
    // Eq.(60), Eqs.(6)–(7), Table 1.
    assert_eq!(
        k.q_d,
        Vector2::new(std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_6)
    );
    assert_eq!((k.radius, k.kappa), (2.0, 10.0));
    assert_eq!(k.stiffness, FjrParams::paper().stiffness);
    assert!((FjrParams::paper().gravity_parameters() - k.p_q0).norm() < 1e-12);
    assert_eq!(k.s_bracket, SBracket::AsPrinted);
    assert_eq!(k.observer_init, ObserverInit::DesiredInput);
    assert_eq!(k.dt, 1e-3);
}

/// `specs` with the rule of `name` removed, so that a value outside its spelling list reaches the
/// typed construction (a set of the node's own declarations refuses it earlier, at `set`).
fn without_rule(specs: &[ParamSpec], name: &str) -> &'static [ParamSpec] {
    let loose: Vec<ParamSpec> = specs
        .iter()
        .map(|s| ParamSpec {
            rule: if s.name == name { Rule::None } else { s.rule },
            ..*s
        })
        .collect();
    Box::leak(loose.into_boxed_slice())
}

#[test]
fn a_value_outside_the_spelling_list_is_an_error_not_a_fallback() {
    let magic = ParamValue::String("magic".into());
    let mut p = ParamSet::defaults(without_rule(CONTROLLER_PARAMS, "law"));
    p.set("law", &magic).unwrap();
    let e = ControllerSettings::from_params(&p).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'law' = \"magic\": must be one of unified, unified_no_s, motor_pd, rrc"
    );
    assert_eq!(controller_config(&p).unwrap_err(), e);

    let mut p = ParamSet::defaults(without_rule(PLANT_PARAMS, "watchdog.action"));
    p.set("watchdog.action", &magic).unwrap();
    let e = PlantRuntime::from_params(&p).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'watchdog.action' = \"magic\": must be one of brake, damping, zero_torque"
    );
    assert!(plant_config(&p).is_err());

    // The enum's own conversion says the same.
    assert_eq!(
        Law::from_param(&ControllerParams::law, &magic).unwrap_err(),
        ParamError::invalid(
            "law",
            &magic,
            "must be one of unified, unified_no_s, motor_pd, rrc"
        )
    );
    // And the node's own set refuses it at once.
    let mut own = ParamSet::defaults(CONTROLLER_PARAMS);
    assert_eq!(own.set("law", &magic).unwrap_err(), e_law());
}

fn e_law() -> ParamError {
    ParamError::invalid(
        "law",
        ParamValue::String("magic".into()),
        "must be one of unified, unified_no_s, motor_pd, rrc",
    )
}

#[test]
fn another_nodes_set_is_an_error_not_a_panic() {
    let e = ControllerParams::from_params(&ParamSet::defaults(PLANT_PARAMS)).unwrap_err();
    assert!(
        matches!(&e, ParamError::Unknown { name, .. } if name == "law"),
        "{e}"
    );
}

#[test]
fn resolve_errors_name_the_node() {
    let src = ParamSources {
        files: vec![(
            "x".into(),
            "/**/fjr_plant_node:\n  ros__parameters:\n    joint_limits:\n      lower: [3.0, 0.0]\n"
                .into(),
        )],
        overrides: vec![],
    };
    let e = ScenarioParams::resolve(&src, "/robot1").unwrap_err();
    assert!(
        matches!(&e, ParamError::Node { node, .. } if node == "/robot1/fjr_plant_node"),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "/robot1/fjr_plant_node: parameter 'joint_limits.lower[0]' = 3.0: \
         must be < joint_limits.upper[0] = 2.9670597283903604"
    );
    let ParamError::Node { source, .. } = &e else {
        unreachable!()
    };
    assert!(matches!(**source, ParamError::Invalid { .. }));
    assert!(std::error::Error::source(&e).is_some());
}

#[test]
fn shared_values_agree_typed() {
    let src = ParamSources {
        files: vec![(
            "x".into(),
            "/**/fjr_controller_node:\n  ros__parameters:\n    clock_mode: lockstep\n".into(),
        )],
        overrides: vec![],
    };
    let e = ScenarioParams::resolve(&src, "/").unwrap_err().to_string();
    assert_eq!(
        e,
        "parameter 'fjr_controller_node.clock_mode' = \"lockstep\": must equal \
         fjr_plant_node.clock_mode = \"realtime\" (set it once under `/**`)"
    );
    let lockstep = ParamSources {
        files: vec![(
            "x".into(),
            "/**:\n  ros__parameters:\n    clock_mode: lockstep\n".into(),
        )],
        overrides: vec![],
    };
    let p = ScenarioParams::resolve(&lockstep, "/").unwrap();
    assert_eq!(
        p.plant_settings().unwrap().shared.clock_mode,
        ClockMode::Lockstep
    );
    assert!(p.controller_settings().unwrap().shared.sim_time());
}

#[test]
fn an_equilibrium_start_that_overflows_is_refused() {
    // Every value passes its own rule, but K⁻¹g(q(0)) overflows: the plant would start from inf.
    let mut p = ParamSet::defaults(PLANT_PARAMS);
    p.set("model.gravity", &ParamValue::Double(f64::MAX))
        .unwrap();
    let e = plant_config(&p).unwrap_err().to_string();
    assert!(
        e.starts_with(
            "parameter 'initial.theta_mode' = \"equilibrium\": θ(0) = q(0) + K⁻¹g(q(0)) = [inf,"
        ) && e.contains("must be finite")
            && e.contains("model.gravity"),
        "{e}"
    );
    // An explicit θ(0) does not depend on g.
    p.set("initial.theta_mode", &ParamValue::String("explicit".into()))
        .unwrap();
    assert!(plant_config(&p).is_ok());
}

#[test]
fn user_topics_rate_is_at_most_the_control_rate_and_every_period_for_separate_topics() {
    for specs in [PLANT_PARAMS, CONTROLLER_PARAMS] {
        let mut p = ParamSet::defaults(specs);
        p.set("user_topics.rate", &ParamValue::Double(250.0))
            .unwrap();
        assert_eq!(
            SharedSettings::from_params(&p).unwrap().user_topics_rate,
            250.0
        );
        p.set("user_topics.rate", &ParamValue::Double(1500.0))
            .unwrap();
        let e = if specs == PLANT_PARAMS {
            PlantSettings::from_params(&p).unwrap_err()
        } else {
            ControllerSettings::from_params(&p).unwrap_err()
        }
        .to_string();
        assert!(
            e.contains("user_topics.rate")
                && e.contains("1500")
                && e.contains("≤ control_rate = 1000"),
            "{e}"
        );
    }
    // The negative rate is the declaration's rule.
    let mut p = ParamSet::defaults(PLANT_PARAMS);
    assert!(p
        .set("user_topics.rate", &ParamValue::Double(-1.0))
        .is_err());
    // A controller that reads the users' topics needs every period of them.
    let mut c = ParamSet::defaults(CONTROLLER_PARAMS);
    c.set("state_input", &ParamValue::String("separate_topics".into()))
        .unwrap();
    c.set("user_topics.rate", &ParamValue::Double(250.0))
        .unwrap();
    let e = ControllerSettings::from_params(&c).unwrap_err().to_string();
    assert!(
        e.contains("user_topics.rate") && e.contains("state_input = separate_topics"),
        "{e}"
    );
}
