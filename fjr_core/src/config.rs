//! The two nodes' parameter declarations and the typed configurations built from them.
//!
//! [`PLANT_PARAMS`] and [`CONTROLLER_PARAMS`] declare every parameter once (type, default, rule, unit,
//! whether it can change at runtime, description). Defaults are the paper's Table 1 and Eq.(61).
//! [`plant_config`] and [`controller_config`] turn a validated [`ParamSet`] into domain types and check
//! the rules that involve several parameters.

use crate::controller::{ControllerConfig, Law, ObserverInit, RrcSettings, SBracket, UnifiedGains};
use crate::force::{ForceEvent, ForceSchedule};
use crate::model::{FjrParams, FjrState};
use crate::params::{
    DefaultValue as D, ParamError, ParamSet, ParamSources, ParamSpec, ParamType as T, Rule,
};
use crate::plant::{JointLimits, PlantConfig};
use nalgebra::{Vector2, Vector3, Vector4};

/// Plant node name.
pub const PLANT_NODE: &str = "fjr_plant_node";
/// Controller node name.
pub const CONTROLLER_NODE: &str = "fjr_controller_node";

const fn p(
    name: &'static str,
    ty: T,
    default: D,
    rule: Rule,
    unit: &'static str,
    runtime: bool,
    doc: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        ty,
        default,
        rule,
        unit,
        runtime,
        doc,
    }
}
const V2: T = T::DoubleArray(Some(2));
const ANY: T = T::DoubleArray(None);
const RT: bool = true;
const FIXED: bool = false;

/// Clock modes.
pub const CLOCK_MODES: &[&str] = &["realtime", "lockstep"];

macro_rules! shared_params {
    () => {
        [
            p("control_rate", T::Double, D::Double(1000.0), Rule::Range(1.0, 100_000.0), "Hz", FIXED,
              "Control rate: the plant's loop rate and the controller's sample time dt = 1/control_rate (shared, `/**`)."),
            p("clock_mode", T::String, D::Str("realtime"), Rule::OneOf(CLOCK_MODES), "", FIXED,
              "`realtime`: the plant runs on wall-clock deadlines; `lockstep`: it publishes /clock and advances only when the command answering the last state has arrived (shared)."),
            p("use_sim_time", T::Bool, D::Bool(false), Rule::None, "", FIXED,
              "Standard ROS parameter. Plant in realtime mode: follow an external /clock (rosgraph_msgs/Clock), one control period per dt of it, stamps = /clock time. In lockstep the plant is the clock."),
            p("diagnostics_period", T::Double, D::Double(1.0), Rule::Range(0.01, 3600.0), "s", RT,
              "Period of /diagnostics messages."),
        ]
    };
}

