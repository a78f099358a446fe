//! The baselines the paper compares against: Tomei's motor PD with constant gravity compensation
//! (ref. \[5\]) and resonance ratio control (ref. \[16\]). Neither has an observer or adaptation; both
//! read ω only to report the mode, and are saturated like the unified law.

use super::{classify, Controller, ControllerConfig, Measurement, Output, Terms, Weight};
use crate::model::gravity_regressor;
use nalgebra::Vector2;

/// Settings of the RRC baseline: the resonance ratio to impose and the link inertia it assumes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrcSettings {
    /// Resonance ratio H = ω_r/ω_a to impose (√5: a critically damped double-double pole).
    pub resonance_ratio: f64,
    /// Link-side inertia seen by each joint, J_L = M_ii(q_d) \[kg·m²\].
    pub load_inertia: Vector2<f64>,
}

/// Gains of resonance ratio control for one configuration, per joint.
///
/// Each joint is treated as a two-inertia system (motor B, load J_L, spring k). Feeding the torsion
/// torque τ_s = k(θ − q) back with gain (1 − K_r), τ = ĝ + (1 − K_r)(τ_s − ĝ) + K_r u, makes the motor
/// look like an inertia J_M' = B/K_r and sets the resonance ratio H = √(1 + J_L/J_M'). With
/// u = K_P(θ_ref − θ) − K_D θ̇ the closed loop's characteristic polynomial is
/// J_M'J_L s⁴ + K_D J_L s³ + (J_M'k + J_L(K_P + k)) s² + K_D k s + K_P k; matching it to
/// (s² + 2ζω_a s + ω_a²)² at the antiresonance ω_a = √(k/J_L) gives K_P = ω_a²J_M',
/// K_D = 4ζω_a J_M' and requires H² = 1 + 4ζ², so H = √5 is the classical critically damped
/// choice. (Our design: the paper names RRC, ref. \[16\], but gives no gains.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrcGains {
    /// Torsion-torque feedback gain K_r.
    pub k_r: Vector2<f64>,
    /// Position gain K_P of the apparent motor \[N·m/rad\].
    pub k_p: Vector2<f64>,
    /// Velocity gain K_D \[N·m·s/rad\].
    pub k_d: Vector2<f64>,
}

impl RrcGains {
    /// Designs the gains for motor inertias `b`, joint stiffness `k` and the settings.
    pub fn design(s: &RrcSettings, b: &Vector2<f64>, k: &Vector2<f64>) -> Self {
        let h2 = s.resonance_ratio * s.resonance_ratio;
        let zeta = (h2 - 1.0).sqrt() / 2.0;
        let mut g = RrcGains {
            k_r: Vector2::zeros(),
            k_p: Vector2::zeros(),
            k_d: Vector2::zeros(),
        };
        for i in 0..2 {
            let j_l = s.load_inertia[i];
            g.k_r[i] = (h2 - 1.0) * b[i] / j_l;
            let j_m = b[i] / g.k_r[i];
            let w_a = (k[i] / j_l).sqrt();
            g.k_p[i] = w_a * w_a * j_m;
            g.k_d[i] = 4.0 * zeta * w_a * j_m;
        }
        g
    }
}

/// What the baseline laws derive from the configuration alone, computed when it is set rather than
/// on every update.
#[derive(Debug, Clone, Copy)]
pub(super) struct Baseline {
    /// ĝ(q_d) from the initial estimates.
    g_hat: Vector2<f64>,
    /// The motor position that holds it, θ_ref = q_d + K⁻¹ĝ(q_d).
    theta_ref: Vector2<f64>,
    /// RRC gains for B̂ = p̂_θ(0).
    rrc: RrcGains,
}

impl Baseline {
    pub(super) fn of(c: &ControllerConfig) -> Self {
        let g_hat = gravity_regressor(&c.q_d) * c.p_q0;
        let b = Vector2::new(c.p_theta0[0], c.p_theta0[1]);
        Self {
            g_hat,
            theta_ref: c.q_d + g_hat.component_div(&c.stiffness),
            rrc: RrcGains::design(&c.rrc, &b, &c.stiffness),
        }
    }
}

