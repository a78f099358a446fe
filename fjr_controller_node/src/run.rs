//! The controller's answer loop, written once against a [`ControllerPort`]: over DDS
//! (`crate::node`) and in memory ([`crate::port::MemoryController`], where `tests` below run it).
//! [`ControllerLogic`] decides what to answer, [`crate::diagnostics`] what to report; this module
//! waits, translates and wires.

use crate::diagnostics::{self, ControllerReport, PublishTimes};
use crate::logic::{Answer, ControllerLogic, Part, Stamp};
use crate::port::{ControllerPort, StateMsg};
use fjr_core::config::ControllerSettings;
use fjr_core::controller::Measurement;
use fjr_core::decimation::Decimation;
use fjr_msgs::convert::{joint_state_pv, plant_measurement, wrench_force, BASE_FRAME};
use fjr_msgs::Time;
use fjr_ros::port::{BasePort, Cadence, Level, Wake};
use fjr_ros::resilient::PublisherHealth;
use fjr_ros::sentinel::DdsEnded;
use std::time::Duration;

/// What a finished run reports.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSummary {
    /// Counters.
    pub counters: crate::logic::Counters,
    /// Samples refused and writers replaced, over every publisher.
    pub publishers: PublisherHealth,
}

/// How often the loop does its housekeeping (parameter changes, stale states, diagnostics).
pub const HOUSEKEEPING: Duration = Duration::from_millis(10);

/// One validated input.
enum Input {
    Whole(Measurement),
    Part(Part),
}

/// The controller's answer loop over a port.
pub struct ControllerLoop<P: ControllerPort> {
    port: P,
    logic: ControllerLogic,
    last_stamp: Time,
    publish_times: PublishTimes,
    diag: Cadence,
    /// Which answers go to `fjr/controller/state` (`user_topics.rate`).
    users: Decimation,
}

impl<P: ControllerPort> ControllerLoop<P> {
    /// The loop of a controller with `settings` over `port`.
    pub fn new(port: P, settings: ControllerSettings) -> Self {
        Self {
            users: settings.shared.user_decimation(),
            port,
            logic: ControllerLogic::from_settings(settings),
            last_stamp: Time::ZERO,
            publish_times: PublishTimes::default(),
            diag: Cadence::new(),
        }
    }

    /// The port.
    pub fn port(&self) -> &P {
        &self.port
    }

    /// The port, mutably.
    pub fn port_mut(&mut self) -> &mut P {
        &mut self.port
    }

    /// The logic.
    pub fn logic(&self) -> &ControllerLogic {
        &self.logic
    }

    /// The loop ends, returning its port.
    pub fn into_port(self) -> P {
        self.port
    }

    /// Answers states until the node is asked to stop or the transport ends. A state is answered
    /// by the thread its arrival wakes; every [`HOUSEKEEPING`] the loop applies parameter changes,
    /// looks for a stale state stream and publishes `/diagnostics` when due.
    pub fn run(&mut self) -> Result<ControllerSummary, DdsEnded> {
        self.port.base_mut().enter_loop("answer loop");
        let dt = self.logic.settings().controller.dt;
        let mut next = self.port.base().now();
        loop {
            while self.port.wait(next) == Wake::Ready {
                self.drain();
            }
            if self.port.base().stopped() {
                break;
            }
            self.port.base().alive()?;
            // Woken later than a period after the deadline: this thread was off the CPU, and a
            // state that was waiting has been taken above; the rest of that time is not the
            // plant's silence (ControllerLogic::held_off: a paused machine stopped the plant too).
            let now = self.port.base().now();
            let late = now.saturating_sub(next).as_secs_f64();
            self.logic.held_off(late - dt, now.as_secs_f64());
            self.housekeeping(now.as_secs_f64());
            next = (next + HOUSEKEEPING).max(now);
        }
        Ok(ControllerSummary {
            counters: self.logic.counters(),
            publishers: self.port.health(),
        })
    }

    /// Takes every pending state input, answering each state it completes.
    fn drain(&mut self) {
        while let Some(msg) = self.port.take_state() {
            let topic = msg.topic();
            match translate(&msg) {
                Ok((stamp, input)) => {
                    let now = self.port.base().now().as_secs_f64();
                    self.feed(stamp, input, now);
                }
                Err(e) => {
                    self.logic.reject();
                    let n = self.logic.counters().rejected;
                    let what = format!("message on {topic}");
                    self.port.base().log_rejected(&what, &e, n);
                }
            }
        }
    }

