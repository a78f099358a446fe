//! The unified vibration suppression and compliance controller, Eqs.(6)–(25), and its baselines.
//!
//! One [`Controller::update`] per control period: it reads a [`Measurement`], returns the motor torque
//! and every internal term a user may want to plot ([`Terms`]), then advances its own states (adaptive
//! estimates, observer, filters) over the period with the torque it returned. It never allocates and
//! never fails; configurations are validated when they are built (see [`crate::config`]).

use crate::model::gravity_regressor;
use nalgebra::{Vector2, Vector3, Vector4};

/// What the controller measures each period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// Link positions q \[rad\].
    pub q: Vector2<f64>,
    /// Link velocities q̇ \[rad/s\].
    pub dq: Vector2<f64>,
    /// Motor positions θ \[rad\].
    pub theta: Vector2<f64>,
    /// Motor velocities θ̇ \[rad/s\].
    pub dtheta: Vector2<f64>,
    /// External tip force f_e as a force sensor measures it \[N\], base frame.
    pub f_e: Vector2<f64>,
}

impl Measurement {
    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        [self.q, self.dq, self.theta, self.dtheta, self.f_e]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
    }
}

/// Which control law runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    /// The paper's unified controller, Eqs.(6)–(25).
    Unified,
    /// The same controller without the vibration suppression term (s ≡ 0), the paper's comparison.
    UnifiedNoS,
    /// Motor-side PD with constant gravity compensation (Tomei 1991, the paper's ref. \[5\]).
    MotorPd,
    /// Resonance ratio control (the paper's ref. \[16\]): torsion-torque feedback sets the resonance
    /// ratio, a motor PD places the poles; see [`RrcGains`].
    Rrc,
}

impl Law {
    /// Parameter spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Law::Unified => "unified",
            Law::UnifiedNoS => "unified_no_s",
            Law::MotorPd => "motor_pd",
            Law::Rrc => "rrc",
        }
    }
}

/// Reading of the bracket in Eq.(11).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SBracket {
    /// As printed: −α₁ + [α₂ sign(e_q) + α₃ sign(q̇)]|e_q|^½.
    AsPrinted,
    /// The opposite sign of the bracket: −α₁ − [α₂ sign(e_q) + α₃ sign(q̇)]|e_q|^½ (the proof's
    /// conditions (46), (49) hold for either).
    Negated,
}

/// How the observer's θ̂_d starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObserverInit {
    /// θ̂_d(0) = θ_d(0), φ(0) = 0: e_o(0) = 0 (stable).
    DesiredInput,
    /// θ̂_d(0) = θ(0), φ(0) = 0 (diverges within 0.1 s with Eq.(61) gains; kept to show it).
    MotorPosition,
}

/// The controller's operating mode, a reading of ω.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// ω at or above the upper threshold: position control with vibration suppression, Eq.(12).
    VibrationSuppression,
    /// Between the thresholds.
    Transition,
    /// ω at or below the lower threshold: passive compliance, Eq.(13).
    Compliance,
}

impl Mode {
    /// The string published on the mode topic.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::VibrationSuppression => "vibration_suppression",
            Mode::Transition => "transition",
            Mode::Compliance => "compliance",
        }
    }
}

/// Gains and settings of the unified controller (Eq.(61) by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnifiedGains {
    /// K_p, Eq.(9) \[N·m\] (10, 10).
    pub k_p: Vector2<f64>,
    /// K_d, Eq.(9) \[N·m·s/rad\] (2, 2).
    pub k_d: Vector2<f64>,
    /// γ, Eq.(9) \[1/rad\] (1.5, 1.5).
    pub gamma: Vector2<f64>,
    /// α₁ᵢ, Eq.(11) (3.8, 2.8).
    pub alpha1: Vector2<f64>,
    /// α₂ᵢ, Eq.(11) (1, 0.5).
    pub alpha2: Vector2<f64>,
    /// α₃ᵢ, Eq.(11) (3.5, 3).
    pub alpha3: Vector2<f64>,
    /// ρᵢ, Eq.(11) (1.5, 1.5).
    pub rho: Vector2<f64>,
    /// λ_o, Eq.(20) (100).
    pub lambda_o: f64,
    /// λ_θ, Eqs.(16), (23) (2).
    pub lambda_theta: f64,
    /// K_o (printed K_e), Eq.(20) (80, 80).
    pub k_o: Vector2<f64>,
    /// K_θ, Eq.(24) (50, 50).
    pub k_theta: Vector2<f64>,
    /// Γ_q, Eq.(10) (5e-4 ×3).
    pub gamma_q: Vector3<f64>,
    /// Γ_θ, Eq.(25) (1e-3, 1e-3, 5e-3, 5e-3).
    pub gamma_theta: Vector4<f64>,
    /// Γ_θbo, Eq.(21) (1e-3, 1e-3).
    pub gamma_theta_bo: Vector2<f64>,
    /// Γ_θdo, Eq.(21) (1e-3, 1e-3).
    pub gamma_theta_do: Vector2<f64>,
}

