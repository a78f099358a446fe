//! The passivity claim of the paper, Eq.(50), checked on a recorded run.
//!
//! The paper (Section 3) builds V = V_q + V_θ, Eq.(39), from
//!
//! - Eq.(27): V_q = ½ q̇ᵀM(q)q̇ + ½ p̃_qᵀΓ_q⁻¹p̃_q + ω Σᵢ hᵢ(e_qi), hᵢ of Eq.(28),
//! - Eq.(37): V_θ = ½ ê_sθᵀB ê_sθ + ½ p̃_θᵀΓ_θ⁻¹p̃_θ + λ_θ ê_θᵀK_θ ê_θ + ½ p̃_θoᵀΓ_θo⁻¹p̃_θo + ½ zᵀBz,
//!
//! with p̃ = p − p̂ (true minus estimated parameters), ê_θ = θ − θ̂_d, ê_sθ of Eq.(22) and
//! z = θ̇ − φ (Eq.(21)); shows V̇ + Q = q̇ᵀτ_e, Eq.(43), with Q of Eq.(44); integrates it to Eq.(45);
//! and concludes from Q ≥ 0 (conditions (46), (47)) the passivity inequality
//!
//! ∫₀ᵗ q̇ᵀ(ε) τ_e(ε) dε ≥ V(t) − V(0),   Eq.(50).
//!
//! Since Eq.(43) holds at every instant, Q ≥ 0 gives Eq.(50) on every sub-interval as well:
//! ∫_{t₁}^{t₂} q̇ᵀτ_e ≥ V(t₂) − V(t₁). This module evaluates both on a run.
//!
//! **Which V.** Every one of the eight terms of Eqs.(27) and (37) is evaluated ([`Storage`]): the
//! parameter errors p̃_q, p̃_θ, p̃_θo use the *true* plant parameters, which the offline simulation
//! knows ([`FjrParams::gravity_parameters`], [`FjrParams::motor_parameters`]), M(q) and B are the
//! true plant's, and ω is the weight the law used (after its optional filter). ê_sθ, θ̂_d and the
//! estimates are those the controller computed the period's torque from ([`crate::controller::Terms`]),
//! φ comes from the controller's state at the start of the period ([`crate::sim::run_with_state`]).
//!
//! **Which supply.** τ_e = Jᵀ(q) f_e (Section 1), evaluated exactly as the plant does
//! ([`FjrParams::external_torque`]) at the sampled q and f_e(tₖ); the supply
//! S(t) = ∫₀ᵗ q̇ᵀτ_e is integrated by the trapezoidal rule over the samples. The plant's optional end
//! stops are a second external torque the paper does not have; their power is recorded apart
//! ([`PassivityRecord::end_stop_power`]) and is not part of S.
//!
//! **The check.** With D = V − S, the violation of Eq.(50) over \[t₁, t₂\] is
//! (V(t₂) − V(t₁)) − (S(t₂) − S(t₁)) = D(t₂) − D(t₁); the worst over all pairs t₁ < t₂ is
//! max over t₂ of D(t₂) − min_{t₁<t₂} D(t₁), one pass ([`worst_interval`]).

use crate::controller::{ControllerState, Terms, UnifiedGains};
use crate::model::{FjrParams, FjrState};
use crate::sim::{self, Divergence, Sample, Scenario};
use nalgebra::Vector2;

