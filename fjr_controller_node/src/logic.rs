//! The controller node's behaviour without transport or clock: taking one measurement per stamp,
//! whole (`dynamic_joint_states`, [`ControllerLogic::measurement`]) or assembled from the three
//! state topics ([`ControllerLogic::input`]), answering each state exactly once (a repeated state gets the same
//! answer again, so a resend never advances the controller twice), stale-state detection, mode
//! changes, runtime retuning.

use fjr_core::config::ControllerSettings;
use fjr_core::controller::{Controller, Measurement, Mode, Output};
use fjr_core::nalgebra::Vector2;
use fjr_core::params::{ParamError, ParamSet};
use std::collections::BTreeMap;

/// A stamp in nanoseconds (ROS time of the plant's state messages).
pub type Stamp = i64;

/// One of the three inputs of a measurement (`state_input: separate_topics`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Part {
    /// joint_states: link position and velocity.
    Link(Vector2<f64>, Vector2<f64>),
    /// motor_states: motor position and velocity.
    Motor(Vector2<f64>, Vector2<f64>),
    /// fjr/wrench: tip force.
    Wrench(Vector2<f64>),
}

#[derive(Debug, Clone, Copy, Default)]
struct Partial {
    link: Option<(Vector2<f64>, Vector2<f64>)>,
    motor: Option<(Vector2<f64>, Vector2<f64>)>,
    wrench: Option<Vector2<f64>>,
}

/// The longest gap in the stamps the controller integrates over in one step (periods). Random
/// loss leaves short gaps (at 30 % loss, 5 states in a row go missing once in 400). A longer gap is
/// more likely a stalled process than lost samples: a simulated plant starved of CPU stamps its
/// next state with the wall clock although it simulated one period, and one forward-Euler step over
/// tens of periods would kick the observer. Such gaps are integrated as this many periods.
pub const MAX_CARRIED_PERIODS: u32 = 5;

/// How many incomplete stamps are kept while waiting for their other parts.
const PENDING: usize = 32;

/// What to publish in answer to a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Answer {
    /// The stamp of the state answered (the command carries it).
    pub stamp: Stamp,
    /// The measurement.
    pub measurement: Measurement,
    /// The controller's output.
    pub output: Output,
    /// Some(mode) when the mode changed with this answer (or it is the first).
    pub mode_changed: Option<Mode>,
    /// True when this repeats an earlier answer (the plant resent its state).
    pub repeated: bool,
}

/// Counters for diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Counters {
    /// States answered.
    pub answered: u64,
    /// Repeated states answered again with the cached command.
    pub repeated: u64,
    /// Rejected input messages (bad names, lengths, non-finite values).
    pub rejected: u64,
    /// States older than the last answered one, ignored.
    pub out_of_order: u64,
    /// Periods with a saturated torque.
    pub saturated: u64,
    /// Times the state stream went stale.
    pub stale_events: u64,
    /// Times the observer and filters restarted from a state after a stale stream (a stream that
    /// goes on with the next period after the silence continues instead).
    pub observer_restarts: u64,
    /// States that never arrived: gaps in the stamps of consecutive answered states, in periods
    /// (each integrated over by the next answer).
    pub skipped_states: u64,
}

/// The controller node's logic.
#[derive(Debug, Clone)]
pub struct ControllerLogic {
    ctrl: Controller,
    settings: ControllerSettings,
    pending: BTreeMap<Stamp, Partial>,
    last: Option<Answer>,
    last_input_at: Option<f64>,
    stale: bool,
    mode: Option<Mode>,
    counters: Counters,
}

impl ControllerLogic {
    /// Builds the logic from the node's parameters.
    pub fn new(p: &ParamSet) -> Result<Self, ParamError> {
        ControllerSettings::from_params(p).map(Self::from_settings)
    }

    /// Builds the logic from the node's typed settings.
    pub fn from_settings(s: ControllerSettings) -> Self {
        Self {
            ctrl: Controller::new(s.controller.clone()),
            settings: s,
            pending: BTreeMap::new(),
            last: None,
            last_input_at: None,
            stale: false,
            mode: None,
            counters: Counters::default(),
        }
    }

    /// Applies retuned parameters (already validated) without resetting the controller's state.
    pub fn retune(&mut self, p: &ParamSet) -> Result<(), ParamError> {
        self.retune_settings(ControllerSettings::from_params(p)?);
        Ok(())
    }

