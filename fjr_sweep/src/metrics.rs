//! The metrics of a run, accumulated one period at a time: [`MetricsAcc`] gives exactly what
//! `fjr_core::metrics::compute` gives for the same samples (the same operations in the same order,
//! so the same bits; tested below), without storing the 12 000 samples of a 12 s run. A sweep
//! keeps nothing per period but these running values.

use fjr_core::metrics::Metrics;
use fjr_core::nalgebra::Vector2;
use fjr_core::sim::{Divergence, Sample, Scenario};

/// Running values of [`Metrics`] (and the motor energy, which `Metrics` does not carry).
#[derive(Debug, Clone)]
pub struct MetricsAcc {
    q_d: Vector2<f64>,
    radius: f64,
    reg_end: f64,
    step: Vector2<f64>,
    over: [f64; 2],
    settling: [Option<f64>; 2],
    max_abs_tau: [f64; 2],
    max_abs_e_o: [f64; 2],
    force_first_exceeds_radius: Option<f64>,
    force_last_back_inside: Option<f64>,
    omega_first_below_half: Option<f64>,
    omega_last_above_half: Option<f64>,
    max_excursion: Option<f64>,
    saturated: usize,
    n: usize,
    /// Time and link position of the last sample (all that `finish` reads of it; a whole
    /// `Sample` is some 350 bytes to copy every period).
    last: Option<(f64, Vector2<f64>)>,
    prev_outside: bool,
    prev_omega: f64,
    energy: f64,
    dt: f64,
}

impl MetricsAcc {
    /// Accumulator for a run of `sc`.
    pub fn new(sc: &Scenario) -> Self {
        let q0 = sc.plant.initial.q;
        let q_d = sc.controller.q_d;
        let first_event = sc.events.events.iter().map(|e| e.start).reduce(f64::min);
        Self {
            q_d,
            radius: sc.controller.radius,
            reg_end: first_event.unwrap_or(f64::INFINITY),
            step: q_d - q0,
            over: [0.0; 2],
            settling: [None; 2],
            max_abs_tau: [0.0; 2],
            max_abs_e_o: [0.0; 2],
            force_first_exceeds_radius: None,
            force_last_back_inside: None,
            omega_first_below_half: None,
            omega_last_above_half: None,
            max_excursion: None,
            saturated: 0,
            n: 0,
            last: None,
            prev_outside: false,
            prev_omega: f64::NAN,
            energy: 0.0,
            dt: sc.controller.dt,
        }
    }

    /// Adds the next sample; `event_active` tells whether a force event is active at its time.
    pub fn push(&mut self, s: &Sample, event_active: bool) {
        let q_d = self.q_d;
        if s.t < self.reg_end {
            for i in 0..2 {
                let step = self.step[i];
                if step.abs() > 1e-12 {
                    self.over[i] = self.over[i].max((s.state.q[i] - q_d[i]) * step.signum());
                    if (s.state.q[i] - q_d[i]).abs() > 0.02 * step.abs() {
                        self.settling[i] = None;
                    } else if self.settling[i].is_none() {
                        self.settling[i] = Some(s.t);
                    }
                }
            }
        }
        for i in 0..2 {
            self.max_abs_tau[i] = self.max_abs_tau[i].max(s.out.tau[i].abs());
            self.max_abs_e_o[i] = self.max_abs_e_o[i].max(s.out.terms.e_o[i].abs());
            self.energy += (s.out.tau[i] * s.state.dtheta[i]).abs() * self.dt;
        }
        let outside = s.f_e.norm() > self.radius;
        let omega = s.out.terms.omega;
        if outside && self.force_first_exceeds_radius.is_none() {
            self.force_first_exceeds_radius = Some(s.t);
        }
        if omega < 0.5 && self.omega_first_below_half.is_none() {
            self.omega_first_below_half = Some(s.t);
        }
        if self.n > 0 {
            if self.prev_outside && !outside {
                self.force_last_back_inside = Some(s.t);
            }
            if self.prev_omega < 0.5 && omega >= 0.5 {
                self.omega_last_above_half = Some(s.t);
            }
        }
        if event_active {
            let e = (s.state.q - q_d).norm();
            self.max_excursion = Some(self.max_excursion.map_or(e, |m| m.max(e)));
        }
        if s.out.terms.saturated.iter().any(|&b| b) {
            self.saturated += 1;
        }
        self.prev_outside = outside;
        self.prev_omega = omega;
        self.n += 1;
        self.last = Some((s.t, s.state.q));
    }