/// Every parameter of `fjr_plant_node`.
pub static PLANT_PARAMS: &[ParamSpec] = &{
    let s = shared_params!();
    [
        s[0], s[1], s[2], s[3],
        p("model.link_length", V2, D::Doubles(&[0.5, 0.5]), Rule::Positive, "m", FIXED, "Link lengths l₁, l₂ (Table 1)."),
        p("model.com_distance", V2, D::Doubles(&[0.2, 0.2]), Rule::NonNegative, "m", FIXED, "Joint-to-centre-of-mass distances r₁, r₂ (Table 1)."),
        p("model.link_mass", V2, D::Doubles(&[2.0, 2.0]), Rule::Positive, "kg", FIXED, "Link masses m₁, m₂ (Table 1)."),
        p("model.link_inertia", V2, D::Doubles(&[0.5, 0.5]), Rule::Positive, "kg·m²", FIXED, "Link inertias I₁, I₂ about their centres of mass (Table 1)."),
        p("model.link_damping", V2, D::Doubles(&[0.2, 0.2]), Rule::NonNegative, "N·m·s/rad", FIXED, "Link viscous friction d_q (Table 1)."),
        p("model.stiffness", V2, D::Doubles(&[100.0, 100.0]), Rule::Positive, "N·m/rad", FIXED, "Joint stiffness k (Table 1)."),
        p("model.motor_inertia", V2, D::Doubles(&[1.5, 1.5]), Rule::Positive, "kg·m²", FIXED, "Motor inertias B (Table 1)."),
        p("model.motor_damping", V2, D::Doubles(&[0.2, 0.2]), Rule::NonNegative, "N·m·s/rad", FIXED, "Motor viscous friction d_θ (Table 1)."),
        p("model.gravity", T::Double, D::Double(9.81), Rule::NonNegative, "m/s²", FIXED, "Gravitational acceleration, along −y in the plane of motion."),
        p("integration.substeps", T::Integer, D::Integer(4), Rule::AtLeast(1), "", FIXED, "RK4 substeps per control period."),
        p("initial.q", V2, D::Doubles(&[0.0, 0.0]), Rule::Finite, "rad", FIXED, "Initial link positions."),
        p("initial.dq", V2, D::Doubles(&[0.0, 0.0]), Rule::Finite, "rad/s", FIXED, "Initial link velocities."),
        p("initial.theta_mode", T::String, D::Str("equilibrium"), Rule::OneOf(&["equilibrium", "explicit"]), "", FIXED,
          "`equilibrium`: θ(0) = q(0) + K⁻¹g(q(0)), springs holding gravity; `explicit`: θ(0) = initial.theta."),
        p("initial.theta", V2, D::Doubles(&[0.0, 0.0]), Rule::Finite, "rad", FIXED, "Initial motor positions when initial.theta_mode = explicit."),
        p("initial.dtheta", V2, D::Doubles(&[0.0, 0.0]), Rule::Finite, "rad/s", FIXED, "Initial motor velocities."),
        p("joint_limits.enabled", T::Bool, D::Bool(true), Rule::None, "", FIXED, "Soft end stops on the links."),
        p("joint_limits.lower", V2, D::Doubles(&[-2.9670597283903604, -2.9670597283903604]), Rule::Finite, "rad", FIXED, "Lower link limits (−170°)."),
        p("joint_limits.upper", V2, D::Doubles(&[2.9670597283903604, 2.9670597283903604]), Rule::Finite, "rad", FIXED, "Upper link limits (+170°)."),
        p("joint_limits.stiffness", T::Double, D::Double(2000.0), Rule::Positive, "N·m/rad", FIXED, "End-stop stiffness."),
        p("joint_limits.damping", T::Double, D::Double(20.0), Rule::NonNegative, "N·m·s/rad", FIXED, "End-stop damping (only in contact)."),
        p("force_events.start", ANY, D::Doubles(&[]), Rule::NonNegative, "s", FIXED, "Eq.(63) t₁ of each scheduled tip-force event (parallel arrays)."),
        p("force_events.end", ANY, D::Doubles(&[]), Rule::NonNegative, "s", FIXED, "Eq.(63) t₂ of each event."),
        p("force_events.ramp", ANY, D::Doubles(&[]), Rule::NonNegative, "s", FIXED, "Eq.(63) δt of each event."),
        p("force_events.fx", ANY, D::Doubles(&[]), Rule::Finite, "N", FIXED, "Eq.(63) a₁ (base-frame x) of each event."),
        p("force_events.fy", ANY, D::Doubles(&[]), Rule::Finite, "N", FIXED, "Eq.(63) a₂ (base-frame y) of each event."),
        p("wrench_cmd_timeout", T::Double, D::Double(0.5), Rule::Positive, "s", RT, "An injected wrench (fjr/wrench_cmd) holds until this long after its last message, then is zero."),
        p("watchdog.timeout", T::Double, D::Double(0.1), Rule::Positive, "s", RT, "No torque command for this long (after the first): the plant applies watchdog.action."),
        p("watchdog.action", T::String, D::Str("brake"), Rule::OneOf(&["brake", "damping", "zero_torque"]), "", RT,
          "Safe action while the controller is silent: `brake` locks the motors where they are (as before the first command), `damping` applies τ = −watchdog.damping·θ̇, `zero_torque` lets the arm go limp."),
        p("watchdog.damping", V2, D::Doubles(&[5.0, 5.0]), Rule::NonNegative, "N·m·s/rad", RT, "Motor damping of the watchdog's damping action."),
    ]
};