impl Controller {
    /// Tomei's motor PD with constant gravity compensation (the paper's ref. \[5\]):
    /// τ = K_P(θ_ref − θ) − K_D θ̇ + ĝ(q_d), θ_ref = q_d + K⁻¹ĝ(q_d), ĝ = Y_q p̂_q(0) (no adaptation).
    pub(super) fn update_motor_pd(&mut self, m: &Measurement) -> Output {
        let w = self.weight(&m.f_e);
        let (kp, kd) = self.cfg.motor_pd;
        let Baseline {
            g_hat, theta_ref, ..
        } = self.fixed;
        let tau_unsat =
            kp.component_mul(&(theta_ref - m.theta)) - kd.component_mul(&m.dtheta) + g_hat;
        self.baseline_output(m, w, theta_ref, tau_unsat)
    }

    /// Resonance ratio control, see [`RrcGains`]:
    /// τ = ĝ + (1 − K_r)(τ_s − ĝ) + K_r[K_P(θ_ref − θ) − K_D θ̇], τ_s = K(θ − q), B from p̂_θ(0).
    pub(super) fn update_rrc(&mut self, m: &Measurement) -> Output {
        let w = self.weight(&m.f_e);
        let c = &self.cfg;
        let Baseline {
            g_hat,
            theta_ref,
            rrc: g,
        } = self.fixed;
        let tau_s = c.stiffness.component_mul(&(m.theta - m.q));
        let u = g.k_p.component_mul(&(theta_ref - m.theta)) - g.k_d.component_mul(&m.dtheta);
        let one_minus_kr = Vector2::new(1.0, 1.0) - g.k_r;
        let tau_unsat =
            g_hat + one_minus_kr.component_mul(&(tau_s - g_hat)) + g.k_r.component_mul(&u);
        self.baseline_output(m, w, theta_ref, tau_unsat)
    }

    /// Output of a baseline law (no observer, no adaptation), saturated like the unified law.
    fn baseline_output(
        &mut self,
        m: &Measurement,
        w: Weight,
        theta_ref: Vector2<f64>,
        tau_unsat: Vector2<f64>,
    ) -> Output {
        let (tau, saturated) = self.saturate(tau_unsat);
        self.st.omega = w.omega;
        self.st.initialized = true;
        let c = &self.cfg;
        let terms = Terms {
            beta: w.beta,
            omega_raw: w.omega_raw,
            omega: w.omega,
            e_q: m.q - c.q_d,
            theta_d: theta_ref,
            theta_hat_d: theta_ref,
            p_q: self.st.p_q,
            p_theta: self.st.p_theta,
            p_theta_o: self.st.p_theta_o,
            tau_unsaturated: tau_unsat,
            saturated,
            ..Default::default()
        };
        Output {
            tau,
            mode: classify(w.omega, c.mode_thresholds),
            terms,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rrc_design_places_a_double_double_pole_at_the_antiresonance() {
        let s = RrcSettings {
            resonance_ratio: 5f64.sqrt(),
            load_inertia: Vector2::new(2.0, 0.5),
        };
        let (b, k) = (Vector2::new(1.5, 1.5), Vector2::new(100.0, 100.0));
        let g = RrcGains::design(&s, &b, &k);
        for i in 0..2 {
            let j_l = s.load_inertia[i];
            let j_m = b[i] / g.k_r[i];
            // Resonance ratio as imposed.
            assert!(((1.0 + j_l / j_m).sqrt() - 5f64.sqrt()).abs() < 1e-12);
            // Characteristic polynomial coefficients (monic) equal (s² + 2ω_a s + ω_a²)².
            let w = (k[i] / j_l).sqrt();
            let a4 = j_m * j_l;
            let c = [
                g.k_d[i] * j_l / a4,
                (j_m * k[i] + j_l * (g.k_p[i] + k[i])) / a4,
                g.k_d[i] * k[i] / a4,
                g.k_p[i] * k[i] / a4,
            ];
            let target = [4.0 * w, 6.0 * w * w, 4.0 * w.powi(3), w.powi(4)];
            for (x, y) in c.iter().zip(target) {
                assert!((x - y).abs() < 1e-9 * y, "{c:?} vs {target:?}");
            }
        }
    }
}
