//! Property tests of the params-file parser, `-p` values and the typed settings (issue 8, "Bad
//! input"): arbitrary text, arbitrary YAML structure and arbitrary values for the nodes' real
//! parameter names never panic, and every refusal is one clear message: one line, not empty, naming
//! the parameter when the failure concerns one. What is accepted is finite and within its rule.

use fjr_core::config::{
    ControllerSettings, PlantSettings, ScenarioParams, CONTROLLER_PARAMS, PLANT_PARAMS,
};
use fjr_core::params::{
    validate, ParamError, ParamSet, ParamSources, ParamSpec, ParamType, ParamValue, Rule,
};
use proptest::prelude::*;
use proptest::test_runner::Config;

const PLANT: &str = "/fjr_plant_node";
const CONTROLLER: &str = "/fjr_controller_node";

/// Moderate case counts: the whole file runs in a few seconds in release (`PROPTEST_CASES=20000`
/// searches deeper).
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

/// Every declared name of either node (a few are declared by both).
fn all_names() -> Vec<&'static str> {
    let mut v: Vec<&str> = PLANT_PARAMS
        .iter()
        .chain(CONTROLLER_PARAMS)
        .map(|s| s.name)
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

fn spec_of(name: &str) -> Vec<(&'static [ParamSpec], &'static ParamSpec)> {
    [PLANT_PARAMS, CONTROLLER_PARAMS]
        .into_iter()
        .filter_map(|t| t.iter().find(|s| s.name == name).map(|s| (t, s)))
        .collect()
}

/// Both nodes, as (fully qualified name, own specs, the other node's specs).
fn nodes() -> [(&'static str, &'static [ParamSpec], &'static [ParamSpec]); 2] {
    [
        (PLANT, PLANT_PARAMS, CONTROLLER_PARAMS),
        (CONTROLLER, CONTROLLER_PARAMS, PLANT_PARAMS),
    ]
}

/// The node's parameters from `src`, then its typed settings (the cross-parameter rules), as the
/// node binaries check them before starting.
fn resolve_node(src: &ParamSources, node: &str) -> Result<ParamSet, ParamError> {
    if node == PLANT {
        let set = src.resolve(PLANT_PARAMS, PLANT, &[CONTROLLER_PARAMS])?;
        PlantSettings::from_params(&set)?;
        Ok(set)
    } else {
        let set = src.resolve(CONTROLLER_PARAMS, CONTROLLER, &[PLANT_PARAMS])?;
        ControllerSettings::from_params(&set)?;
        Ok(set)
    }
}

/// One clear message: not empty, one line.
fn assert_clear(e: &ParamError) -> Result<(), TestCaseError> {
    let m = e.to_string();
    prop_assert!(!m.trim().is_empty(), "empty message for {:?}", e);
    prop_assert!(
        !m.contains('\n') && !m.contains('\r'),
        "multi-line: {:?}",
        m
    );
    Ok(())
}

/// Every value of an accepted set passes its declaration again, and every double is finite.
fn assert_accepted_is_valid(set: &ParamSet) -> Result<(), TestCaseError> {
    for spec in set.specs() {
        let v = set.get(spec.name);
        let again = validate(spec, v);
        prop_assert_eq!(again.as_ref(), Ok(v), "{}", spec.name);
        match v {
            ParamValue::Double(d) => prop_assert!(d.is_finite(), "{} = {}", spec.name, d),
            ParamValue::DoubleArray(a) => {
                prop_assert!(a.iter().all(|x| x.is_finite()), "{} = {:?}", spec.name, a)
            }
            _ => {}
        }
    }
    Ok(())
}

/// The settings the plant builds from an accepted set start from a finite state.
fn assert_plant_finite(set: &ParamSet) -> Result<(), TestCaseError> {
    let s = PlantSettings::from_params(set).unwrap();
    let i = &s.plant.initial;
    for v in [i.q, i.dq, i.theta, i.dtheta] {
        prop_assert!(v.iter().all(|x| x.is_finite()), "initial state {:?}", i);
    }
    Ok(())
}

fn src_file(text: String) -> ParamSources {
    ParamSources {
        files: vec![("case.yaml".into(), text)],
        overrides: vec![],
    }
}

/// A double written so that YAML reads it back exactly (`.nan`, `.inf` for the non-finite).
fn yaml_f64(x: f64) -> String {
    if x.is_nan() {
        ".nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { ".inf" } else { "-.inf" }.into()
    } else {
        format!("{x:?}")
    }
}

/// Doubles that matter: the ordinary, the extreme, the non-finite, zero and signs.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -10.0..10.0f64,
        2 => any::<f64>(),
        1 => prop::sample::select(vec![
            0.0, -0.0, 1.0, -1.0, 1e300, -1e300, 5e-324, f64::MAX, f64::MIN,
            f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.5, 1000.0, 100_000.0,
        ]),
    ]
}