/// The terms of the paper's Lyapunov function V, Eqs.(27), (37), (39) \[J\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Storage {
    /// ½ q̇ᵀM(q)q̇, Eq.(27), true M.
    pub kinetic: f64,
    /// ½ p̃_qᵀΓ_q⁻¹p̃_q, Eq.(27), p̃_q = p_q − p̂_q.
    pub gravity_estimate: f64,
    /// ω Σᵢ hᵢ(e_qi), Eqs.(27)–(28).
    pub position: f64,
    /// ½ ê_sθᵀB ê_sθ, Eq.(37), true B.
    pub motor_sliding: f64,
    /// ½ p̃_θᵀΓ_θ⁻¹p̃_θ, Eq.(37), p̃_θ = p_θ − p̂_θ.
    pub motor_estimate: f64,
    /// λ_θ ê_θᵀK_θ ê_θ, Eq.(37), ê_θ = θ − θ̂_d.
    pub motor_position: f64,
    /// ½ p̃_θoᵀΓ_θo⁻¹p̃_θo, Eq.(37), p̃_θo = p_θ − (p̂_θbo, p̂_θdo).
    pub observer_estimate: f64,
    /// ½ zᵀBz, Eq.(37), z = θ̇ − φ, true B.
    pub observer_velocity: f64,
}

impl Storage {
    /// Names of the terms, in the order of [`Storage::terms`].
    pub const NAMES: [&'static str; 8] = [
        "kinetic ½q̇ᵀMq̇",
        "gravity estimate ½p̃_qᵀΓ_q⁻¹p̃_q",
        "position ωΣh(e_q)",
        "motor sliding ½ê_sθᵀBê_sθ",
        "motor estimate ½p̃_θᵀΓ_θ⁻¹p̃_θ",
        "motor position λ_θê_θᵀK_θê_θ",
        "observer estimate ½p̃_θoᵀΓ_θo⁻¹p̃_θo",
        "observer velocity ½zᵀBz",
    ];

    /// The terms as an array, in the order of [`Storage::NAMES`].
    pub fn terms(&self) -> [f64; 8] {
        [
            self.kinetic,
            self.gravity_estimate,
            self.position,
            self.motor_sliding,
            self.motor_estimate,
            self.motor_position,
            self.observer_estimate,
            self.observer_velocity,
        ]
    }

    /// V = V_q + V_θ, Eq.(39).
    pub fn total(&self) -> f64 {
        self.terms().iter().sum()
    }
}

/// Eq.(28): hᵢ(e) = K_pᵢ [e arctan(γᵢe) − ln(1 + γᵢ²e²)/(2γᵢ)], ≥ 0 with its minimum 0 at e = 0.
pub fn h(k_p: f64, gamma: f64, e: f64) -> f64 {
    k_p * (e * (gamma * e).atan() - (gamma * gamma * e * e).ln_1p() / (2.0 * gamma))
}

/// What V needs beyond the recorded signals: the true plant and the controller's gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StorageParams {
    /// The true plant (M(q), B, p_q, p_θ).
    pub model: FjrParams,
    /// The unified law's gains (K_p, γ, λ_θ, K_θ, Γ's).
    pub gains: UnifiedGains,
}

impl StorageParams {
    /// The true plant and the controller gains of a scenario.
    pub fn of(sc: &Scenario) -> Self {
        Self {
            model: sc.plant.model,
            gains: sc.controller.gains,
        }
    }

    /// V's terms, Eqs.(27), (37), at the plant state `x`, the law's terms of the period and the
    /// observer's φ at the start of the period.
    pub fn storage(&self, x: &FjrState, terms: &Terms, phi: &Vector2<f64>) -> Storage {
        let (m, g) = (&self.model, &self.gains);
        let b = m.motor_inertia;
        let weighted = |e: &[f64], p: &[f64], gamma: &[f64]| -> f64 {
            e.iter()
                .zip(p)
                .zip(gamma)
                .map(|((a, b), g)| 0.5 * (a - b) * (a - b) / g)
                .sum()
        };
        let p_q = m.gravity_parameters();
        let p_th = m.motor_parameters();
        let gamma_o = [
            g.gamma_theta_bo.x,
            g.gamma_theta_bo.y,
            g.gamma_theta_do.x,
            g.gamma_theta_do.y,
        ];
        let e_theta = x.theta - terms.theta_hat_d;
        let z = x.dtheta - phi;
        Storage {
            kinetic: 0.5 * x.dq.dot(&(m.inertia(&x.q) * x.dq)),
            gravity_estimate: weighted(p_q.as_slice(), terms.p_q.as_slice(), g.gamma_q.as_slice()),
            position: terms.omega
                * (0..2)
                    .map(|i| h(g.k_p[i], g.gamma[i], terms.e_q[i]))
                    .sum::<f64>(),
            motor_sliding: 0.5 * terms.e_s.dot(&b.component_mul(&terms.e_s)),
            motor_estimate: weighted(
                p_th.as_slice(),
                terms.p_theta.as_slice(),
                g.gamma_theta.as_slice(),
            ),
            motor_position: g.lambda_theta * e_theta.dot(&g.k_theta.component_mul(&e_theta)),
            observer_estimate: weighted(p_th.as_slice(), terms.p_theta_o.as_slice(), &gamma_o),
            observer_velocity: 0.5 * z.dot(&b.component_mul(&z)),
        }
    }
}

