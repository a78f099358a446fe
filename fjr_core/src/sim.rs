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

    // `Scenario::metrics` (a run's metrics) is in `metrics`, which builds on this module.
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
    // Largest |q̇ᵢ|, |θ̇ᵢ| (all finite here), written out rather than nalgebra's generic `amax`.
    let amax = |v: &Vector2<f64>| v.x.abs().max(v.y.abs());
    let v = amax(&s.state.dq).max(amax(&s.state.dtheta));
    if v > RUNAWAY_VELOCITY {
        return Some(format!(
            "runaway velocity {v:.3e} rad/s (> {RUNAWAY_VELOCITY:e})"
        ));
    }
    let tau = amax(&s.out.tau);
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
        let m = measured(&x, f_e);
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

/// What the link between plant and controller does to the state of one period, for
/// [`run_over_link`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Link {
    /// The controller never sees it (and so never answers it): the plant holds its command.
    Lost,
    /// Answered with a command that acts this many periods after the state was taken.
    Delayed(usize),
}

/// Runs the scenario like [`run`], with a link between plant and controller that loses states and
/// delays commands as `link(k)` says for the state of period k: the loop as two processes run it,
/// where a command cannot act before it has arrived.
///
/// The plant applies the newest command that has arrived (the answer to the latest state), and
/// holds it until a newer one arrives; zero torque before the first. The controller integrates
/// over the states it lost as the node does (`Controller::update_after`). A realtime loop whose
/// answers arrive within their period is `Delayed(1)`: the plant steps \[tₖ, tₖ₊₁\] with the
/// answer to state k−1. An answer that takes L seconds acts from the first tick after it,
/// `Delayed(⌈L/dt⌉)`. `Delayed(0)` for every k is [`run`], bit for bit. Lost periods are recorded
/// with the last output. No network here can add delay (there is no netem): this is where the
/// control law's tolerance of delay and loss is measured (docs/RELIABILITY.md, "Delay and loss").
pub fn run_over_link(
    sc: &Scenario,
    mut link: impl FnMut(usize) -> Link,
    mut record: impl FnMut(&Sample),
) -> Option<Divergence> {
    let mut plant = Plant::new(sc.plant.clone());
    let mut ctrl = Controller::new(sc.controller.clone());
    let dt = sc.controller.dt;
    let force = |t: f64| sc.events.force_at(t);
    // Commands in flight: (period from which it acts, the state it answers, torque).
    let mut in_flight: std::collections::VecDeque<(usize, usize, Vector2<f64>)> =
        std::collections::VecDeque::new();
    let mut held: Option<(usize, Vector2<f64>)> = None;
    let mut last_out: Option<Output> = None;
    let mut periods = 1u32;
    for k in 0..sc.steps() {
        let t = k as f64 * dt;
        let x = *plant.state();
        let f_e = force(t);
        let m = measured(&x, f_e);
        let out = match link(k) {
            Link::Lost => {
                periods = periods.saturating_add(1);
                last_out
            }
            Link::Delayed(d) => {
                let out = ctrl.update_after(&m, periods);
                periods = 1;
                in_flight.push_back((k + d, k, out.tau));
                Some(out)
            }
        };
        last_out = out;
        if let Some(out) = out {
            let s = Sample {
                t,
                state: x,
                f_e,
                out,
            };
            record(&s);
            if let Some(reason) = check_divergence(&s) {
                return Some(Divergence { t, reason });
            }
        }
        // Whatever has arrived by now; the newest answer wins.
        in_flight.retain(|&(due, answers, tau)| {
            let arrived = due <= k;
            if arrived && held.map_or(true, |(h, _)| answers > h) {
                held = Some((answers, tau));
            }
            !arrived
        });
        plant.step(t, dt, &held.map_or(Vector2::zeros(), |h| h.1), &force);
    }
    None
}

/// [`run_over_link`] with every state answered by a command that acts `delay` periods later;
/// `delay` 0 is [`run`] (the same results bit for bit, without the link's queue: a sweep's runs
/// are this loop).
pub fn run_delayed(sc: &Scenario, delay: usize, record: impl FnMut(&Sample)) -> Option<Divergence> {
    match delay {
        0 => run(sc, record),
        _ => run_over_link(sc, |_| Link::Delayed(delay), record),
    }
}

/// What the controller measures of plant state `x` with the tip force `f_e`: all of it.
fn measured(x: &FjrState, f_e: Vector2<f64>) -> Measurement {
    Measurement {
        q: x.q,
        dq: x.dq,
        theta: x.theta,
        dtheta: x.dtheta,
        f_e,
    }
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
