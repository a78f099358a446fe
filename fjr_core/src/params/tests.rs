//! Tests of params files, resolution and validation against a small declaration table.

use super::*;

static SPECS: &[ParamSpec] = &[
    ParamSpec {
        name: "gains.k_p",
        ty: ParamType::DoubleArray(Some(2)),
        default: DefaultValue::Doubles(&[10.0, 10.0]),
        rule: Rule::Positive,
        unit: "N·m",
        runtime: true,
        doc: "",
    },
    ParamSpec {
        name: "rate",
        ty: ParamType::Double,
        default: DefaultValue::Double(1000.0),
        rule: Rule::Positive,
        unit: "Hz",
        runtime: false,
        doc: "",
    },
    ParamSpec {
        name: "law",
        ty: ParamType::String,
        default: DefaultValue::Str("unified"),
        rule: Rule::OneOf(&["unified", "motor_pd"]),
        unit: "",
        runtime: false,
        doc: "",
    },
    ParamSpec {
        name: "substeps",
        ty: ParamType::Integer,
        default: DefaultValue::Integer(4),
        rule: Rule::AtLeast(1),
        unit: "",
        runtime: false,
        doc: "",
    },
    ParamSpec {
        name: "events",
        ty: ParamType::DoubleArray(None),
        default: DefaultValue::Doubles(&[]),
        rule: Rule::Finite,
        unit: "s",
        runtime: false,
        doc: "",
    },
];
static OTHER: &[ParamSpec] = &[ParamSpec {
    name: "other_only",
    ty: ParamType::Bool,
    default: DefaultValue::Bool(false),
    rule: Rule::None,
    unit: "",
    runtime: false,
    doc: "",
}];

#[test]
fn section_matching_follows_rcl() {
    assert!(section_matches("/**", "/fjr_plant_node"));
    assert!(section_matches("/**", "/robot1/fjr_plant_node"));
    assert!(section_matches("/**/fjr_plant_node", "/fjr_plant_node"));
    assert!(section_matches("/**/fjr_plant_node", "/a/b/fjr_plant_node"));
    assert!(section_matches("fjr_plant_node", "/fjr_plant_node"));
    assert!(!section_matches("fjr_plant_node", "/robot1/fjr_plant_node"));
    assert!(section_matches(
        "/robot1/fjr_plant_node",
        "/robot1/fjr_plant_node"
    ));
    assert!(section_matches(
        "/*/fjr_plant_node",
        "/robot1/fjr_plant_node"
    ));
    assert!(!section_matches("/*/fjr_plant_node", "/fjr_plant_node"));
    assert!(!section_matches(
        "/**/fjr_controller_node",
        "/fjr_plant_node"
    ));
}

fn resolve(files: &[&str], overrides: &[(&str, &str)]) -> Result<ParamSet, ParamError> {
    ParamSources {
        files: files
            .iter()
            .enumerate()
            .map(|(i, t)| (format!("f{i}.yaml"), t.to_string()))
            .collect(),
        overrides: overrides
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect(),
    }
    .resolve(SPECS, "/n", &[OTHER])
}

#[test]
fn nested_keys_become_dotted_names_and_later_files_win() {
    let a = "/**/n:\n  ros__parameters:\n    gains:\n      k_p: [1, 2]\n    rate: 500.0\n";
    let b = "/**:\n  ros__parameters:\n    rate: 250\n";
    let p = resolve(&[a, b], &[]).unwrap();
    assert_eq!(p.f64s("gains.k_p"), &[1.0, 2.0]);
    assert_eq!(p.f64("rate"), 250.0);
    let p = resolve(&[b, a], &[]).unwrap();
    assert_eq!(p.f64("rate"), 500.0);
}

#[test]
fn cli_overrides_beat_every_file() {
    let a = "n:\n  ros__parameters:\n    rate: 500.0\n";
    let p = resolve(&[a], &[("rate", "100.0"), ("gains.k_p", "[3.0, 4]")]).unwrap();
    assert_eq!(p.f64("rate"), 100.0);
    assert_eq!(p.f64s("gains.k_p"), &[3.0, 4.0]);
}

#[test]
fn bare_node_name_applies_only_in_root_namespace() {
    let a = "n:\n  ros__parameters:\n    rate: 500.0\n";
    let src = ParamSources {
        files: vec![("a".into(), a.into())],
        overrides: vec![],
    };
    assert_eq!(src.resolve(SPECS, "/n", &[]).unwrap().f64("rate"), 500.0);
    assert_eq!(
        src.resolve(SPECS, "/robot1/n", &[]).unwrap().f64("rate"),
        1000.0
    );
}

#[test]
fn errors_name_parameter_value_and_rule() {
    let e = resolve(
        &["/**/n:\n  ros__parameters:\n    gains:\n      k_p: [10.0, -3.0]\n"],
        &[],
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'gains.k_p[1]' = -3.0: must be finite and > 0"
    );
    let e = resolve(
        &["/**/n:\n  ros__parameters:\n    gains:\n      k_p: [1.0]\n"],
        &[],
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'gains.k_p' = [1.0]: expected 2 values, got 1"
    );
    let e = resolve(&["/**/n:\n  ros__parameters:\n    rate: fast\n"], &[]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'rate' = \"fast\": expected double, got string"
    );
    let e = resolve(&["/**/n:\n  ros__parameters:\n    rate: .nan\n"], &[]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'rate' = NaN: must be finite and > 0"
    );
    let e = resolve(&["/**/n:\n  ros__parameters:\n    rat: 3.0\n"], &[]).unwrap_err();
    assert!(matches!(e, ParamError::Unknown { .. }), "{e}");
    let e = resolve(&[], &[("law", "magic")]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'law' = \"magic\": must be one of unified, motor_pd"
    );
    let e = resolve(&[], &[("substeps", "0")]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter 'substeps' = 0: must be an integer >= 1"
    );
    let e = resolve(&["/**/n:\n  params:\n    rate: 3.0\n"], &[]).unwrap_err();
    assert!(e.to_string().contains("only `ros__parameters`"), "{e}");
    let e = resolve(
        &["/**/n:\n  ros__parameters:\n    gains: {k_p: [1, true]}\n"],
        &[],
    )
    .unwrap_err();
    assert!(e.to_string().contains("gains.k_p"), "{e}");
}