    /// ∫ Σᵢ |τᵢ θ̇ᵢ| dt over the samples so far \[J\]: the mechanical energy the motors put out
    /// (each period's torque times its motor velocity, either sign counted).
    pub fn energy(&self) -> f64 {
        self.energy
    }

    /// The metrics of the samples pushed, and of the divergence that stopped the run if one did.
    pub fn finish(&self, divergence: Option<&Divergence>) -> Metrics {
        let q_d = self.q_d;
        let mut overshoot_pct = [0.0; 2];
        let mut final_error = [f64::NAN; 2];
        for i in 0..2 {
            let step = self.step[i];
            if step.abs() > 1e-12 {
                overshoot_pct[i] = 100.0 * self.over[i] / step.abs();
            }
            if let Some((_, q)) = &self.last {
                final_error[i] = (q[i] - q_d[i]).abs();
            }
        }
        Metrics {
            duration: self.last.map_or(0.0, |(t, _)| t),
            overshoot_pct,
            settling_time: self.settling,
            final_error,
            max_abs_tau: self.max_abs_tau,
            max_abs_e_o: self.max_abs_e_o,
            force_first_exceeds_radius: self.force_first_exceeds_radius,
            force_last_back_inside: self.force_last_back_inside,
            omega_first_below_half: self.omega_first_below_half,
            omega_last_above_half: self.omega_last_above_half,
            max_excursion_during_events: self.max_excursion,
            final_error_norm: self.last.map_or(f64::NAN, |(_, q)| (q - q_d).norm()),
            saturated_fraction: if self.n == 0 {
                0.0
            } else {
                self.saturated as f64 / self.n as f64
            },
            diverged: divergence.map(|d| d.reason.clone()),
            diverged_at: divergence.map(|d| d.t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamInput;
    use fjr_core::sim::{self, Scenario};
    use std::path::PathBuf;

    fn scenario(files: &[&str], overrides: &[&str]) -> Scenario {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
        let paths: Vec<PathBuf> = files.iter().map(|f| root.join(f)).collect();
        let input =
            ParamInput::from_paths(&paths, overrides.iter().map(|s| s.to_string()).collect())
                .unwrap();
        Scenario::from_params(&input.resolve().unwrap(), 12.0).unwrap()
    }

    /// Streaming equals the stored computation, bit for bit (Metrics: PartialEq on f64; NaN
    /// fields are compared by their bits through Debug), on runs that exercise every field: the
    /// paper's push, no force at all, a diverging run, a run with delayed commands.
    #[test]
    fn streaming_metrics_equal_the_stored_computation() {
        let cases: Vec<(Scenario, usize)> = vec![
            (scenario(&["config/paper.yaml"], &[]), 0),
            (
                scenario(
                    &["config/paper.yaml", "config/scenarios/regulation.yaml"],
                    &[],
                ),
                0,
            ),
            (
                scenario(
                    &["config/paper.yaml", "config/scenarios/paper_literal.yaml"],
                    &[],
                ),
                0,
            ),
            (
                scenario(&["config/paper.yaml"], &["plant:force_events.fx:=[4.0]"]),
                4,
            ),
        ];
        for (sc, delay) in cases {
            let mut samples = Vec::new();
            let mut acc = MetricsAcc::new(&sc);
            let div = sim::run_delayed(&sc, delay, |s| {
                samples.push(*s);
                acc.push(s, sc.events.active(s.t));
            });
            let stored = sc.metrics(&samples, div.as_ref());
            assert_eq!(
                format!("{:?}", acc.finish(div.as_ref())),
                format!("{stored:?}")
            );
        }
    }
}