impl UnifiedGains {
    /// Eq.(61).
    pub fn paper() -> Self {
        Self {
            k_p: Vector2::new(10.0, 10.0),
            k_d: Vector2::new(2.0, 2.0),
            gamma: Vector2::new(1.5, 1.5),
            alpha1: Vector2::new(3.8, 2.8),
            alpha2: Vector2::new(1.0, 0.5),
            alpha3: Vector2::new(3.5, 3.0),
            rho: Vector2::new(1.5, 1.5),
            lambda_o: 100.0,
            lambda_theta: 2.0,
            k_o: Vector2::new(80.0, 80.0),
            k_theta: Vector2::new(50.0, 50.0),
            gamma_q: Vector3::new(5e-4, 5e-4, 5e-4),
            gamma_theta: Vector4::new(1e-3, 1e-3, 5e-3, 5e-3),
            gamma_theta_bo: Vector2::new(1e-3, 1e-3),
            gamma_theta_do: Vector2::new(1e-3, 1e-3),
        }
    }
}

/// Everything the controller is configured with. Built valid by [`crate::config`].
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    /// Control law.
    pub law: Law,
    /// Control period \[s\].
    pub dt: f64,
    /// Desired link position q_d, Eq.(60) \[rad\].
    pub q_d: Vector2<f64>,
    /// Force region radius R, Eq.(6) \[N\].
    pub radius: f64,
    /// κ of the weight factor, Eq.(7) \[1/N²\].
    pub kappa: f64,
    /// Joint stiffness K the controller assumes (calibrated, Section 1) \[N·m/rad\].
    pub stiffness: Vector2<f64>,
    /// Unified-controller gains.
    pub gains: UnifiedGains,
    /// Initial p̂_q, Eq.(10).
    pub p_q0: Vector3<f64>,
    /// Initial p̂_θ = (B̂₁, B̂₂, d̂_θ1, d̂_θ2), Eq.(25).
    pub p_theta0: Vector4<f64>,
    /// Initial (p̂_θbo, p̂_θdo) = (B̂_o1, B̂_o2, D̂_θo1, D̂_θo2), Eq.(21).
    pub p_theta_o0: Vector4<f64>,
    /// Reading of Eq.(11)'s bracket.
    pub s_bracket: SBracket,
    /// Observer start.
    pub observer_init: ObserverInit,
    /// Projection of Eq.(21): keep B̂_o ≥ max(B̂, floor) and D̂_θo ≥ 0 (None: as printed).
    pub observer_inertia_floor: Option<f64>,
    /// Time constant of the filtered difference that gives θ̂̈_d \[s\]; 0 = raw backward difference.
    pub derivative_time_constant: f64,
    /// Symmetric motor torque limit \[N·m\] (None: unlimited, as the paper).
    pub torque_limit: Option<Vector2<f64>>,
    /// First-order filter time constant on ω when it rises (re-engagement) \[s\]; 0 = none.
    pub omega_rise_time_constant: f64,
    /// First-order filter time constant on ω when it falls (towards compliance) \[s\]; 0 = none.
    pub omega_fall_time_constant: f64,
    /// Mode thresholds on ω: compliance at or below `.0`, vibration suppression at or above `.1`.
    pub mode_thresholds: (f64, f64),
    /// Motor PD baseline gains (K_P, K_D).
    pub motor_pd: (Vector2<f64>, Vector2<f64>),
    /// Resonance ratio control settings.
    pub rrc: RrcSettings,
}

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