/// Strings that matter: the enums' spellings, near misses, odd characters.
fn any_string() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "realtime",
            "lockstep",
            "brake",
            "damping",
            "zero_torque",
            "equilibrium",
            "explicit",
            "unified",
            "unified_no_s",
            "motor_pd",
            "rrc",
            "as_printed",
            "desired_input",
            "dynamic_joint_states",
            "separate_topics",
            "",
            " ",
            "Realtime",
            "true",
            "1.0",
            "nan",
            "θ",
            "/effort_controller/commands",
        ])
        .prop_map(String::from),
        "[ -~]{0,12}",
        "\\PC{0,8}",
    ]
}

/// An arbitrary parameter value of any type and any length.
fn any_value() -> impl Strategy<Value = ParamValue> {
    let len = 0..6usize;
    prop_oneof![
        any::<bool>().prop_map(ParamValue::Bool),
        prop_oneof![any::<i64>(), -5..5i64].prop_map(ParamValue::Integer),
        any_f64().prop_map(ParamValue::Double),
        any_string().prop_map(ParamValue::String),
        prop::collection::vec(any::<bool>(), len.clone()).prop_map(ParamValue::BoolArray),
        prop::collection::vec(-5..5i64, len.clone()).prop_map(ParamValue::IntegerArray),
        prop::collection::vec(any_f64(), len.clone()).prop_map(ParamValue::DoubleArray),
        prop::collection::vec(any_string(), len).prop_map(ParamValue::StringArray),
    ]
}

/// A YAML scalar's text: the value as a YAML 1.2 reader sees it (strings single-quoted).
fn yaml_scalar() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => any_f64().prop_map(yaml_f64),
        2 => prop_oneof![any::<i64>(), -3..5i64].prop_map(|i| i.to_string()),
        1 => any::<bool>().prop_map(|b| b.to_string()),
        2 => any_string().prop_map(|s| format!("'{}'", s.replace('\'', "''"))),
        1 => prop::sample::select(vec![
            "null", "~", "1e999", "-1e999", "0x10", "1_000", ".NaN", "+.inf", "realtime",
            "yes", "1.", ".5", "-0", "007",
        ])
        .prop_map(String::from),
    ]
}

/// A YAML value's text in flow style: a scalar, a flow list (possibly mixed or nested), a map.
fn yaml_value() -> impl Strategy<Value = String> {
    yaml_scalar().prop_recursive(2, 12, 5, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..5).prop_map(|v| format!("[{}]", v.join(", "))),
            // Distinct keys: a duplicate key is refused by the YAML reader itself (line, column).
            prop::collection::btree_map("[a-z]{1,4}", inner, 1..3).prop_map(|v| {
                let kv: Vec<String> = v.into_iter().map(|(k, x)| format!("{k}: {x}")).collect();
                format!("{{{}}}", kv.join(", "))
            }),
        ]
    })
}

/// `name` (dotted) as nested block YAML under `ros__parameters`, at `indent` spaces.
fn nested(name: &str, value: &str, indent: usize) -> String {
    let mut out = String::new();
    let parts: Vec<&str> = name.split('.').collect();
    for (depth, p) in parts.iter().enumerate() {
        let pad = " ".repeat(indent + 2 * depth);
        if depth + 1 == parts.len() {
            out.push_str(&format!("{pad}{p}: {value}\n"));
        } else {
            out.push_str(&format!("{pad}{p}:\n"));
        }
    }
    out
}

/// A section key: the ones the nodes match, near misses and junk.
fn section_key() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::sample::select(vec![
            "/**", "/**/fjr_plant_node", "/**/fjr_controller_node", "fjr_plant_node",
            "fjr_controller_node", "/*/fjr_plant_node", "/robot1/fjr_plant_node", "/other_node",
            "'/**'", "\"/**\"",
        ])
        .prop_map(String::from),
        1 => "[a-z/*_]{0,12}".prop_map(|s| format!("'{s}'")),
        1 => Just("[a, b]".to_string()),
        1 => Just("42".to_string()),
    ]
}