/// Every parameter of `fjr_controller_node`.
pub static CONTROLLER_PARAMS: &[ParamSpec] = &{
    let s = shared_params!();
    [
        s[0], s[1], s[2], s[3],
        p("law", T::String, D::Str("unified"), Rule::OneOf(&["unified", "unified_no_s", "motor_pd", "rrc"]), "", FIXED,
          "`unified`: Eqs.(6)–(25); `unified_no_s`: the same without s (Fig.3 comparison); `motor_pd`: Tomei's motor PD with gravity compensation (ref. [5]); `rrc`: resonance ratio control (ref. [16], our gains, see rrc.*)."),
        p("desired_position", V2, D::Doubles(&[std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_6]), Rule::Finite, "rad", RT, "q_d, Eq.(60)."),
        p("force_region.radius", T::Double, D::Double(2.0), Rule::Positive, "N", RT, "R, Eq.(6)."),
        p("force_region.kappa", T::Double, D::Double(10.0), Rule::Positive, "1/N²", RT, "κ, Eq.(7)."),
        p("gains.k_p", V2, D::Doubles(&[10.0, 10.0]), Rule::Positive, "N·m", RT, "K_p, Eq.(9)."),
        p("gains.k_d", V2, D::Doubles(&[2.0, 2.0]), Rule::Positive, "N·m·s/rad", RT, "K_d, Eq.(9)."),
        p("gains.gamma", V2, D::Doubles(&[1.5, 1.5]), Rule::Positive, "1/rad", RT, "γ, Eq.(9)."),
        p("gains.alpha1", V2, D::Doubles(&[3.8, 2.8]), Rule::Positive, "", RT, "α₁ᵢ, Eq.(11)."),
        p("gains.alpha2", V2, D::Doubles(&[1.0, 0.5]), Rule::Positive, "", RT, "α₂ᵢ, Eq.(11)."),
        p("gains.alpha3", V2, D::Doubles(&[3.5, 3.0]), Rule::Positive, "", RT, "α₃ᵢ, Eq.(11)."),
        p("gains.rho", V2, D::Doubles(&[1.5, 1.5]), Rule::Positive, "", RT, "ρᵢ, Eq.(11)."),
        p("gains.lambda_o", T::Double, D::Double(100.0), Rule::Positive, "1/s", FIXED, "λ_o, Eq.(20)."),
        p("gains.lambda_theta", T::Double, D::Double(2.0), Rule::Positive, "1/s", FIXED, "λ_θ, Eqs.(16), (23)."),
        p("gains.k_o", V2, D::Doubles(&[80.0, 80.0]), Rule::Positive, "N·m/rad", FIXED, "Observer gain K_o (printed K_e), Eq.(20)."),
        p("gains.k_theta", V2, D::Doubles(&[50.0, 50.0]), Rule::Positive, "N·m·s/rad", FIXED, "K_θ, Eq.(24)."),
        p("adaptation.gamma_q", T::DoubleArray(Some(3)), D::Doubles(&[5e-4, 5e-4, 5e-4]), Rule::NonNegative, "", FIXED, "Γ_q, Eq.(10) (0 freezes an estimate)."),
        p("adaptation.gamma_theta", T::DoubleArray(Some(4)), D::Doubles(&[1e-3, 1e-3, 5e-3, 5e-3]), Rule::NonNegative, "", FIXED, "Γ_θ, Eq.(25)."),
        p("adaptation.gamma_theta_bo", V2, D::Doubles(&[1e-3, 1e-3]), Rule::NonNegative, "", FIXED, "Γ_θbo, Eq.(21)."),
        p("adaptation.gamma_theta_do", V2, D::Doubles(&[1e-3, 1e-3]), Rule::NonNegative, "", FIXED, "Γ_θdo, Eq.(21)."),
        p("model.stiffness", V2, D::Doubles(&[100.0, 100.0]), Rule::Positive, "N·m/rad", FIXED, "Joint stiffness K the controller assumes (calibrated; Section 1)."),
        p("estimates.p_q", T::DoubleArray(Some(3)), D::Doubles(&[13.734, 3.924, 3.924]), Rule::Finite, "N·m", FIXED,
          "Initial p̂_q for Y_q(q) = [[cos q₁, cos(q₁+q₂), 0], [0, 0, cos(q₁+q₂)]]; nominal ((m₁r₁+m₂l₁)g, m₂r₂g, m₂r₂g)."),
        p("estimates.p_theta", T::DoubleArray(Some(4)), D::Doubles(&[1.5, 1.5, 0.2, 0.2]), Rule::Finite, "", FIXED, "Initial p̂_θ = (B̂₁, B̂₂, d̂_θ1, d̂_θ2), Eq.(25); nominal."),
        p("estimates.p_theta_o", T::DoubleArray(Some(4)), D::Doubles(&[1.5, 1.5, 0.2, 0.2]), Rule::Finite, "", FIXED, "Initial observer estimates (B̂_o1, B̂_o2, D̂_θo1, D̂_θo2), Eq.(21); B̂_o must be > 0."),
        p("vibration_suppression.bracket", T::String, D::Str("as_printed"), Rule::OneOf(&["as_printed", "negated"]), "", FIXED,
          "Sign of the bracket [α₂sign(e_q) + α₃sign(q̇)] in Eq.(11): as printed, or negated."),
        p("observer.init", T::String, D::Str("desired_input"), Rule::OneOf(&["desired_input", "motor_position"]), "", FIXED,
          "θ̂_d(0) = θ_d(0) (stable) or θ(0) (diverges with Eq.(61) gains)."),
        p("observer.projection", T::Bool, D::Bool(true), Rule::None, "", FIXED, "Keep B̂_o ≥ max(B̂, observer.inertia_floor) and D̂_θo ≥ 0 (engineering addition)."),
        p("observer.inertia_floor", T::Double, D::Double(0.1), Rule::Positive, "kg·m²", FIXED, "Lower bound of B̂_o under projection."),
        p("derivative_filter.time_constant", T::Double, D::Double(0.005), Rule::NonNegative, "s", FIXED,
          "Time constant of the filtered difference giving θ̂̈_d; 0 = raw backward difference (unstable)."),
        p("torque_limit.enabled", T::Bool, D::Bool(true), Rule::None, "", RT, "Saturate the motor torque (engineering addition; the paper has none)."),
        p("torque_limit.max", V2, D::Doubles(&[30.0, 30.0]), Rule::Positive, "N·m", RT, "Motor torque limits."),
        p("omega_filter.rise_time_constant", T::Double, D::Double(0.05), Rule::NonNegative, "s", RT,
          "First-order filter on ω while it rises (re-engagement of position control); 0 = none."),
        p("omega_filter.fall_time_constant", T::Double, D::Double(0.0), Rule::NonNegative, "s", RT,
          "First-order filter on ω while it falls (entering compliance); 0 = none, compliance at once."),
        p("mode.compliance_below", T::Double, D::Double(0.1), Rule::Range(0.0, 1.0), "", RT, "Mode is `compliance` when ω ≤ this."),
        p("mode.vibration_suppression_above", T::Double, D::Double(0.9), Rule::Range(0.0, 1.0), "", RT, "Mode is `vibration_suppression` when ω ≥ this."),
        p("motor_pd.k_p", V2, D::Doubles(&[100.0, 100.0]), Rule::Positive, "N·m/rad", RT, "K_P of the motor PD baseline."),
        p("motor_pd.k_d", V2, D::Doubles(&[20.0, 20.0]), Rule::Positive, "N·m·s/rad", RT, "K_D of the motor PD baseline."),
        p("rrc.resonance_ratio", T::Double, D::Double(2.23606797749979), Rule::Range(1.0001, 100.0), "", RT,
          "RRC baseline: resonance ratio H imposed by torsion-torque feedback; √5 places a critically damped double pole pair at the antiresonance."),
        p("rrc.load_inertia", V2, D::Doubles(&[2.006410161513775, 0.58]), Rule::Positive, "kg·m²", RT,
          "RRC baseline: link inertia each joint sees, M_ii(q_d) of Table 1 at Eq.(60)'s q_d."),
        p("state_timeout", T::Double, D::Double(0.1), Rule::Positive, "s", RT, "A state older than this (or none for this long) is stale: the controller stops commanding."),
        p("ros2_control.enabled", T::Bool, D::Bool(false), Rule::None, "", FIXED, "Also publish τ as std_msgs/Float64MultiArray for forward_command_controller."),
        p("ros2_control.topic", T::String, D::Str("/effort_controller/commands"), Rule::None, "", FIXED, "Topic of the ros2_control output."),
    ]
};

