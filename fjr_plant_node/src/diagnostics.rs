//! The plant's `/diagnostics` status, built from plain values (no transport, no clock): the loop
//! statistics of one diagnostics window and the status message with its keys.

use crate::latency::LatencySummary;
use crate::logic::{Counters, Phase};
use crate::schedule::Lockstep;
use fjr_core::config::PLANT_NODE;
use fjr_core::window::Windowed;
use fjr_msgs::{DiagnosticStatus, KeyValue};
use fjr_ros::port::other_type_note;
use fjr_ros::resilient::PublisherHealth;

/// Realtime loop timing over one diagnostics window.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LoopWindow {
    start: f64,
    lateness: Windowed,
}

impl LoopWindow {
    /// A window starting at `now` \[s\].
    pub fn starting(now: f64) -> Self {
        Self {
            start: now,
            ..Self::default()
        }
    }

    /// One period ran, `late` seconds after its deadline.
    pub fn period(&mut self, late: f64) {
        self.lateness.add(late);
    }

    /// Periods per second from the window's start to `now`.
    pub fn rate(&self, now: f64) -> f64 {
        self.lateness.window_count() as f64 / (now - self.start).max(1e-9)
    }

    /// Mean lateness \[s\] (0 for an empty window).
    pub fn mean_lateness(&self) -> f64 {
        self.lateness.window_mean()
    }

    /// Largest lateness \[s\].
    pub fn max_lateness(&self) -> f64 {
        self.lateness.window_max()
    }
}

/// How the plant keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timing {
    /// Wall-clock deadlines.
    Realtime,
    /// Lockstep with the controller; the plant publishes `/clock`.
    Lockstep,
    /// Following an external `/clock` (use_sim_time).
    FollowingClock,
}

impl Timing {
    /// The `clock_mode` diagnostics value.
    pub fn as_str(self) -> &'static str {
        match self {
            Timing::Realtime => "realtime",
            Timing::Lockstep => "lockstep",
            Timing::FollowingClock => "following /clock",
        }
    }
}

/// Everything one plant status reports.
#[derive(Debug, Clone, Copy)]
pub struct PlantReport<'a> {
    /// Clock mode.
    pub timing: Timing,
    /// Life phase.
    pub phase: Phase,
    /// Scenario time \[s\].
    pub t: f64,
    /// Message and step counters.
    pub counters: Counters,
    /// Refused samples and replaced writers.
    pub publishers: PublisherHealth,
    /// Realtime timing of the window (realtime and following /clock).
    pub window: &'a LoopWindow,
    /// Lockstep handshake statistics (lockstep).
    pub lockstep: &'a Lockstep,
    /// State-to-command latency and missed periods of the window (every clock mode).
    pub latency: LatencySummary,
    /// Wall time now, for the window's rate \[s\].
    pub now: f64,
    /// Commands of a second publisher ignored in this window ([`Counters::foreign_commands`]).
    pub foreign_in_window: u64,
    /// Publishers of another message type on the command topics (`fjr_ros::sentinel`).
    pub other_type_publishers: u64,
    /// `watchdog.latency_warn`: a window's median latency above this is a WARN \[s\].
    pub latency_warn: f64,
    /// `watchdog.missed_warn`: a window's missed periods above this are a WARN \[‰\].
    pub missed_warn: f64,
    /// The largest change of the applied torque between two periods in the window \[N·m\].
    pub max_torque_step: f64,
}

impl PlantReport<'_> {
    /// The window's median latency \[µs\] when it exceeds `watchdog.latency_warn` while running.
    fn late_median_us(&self) -> Option<f64> {
        self.latency
            .median_us
            .filter(|&m| self.phase == Phase::Running && m > self.latency_warn * 1e6)
    }

    /// The window's missed periods \[‰\] when they exceed `watchdog.missed_warn` while running.
    fn missed_over(&self) -> Option<f64> {
        Some(self.latency.missed_per_mille())
            .filter(|&m| self.phase == Phase::Running && m > self.missed_warn)
    }

    /// Whether the window's answers came too late or too rarely for the control law (the limits
    /// measured offline: docs/RELIABILITY.md, "Delay and loss").
    pub fn loop_degraded(&self) -> bool {
        self.late_median_us().is_some() || self.missed_over().is_some()
    }
}