/// A key segment: mostly segments of real names, so that structures hit real parameters.
fn key_segment() -> impl Strategy<Value = String> {
    let mut segs: Vec<String> = all_names()
        .iter()
        .flat_map(|n| n.split('.'))
        .map(String::from)
        .collect();
    segs.sort();
    segs.dedup();
    prop_oneof![
        4 => prop::sample::select(segs),
        1 => "[a-z_]{1,8}",
        1 => prop::sample::select(vec!["ros__parameters", "'a.b'", "'x\\ny'", "\"x\\ny\"", "1", "true", "''"])
            .prop_map(String::from),
    ]
}

/// A random block-YAML tree of keys and values (`depth` levels).
fn yaml_tree(depth: u32) -> BoxedStrategy<Vec<(String, Option<String>)>> {
    // Each entry: a key and either a value (leaf) or None (children follow, one level deeper),
    // flattened into lines with indentation markers.
    let leaf = (key_segment(), yaml_value()).prop_map(|(k, v)| vec![(k, Some(v))]);
    if depth == 0 {
        return prop::collection::vec(leaf, 1..4)
            .prop_map(|v| v.concat())
            .boxed();
    }
    let child = (key_segment(), yaml_tree(depth - 1)).prop_map(|(k, kids)| {
        let mut out = vec![(k, None)];
        out.extend(kids.into_iter().map(|(k, v)| (format!("  {k}"), v)));
        out
    });
    prop::collection::vec(prop_oneof![2 => leaf, 1 => child], 1..5)
        .prop_map(|v| v.concat())
        .boxed()
}

fn render_tree(lines: &[(String, Option<String>)], indent: usize) -> String {
    let pad = " ".repeat(indent);
    lines
        .iter()
        .map(|(k, v)| match v {
            Some(v) => format!("{pad}{k}: {v}\n"),
            None => format!("{pad}{k}:\n"),
        })
        .collect()
}

/// A whole params file: sections, mostly well formed, sometimes not.
fn params_file() -> impl Strategy<Value = String> {
    let section = (section_key(), any::<u8>(), yaml_tree(2)).prop_map(|(key, form, tree)| {
        match form % 8 {
            // No `ros__parameters` level.
            0 => format!("{key}:\n{}", render_tree(&tree, 2)),
            // `ros__parameters` holding a scalar, or nothing.
            1 => format!("{key}:\n  ros__parameters: 3\n"),
            2 => format!("{key}:\n  ros__parameters:\n"),
            _ => format!("{key}:\n  ros__parameters:\n{}", render_tree(&tree, 4)),
        }
    });
    prop::collection::vec(section, 0..4).prop_map(|s| s.concat())
}