/// Builds the plant configuration and force schedule from its parameters.
pub fn plant_config(p: &ParamSet) -> Result<(PlantConfig, ForceSchedule), ParamError> {
    let model = FjrParams {
        link_length: p.vec2("model.link_length"),
        com_distance: p.vec2("model.com_distance"),
        link_mass: p.vec2("model.link_mass"),
        link_inertia: p.vec2("model.link_inertia"),
        link_damping: p.vec2("model.link_damping"),
        stiffness: p.vec2("model.stiffness"),
        motor_inertia: p.vec2("model.motor_inertia"),
        motor_damping: p.vec2("model.motor_damping"),
        gravity: p.f64("model.gravity"),
    };
    let q = p.vec2("initial.q");
    let theta = match p.str("initial.theta_mode") {
        "explicit" => p.vec2("initial.theta"),
        _ => model.equilibrium_motor_position(&q),
    };
    let initial = FjrState {
        q,
        dq: p.vec2("initial.dq"),
        theta,
        dtheta: p.vec2("initial.dtheta"),
    };
    let joint_limits = if p.bool("joint_limits.enabled") {
        let (lower, upper) = (p.vec2("joint_limits.lower"), p.vec2("joint_limits.upper"));
        for i in 0..2 {
            if lower[i] >= upper[i] {
                return Err(ParamError::invalid(
                    format!("joint_limits.lower[{i}]"),
                    lower[i],
                    format!("must be < joint_limits.upper[{i}] = {}", upper[i]),
                ));
            }
        }
        Some(JointLimits {
            lower,
            upper,
            stiffness: p.f64("joint_limits.stiffness"),
            damping: p.f64("joint_limits.damping"),
        })
    } else {
        None
    };
    let cfg = PlantConfig {
        model,
        substeps: p.i64("integration.substeps") as usize,
        initial,
        joint_limits,
    };
    Ok((cfg, force_schedule(p)?))
}

