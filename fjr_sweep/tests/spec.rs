//! Sweep specs: every kind of bad spec is refused naming its field; grid and Monte Carlo
//! expansion are deterministic and independent of which runs are computed.

use fjr_sweep::spec::Spec;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn parse(text: &str) -> Result<Spec, String> {
    Spec::parse(text, &root()).map_err(|e| e.to_string())
}

const BASE: &str = "base: {params_files: [config/paper.yaml]}\nduration: 0.5\n";

#[test]
fn bad_specs_are_refused_naming_the_field() {
    let cases: &[(&str, &str)] = &[
        ("design: grid\nparameters: {plant:model.stiffnes: {range: [50, 150], steps: 3}}",
         "parameters.'plant:model.stiffnes': unknown parameter 'model.stiffnes' (did you mean model.stiffness?) of fjr_plant_node"),
        ("design: grid\nparameters: {controller:model.link_mass: {range: [1, 2], steps: 3}}",
         "unknown parameter 'model.link_mass'"),
        ("design: grid\nparameters: {robot:gains.k_p: {range: [1, 2], steps: 3}}",
         "parameters.'robot:gains.k_p': unknown node 'robot'"),
        ("design: grid\nparameters: {controller:gains.k_p: {range: [20, 5], steps: 3}}",
         "parameters.'controller:gains.k_p'.range: [20.0, 5.0] is inverted"),
        ("design: grid\nparameters: {controller:gains.k_p: {range: [5, 5], steps: 3}}",
         "parameters.'controller:gains.k_p'.range: [5.0, 5.0] is empty"),
        ("design: grid\nparameters: {controller:gains.k_p: {range: [5, ten], steps: 3}}",
         "parameters.'controller:gains.k_p'.range[1]: expected a number, got the string \"ten\""),
        ("design: grid\nparameters: {controller:gains.k_p: {range: [5, 10], steps: 0}}",
         "parameters.'controller:gains.k_p'.steps: 0: must be an integer >= 2"),
        ("design: grid\nparameters: {controller:gains.k_p: {range: [5, 10], steps: 2.5}}",
         "parameters.'controller:gains.k_p'.steps: expected an integer >= 2, got 2.5"),
        ("design: grid\nparameters: {controller:gains.k_p: {range: [5, 10]}}",
         "parameters.'controller:gains.k_p'.steps: missing"),
        ("design: grid\nparameters: {controller:gains.k_p: {values: []}}",
         "parameters.'controller:gains.k_p'.values: empty"),
        ("design: monte_carlo\nsamples: 0\nseed: 1\nparameters: {controller:gains.k_p: {range: [5, 10]}}",
         "samples: 0: must be an integer >= 1"),
        ("design: monte_carlo\nseed: 1\nparameters: {controller:gains.k_p: {range: [5, 10]}}",
         "samples: missing"),
        ("design: grid\nparameters: {controller:gains.k_p: {range: [-5, 10], steps: 3}}",
         "parameters.'controller:gains.k_p': at -5.0: /fjr_controller_node: parameter 'gains.k_p[0]' = -5.0: must be finite and > 0"),
        ("design: grid\nparameters: {controller:law: {values: [1, 2]}}",
         "'law' is a string parameter: only numbers"),
        ("design: grid\nparameters: {'plant:model.stiffness[2]': {range: [50, 150], steps: 3}}",
         "index [2] is out of range"),
        ("design: grid\nparameters: {plant:model.stiffness: {range: [50, 150], steps: 3, step: 2}}",
         "parameters.'plant:model.stiffness'.step: unknown key"),
        ("design: grid\nparameters: {}", "parameters: empty"),
        ("design: grid\n", "parameters: missing"),
        ("design: sobol\nparameters: {controller:gains.k_p: {values: [5]}}",
         "design: \"sobol\": must be one of grid, monte_carlo"),
        ("design: grid\nsamples: 3\nparameters: {controller:gains.k_p: {values: [5]}}",
         "samples: only for design: monte_carlo"),
        ("design: grid\nduration: -1\nparameters: {controller:gains.k_p: {values: [5]}}",
         "duration: -1: must be finite and > 0"),
        ("design: grid\nparameter: {controller:gains.k_p: {values: [5]}}",
         "parameter: unknown key"),
        ("design: grid\nparameters: {controller:gains.k_p: {range: [5, 10], scale: [1, 2], steps: 2}}",
         "give only one of range, scale, values"),
        ("design: grid\nparameters: {controller:gains.k_p: {range: [0, 10], steps: 3, spacing: log}}",
         "log needs a lower bound > 0"),
        ("design: grid\nparameters: {plant:integration.substeps: {values: [2, 2.5]}}",
         "2.5: 'integration.substeps' is an integer parameter"),
    ];
    for (body, expect) in cases {
        // duration: the case's own wins when it has one (a later YAML key would be a duplicate).
        let text = if body.contains("duration:") {
            format!("base: {{params_files: [config/paper.yaml]}}\n{body}")
        } else {
            format!("{BASE}{body}")
        };
        let e = parse(&text)
            .err()
            .unwrap_or_else(|| panic!("accepted: {body}"));
        assert!(
            e.contains(expect),
            "{body}\n  expected {expect:?}\n  in {e:?}"
        );
    }
    let e = parse("base: {params_files: [no/such.yaml]}\ndesign: grid\nparameters: {controller:gains.k_p: {values: [5]}}").unwrap_err();
    assert!(
        e.starts_with("base.params_files: ") && e.contains("cannot read"),
        "{e}"
    );
    let e = parse("base: {params_files: [config/paper.yaml], overrides: ['controller:gains.k_d:=[0.0, 1.0]']}\ndesign: grid\nparameters: {controller:gains.k_p: {values: [5]}}").unwrap_err();
    assert!(
        e.contains(
            "base: /fjr_controller_node: parameter 'gains.k_d[0]' = 0.0: must be finite and > 0"
        ),
        "{e}"
    );
}

