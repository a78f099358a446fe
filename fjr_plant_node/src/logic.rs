//! The plant node's behaviour without transport or clock: what torque to apply, when the brake
//! holds, the watchdog, injected wrenches with their timeout, rejected-message counting.
//!
//! Time is passed in: `now` is a monotonic time in seconds used only for peer timeouts; the plant's
//! own scenario time is `k·dt`, counted from the first command (the brake release), so the scheduled
//! force events happen at the same scenario times whatever the start order of the nodes.

use fjr_core::config::{PlantRuntime, PlantSettings, SharedSettings, WatchdogAction};
use fjr_core::force::ForceSchedule;
use fjr_core::nalgebra::Vector2;
use fjr_core::params::{ParamError, ParamSet};
use fjr_core::plant::Plant;

/// What the plant does while it has no fresh command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SafeAction {
    /// Lock the motors where they are (θ held, θ̇ = 0), as before the first command.
    Brake,
    /// τ = −D θ̇.
    Damping(Vector2<f64>),
    /// τ = 0: the arm goes limp.
    ZeroTorque,
}

/// Runtime-retunable plant-node settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Injected wrench hold time after its last message \[s\].
    pub wrench_cmd_timeout: f64,
    /// Command silence that trips the watchdog \[s\].
    pub watchdog_timeout: f64,
    /// The watchdog's safe action.
    pub safe_action: SafeAction,
    /// Median latency of a diagnostics window above which the status warns \[s\].
    pub latency_warn: f64,
    /// Missed periods of a diagnostics window above which the status warns \[‰\].
    pub missed_warn: f64,
}

impl Settings {
    /// From the node's parameters, a set validated against `PLANT_PARAMS` (as the parameter
    /// services hold it). Only per-parameter rules matter here, so any such set will do.
    ///
    /// # Panics
    /// If `p` is not a set of the plant's declarations (another node's set: a programming error).
    pub fn from_params(p: &ParamSet) -> Self {
        match PlantRuntime::from_params(p) {
            Ok(r) => Self::from_runtime(&r),
            Err(e) => panic!("plant settings from a set that is not the plant's: {e}"),
        }
    }

    /// From the typed runtime values.
    pub fn from_runtime(r: &PlantRuntime) -> Self {
        let safe_action = match r.watchdog_action {
            WatchdogAction::Brake => SafeAction::Brake,
            WatchdogAction::Damping => SafeAction::Damping(r.watchdog_damping),
            WatchdogAction::ZeroTorque => SafeAction::ZeroTorque,
        };
        Self {
            wrench_cmd_timeout: r.wrench_cmd_timeout,
            watchdog_timeout: r.watchdog_timeout,
            safe_action,
            latency_warn: r.latency_warn,
            missed_warn: r.missed_warn,
        }
    }
}

/// Where the plant is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// No command yet: motors braked, scenario time not started.
    WaitingForController,
    /// Applying commands.
    Running,
    /// The controller went silent: applying the safe action.
    Watchdog,
}

impl Phase {
    /// For diagnostics.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::WaitingForController => "braked, waiting for the first torque command",
            Phase::Running => "running",
            Phase::Watchdog => "watchdog: controller silent, safe action applied",
        }
    }
}

/// Counters for diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Counters {
    /// Accepted torque commands.
    pub commands: u64,
    /// Rejected torque commands (bad names, lengths, non-finite values).
    pub rejected_commands: u64,
    /// Accepted injected wrenches.
    pub wrenches: u64,
    /// Rejected injected wrenches.
    pub rejected_wrenches: u64,
    /// Times the watchdog tripped.
    pub watchdog_trips: u64,
    /// Valid torque commands ignored because they came from another publisher than the one the
    /// plant follows (a second controller, see [`PlantLogic::command_from`]).
    pub foreign_commands: u64,
    /// Control periods integrated since release.
    pub steps: u64,
}

