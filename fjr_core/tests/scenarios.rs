//! Closed-loop scenario tests on the shipped configuration files (no network).

use fjr_core::config::ScenarioParams;
use fjr_core::controller::Mode;
use fjr_core::metrics::Metrics;
use fjr_core::params::ParamSources;
use fjr_core::sim::{self, Link, Sample, Scenario};
use std::path::PathBuf;

fn config_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config")
}

fn scenario(overlays: &[&str], overrides: &[(&str, &str)], duration: f64) -> Scenario {
    let mut files = vec![config_dir().join("paper.yaml")];
    files.extend(
        overlays
            .iter()
            .map(|o| config_dir().join("scenarios").join(format!("{o}.yaml"))),
    );
    let mut src = ParamSources::from_files(&files).unwrap();
    src.overrides = overrides
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    // Overrides here are controller parameters; resolve the plant from the files alone.
    let plain = ParamSources::from_files(&files).unwrap();
    let p = ScenarioParams::resolve_each(&plain, &src, "/").unwrap();
    Scenario::from_params(&p, duration).unwrap()
}

fn run(sc: &Scenario) -> (Vec<Sample>, Metrics) {
    let (samples, div) = sim::run_collect(sc);
    let m = sc.metrics(&samples, div.as_ref());
    (samples, m)
}

/// Sum over joints of the link-velocity sign changes after t = 0.5 s: a count of oscillation.
fn oscillations(samples: &[Sample]) -> usize {
    (0..2)
        .map(|i| {
            samples
                .windows(2)
                .filter(|w| {
                    w[0].t > 0.5
                        && (w[0].state.dq[i] > 1e-3) != (w[1].state.dq[i] > 1e-3)
                        && w[1].state.dq[i].abs() > 1e-3
                })
                .count()
        })
        .sum()
}

#[test]
fn regulation_settles_inside_two_percent_in_under_four_seconds() {
    let (_, m) = run(&scenario(&["regulation"], &[], 10.0));
    assert!(m.diverged.is_none(), "{:?}", m.diverged);
    for i in 0..2 {
        let ts = m.settling_time[i]
            .unwrap_or_else(|| panic!("joint {} never settled: {}", i + 1, m.table()));
        assert!(ts < 4.0, "joint {} settles at {ts} s\n{}", i + 1, m.table());
        assert!(
            m.final_error[i] < 1e-3,
            "joint {} final error {}\n{}",
            i + 1,
            m.final_error[i],
            m.table()
        );
    }
}

#[test]
fn without_s_the_links_oscillate_more_and_settle_later() {
    let (with_s, m_s) = run(&scenario(&["regulation"], &[], 10.0));
    let (no_s, m_n) = run(&scenario(&["no_s"], &[], 10.0));
    assert!(m_n.diverged.is_none());
    for i in 0..2 {
        assert!(
            m_n.overshoot_pct[i] > 2.0 * m_s.overshoot_pct[i],
            "overshoot {:?} vs {:?}",
            m_n.overshoot_pct,
            m_s.overshoot_pct
        );
        let (a, b) = (
            m_s.settling_time[i].unwrap(),
            m_n.settling_time[i].unwrap_or(f64::INFINITY),
        );
        assert!(
            b > a + 1.0,
            "joint {}: settling without s {b} s, with s {a} s",
            i + 1
        );
    }
    assert!(
        oscillations(&no_s) > oscillations(&with_s),
        "{} vs {}",
        oscillations(&no_s),
        oscillations(&with_s)
    );
}

#[test]
fn fig4_small_s_overshoots_more_large_s_overshoots_least() {
    let (_, small) = run(&scenario(&["small_s"], &[], 10.0));
    let (_, tuned) = run(&scenario(&["regulation"], &[], 10.0));
    let (_, large) = run(&scenario(&["large_s"], &[], 10.0));
    for i in 0..2 {
        assert!(
            small.overshoot_pct[i] > tuned.overshoot_pct[i]
                && tuned.overshoot_pct[i] > large.overshoot_pct[i]
        );
        assert!(small.settling_time[i].unwrap() > tuned.settling_time[i].unwrap());
    }
}

