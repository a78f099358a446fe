//! When the plant steps, per clock mode, without transport or clock: times come in, decisions
//! ("step now", "publish state k again", "k is answered") go out. The DDS shell ([`crate::node`])
//! only sleeps, waits for messages and calls these.
//!
//! - realtime: [`Deadlines`], wall-clock deadlines every `dt`, with lateness;
//! - lockstep: [`Lockstep`], the handshake "publish state k, step when the command stamped k
//!   arrives, publish k again while it does not";
//! - following an external `/clock` (use_sim_time): [`ClockSteps`], one period per `dt` of it.

use crate::logic::{Phase, PlantLogic};
use fjr_core::metrics::Mean;
use std::time::Duration;

/// Lateness beyond which the realtime loop gives up its schedule instead of catching up: a long
/// stall (machine suspended, debugger) must not be followed by a burst of periods.
pub const MAX_CATCH_UP: Duration = Duration::from_millis(100);

/// Realtime deadlines: period `k` is due at `k·dt` after the start (times as offsets from it).
#[derive(Debug, Clone)]
pub struct Deadlines {
    period: Duration,
    next: Duration,
}

impl Deadlines {
    /// Deadlines every `period`, the first one period after the start.
    pub fn new(period: Duration) -> Self {
        Self {
            period,
            next: Duration::ZERO,
        }
    }

    /// The next period's deadline (sleep until it).
    pub fn advance(&mut self) -> Duration {
        self.next += self.period;
        self.next
    }

    /// The loop woke at `now` for the deadline [`Deadlines::advance`] gave: how late it is \[s\].
    /// Later than [`MAX_CATCH_UP`], the schedule restarts from `now`.
    pub fn woke(&mut self, now: Duration) -> f64 {
        let late = now.saturating_sub(self.next);
        if late > MAX_CATCH_UP {
            self.next = now;
        }
        late.as_secs_f64()
    }
}

/// What to do after waiting [`LOCKSTEP_RESEND`] without the answer to the current state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Silence {
    /// Publish the same state again (it may have been sent before the controller matched, or lost).
    Resend,
    /// Resend, and warn: the controller has been silent this long \[s\] (more than the watchdog
    /// timeout) while running. Time stands still meanwhile: lockstep never steps unanswered.
    ResendAndWarn(f64),
}

/// How often, in lockstep, an unanswered state is published again (discovery, lost samples).
pub const LOCKSTEP_RESEND: Duration = Duration::from_millis(20);

/// How long, at the end of a lockstep run, the plant waits for the answer to its final state.
pub const FINAL_ANSWER_TIMEOUT: Duration = Duration::from_secs(2);

/// The lockstep handshake, with its round-trip and stale-command statistics. Times are wall-clock
/// seconds from any fixed origin.
#[derive(Debug, Clone, Default)]
pub struct Lockstep {
    awaiting: Option<(i64, f64)>,
    silent_since: Option<f64>,
    round_trip: Mean,
    stale: u64,
}

impl Lockstep {
    /// State `stamp` (ns) was published at `now`: wait for the command that answers it.
    pub fn sent(&mut self, stamp: i64, now: f64) {
        self.awaiting = Some((stamp, now));
    }

    /// A valid command stamped `stamp` arrived at `now`. True when it answers the awaited state
    /// (then step); otherwise it answers an older one and is counted as stale.
    pub fn answered(&mut self, stamp: i64, now: f64) -> bool {
        match self.awaiting {
            Some((k, sent)) if k == stamp => {
                self.round_trip.add(now - sent);
                self.awaiting = None;
                self.silent_since = None;
                true
            }
            _ => {
                self.stale += 1;
                false
            }
        }
    }

    /// The awaited state's answer was found applied from the input queue: stop waiting.
    pub fn answered_from_queue(&mut self) {
        self.awaiting = None;
        self.silent_since = None;
    }

    /// No answer for [`LOCKSTEP_RESEND`] at `now`. Warns once per watchdog timeout of the plant's
    /// *current* settings (a runtime change of `watchdog.timeout` applies at once) while running.
    pub fn silent(&mut self, now: f64, logic: &PlantLogic) -> Silence {
        let since = *self.silent_since.get_or_insert(now);
        if logic.phase() == Phase::Running && now - since > logic.settings().watchdog_timeout {
            self.silent_since = Some(now);
            return Silence::ResendAndWarn(now - since);
        }
        Silence::Resend
    }