/// The plant node's logic.
#[derive(Debug, Clone)]
pub struct PlantLogic {
    plant: Plant,
    events: ForceSchedule,
    dt: f64,
    shared: SharedSettings,
    settings: Settings,
    phase: Phase,
    k: u64,
    brake_theta: Vector2<f64>,
    command: Option<(Vector2<f64>, f64)>,
    offers: Offers,
    wrench: Option<(Vector2<f64>, f64)>,
    counters: Counters,
    owner: Option<Publisher>,
    last_foreign: Option<Publisher>,
    /// The torque the last step applied, and the largest change between two steps since
    /// [`PlantLogic::take_max_torque_step`].
    last_tau: Option<Vector2<f64>>,
    max_torque_step: f64,
}

/// Whether the controller owes the plant an answer (for the watchdog, see
/// [`PlantLogic::state_offered`]).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Offers {
    /// The loop does not report the states it offers: silence counts from the last command.
    Untracked,
    /// Every state offered so far has been answered.
    Answered,
    /// The oldest state offered since the last command went out at this time.
    Since(f64),
}

/// A command publisher's identity (its DDS participant: the GUID prefix of its writer).
pub type Publisher = u128;

/// What became of a valid torque command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandOutcome {
    /// Stored: applied from now on.
    Applied,
    /// Ignored: another publisher's command while the plant follows its first one.
    Ignored {
        /// True when this publisher was not the last one ignored (for the log).
        new_publisher: bool,
    },
}

/// What one step applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applied {
    /// Motor torque applied over the period \[N·m\].
    pub tau: Vector2<f64>,
    /// Phase during the period.
    pub phase: Phase,
}

impl PlantLogic {
    /// Builds the logic from the node's parameters.
    pub fn new(p: &ParamSet) -> Result<Self, ParamError> {
        PlantSettings::from_params(p).map(Self::from_settings)
    }

    /// Builds the logic from the node's typed settings.
    pub fn from_settings(s: PlantSettings) -> Self {
        let brake_theta = s.plant.initial.theta;
        Self {
            plant: Plant::new(s.plant),
            events: s.events,
            dt: s.shared.dt(),
            shared: s.shared,
            settings: Settings::from_runtime(&s.runtime),
            phase: Phase::WaitingForController,
            k: 0,
            brake_theta,
            command: None,
            offers: Offers::Untracked,
            wrench: None,
            counters: Counters::default(),
            owner: None,
            last_foreign: None,
            last_tau: None,
            max_torque_step: 0.0,
        }
    }

    /// Applies retuned runtime settings.
    pub fn set_settings(&mut self, s: Settings) {
        self.settings = s;
    }

    /// The runtime settings in force.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The parameters both nodes share, as the logic was built with them.
    pub fn shared(&self) -> &SharedSettings {
        &self.shared
    }

    /// Control period \[s\].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Periods integrated since release: scenario time is `k()·dt()`.
    pub fn k(&self) -> u64 {
        self.k
    }

