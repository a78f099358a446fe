//! Offline closed-loop simulation: plant and controller in one loop, no transport, simulated time k·dt.
//!
//! The order of operations is the contract the lockstep ROS 2 run reproduces exactly:
//! at tₖ = k·dt the plant state and the scheduled force f_e(tₖ) are measured, the controller computes
//! τₖ, and the plant integrates over \[tₖ, tₖ₊₁\] with τₖ held and f_e(t) evaluated at every RK4 stage.

use crate::config::{controller_config, plant_config, ScenarioParams};
use crate::controller::{Controller, ControllerConfig, ControllerState, Measurement, Mode, Output};
use crate::force::ForceSchedule;
use crate::model::FjrState;
use crate::params::ParamError;
use crate::plant::{Plant, PlantConfig};
use nalgebra::Vector2;

/// Everything a closed-loop run needs.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The true plant.
    pub plant: PlantConfig,
    /// Scheduled tip-force events.
    pub events: ForceSchedule,
    /// The controller.
    pub controller: ControllerConfig,
    /// Run length \[s\].
    pub duration: f64,
}

impl Scenario {
    /// Builds a scenario from both nodes' parameters.
    pub fn from_params(p: &ScenarioParams, duration: f64) -> Result<Self, ParamError> {
        let (plant, events) = plant_config(&p.plant)?;
        Ok(Self {
            plant,
            events,
            controller: controller_config(&p.controller)?,
            duration,
        })
    }

    /// Number of control periods.
    pub fn steps(&self) -> usize {
        (self.duration / self.controller.dt).round() as usize
    }

    /// The metrics of a run of this scenario.
    pub fn metrics(
        &self,
        samples: &[Sample],
        divergence: Option<&Divergence>,
    ) -> crate::metrics::Metrics {
        crate::metrics::compute(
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

/// One control period as recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// tₖ \[s\].
    pub t: f64,
    /// Plant state at tₖ.
    pub state: FjrState,
    /// Tip force at tₖ \[N\].
    pub f_e: Vector2<f64>,
    /// What the controller returned.
    pub out: Output,
}

/// Why a run stopped early.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// Time of detection \[s\].
    pub t: f64,
    /// What ran away.
    pub reason: String,
}

/// Limits beyond which a run counts as diverged (far outside anything physical for this arm).
pub const RUNAWAY_VELOCITY: f64 = 1e3;
/// Torque beyond which a run counts as diverged \[N·m\].
pub const RUNAWAY_TORQUE: f64 = 1e6;

/// Checks a sample for non-finite or runaway values.
pub fn check_divergence(s: &Sample) -> Option<String> {
    if !s.state.is_finite() {
        return Some(format!("non-finite plant state {:?}", s.state));
    }
    if !s.out.tau.iter().all(|t| t.is_finite()) {
        return Some(format!("non-finite torque {:?}", s.out.tau));
    }
    let v = s.state.dq.amax().max(s.state.dtheta.amax());
    if v > RUNAWAY_VELOCITY {
        return Some(format!(
            "runaway velocity {v:.3e} rad/s (> {RUNAWAY_VELOCITY:e})"
        ));
    }
    let tau = s.out.tau.amax();
    if tau > RUNAWAY_TORQUE {
        return Some(format!(
            "runaway torque {tau:.3e} N·m (> {RUNAWAY_TORQUE:e})"
        ));
    }
    None
}

/// Runs the scenario, handing every sample to `record`; returns the divergence if one stopped it.
pub fn run(sc: &Scenario, mut record: impl FnMut(&Sample)) -> Option<Divergence> {
    run_with_state(sc, |s, _| record(s))
}

/// Runs the scenario like [`run`] (the same loop, the same results bit for bit), also handing
/// `record` the controller's state as it was when the period's update began.
///
/// For the unified law this is the state the period's terms were computed from: the observer's φ,
/// which no [`Sample`] carries, is `state.phi` (the observer starts with φ = 0, the state's default,
/// Eq.(20)); [`crate::passivity`] needs it for the term ½ zᵀBz, z = θ̇ − φ, of Eq.(37). θ̂_d and the
/// estimates as the period used them are in the sample's terms (before the first update the state's
/// θ̂_d is not yet set).
pub fn run_with_state(
    sc: &Scenario,
    mut record: impl FnMut(&Sample, &ControllerState),
) -> Option<Divergence> {
    let mut plant = Plant::new(sc.plant.clone());
    let mut ctrl = Controller::new(sc.controller.clone());
    let dt = sc.controller.dt;
    let force = |t: f64| sc.events.force_at(t);
    for k in 0..sc.steps() {
        let t = k as f64 * dt;
        let x = *plant.state();
        let f_e = force(t);
        let m = Measurement {
            q: x.q,
            dq: x.dq,
            theta: x.theta,
            dtheta: x.dtheta,
            f_e,
        };
        let before = *ctrl.state();
        let out = ctrl.update(&m);
        let s = Sample {
            t,
            state: x,
            f_e,
            out,
        };
        record(&s, &before);
        if let Some(reason) = check_divergence(&s) {
            return Some(Divergence { t, reason });
        }
        plant.step(t, dt, &out.tau, &force);
    }
    None
}

/// Runs the scenario and keeps every sample.
pub fn run_collect(sc: &Scenario) -> (Vec<Sample>, Option<Divergence>) {
    let mut v = Vec::with_capacity(sc.steps());
    let d = run(sc, |s| v.push(*s));
    (v, d)
}

/// Mode transitions in a run: (time, new mode).
pub fn transitions(samples: &[Sample]) -> Vec<(f64, Mode)> {
    let mut out = Vec::new();
    let mut last: Option<Mode> = None;
    for s in samples {
        if last != Some(s.out.mode) {
            out.push((s.t, s.out.mode));
            last = Some(s.out.mode);
        }
    }
    out
}
