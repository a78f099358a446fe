//! The two nodes' parameter declarations and the typed settings built from them.
//!
//! Each node's parameters are declared once, with `declare_params!` (see [`crate::params`]): one
//! entry per parameter gives the struct field, the ROS name, the kind, the default, the rule, the
//! unit, whether it can change at runtime and the description. From that one declaration come the
//! spec tables [`PLANT_PARAMS`] and [`CONTROLLER_PARAMS`] (validation, the parameter services, their
//! descriptors, `fjr params`), the typed structs [`PlantParams`] and [`ControllerParams`], and their
//! construction from a validated [`ParamSet`]; no parameter name is looked up anywhere else. Both
//! nodes include [`SharedSettings`], the parameters they share. Enumerated values are Rust enums
//! spelled once ([`ClockMode`], [`crate::controller::Law`], [`WatchdogAction`], …): the spec's
//! `OneOf` list is the enum's list, and a value outside it is an error, never a fallback.
//!
//! [`PlantSettings`] and [`ControllerSettings`] are what the nodes and the simulator run on: the
//! domain types (plant model, force schedule of Eq.(63), controller configuration, …) built from the
//! typed values, with the rules that involve several parameters checked. Defaults are the paper's
//! Table 1 and Eq.(61). [`plant_config`] and [`controller_config`] return just the configurations;
//! [`ScenarioParams`] resolves both nodes from the same sources, as the simulator and the launcher do.

mod controller;
mod plant;
#[cfg(test)]
mod tests;

pub use controller::{
    controller_config, ControllerParams, ControllerSettings, StateInput, CONTROLLER_PARAMS,
};
pub use plant::{
    plant_config, InitialTheta, PlantParams, PlantRuntime, PlantSettings, WatchdogAction,
    PLANT_PARAMS,
};

use crate::params::{
    declare_params, spelled_enum, ParamError, ParamSet, ParamSources, ParamSpec, TypedParam,
};

/// Plant node name.
pub const PLANT_NODE: &str = "fjr_plant_node";
/// Controller node name.
pub const CONTROLLER_NODE: &str = "fjr_controller_node";

spelled_enum! {
    /// How the nodes keep time (parameter `clock_mode`, shared).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum ClockMode {
        /// The plant runs a fixed-rate loop on wall-clock deadlines; stamps are wall-clock ROS time.
        Realtime = "realtime",
        /// The plant publishes /clock and advances one period only when the command answering its
        /// last state has arrived; both nodes stamp with simulated time k·dt.
        Lockstep = "lockstep",
    }
}

/// Clock modes, as spelled in `clock_mode`.
pub const CLOCK_MODES: &[&str] = ClockMode::NAMES;

declare_params! {
    /// The parameters both nodes declare (set them once under `/**`; `control_rate` and
    /// `clock_mode` must agree, see [`ScenarioParams::resolve_each`]).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct SharedSettings {
        control_rate: f64 = "control_rate", 1000.0, Range(1.0, 100_000.0), "Hz", ReadOnly,
            "Control rate: the plant's loop rate and the controller's sample time dt = \
            1/control_rate (shared, `/**`).";
        clock_mode: choice<ClockMode> = "clock_mode", ClockMode::Realtime, OneOf, "", ReadOnly,
            "`realtime`: the plant runs on wall-clock deadlines; `lockstep`: it publishes /clock \
            and advances only when the command answering the last state has arrived (shared).";
        use_sim_time: bool = "use_sim_time", false, None, "", ReadOnly,
            "Standard ROS parameter. Plant in realtime mode: follow an external /clock \
            (rosgraph_msgs/Clock), one control period per dt of it, stamps = /clock time. In \
            lockstep the plant is the clock.";
        diagnostics_period: f64 = "diagnostics_period", 1.0, Range(0.01, 3600.0), "s", Runtime,
            "Period of /diagnostics messages.";
        user_topics_rate: f64 = "user_topics.rate", 0.0, NonNegative, "Hz", Runtime,
            "Rate of the users' topics (joint_states, motor_states, fjr/wrench, \
            fjr/controller/state): 0 publishes every period (control_rate); r > 0 (≤ \
            control_rate) the first state of each 1/r of the stamps, as drivers publish joint \
            states at 100–250 Hz. The control stream (dynamic_joint_states, fjr/torque_cmd), \
            /clock and fjr/controller/mode stay at every period and change (shared, `/**`).";
        realtime_priority: i64 = "realtime.priority", 0, Range(0.0, 98.0), "", ReadOnly,
            "0: normal scheduling. 1–98: SCHED_FIFO at this priority for the node's 1 kHz loop \
            thread (its DDS threads keep normal scheduling; needs CAP_SYS_NICE or `ulimit -r`; \
            without, a warning and normal scheduling). Set per node or under `/**`.";
        realtime_cpu: i64 = "realtime.cpu", -1, Range(-1.0, 1023.0), "", ReadOnly,
            "-1: any CPU. n: pin the node's 1 kHz loop thread and its DDS threads to CPU n (the \
            same n in both nodes keeps the round trip on one CPU, see BENCHMARKS.md).";
        realtime_cpu_dma_latency: i64 = "realtime.cpu_dma_latency", -1, Range(-1.0, 1_000_000.0),
            "µs", ReadOnly,
            "-1: leave it. n ≥ 0: while the node runs, ask Linux for CPU wake-up latency ≤ n µs \
            (a PM QoS request on /dev/cpu_dma_latency, as cyclictest makes; machine-wide, released \
            at exit). 0 makes idle CPUs poll instead of halting, so the round trip's thread \
            hand-offs stop paying for waking a halted CPU (on a VM about half the latency, \
            BENCHMARKS.md), for CPU time spent polling. Needs write access to the device (root); \
            without, a warning.";
    }
}

