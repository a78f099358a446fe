//! The unified law, Eqs.(6)–(25): the equations as free functions, and one control period split in
//! two — [`Controller::unified_step`] evaluates every term and state derivative of the period from
//! the measurement without changing anything (`&self`), [`Controller::advance_unified`] then moves
//! the states over the period by forward Euler (`&mut self`).

use super::UnifiedGains;
use super::{classify, Controller, Law, Measurement, ObserverInit, Output, Rates, SBracket, Terms};
use crate::model::gravity_regressor;
use nalgebra::{Vector2, Vector3, Vector4};

/// Eqs.(6)–(7): force region β(f_e) = ‖f_e‖² − R² and weight ω = 1 − 1/(1 + exp(−κβ)).
///
/// Evaluated as ω = 1/(1 + exp(κβ)), algebraically identical and free of overflow for large |κβ|.
pub fn weight_factor(f_e: &Vector2<f64>, radius: f64, kappa: f64) -> (f64, f64) {
    let beta = f_e.norm_squared() - radius * radius;
    let x = kappa * beta;
    let omega = if x > 0.0 {
        let e = (-x).exp();
        e / (1.0 + e)
    } else {
        1.0 / (1.0 + x.exp())
    };
    (beta, omega)
}

/// Eq.(11): sᵢ = [−α₁ᵢ + (α₂ᵢ sign(e_qi) + α₃ᵢ sign(q̇ᵢ))|e_qi|^½] q̇ᵢ − ρᵢ q̇ᵢ Σⱼ θ̇ⱼ².
pub fn vibration_suppression_term(
    g: &UnifiedGains,
    bracket: SBracket,
    e_q: &Vector2<f64>,
    dq: &Vector2<f64>,
    dtheta: &Vector2<f64>,
) -> Vector2<f64> {
    let sum_dtheta2 = dtheta.norm_squared();
    let sign = match bracket {
        SBracket::AsPrinted => 1.0,
        SBracket::Negated => -1.0,
    };
    Vector2::from_fn(|i, _| {
        let br = g.alpha2[i] * signum(e_q[i]) + g.alpha3[i] * signum(dq[i]);
        (-g.alpha1[i] + sign * br * e_q[i].abs().sqrt()) * dq[i] - g.rho[i] * dq[i] * sum_dtheta2
    })
}

/// The standard signum: sign(0) = 0 (Rust's `f64::signum` gives ±1 at ±0).
fn signum(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Eq.(9): θ_d = q − K⁻¹{ω[K_p arctan(γe_q) + K_d q̇] − Y_q(q)p̂_q − ωs}.
#[allow(clippy::too_many_arguments)] // one argument per symbol of the equation
pub fn desired_input(
    g: &UnifiedGains,
    stiffness: &Vector2<f64>,
    omega: f64,
    q: &Vector2<f64>,
    e_q: &Vector2<f64>,
    dq: &Vector2<f64>,
    p_q: &Vector3<f64>,
    s: &Vector2<f64>,
) -> Vector2<f64> {
    let pd = g
        .k_p
        .component_mul(&g.gamma.component_mul(e_q).map(f64::atan))
        + g.k_d.component_mul(dq);
    let brace = pd * omega - gravity_regressor(q) * p_q - s * omega;
    q - brace.component_div(stiffness)
}

/// One period of the unified law, evaluated at a measurement: what it returns and the time
/// derivatives of every state it integrates. The observer's values are those at the start of the
/// period, after the observer start of the first update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct UnifiedStep {
    /// τ, the mode and the terms the controller returns for the period.
    pub output: Output,
    /// ω after the filter (the filter's new state).
    pub omega: f64,
    /// θ̂_d at the start of the period.
    pub theta_hat_d: Vector2<f64>,
    /// φ at the start of the period.
    pub phi: Vector2<f64>,
    /// θ̂̇_d = φ + λ_o e_o, Eq.(20), first line.
    pub dtheta_hat_d: Vector2<f64>,
    /// θ̂̈_d from the filtered difference (the filter's new state).
    pub ddtheta_hat_d: Vector2<f64>,
    /// φ̇, Eq.(20), second line.
    pub dphi: Vector2<f64>,
    /// p̂̇_q, Eq.(10).
    pub dp_q: Vector3<f64>,
    /// p̂̇_θ, Eq.(25).
    pub dp_theta: Vector4<f64>,
    /// (p̂̇_θbo, p̂̇_θdo), Eq.(21).
    pub dp_theta_o: Vector4<f64>,
}

