//! Eq.(50), ∫q̇ᵀτ_e ≥ V(t) − V(0), on synthetic trajectories and on the paper's compliance scenario
//! (config/paper.yaml). The measured numbers are in docs/RELIABILITY.md, "Passivity, Eq.(50)";
//! `cargo run -p fjr_core --example passivity --release` prints them.

use fjr_core::config::ScenarioParams;
use fjr_core::params::ParamSources;
use fjr_core::passivity::{
    self, worst_interval, PassivityCheck, PassivityRecord, Storage, Violation,
};
use fjr_core::sim::Scenario;
use std::path::PathBuf;

/// The paper's scenario at a controller rate \[Hz\], for `duration` seconds.
fn paper(rate: f64, duration: f64) -> Scenario {
    let f = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/paper.yaml");
    let mut src = ParamSources::from_files(&[f]).unwrap();
    src.overrides = vec![("control_rate".into(), format!("{rate:?}"))];
    let p = ScenarioParams::resolve(&src, "/").unwrap();
    Scenario::from_params(&p, duration).unwrap()
}

/// A deterministic pseudo-random sequence in [−1, 1) (64-bit LCG, high bits).
fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(1);
    move || {
        x = x
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

#[test]
fn worst_interval_matches_brute_force() {
    let brute = |d: &[f64]| {
        let mut best = (0, 1, f64::NEG_INFINITY);
        for j in 1..d.len() {
            for i in 0..j {
                if d[j] - d[i] > best.2 {
                    best = (i, j, d[j] - d[i]);
                }
            }
        }
        best
    };
    for seed in 0..300u64 {
        let mut r = lcg(seed);
        let n = 2 + (seed as usize % 50);
        // A random walk with drift of either sign, so that both signs of the answer occur.
        let drift = r() * 0.5;
        let mut d = vec![r()];
        for _ in 1..n {
            d.push(d.last().unwrap() + drift + r());
        }
        let (i, j, v) = worst_interval(&d).unwrap();
        let (_, _, b) = brute(&d);
        assert!(i < j, "seed {seed}: ({i}, {j})");
        assert_eq!(v, d[j] - d[i]);
        assert_eq!(v, b, "seed {seed}: {d:?}");
    }
    // Strictly decreasing: the inequality holds on every interval; the answer is the least margin.
    assert_eq!(worst_interval(&[3.0, 2.0, 0.5, 0.0]), Some((2, 3, -0.5)));
    assert_eq!(worst_interval(&[1.0]), None);
}

/// A mass–damper m ẍ + c ẋ = f with a prescribed motion: V = ½ m ẋ², supply p = ẋ f, and
/// V̇ = p − c ẋ². With c ≥ 0 it is passive; with c < 0 every interval violates Eq.(50) by |c|∫ẋ².
fn mass_damper(c: f64) -> (Vec<PassivityRecord>, f64) {
    let (m, dt, n) = (2.0, 1e-3, 5001);
    let v = |t: f64| (3.0 * t).sin() * (-0.2 * t).exp() + 0.3;
    let a = |t: f64| (-0.2 * t).exp() * (3.0 * (3.0 * t).cos() - 0.2 * (3.0 * t).sin());
    let recs = (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            PassivityRecord {
                t,
                power: v(t) * (m * a(t) + c * v(t)),
                end_stop_power: 0.0,
                storage: Storage {
                    kinetic: 0.5 * m * v(t) * v(t),
                    ..Default::default()
                },
                omega: 0.0,
            }
        })
        .collect();
    // |c| ∫₀ᵀ ẋ² by Simpson's rule (the reference the check's trapezoid must meet).
    let h = dt;
    let simpson: f64 = (0..n)
        .map(|k| {
            let w = if k == 0 || k == n - 1 {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * v(k as f64 * h).powi(2)
        })
        .sum::<f64>()
        * h
        / 3.0;
    (recs, c.abs() * simpson)
}

#[test]
fn a_passive_mass_damper_passes_and_a_negative_damper_fails_by_its_energy() {
    let (recs, dissipated) = mass_damper(0.5);
    let c = PassivityCheck::of(&recs).unwrap();
    // The trapezoid's error estimate, Σ (Δt/12)|Δ²p|: conservative (absolute values), never zero here.
    let tol = c.quadrature_error;
    assert!(tol > 0.0, "{tol}");
    // Eq.(45): margin = ∫Q = c∫ẋ², to within the trapezoid's error.
    assert!(
        (c.margin - dissipated).abs() <= tol,
        "{} vs {dissipated}",
        c.margin
    );
    assert!(c.min_margin_from_start.0 >= -tol);
    assert!(c.worst.violation <= tol, "{:?}", c.worst);
    assert!(c.failing_spans.iter().all(|s| s.2 >= -tol));

    let (recs, injected) = mass_damper(-0.5);
    let c = PassivityCheck::of(&recs).unwrap();
    let w: Violation = c.worst;
    // Every interval violates, so the worst is the whole run, by |c|∫ẋ².
    assert_eq!((w.t1, w.t2), (recs[0].t, recs.last().unwrap().t));
    assert!((w.violation - injected).abs() <= c.quadrature_error);
    assert!(c.fraction_holding < 0.01, "{}", c.fraction_holding);
}

/// Eq.(50) from t = 0 holds at every period of compliance mode (ω at or below the compliance
/// threshold) and fails only after the force is back inside the region (re-engagement), where the
/// worst sub-interval of the run lies; at the end of the run it holds again.
#[test]
fn eq50_from_t0_holds_through_compliance_mode_and_fails_only_at_re_engagement() {
    let sc = paper(1000.0, 12.0);
    let (rec, div) = passivity::record_run(&sc);
    assert!(div.is_none(), "{div:?}");
    let c = PassivityCheck::of(&rec).unwrap();
    let ev = sc.events.events[0];
    // The force is back inside the region R once ‖a‖(t₂ − t)/δt ≤ R.
    let back_inside = ev.end - ev.ramp * sc.controller.radius / ev.force.norm();
    let thr = sc.controller.mode_thresholds.0;
    let v0 = rec[0].storage.total();
    let s = passivity::cumulative_trapezoid(
        &rec.iter().map(|r| r.t).collect::<Vec<_>>(),
        &rec.iter().map(|r| r.power).collect::<Vec<_>>(),
    );
    let compliant: Vec<usize> = (0..rec.len()).filter(|&k| rec[k].omega <= thr).collect();
    assert!(!compliant.is_empty());
    for &k in &compliant {
        let margin = s[k] - (rec[k].storage.total() - v0);
        assert!(margin >= 0.0, "t = {}: margin {margin}", rec[k].t);
    }
    assert!(!c.failing_spans.is_empty(), "{}", c.report());
    for &(a, _, _) in &c.failing_spans {
        assert!(
            a > back_inside,
            "fails from t = 0 at {a} s, before {back_inside} s"
        );
    }
    assert!(c.margin >= 0.0, "{}", c.report());
    assert_eq!(c.end_stop_energy, 0.0);
    // The worst sub-interval is the re-engagement: more energy appears in V than was exchanged with
    // the environment in either direction, well beyond the trapezoid's error, and the position
    // term ω Σ h(e_q) of Eq.(27) alone, switched back on by ω, stores more than was supplied.
    let w = c.worst;
    assert!(
        w.t1 >= back_inside - ev.ramp && w.t2 <= ev.end + 0.1,
        "{}",
        c.report()
    );
    assert!(
        w.violation - c.quadrature_error > w.supplied_gross,
        "{}",
        c.report()
    );
    assert!(w.stored_by_term[2] > w.supplied, "{}", c.report());
}

/// How the worst sub-interval violation of a window of a run changes with the control period:
/// in the compliance hold it is discretization and vanishes; at mode entry and in vibration
/// suppression it does not.
#[test]
fn sub_interval_violations_vanish_with_the_period_only_in_the_compliance_hold() {
    let worst = |rate: f64| {
        let sc = paper(rate, 8.5);
        let (rec, div) = passivity::record_run(&sc);
        assert!(div.is_none(), "{div:?}");
        let ev = sc.events.events[0];
        // The motor-side sliding error decays with B/(K_θ + D_θ), Eq.(35); two such time constants
        // after the ramp the entry transient has died out.
        let b = sc.plant.model.motor_inertia.x;
        let settle = 2.0 * b / (sc.controller.gains.k_theta.x + sc.plant.model.motor_damping.x);
        let hold = (ev.start + ev.ramp + settle, ev.end - ev.ramp);
        let entry = (ev.start, ev.start + ev.ramp + settle);
        let regulation = (0.5, ev.start - 1e-9);
        [hold, entry, regulation].map(|(a, b)| {
            let c = PassivityCheck::of(passivity::window(&rec, a, b)).unwrap();
            (c.worst.violation, c.quadrature_error, c.worst.supplied)
        })
    };
    let (w1, w2, w4) = (worst(1000.0), worst(2000.0), worst(4000.0));
    let [hold1, entry1, reg1] = w1;
    let [hold2, entry2, reg2] = w2;
    let [hold4, entry4, reg4] = w4;
    // Hold: violated at 1 kHz beyond the trapezoid's error, then at least first-order convergence
    // (halving the period halves the violation).
    assert!(hold1.0 > hold1.1, "{hold1:?}");
    assert!(hold2.0 <= hold1.0 / 2.0, "{hold1:?} {hold2:?}");
    assert!(hold4.0 <= hold2.0 / 2.0, "{hold2:?} {hold4:?}");
    // Entry (ω falls, θ_d steps): violated by more than it was supplied, at every rate, and not
    // shrinking with the period.
    for e in [entry1, entry2, entry4] {
        assert!(e.0 > e.2.max(0.0) + e.1, "{e:?}");
    }
    assert!(entry4.0 > entry1.0 / 2.0, "{entry1:?} {entry4:?}");
    // Vibration suppression with no force: V rises on some interval with no supply at all, and
    // that does not shrink with the period either.
    for r in [reg1, reg2, reg4] {
        assert!(r.0 > 0.0 && r.2 == 0.0, "{r:?}");
    }
    assert!(reg4.0 > reg1.0 / 2.0, "{reg1:?} {reg4:?}");
}
