//! Run metrics: what the paper reports (overshoot, settling) and what compliance needs (ω timing,
//! excursion during force events); [`Mean`], the running mean the nodes' loop statistics use.

use crate::sim::{Divergence, Sample, Scenario};
use nalgebra::Vector2;
use serde::Serialize;

/// Metrics of one run. Times in seconds, angles in radians, torques in N·m.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Simulated time covered \[s\].
    pub duration: f64,
    /// Per joint: overshoot beyond q_d in % of the step q_d − q(0), before the first force event.
    pub overshoot_pct: [f64; 2],
    /// Per joint: time after which |q − q_d| stays inside 2 % of the step, before the first force
    /// event (None: never settled there).
    pub settling_time: [Option<f64>; 2],
    /// Per joint: |q − q_d| at the end.
    pub final_error: [f64; 2],
    /// Per joint: max |τ|.
    pub max_abs_tau: [f64; 2],
    /// Per joint: max |e_o|.
    pub max_abs_e_o: [f64; 2],
    /// First time ‖f_e‖ > R.
    pub force_first_exceeds_radius: Option<f64>,
    /// Last time ‖f_e‖ fell back to ≤ R.
    pub force_last_back_inside: Option<f64>,
    /// First time ω < 0.5.
    pub omega_first_below_half: Option<f64>,
    /// Last time ω rose to ≥ 0.5 from below.
    pub omega_last_above_half: Option<f64>,
    /// Largest ‖q − q_d‖ while a force event is active.
    pub max_excursion_during_events: Option<f64>,
    /// ‖q − q_d‖ at the end.
    pub final_error_norm: f64,
    /// Fraction of periods with a saturated torque.
    pub saturated_fraction: f64,
    /// Whether the run diverged, and why.
    pub diverged: Option<String>,
    /// Time of divergence.
    pub diverged_at: Option<f64>,
}

/// Computes the metrics of a run.
///
/// `q0` is the initial link position, `q_d` the target, `radius` the force region R, `first_event`
/// the start of the first force event (regulation metrics use the samples before it) and
/// `event_active` tells whether a force event is active at time t.
pub fn compute(
    samples: &[Sample],
    divergence: Option<&Divergence>,
    q0: Vector2<f64>,
    q_d: Vector2<f64>,
    radius: f64,
    first_event: Option<f64>,
    event_active: impl Fn(f64) -> bool,
) -> Metrics {
    let reg_end = first_event.unwrap_or(f64::INFINITY);
    let reg: Vec<&Sample> = samples.iter().filter(|s| s.t < reg_end).collect();
    let mut overshoot_pct = [0.0; 2];
    let mut settling_time = [None; 2];
    let mut final_error = [f64::NAN; 2];
    let mut max_abs_tau = [0.0f64; 2];
    let mut max_abs_e_o = [0.0f64; 2];
    for i in 0..2 {
        let step = q_d[i] - q0[i];
        if step.abs() > 1e-12 {
            let over = reg
                .iter()
                .map(|s| (s.state.q[i] - q_d[i]) * step.signum())
                .fold(0.0f64, f64::max);
            overshoot_pct[i] = 100.0 * over / step.abs();
            let band = 0.02 * step.abs();
            let last_out = reg
                .iter()
                .rposition(|s| (s.state.q[i] - q_d[i]).abs() > band);
            settling_time[i] = match last_out {
                None => reg.first().map(|s| s.t),
                Some(k) if k + 1 < reg.len() => Some(reg[k + 1].t),
                Some(_) => None,
            };
        }
        if let Some(s) = samples.last() {
            final_error[i] = (s.state.q[i] - q_d[i]).abs();
        }
        for s in samples {
            max_abs_tau[i] = max_abs_tau[i].max(s.out.tau[i].abs());
            max_abs_e_o[i] = max_abs_e_o[i].max(s.out.terms.e_o[i].abs());
        }
    }
    let outside = |s: &Sample| s.f_e.norm() > radius;
    let force_first_exceeds_radius = samples.iter().find(|s| outside(s)).map(|s| s.t);
    let force_last_back_inside = samples
        .windows(2)
        .rev()
        .find(|w| outside(&w[0]) && !outside(&w[1]))
        .map(|w| w[1].t);
    let omega_first_below_half = samples
        .iter()
        .find(|s| s.out.terms.omega < 0.5)
        .map(|s| s.t);
    let omega_last_above_half = samples
        .windows(2)
        .rev()
        .find(|w| w[0].out.terms.omega < 0.5 && w[1].out.terms.omega >= 0.5)
        .map(|w| w[1].t);
    let max_excursion_during_events = samples
        .iter()
        .filter(|s| event_active(s.t))
        .map(|s| (s.state.q - q_d).norm())
        .fold(None, |m: Option<f64>, e| Some(m.map_or(e, |m| m.max(e))));
    let saturated = samples
        .iter()
        .filter(|s| s.out.terms.saturated.iter().any(|&b| b))
        .count();
    Metrics {
        duration: samples.last().map_or(0.0, |s| s.t),
        overshoot_pct,
        settling_time,
        final_error,
        max_abs_tau,
        max_abs_e_o,
        force_first_exceeds_radius,
        force_last_back_inside,
        omega_first_below_half,
        omega_last_above_half,
        max_excursion_during_events,
        final_error_norm: samples
            .last()
            .map_or(f64::NAN, |s| (s.state.q - q_d).norm()),
        saturated_fraction: if samples.is_empty() {
            0.0
        } else {
            saturated as f64 / samples.len() as f64
        },
        diverged: divergence.map(|d| d.reason.clone()),
        diverged_at: divergence.map(|d| d.t),
    }
}