    /// Applies retuned typed settings without resetting the controller's state.
    pub fn retune_settings(&mut self, s: ControllerSettings) {
        self.ctrl.reconfigure(s.controller.clone());
        self.settings = s;
    }

    /// The settings in force.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.ctrl
    }

    /// Counters.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The current mode (None before the first answer).
    pub fn mode(&self) -> Option<Mode> {
        self.mode
    }

    /// True while the state stream is stale (no commands are sent).
    pub fn is_stale(&self) -> bool {
        self.stale
    }

    /// How long without states before they are stale \[s\].
    pub fn state_timeout(&self) -> f64 {
        self.settings.state_timeout
    }

    /// Counts a rejected message.
    pub fn reject(&mut self) {
        self.counters.rejected += 1;
    }

    /// Feeds one validated whole measurement received at `now` (monotonic seconds): its answer, or
    /// None for an out-of-order state or while stale on a repeated one.
    pub fn measurement(&mut self, stamp: Stamp, m: Measurement, now: f64) -> Option<Answer> {
        if !self.arrived(stamp, now) {
            return None;
        }
        // States older than this one that are still pending (from the other input) are dropped.
        self.pending.retain(|&s, _| s > stamp);
        self.answer(stamp, m)
    }

    /// Feeds one validated input received at `now` (monotonic seconds); returns the answer when this
    /// completes a measurement.
    pub fn input(&mut self, stamp: Stamp, part: Part, now: f64) -> Option<Answer> {
        if !self.arrived(stamp, now) {
            return None;
        }
        let e = self.pending.entry(stamp).or_default();
        match part {
            Part::Link(q, dq) => e.link = Some((q, dq)),
            Part::Motor(th, dth) => e.motor = Some((th, dth)),
            Part::Wrench(f) => e.wrench = Some(f),
        }
        let Partial {
            link: Some((q, dq)),
            motor: Some((theta, dtheta)),
            wrench: Some(f_e),
        } = *e
        else {
            while self.pending.len() > PENDING {
                self.pending.pop_first();
            }
            return None;
        };
        self.pending.remove(&stamp);
        // States older than what is pending are dropped with the completed one.
        self.pending.retain(|&s, _| s > stamp);
        let m = Measurement {
            q,
            dq,
            theta,
            dtheta,
            f_e,
        };
        self.answer(stamp, m)
    }

    /// An input stamped `stamp` arrived at `now`: false (counted) when it is older than the last
    /// state answered.
    fn arrived(&mut self, stamp: Stamp, now: f64) -> bool {
        self.last_input_at = Some(now);
        if self.stale {
            // A stream after a silence may be a restarted plant whose stamps start over (lockstep
            // and sim time count from 0): there is no order to keep with the old one.
            return true;
        }
        match &self.last {
            Some(last) if stamp < last.stamp => {
                self.counters.out_of_order += 1;
                false
            }
            _ => true,
        }
    }

    /// The answer to the complete measurement `m` of `stamp` (not older than the last answered).
    fn answer(&mut self, stamp: Stamp, m: Measurement) -> Option<Answer> {
        if let Some(last) = self.last.filter(|l| l.stamp == stamp && l.measurement == m) {
            // The plant published the same state again (a lockstep resend): repeat the same
            // command. After a silence as well: the plant's time has not moved since this answer,
            // and a lockstep plant waits for it.
            self.counters.repeated += 1;
            self.stale = false;
            return Some(Answer {
                mode_changed: None,
                repeated: true,
                ..last
            });
        }
        let was_stale = std::mem::replace(&mut self.stale, false);
        // After a silence, a stream that goes on with the next period continues where it stopped:
        // the plant's time did not move on either (a lockstep plant waiting for a starved
        // process, a machine paused as a whole). Any other restarts.
        let continues = self
            .last
            .is_some_and(|l| stamp > l.stamp && self.periods_since(l.stamp, stamp) == 1);
        let restarted = was_stale && !continues;
        if restarted {
            // The stream is back after a gap: restart the observer and filters from this state,
            // keep the adaptive estimates.
            self.ctrl.restart();
            self.counters.observer_restarts += 1;
        }
        let gap = match self.last {
            Some(l) if !restarted => self.periods_since(l.stamp, stamp),
            _ => 1,
        };
        self.counters.skipped_states += gap - 1;
        let carried = gap.min(u64::from(MAX_CARRIED_PERIODS)) as u32;
        let output = self.ctrl.update_after(&m, carried);
        self.counters.answered += 1;
        if output.terms.saturated.iter().any(|&s| s) {
            self.counters.saturated += 1;
        }
        let mode_changed = (self.mode != Some(output.mode)).then_some(output.mode);
        self.mode = Some(output.mode);
        let a = Answer {
            stamp,
            measurement: m,
            output,
            mode_changed,
            repeated: false,
        };
        self.last = Some(a);
        Some(a)
    }

    /// Control periods from the state stamped `from` to the one stamped `to` (the plant's stamps),
    /// rounded, at least 1: a state lost on the way (best effort) leaves a gap of 2, and the
    /// controller integrates over it, up to [`MAX_CARRIED_PERIODS`]
    /// ([`Controller::update_after`](fjr_core::controller::Controller::update_after)).
    fn periods_since(&self, from: Stamp, to: Stamp) -> u64 {
        let dt = self.settings.controller.dt;
        ((to - from) as f64 * 1e-9 / dt).round().max(1.0) as u64
    }

    /// The answer loop was itself held off the CPU for `held` s until `now`: the state stream's
    /// silence counts only over the controller's running time ([`fjr_core::window::held_off`]).
    pub fn held_off(&mut self, held: f64, now: f64) {
        if let Some(at) = &mut self.last_input_at {
            *at = fjr_core::window::held_off(*at, held, now);
        }
    }

    /// Checks for a stale state stream at `now`; returns true when it just became stale.
    pub fn check_stale(&mut self, now: f64) -> bool {
        match self.last_input_at {
            Some(at)
                if !self.stale && self.last.is_some() && now - at > self.settings.state_timeout =>
            {
                self.stale = true;
                self.counters.stale_events += 1;
                true
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fjr_core::config::CONTROLLER_PARAMS;
    use fjr_core::params::ParamValue;

    fn parts(l: &mut ControllerLogic, stamp: Stamp, f: Vector2<f64>, now: f64) -> Option<Answer> {
        let z = Vector2::zeros();
        assert!(l.input(stamp, Part::Wrench(f), now).is_none());
        assert!(l
            .input(stamp, Part::Link(Vector2::new(0.1, 0.0), z), now)
            .is_none());
        l.input(stamp, Part::Motor(Vector2::new(0.25, 0.03), z), now)
    }

    #[test]
    fn settings_come_from_the_typed_parameters_and_retune_keeps_the_state() {
        let mut p = ParamSet::defaults(CONTROLLER_PARAMS);
        let mut l = ControllerLogic::new(&p).unwrap();
        assert_eq!(l.state_timeout(), 0.1);
        assert_eq!(l.settings().ros2_control, None);
        assert_eq!(l.controller().config(), &l.settings().controller);
        parts(&mut l, 0, Vector2::zeros(), 0.0).unwrap();
        let st = *l.controller().state();
        p.set("state_timeout", &ParamValue::Double(0.5)).unwrap();
        p.set("gains.k_p", &ParamValue::DoubleArray(vec![12.0, 11.0]))
            .unwrap();
        l.retune(&p).unwrap();
        assert_eq!(l.state_timeout(), 0.5);
        assert_eq!(l.controller().config().gains.k_p, Vector2::new(12.0, 11.0));
        assert_eq!(
            *l.controller().state(),
            st,
            "retuning keeps estimates and observer"
        );
        assert!(!l.check_stale(0.3), "the new timeout is in force");
    }

    #[test]
    fn answers_once_per_stamp_and_repeats_identically() {
        let mut l = ControllerLogic::new(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
        let a = parts(&mut l, 0, Vector2::zeros(), 0.0).unwrap();
        assert_eq!(a.mode_changed, Some(Mode::VibrationSuppression));
        let b = parts(&mut l, 0, Vector2::zeros(), 0.01).unwrap();
        assert!(b.repeated && b.output == a.output && b.mode_changed.is_none());
        assert_eq!(l.counters().answered, 1);
        let c = parts(&mut l, 1_000_000, Vector2::zeros(), 0.02).unwrap();
        assert!(!c.repeated);
        assert_eq!(l.counters().answered, 2);
        // An older stamp is ignored.
        assert!(l.input(0, Part::Wrench(Vector2::zeros()), 0.03).is_none());
        assert_eq!(l.counters().out_of_order, 1);
    }

    #[test]
    fn whole_measurements_are_answered_like_assembled_ones() {
        let p = ParamSet::defaults(CONTROLLER_PARAMS);
        let (mut whole, mut parted) = (
            ControllerLogic::new(&p).unwrap(),
            ControllerLogic::new(&p).unwrap(),
        );
        let z = Vector2::zeros();
        for (k, f) in [(0, 0.0), (1, 3.0), (2, 3.0)] {
            let f = Vector2::new(f, 0.0);
            let m = Measurement {
                q: Vector2::new(0.1, 0.0),
                dq: z,
                theta: Vector2::new(0.25, 0.03),
                dtheta: z,
                f_e: f,
            };
            let a = whole.measurement(k, m, 0.0).unwrap();
            let b = parts(&mut parted, k, f, 0.0).unwrap();
            assert_eq!(a, b, "stamp {k}");
        }
        assert_eq!(whole.mode(), Some(Mode::Compliance));
        // The same state again repeats its answer; an older one is ignored.
        let last = whole.last.unwrap();
        let again = whole.measurement(2, last.measurement, 0.0).unwrap();
        assert!(again.repeated && again.output == last.output);
        assert!(whole.measurement(1, last.measurement, 0.0).is_none());
        assert_eq!(whole.counters().out_of_order, 1);
        assert_eq!(whole.counters().answered, 3);
    }

    #[test]
    fn parts_in_any_order_and_interleaved_stamps() {
        let mut l = ControllerLogic::new(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
        let z = Vector2::zeros();
        assert!(l.input(2, Part::Motor(z, z), 0.0).is_none());
        assert!(l.input(1, Part::Link(z, z), 0.0).is_none());
        assert!(l.input(2, Part::Wrench(z), 0.0).is_none());
        let a = l.input(2, Part::Link(z, z), 0.0).unwrap();
        assert_eq!(a.stamp, 2);
        // Stamp 1 is now older than the answer: completing it does nothing.
        assert!(l.input(1, Part::Motor(z, z), 0.0).is_none());
    }

    #[test]
    fn a_controller_held_off_the_cpu_counts_the_plants_silence_only_while_it_ran() {
        let mut l = ControllerLogic::new(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
        parts(&mut l, 0, Vector2::zeros(), 0.0).unwrap();
        // Paused for 0.2 s right after the state: not stale when it runs again.
        l.held_off(0.2, 0.21);
        assert!(!l.check_stale(0.21));
        // The plant stays silent: stale one timeout (0.1 s) of running time after its state.
        assert!(!l.check_stale(0.30));
        assert!(l.check_stale(0.311));
        assert_eq!(l.counters().stale_events, 1);
        // A hold-off never moves the silence's start past now.
        let mut m = ControllerLogic::new(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
        parts(&mut m, 0, Vector2::zeros(), 0.0).unwrap();
        m.held_off(5.0, 0.05);
        assert!(m.check_stale(0.151));
    }

    #[test]
    fn mode_changes_with_force_and_stale_stream_stops_answers() {
        let mut l = ControllerLogic::new(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
        parts(&mut l, 0, Vector2::zeros(), 0.0).unwrap();
        let a = parts(&mut l, 1, Vector2::new(3.0, 0.0), 0.001).unwrap();
        assert_eq!(a.mode_changed, Some(Mode::Compliance));
        assert!(!l.check_stale(0.05));
        assert!(l.check_stale(0.2));
        assert!(l.is_stale());
        // The next new state, 100 periods on, restarts the controller and is answered.
        let b = parts(&mut l, 100_000_000, Vector2::new(3.0, 0.0), 0.3).unwrap();
        assert!(!b.repeated && !l.is_stale());
        assert_eq!(l.counters().stale_events, 1);
        assert_eq!(l.counters().observer_restarts, 1);
    }

    /// After a silence, the state of the very next period (or the last one again) continues the
    /// stream: the plant's time did not move on either, and the answers are those of a controller
    /// that never went stale. A restarted plant (its stamps start over) restarts the observer.
    #[test]
    fn a_stream_that_goes_on_with_the_next_period_is_not_restarted() {
        let p = ParamSet::defaults(CONTROLLER_PARAMS);
        let (mut l, mut twin) = (
            ControllerLogic::new(&p).unwrap(),
            ControllerLogic::new(&p).unwrap(),
        );
        let ms = 1_000_000;
        for k in 0..3 {
            let f = Vector2::new(k as f64, 0.0);
            assert_eq!(
                parts(&mut l, k * ms, f, 0.0),
                parts(&mut twin, k * ms, f, 0.0)
            );
        }
        assert!(l.check_stale(0.5));
        // The last state again: answered (no longer stale), the same command.
        let again = parts(&mut l, 2 * ms, Vector2::new(2.0, 0.0), 0.5).unwrap();
        assert!(again.repeated && !l.is_stale());
        assert!(l.check_stale(1.0));
        let next = parts(&mut l, 3 * ms, Vector2::new(3.0, 0.0), 1.0).unwrap();
        assert_eq!(
            next,
            parts(&mut twin, 3 * ms, Vector2::new(3.0, 0.0), 0.0).unwrap()
        );
        assert_eq!(l.counters().stale_events, 2);
        assert_eq!(l.counters().observer_restarts, 0);
        // A plant that starts over after a silence is a new stream.
        assert!(l.check_stale(2.0));
        parts(&mut l, 0, Vector2::zeros(), 2.0).unwrap();
        assert_eq!(l.counters().observer_restarts, 1);
    }

    /// A state lost on the way leaves a gap in the stamps: the next answer integrates over it (one
    /// Euler step of the periods that passed) and the gap is counted.
    #[test]
    fn a_gap_in_the_stamps_is_integrated_over_and_counted() {
        let p = ParamSet::defaults(CONTROLLER_PARAMS);
        let mut l = ControllerLogic::new(&p).unwrap();
        let mut twin = Controller::new(l.settings().controller.clone());
        let m = |k: f64| Measurement {
            q: Vector2::new(0.1 * k, 0.0),
            dq: Vector2::new(0.2, 0.1),
            theta: Vector2::new(0.25, 0.03 * k),
            dtheta: Vector2::new(0.1, 0.0),
            f_e: Vector2::zeros(),
        };
        let ms = 1_000_000;
        for (stamp, periods) in [
            (0, 1),
            (ms, 1),
            (4 * ms, 3),
            (5 * ms + 300_000, 1),
            (7 * ms, 2),
            // A 50-period gap (a stalled plant, more likely than 49 lost states) is carried as 5.
            (57 * ms, MAX_CARRIED_PERIODS),
        ] {
            let a = l.measurement(stamp, m(stamp as f64 / 1e6), 0.0).unwrap();
            assert_eq!(
                a.output,
                twin.update_after(&m(stamp as f64 / 1e6), periods),
                "stamp {stamp}"
            );
        }
        assert_eq!(l.counters().skipped_states, 3 + 49);
        assert_eq!(l.counters().answered, 6);
        // After a stale stream the controller restarts: no integration over the silence.
        assert!(l.check_stale(1.0));
        let a = l.measurement(900 * ms, m(9.0), 1.0).unwrap();
        twin.restart();
        assert_eq!(a.output, twin.update_after(&m(9.0), 1));
        assert_eq!(l.counters().skipped_states, 3 + 49);
    }

    /// A plant restarted after a silence (lockstep, sim time) stamps from 0 again: once the stream
    /// was stale, its states are answered, not dropped as out of order.
    #[test]
    fn after_a_stale_stream_older_stamps_start_a_new_stream() {
        let mut l = ControllerLogic::new(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
        for k in 0..5 {
            parts(&mut l, 5_000_000 + k * 1_000_000, Vector2::zeros(), 0.0).unwrap();
        }
        assert!(
            parts(&mut l, 0, Vector2::zeros(), 0.001).is_none(),
            "older: out of order"
        );
        assert!(l.check_stale(0.5));
        let a = parts(&mut l, 0, Vector2::zeros(), 0.6).unwrap();
        assert!(!a.repeated && !l.is_stale());
        assert!(parts(&mut l, 1_000_000, Vector2::zeros(), 0.601).is_some());
        assert_eq!(l.counters().out_of_order, 3, "only before the silence");
    }
}
