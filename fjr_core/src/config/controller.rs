//! `fjr_controller_node`'s parameters ([`ControllerParams`], [`CONTROLLER_PARAMS`]) and the settings
//! built from them ([`ControllerSettings`]): the law, Eq.(61)'s gains, the initial estimates, the
//! engineering additions (projection, filters, torque limit), the baselines and the node's own values.

use super::SharedSettings;
use crate::controller::{ControllerConfig, Law, ObserverInit, RrcSettings, SBracket, UnifiedGains};
use crate::params::{declare_params, spelled_enum, ParamError, ParamSet, ParamSpec, ParamValue};
use std::f64::consts::{FRAC_PI_4, FRAC_PI_6};

spelled_enum! {
    /// Where the controller reads the plant's state from (parameter `state_input`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum StateInput {
        /// `dynamic_joint_states` (control_msgs/DynamicJointState): the whole measurement in one
        /// sample per period, as ros2_control's joint_state_broadcaster publishes it.
        DynamicJointStates = "dynamic_joint_states",
        /// `joint_states`, `motor_states` and `fjr/wrench`, matched by stamp: three samples per
        /// period, for a plant that publishes only those (an rclpy script, say).
        SeparateTopics = "separate_topics",
    }
}

declare_params! {
    /// Every parameter of `fjr_controller_node`, typed; [`CONTROLLER_PARAMS`] is its spec table.
    #[derive(Debug, Clone, PartialEq)]
    pub struct ControllerParams {
        ..shared: SharedSettings;
        law: choice<Law> = "law", Law::Unified, OneOf, "", ReadOnly,
            "`unified`: Eqs.(6)–(25); `unified_no_s`: the same without s (Fig.3 comparison); \
            `motor_pd`: Tomei's motor PD with gravity compensation (ref. [5]); `rrc`: resonance \
            ratio control (ref. [16], our gains, see rrc.*).";
        desired_position: vec2 = "desired_position", [FRAC_PI_4, FRAC_PI_6], Finite, "rad", Runtime,
            "q_d, Eq.(60).";
        force_region_radius: f64 = "force_region.radius", 2.0, Positive, "N", Runtime,
            "R, Eq.(6).";
        force_region_kappa: f64 = "force_region.kappa", 10.0, Positive, "1/N²", Runtime,
            "κ, Eq.(7).";
        gains_k_p: vec2 = "gains.k_p", [10.0, 10.0], Positive, "N·m", Runtime,
            "K_p, Eq.(9).";
        gains_k_d: vec2 = "gains.k_d", [2.0, 2.0], Positive, "N·m·s/rad", Runtime,
            "K_d, Eq.(9).";
        gains_gamma: vec2 = "gains.gamma", [1.5, 1.5], Positive, "1/rad", Runtime,
            "γ, Eq.(9).";
        gains_alpha1: vec2 = "gains.alpha1", [3.8, 2.8], Positive, "", Runtime,
            "α₁ᵢ, Eq.(11).";
        gains_alpha2: vec2 = "gains.alpha2", [1.0, 0.5], Positive, "", Runtime,
            "α₂ᵢ, Eq.(11).";
        gains_alpha3: vec2 = "gains.alpha3", [3.5, 3.0], Positive, "", Runtime,
            "α₃ᵢ, Eq.(11).";
        gains_rho: vec2 = "gains.rho", [1.5, 1.5], Positive, "", Runtime,
            "ρᵢ, Eq.(11).";
        gains_lambda_o: f64 = "gains.lambda_o", 100.0, Positive, "1/s", ReadOnly,
            "λ_o, Eq.(20).";
        gains_lambda_theta: f64 = "gains.lambda_theta", 2.0, Positive, "1/s", ReadOnly,
            "λ_θ, Eqs.(16), (23).";
        gains_k_o: vec2 = "gains.k_o", [80.0, 80.0], Positive, "N·m/rad", ReadOnly,
            "Observer gain K_o (printed K_e), Eq.(20).";
        gains_k_theta: vec2 = "gains.k_theta", [50.0, 50.0], Positive, "N·m·s/rad", ReadOnly,
            "K_θ, Eq.(24).";
        adaptation_gamma_q: vec3 = "adaptation.gamma_q",
            [5e-4, 5e-4, 5e-4], NonNegative, "", ReadOnly,
            "Γ_q, Eq.(10) (0 freezes an estimate).";
        adaptation_gamma_theta: vec4 = "adaptation.gamma_theta",
            [1e-3, 1e-3, 5e-3, 5e-3], NonNegative, "", ReadOnly,
            "Γ_θ, Eq.(25).";
        adaptation_gamma_theta_bo: vec2 = "adaptation.gamma_theta_bo",
            [1e-3, 1e-3], NonNegative, "", ReadOnly,
            "Γ_θbo, Eq.(21).";
        adaptation_gamma_theta_do: vec2 = "adaptation.gamma_theta_do",
            [1e-3, 1e-3], NonNegative, "", ReadOnly,
            "Γ_θdo, Eq.(21).";
        model_stiffness: vec2 = "model.stiffness", [100.0, 100.0], Positive, "N·m/rad", ReadOnly,
            "Joint stiffness K the controller assumes (calibrated; Section 1).";
        estimates_p_q: vec3 = "estimates.p_q", [13.734, 3.924, 3.924], Finite, "N·m", ReadOnly,
            "Initial p̂_q for Y_q(q) = [[cos q₁, cos(q₁+q₂), 0], [0, 0, cos(q₁+q₂)]]; nominal \
            ((m₁r₁+m₂l₁)g, m₂r₂g, m₂r₂g).";
        estimates_p_theta: vec4 = "estimates.p_theta", [1.5, 1.5, 0.2, 0.2], Finite, "", ReadOnly,
            "Initial p̂_θ = (B̂₁, B̂₂, d̂_θ1, d̂_θ2), Eq.(25); nominal.";
        estimates_p_theta_o: vec4 = "estimates.p_theta_o",
            [1.5, 1.5, 0.2, 0.2], Finite, "", ReadOnly,
            "Initial observer estimates (B̂_o1, B̂_o2, D̂_θo1, D̂_θo2), Eq.(21); B̂_o must be > 0.";
        vibration_suppression_bracket: choice<SBracket> = "vibration_suppression.bracket",
            SBracket::AsPrinted, OneOf, "", ReadOnly,
            "Sign of the bracket [α₂sign(e_q) + α₃sign(q̇)] in Eq.(11): as printed, or negated.";
        observer_init: choice<ObserverInit> = "observer.init",
            ObserverInit::DesiredInput, OneOf, "", ReadOnly,
            "θ̂_d(0) = θ_d(0) (stable) or θ(0) (diverges with Eq.(61) gains).";
        observer_projection: bool = "observer.projection", true, None, "", ReadOnly,
            "Keep B̂_o ≥ max(B̂, observer.inertia_floor) and D̂_θo ≥ 0 (engineering addition).";
        observer_inertia_floor: f64 = "observer.inertia_floor", 0.1, Positive, "kg·m²", ReadOnly,
            "Lower bound of B̂_o under projection.";
        derivative_filter_time_constant: f64 = "derivative_filter.time_constant",
            0.005, NonNegative, "s", ReadOnly,
            "Time constant of the filtered difference giving θ̂̈_d; 0 = raw backward difference (unstable).";
        torque_limit_enabled: bool = "torque_limit.enabled", true, None, "", Runtime,
            "Saturate the motor torque (engineering addition; the paper has none).";
        torque_limit_max: vec2 = "torque_limit.max", [30.0, 30.0], Positive, "N·m", Runtime,
            "Motor torque limits.";
        omega_filter_rise_time_constant: f64 = "omega_filter.rise_time_constant",
            0.05, NonNegative, "s", Runtime,
            "First-order filter on ω while it rises (re-engagement of position control); 0 = none.";
        omega_filter_fall_time_constant: f64 = "omega_filter.fall_time_constant",
            0.0, NonNegative, "s", Runtime,
            "First-order filter on ω while it falls (entering compliance); 0 = none, compliance at once.";
        mode_compliance_below: f64 = "mode.compliance_below", 0.1, Range(0.0, 1.0), "", Runtime,
            "Mode is `compliance` when ω ≤ this.";
        mode_vibration_suppression_above: f64 = "mode.vibration_suppression_above",
            0.9, Range(0.0, 1.0), "", Runtime,
            "Mode is `vibration_suppression` when ω ≥ this.";
        motor_pd_k_p: vec2 = "motor_pd.k_p", [100.0, 100.0], Positive, "N·m/rad", Runtime,
            "K_P of the motor PD baseline.";
        motor_pd_k_d: vec2 = "motor_pd.k_d", [20.0, 20.0], Positive, "N·m·s/rad", Runtime,
            "K_D of the motor PD baseline.";
        rrc_resonance_ratio: f64 = "rrc.resonance_ratio",
            2.23606797749979, Range(1.0001, 100.0), "", Runtime,
            "RRC baseline: resonance ratio H imposed by torsion-torque feedback; √5 places a \
            critically damped double pole pair at the antiresonance.";
        rrc_load_inertia: vec2 = "rrc.load_inertia",
            [2.006410161513775, 0.58], Positive, "kg·m²", Runtime,
            "RRC baseline: link inertia each joint sees, M_ii(q_d) of Table 1 at Eq.(60)'s q_d.";
        state_input: choice<StateInput> = "state_input", StateInput::DynamicJointStates, OneOf,
            "", ReadOnly,
            "`dynamic_joint_states`: one control_msgs/DynamicJointState per period (the fast \
            path); `separate_topics`: joint_states + motor_states + fjr/wrench matched by stamp.";
        state_timeout: f64 = "state_timeout", 0.1, Positive, "s", Runtime,
            "A state older than this (or none for this long, over the time the controller itself \
            was running: a paused machine stops the plant too) is stale: the controller stops \
            commanding. States that resume with the next period (a starved lockstep plant) go on \
            where they stopped; after any other gap the observer restarts from the new state.";
        ros2_control_enabled: bool = "ros2_control.enabled", false, None, "", ReadOnly,
            "Also publish τ as std_msgs/Float64MultiArray for forward_command_controller.";
        ros2_control_topic: string = "ros2_control.topic",
            "/effort_controller/commands", None, "", ReadOnly,
            "Topic of the ros2_control output.";
    }
}