impl Controller {
    /// One period of the unified law: the terms, then the states advanced with the torque returned.
    pub(super) fn update_unified(&mut self, m: &Measurement) -> Output {
        let step = self.unified_step(m);
        self.advance_unified(&step);
        step.output
    }

    /// Evaluates the period at `m` from the current state, changing nothing: Eqs.(6)–(7), (9), (11),
    /// the observer's output (20), the reference and sliding vectors (22)–(23), the torque (24), and
    /// the derivatives of the adaptive estimates (10), (21), (25) and of the observer (20).
    pub(super) fn unified_step(&self, m: &Measurement) -> UnifiedStep {
        let c = &self.cfg;
        let st = &self.st;
        let g = &c.gains;
        let k = &c.stiffness;
        // The filter's sample time: the time since the previous measurement (Controller::update_after).
        let dt = self.elapsed;
        let w = self.weight(&m.f_e);

        // Eq.(11), Eq.(9).
        let e_q = m.q - c.q_d;
        let s = if c.law == Law::UnifiedNoS {
            Vector2::zeros()
        } else {
            vibration_suppression_term(g, c.s_bracket, &e_q, &m.dq, &m.dtheta)
        };
        let theta_d = desired_input(g, k, w.omega, &m.q, &e_q, &m.dq, &st.p_q, &s);

        // The observer starts at the first update (and after a restart).
        let (theta_hat_d, phi) = if st.initialized {
            (st.theta_hat_d, st.phi)
        } else {
            let start = match c.observer_init {
                ObserverInit::DesiredInput => theta_d,
                ObserverInit::MotorPosition => m.theta,
            };
            (start, Vector2::zeros())
        };

        // Eq.(20), first line: θ̂̇_d = φ + λ_o e_o.
        let e_o = theta_d - theta_hat_d;
        let dtheta_hat_d = phi + e_o * g.lambda_o;
        // θ̂̈_d by a first-order filtered difference, y_k = (T y_{k−1} + x_k − x_{k−1}) / (T + dt).
        let ddtheta_hat_d = if st.initialized {
            let tc = c.derivative_time_constant;
            (st.ddtheta_hat_d * tc + (dtheta_hat_d - st.prev_dtheta_hat_d)) / (tc + dt)
        } else {
            Vector2::zeros()
        };

        // Eqs.(22)–(23): ê_θ = θ − θ̂_d, θ̂̇_r = θ̂̇_d − λ_θ ê_θ, ê_sθ = θ̇ − θ̂̇_r; θ̂̈_r by the chain rule.
        let e_theta_hat = m.theta - theta_hat_d;
        let dtheta_r = dtheta_hat_d - e_theta_hat * g.lambda_theta;
        let ddtheta_r = ddtheta_hat_d - (m.dtheta - dtheta_hat_d) * g.lambda_theta;
        let e_s = m.dtheta - dtheta_r;

        // Eq.(24): τ = K(θ − q) − K_θ ê_sθ + Y_θ(θ̂̇_r, θ̂̈_r) p̂_θ, with Y_θ p̂_θ = B̂ θ̂̈_r + D̂_θ θ̂̇_r (Eq.(4)).
        let spring = k.component_mul(&(m.theta - m.q));
        let b_hat = Vector2::new(st.p_theta[0], st.p_theta[1]);
        let d_hat = Vector2::new(st.p_theta[2], st.p_theta[3]);
        let tau_unsat = spring - g.k_theta.component_mul(&e_s)
            + b_hat.component_mul(&ddtheta_r)
            + d_hat.component_mul(&dtheta_r);
        let (tau, saturated) = self.saturate(tau_unsat);

        // The derivatives, with the torque actually applied.
        // Eq.(10): p̂̇_q = −Γ_q Y_qᵀ(q) q̇.
        let dp_q = -g
            .gamma_q
            .component_mul(&(gravity_regressor(&m.q).transpose() * m.dq));
        // Eq.(25): p̂̇_θ = −Γ_θ Y_θᵀ(θ̂̇_r, θ̂̈_r) ê_sθ, Y_θ = [diag(θ̂̈_r) diag(θ̂̇_r)].
        let y_e = Vector4::new(
            ddtheta_r.x * e_s.x,
            ddtheta_r.y * e_s.y,
            dtheta_r.x * e_s.x,
            dtheta_r.y * e_s.y,
        );
        let dp_theta = -g.gamma_theta.component_mul(&y_e);
        // Eq.(20), second line: φ̇ = B̂_o⁻¹[τ − K(θ − q) − D̂_θo φ + K_o e_o].
        let b_o = Vector2::new(st.p_theta_o[0], st.p_theta_o[1]);
        let d_o = Vector2::new(st.p_theta_o[2], st.p_theta_o[3]);
        let dphi = (tau - spring - d_o.component_mul(&phi) + g.k_o.component_mul(&e_o))
            .component_div(&b_o);
        // Eq.(21): p̂̇_θbo = −Γ_θbo Y_θb(φ̇) z, p̂̇_θdo = −Γ_θdo Y_θd(φ) z, z = θ̇ − φ.
        let z = m.dtheta - phi;
        let db_o = -g.gamma_theta_bo.component_mul(&dphi.component_mul(&z));
        let dd_o = -g.gamma_theta_do.component_mul(&phi.component_mul(&z));

        let terms = Terms {
            beta: w.beta,
            omega_raw: w.omega_raw,
            omega: w.omega,
            e_q,
            s,
            theta_d,
            theta_hat_d,
            e_o,
            e_s,
            p_q: st.p_q,
            p_theta: st.p_theta,
            p_theta_o: st.p_theta_o,
            tau_unsaturated: tau_unsat,
            saturated,
        };
        UnifiedStep {
            output: Output {
                tau,
                mode: classify(w.omega, c.mode_thresholds),
                terms,
            },
            omega: w.omega,
            theta_hat_d,
            phi,
            dtheta_hat_d,
            ddtheta_hat_d,
            dphi,
            dp_q,
            dp_theta,
            dp_theta_o: Vector4::new(db_o.x, db_o.y, dd_o.x, dd_o.y),
        }
    }