    /// Mean time from publishing a state to receiving its answer \[s\] (0 before the first).
    pub fn mean_round_trip(&self) -> f64 {
        self.round_trip.mean()
    }

    /// Commands that answered an older state than the one awaited.
    pub fn stale_commands(&self) -> u64 {
        self.stale
    }
}

/// What a new `/clock` time means for the plant following it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockAdvance {
    /// Step this many periods (0 while the clock stands still or moves less than `dt`).
    Steps(u64),
    /// The clock went back from `from` to `to` (ns, e.g. `ros2 bag play --loop`): no step; the
    /// plant follows it from `to`.
    JumpedBack {
        /// The time stepped to before the jump \[ns\].
        from: i64,
        /// The new clock time \[ns\].
        to: i64,
    },
}

/// Use_sim_time in realtime mode: one control period per `dt` of an external `/clock`, several if
/// it jumps ahead, none while it stands still. In integer nanoseconds: accumulating f64 seconds
/// near t = 100 s drifts by more than any epsilon after a few hundred periods and would drop a step.
#[derive(Debug, Clone)]
pub struct ClockSteps {
    dt_ns: i64,
    stepped_to: Option<i64>,
}

impl ClockSteps {
    /// Steps of `dt` seconds; the first `/clock` time received is the origin.
    pub fn new(dt: f64) -> Self {
        Self {
            dt_ns: (dt * 1e9).round() as i64,
            stepped_to: None,
        }
    }

    /// The clock now reads `t` ns; at most `limit` periods may still be stepped (a run's end).
    pub fn on_clock(&mut self, t: i64, limit: Option<u64>) -> ClockAdvance {
        let from = *self.stepped_to.get_or_insert(t);
        if t < from {
            self.stepped_to = Some(t);
            return ClockAdvance::JumpedBack { from, to: t };
        }
        let mut periods = ((t - from) / self.dt_ns) as u64;
        if let Some(l) = limit {
            periods = periods.min(l);
        }
        self.stepped_to = Some(from + periods as i64 * self.dt_ns);
        ClockAdvance::Steps(periods)
    }
}