fn force_schedule(p: &ParamSet) -> Result<ForceSchedule, ParamError> {
    let names = [
        "force_events.start",
        "force_events.end",
        "force_events.ramp",
        "force_events.fx",
        "force_events.fy",
    ];
    let cols: Vec<&[f64]> = names.iter().map(|n| p.f64s(n)).collect();
    let n = cols[0].len();
    for (name, c) in names.iter().zip(&cols).skip(1) {
        if c.len() != n {
            return Err(ParamError::invalid(
                *name,
                crate::params::ParamValue::DoubleArray(c.to_vec()),
                format!("must have as many entries as force_events.start ({n})"),
            ));
        }
    }
    let mut events = Vec::with_capacity(n);
    #[allow(clippy::needless_range_loop)] // i indexes five parallel arrays
    for i in 0..n {
        let e = ForceEvent {
            start: cols[0][i],
            end: cols[1][i],
            ramp: cols[2][i],
            force: Vector2::new(cols[3][i], cols[4][i]),
        };
        if e.end <= e.start {
            return Err(ParamError::invalid(
                format!("force_events.end[{i}]"),
                e.end,
                format!("must be > force_events.start[{i}] = {}", e.start),
            ));
        }
        if 2.0 * e.ramp > e.end - e.start {
            return Err(ParamError::invalid(
                format!("force_events.ramp[{i}]"),
                e.ramp,
                format!(
                    "must be at most half the event length ({})",
                    (e.end - e.start) / 2.0
                ),
            ));
        }
        events.push(e);
    }
    Ok(ForceSchedule { events })
}

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::from_column_slice(s)
}
fn v4(s: &[f64]) -> Vector4<f64> {
    Vector4::from_column_slice(s)
}