    /// Advances the states over [t, t + dt] by forward Euler with the derivatives of `step`
    /// (Eqs.(10), (20), (21), (25)), stores the filters' new values and applies the projection of
    /// Eq.(21), B̂_o ≥ max(B̂, floor), D̂_θo ≥ 0, when it is configured.
    pub(super) fn advance_unified(&mut self, step: &UnifiedStep) {
        let st = &mut self.st;
        st.omega = step.omega;
        st.ddtheta_hat_d = step.ddtheta_hat_d;
        st.prev_dtheta_hat_d = step.dtheta_hat_d;
        st.theta_hat_d = step.theta_hat_d;
        st.phi = step.phi;
        st.rates = Rates {
            dp_q: step.dp_q,
            dp_theta: step.dp_theta,
            dtheta_hat_d: step.dtheta_hat_d,
            dphi: step.dphi,
            dp_theta_o: step.dp_theta_o,
        };
        st.initialized = true;
        self.coast(self.cfg.dt);
    }

    /// Carries the integrated states over `h` seconds by forward Euler with the derivatives of the
    /// last measurement, then applies the projection of Eq.(21) when it is configured.
    pub(super) fn coast(&mut self, h: f64) {
        let st = &mut self.st;
        let r = st.rates;
        st.p_q += r.dp_q * h;
        st.p_theta += r.dp_theta * h;
        st.theta_hat_d += r.dtheta_hat_d * h;
        st.phi += r.dphi * h;
        st.p_theta_o += r.dp_theta_o * h;
        if let Some(floor) = self.cfg.observer_inertia_floor {
            for i in 0..2 {
                st.p_theta_o[i] = st.p_theta_o[i].max(st.p_theta[i]).max(floor);
                st.p_theta_o[2 + i] = st.p_theta_o[2 + i].max(0.0);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::ControllerConfig;

    #[test]
    fn weight_factor_limits_and_midpoint() {
        let (b, w) = weight_factor(&Vector2::new(2.0, 0.0), 2.0, 10.0);
        assert_eq!(b, 0.0);
        assert!((w - 0.5).abs() < 1e-15);
        let (b, w) = weight_factor(&Vector2::zeros(), 2.0, 10.0);
        assert_eq!(b, -4.0);
        assert!((w - 1.0 / (1.0 + (-40.0f64).exp())).abs() < 1e-15 && w > 0.999_999);
        // Paper's event force (1.5, −2): β = 6.25 − 4 = 2.25, ω = 1 − 1/(1 + e^−22.5).
        let (b, w) = weight_factor(&Vector2::new(1.5, -2.0), 2.0, 10.0);
        assert!((b - 2.25).abs() < 1e-12);
        assert!((w - (1.0 - 1.0 / (1.0 + (-22.5f64).exp()))).abs() < 1e-15);
        // No overflow far outside the region.
        let (_, w) = weight_factor(&Vector2::new(1e3, 0.0), 2.0, 10.0);
        assert!((0.0..1e-300).contains(&w));
    }

    #[test]
    fn s_matches_hand_calculation() {
        let g = UnifiedGains::paper();
        let e_q = Vector2::new(0.04, -0.09);
        let dq = Vector2::new(0.5, 0.2);
        let dth = Vector2::new(1.0, 2.0);
        let s = vibration_suppression_term(&g, SBracket::AsPrinted, &e_q, &dq, &dth);
        // joint 1: [−3.8 + (1·1 + 3.5·1)·0.2]·0.5 − 1.5·0.5·5 = (−3.8 + 0.9)·0.5 − 3.75 = −5.2
        assert!((s.x - (-5.2)).abs() < 1e-12, "{}", s.x);
        // joint 2: [−2.8 + (0.5·(−1) + 3·1)·0.3]·0.2 − 1.5·0.2·5 = (−2.8 + 0.75)·0.2 − 1.5 = −1.91
        assert!((s.y - (-1.91)).abs() < 1e-12, "{}", s.y);
        let n = vibration_suppression_term(&g, SBracket::Negated, &e_q, &dq, &dth);
        assert!((n.x - ((-3.8 - 0.9) * 0.5 - 3.75)).abs() < 1e-12);
        // s vanishes at rest.
        assert_eq!(
            vibration_suppression_term(&g, SBracket::AsPrinted, &e_q, &Vector2::zeros(), &dth),
            Vector2::zeros()
        );
    }

    #[test]
    fn desired_input_compliance_mode_is_gravity_only() {
        // Eq.(13): with ω = 0, θ_d = q + K⁻¹ Y_q p̂_q.
        let g = UnifiedGains::paper();
        let k = Vector2::new(100.0, 100.0);
        let q = Vector2::new(0.3, 0.2);
        let p = Vector3::new(13.734, 3.924, 3.924);
        let s = Vector2::new(7.0, -3.0);
        let td = desired_input(
            &g,
            &k,
            0.0,
            &q,
            &Vector2::new(0.5, 0.5),
            &Vector2::new(1.0, 1.0),
            &p,
            &s,
        );
        let expect = q + (gravity_regressor(&q) * p) / 100.0;
        assert!((td - expect).norm() < 1e-14);
        // Eq.(12) with ω = 1 and q̇ = 0, s = 0: θ_d = q − K⁻¹[K_p arctan(γ e_q) − ĝ].
        let e_q = Vector2::new(-0.2, 0.1);
        let td = desired_input(
            &g,
            &k,
            1.0,
            &q,
            &e_q,
            &Vector2::zeros(),
            &p,
            &Vector2::zeros(),
        );
        let x = (10.0 * (1.5f64 * -0.2).atan() - (gravity_regressor(&q) * p).x) / 100.0;
        assert!((td.x - (q.x - x)).abs() < 1e-14);
    }

    fn paper_config() -> ControllerConfig {
        crate::config::controller_config(&crate::params::ParamSet::defaults(
            crate::config::CONTROLLER_PARAMS,
        ))
        .unwrap()
    }

    /// Eqs.(20)–(25) and (10) over two updates, recomputed by hand (scalars, joint 1) from the printed
    /// equations, independently of the vector code.
    #[test]
    fn two_updates_follow_eqs_10_and_20_to_25_by_hand() {
        let mut cfg = paper_config();
        cfg.torque_limit = None;
        let (dt, lo, lt, ko, kth, k, tc) = (1e-3, 100.0, 2.0, 80.0, 50.0, 100.0, 0.005);
        let (b, d, bo) = (1.5, 0.2, 1.5);
        let (gq, gth_b, gth_d, gbo) = (5e-4, 1e-3, 5e-3, 1e-3);
        let mut c = Controller::new(cfg);
        let m1 = Measurement {
            q: Vector2::new(0.1, 0.2),
            dq: Vector2::new(0.3, -0.1),
            theta: Vector2::new(0.35, 0.25),
            dtheta: Vector2::new(0.5, 0.1),
            f_e: Vector2::zeros(),
        };
        let o1 = c.update(&m1);
        // First update: θ̂_d(0) = θ_d(0), φ(0) = 0 ⇒ e_o = 0, θ̂̇_d = 0, θ̂̈_d = 0.
        let td = o1.terms.theta_d.x;
        assert_eq!(o1.terms.e_o.x, 0.0);
        let e_th = m1.theta.x - td; // ê_θ
        let dthr = -lt * e_th; // θ̂̇_r, Eq.(23)
        let ddthr = -lt * m1.dtheta.x; // θ̂̈_r
        let es = m1.dtheta.x - dthr; // ê_sθ, Eq.(22)
        let spring = k * (m1.theta.x - m1.q.x);
        let tau = spring - kth * es + b * ddthr + d * dthr; // Eq.(24)
        assert!((o1.tau.x - tau).abs() < 1e-12, "{} vs {tau}", o1.tau.x);
        // State updates over dt (forward Euler), Eqs.(10), (20), (21), (25).
        let st = *c.state();
        let y = crate::model::gravity_regressor(&m1.q);
        let pq1 = 13.734 - dt * gq * (y[(0, 0)] * m1.dq.x + y[(1, 0)] * m1.dq.y);
        assert!((st.p_q.x - pq1).abs() < 1e-15);
        assert!((st.p_theta[0] - (b - dt * gth_b * ddthr * es)).abs() < 1e-15);
        assert!((st.p_theta[2] - (d - dt * gth_d * dthr * es)).abs() < 1e-15);
        let dphi = (tau - spring - 0.0 + ko * 0.0) / bo; // Eq.(20), φ = 0, e_o = 0
        assert!((st.phi.x - dt * dphi).abs() < 1e-15);
        assert_eq!(st.theta_hat_d.x, td); // θ̂̇_d = 0 in the first period
        let z = m1.dtheta.x - 0.0;
        // Eq.(21) and the projection B̂_o ≥ max(B̂, floor).
        let bo_new = (bo - dt * gbo * dphi * z).max(st.p_theta[0]).max(0.1);
        assert!(
            (st.p_theta_o[0] - bo_new).abs() < 1e-15,
            "{} vs {bo_new}",
            st.p_theta_o[0]
        );

        // Second update: e_o ≠ 0, θ̂̇_d = φ + λ_o e_o, filtered difference for θ̂̈_d.
        let m2 = Measurement {
            q: Vector2::new(0.1003, 0.1999),
            dq: Vector2::new(0.31, -0.1),
            theta: Vector2::new(0.3505, 0.2501),
            dtheta: Vector2::new(0.52, 0.1),
            f_e: Vector2::zeros(),
        };
        let o2 = c.update(&m2);
        let eo = o2.terms.theta_d.x - st.theta_hat_d.x;
        assert!((o2.terms.e_o.x - eo).abs() < 1e-15);
        let dthd = st.phi.x + lo * eo;
        let ddthd = (tc * 0.0 + (dthd - 0.0)) / (tc + dt);
        let e_th = m2.theta.x - st.theta_hat_d.x;
        let dthr = dthd - lt * e_th;
        let ddthr = ddthd - lt * (m2.dtheta.x - dthd);
        let es = m2.dtheta.x - dthr;
        let tau2 =
            k * (m2.theta.x - m2.q.x) - kth * es + st.p_theta[0] * ddthr + st.p_theta[2] * dthr;
        assert!((o2.tau.x - tau2).abs() < 1e-9, "{} vs {tau2}", o2.tau.x);
        assert!((o2.terms.e_s.x - es).abs() < 1e-12);
    }

    #[test]
    fn signum_is_zero_at_zero() {
        assert_eq!(signum(0.0), 0.0);
        assert_eq!(signum(-0.0), 0.0);
        assert_eq!(signum(-2.0), -1.0);
    }

    /// The split is exact: evaluating a period changes nothing, and advancing with its derivatives
    /// gives the state `update` leaves, bit for bit.
    #[test]
    fn unified_step_changes_nothing_and_advance_completes_update() {
        let mut c = Controller::new(paper_config());
        let m = Measurement {
            q: Vector2::new(0.1, 0.2),
            dq: Vector2::new(0.3, -0.1),
            theta: Vector2::new(0.35, 0.25),
            dtheta: Vector2::new(0.5, 0.1),
            f_e: Vector2::new(1.0, 2.5),
        };
        for _ in 0..3 {
            let before = *c.state();
            let step = c.unified_step(&m);
            assert_eq!(*c.state(), before);
            assert_eq!(c.unified_step(&m), step);
            let mut twin = c.clone();
            let out = twin.update(&m);
            assert_eq!(out, step.output);
            c.advance_unified(&step);
            assert_eq!(*c.state(), *twin.state());
        }
    }

    /// A measurement `n` periods after the previous one is one Euler step of n·dt: the same as a
    /// controller whose period is n·dt, up to rounding (the carried state is x + dt·f + (n−1)·dt·f
    /// there, x + n·dt·f here). One period is `update`, bit for bit.
    #[test]
    fn update_after_n_periods_is_one_euler_step_of_n_periods() {
        let m = |k: f64| Measurement {
            q: Vector2::new(0.1 + 0.01 * k, 0.2),
            dq: Vector2::new(0.3, -0.1 * k),
            theta: Vector2::new(0.35, 0.25 + 0.02 * k),
            dtheta: Vector2::new(0.5, 0.1),
            f_e: Vector2::new(1.0 + k, 2.5),
        };
        let mut cfg = paper_config();
        cfg.omega_fall_time_constant = 0.02;
        cfg.omega_rise_time_constant = 0.05;
        for n in [2u32, 3, 7] {
            let mut per = Controller::new(cfg.clone());
            let mut long = cfg.clone();
            long.dt = f64::from(n) * cfg.dt;
            let mut long = Controller::new(long);
            let (mut one, mut plain) = (Controller::new(cfg.clone()), Controller::new(cfg.clone()));
            for k in 0..4 {
                let x = m(f64::from(k));
                let a = per.update_after(&x, n);
                let b = long.update(&x);
                assert!(
                    (a.tau - b.tau).norm() < 1e-9,
                    "n = {n}, k = {k}: {} vs {}",
                    a.tau,
                    b.tau
                );
                assert!((a.terms.omega - b.terms.omega).abs() < 1e-12);
                // The state each period starts from: carried over the n periods in both.
                let (ta, tb) = (a.terms, b.terms);
                assert!((ta.theta_hat_d - tb.theta_hat_d).norm() < 1e-12);
                assert!(
                    (ta.p_theta - tb.p_theta).norm() < 1e-9 && (ta.p_q - tb.p_q).norm() < 1e-12
                );
                assert!((ta.e_s - tb.e_s).norm() < 1e-9, "{} vs {}", ta.e_s, tb.e_s);
                assert_eq!(one.update_after(&x, 1), plain.update(&x));
                assert_eq!(one.state(), plain.state());
            }
        }
    }
}
