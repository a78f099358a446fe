//! `fjr_plant_node`'s parameters ([`PlantParams`], [`PLANT_PARAMS`]) and the settings built from them
//! ([`PlantSettings`]): the Spong model of Table 1, the start state, the end stops, the force schedule
//! of Eq.(63), and the values the node may retune at runtime ([`PlantRuntime`]).

use super::SharedSettings;
use crate::force::{ForceEvent, ForceSchedule};
use crate::model::{FjrParams, FjrState};
use crate::params::{declare_params, spelled_enum, ParamError, ParamSet, ParamSpec, ParamValue};
use crate::plant::{JointLimits, PlantConfig};
use nalgebra::Vector2;

spelled_enum! {
    /// How the motors start (parameter `initial.theta_mode`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum InitialTheta {
        /// θ(0) = q(0) + K⁻¹g(q(0)): the springs hold gravity.
        Equilibrium = "equilibrium",
        /// θ(0) = `initial.theta`.
        Explicit = "explicit",
    }
}

spelled_enum! {
    /// What the plant does while the controller is silent (parameter `watchdog.action`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum WatchdogAction {
        /// Lock the motors where they are, as before the first command.
        Brake = "brake",
        /// τ = −D θ̇, D = `watchdog.damping`.
        Damping = "damping",
        /// τ = 0: the arm goes limp.
        ZeroTorque = "zero_torque",
    }
}

declare_params! {
    /// Every parameter of `fjr_plant_node`, typed; [`PLANT_PARAMS`] is its spec table.
    #[derive(Debug, Clone, PartialEq)]
    pub struct PlantParams {
        ..shared: SharedSettings;
        model_link_length: vec2 = "model.link_length", [0.5, 0.5], Positive, "m", ReadOnly,
            "Link lengths l₁, l₂ (Table 1).";
        model_com_distance: vec2 = "model.com_distance", [0.2, 0.2], NonNegative, "m", ReadOnly,
            "Joint-to-centre-of-mass distances r₁, r₂ (Table 1).";
        model_link_mass: vec2 = "model.link_mass", [2.0, 2.0], Positive, "kg", ReadOnly,
            "Link masses m₁, m₂ (Table 1).";
        model_link_inertia: vec2 = "model.link_inertia", [0.5, 0.5], Positive, "kg·m²", ReadOnly,
            "Link inertias I₁, I₂ about their centres of mass (Table 1).";
        model_link_damping: vec2 = "model.link_damping",
            [0.2, 0.2], NonNegative, "N·m·s/rad", ReadOnly,
            "Link viscous friction d_q (Table 1).";
        model_stiffness: vec2 = "model.stiffness", [100.0, 100.0], Positive, "N·m/rad", ReadOnly,
            "Joint stiffness k (Table 1).";
        model_motor_inertia: vec2 = "model.motor_inertia", [1.5, 1.5], Positive, "kg·m²", ReadOnly,
            "Motor inertias B (Table 1).";
        model_motor_damping: vec2 = "model.motor_damping",
            [0.2, 0.2], NonNegative, "N·m·s/rad", ReadOnly,
            "Motor viscous friction d_θ (Table 1).";
        model_gravity: f64 = "model.gravity", 9.81, NonNegative, "m/s²", ReadOnly,
            "Gravitational acceleration, along −y in the plane of motion.";
        integration_substeps: i64 = "integration.substeps", 4, AtLeast(1), "", ReadOnly,
            "RK4 substeps per control period.";
        initial_q: vec2 = "initial.q", [0.0, 0.0], Finite, "rad", ReadOnly,
            "Initial link positions.";
        initial_dq: vec2 = "initial.dq", [0.0, 0.0], Finite, "rad/s", ReadOnly,
            "Initial link velocities.";
        initial_theta_mode: choice<InitialTheta> = "initial.theta_mode",
            InitialTheta::Equilibrium, OneOf, "", ReadOnly,
            "`equilibrium`: θ(0) = q(0) + K⁻¹g(q(0)), springs holding gravity; `explicit`: θ(0) = \
            initial.theta.";
        initial_theta: vec2 = "initial.theta", [0.0, 0.0], Finite, "rad", ReadOnly,
            "Initial motor positions when initial.theta_mode = explicit.";
        initial_dtheta: vec2 = "initial.dtheta", [0.0, 0.0], Finite, "rad/s", ReadOnly,
            "Initial motor velocities.";
        joint_limits_enabled: bool = "joint_limits.enabled", true, None, "", ReadOnly,
            "Soft end stops on the links.";
        joint_limits_lower: vec2 = "joint_limits.lower",
            [-2.9670597283903604, -2.9670597283903604], Finite, "rad", ReadOnly,
            "Lower link limits (−170°).";
        joint_limits_upper: vec2 = "joint_limits.upper",
            [2.9670597283903604, 2.9670597283903604], Finite, "rad", ReadOnly,
            "Upper link limits (+170°).";
        joint_limits_stiffness: f64 = "joint_limits.stiffness",
            2000.0, Positive, "N·m/rad", ReadOnly,
            "End-stop stiffness.";
        joint_limits_damping: f64 = "joint_limits.damping",
            20.0, NonNegative, "N·m·s/rad", ReadOnly,
            "End-stop damping (only in contact).";
        force_events_start: doubles = "force_events.start", [], NonNegative, "s", ReadOnly,
            "Eq.(63) t₁ of each scheduled tip-force event (parallel arrays).";
        force_events_end: doubles = "force_events.end", [], NonNegative, "s", ReadOnly,
            "Eq.(63) t₂ of each event.";
        force_events_ramp: doubles = "force_events.ramp", [], NonNegative, "s", ReadOnly,
            "Eq.(63) δt of each event.";
        force_events_fx: doubles = "force_events.fx", [], Finite, "N", ReadOnly,
            "Eq.(63) a₁ (base-frame x) of each event.";
        force_events_fy: doubles = "force_events.fy", [], Finite, "N", ReadOnly,
            "Eq.(63) a₂ (base-frame y) of each event.";
        wrench_cmd_timeout: f64 = "wrench_cmd_timeout", 0.5, Positive, "s", Runtime,
            "An injected wrench (fjr/wrench_cmd) holds until this long after its last message, then is zero.";
        watchdog_timeout: f64 = "watchdog.timeout", 0.1, Positive, "s", Runtime,
            "No answer for this long (after the first command) to a state the plant sent, counted \
            from the oldest unanswered one, over the time the plant itself was running: the plant \
            applies watchdog.action. A plant held off the CPU (a starved or paused machine, which \
            stops the controller too) does not count that time.";
        watchdog_action: choice<WatchdogAction> = "watchdog.action",
            WatchdogAction::Brake, OneOf, "", Runtime,
            "Safe action while the controller is silent: `brake` locks the motors where they are \
            (as before the first command), `damping` applies τ = −watchdog.damping·θ̇, \
            `zero_torque` lets the arm go limp.";
        watchdog_damping: vec2 = "watchdog.damping", [5.0, 5.0], NonNegative, "N·m·s/rad", Runtime,
            "Motor damping of the watchdog's damping action.";
        watchdog_latency_warn: f64 = "watchdog.latency_warn", 0.003, Positive, "s", Runtime,
            "A diagnostics window whose median state-to-command latency exceeds this is reported \
            WARN (answers late): a sustained delay beyond what the control law tolerates. The \
            shipped gains keep the 2 % band with answers acting 3 periods late, not 4 (offline, \
            docs/RELIABILITY.md, Delay and loss); the watchdog still only trips on silence.";
        watchdog_missed_warn: f64 = "watchdog.missed_warn", 100.0, Positive, "‰", Runtime,
            "A diagnostics window with more missed periods than this (per mille: states not answered \
            before the next one went out) is reported WARN (answers missed). The shipped gains keep \
            the 2 % band with 100 ‰ lost in bursts of any length up to 0.1 s, not with 200 ‰ in \
            bursts of 10 periods (offline, docs/RELIABILITY.md, Delay and loss).";
    }
}

