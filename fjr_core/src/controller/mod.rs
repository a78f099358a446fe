//! The unified vibration suppression and compliance controller, Eqs.(6)–(25), and its baselines.
//!
//! One [`Controller::update`] per control period: it reads a [`Measurement`], returns the motor torque
//! and every internal term a user may want to plot ([`Terms`]), then advances its own states (adaptive
//! estimates, observer, filters) over the period with the torque it returned. It never allocates and
//! never fails; configurations are validated when they are built (see [`crate::config`]).
//!
//! - this module: the types (measurement, configuration, gains, state, output) and the dispatch;
//! - `unified`: the paper's law, its equations as functions ([`weight_factor`],
//!   [`vibration_suppression_term`], [`desired_input`]) and the period split into evaluating the terms
//!   (`&self`) and advancing the states (`&mut self`);
//! - `baselines`: motor PD and resonance ratio control ([`RrcGains`]).

mod baselines;
mod unified;

pub use baselines::{RrcGains, RrcSettings};
pub use unified::{desired_input, vibration_suppression_term, weight_factor};

use baselines::Baseline;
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

crate::params::spelled_enum! {
    /// Which control law runs (parameter `law`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Law {
        /// The paper's unified controller, Eqs.(6)–(25).
        Unified = "unified",
        /// The same controller without the vibration suppression term (s ≡ 0), the paper's comparison.
        UnifiedNoS = "unified_no_s",
        /// Motor-side PD with constant gravity compensation (Tomei 1991, the paper's ref. \[5\]).
        MotorPd = "motor_pd",
        /// Resonance ratio control (the paper's ref. \[16\]): torsion-torque feedback sets the resonance
        /// ratio, a motor PD places the poles; see [`RrcGains`].
        Rrc = "rrc",
    }
}

impl Law {
    /// The unified law, with or without s (the laws with an observer and adaptation).
    pub fn is_unified(self) -> bool {
        matches!(self, Law::Unified | Law::UnifiedNoS)
    }
}

crate::params::spelled_enum! {
    /// Reading of the bracket in Eq.(11) (parameter `vibration_suppression.bracket`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum SBracket {
        /// As printed: −α₁ + [α₂ sign(e_q) + α₃ sign(q̇)]|e_q|^½.
        AsPrinted = "as_printed",
        /// The opposite sign of the bracket: −α₁ − [α₂ sign(e_q) + α₃ sign(q̇)]|e_q|^½ (the proof's
        /// conditions (46), (49) hold for either).
        Negated = "negated",
    }
}

crate::params::spelled_enum! {
    /// How the observer's θ̂_d starts (parameter `observer.init`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum ObserverInit {
        /// θ̂_d(0) = θ_d(0), φ(0) = 0: e_o(0) = 0 (stable).
        DesiredInput = "desired_input",
        /// θ̂_d(0) = θ(0), φ(0) = 0 (diverges within 0.1 s with Eq.(61) gains; kept to show it).
        MotorPosition = "motor_position",
    }
}

crate::params::spelled_enum! {
    /// The controller's operating mode, a reading of ω; spelled as on the `fjr/controller/mode` topic.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Mode {
        /// ω at or above the upper threshold: position control with vibration suppression, Eq.(12).
        VibrationSuppression = "vibration_suppression",
        /// Between the thresholds.
        Transition = "transition",
        /// ω at or below the lower threshold: passive compliance, Eq.(13).
        Compliance = "compliance",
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

/// The mode a value of ω means, shared by every law.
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
    /// The derivatives the last update integrated with, for coasting over missed measurements
    /// ([`Controller::update_after`]).
    pub rates: Rates,
}

/// The time derivatives of the integrated states at the last measurement (unified law).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rates {
    /// p̂̇_q, Eq.(10).
    pub dp_q: Vector3<f64>,
    /// p̂̇_θ, Eq.(25).
    pub dp_theta: Vector4<f64>,
    /// θ̂̇_d, Eq.(20), first line.
    pub dtheta_hat_d: Vector2<f64>,
    /// φ̇, Eq.(20), second line.
    pub dphi: Vector2<f64>,
    /// (p̂̇_θbo, p̂̇_θdo), Eq.(21).
    pub dp_theta_o: Vector4<f64>,
}

/// The controller: a law, its configuration and its state.
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: ControllerConfig,
    st: ControllerState,
    fixed: Baseline,
    /// Time since the previous measurement \[s\]: the sample time of this update's filters.
    elapsed: f64,
}

/// β and ω of one period, Eqs.(6)–(7), with ω after the optional filter.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Weight {
    beta: f64,
    omega_raw: f64,
    omega: f64,
}

impl Controller {
    /// A controller at its initial estimates; the observer starts at the first update.
    pub fn new(cfg: ControllerConfig) -> Self {
        let st = Self::initial_state(&cfg);
        let fixed = Baseline::of(&cfg);
        let elapsed = cfg.dt;
        Self {
            cfg,
            st,
            fixed,
            elapsed,
        }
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
    /// `m` is one period after the previous measurement ([`update_after`](Self::update_after)`(m, 1)`).
    pub fn update(&mut self, m: &Measurement) -> Output {
        self.update_after(m, 1)
    }

    /// As [`update`](Self::update), for a measurement `periods` control periods after the previous
    /// one (a lost sample in between: `periods` = 2).
    ///
    /// The paper's laws are continuous; this controller integrates them by forward Euler, one step
    /// per measurement. When measurements are missed, the step spans the time that passed, not one
    /// period: the estimates and the observer (Eqs.(10), (20), (21), (25)) are first carried over the
    /// `periods − 1` missed periods with the derivatives of the last measurement (so that together
    /// with the last update's own step they make one Euler step of `periods`·dt), and the two filters
    /// (θ̂̈_d's difference and ω's) use `periods`·dt as their sample time. Counting every sample as
    /// one period instead would run the controller's clock slow by the loss rate (at 20 % loss its
    /// observer would integrate 0.8 s per second). `periods` ≤ 1 is one period; before the first
    /// measurement and after [`restart`](Self::restart) there is nothing to carry.
    pub fn update_after(&mut self, m: &Measurement, periods: u32) -> Output {
        let periods = periods.max(1);
        self.elapsed = f64::from(periods) * self.cfg.dt;
        if periods > 1 && self.st.initialized && self.cfg.law.is_unified() {
            self.coast(f64::from(periods - 1) * self.cfg.dt);
        }
        match self.cfg.law {
            Law::Unified | Law::UnifiedNoS => self.update_unified(m),
            Law::MotorPd => self.update_motor_pd(m),
            Law::Rrc => self.update_rrc(m),
        }
    }

    /// Eq.(7) plus the optional asymmetric first-order filter on ω, from the filter's state (the
    /// caller stores the new ω).
    fn weight(&self, f_e: &Vector2<f64>) -> Weight {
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
            self.st.omega + (raw - self.st.omega) * (1.0 - (-self.elapsed / tc).exp())
        };
        Weight {
            beta,
            omega_raw: raw,
            omega,
        }
    }

    /// The symmetric torque limit, when configured, and which joints it clipped.
    fn saturate(&self, tau: Vector2<f64>) -> (Vector2<f64>, [bool; 2]) {
        match &self.cfg.torque_limit {
            None => (tau, [false; 2]),
            Some(lim) => {
                let t = Vector2::new(tau.x.clamp(-lim.x, lim.x), tau.y.clamp(-lim.y, lim.y));
                (t, [t.x != tau.x, t.y != tau.y])
            }
        }
    }
}