#[test]
fn a_grid_varies_the_last_axis_fastest_and_hits_its_bounds_exactly() {
    let s = parse(&format!(
        "{BASE}design: grid\nparameters:\n  all:model.stiffness: {{scale: [0.5, 1.5], steps: 3}}\n  controller:gains.k_p[1]: {{values: [8, 12]}}\n"
    ))
    .unwrap();
    assert_eq!(s.runs(), 6);
    let v: Vec<Vec<f64>> = (0..6).map(|i| s.values(i)).collect();
    assert_eq!(
        v,
        [
            [0.5, 8.0],
            [0.5, 12.0],
            [1.0, 8.0],
            [1.0, 12.0],
            [1.5, 8.0],
            [1.5, 12.0]
        ]
    );
    // Both nodes get the stiffness scaled, the other element of k_p keeps its base value.
    assert_eq!(
        s.overrides(&[Some(1.5), Some(12.0)]),
        [
            "plant:model.stiffness:=[150.0, 150.0]",
            "controller:model.stiffness:=[150.0, 150.0]",
            "controller:gains.k_p:=[10.0, 12.0]"
        ]
    );
    let sc = s.scenario(5).unwrap();
    assert_eq!(sc.plant.model.stiffness.x, 150.0);
    assert_eq!(sc.controller.stiffness.y, 150.0);
    assert_eq!(sc.controller.gains.k_p.y, 12.0);
    let s = parse(&format!(
        "{BASE}design: grid\nparameters:\n  controller:gains.lambda_theta: {{range: [0.1, 10], steps: 5, spacing: log}}\n"
    ))
    .unwrap();
    let v: Vec<f64> = (0..5).map(|i| s.values(i)[0]).collect();
    assert_eq!((v[0], v[4]), (0.1, 10.0));
    assert!((v[2] - 1.0).abs() < 1e-12, "{v:?}");
}