/// Every parameter of `fjr_plant_node`.
pub static PLANT_PARAMS: &[ParamSpec] = PlantParams::SPECS;

/// What the plant node may retune while it runs: the injected-wrench hold and the watchdog.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantRuntime {
    /// An injected wrench holds this long after its last message \[s\].
    pub wrench_cmd_timeout: f64,
    /// Command silence that trips the watchdog \[s\].
    pub watchdog_timeout: f64,
    /// The watchdog's safe action.
    pub watchdog_action: WatchdogAction,
    /// Motor damping of [`WatchdogAction::Damping`] \[N·m·s/rad\].
    pub watchdog_damping: Vector2<f64>,
    /// Median latency of a diagnostics window above which the plant warns \[s\].
    pub latency_warn: f64,
    /// Missed periods of a diagnostics window above which the plant warns \[‰\].
    pub missed_warn: f64,
}

impl PlantRuntime {
    /// The runtime values of the typed parameters.
    pub fn of(p: &PlantParams) -> Self {
        Self {
            wrench_cmd_timeout: p.wrench_cmd_timeout,
            watchdog_timeout: p.watchdog_timeout,
            watchdog_action: p.watchdog_action,
            watchdog_damping: p.watchdog_damping,
            latency_warn: p.watchdog_latency_warn,
            missed_warn: p.watchdog_missed_warn,
        }
    }

    /// The runtime values of a plant parameter set (only per-parameter rules apply to them).
    pub fn from_params(set: &ParamSet) -> Result<Self, ParamError> {
        PlantParams::from_params(set).map(|p| Self::of(&p))
    }
}

/// What the plant node runs on.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantSettings {
    /// The parameters both nodes share.
    pub shared: SharedSettings,
    /// The simulated robot.
    pub plant: PlantConfig,
    /// Scheduled tip-force events, Eq.(63).
    pub events: ForceSchedule,
    /// What may be retuned at runtime.
    pub runtime: PlantRuntime,
}

