//! Eq.(50), ∫q̇ᵀτ_e ≥ V(t) − V(0), on the paper's compliance scenario (config/paper.yaml, 12 s):
//!
//! ```text
//! cargo run -p fjr_core --example passivity --release
//! ```
//!
//! Prints the check of [`fjr_core::passivity`] on the whole run and on its phases, then the worst
//! sub-interval violation of each phase at controller rates of 1, 2, 4 and 10 kHz (and at 10 kHz with
//! the θ̂̈_d filter's time constant cut from 5 ms to 0.5 ms). The numbers are
//! quoted in docs/RELIABILITY.md, "Passivity, Eq.(50)"; tests/passivity.rs asserts their behaviour.

use fjr_core::config::ScenarioParams;
use fjr_core::params::ParamSources;
use fjr_core::passivity::{self, PassivityCheck, PassivityRecord};
use fjr_core::sim::Scenario;
use std::path::PathBuf;

/// The paper's scenario at a controller rate \[Hz\], optionally with another time constant of the
/// filtered difference that gives θ̂̈_d \[s\] (a controller parameter).
fn paper(rate: f64, derivative_time_constant: Option<f64>) -> Scenario {
    let f = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/paper.yaml");
    let mut plant = ParamSources::from_files(&[f]).unwrap();
    plant.overrides = vec![("control_rate".into(), format!("{rate:?}"))];
    let mut ctrl = plant.clone();
    if let Some(tc) = derivative_time_constant {
        ctrl.overrides
            .push(("derivative_filter.time_constant".into(), format!("{tc:?}")));
    }
    let p = ScenarioParams::resolve_each(&plant, &ctrl, "/").unwrap();
    Scenario::from_params(&p, 12.0).unwrap()
}

/// The run's phases: (name, from, to) \[s\].
fn phases(sc: &Scenario, rec: &[PassivityRecord]) -> Vec<(&'static str, f64, f64)> {
    let ev = sc.events.events[0];
    let end = rec.last().unwrap().t;
    // As in tests/passivity.rs: the entry transient lasts two time constants B/(K_θ + D_θ) of the
    // motor-side sliding error, Eq.(35), after the ramp; the force is back inside R at `inside`.
    let settle = 2.0 * sc.plant.model.motor_inertia.x
        / (sc.controller.gains.k_theta.x + sc.plant.model.motor_damping.x);
    let inside = ev.end - ev.ramp * sc.controller.radius / ev.force.norm();
    let thr = sc.controller.mode_thresholds.0;
    let compliant: Vec<f64> = rec.iter().filter(|r| r.omega <= thr).map(|r| r.t).collect();
    vec![
        ("whole run", 0.0, end),
        ("regulation (no force), from 0.5 s", 0.5, ev.start - 1e-9),
        ("from the force event's start t1", ev.start, end),
        (
            "compliance mode (ω ≤ threshold)",
            compliant[0],
            *compliant.last().unwrap(),
        ),
        (
            "entry: t1 to the hold",
            ev.start,
            ev.start + ev.ramp + settle,
        ),
        (
            "compliance hold (force constant, entry settled)",
            ev.start + ev.ramp + settle,
            ev.end - ev.ramp,
        ),
        (
            "re-engagement: force back inside R, +0.1 s",
            inside,
            inside + 0.1,
        ),
        ("after the event", ev.end, end),
    ]
}

fn main() {
    let sc = paper(1000.0, None);
    let (rec, div) = passivity::record_run(&sc);
    if let Some(d) = &div {
        println!("diverged at {} s: {}", d.t, d.reason);
    }
    println!("# Eq.(50) on config/paper.yaml, 1 kHz controller, 12 s\n");
    for (name, a, b) in phases(&sc, &rec) {
        let c = PassivityCheck::of(passivity::window(&rec, a, b)).unwrap();
        println!("## {name}\n{}", c.report());
    }
    println!("# Worst sub-interval violation [J] by controller rate (supplied on it [J])\n");
    let names: Vec<&str> = phases(&sc, &rec).iter().map(|p| p.0).collect();
    println!(
        "| phase | 1 kHz | 2 kHz | 4 kHz | 10 kHz | 10 kHz, θ̂̈_d filter 0.5 ms |\n|---|---|---|---|---|---|"
    );
    let runs = [
        (1000.0, None),
        (2000.0, None),
        (4000.0, None),
        (10000.0, None),
        (10000.0, Some(0.0005)),
    ];
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|&(rate, tc)| {
            let sc = paper(rate, tc);
            let (rec, _) = passivity::record_run(&sc);
            phases(&sc, &rec)
                .iter()
                .map(|&(_, a, b)| {
                    let c = PassivityCheck::of(passivity::window(&rec, a, b)).unwrap();
                    format!("{:.2e} ({:.1e})", c.worst.violation, c.worst.supplied)
                })
                .collect()
        })
        .collect();
    for (i, name) in names.iter().enumerate() {
        let cells: Vec<&str> = rows.iter().map(|r| r[i].as_str()).collect();
        println!("| {name} | {} |", cells.join(" | "));
    }
}