#[test]
fn two_axes_on_one_array_combine() {
    let s = parse(&format!(
        "{BASE}design: grid\nparameters:\n  plant:model.link_mass[0]: {{values: [1.0]}}\n  plant:model.link_mass[1]: {{values: [3.0]}}\n"
    ))
    .unwrap();
    assert_eq!(
        s.overrides(&[Some(1.0), Some(3.0)]),
        ["plant:model.link_mass:=[1.0, 3.0]"]
    );
}

#[test]
fn monte_carlo_draws_depend_on_seed_and_run_only() {
    let text = |seed: u64| {
        format!(
            "{BASE}design: monte_carlo\nsamples: 200\nseed: {seed}\nparameters:\n  plant:model.stiffness: {{scale: [0.5, 1.5]}}\n  controller:gains.k_p: {{range: [1, 100], spacing: log}}\n  plant:model.link_mass[1]: {{values: [1.4, 2.0, 2.6]}}\n"
        )
    };
    let a = parse(&text(7)).unwrap();
    let b = parse(&text(7)).unwrap();
    let c = parse(&text(8)).unwrap();
    let all: Vec<Vec<f64>> = (0..200).map(|i| a.values(i)).collect();
    // The same run drawn alone, in reverse order, by another parse: the same values.
    for i in (0..200).rev() {
        assert_eq!(b.values(i), all[i]);
    }
    assert_ne!(c.values(0), all[0]);
    for v in &all {
        assert!((0.5..=1.5).contains(&v[0]) && (1.0..=100.0).contains(&v[1]));
        assert!([1.4, 2.0, 2.6].contains(&v[2]));
    }
    // Spread over the range: both halves and every list entry are drawn.
    let low = all.iter().filter(|v| v[0] < 1.0).count();
    assert!((60..140).contains(&low), "{low}");
    for m in [1.4, 2.0, 2.6] {
        assert!(all.iter().any(|v| v[2] == m));
    }
    // Log-uniform: about half the draws of k_p below 10 = sqrt(1 * 100).
    let below = all.iter().filter(|v| v[1] < 10.0).count();
    assert!((60..140).contains(&below), "{below}");
    assert_eq!(a.fingerprint(), b.fingerprint());
    assert_ne!(a.fingerprint(), c.fingerprint());
}

#[test]
fn spec_files_resolve_params_files_from_their_own_folder() {
    let dir = std::env::temp_dir().join(format!("fjr-sweep-spec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let paper = root().join("config/paper.yaml");
    std::fs::copy(&paper, dir.join("robot.yaml")).unwrap();
    let f = dir.join("s.yaml");
    std::fs::write(
        &f,
        "base: {params_files: [robot.yaml]}\ndesign: grid\nparameters: {controller:gains.k_p: {values: [5]}}\n",
    )
    .unwrap();
    let s = Spec::from_file(Path::new(&f)).unwrap();
    assert_eq!(s.runs(), 1);
}

/// A run's scenario comes from the base's resolved parameters with the axes set; it must be the
/// scenario `fjr sim -p` gives for the same overrides (parsed from the files again), exactly.
#[test]
fn a_runs_scenario_is_the_one_the_cli_overrides_give() {
    let s = parse(
        "base: {params_files: [config/paper.yaml], overrides: ['controller:gains.k_d:=[2.5, 2.5]']}\ndesign: monte_carlo\nsamples: 20\nseed: 3\nparameters:\n  all:model.stiffness: {scale: [0.5, 1.5]}\n  plant:model.link_mass[1]: {range: [1.4, 2.6]}\n  controller:gains.lambda_theta: {range: [0.5, 4], spacing: log}\n  plant:integration.substeps: {values: [2, 4, 8]}\n  plant:force_events.fx[0]: {scale: [0.5, 2]}\n"
    )
    .unwrap();
    for i in 0..20 {
        let v: Vec<Option<f64>> = s.values(i).into_iter().map(Some).collect();
        let slow = s.scenario_of(&v).unwrap();
        assert_eq!(format!("{:?}", s.scenario(i).unwrap()), format!("{slow:?}"));
    }
}