/// One control period of a run, as the check needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassivityRecord {
    /// tₖ \[s\].
    pub t: f64,
    /// Supplied power q̇ᵀτ_e, τ_e = Jᵀ(q) f_e (Eq.(1)) at tₖ \[W\].
    pub power: f64,
    /// Power q̇ᵀτ_stop of the plant's end stops at tₖ (not part of the supply; 0 without contact) \[W\].
    pub end_stop_power: f64,
    /// V's terms at tₖ.
    pub storage: Storage,
    /// ω the law used at tₖ.
    pub omega: f64,
}

/// The record of one period of a simulated run (`state` as [`sim::run_with_state`] hands it).
pub fn record(
    sc: &Scenario,
    p: &StorageParams,
    s: &Sample,
    state: &ControllerState,
) -> PassivityRecord {
    let x = &s.state;
    let tau_e = sc.plant.model.external_torque(&x.q, &s.f_e);
    let stop = sc
        .plant
        .joint_limits
        .map(|l| l.torque(&x.q, &x.dq))
        .unwrap_or_else(Vector2::zeros);
    PassivityRecord {
        t: s.t,
        power: x.dq.dot(&tau_e),
        end_stop_power: x.dq.dot(&stop),
        storage: p.storage(x, &s.out.terms, &state.phi),
        omega: s.out.terms.omega,
    }
}

/// Runs a scenario of the unified law and records every period for the check.
pub fn record_run(sc: &Scenario) -> (Vec<PassivityRecord>, Option<Divergence>) {
    let p = StorageParams::of(sc);
    let mut v = Vec::with_capacity(sc.steps());
    let d = sim::run_with_state(sc, |s, st| v.push(record(sc, &p, s, st)));
    (v, d)
}

/// The records with t in \[from, to\] (a window whose first record is the check's origin).
pub fn window(records: &[PassivityRecord], from: f64, to: f64) -> &[PassivityRecord] {
    let a = records.partition_point(|r| r.t < from);
    let b = records.partition_point(|r| r.t <= to);
    &records[a..b.max(a)]
}

/// S(tₖ) = ∫_{t₀}^{tₖ} p, trapezoidal rule over the samples (S(t₀) = 0).
pub fn cumulative_trapezoid(t: &[f64], p: &[f64]) -> Vec<f64> {
    let mut s = Vec::with_capacity(t.len());
    let mut acc = 0.0;
    for k in 0..t.len() {
        if k > 0 {
            acc += 0.5 * (t[k] - t[k - 1]) * (p[k] + p[k - 1]);
        }
        s.push(acc);
    }
    s
}

/// Estimate of the trapezoidal rule's error on ∫p over the samples: the rule errs by
/// −(Δt³/12) p″ on each step, and p″ Δt² ≈ pₖ₊₁ − 2pₖ + pₖ₋₁, so Σ (Δt/12)|Δ²p| (steps assumed
/// uniform). Kinks of the force schedule between samples are covered to first order: a kink turns
/// into one large second difference.
pub fn trapezoid_error_estimate(t: &[f64], p: &[f64]) -> f64 {
    (1..p.len().saturating_sub(1))
        .map(|k| (t[k + 1] - t[k - 1]) / 24.0 * (p[k + 1] - 2.0 * p[k] + p[k - 1]).abs())
        .sum()
}