#[test]
fn shared_section_may_hold_other_nodes_parameters_but_named_section_may_not() {
    assert!(resolve(&["/**:\n  ros__parameters:\n    other_only: true\n"], &[]).is_ok());
    assert!(resolve(&["/**/n:\n  ros__parameters:\n    other_only: true\n"], &[]).is_err());
    assert!(resolve(&["/**:\n  ros__parameters:\n    nobody: true\n"], &[]).is_err());
}

#[test]
fn empty_list_takes_declared_type() {
    let p = resolve(&["/**/n:\n  ros__parameters:\n    events: []\n"], &[]).unwrap();
    assert!(p.f64s("events").is_empty());
}

#[test]
fn typed_values_refuse_other_types_and_lengths_with_the_validation_wording() {
    use nalgebra::Vector2;
    let k_p = &SPECS[0];
    let v = ParamValue::DoubleArray(vec![1.0, 2.0]);
    assert_eq!(
        Vector2::<f64>::from_param(k_p, &v),
        Ok(Vector2::new(1.0, 2.0))
    );
    assert_eq!(Vector2::new(1.0, 2.0).to_param(), v);
    let short = ParamValue::DoubleArray(vec![1.0]);
    assert_eq!(
        Vector2::<f64>::from_param(k_p, &short).unwrap_err(),
        validate(k_p, &short).unwrap_err()
    );
    let text = ParamValue::String("x".into());
    assert_eq!(
        f64::from_param(&SPECS[1], &text).unwrap_err(),
        validate(&SPECS[1], &text).unwrap_err()
    );
    assert_eq!(i64::from_param(&SPECS[3], &ParamValue::Integer(4)), Ok(4));
}

#[test]
fn access_is_named_and_matches_the_runtime_flag() {
    assert_eq!(SPECS[0].access(), Access::Runtime);
    assert_eq!(SPECS[1].access(), Access::ReadOnly);
    assert!(Access::Runtime.is_runtime() && !Access::ReadOnly.is_runtime());
}

#[test]
fn empty_and_multi_document_files_are_refused() {
    for text in ["", "\n\n", "# only a comment\n"] {
        let e = resolve(&[text], &[]).unwrap_err().to_string();
        assert!(
            e.starts_with("f0.yaml: the file is empty (no YAML document)"),
            "{text:?}: {e}"
        );
    }
    // An explicit empty mapping is a file that sets nothing, on purpose.
    assert!(resolve(&["{}\n"], &[]).is_ok());
    let two = "/**:\n  ros__parameters:\n    rate: 500.0\n---\n/**:\n  ros__parameters:\n    rate: -1.0\n";
    let e = resolve(&[two], &[]).unwrap_err().to_string();
    assert!(e.contains("holds 2 YAML documents"), "{e}");
}

#[test]
fn messages_stay_on_one_line_whatever_the_names_hold() {
    let e = resolve(&["/**:\n  ros__parameters:\n    \"a\\nb\": 1.0\n"], &[]).unwrap_err();
    assert_eq!(e.to_string(), "unknown parameter 'a\\nb'");
    let e = resolve(&["\"/**\\n\":\n  ros__parameters:\n    rate: 1.0\n"], &[]);
    // rcl's matching: "/**\n" is the one token "**\n", not "**": it matches no node.
    assert!(e.is_ok(), "{e:?}");
    let e = resolve(&["/**:\n  \"x\\ny\": 3\n"], &[])
        .unwrap_err()
        .to_string();
    assert!(!e.contains('\n') && e.contains("x\\ny"), "{e}");
    let e = resolve(&[], &[("rate", "[1,\n")]).unwrap_err().to_string();
    assert!(
        !e.contains('\n') && e.starts_with("parameter 'rate' = [1,\\n:"),
        "{e}"
    );
}

#[test]
fn an_unknown_override_is_unknown_even_when_its_value_is_not_yaml() {
    let e = resolve(&[], &[("bogus", "[1,")]).unwrap_err();
    assert!(matches!(e, ParamError::Unknown { .. }), "{e}");
}

#[test]
fn every_sections_shape_is_checked_not_only_this_nodes() {
    // Parameters without a node section: a "section" for a node named control_rate.
    let e = resolve(&["rate: 500.0\n"], &[]).unwrap_err().to_string();
    assert!(
        e.starts_with("f0.yaml: section 'rate' must contain `ros__parameters:`"),
        "{e}"
    );
    let e = resolve(&["/**/other:\n  params:\n    x: 1\n"], &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("only `ros__parameters`"), "{e}");
    // Another node's values are its own business.
    assert!(resolve(&["/**/other:\n  ros__parameters:\n    x: [1, a]\n"], &[]).is_ok());
}
