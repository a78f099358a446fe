//! Speed of the hot paths: one controller update, one plant control period, the whole 12 s compliance
//! scenario at the default integration settings. Results go in BENCHMARKS.md with the machine and date.

use criterion::{criterion_group, criterion_main, Criterion};
use fjr_core::config::ScenarioParams;
use fjr_core::controller::{Controller, Measurement};
use fjr_core::nalgebra::Vector2;
use fjr_core::params::ParamSources;
use fjr_core::plant::Plant;
use fjr_core::sim::{self, Scenario};
use std::hint::black_box;
use std::path::PathBuf;

fn paper_scenario() -> Scenario {
    let f = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/paper.yaml");
    let p = ScenarioParams::resolve(&ParamSources::from_files(&[f]).unwrap(), "/").unwrap();
    Scenario::from_params(&p, 12.0).unwrap()
}

fn benches(c: &mut Criterion) {
    let sc = paper_scenario();

    // A realistic measurement stream: the recorded states of the scenario itself, cycled.
    let (samples, _) = sim::run_collect(&sc);
    let meas: Vec<Measurement> = samples
        .iter()
        .map(|s| Measurement {
            q: s.state.q,
            dq: s.state.dq,
            theta: s.state.theta,
            dtheta: s.state.dtheta,
            f_e: s.f_e,
        })
        .collect();
    let mut ctrl = Controller::new(sc.controller.clone());
    let mut k = 0usize;
    c.bench_function("controller_update", |b| {
        b.iter(|| {
            k = (k + 1) % meas.len();
            black_box(ctrl.update(black_box(&meas[k])))
        })
    });

    let mut plant = Plant::new(sc.plant.clone());
    let tau = plant.spring_torque();
    let events = sc.events.clone();
    let mut t = 0.0;
    c.bench_function("plant_control_period_4_substeps", |b| {
        b.iter(|| {
            plant.step(t, 1e-3, black_box(&tau), &|ts| events.force_at(ts));
            t += 1e-3;
            if t > 12.0 {
                plant.reset();
                t = 0.0;
            }
            black_box(plant.state());
        })
    });

    let mut group = c.benchmark_group("scenario");
    group.sample_size(20);
    group.bench_function("compliance_12s_1kHz", |b| {
        b.iter(|| {
            let mut last = Vector2::zeros();
            let d = sim::run(black_box(&sc), |s| last = s.out.tau);
            black_box((d, last))
        })
    });
    group.finish();
}

criterion_group!(core, benches);
criterion_main!(core);