impl SharedSettings {
    /// The control period dt = 1/control_rate \[s\].
    pub fn dt(&self) -> f64 {
        1.0 / self.control_rate
    }

    /// True when the nodes stamp with simulated time: in lockstep, or following an external /clock.
    pub fn sim_time(&self) -> bool {
        self.clock_mode == ClockMode::Lockstep || self.use_sim_time
    }

    /// Checks the rules between the shared values: `user_topics.rate` ≤ `control_rate`.
    pub fn check(&self) -> Result<(), ParamError> {
        if self.user_topics_rate > self.control_rate {
            return Err(ParamError::invalid(
                Self::user_topics_rate.name,
                crate::params::ParamValue::Double(self.user_topics_rate),
                format!(
                    "must be 0 (every period) or ≤ {} = {:?}",
                    Self::control_rate.name,
                    self.control_rate
                ),
            ));
        }
        Ok(())
    }

    /// Which states go to the users' topics ([`crate::decimation::Decimation`]).
    pub fn user_decimation(&self) -> crate::decimation::Decimation {
        crate::decimation::Decimation::new(self.user_topics_rate, self.control_rate)
    }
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
    /// valid configurations and agree on the shared values. Errors name the node
    /// ([`ParamError::Node`]).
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
        let named = |node: &str, e: ParamError| ParamError::Node {
            node: fqn(node),
            source: Box::new(e),
        };
        let plant = plant_src
            .resolve(PLANT_PARAMS, &fqn(PLANT_NODE), &[CONTROLLER_PARAMS])
            .map_err(|e| named(PLANT_NODE, e))?;
        let controller = ctrl_src
            .resolve(CONTROLLER_PARAMS, &fqn(CONTROLLER_NODE), &[PLANT_PARAMS])
            .map_err(|e| named(CONTROLLER_NODE, e))?;
        let p = PlantSettings::from_params(&plant)
            .map_err(|e| named(PLANT_NODE, e))?
            .shared;
        let c = ControllerSettings::from_params(&controller)
            .map_err(|e| named(CONTROLLER_NODE, e))?
            .shared;
        must_agree(
            &SharedSettings::control_rate,
            &p.control_rate,
            &c.control_rate,
        )?;
        must_agree(&SharedSettings::clock_mode, &p.clock_mode, &c.clock_mode)?;
        Ok(Self { plant, controller })
    }

    /// Both nodes' parameters from params files (read in order, later files beat earlier ones) and
    /// each node's `-p` overrides (which beat every file), for nodes in namespace `ns`: how every
    /// `fjr` subcommand resolves its configuration.
    pub fn from_files(
        files: &[std::path::PathBuf],
        plant_overrides: &[(String, String)],
        controller_overrides: &[(String, String)],
        ns: &str,
    ) -> Result<Self, ParamError> {
        let files = ParamSources::from_files(files)?;
        Self::from_sources(&files, plant_overrides, controller_overrides, ns)
    }

    /// [`ScenarioParams::from_files`] of params files already read (a sweep reads them once).
    pub fn from_sources(
        files: &ParamSources,
        plant_overrides: &[(String, String)],
        controller_overrides: &[(String, String)],
        ns: &str,
    ) -> Result<Self, ParamError> {
        let plant = ParamSources {
            overrides: plant_overrides.to_vec(),
            ..files.clone()
        };
        let controller = ParamSources {
            overrides: controller_overrides.to_vec(),
            ..files.clone()
        };
        Self::resolve_each(&plant, &controller, ns)
    }

    /// The plant's settings.
    pub fn plant_settings(&self) -> Result<PlantSettings, ParamError> {
        PlantSettings::from_params(&self.plant)
    }

    /// The controller's settings.
    pub fn controller_settings(&self) -> Result<ControllerSettings, ParamError> {
        ControllerSettings::from_params(&self.controller)
    }
}

/// A shared parameter must have the same value in both nodes.
fn must_agree<T: TypedParam + PartialEq>(
    spec: &ParamSpec,
    plant: &T,
    controller: &T,
) -> Result<(), ParamError> {
    if plant == controller {
        return Ok(());
    }
    let name = spec.name;
    Err(ParamError::invalid(
        format!("{CONTROLLER_NODE}.{name}"),
        controller.to_param(),
        format!(
            "must equal {PLANT_NODE}.{name} = {} (set it once under `/**`)",
            plant.to_param()
        ),
    ))
}