#[test]
fn compliance_event_switches_modes_promptly_and_returns() {
    let sc = scenario(&[], &[], 12.0);
    let (samples, m) = run(&sc);
    assert!(m.diverged.is_none(), "{:?}", m.diverged);
    let exceed = m.force_first_exceeds_radius.unwrap();
    let below = m.omega_first_below_half.unwrap();
    assert!(
        below >= exceed && below - exceed <= 0.1,
        "ω < 0.5 at {below}, force > R at {exceed}"
    );
    let inside = m.force_last_back_inside.unwrap();
    let above = m.omega_last_above_half.unwrap();
    assert!(
        above >= inside && above - inside <= 0.1,
        "ω > 0.5 at {above}, force back at {inside}"
    );
    // Compliance mode is reached and left.
    let tr = sim::transitions(&samples);
    let comp = tr
        .iter()
        .position(|(_, m)| *m == Mode::Compliance)
        .expect("never compliant");
    assert!(
        tr[comp + 1..]
            .iter()
            .any(|(_, m)| *m == Mode::VibrationSuppression),
        "{tr:?}"
    );
    // Pushed away during the event, back towards q_d after it.
    let before = samples
        .iter()
        .find(|s| s.t >= 6.99)
        .map(|s| (s.state.q - sc.controller.q_d).norm())
        .unwrap();
    let excursion = m.max_excursion_during_events.unwrap();
    assert!(
        excursion > 0.2 && excursion > 50.0 * before,
        "excursion {excursion}, before {before}"
    );
    let after = samples
        .iter()
        .filter(|s| s.t > 8.5)
        .map(|s| (s.state.q - sc.controller.q_d).norm());
    let peak_after = after.clone().fold(0.0, f64::max);
    assert!(
        m.final_error_norm < 0.05 * peak_after.max(excursion),
        "final {} peak {peak_after}",
        m.final_error_norm
    );
    assert!(samples.iter().all(|s| s.out.tau.amax() <= 30.0 + 1e-12));
}

#[test]
fn paper_literal_diverges_immediately_as_the_notes_predict() {
    // Raw backward difference for θ̂̈_d: the hidden fast mode of the sampled loop is unstable.
    let (_, m) = run(&scenario(&["paper_literal"], &[], 12.0));
    let t = m.diverged_at.expect("paper_literal must diverge");
    assert!(t < 1.0, "diverged at {t}");
}

#[test]
fn paper_literal_with_filtered_derivative_diverges_at_reengagement() {
    // Only the derivative filter added: the run survives regulation and compliance, then blows up when
    // ω returns to 1 just before t₂ = 8.5 s (θ_d jumps; K_θλ_o e_o makes kN·m torques).
    let (_, m) = run(&scenario(
        &["paper_literal"],
        &[("derivative_filter.time_constant", "0.005")],
        12.0,
    ));
    let t = m.diverged_at.expect("must diverge at re-engagement");
    assert!((8.3..8.7).contains(&t), "diverged at {t}");
    // Adding only the torque limit keeps it bounded.
    let (_, m) = run(&scenario(
        &["paper_literal"],
        &[
            ("derivative_filter.time_constant", "0.005"),
            ("torque_limit.enabled", "true"),
        ],
        12.0,
    ));
    assert!(m.diverged.is_none(), "{:?}", m.diverged);
}

#[test]
fn observer_started_at_motor_position_blows_up() {
    let (_, m) = run(&scenario(
        &["paper_literal"],
        &[
            ("derivative_filter.time_constant", "0.005"),
            ("observer.init", "motor_position"),
        ],
        2.0,
    ));
    assert!(
        m.diverged_at.is_some_and(|t| t < 0.5),
        "{:?}",
        m.diverged_at
    );
}

#[test]
fn motor_pd_baseline_regulates_without_compliance() {
    let sc = scenario(&["motor_pd"], &[], 12.0);
    let (_, m) = run(&sc);
    assert!(m.diverged.is_none());
    assert!(m.final_error_norm < 5e-3, "{}", m.table());
    // The PD ignores the force region: it resists the push, so the excursion is far smaller than
    // the unified controller's compliant one.
    let (_, unified) = run(&scenario(&[], &[], 12.0));
    assert!(
        m.max_excursion_during_events.unwrap()
            < 0.25 * unified.max_excursion_during_events.unwrap()
    );
}