/// Builds the controller configuration from its parameters.
pub fn controller_config(p: &ParamSet) -> Result<ControllerConfig, ParamError> {
    let law = match p.str("law") {
        "unified_no_s" => Law::UnifiedNoS,
        "motor_pd" => Law::MotorPd,
        "rrc" => Law::Rrc,
        _ => Law::Unified,
    };
    let gains = UnifiedGains {
        k_p: p.vec2("gains.k_p"),
        k_d: p.vec2("gains.k_d"),
        gamma: p.vec2("gains.gamma"),
        alpha1: p.vec2("gains.alpha1"),
        alpha2: p.vec2("gains.alpha2"),
        alpha3: p.vec2("gains.alpha3"),
        rho: p.vec2("gains.rho"),
        lambda_o: p.f64("gains.lambda_o"),
        lambda_theta: p.f64("gains.lambda_theta"),
        k_o: p.vec2("gains.k_o"),
        k_theta: p.vec2("gains.k_theta"),
        gamma_q: v3(p.f64s("adaptation.gamma_q")),
        gamma_theta: v4(p.f64s("adaptation.gamma_theta")),
        gamma_theta_bo: p.vec2("adaptation.gamma_theta_bo"),
        gamma_theta_do: p.vec2("adaptation.gamma_theta_do"),
    };
    let p_theta_o0 = v4(p.f64s("estimates.p_theta_o"));
    for i in 0..2 {
        if p_theta_o0[i] <= 0.0 {
            return Err(ParamError::invalid(
                format!("estimates.p_theta_o[{i}]"),
                p_theta_o0[i],
                "must be > 0 (the observer divides by B̂_o)",
            ));
        }
    }
    let thresholds = (
        p.f64("mode.compliance_below"),
        p.f64("mode.vibration_suppression_above"),
    );
    if thresholds.0 >= thresholds.1 {
        return Err(ParamError::invalid(
            "mode.compliance_below",
            thresholds.0,
            format!(
                "must be < mode.vibration_suppression_above = {}",
                thresholds.1
            ),
        ));
    }
    Ok(ControllerConfig {
        law,
        dt: 1.0 / p.f64("control_rate"),
        q_d: p.vec2("desired_position"),
        radius: p.f64("force_region.radius"),
        kappa: p.f64("force_region.kappa"),
        stiffness: p.vec2("model.stiffness"),
        gains,
        p_q0: v3(p.f64s("estimates.p_q")),
        p_theta0: v4(p.f64s("estimates.p_theta")),
        p_theta_o0,
        s_bracket: if p.str("vibration_suppression.bracket") == "negated" {
            SBracket::Negated
        } else {
            SBracket::AsPrinted
        },
        observer_init: if p.str("observer.init") == "motor_position" {
            ObserverInit::MotorPosition
        } else {
            ObserverInit::DesiredInput
        },
        observer_inertia_floor: p
            .bool("observer.projection")
            .then(|| p.f64("observer.inertia_floor")),
        derivative_time_constant: p.f64("derivative_filter.time_constant"),
        torque_limit: p
            .bool("torque_limit.enabled")
            .then(|| p.vec2("torque_limit.max")),
        omega_rise_time_constant: p.f64("omega_filter.rise_time_constant"),
        omega_fall_time_constant: p.f64("omega_filter.fall_time_constant"),
        mode_thresholds: thresholds,
        motor_pd: (p.vec2("motor_pd.k_p"), p.vec2("motor_pd.k_d")),
        rrc: RrcSettings {
            resonance_ratio: p.f64("rrc.resonance_ratio"),
            load_inertia: p.vec2("rrc.load_inertia"),
        },
    })
}

/// Both nodes' parameters resolved from the same sources, as the offline simulator and the launcher
/// need them (nodes in namespace `ns`, `/` by default).
#[derive(Debug, Clone)]
pub struct ScenarioParams {
    /// Plant node parameters.
    pub plant: ParamSet,
    /// Controller node parameters.
    pub controller: ParamSet,
}

impl ScenarioParams {
    /// Resolves both nodes' parameters from the same sources.
    pub fn resolve(src: &ParamSources, ns: &str) -> Result<Self, ParamError> {
        Self::resolve_each(src, src, ns)
    }