/// The worst violation of Eq.(50) over all pairs i < j: max over j of d\[j\] − min_{i<j} d\[i\], with
/// d = V − S. Returns (i, j, d\[j\] − d\[i\]); a negative value means the inequality holds on every
/// sub-interval with at least that margin. None for fewer than two samples. O(n).
pub fn worst_interval(d: &[f64]) -> Option<(usize, usize, f64)> {
    if d.len() < 2 {
        return None;
    }
    let mut arg_min = 0;
    let mut best = (0, 1, d[1] - d[0]);
    for j in 1..d.len() {
        if d[j] - d[arg_min] > best.2 {
            best = (arg_min, j, d[j] - d[arg_min]);
        }
        if d[j] < d[arg_min] {
            arg_min = j;
        }
    }
    Some(best)
}

/// The worst sub-interval of a check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// t₁ \[s\].
    pub t1: f64,
    /// t₂ \[s\].
    pub t2: f64,
    /// (V(t₂) − V(t₁)) − ∫_{t₁}^{t₂} q̇ᵀτ_e \[J\]; > 0 is a violation of Eq.(50).
    pub violation: f64,
    /// ∫_{t₁}^{t₂} q̇ᵀτ_e, the net energy supplied on the interval \[J\].
    pub supplied: f64,
    /// ∫_{t₁}^{t₂} |q̇ᵀτ_e|, the gross energy exchanged on the interval \[J\].
    pub supplied_gross: f64,
    /// V(t₂) − V(t₁) \[J\].
    pub stored: f64,
    /// V(t₂) − V(t₁) by term, in the order of [`Storage::NAMES`] \[J\].
    pub stored_by_term: [f64; 8],
}

impl Violation {
    /// The violation relative to the net energy supplied on the interval (None unless that is > 0).
    pub fn relative(&self) -> Option<f64> {
        (self.supplied > 0.0).then(|| self.violation / self.supplied)
    }
}

/// Eq.(50) evaluated on a run (or a window of it; its first record is the origin "0").
#[derive(Debug, Clone, PartialEq)]
pub struct PassivityCheck {
    /// First and last time \[s\].
    pub span: (f64, f64),
    /// Number of records.
    pub samples: usize,
    /// S(T) = ∫ q̇ᵀτ_e over the whole span \[J\].
    pub supplied: f64,
    /// V(T) − V(0) \[J\].
    pub stored: f64,
    /// Whole-run margin S(T) − (V(T) − V(0)); ≥ 0 where Eq.(50) holds at T \[J\].
    pub margin: f64,
    /// min over t of S(t) − (V(t) − V(0)), and the t where it is reached.
    pub min_margin_from_start: (f64, f64),
    /// Fraction of the records at which Eq.(50) from the origin holds, S(t) ≥ V(t) − V(0).
    pub fraction_holding: f64,
    /// The maximal runs of records at which Eq.(50) from the origin fails: (first t, last t, min
    /// margin on the run) \[s, s, J\].
    pub failing_spans: Vec<(f64, f64, f64)>,
    /// The worst sub-interval, [`worst_interval`].
    pub worst: Violation,
    /// [`trapezoid_error_estimate`] of S over the span \[J\].
    pub quadrature_error: f64,
    /// ∫ q̇ᵀτ_stop, energy put in by the plant's end stops, not part of S \[J\].
    pub end_stop_energy: f64,
    /// V(0) \[J\].
    pub v0: f64,
}