impl PlantSettings {
    /// Builds the settings from a validated parameter set, checking the cross-parameter rules.
    pub fn from_params(set: &ParamSet) -> Result<Self, ParamError> {
        Self::from_typed(&PlantParams::from_params(set)?)
    }

    /// Builds the settings from the typed parameters, checking the cross-parameter rules: joint
    /// limits ordered, force-event arrays of one length, each event well formed.
    pub fn from_typed(p: &PlantParams) -> Result<Self, ParamError> {
        p.shared.check()?;
        let model = FjrParams {
            link_length: p.model_link_length,
            com_distance: p.model_com_distance,
            link_mass: p.model_link_mass,
            link_inertia: p.model_link_inertia,
            link_damping: p.model_link_damping,
            stiffness: p.model_stiffness,
            motor_inertia: p.model_motor_inertia,
            motor_damping: p.model_motor_damping,
            gravity: p.model_gravity,
        };
        let q = p.initial_q;
        let theta = match p.initial_theta_mode {
            InitialTheta::Explicit => p.initial_theta,
            InitialTheta::Equilibrium => model.equilibrium_motor_position(&q),
        };
        // Each value is finite, but K⁻¹g(q) of extreme ones need not be (gravity 1e308, say):
        // the plant would start from inf and publish NaN.
        if theta.iter().any(|x| !x.is_finite()) {
            return Err(ParamError::invalid(
                PlantParams::initial_theta_mode.name,
                ParamValue::String(p.initial_theta_mode.as_str().into()),
                format!(
                    "θ(0) = q(0) + K⁻¹g(q(0)) = [{}, {}] must be finite (model.gravity, \
                     model.link_mass, model.com_distance or model.link_length too large for \
                     model.stiffness)",
                    theta[0], theta[1]
                ),
            ));
        }
        let initial = FjrState {
            q,
            dq: p.initial_dq,
            theta,
            dtheta: p.initial_dtheta,
        };
        let joint_limits = if p.joint_limits_enabled {
            let (lower, upper) = (p.joint_limits_lower, p.joint_limits_upper);
            for i in 0..2 {
                if lower[i] >= upper[i] {
                    return Err(ParamError::invalid(
                        format!("{}[{i}]", PlantParams::joint_limits_lower.name),
                        ParamValue::Double(lower[i]),
                        format!(
                            "must be < {}[{i}] = {:?}",
                            PlantParams::joint_limits_upper.name,
                            upper[i]
                        ),
                    ));
                }
            }
            Some(JointLimits {
                lower,
                upper,
                stiffness: p.joint_limits_stiffness,
                damping: p.joint_limits_damping,
            })
        } else {
            None
        };
        let plant = PlantConfig {
            model,
            substeps: p.integration_substeps as usize,
            initial,
            joint_limits,
        };
        Ok(Self {
            shared: p.shared,
            plant,
            events: force_schedule(p)?,
            runtime: PlantRuntime::of(p),
        })
    }
}

/// Eq.(63)'s events from the five parallel arrays.
fn force_schedule(p: &PlantParams) -> Result<ForceSchedule, ParamError> {
    let start = (&PlantParams::force_events_start, &p.force_events_start);
    let others = [
        (&PlantParams::force_events_end, &p.force_events_end),
        (&PlantParams::force_events_ramp, &p.force_events_ramp),
        (&PlantParams::force_events_fx, &p.force_events_fx),
        (&PlantParams::force_events_fy, &p.force_events_fy),
    ];
    let n = start.1.len();
    for (spec, c) in others {
        if c.len() != n {
            return Err(ParamError::invalid(
                spec.name,
                ParamValue::DoubleArray(c.clone()),
                format!("must have as many entries as {} ({n})", start.0.name),
            ));
        }
    }
    let mut events = Vec::with_capacity(n);
    for i in 0..n {
        let e = ForceEvent {
            start: p.force_events_start[i],
            end: p.force_events_end[i],
            ramp: p.force_events_ramp[i],
            force: Vector2::new(p.force_events_fx[i], p.force_events_fy[i]),
        };
        if e.end <= e.start {
            return Err(ParamError::invalid(
                format!("{}[{i}]", PlantParams::force_events_end.name),
                ParamValue::Double(e.end),
                format!("must be > {}[{i}] = {:?}", start.0.name, e.start),
            ));
        }
        if 2.0 * e.ramp > e.end - e.start {
            return Err(ParamError::invalid(
                format!("{}[{i}]", PlantParams::force_events_ramp.name),
                ParamValue::Double(e.ramp),
                format!(
                    "must be at most half the event length ({:?})",
                    (e.end - e.start) / 2.0
                ),
            ));
        }
        events.push(e);
    }
    Ok(ForceSchedule { events })
}

/// Builds the plant configuration and force schedule from its parameters
/// ([`PlantSettings::from_params`] without the rest).
pub fn plant_config(p: &ParamSet) -> Result<(PlantConfig, ForceSchedule), ParamError> {
    let s = PlantSettings::from_params(p)?;
    Ok((s.plant, s.events))
}