impl Scenario {
    /// The metrics of a run of this scenario ([`compute`] with the scenario's start, target,
    /// force region and force events).
    ///
    /// (Here rather than in [`crate::sim`] so that `sim` does not depend on `metrics`.)
    pub fn metrics(&self, samples: &[Sample], divergence: Option<&Divergence>) -> Metrics {
        compute(
            samples,
            divergence,
            self.plant.initial.q,
            self.controller.q_d,
            self.controller.radius,
            self.events.events.iter().map(|e| e.start).reduce(f64::min),
            |t| self.events.active(t),
        )
    }
}

impl Metrics {
    /// A human-readable table.
    pub fn table(&self) -> String {
        let opt =
            |v: Option<f64>, unit: &str| v.map_or("—".to_string(), |x| format!("{x:.4} {unit}"));
        let mut s = String::new();
        let mut row =
            |k: &str, a: String, b: String| s.push_str(&format!("  {k:<34} {a:>16} {b:>16}\n"));
        row("metric", "joint 1".into(), "joint 2".into());
        row(
            "overshoot (% of step)",
            format!("{:.3}", self.overshoot_pct[0]),
            format!("{:.3}", self.overshoot_pct[1]),
        );
        row(
            "settling time, 2 % band",
            opt(self.settling_time[0], "s"),
            opt(self.settling_time[1], "s"),
        );
        row(
            "final |q − q_d|",
            format!("{:.3e} rad", self.final_error[0]),
            format!("{:.3e} rad", self.final_error[1]),
        );
        row(
            "max |τ|",
            format!("{:.3} N·m", self.max_abs_tau[0]),
            format!("{:.3} N·m", self.max_abs_tau[1]),
        );
        row(
            "max |e_o|",
            format!("{:.4} rad", self.max_abs_e_o[0]),
            format!("{:.4} rad", self.max_abs_e_o[1]),
        );
        let mut one = |k: &str, v: String| s.push_str(&format!("  {k:<34} {v:>16}\n"));
        one(
            "‖f_e‖ first exceeds R",
            opt(self.force_first_exceeds_radius, "s"),
        );
        one("ω first below 0.5", opt(self.omega_first_below_half, "s"));
        one(
            "‖f_e‖ last back inside R",
            opt(self.force_last_back_inside, "s"),
        );
        one(
            "ω last rises above 0.5",
            opt(self.omega_last_above_half, "s"),
        );
        one(
            "max ‖q − q_d‖ during events",
            opt(self.max_excursion_during_events, "rad"),
        );
        one(
            "final ‖q − q_d‖",
            format!("{:.3e} rad", self.final_error_norm),
        );
        one(
            "saturated periods",
            format!("{:.2} %", 100.0 * self.saturated_fraction),
        );
        one(
            "diverged",
            match (&self.diverged, self.diverged_at) {
                (Some(r), Some(t)) => format!("yes, at t = {t:.4} s: {r}"),
                _ => "no".into(),
            },
        );
        s
    }
}
/// A running mean (sum and count, no storage).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Mean {
    sum: f64,
    n: u64,
}

impl Mean {
    /// Adds one value.
    pub fn add(&mut self, x: f64) {
        self.sum += x;
        self.n += 1;
    }

    /// The mean of the values added, 0 before the first.
    pub fn mean(&self) -> f64 {
        if self.n > 0 {
            self.sum / self.n as f64
        } else {
            0.0
        }
    }

    /// How many values were added.
    pub fn count(&self) -> u64 {
        self.n
    }
}