impl PassivityCheck {
    /// Evaluates Eq.(50) from the first record and on every sub-interval. None for fewer than two
    /// records.
    pub fn of(records: &[PassivityRecord]) -> Option<Self> {
        if records.len() < 2 {
            return None;
        }
        let t: Vec<f64> = records.iter().map(|r| r.t).collect();
        let p: Vec<f64> = records.iter().map(|r| r.power).collect();
        let stops: Vec<f64> = records.iter().map(|r| r.end_stop_power).collect();
        let v: Vec<f64> = records.iter().map(|r| r.storage.total()).collect();
        let s = cumulative_trapezoid(&t, &p);
        let gross = cumulative_trapezoid(&t, &p.iter().map(|x| x.abs()).collect::<Vec<_>>());
        let d: Vec<f64> = v.iter().zip(&s).map(|(v, s)| v - s).collect();
        let n = records.len();
        let margin_at = |k: usize| s[k] - (v[k] - v[0]);
        let (mut min_m, mut min_t, mut holding) = (f64::INFINITY, t[0], 0usize);
        let mut failing_spans: Vec<(f64, f64, f64)> = Vec::new();
        let mut in_failure = false;
        for (k, &tk) in t.iter().enumerate() {
            let m = margin_at(k);
            if m >= 0.0 {
                holding += 1;
                in_failure = false;
            } else if in_failure {
                let last = failing_spans.last_mut().expect("open span");
                (last.1, last.2) = (tk, last.2.min(m));
            } else {
                failing_spans.push((tk, tk, m));
                in_failure = true;
            }
            if m < min_m {
                (min_m, min_t) = (m, tk);
            }
        }
        let (i, j, viol) = worst_interval(&d)?;
        let (a, b) = (records[i].storage.terms(), records[j].storage.terms());
        let worst = Violation {
            t1: t[i],
            t2: t[j],
            violation: viol,
            supplied: s[j] - s[i],
            supplied_gross: gross[j] - gross[i],
            stored: v[j] - v[i],
            stored_by_term: std::array::from_fn(|k| b[k] - a[k]),
        };
        Some(Self {
            span: (t[0], t[n - 1]),
            samples: n,
            supplied: s[n - 1],
            stored: v[n - 1] - v[0],
            margin: margin_at(n - 1),
            min_margin_from_start: (min_m, min_t),
            fraction_holding: holding as f64 / n as f64,
            failing_spans,
            worst,
            quadrature_error: trapezoid_error_estimate(&t, &p),
            end_stop_energy: cumulative_trapezoid(&t, &stops)[n - 1],
            v0: v[0],
        })
    }