    /// Resolves each node from its own sources (per-node `-p` overrides) and checks that they build
    /// valid configurations and agree on the shared values. Errors name the node.
    pub fn resolve_each(
        plant_src: &ParamSources,
        ctrl_src: &ParamSources,
        ns: &str,
    ) -> Result<Self, ParamError> {
        let fqn = |n: &str| {
            if ns == "/" {
                format!("/{n}")
            } else {
                format!("{ns}/{n}")
            }
        };
        let named = |node: &str, e: ParamError| ParamError::File {
            file: fqn(node),
            message: e.to_string(),
        };
        let plant = plant_src
            .resolve(PLANT_PARAMS, &fqn(PLANT_NODE), &[CONTROLLER_PARAMS])
            .map_err(|e| named(PLANT_NODE, e))?;
        let controller = ctrl_src
            .resolve(CONTROLLER_PARAMS, &fqn(CONTROLLER_NODE), &[PLANT_PARAMS])
            .map_err(|e| named(CONTROLLER_NODE, e))?;
        plant_config(&plant).map_err(|e| named(PLANT_NODE, e))?;
        controller_config(&controller).map_err(|e| named(CONTROLLER_NODE, e))?;
        for name in ["control_rate", "clock_mode"] {
            if plant.get(name) != controller.get(name) {
                return Err(ParamError::invalid(
                    format!("{CONTROLLER_NODE}.{name}"),
                    controller.get(name),
                    format!(
                        "must equal {PLANT_NODE}.{name} = {} (set it once under `/**`)",
                        plant.get(name)
                    ),
                ));
            }
        }
        Ok(Self { plant, controller })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamSet;

    #[test]
    fn defaults_are_the_paper() {
        let (plant, events) = plant_config(&ParamSet::defaults(PLANT_PARAMS)).unwrap();
        assert_eq!(plant.model, FjrParams::paper());
        assert!(events.events.is_empty());
        let c = controller_config(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
        assert_eq!(c.gains, UnifiedGains::paper());
        // Nominal p_q from Table 1 matches the declared default.
        let pq = FjrParams::paper().gravity_parameters();
        assert!((pq - c.p_q0).norm() < 1e-12, "{pq:?}");
        assert!((c.dt - 1e-3).abs() < 1e-15);
    }

    #[test]
    fn declarations_are_unique_and_defaults_valid() {
        for specs in [PLANT_PARAMS, CONTROLLER_PARAMS] {
            for (i, s) in specs.iter().enumerate() {
                assert!(
                    specs[i + 1..].iter().all(|o| o.name != s.name),
                    "duplicate {}",
                    s.name
                );
                let d = ParamSet::defaults(specs);
                crate::params::validate(s, d.get(s.name))
                    .unwrap_or_else(|e| panic!("default of {}: {e}", s.name));
                assert!(!s.doc.is_empty(), "{} has no description", s.name);
            }
        }
    }

    #[test]
    fn force_event_arrays_must_agree() {
        let mut p = ParamSet::defaults(PLANT_PARAMS);
        p.set(
            "force_events.start",
            &crate::params::ParamValue::DoubleArray(vec![7.0]),
        )
        .unwrap();
        let e = plant_config(&p).unwrap_err().to_string();
        assert!(
            e.contains("force_events.end") && e.contains("as many entries"),
            "{e}"
        );
        for (n, v) in [
            ("force_events.end", 6.0),
            ("force_events.ramp", 0.04),
            ("force_events.fx", 1.0),
            ("force_events.fy", 1.0),
        ] {
            p.set(n, &crate::params::ParamValue::DoubleArray(vec![v]))
                .unwrap();
        }
        let e = plant_config(&p).unwrap_err().to_string();
        assert!(
            e.contains("force_events.end[0]") && e.contains("must be > force_events.start[0]"),
            "{e}"
        );
    }

    #[test]
    fn mismatched_shared_values_are_refused() {
        let src = ParamSources {
            files: vec![(
                "x".into(),
                "/**/fjr_plant_node:\n  ros__parameters:\n    control_rate: 500.0\n".into(),
            )],
            overrides: vec![],
        };
        let e = ScenarioParams::resolve(&src, "/").unwrap_err().to_string();
        assert!(e.contains("control_rate") && e.contains("/**"), "{e}");
    }
}