#[test]
fn rrc_baseline_regulates_without_overshoot_but_slower_than_unified() {
    // The paper's Fig.3: RRC settles later (≈ 4.2 s there) and without overshoot.
    let (_, rrc) = run(&scenario(&["regulation", "rrc"], &[], 10.0));
    let (_, unified) = run(&scenario(&["regulation"], &[], 10.0));
    assert!(rrc.diverged.is_none());
    for i in 0..2 {
        assert!(rrc.overshoot_pct[i] < 1.0, "{}", rrc.table());
        assert!(
            rrc.settling_time[i].unwrap() > unified.settling_time[i].unwrap(),
            "{}",
            rrc.table()
        );
        assert!(rrc.final_error[i] < 1e-3, "{}", rrc.table());
    }
}

#[test]
fn mis_estimated_gravity_sags_but_stays_bounded() {
    // Zero initial gravity estimates: Γ_q = 5e-4 is too small to learn them in 10 s, so the links sag
    // (paper-notes); the loop must stay bounded and the error must be much larger than with nominal.
    let (_, zero) = run(&scenario(
        &["regulation"],
        &[("estimates.p_q", "[0.0, 0.0, 0.0]")],
        10.0,
    ));
    assert!(zero.diverged.is_none(), "{:?}", zero.diverged);
    let (_, nominal) = run(&scenario(&["regulation"], &[], 10.0));
    assert!(
        zero.final_error_norm > 20.0 * nominal.final_error_norm,
        "{} vs {}",
        zero.final_error_norm,
        nominal.final_error_norm
    );
    // 20 % inertia mis-estimates on the motor side: still converges.
    let (_, b) = run(&scenario(
        &["regulation"],
        &[
            ("estimates.p_theta", "[1.2, 1.8, 0.1, 0.3]"),
            ("estimates.p_theta_o", "[1.8, 1.8, 0.1, 0.3]"),
        ],
        10.0,
    ));
    assert!(
        b.diverged.is_none() && b.final_error_norm < 1e-2,
        "{}",
        b.table()
    );
}

#[test]
fn identical_runs_are_bit_for_bit_equal() {
    let sc = scenario(&[], &[], 12.0);
    let (a, _) = run(&sc);
    let (b, _) = run(&sc);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x, y, "runs differ at t = {}", x.t);
    }
}

#[test]
fn controller_rates_agree_once_the_derivative_is_filtered() {
    // 1 kHz and 2 kHz controllers give nearly the same regulation trajectory.
    let at = |rate: &str| {
        let files = [
            config_dir().join("paper.yaml"),
            config_dir().join("scenarios/regulation.yaml"),
        ];
        let mut src = ParamSources::from_files(&files).unwrap();
        src.overrides = vec![("control_rate".into(), rate.into())];
        let p = ScenarioParams::resolve(&src, "/").unwrap();
        let (s, _) = run(&Scenario::from_params(&p, 3.0).unwrap());
        s.last().unwrap().state.q
    };
    let (a, b) = (at("1000.0"), at("2000.0"));
    assert!((a - b).norm() < 5e-3, "{a:?} vs {b:?}");
}

#[test]
fn every_shipped_yaml_parses_for_both_nodes_and_in_a_namespace() {
    let mut files = vec![config_dir().join("paper.yaml")];
    for e in std::fs::read_dir(config_dir().join("scenarios")).unwrap() {
        files.push(e.unwrap().path());
    }
    assert!(files.len() >= 7);
    for f in &files[1..] {
        for ns in ["/", "/robot1"] {
            let src = ParamSources::from_files(&[files[0].clone(), f.clone()]).unwrap();
            let p = ScenarioParams::resolve(&src, ns)
                .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            Scenario::from_params(&p, 1.0).unwrap();
        }
    }
    // The shipped sections are keyed `/**/node`, so a namespace does not lose them.
    let src = ParamSources::from_files(&files[..1]).unwrap();
    let p = ScenarioParams::resolve(&src, "/robot1").unwrap();
    assert_eq!(p.plant.f64s("force_events.start"), &[7.0]);
}