    /// Scenario time \[s\].
    pub fn t(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// Current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Counters.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The plant (state, model).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Stores a validated torque command received at `now`.
    pub fn command(&mut self, tau: Vector2<f64>, now: f64) {
        self.counters.commands += 1;
        self.command = Some((tau, now));
        if self.offers != Offers::Untracked {
            self.offers = Offers::Answered;
        }
        if self.phase != Phase::Running {
            // First command (brake release) or the controller is back after a watchdog trip.
            self.phase = Phase::Running;
        }
    }

    /// Stores a validated torque command from `publisher` received at `now`, under the
    /// plant's policy for more than one command stream: **keep the first**. The publisher whose
    /// command releases the plant (the first command, or the first after a watchdog trip) is the one
    /// it follows; valid commands of any other publisher are ignored and counted
    /// ([`Counters::foreign_commands`]) while that one keeps commanding. Two controllers answering
    /// the same states would otherwise interleave their torques period by period. When the followed
    /// publisher falls silent the watchdog trips, and the next command, from whichever publisher,
    /// takes over.
    pub fn command_from(
        &mut self,
        tau: Vector2<f64>,
        now: f64,
        publisher: Publisher,
    ) -> CommandOutcome {
        if self.is_foreign(publisher) {
            self.counters.foreign_commands += 1;
            let new_publisher = self.last_foreign != Some(publisher);
            self.last_foreign = Some(publisher);
            return CommandOutcome::Ignored { new_publisher };
        }
        self.owner = Some(publisher);
        self.command(tau, now);
        CommandOutcome::Applied
    }

    /// Stops following the current publisher: the next command, from whichever publisher, takes
    /// over. For lockstep, where time, and so the watchdog, stands still while the followed
    /// publisher is silent.
    pub fn forget_publisher(&mut self) {
        self.owner = None;
    }

    /// True when `publisher` is not the one the plant follows while running (its command would be
    /// ignored by [`command_from`](Self::command_from)).
    pub fn is_foreign(&self, publisher: Publisher) -> bool {
        self.phase == Phase::Running && self.owner.is_some_and(|p| p != publisher)
    }

    /// Counts a rejected torque command.
    pub fn reject_command(&mut self) {
        self.counters.rejected_commands += 1;
    }

    /// Stores a validated injected wrench received at `now`.
    pub fn inject_wrench(&mut self, f: Vector2<f64>, now: f64) {
        self.counters.wrenches += 1;
        self.wrench = Some((f, now));
    }

    /// Counts a rejected injected wrench.
    pub fn reject_wrench(&mut self) {
        self.counters.rejected_wrenches += 1;
    }

    /// The injected wrench in force at `now` (zero after its timeout).
    pub fn injected(&self, now: f64) -> Vector2<f64> {
        match self.wrench {
            Some((f, at)) if now - at <= self.settings.wrench_cmd_timeout => f,
            _ => Vector2::zeros(),
        }
    }

    /// The tip force at scenario time `t` given the injected wrench `inj`: scheduled events run on
    /// scenario time and only once released.
    fn force_at(&self, t: f64, inj: Vector2<f64>) -> Vector2<f64> {
        if self.phase == Phase::WaitingForController {
            inj
        } else {
            self.events.force_at(t) + inj
        }
    }

    /// The tip force a force sensor measures now.
    pub fn measured_force(&self, now: f64) -> Vector2<f64> {
        self.force_at(self.t(), self.injected(now))
    }

    /// A state went out to the controller at `now` (the watchdog's clock). A loop that reports
    /// its states this way gets a watchdog that counts the controller's silence from the oldest
    /// state it left unanswered, not from its last command: a plant that was itself held off the
    /// CPU for a watchdog timeout (a starved simulation; nothing went out meanwhile) has not been
    /// failed by its controller. A silent controller trips it one period later than before.
    pub fn state_offered(&mut self, now: f64) {
        if !matches!(self.offers, Offers::Since(_)) {
            self.offers = Offers::Since(now);
        }
    }

    /// The loop was itself held off the CPU for `held` s until `now`, with no answer waiting: the
    /// controller's silence counts only over the plant's running time
    /// ([`fjr_core::window::held_off`]).
    pub fn held_off(&mut self, held: f64, now: f64) {
        if let Offers::Since(at) = &mut self.offers {
            *at = fjr_core::window::held_off(*at, held, now);
        }
    }

    /// The largest change of the applied torque (either joint) between two consecutive steps since
    /// the last call \[N·m\]; 0 before two steps. A diagnostics window's torque step: what a hand-over
    /// (watchdog, a new controller, a mode change) did to the motors, period by period, whatever a
    /// subscriber of motor_states received.
    pub fn take_max_torque_step(&mut self) -> f64 {
        std::mem::take(&mut self.max_torque_step)
    }

    /// Updates the phase for the time `now` (watchdog).
    pub fn check_watchdog(&mut self, now: f64) {
        if self.phase == Phase::Running {
            let silent_since = match (self.offers, self.command) {
                (Offers::Untracked, Some((_, at))) | (Offers::Since(at), _) => Some(at),
                _ => None,
            };
            if let Some(at) = silent_since {
                if now - at > self.settings.watchdog_timeout {
                    self.phase = Phase::Watchdog;
                    self.counters.watchdog_trips += 1;
                    self.brake_theta = self.plant.state().theta;
                }
            }
        }
    }

    /// Integrates one control period from the current state: the latest command (zero-order hold),
    /// or the safe action; scenario time advances only once released.
    pub fn step(&mut self, now: f64) -> Applied {
        self.check_watchdog(now);
        let inj = self.injected(now);
        let phase = self.phase;
        let x = *self.plant.state();
        let model = self.plant.config().model;
        let (tau, brake) = match (phase, self.settings.safe_action) {
            (Phase::Running, _) => (self.command.map_or(Vector2::zeros(), |c| c.0), false),
            (Phase::WaitingForController, _) | (Phase::Watchdog, SafeAction::Brake) => {
                // A brake holds the rotor: the torque that keeps θ̈ = 0 at θ̇ = 0 is the spring torque.
                (
                    model.spring_torque(&x.q, &x.theta)
                        + model.motor_damping.component_mul(&x.dtheta),
                    true,
                )
            }
            (Phase::Watchdog, SafeAction::Damping(d)) => (-d.component_mul(&x.dtheta), false),
            (Phase::Watchdog, SafeAction::ZeroTorque) => (Vector2::zeros(), false),
        };
        let t = self.t();
        let dt = self.dt;
        let (events, released) = (&self.events, phase != Phase::WaitingForController);
        let f = |ts: f64| {
            if released {
                events.force_at(ts) + inj
            } else {
                inj
            }
        };
        self.plant.step(t, dt, &tau, &f);
        if brake {
            self.plant.hold_motors(self.brake_theta);
        }
        if phase != Phase::WaitingForController {
            self.k += 1;
            self.counters.steps += 1;
        }
        if let Some(last) = self.last_tau {
            self.max_torque_step = self.max_torque_step.max((tau - last).amax());
        }
        self.last_tau = Some(tau);
        Applied { tau, phase }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fjr_core::config::PLANT_PARAMS;
    use fjr_core::params::ParamValue;

    fn logic() -> PlantLogic {
        let mut p = ParamSet::defaults(PLANT_PARAMS);
        for (n, v) in [
            ("force_events.start", 0.5),
            ("force_events.end", 1.0),
            ("force_events.ramp", 0.0),
            ("force_events.fx", 3.0),
            ("force_events.fy", 0.0),
        ] {
            p.set(n, &ParamValue::DoubleArray(vec![v])).unwrap();
        }
        PlantLogic::new(&p).unwrap()
    }

    #[test]
    fn settings_come_from_the_typed_parameters() {
        let mut p = ParamSet::defaults(PLANT_PARAMS);
        let l = PlantLogic::new(&p).unwrap();
        assert_eq!(l.settings().safe_action, SafeAction::Brake);
        assert_eq!(l.settings().watchdog_timeout, 0.1);
        assert_eq!(l.settings().wrench_cmd_timeout, 0.5);
        assert_eq!(l.dt(), 1e-3);
        assert_eq!(l.shared().clock_mode, fjr_core::config::ClockMode::Realtime);
        p.set("watchdog.action", &ParamValue::String("damping".into()))
            .unwrap();
        p.set("watchdog.damping", &ParamValue::DoubleArray(vec![1.0, 2.0]))
            .unwrap();
        assert_eq!(
            Settings::from_params(&p).safe_action,
            SafeAction::Damping(Vector2::new(1.0, 2.0))
        );
        p.set("watchdog.action", &ParamValue::String("zero_torque".into()))
            .unwrap();
        assert_eq!(
            Settings::from_params(&p).safe_action,
            SafeAction::ZeroTorque
        );
        let s = PlantSettings::from_params(&p).unwrap();
        assert_eq!(
            *PlantLogic::from_settings(s).settings(),
            Settings::from_params(&p)
        );
    }

    #[test]
    fn brake_holds_the_arm_until_the_first_command_and_time_does_not_start() {
        let mut l = logic();
        let x0 = *l.plant().state();
        for i in 0..2000 {
            let a = l.step(i as f64 * 1e-3);
            assert_eq!(a.phase, Phase::WaitingForController);
        }
        assert_eq!(l.k(), 0);
        assert!(
            (l.plant().state().q - x0.q).norm() < 1e-9,
            "{:?}",
            l.plant().state()
        );
        // The scheduled event (0.5–1.0 s scenario time) has not fired although 2 s passed.
        assert_eq!(l.measured_force(2.0), Vector2::zeros());
        l.command(Vector2::new(1.0, 2.0), 2.0);
        assert_eq!(l.step(2.0).phase, Phase::Running);
        assert_eq!(l.k(), 1);
    }

    #[test]
    fn the_torque_step_is_the_largest_change_between_two_steps_per_window() {
        let mut l = logic();
        assert_eq!(l.take_max_torque_step(), 0.0, "nothing applied yet");
        l.command(Vector2::new(1.0, 2.0), 0.0);
        l.step(0.0);
        assert_eq!(l.take_max_torque_step(), 0.0, "one step has no change");
        l.command(Vector2::new(4.0, 1.0), 0.001);
        l.step(0.001);
        l.command(Vector2::new(4.5, 1.0), 0.002);
        l.step(0.002);
        assert_eq!(l.take_max_torque_step(), 3.0, "joint 1: 1 -> 4, then 0.5");
        // A new window starts from the last applied torque, not from nothing.
        l.command(Vector2::new(4.5, -1.0), 0.003);
        l.step(0.003);
        assert_eq!(l.take_max_torque_step(), 2.0);
        assert_eq!(l.take_max_torque_step(), 0.0);
    }

    #[test]
    fn watchdog_trips_after_silence_and_recovers() {
        let mut l = logic();
        let hold = l.plant().spring_torque();
        l.command(hold, 0.0);
        for i in 0..100 {
            l.step(i as f64 * 1e-3);
        }
        assert_eq!(l.phase(), Phase::Running);
        let a = l.step(0.2);
        assert_eq!(a.phase, Phase::Watchdog);
        assert_eq!(l.counters().watchdog_trips, 1);
        let theta = l.plant().state().theta;
        for i in 0..500 {
            l.step(0.2 + i as f64 * 1e-3);
        }
        assert!(
            (l.plant().state().theta - theta).norm() < 1e-9,
            "brake holds the motors"
        );
        l.command(hold, 0.8);
        assert_eq!(l.step(0.8).phase, Phase::Running);
    }

    #[test]
    fn watchdog_counts_from_the_oldest_unanswered_state_when_offers_are_reported() {
        let mut l = logic();
        let hold = l.plant().spring_torque();
        l.state_offered(0.0);
        l.command(hold, 0.0005);
        // The plant itself was held off the CPU for 0.2 s: nothing went out, nothing is owed.
        assert_eq!(l.step(0.2).phase, Phase::Running);
        l.state_offered(0.2);
        l.command(hold, 0.2005);
        // Now the controller falls silent: states go out every period, unanswered.
        unanswered_periods(&mut l, 0.201, 100);
        // 0.1 s after the first unanswered state (0.201 s).
        assert_eq!(l.step(0.3015).phase, Phase::Watchdog);
        assert_eq!(l.counters().watchdog_trips, 1);
        l.command(hold, 0.4);
        assert_eq!(l.step(0.4).phase, Phase::Running);
    }

    /// `n` periods from `from`, each stepped (still running) and its state offered, none answered.
    fn unanswered_periods(l: &mut PlantLogic, from: f64, n: usize) {
        for i in 0..n {
            let now = from + i as f64 * 1e-3;
            assert_eq!(l.step(now).phase, Phase::Running, "at {now}");
            l.state_offered(now);
        }
    }

    #[test]
    fn a_plant_held_off_the_cpu_counts_the_controllers_silence_only_while_it_ran() {
        let mut l = logic();
        let hold = l.plant().spring_torque();
        l.state_offered(0.0);
        l.command(hold, 0.0005);
        // State 0.001 goes out, then the whole machine stops for 0.15 s: the plant wakes at 0.152
        // with no answer waiting (the controller was stopped too).
        l.state_offered(0.001);
        l.held_off(0.151 - 0.001, 0.152);
        assert_eq!(l.step(0.152).phase, Phase::Running);
        // The controller answers as soon as it runs again.
        l.command(hold, 0.1523);
        assert_eq!(l.step(0.153).phase, Phase::Running);
        // Paused again, and this time the controller does not come back: the watchdog trips a
        // timeout of the plant's own running time after the unanswered state (0.154 + 0.1, with the
        // 0.3 s pause left out).
        l.state_offered(0.154);
        l.held_off(0.3, 0.455);
        unanswered_periods(&mut l, 0.455, 99);
        assert_eq!(l.step(0.5545).phase, Phase::Watchdog);
        assert_eq!(l.counters().watchdog_trips, 1);
        // A hold-off never moves the silence's start past now: held off 5 s by 0.05, the plant
        // trips 0.1 s after 0.05.
        let mut m = logic();
        m.state_offered(0.0);
        m.command(hold, 0.0005);
        m.state_offered(0.001);
        m.held_off(5.0, 0.05);
        assert_eq!(m.step(0.1505).phase, Phase::Watchdog);
    }

    #[test]
    fn injected_wrench_holds_until_timeout_and_adds_to_events() {
        let mut l = logic();
        l.command(l.plant().spring_torque(), 0.0);
        l.inject_wrench(Vector2::new(0.0, -1.0), 0.0);
        assert_eq!(l.measured_force(0.4), Vector2::new(0.0, -1.0));
        assert_eq!(l.measured_force(0.6), Vector2::zeros());
        for i in 0..600 {
            l.command(l.plant().spring_torque(), i as f64 * 1e-3);
            l.inject_wrench(Vector2::new(0.0, -1.0), i as f64 * 1e-3);
            l.step(i as f64 * 1e-3);
        }
        // Scenario time 0.6 s: event (3, 0) plus injection (0, −1).
        assert_eq!(l.measured_force(0.6), Vector2::new(3.0, -1.0));
    }

    /// Keep the first: a second publisher's commands are ignored and counted while the first keeps
    /// commanding; after the first falls silent (watchdog), the next publisher takes over.
    #[test]
    fn a_second_publisher_is_ignored_until_the_first_falls_silent() {
        let mut l = logic();
        let (a, b) = (1, 2);
        let hold = l.plant().spring_torque();
        assert_eq!(l.command_from(hold, 0.0, a), CommandOutcome::Applied);
        l.step(0.0);
        let other = Vector2::new(25.0, -25.0);
        assert_eq!(
            l.command_from(other, 0.001, b),
            CommandOutcome::Ignored {
                new_publisher: true
            }
        );
        assert_eq!(
            l.command_from(other, 0.0015, b),
            CommandOutcome::Ignored {
                new_publisher: false
            }
        );
        assert!(l.is_foreign(b) && !l.is_foreign(a));
        assert_eq!(
            l.step(0.001).tau,
            hold,
            "the first publisher's torque is applied"
        );
        assert_eq!(l.command_from(hold, 0.002, a), CommandOutcome::Applied);
        assert_eq!(l.counters().foreign_commands, 2);
        assert_eq!(l.counters().commands, 2);
        // The first falls silent: watchdog; then the second takes over.
        assert_eq!(l.step(0.2).phase, Phase::Watchdog);
        assert!(!l.is_foreign(b));
        assert_eq!(l.command_from(other, 0.21, b), CommandOutcome::Applied);
        assert_eq!(l.step(0.21).tau, other);
        assert_eq!(
            l.command_from(hold, 0.211, a),
            CommandOutcome::Ignored {
                new_publisher: true
            }
        );
        assert_eq!(l.counters().foreign_commands, 3);
    }
}
