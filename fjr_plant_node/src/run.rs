//! The plant's loop in each clock mode, written once against a [`PlantPort`]: over DDS
//! (`crate::node`) and in memory ([`crate::port::MemoryPlant`], where `tests` below run it).
//! [`crate::schedule`] decides when to step, [`PlantLogic`] what to apply,
//! [`crate::diagnostics`] what to report; this module waits, translates and wires.

use crate::diagnostics::{self, LoopWindow, PlantReport, Timing};
use crate::latency::{AnswerTracker, LatencySummary};
use crate::logic::{CommandOutcome, Phase, PlantLogic, Publisher, Settings};
use crate::port::PlantPort;
use crate::schedule::{
    periods_left, ClockAdvance, ClockSteps, Deadlines, Lockstep, Silence, FINAL_ANSWER_TIMEOUT,
    LOCKSTEP_RESEND,
};
use fjr_core::config::{ClockMode, PlantRuntime, PlantSettings, SharedSettings};
use fjr_core::decimation::Decimation;
use fjr_core::nalgebra::Vector2;
use fjr_core::params::ParamError;
use fjr_msgs::convert::{joint_state_effort, wrench_force, PlantState, BASE_FRAME};
use fjr_msgs::{JointState, Time};
use fjr_ros::port::{BasePort, Cadence, Level, Received, Wake};
use fjr_ros::resilient::PublisherHealth;
use fjr_ros::sentinel::DdsEnded;
use std::time::Duration;

/// What a finished run reports.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantSummary {
    /// Scenario time reached \[s\].
    pub t: f64,
    /// Counters.
    pub counters: crate::logic::Counters,
    /// Phase at the end.
    pub phase: Phase,
    /// Samples refused and writers replaced, over every publisher.
    pub publishers: PublisherHealth,
    /// State-to-command latency and missed periods over the run.
    pub latency: LatencySummary,
}

/// How the plant keeps time, from its settings: in lockstep it is the clock; with use_sim_time
/// (realtime mode) it follows an external `/clock` (Gazebo, `ros2 bag play --clock`, a script).
pub fn timing(shared: &SharedSettings) -> Timing {
    match (shared.clock_mode, shared.use_sim_time) {
        (ClockMode::Lockstep, _) => Timing::Lockstep,
        (ClockMode::Realtime, true) => Timing::FollowingClock,
        (ClockMode::Realtime, false) => Timing::Realtime,
    }
}

/// The plant's loop over a port.
pub struct PlantLoop<P: PlantPort> {
    port: P,
    logic: PlantLogic,
    timing: Timing,
    diag_period: f64,
    diag: Cadence,
    foreign_reported: u64,
    window: LoopWindow,
    lockstep: Lockstep,
    answers: AnswerTracker,
    last_phase: Phase,
    /// Which states go to the users' topics (`user_topics.rate`).
    users: Decimation,
}