/// Every parameter of `fjr_controller_node`.
pub static CONTROLLER_PARAMS: &[ParamSpec] = ControllerParams::SPECS;

/// What the controller node runs on.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSettings {
    /// The parameters both nodes share.
    pub shared: SharedSettings,
    /// The controller's configuration.
    pub controller: ControllerConfig,
    /// Where the plant's state comes from.
    pub state_input: StateInput,
    /// A state older than this (or none for this long) is stale \[s\].
    pub state_timeout: f64,
    /// The topic of the ros2_control output when `ros2_control.enabled`.
    pub ros2_control: Option<String>,
}

impl ControllerSettings {
    /// Builds the settings from a validated parameter set, checking the cross-parameter rules.
    pub fn from_params(set: &ParamSet) -> Result<Self, ParamError> {
        Self::from_typed(&ControllerParams::from_params(set)?)
    }

    /// Builds the settings from the typed parameters, checking the cross-parameter rules: B̂_o(0) > 0
    /// and the mode thresholds ordered.
    pub fn from_typed(p: &ControllerParams) -> Result<Self, ParamError> {
        let gains = UnifiedGains {
            k_p: p.gains_k_p,
            k_d: p.gains_k_d,
            gamma: p.gains_gamma,
            alpha1: p.gains_alpha1,
            alpha2: p.gains_alpha2,
            alpha3: p.gains_alpha3,
            rho: p.gains_rho,
            lambda_o: p.gains_lambda_o,
            lambda_theta: p.gains_lambda_theta,
            k_o: p.gains_k_o,
            k_theta: p.gains_k_theta,
            gamma_q: p.adaptation_gamma_q,
            gamma_theta: p.adaptation_gamma_theta,
            gamma_theta_bo: p.adaptation_gamma_theta_bo,
            gamma_theta_do: p.adaptation_gamma_theta_do,
        };
        p.shared.check()?;
        if p.state_input == StateInput::SeparateTopics && !p.shared.user_decimation().every() {
            return Err(ParamError::invalid(
                SharedSettings::user_topics_rate.name,
                ParamValue::Double(p.shared.user_topics_rate),
                format!(
                    "must be 0 (every period) with {} = {}: the controller's states come from \
                     the users' topics",
                    ControllerParams::state_input.name,
                    p.state_input.as_str()
                ),
            ));
        }
        let p_theta_o0 = p.estimates_p_theta_o;
        for i in 0..2 {
            if p_theta_o0[i] <= 0.0 {
                return Err(ParamError::invalid(
                    format!("{}[{i}]", ControllerParams::estimates_p_theta_o.name),
                    ParamValue::Double(p_theta_o0[i]),
                    "must be > 0 (the observer divides by B̂_o)",
                ));
            }
        }
        let thresholds = (p.mode_compliance_below, p.mode_vibration_suppression_above);
        if thresholds.0 >= thresholds.1 {
            return Err(ParamError::invalid(
                ControllerParams::mode_compliance_below.name,
                ParamValue::Double(thresholds.0),
                format!(
                    "must be < {} = {:?}",
                    ControllerParams::mode_vibration_suppression_above.name,
                    thresholds.1
                ),
            ));
        }
        let controller = ControllerConfig {
            law: p.law,
            dt: p.shared.dt(),
            q_d: p.desired_position,
            radius: p.force_region_radius,
            kappa: p.force_region_kappa,
            stiffness: p.model_stiffness,
            gains,
            p_q0: p.estimates_p_q,
            p_theta0: p.estimates_p_theta,
            p_theta_o0,
            s_bracket: p.vibration_suppression_bracket,
            observer_init: p.observer_init,
            observer_inertia_floor: p.observer_projection.then_some(p.observer_inertia_floor),
            derivative_time_constant: p.derivative_filter_time_constant,
            torque_limit: p.torque_limit_enabled.then_some(p.torque_limit_max),
            omega_rise_time_constant: p.omega_filter_rise_time_constant,
            omega_fall_time_constant: p.omega_filter_fall_time_constant,
            mode_thresholds: thresholds,
            motor_pd: (p.motor_pd_k_p, p.motor_pd_k_d),
            rrc: RrcSettings {
                resonance_ratio: p.rrc_resonance_ratio,
                load_inertia: p.rrc_load_inertia,
            },
        };
        Ok(Self {
            shared: p.shared,
            controller,
            state_input: p.state_input,
            state_timeout: p.state_timeout,
            ros2_control: p.ros2_control_enabled.then(|| p.ros2_control_topic.clone()),
        })
    }
}

/// Builds the controller configuration from its parameters
/// ([`ControllerSettings::from_params`] without the rest).
pub fn controller_config(p: &ParamSet) -> Result<ControllerConfig, ParamError> {
    ControllerSettings::from_params(p).map(|s| s.controller)
}