/// The plant's status: OK while running without rejected commands, ERROR in watchdog, WARN
/// otherwise (braked, commands rejected, a second publisher's commands ignored in the window, or
/// answers late or missed: the window's median latency over `watchdog.latency_warn`, its missed
/// periods over `watchdog.missed_warn`).
pub fn status(r: &PlantReport<'_>, hardware_id: String) -> DiagnosticStatus {
    let c = &r.counters;
    let level = match r.phase {
        Phase::Running
            if c.rejected_commands == 0
                && r.foreign_in_window == 0
                && r.other_type_publishers == 0
                && !r.loop_degraded() =>
        {
            DiagnosticStatus::OK
        }
        Phase::Watchdog => DiagnosticStatus::ERROR,
        _ => DiagnosticStatus::WARN,
    };
    let mut message = r.phase.as_str().to_string();
    if r.foreign_in_window > 0 {
        message += &format!(
            "; {} torque commands from a second publisher ignored (following the first)",
            r.foreign_in_window
        );
    }
    message += &other_type_note(r.other_type_publishers, "command topics");
    if let Some(m) = r.late_median_us() {
        message += &format!(
            "; answers late: median latency {:.1} ms > watchdog.latency_warn {:.1} ms",
            m * 1e-3,
            r.latency_warn * 1e3
        );
    }
    if let Some(m) = r.missed_over() {
        message += &format!(
            "; answers missed: {m:.0} ‰ of periods > watchdog.missed_warn {:.0} ‰",
            r.missed_warn
        );
    }
    let mut values = vec![
        KeyValue::new("phase", r.phase.as_str()),
        KeyValue::new("clock_mode", r.timing.as_str()),
        KeyValue::new("scenario_time_s", format!("{:.6}", r.t)),
        KeyValue::new("steps", c.steps),
        KeyValue::new("torque_commands", c.commands),
        KeyValue::new("rejected_torque_commands", c.rejected_commands),
        KeyValue::new("injected_wrenches", c.wrenches),
        KeyValue::new("rejected_wrenches", c.rejected_wrenches),
        KeyValue::new("watchdog_trips", c.watchdog_trips),
        KeyValue::new("ignored_commands_other_publisher", c.foreign_commands),
        KeyValue::new("other_type_publishers", r.other_type_publishers),
    ];
    values.extend(r.publishers.key_values());
    values.extend(latency_values(&r.latency));
    values.push(KeyValue::new(
        "max_torque_step_Nm",
        format!("{:.3}", r.max_torque_step),
    ));
    if r.timing == Timing::Lockstep {
        let rtt = r.lockstep.mean_round_trip();
        values.push(KeyValue::new(
            "mean_round_trip_us",
            format!("{:.1}", rtt * 1e6),
        ));
        values.push(KeyValue::new("stale_commands", r.lockstep.stale_commands()));
    } else {
        let w = r.window;
        values.push(KeyValue::new(
            "loop_rate_hz",
            format!("{:.1}", w.rate(r.now)),
        ));
        values.push(KeyValue::new(
            "mean_lateness_us",
            format!("{:.1}", w.mean_lateness() * 1e6),
        ));
        values.push(KeyValue::new(
            "max_lateness_us",
            format!("{:.1}", w.max_lateness() * 1e6),
        ));
    }
    DiagnosticStatus {
        level,
        name: format!("{PLANT_NODE}: simulation loop"),
        message,
        hardware_id,
        values,
    }
}