impl<P: PlantPort> PlantLoop<P> {
    /// The loop of a plant with `settings` over `port`.
    pub fn new(port: P, settings: PlantSettings) -> Self {
        let timing = timing(&settings.shared);
        let diag_period = settings.shared.diagnostics_period;
        let users = settings.shared.user_decimation();
        let logic = PlantLogic::from_settings(settings);
        Self {
            port,
            timing,
            diag_period,
            diag: Cadence::new(),
            foreign_reported: 0,
            window: LoopWindow::default(),
            lockstep: Lockstep::default(),
            answers: AnswerTracker::default(),
            last_phase: logic.phase(),
            logic,
            users,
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
    pub fn logic(&self) -> &PlantLogic {
        &self.logic
    }

    /// The loop ends, returning its port.
    pub fn into_port(self) -> P {
        self.port
    }

    /// Runs the loop of the plant's clock mode until the node is asked to stop, the transport
    /// ends, or scenario time reaches `max_time`.
    pub fn run(&mut self, max_time: Option<f64>) -> Result<PlantSummary, DdsEnded> {
        match self.timing {
            Timing::Realtime => self.run_realtime(max_time),
            Timing::Lockstep => self.run_lockstep(max_time),
            Timing::FollowingClock => self.run_following_clock(max_time),
        }
    }

    fn log(&self, level: Level, msg: std::fmt::Arguments<'_>) {
        self.port.base().log(level, msg)
    }

    /// Time since the loop started \[s\] (the logic's `now`).
    fn wall(&self) -> f64 {
        self.port.base().now().as_secs_f64()
    }

    /// The same \[ns\] (the latency clock).
    fn wall_ns(&self) -> u64 {
        self.port.base().now().as_nanos() as u64
    }

    /// Realtime: a fixed-rate loop on deadlines every `dt` from the start, with a zero-order hold
    /// of the latest command. Commands are taken (and timed) as they arrive.
    fn run_realtime(&mut self, max_time: Option<f64>) -> Result<PlantSummary, DdsEnded> {
        self.port.base_mut().enter_loop("realtime loop");
        let dt = self.logic.dt();
        let mut deadlines = Deadlines::new(Duration::from_secs_f64(dt));
        let mut due = deadlines.advance();
        self.port.base_mut().arm(due);
        self.publish_state(self.stamp(), 0.0, &Vector2::zeros());
        while !self.port.base().stopped() && max_time.map_or(true, |m| self.logic.t() < m) {
            while self.port.wait(due) == Wake::Ready {
                let now = self.wall();
                self.take_commands(now);
            }
            let woke = self.port.base().now();
            let late = deadlines.woke(woke);
            self.window.period(late);
            let now = woke.as_secs_f64();
            // An answer that came while this thread was off the CPU is taken before the watchdog
            // looks; if none came, the time off the CPU beyond a period is not the controller's
            // silence (PlantLogic::held_off: a paused machine stopped the controller too).
            self.take_commands(now);
            self.logic.held_off(late - dt, now);
            let tau = self.step(now);
            // The next deadline is set before the state goes out (see ReadyWait::arm).
            due = deadlines.advance();
            self.port.base_mut().arm(due);
            self.publish_state(self.stamp(), now, &tau);
            self.logic.state_offered(now);
            self.maybe_diagnostics(now);
            self.port.base().alive()?;
        }
        Ok(self.summary())
    }

    /// Lockstep: publish state k, step when the command stamped k arrives, publish k again every
    /// [`LOCKSTEP_RESEND`] while it does not. Time stands still meanwhile.
    fn run_lockstep(&mut self, max_time: Option<f64>) -> Result<PlantSummary, DdsEnded> {
        let mut tau = Vector2::zeros();
        while max_time.map_or(true, |m| self.logic.t() < m - 0.5 * self.logic.dt()) {
            let stamp = self.stamp();
            self.lockstep.sent(stamp.as_nanos(), self.wall());
            self.publish_state(stamp, self.logic.t(), &tau);
            if !self.await_answer(stamp, &tau, None) {
                self.port.base().alive()?;
                return Ok(self.summary()); // stopped
            }
            tau = self.logic.step(self.logic.t()).tau;
            self.report_phase();
        }
        // Publish the final state so every step has its state on the wire, and wait (bounded) for
        // its answer: only that proves the state left this process before the writers go (on a
        // loaded machine a sample still queued at exit is lost). The answer is not applied.
        let stamp = self.stamp();
        self.lockstep.sent(stamp.as_nanos(), self.wall());
        self.publish_state(stamp, self.logic.t(), &tau);
        let answered = self.await_answer(stamp, &tau, Some(FINAL_ANSWER_TIMEOUT));
        if !answered && !self.port.base().stopped() {
            self.log(
                Level::Warn,
                format_args!(
                    "the final state (t = {:.3} s) went unanswered",
                    self.logic.t()
                ),
            );
        }
        self.publish_diagnostics(self.wall());
        Ok(self.summary())
    }

    /// Waits for the command answering state `stamp` (applying it), republishing the state every
    /// [`LOCKSTEP_RESEND`]. True when it came; false when stopped. With a `deadline` (the final
    /// state of a run), the answer is only awaited, not applied, and false also means it timed out.
    fn await_answer(
        &mut self,
        stamp: Time,
        tau: &Vector2<f64>,
        deadline: Option<Duration>,
    ) -> bool {
        let apply = deadline.is_none();
        let until = deadline.map(|d| self.port.base().now() + d);
        let mut resend = self.port.base().now() + LOCKSTEP_RESEND;
        while !self.port.base().stopped() && self.port.base().alive().is_ok() {
            self.maybe_diagnostics(self.wall());
            match self.port.wait(until.map_or(resend, |u| u.min(resend))) {
                Wake::Ready => {
                    while let Some(r) = self.port.take_command() {
                        if self.lockstep_command(&r, apply) {
                            return true;
                        }
                    }
                }
                Wake::Due if until.is_some_and(|u| self.port.base().now() >= u) => return false,
                Wake::Due if apply && self.drain_inputs(self.logic.t()) == Some(stamp) => {
                    // The answer was waiting in the queue after all (drain_inputs applied it).
                    self.lockstep.answered_from_queue();
                    return true;
                }
                Wake::Due => {
                    self.publish_state(stamp, self.logic.t(), tau);
                    let now = self.port.base().now();
                    resend = now + LOCKSTEP_RESEND;
                    let silence = self.lockstep.silent(now.as_secs_f64(), &self.logic);
                    if let Silence::ResendAndWarn(s) = silence {
                        // Silent for a watchdog timeout of wall time: another publisher may take over.
                        self.logic.forget_publisher();
                        if apply {
                            self.log(
                                Level::Warn,
                                format_args!(
                                    "no torque command for {s:.2} s: time stopped, waiting"
                                ),
                            );
                        }
                    }
                }
            }
        }
        false
    }

    /// One command received while a lockstep state awaits its answer: true when it is the answer
    /// (applied when `apply`, with every other pending input first).
    fn lockstep_command(&mut self, r: &Received<JointState>, apply: bool) -> bool {
        let now = self.wall();
        let got = r.accept(|m| joint_state_effort(m).map(|t| (t, m.header.stamp)));
        match got {
            Ok((t, _)) if self.logic.is_foreign(r.publisher) => {
                // A second publisher's answer is no answer (keep the first): counted, then
                // handled as silence (resend; after a watchdog timeout, forget the first).
                self.command_from(t, self.logic.t(), r.publisher);
                false
            }
            Ok((t, s)) => {
                self.answers.answered(s.as_nanos(), self.wall_ns());
                if !self.lockstep.answered(s.as_nanos(), now) {
                    return false; // an older state's answer: counted as stale
                }
                if apply {
                    self.drain_inputs(self.logic.t());
                    self.command_from(t, self.logic.t(), r.publisher);
                }
                true
            }
            Err(e) => {
                self.reject_command(&e);
                false
            }
        }
    }

    /// use_sim_time in realtime mode: one control period per `dt` of the external /clock (several
    /// if the clock jumps, none while it stands still); stamps are the /clock time.
    fn run_following_clock(&mut self, max_time: Option<f64>) -> Result<PlantSummary, DdsEnded> {
        let mut steps = ClockSteps::new(self.logic.dt());
        self.log(Level::Info, format_args!("use_sim_time: following /clock"));
        while !self.port.base().stopped() && max_time.map_or(true, |m| self.logic.t() < m) {
            let until = self.port.base().now() + Duration::from_millis(100);
            if self.port.wait(until) == Wake::Ready {
                // Commands are taken as they arrive (timed then), applied from the clock's time.
                let now = self.port.clock().map_or(0.0, |t| t.as_secs_f64());
                self.take_commands(now);
                while let Some(t) = self.port.take_clock() {
                    self.on_clock(&mut steps, t, max_time);
                }
            }
            self.maybe_diagnostics(self.wall());
            self.port.base().alive()?;
        }
        Ok(self.summary())
    }

    /// The followed /clock reads `t`.
    fn on_clock(&mut self, steps: &mut ClockSteps, t: Time, max_time: Option<f64>) {
        let dt = self.logic.dt();
        let limit = max_time.map(|m| periods_left(self.logic.t(), m, dt));
        match steps.on_clock(t.as_nanos(), limit) {
            ClockAdvance::JumpedBack { from, to } => self.log(
                Level::Warn,
                format_args!(
                    "/clock jumped back from {:.3} s to {:.3} s; following it",
                    from as f64 * 1e-9,
                    to as f64 * 1e-9
                ),
            ),
            ClockAdvance::Steps(n) => {
                let now = t.as_secs_f64();
                let mut tau = Vector2::zeros();
                for _ in 0..n {
                    tau = self.step(now);
                }
                if n > 0 {
                    self.publish_state(self.stamp(), now, &tau);
                    self.logic.state_offered(now);
                }
            }
        }
    }

    /// The stamp of state k: the followed /clock, k·dt on simulated time, else the wall clock.
    fn stamp(&self) -> Time {
        match (self.timing, self.port.clock()) {
            (_, Some(c)) => c,
            (Timing::Realtime, None) => self.port.base().wall_stamp(),
            _ => Time::from_nanos((self.logic.k() as f64 * self.logic.dt() * 1e9).round() as u64),
        }
    }

    /// Publishes state k (see [`PlantPort::publish_state`]); the latency clock starts as the
    /// sample is handed to the transport.
    fn publish_state(&mut self, stamp: Time, now: f64, tau: &Vector2<f64>) {
        self.port.repair();
        let x = *self.logic.plant().state();
        let state = PlantState {
            q: x.q,
            dq: x.dq,
            spring: self.logic.plant().spring_torque(),
            theta: x.theta,
            dtheta: x.dtheta,
            tau: *tau,
            f_e: self.logic.measured_force(now),
        };
        self.answers.publishing(stamp.as_nanos(), self.wall_ns());
        let in_order = self.timing != Timing::Realtime;
        let users = self.users.take(stamp.as_nanos());
        if let Some(n) = self.port.publish_state(stamp, &state, in_order, users) {
            self.log(
                Level::Warn,
                format_args!(
                    "the users' topics fell behind: {n} state(s) not published on joint_states, \
                     motor_states, fjr/wrench"
                ),
            );
        }
    }

    /// Takes every pending input; returns the stamp of the newest accepted command.
    fn drain_inputs(&mut self, now: f64) -> Option<Time> {
        let logic = &mut self.logic;
        let diag_period = &mut self.diag_period;
        let users = &mut self.users;
        self.port.base_mut().apply_param_changes(|p| {
            let r = PlantRuntime::from_params(p)?;
            let shared = SharedSettings::from_params(p)?;
            logic.set_settings(Settings::from_runtime(&r));
            *diag_period = shared.diagnostics_period;
            *users = users.retuned(shared.user_topics_rate, shared.control_rate);
            Ok::<(), ParamError>(())
        });
        let newest = self.take_commands(now);
        while let Some(r) = self.port.take_wrench() {
            match r.accept(|m| wrench_force(m, BASE_FRAME)) {
                Ok(f) => self.logic.inject_wrench(f, now),
                Err(e) => {
                    self.logic.reject_wrench();
                    let n = self.logic.counters().rejected_wrenches;
                    self.port.base().log_rejected("injected wrench", &e, n);
                }
            }
        }
        newest
    }

    /// Takes every pending torque command (applied from `now`, their arrival timed now); returns
    /// the stamp of the newest accepted one.
    fn take_commands(&mut self, now: f64) -> Option<Time> {
        let mut newest = None;
        while let Some(r) = self.port.take_command() {
            newest = self.command(&r, now).or(newest);
        }
        newest
    }

    /// One received torque command: timed, then applied from `now`, or rejected and counted.
    /// Commands of a publisher other than the one the plant follows are ignored and counted
    /// ([`PlantLogic::command_from`]: keep the first).
    fn command(&mut self, r: &Received<JointState>, now: f64) -> Option<Time> {
        match r.accept(|m| joint_state_effort(m).map(|tau| (tau, m.header.stamp))) {
            Ok((tau, stamp)) => self.command_from(tau, now, r.publisher).then(|| {
                self.answers.answered(stamp.as_nanos(), self.wall_ns());
                stamp
            }),
            Err(e) => {
                self.reject_command(&e);
                None
            }
        }
    }

    /// A valid command of `publisher`: true when applied; false when ignored (logged for each new
    /// publisher, then every 1000th).
    fn command_from(&mut self, tau: Vector2<f64>, now: f64, publisher: Publisher) -> bool {
        match self.logic.command_from(tau, now, publisher) {
            CommandOutcome::Applied => true,
            CommandOutcome::Ignored { new_publisher } => {
                let n = self.logic.counters().foreign_commands;
                if new_publisher || n % 1000 == 0 {
                    self.log(
                        Level::Warn,
                        format_args!(
                            "torque commands from a second publisher ({publisher:024x}) on the \
                             command topic: ignored, following the first (#{n} ignored); is a \
                             second controller running?"
                        ),
                    );
                }
                false
            }
        }
    }

    fn reject_command(&mut self, e: &dyn std::fmt::Display) {
        self.logic.reject_command();
        let n = self.logic.counters().rejected_commands;
        self.port.base().log_rejected("torque command", e, n);
    }

    /// One period: inputs, the step, the phase report. Returns the torque applied.
    fn step(&mut self, now: f64) -> Vector2<f64> {
        self.drain_inputs(now);
        let tau = self.logic.step(now).tau;
        self.report_phase();
        tau
    }

    fn report_phase(&mut self) {
        let p = self.logic.phase();
        if p != self.last_phase {
            match p {
                Phase::Watchdog => self.log(Level::Warn, format_args!("{}", p.as_str())),
                _ => self.log(
                    Level::Info,
                    format_args!("{} (t = {:.3} s)", p.as_str(), self.logic.t()),
                ),
            }
            self.last_phase = p;
        }
    }

    fn summary(&mut self) -> PlantSummary {
        // Every state handed to the users' topics is published before the summary is taken.
        self.port.finish();
        PlantSummary {
            t: self.logic.t(),
            counters: self.logic.counters(),
            phase: self.logic.phase(),
            publishers: self.port.health(),
            latency: self.answers.run(),
        }
    }

    fn maybe_diagnostics(&mut self, now: f64) {
        if self.diag.due(now, self.diag_period) {
            self.publish_diagnostics(now);
        }
    }

    fn publish_diagnostics(&mut self, now: f64) {
        let report = PlantReport {
            timing: self.timing,
            phase: self.logic.phase(),
            t: self.logic.t(),
            counters: self.logic.counters(),
            publishers: self.port.health(),
            window: &self.window,
            lockstep: &self.lockstep,
            latency: self.answers.take_window(),
            now,
            foreign_in_window: self.logic.counters().foreign_commands - self.foreign_reported,
            other_type_publishers: self.port.base().other_type_publishers(),
            latency_warn: self.logic.settings().latency_warn,
            missed_warn: self.logic.settings().missed_warn,
            max_torque_step: self.logic.take_max_torque_step(),
        };
        self.foreign_reported = self.logic.counters().foreign_commands;
        let status = diagnostics::status(&report, self.port.base().name().to_string());
        let sim_time = (self.timing != Timing::Realtime).then(|| self.stamp());
        self.port.base_mut().publish_diagnostics(sim_time, status);
        self.window = LoopWindow::starting(now);
    }
}

#[cfg(test)]
mod tests;