    /// A plain-text report.
    pub fn report(&self) -> String {
        let w = &self.worst;
        let mut out = format!(
            "span [{:.3}, {:.3}] s, {} samples, V(0) = {:.6e} J\n\
             supplied ∫q̇ᵀτ_e = {:.6e} J, stored V(T) − V(0) = {:.6e} J, margin = {:.6e} J\n\
             min margin from start = {:.6e} J at t = {:.3} s; Eq.(50) from start holds at {:.2} % of samples\n\
             worst sub-interval [{:.3}, {:.3}] s: violation {:.6e} J (supplied net {:.6e} J, gross {:.6e} J, \
             relative to net {}), stored {:.6e} J\n\
             trapezoid error estimate {:.3e} J, end-stop energy {:.3e} J\n",
            self.span.0,
            self.span.1,
            self.samples,
            self.v0,
            self.supplied,
            self.stored,
            self.margin,
            self.min_margin_from_start.0,
            self.min_margin_from_start.1,
            100.0 * self.fraction_holding,
            w.t1,
            w.t2,
            w.violation,
            w.supplied,
            w.supplied_gross,
            w.relative()
                .map_or("n/a (net supply ≤ 0)".to_string(), |r| format!("{:.3} %", 100.0 * r)),
            w.stored,
            self.quadrature_error,
            self.end_stop_energy,
        );
        for (a, b, m) in self.failing_spans.iter().take(10) {
            out += &format!("    fails from start on [{a:.3}, {b:.3}] s, min margin {m:.6e} J\n");
        }
        out += "    worst sub-interval, V(t2) − V(t1) by term:\n";
        for (name, dv) in Storage::NAMES.iter().zip(w.stored_by_term) {
            out += &format!("    Δ {name:<38} {dv:+.6e} J\n");
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn h_is_nonnegative_with_derivative_eq_29() {
        for &e in &[-2.0, -0.3, -1e-3, 0.0, 1e-3, 0.5, 3.0] {
            assert!(h(10.0, 1.5, e) >= 0.0);
            let d = 1e-6;
            let num = (h(10.0, 1.5, e + d) - h(10.0, 1.5, e - d)) / (2.0 * d);
            assert!((num - 10.0 * (1.5 * e).atan()).abs() < 1e-7, "{e}");
        }
        assert_eq!(h(10.0, 1.5, 0.0), 0.0);
    }

    #[test]
    fn storage_vanishes_at_the_matched_state_and_each_term_is_its_formula() {
        let p = StorageParams {
            model: FjrParams::paper(),
            gains: UnifiedGains::paper(),
        };
        let q = Vector2::new(0.3, -0.2);
        let phi = Vector2::new(0.4, -0.1);
        let x = FjrState {
            q,
            dq: Vector2::zeros(),
            theta: Vector2::new(0.5, 0.1),
            dtheta: phi,
        };
        let matched = Terms {
            omega: 1.0,
            theta_hat_d: x.theta,
            p_q: p.model.gravity_parameters(),
            p_theta: p.model.motor_parameters(),
            p_theta_o: p.model.motor_parameters(),
            ..Default::default()
        };
        assert_eq!(p.storage(&x, &matched, &phi), Storage::default());

        // One deviation per term, each checked against Eqs.(27), (28), (37) by hand.
        let x = FjrState {
            q: Vector2::zeros(),
            dq: Vector2::new(1.0, 0.0),
            theta: Vector2::new(0.5, 0.1) + Vector2::new(0.1, 0.0),
            dtheta: phi + Vector2::new(0.0, 2.0),
        };
        let mut t = matched;
        t.omega = 0.5;
        t.e_q = Vector2::new(0.2, 0.0);
        t.e_s = Vector2::new(0.0, 1.0);
        t.p_q[0] += 0.01;
        t.p_theta[2] -= 0.02;
        t.p_theta_o[1] += 0.03;
        let v = p.storage(&x, &t, &phi);
        // ½ M₁₁ at q₂ = 0: ½ [m₁r₁² + m₂(l₁² + r₂² + 2l₁r₂) + I₁ + I₂] = ½ (0.08 + 0.98 + 1.0).
        assert!((v.kinetic - 1.03).abs() < 1e-12, "{}", v.kinetic);
        assert!((v.gravity_estimate - 0.5 * 1e-4 / 5e-4).abs() < 1e-9);
        let h1 = 10.0 * (0.2 * (0.3f64).atan() - (1.0f64 + 0.09).ln() / 3.0);
        assert!((v.position - 0.5 * h1).abs() < 1e-12);
        assert!((v.motor_sliding - 0.5 * 1.5).abs() < 1e-12);
        assert!((v.motor_estimate - 0.5 * 4e-4 / 5e-3).abs() < 1e-9);
        assert!((v.motor_position - 2.0 * 50.0 * 0.01).abs() < 1e-9);
        assert!((v.observer_estimate - 0.5 * 9e-4 / 1e-3).abs() < 1e-9);
        assert!((v.observer_velocity - 0.5 * 1.5 * 4.0).abs() < 1e-12);
        let sum: f64 = v.terms().iter().sum();
        assert_eq!(v.total(), sum);
    }

    #[test]
    fn trapezoid_is_exact_for_linear_power() {
        let t: Vec<f64> = (0..11).map(|k| k as f64 * 0.1).collect();
        let p: Vec<f64> = t.iter().map(|t| 3.0 * t - 1.0).collect();
        let s = cumulative_trapezoid(&t, &p);
        assert!((s[10] - (1.5 - 1.0)).abs() < 1e-14);
        assert!(trapezoid_error_estimate(&t, &p) < 1e-14);
    }
}