/// Periods left before scenario time `t` reaches `max_time`, with control period `dt`.
pub fn periods_left(t: f64, max_time: f64, dt: f64) -> u64 {
    ((max_time - t) / dt - 1e-9).ceil().max(0.0) as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::Settings;
    use fjr_core::config::PLANT_PARAMS;
    use fjr_core::nalgebra::Vector2;
    use fjr_core::params::ParamSet;

    fn ms(x: u64) -> Duration {
        Duration::from_millis(x)
    }

    #[test]
    fn deadlines_measure_lateness_and_give_up_after_a_long_stall() {
        let mut d = Deadlines::new(ms(1));
        assert_eq!(d.advance(), ms(1));
        assert_eq!(d.woke(ms(1)), 0.0);
        assert_eq!(d.advance(), ms(2));
        assert!((d.woke(Duration::from_micros(2300)) - 3e-4).abs() < 1e-12);
        // early wake-ups are not negative lateness
        assert_eq!(d.advance(), ms(3));
        assert_eq!(d.woke(Duration::from_micros(2900)), 0.0);
        // 100 ms late: caught up in a burst of periods would follow; instead restart from now
        assert_eq!(d.advance(), ms(4));
        let late = d.woke(ms(500));
        assert!((late - 0.496).abs() < 1e-12, "{late}");
        assert_eq!(d.advance(), ms(501));
    }

    fn running_logic(watchdog_timeout: f64) -> PlantLogic {
        let p = ParamSet::defaults(PLANT_PARAMS);
        let mut l = PlantLogic::new(&p).unwrap();
        l.set_settings(Settings {
            watchdog_timeout,
            ..Settings::from_params(&p)
        });
        l.command(Vector2::zeros(), 0.0);
        l.step(0.0);
        assert_eq!(l.phase(), Phase::Running);
        l
    }

    #[test]
    fn lockstep_steps_only_on_the_answer_to_the_awaited_state() {
        let mut ls = Lockstep::default();
        ls.sent(1_000_000, 10.0);
        assert!(!ls.answered(0, 10.0001), "an answer to the previous state");
        assert_eq!(ls.stale_commands(), 1);
        assert!(ls.answered(1_000_000, 10.0005));
        assert!((ls.mean_round_trip() - 5e-4).abs() < 1e-9);
        // answered once: a duplicate of the same answer is stale
        assert!(!ls.answered(1_000_000, 10.0006));
        assert_eq!(ls.stale_commands(), 2);
    }

    #[test]
    fn lockstep_silence_warns_per_current_watchdog_timeout() {
        let mut logic = running_logic(0.1);
        let mut ls = Lockstep::default();
        ls.sent(0, 0.0);
        assert_eq!(ls.silent(0.02, &logic), Silence::Resend);
        assert_eq!(ls.silent(0.10, &logic), Silence::Resend);
        assert_eq!(ls.silent(0.14, &logic), Silence::ResendAndWarn(0.14 - 0.02));
        // `ros2 param set … watchdog.timeout 1.0` while waiting: the next warning follows it
        let s = *logic.settings();
        logic.set_settings(Settings {
            watchdog_timeout: 1.0,
            ..s
        });
        assert_eq!(ls.silent(0.5, &logic), Silence::Resend);
        assert_eq!(ls.silent(1.0, &logic), Silence::Resend);
        assert!(
            matches!(ls.silent(1.2, &logic), Silence::ResendAndWarn(d) if (d - 1.06).abs() < 1e-12)
        );
        // an answer ends the silence
        assert!(ls.answered(0, 1.3));
        ls.sent(1, 1.3);
        assert_eq!(ls.silent(1.35, &logic), Silence::Resend);
    }

    #[test]
    fn lockstep_silence_before_the_first_command_never_warns() {
        let p = ParamSet::defaults(PLANT_PARAMS);
        let logic = PlantLogic::new(&p).unwrap();
        let mut ls = Lockstep::default();
        ls.sent(0, 0.0);
        assert_eq!(ls.silent(0.0, &logic), Silence::Resend);
        assert_eq!(ls.silent(100.0, &logic), Silence::Resend);
    }

    #[test]
    fn following_the_clock_steps_once_per_dt_in_integer_time() {
        let mut c = ClockSteps::new(1e-3);
        let t0 = 100_000_000_000; // 100 s
        assert_eq!(c.on_clock(t0, None), ClockAdvance::Steps(0));
        assert_eq!(c.on_clock(t0 + 400_000, None), ClockAdvance::Steps(0));
        assert_eq!(c.on_clock(t0 + 1_000_000, None), ClockAdvance::Steps(1));
        // standing still
        assert_eq!(c.on_clock(t0 + 1_000_000, None), ClockAdvance::Steps(0));
        // a jump ahead by 3.5 periods: three now, the half carries
        assert_eq!(c.on_clock(t0 + 4_500_000, None), ClockAdvance::Steps(3));
        assert_eq!(c.on_clock(t0 + 5_000_000, None), ClockAdvance::Steps(1));
        // limited by the run's end
        assert_eq!(c.on_clock(t0 + 15_000_000, Some(2)), ClockAdvance::Steps(2));
        // 10 000 single periods from 100 s: not one lost to rounding
        let mut c = ClockSteps::new(1e-3);
        c.on_clock(t0, None);
        let n: u64 = (1..=10_000)
            .map(|k| match c.on_clock(t0 + k * 1_000_000, None) {
                ClockAdvance::Steps(s) => s,
                j => panic!("{j:?}"),
            })
            .sum();
        assert_eq!(n, 10_000);
    }

    #[test]
    fn a_clock_jumping_back_is_followed_from_its_new_time() {
        let mut c = ClockSteps::new(1e-3);
        c.on_clock(5_000_000_000, None);
        assert_eq!(c.on_clock(5_003_000_000, None), ClockAdvance::Steps(3));
        assert_eq!(
            c.on_clock(1_000_000_000, None),
            ClockAdvance::JumpedBack {
                from: 5_003_000_000,
                to: 1_000_000_000
            }
        );
        assert_eq!(c.on_clock(1_002_000_000, None), ClockAdvance::Steps(2));
    }

    #[test]
    fn periods_left_rounds_up_and_stops_at_the_end() {
        assert_eq!(periods_left(0.0, 1.0, 1e-3), 1000);
        assert_eq!(periods_left(0.9995, 1.0, 1e-3), 1);
        assert_eq!(periods_left(1.0, 1.0, 1e-3), 0);
        assert_eq!(periods_left(2.0, 1.0, 1e-3), 0);
    }
}