    /// Parameter changes, stale states, diagnostics.
    fn housekeeping(&mut self, t: f64) {
        let logic = &mut self.logic;
        self.port
            .base_mut()
            .apply_param_changes(|p| logic.retune(p));
        let shared = &self.logic.settings().shared;
        self.users = self
            .users
            .retuned(shared.user_topics_rate, shared.control_rate);
        if self.logic.check_stale(t) {
            self.port.base().log(
                Level::Warn,
                format_args!(
                    "no state for {:.3} s: stopped commanding until states resume",
                    self.logic.settings().state_timeout
                ),
            );
        }
        self.port.repair();
        if self
            .diag
            .due(t, self.logic.settings().shared.diagnostics_period)
        {
            self.publish_diagnostics();
        }
    }

    fn feed(&mut self, stamp: Time, input: Input, t_received: f64) {
        let was_stale = self.logic.is_stale();
        let restarts = self.logic.counters().observer_restarts;
        let k = stamp.as_nanos() as Stamp;
        let answer = match input {
            Input::Whole(m) => self.logic.measurement(k, m, t_received),
            Input::Part(part) => self.logic.input(k, part, t_received),
        };
        let Some(a) = answer else {
            return;
        };
        if was_stale && !self.logic.is_stale() {
            let how = if self.logic.counters().observer_restarts > restarts {
                "observer restarted"
            } else {
                "observer kept: the stream went on with the next period"
            };
            self.port.base().log(
                Level::Info,
                format_args!("states resumed: commanding again ({how})"),
            );
        }
        self.answer(stamp, &a);
    }

    fn answer(&mut self, stamp: Time, a: &Answer) {
        let started = std::time::Instant::now();
        self.last_stamp = stamp;
        self.port.repair();
        self.port.publish_command(stamp, &a.output.tau);
        if !a.repeated {
            let state = self.users.take(stamp.as_nanos());
            self.port.publish_answer(stamp, a, state);
            if let Some(mode) = a.mode_changed {
                self.port.base().log(
                    Level::Info,
                    format_args!(
                        "mode -> {} (ω = {:.3}, t = {:.3} s)",
                        mode.as_str(),
                        a.output.terms.omega,
                        stamp.as_secs_f64()
                    ),
                );
            }
        }
        self.publish_times.add(started.elapsed().as_secs_f64());
    }

    fn publish_diagnostics(&mut self) {
        let report = ControllerReport {
            law: self.logic.controller().config().law.as_str(),
            mode: self.logic.mode(),
            omega: self.logic.controller().state().omega,
            stale: self.logic.is_stale(),
            counters: self.logic.counters(),
            publishers: self.port.health(),
            publish_times: &self.publish_times,
            other_type_publishers: self.port.base().other_type_publishers(),
        };
        let status = diagnostics::status(&report, self.port.base().name().to_string());
        self.publish_times.new_window();
        // On simulated time, stamp with it (the time of the last state answered), as every topic.
        let sim_time = self
            .logic
            .settings()
            .shared
            .sim_time()
            .then_some(self.last_stamp);
        self.port.base_mut().publish_diagnostics(sim_time, status);
    }
}

/// A received state input, validated: its stamp and what it carries.
fn translate(msg: &StateMsg) -> Result<(Time, Input), String> {
    match msg {
        StateMsg::Dynamic(r) => {
            r.accept(|m| plant_measurement(m).map(|x| (m.header.stamp, Input::Whole(x))))
        }
        StateMsg::Joint(r) => r.accept(|m| {
            joint_state_pv(m).map(|(q, dq)| (m.header.stamp, Input::Part(Part::Link(q, dq))))
        }),
        StateMsg::Motor(r) => r.accept(|m| {
            joint_state_pv(m).map(|(th, dth)| (m.header.stamp, Input::Part(Part::Motor(th, dth))))
        }),
        StateMsg::Wrench(r) => r.accept(|m| {
            wrench_force(m, BASE_FRAME).map(|f| (m.header.stamp, Input::Part(Part::Wrench(f))))
        }),
    }
}

#[cfg(test)]
mod tests;