/// Checks what both nodes (and the simulator's joint resolution) make of `src`.
fn check_sources(src: &ParamSources) -> Result<(), TestCaseError> {
    for (node, _, _) in nodes() {
        match resolve_node(src, node) {
            Ok(set) => {
                assert_accepted_is_valid(&set)?;
                if node == PLANT {
                    assert_plant_finite(&set)?;
                }
            }
            Err(e) => assert_clear(&e)?,
        }
    }
    if let Err(e) = ScenarioParams::resolve(src, "/")
        .and_then(|s| s.plant_settings().and(s.controller_settings()))
    {
        assert_clear(&e)?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(cases(300))]

    /// Random bytes (as the file's text, lossily decoded as reading a file would refuse or keep
    /// them): never a panic; an error is one line.
    #[test]
    fn random_text_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        check_sources(&src_file(text))?;
    }

    /// Random text made of YAML's punctuation: it reaches the parser's corners (flow, anchors,
    /// tags, documents, block scalars).
    #[test]
    fn yaml_punctuation_never_panics(text in "([-:\\[\\]{},#&*!|>'\"%@` \n?a-z0-9./_]){0,120}") {
        check_sources(&src_file(text))?;
    }

    /// Random structure: sections (real, near-miss and junk keys) of random key trees with
    /// random values.
    #[test]
    fn random_structure_never_panics(text in params_file()) {
        check_sources(&src_file(text))?;
    }

    /// `-p name:=value` with arbitrary value text, for real and unknown names.
    #[test]
    fn cli_values_never_panic(
        name in prop_oneof![4 => prop::sample::select(all_names()).prop_map(String::from), 1 => "[a-z._]{0,10}"],
        raw in prop_oneof![yaml_value(), "\\PC{0,20}", "[-\\[\\]{},:'\" .a-z0-9]{0,20}"],
    ) {
        prop_assert!(std::panic::catch_unwind(|| ParamValue::parse_cli(&raw)).is_ok());
        let src = ParamSources { files: vec![], overrides: vec![(name.clone(), raw.clone())] };
        for (node, specs, _) in nodes() {
            let r = resolve_node(&src, node);
            if let Err(e) = &r {
                assert_clear(e)?;
                prop_assert!(e.to_string().contains(&name), "{:?} does not name {:?}", e.to_string(), name);
            }
            if !specs.iter().any(|s| s.name == name) {
                prop_assert!(matches!(r, Err(ParamError::Unknown { .. })), "{} on {}: {:?}", name, node, r);
            }
        }
    }

    /// One real name set in a params file (nested as users write it, in a section for every
    /// node) to an arbitrary well-formed YAML value: accepted values are valid and finite; a
    /// refusal is one line that names the parameter.
    #[test]
    fn file_values_for_real_names_are_checked_and_named(
        name in prop::sample::select(all_names()),
        value in yaml_value(),
    ) {
        let text = format!("/**:\n  ros__parameters:\n{}", nested(name, &value, 4));
        let src = src_file(text.clone());
        for (node, _, _) in nodes() {
            match resolve_node(&src, node) {
                Ok(set) => {
                    assert_accepted_is_valid(&set)?;
                    if node == PLANT {
                        assert_plant_finite(&set)?;
                    }
                }
                Err(e) => {
                    assert_clear(&e)?;
                    let m = e.to_string();
                    prop_assert!(m.contains(name), "{:?} does not name '{}' (file:\n{})", m, name, text);
                }
            }
        }
    }

    /// Arbitrary values of any type and length for arbitrary real names, set one after another
    /// (so cross-parameter rules meet odd neighbours): a refused set names the parameter; the
    /// settings built from what was accepted either build, finite, or are one clear error that
    /// names one of the parameters changed.
    #[test]
    fn typed_settings_never_panic(
        assignments in prop::collection::vec((prop::sample::select(all_names()), any_value()), 1..6),
    ) {
        for (node, specs, _) in nodes() {
            let mut set = ParamSet::defaults(specs);
            let mut changed: Vec<&str> = Vec::new();
            for (name, value) in &assignments {
                match set.set(name, value) {
                    Ok(()) => changed.push(name),
                    Err(e) => {
                        assert_clear(&e)?;
                        prop_assert!(e.to_string().contains(name), "{} = {:?}: {}", name, value, e);
                        // A refused value leaves the set as it was.
                        if let Some(spec) = set.spec(name) {
                            prop_assert!(validate(spec, set.get(name)).is_ok());
                        }
                    }
                }
            }
            assert_accepted_is_valid(&set)?;
            let built = if node == PLANT {
                PlantSettings::from_params(&set).map(|_| ())
            } else {
                ControllerSettings::from_params(&set).map(|_| ())
            };
            match built {
                Ok(()) => if node == PLANT { assert_plant_finite(&set)? },
                Err(e) => {
                    assert_clear(&e)?;
                    let m = e.to_string();
                    prop_assert!(changed.iter().any(|n| m.contains(n)),
                        "{} does not name any of {:?}", m, changed);
                }
            }
        }
    }

    /// The rule of every declaration, on arbitrary doubles: accepted exactly when the rule holds,
    /// and a refusal names the element (`name[i]`) and gives the rule in words.
    #[test]
    fn double_rules_are_exact(name in prop::sample::select(all_names()), xs in prop::collection::vec(any_f64(), 0..5)) {
        for (_, spec) in spec_of(name) {
            let (value, ok) = match (spec.ty, spec.rule) {
                (ParamType::Double, r) => (ParamValue::Double(xs.first().copied().unwrap_or(0.0)), holds(r, xs.first().copied().unwrap_or(0.0))),
                (ParamType::DoubleArray(n), r) => (
                    ParamValue::DoubleArray(xs.clone()),
                    n.map_or(true, |n| n == xs.len()) && xs.iter().all(|x| holds(r, *x)),
                ),
                _ => continue,
            };
            let r = validate(spec, &value);
            prop_assert_eq!(r.is_ok(), ok, "{} = {}: {:?}", name, value, r);
            if let Err(e) = r {
                assert_clear(&e)?;
                let m = e.to_string();
                prop_assert!(m.starts_with(&format!("parameter '{name}")), "{}", m);
                let rule = spec.rule.describe();
                prop_assert!(m.contains(&rule) || m.contains("values, got"), "{} lacks {:?}", m, rule);
            }
        }
    }
}

fn holds(r: Rule, x: f64) -> bool {
    match r {
        Rule::Finite => x.is_finite(),
        Rule::Positive => x.is_finite() && x > 0.0,
        Rule::NonNegative => x.is_finite() && x >= 0.0,
        Rule::Range(a, b) => x.is_finite() && a <= x && x <= b,
        _ => true,
    }
}