/// The paper's compliance scenario over a link (`sim::run_over_link`): the worst |q − q_d| from 14 s
/// to 20 s (5.5 s after the event ends; the paper's run is back in the band by 12.74 s), per joint in
/// units of its 2 % band.
fn worst_after_event_in_bands(link: impl FnMut(usize) -> Link) -> f64 {
    let sc = scenario(&[], &[], 20.0);
    let (q0, q_d) = (sc.plant.initial.q, sc.controller.q_d);
    let band = (q_d - q0).abs() * 0.02;
    let mut worst = 0.0f64;
    let d = sim::run_over_link(&sc, link, |s| {
        if s.t >= 14.0 {
            let e = (s.state.q - q_d).abs().component_div(&band);
            worst = worst.max(e.max());
        }
    });
    assert!(d.is_none(), "{d:?}");
    worst
}

/// A command can only act once it has arrived. With the shipped gains the arm is back in its band
/// after the push for a sustained delay of up to 3 periods (at 1 kHz: answers within 3 ms); from 4
/// periods on the stiff motor-side loop (K_θ, the observer's λ_o) rings in a limit cycle bounded by
/// the torque limit. The plant's `watchdog.latency_warn` (3 ms) puts this limit on its
/// /diagnostics; docs/RELIABILITY.md ("Delay and loss") has the table.
#[test]
fn a_sustained_delay_of_three_periods_is_tolerated_four_is_not() {
    let sc = scenario(&[], &[], 20.0);
    let mut exact = Vec::new();
    sim::run_over_link(&sc, |_| Link::Delayed(0), |s| exact.push(*s));
    let (plain, _) = sim::run_collect(&sc);
    assert_eq!(exact, plain, "delay 0 is the undelayed loop");
    let w: Vec<f64> = (0..=8)
        .map(|d| worst_after_event_in_bands(|_| Link::Delayed(d)))
        .collect();
    println!("worst |q - q_d| after the event, in 2 % bands, for delays 0..=8 periods: {w:.2?}");
    for (d, &x) in w.iter().enumerate().take(4) {
        assert!(x < 1.0, "delay {d}: {x:.2} bands");
    }
    for (d, &x) in w.iter().enumerate().skip(4) {
        assert!(x > 1.0, "delay {d}: {x:.2} bands");
    }
}

/// Lost states (the plant holds its last command, the controller integrates over the gap), answers
/// otherwise acting one period later as in a realtime loop: `per_mille` of the periods lost in
/// bursts of `burst`, evenly spaced.
fn lossy(per_mille: usize, burst: usize) -> impl FnMut(usize) -> Link {
    let every = burst * 1000 / per_mille;
    move |k| {
        if k % every < burst {
            Link::Lost
        } else {
            Link::Delayed(1)
        }
    }
}

/// With the shipped gains the arm is back in its band after the push with 100 ‰ of the periods
/// lost, in bursts of any length up to the watchdog's 0.1 s; at 200 ‰ in bursts of 10 periods
/// (every 50 ms) it is not. The plant's `watchdog.missed_warn` (100 ‰) puts this limit on its /diagnostics.
#[test]
fn a_tenth_of_the_periods_lost_in_any_burst_is_tolerated_a_fifth_in_bursts_is_not() {
    let bursts = [1, 2, 5, 10, 20, 50, 100];
    let tenth: Vec<f64> = bursts
        .iter()
        .map(|&b| worst_after_event_in_bands(lossy(100, b)))
        .collect();
    let fifth: Vec<f64> = bursts
        .iter()
        .map(|&b| worst_after_event_in_bands(lossy(200, b)))
        .collect();
    println!(
        "worst |q - q_d| after the event, in 2 % bands, for bursts of {bursts:?} periods: \
         100 per mille lost {tenth:.2?}, 200 per mille {fifth:.2?}"
    );
    for (b, x) in bursts.iter().zip(&tenth) {
        assert!(*x < 1.0, "100 per mille in bursts of {b}: {x:.2} bands");
    }
    // Periodic bursts of 5-20 periods (every 25-100 ms) excite the arm: out of the band.
    assert!(
        fifth[3] > 1.0,
        "200 per mille in bursts of 10: {:.2} bands",
        fifth[3]
    );
}