/// The latency keys: answers and missed periods of the window, and the quantiles of the time
/// from publishing a state to receiving the command that answers it ("-" without answers).
pub fn latency_values(l: &LatencySummary) -> [KeyValue; 8] {
    let us = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.1}"));
    [
        KeyValue::new("states_published", l.states),
        KeyValue::new("states_answered", l.answered),
        KeyValue::new("missed_periods", l.missed),
        KeyValue::new("missed_per_mille", format!("{:.2}", l.missed_per_mille())),
        KeyValue::new("latency_median_us", us(l.median_us)),
        KeyValue::new("latency_p99_us", us(l.p99_us)),
        KeyValue::new("latency_p999_us", us(l.p999_us)),
        KeyValue::new("latency_max_us", us(l.max_us)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value<'a>(s: &'a DiagnosticStatus, key: &str) -> &'a str {
        s.values
            .iter()
            .find(|kv| kv.key == key)
            .map(|kv| kv.value.as_str())
            .unwrap_or_else(|| panic!("no key {key} in {:?}", s.values))
    }

    fn report<'a>(
        timing: Timing,
        phase: Phase,
        w: &'a LoopWindow,
        ls: &'a Lockstep,
    ) -> PlantReport<'a> {
        PlantReport {
            timing,
            phase,
            t: 1.5,
            counters: Counters {
                steps: 1500,
                commands: 1500,
                ..Default::default()
            },
            publishers: PublisherHealth {
                failed: 2,
                rebuilds: 1,
            },
            window: w,
            lockstep: ls,
            latency: LatencySummary {
                answered: 1499,
                missed: 3,
                states: 1501,
                median_us: Some(151.0),
                p99_us: Some(420.0),
                p999_us: Some(990.0),
                max_us: Some(1234.5),
            },
            now: 11.0,
            foreign_in_window: 0,
            other_type_publishers: 0,
            latency_warn: 0.003,
            missed_warn: 100.0,
            max_torque_step: 1.25,
        }
    }

    #[test]
    fn realtime_status_reports_the_window() {
        let mut w = LoopWindow::starting(10.0);
        for late in [1e-5, 3e-5] {
            w.period(late);
        }
        let s = status(
            &report(Timing::Realtime, Phase::Running, &w, &Lockstep::default()),
            "/fjr_plant_node".into(),
        );
        assert_eq!(s.level, DiagnosticStatus::OK);
        assert_eq!(s.name, "fjr_plant_node: simulation loop");
        assert_eq!(value(&s, "clock_mode"), "realtime");
        assert_eq!(value(&s, "loop_rate_hz"), "2.0");
        assert_eq!(value(&s, "mean_lateness_us"), "20.0");
        assert_eq!(value(&s, "max_lateness_us"), "30.0");
        assert_eq!(value(&s, "failed_publishes"), "2");
        assert_eq!(value(&s, "scenario_time_s"), "1.500000");
        assert!(s.values.iter().all(|kv| kv.key != "mean_round_trip_us"));
        assert_eq!(value(&s, "missed_periods"), "3");
        assert_eq!(value(&s, "missed_per_mille"), "2.00");
        assert_eq!(value(&s, "latency_median_us"), "151.0");
        assert_eq!(value(&s, "latency_p999_us"), "990.0");
        assert_eq!(value(&s, "latency_max_us"), "1234.5");
        assert_eq!(value(&s, "max_torque_step_Nm"), "1.250");
    }

    /// Asserts that `r`'s status is a WARN whose message ends with `suffix`.
    fn assert_warns(r: &PlantReport<'_>, suffix: &str) {
        let s = status(r, String::new());
        assert_eq!(s.level, DiagnosticStatus::WARN, "{}", s.message);
        assert!(s.message.ends_with(suffix), "{}", s.message);
    }

    fn level_of(r: &PlantReport<'_>) -> u8 {
        status(r, String::new()).level
    }

    #[test]
    fn a_median_latency_over_the_warn_limit_is_a_warn_saying_so() {
        let (w, ls) = (LoopWindow::default(), Lockstep::default());
        let mut r = report(Timing::Realtime, Phase::Running, &w, &ls);
        r.latency.median_us = Some(3000.0);
        assert_eq!(level_of(&r), DiagnosticStatus::OK, "at the limit");
        r.latency.median_us = Some(4200.0);
        assert_warns(
            &r,
            "; answers late: median latency 4.2 ms > watchdog.latency_warn 3.0 ms",
        );
        // The limit is the parameter's; in watchdog the ERROR stands.
        r.latency_warn = 0.005;
        assert_eq!(level_of(&r), DiagnosticStatus::OK);
        r.latency_warn = 0.003;
        r.phase = Phase::Watchdog;
        assert_eq!(level_of(&r), DiagnosticStatus::ERROR);
    }

    #[test]
    fn missed_periods_over_the_warn_limit_are_a_warn_saying_so() {
        let (w, ls) = (LoopWindow::default(), Lockstep::default());
        let mut r = report(Timing::Realtime, Phase::Running, &w, &ls);
        r.latency.missed = 150; // of 1500 judged
        assert_eq!(level_of(&r), DiagnosticStatus::OK, "100 ‰: at the limit");
        r.latency.missed = 300;
        assert_warns(
            &r,
            "; answers missed: 200 ‰ of periods > watchdog.missed_warn 100 ‰",
        );
        r.latency.median_us = Some(5000.0);
        let s = status(&r, String::new());
        assert!(s.message.contains("answers late") && s.message.contains("answers missed"));
        r.missed_warn = 250.0;
        r.latency_warn = 0.01;
        assert_eq!(level_of(&r), DiagnosticStatus::OK);
    }

    #[test]
    fn latency_without_answers_is_a_dash() {
        let v = latency_values(&LatencySummary::default());
        assert_eq!(v[4].value, "-");
        assert_eq!(v[3].value, "0.00");
    }

    #[test]
    fn lockstep_status_reports_the_handshake() {
        let mut ls = Lockstep::default();
        ls.sent(7, 0.0);
        ls.answered(6, 0.0001);
        ls.answered(7, 0.0002);
        let w = LoopWindow::default();
        let s = status(
            &report(Timing::Lockstep, Phase::Running, &w, &ls),
            String::new(),
        );
        assert_eq!(value(&s, "mean_round_trip_us"), "200.0");
        assert_eq!(value(&s, "stale_commands"), "1");
        assert!(s.values.iter().all(|kv| kv.key != "loop_rate_hz"));
    }

    #[test]
    fn levels_follow_the_phase() {
        let (w, ls) = (LoopWindow::default(), Lockstep::default());
        let level = |p| status(&report(Timing::FollowingClock, p, &w, &ls), String::new()).level;
        assert_eq!(level(Phase::Watchdog), DiagnosticStatus::ERROR);
        assert_eq!(level(Phase::WaitingForController), DiagnosticStatus::WARN);
        let mut r = report(Timing::Realtime, Phase::Running, &w, &ls);
        r.counters.rejected_commands = 1;
        assert_eq!(status(&r, String::new()).level, DiagnosticStatus::WARN);
        // A second publisher's commands in the window: WARN, said in the message; the count stays.
        let mut r = report(Timing::Realtime, Phase::Running, &w, &ls);
        r.counters.foreign_commands = 40;
        assert_eq!(status(&r, String::new()).level, DiagnosticStatus::OK);
        r.foreign_in_window = 12;
        let s = status(&r, String::new());
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(
            s.message
                .contains("12 torque commands from a second publisher"),
            "{}",
            s.message
        );
        assert_eq!(value(&s, "ignored_commands_other_publisher"), "40");
        let mut r = report(Timing::Realtime, Phase::Running, &w, &ls);
        r.other_type_publishers = 1;
        let s = status(&r, String::new());
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(s
            .message
            .ends_with("; 1 publishers of another type on the command topics"));
        assert_eq!(value(&s, "other_type_publishers"), "1");
        assert_eq!(
            value(
                &status(
                    &report(Timing::FollowingClock, Phase::Running, &w, &ls),
                    String::new()
                ),
                "clock_mode"
            ),
            "following /clock"
        );
    }
}