/// Internal terms of one update, for topics and plots.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Terms {
    /// β(f_e), Eq.(6) \[N²\].
    pub beta: f64,
    /// ω(f_e) of Eq.(7) before the optional filter.
    pub omega_raw: f64,
    /// ω used by the law (after the optional filter).
    pub omega: f64,
    /// e_q = q − q_d \[rad\].
    pub e_q: Vector2<f64>,
    /// Vibration suppression term s, Eq.(11).
    pub s: Vector2<f64>,
    /// Desired motor input θ_d, Eq.(9) \[rad\].
    pub theta_d: Vector2<f64>,
    /// Observer estimate θ̂_d, Eq.(20) \[rad\].
    pub theta_hat_d: Vector2<f64>,
    /// Observation error e_o = θ_d − θ̂_d \[rad\].
    pub e_o: Vector2<f64>,
    /// Sliding vector ê_sθ, Eq.(22) \[rad/s\].
    pub e_s: Vector2<f64>,
    /// p̂_q, Eq.(10).
    pub p_q: Vector3<f64>,
    /// p̂_θ, Eq.(25).
    pub p_theta: Vector4<f64>,
    /// (p̂_θbo, p̂_θdo), Eq.(21).
    pub p_theta_o: Vector4<f64>,
    /// Torque before saturation \[N·m\].
    pub tau_unsaturated: Vector2<f64>,
    /// Whether each joint's torque was clipped.
    pub saturated: [bool; 2],
}

/// Output of one update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Motor torque τ to apply over the next period \[N·m\].
    pub tau: Vector2<f64>,
    /// Operating mode.
    pub mode: Mode,
    /// Internal terms.
    pub terms: Terms,
}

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

/// Eq.(7) filter and mode classification, shared by every law.
fn classify(omega: f64, thresholds: (f64, f64)) -> Mode {
    if omega <= thresholds.0 {
        Mode::Compliance
    } else if omega >= thresholds.1 {
        Mode::VibrationSuppression
    } else {
        Mode::Transition
    }
}

/// The controller's memory, a plain snapshot-able struct.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerState {
    /// False until the first measurement initialises the observer.
    pub initialized: bool,
    /// p̂_q.
    pub p_q: Vector3<f64>,
    /// p̂_θ.
    pub p_theta: Vector4<f64>,
    /// (p̂_θbo, p̂_θdo).
    pub p_theta_o: Vector4<f64>,
    /// Observer estimate θ̂_d.
    pub theta_hat_d: Vector2<f64>,
    /// Observer auxiliary variable φ.
    pub phi: Vector2<f64>,
    /// Previous θ̂̇_d (for the filtered difference).
    pub prev_dtheta_hat_d: Vector2<f64>,
    /// Filtered θ̂̈_d.
    pub ddtheta_hat_d: Vector2<f64>,
    /// Filtered ω.
    pub omega: f64,
}

/// The controller: a law, its configuration and its state.
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: ControllerConfig,
    st: ControllerState,
    fixed: Baseline,
}

/// What the baseline laws derive from the configuration alone, computed when it is set rather than
/// on every update.
#[derive(Debug, Clone, Copy)]
struct Baseline {
    /// ĝ(q_d) from the initial estimates.
    g_hat: Vector2<f64>,
    /// The motor position that holds it, θ_ref = q_d + K⁻¹ĝ(q_d).
    theta_ref: Vector2<f64>,
    /// RRC gains for B̂ = p̂_θ(0).
    rrc: RrcGains,
}

impl Baseline {
    fn of(c: &ControllerConfig) -> Self {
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
    /// A controller at its initial estimates; the observer starts at the first update.
    pub fn new(cfg: ControllerConfig) -> Self {
        let st = Self::initial_state(&cfg);
        let fixed = Baseline::of(&cfg);
        Self { cfg, st, fixed }
    }

    fn initial_state(cfg: &ControllerConfig) -> ControllerState {
        ControllerState {
            p_q: cfg.p_q0,
            p_theta: cfg.p_theta0,
            p_theta_o: cfg.p_theta_o0,
            omega: 1.0,
            ..Default::default()
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    /// The state (estimates, observer, filters).
    pub fn state(&self) -> &ControllerState {
        &self.st
    }

    /// Back to the initial estimates; the observer restarts at the next update.
    pub fn reset(&mut self) {
        self.st = Self::initial_state(&self.cfg);
    }

    /// Restarts the observer and the filters from the next measurement (after a gap in the
    /// measurements), keeping the adaptive estimates.
    pub fn restart(&mut self) {
        self.st.initialized = false;
    }

    /// Replaces the configuration (runtime retuning) keeping estimates, observer and filters.
    pub fn reconfigure(&mut self, cfg: ControllerConfig) {
        self.fixed = Baseline::of(&cfg);
        self.cfg = cfg;
    }

    /// One control period: returns τ for the coming period and advances the internal states.
    pub fn update(&mut self, m: &Measurement) -> Output {
        match self.cfg.law {
            Law::Unified | Law::UnifiedNoS => self.update_unified(m),
            Law::MotorPd => self.update_motor_pd(m),
            Law::Rrc => self.update_rrc(m),
        }
    }

    /// Eq.(7) plus the optional asymmetric first-order filter on ω.
    fn weight(&mut self, f_e: &Vector2<f64>) -> (f64, f64, f64) {
        let c = &self.cfg;
        let (beta, raw) = weight_factor(f_e, c.radius, c.kappa);
        let tc = if raw > self.st.omega {
            c.omega_rise_time_constant
        } else {
            c.omega_fall_time_constant
        };
        let omega = if !self.st.initialized || tc <= 0.0 {
            raw
        } else {
            self.st.omega + (raw - self.st.omega) * (1.0 - (-c.dt / tc).exp())
        };
        self.st.omega = omega;
        (beta, raw, omega)
    }

    fn saturate(&self, tau: Vector2<f64>) -> (Vector2<f64>, [bool; 2]) {
        match &self.cfg.torque_limit {
            None => (tau, [false; 2]),
            Some(lim) => {
                let t = Vector2::new(tau.x.clamp(-lim.x, lim.x), tau.y.clamp(-lim.y, lim.y));
                (t, [t.x != tau.x, t.y != tau.y])
            }
        }
    }

    fn update_unified(&mut self, m: &Measurement) -> Output {
        let dt = self.cfg.dt;
        let (beta, omega_raw, omega) = self.weight(&m.f_e);
        let c = &self.cfg;
        let g = &c.gains;
        let k = &c.stiffness;

        // Eq.(11), Eq.(9).
        let e_q = m.q - c.q_d;
        let s = if c.law == Law::UnifiedNoS {
            Vector2::zeros()
        } else {
            vibration_suppression_term(g, c.s_bracket, &e_q, &m.dq, &m.dtheta)
        };
        let theta_d = desired_input(g, k, omega, &m.q, &e_q, &m.dq, &self.st.p_q, &s);

        let st = &mut self.st;
        if !st.initialized {
            st.theta_hat_d = match c.observer_init {
                ObserverInit::DesiredInput => theta_d,
                ObserverInit::MotorPosition => m.theta,
            };
            st.phi = Vector2::zeros();
        }

        // Eq.(20), first line: θ̂̇_d = φ + λ_o e_o.
        let e_o = theta_d - st.theta_hat_d;
        let dtheta_hat_d = st.phi + e_o * g.lambda_o;
        // θ̂̈_d by a first-order filtered difference, y_k = (T y_{k−1} + x_k − x_{k−1}) / (T + dt).
        if st.initialized {
            let tc = c.derivative_time_constant;
            st.ddtheta_hat_d =
                (st.ddtheta_hat_d * tc + (dtheta_hat_d - st.prev_dtheta_hat_d)) / (tc + dt);
        } else {
            st.ddtheta_hat_d = Vector2::zeros();
        }
        st.prev_dtheta_hat_d = dtheta_hat_d;
        let ddtheta_hat_d = st.ddtheta_hat_d;

        // Eqs.(22)–(23): ê_θ = θ − θ̂_d, θ̂̇_r = θ̂̇_d − λ_θ ê_θ, ê_sθ = θ̇ − θ̂̇_r; θ̂̈_r by the chain rule.
        let e_theta_hat = m.theta - st.theta_hat_d;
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

        let terms = Terms {
            beta,
            omega_raw,
            omega,
            e_q,
            s,
            theta_d,
            theta_hat_d: self.st.theta_hat_d,
            e_o,
            e_s,
            p_q: self.st.p_q,
            p_theta: self.st.p_theta,
            p_theta_o: self.st.p_theta_o,
            tau_unsaturated: tau_unsat,
            saturated,
        };

        // Advance the states over [t, t + dt] by forward Euler, with the torque actually applied.
        let c = &self.cfg;
        let g = &c.gains;
        let st = &mut self.st;
        // Eq.(10): p̂̇_q = −Γ_q Y_qᵀ(q) q̇.
        st.p_q -= g
            .gamma_q
            .component_mul(&(gravity_regressor(&m.q).transpose() * m.dq))
            * dt;
        // Eq.(25): p̂̇_θ = −Γ_θ Y_θᵀ(θ̂̇_r, θ̂̈_r) ê_sθ, Y_θ = [diag(θ̂̈_r) diag(θ̂̇_r)].
        let y_e = Vector4::new(
            ddtheta_r.x * e_s.x,
            ddtheta_r.y * e_s.y,
            dtheta_r.x * e_s.x,
            dtheta_r.y * e_s.y,
        );
        st.p_theta -= g.gamma_theta.component_mul(&y_e) * dt;
        // Eq.(20), second line: φ̇ = B̂_o⁻¹[τ − K(θ − q) − D̂_θo φ + K_o e_o].
        let b_o = Vector2::new(st.p_theta_o[0], st.p_theta_o[1]);
        let d_o = Vector2::new(st.p_theta_o[2], st.p_theta_o[3]);
        let dphi = (tau - spring - d_o.component_mul(&st.phi) + g.k_o.component_mul(&e_o))
            .component_div(&b_o);
        // Eq.(21): p̂̇_θbo = −Γ_θbo Y_θb(φ̇) z, p̂̇_θdo = −Γ_θdo Y_θd(φ) z, z = θ̇ − φ.
        let z = m.dtheta - st.phi;
        let db_o = -g.gamma_theta_bo.component_mul(&dphi.component_mul(&z));
        let dd_o = -g.gamma_theta_do.component_mul(&st.phi.component_mul(&z));
        st.theta_hat_d += dtheta_hat_d * dt;
        st.phi += dphi * dt;
        st.p_theta_o += Vector4::new(db_o.x, db_o.y, dd_o.x, dd_o.y) * dt;
        if let Some(floor) = c.observer_inertia_floor {
            for i in 0..2 {
                st.p_theta_o[i] = st.p_theta_o[i].max(st.p_theta[i]).max(floor);
                st.p_theta_o[2 + i] = st.p_theta_o[2 + i].max(0.0);
            }
        }
        st.initialized = true;

        Output {
            tau,
            mode: classify(omega, c.mode_thresholds),
            terms,
        }
    }

    /// Tomei's motor PD with constant gravity compensation (the paper's ref. \[5\]):
    /// τ = K_P(θ_ref − θ) − K_D θ̇ + ĝ(q_d), θ_ref = q_d + K⁻¹ĝ(q_d), ĝ = Y_q p̂_q(0) (no adaptation).
    fn update_motor_pd(&mut self, m: &Measurement) -> Output {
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
    fn update_rrc(&mut self, m: &Measurement) -> Output {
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
        (beta, omega_raw, omega): (f64, f64, f64),
        theta_ref: Vector2<f64>,
        tau_unsat: Vector2<f64>,
    ) -> Output {
        let (tau, saturated) = self.saturate(tau_unsat);
        self.st.initialized = true;
        let c = &self.cfg;
        let terms = Terms {
            beta,
            omega_raw,
            omega,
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
            mode: classify(omega, c.mode_thresholds),
            terms,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
