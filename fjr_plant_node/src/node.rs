//! The DDS shell of the plant node: its topics and the translation between messages and
//! [`PlantLogic`] (what to apply) and [`crate::diagnostics`] (what to report); the loop of each
//! clock mode, with [`crate::schedule`] deciding when to step, is in `node/loops.rs`.

use crate::diagnostics::{self, LoopWindow, PlantReport, Timing};
use crate::latency::{AnswerTracker, LatencySummary};
use crate::logic::{CommandOutcome, Phase, PlantLogic, Publisher, Settings};
use crate::schedule::Lockstep;
use anyhow::Result;
use fjr_core::config::{
    plant_config, ClockMode, PlantRuntime, PlantSettings, SharedSettings, CONTROLLER_PARAMS,
    PLANT_NODE, PLANT_PARAMS,
};
use fjr_core::nalgebra::Vector2;
use fjr_core::params::ParamSet;
use fjr_msgs::convert::{
    dynamic_joint_state, joint_state_effort, wrench_force, PlantState, BASE_FRAME,
};
use fjr_msgs::{DynamicJointState, JointState, Time, WrenchStamped};
use fjr_ros::catalogue;
use fjr_ros::logging::log_rejected;
use fjr_ros::names::NodeIdentity;
use fjr_ros::realtime::Realtime;
use fjr_ros::resilient::{PublisherHealth, ResilientPublisher};
use fjr_ros::sentinel::{DdsEnded, Sentinel};
use fjr_ros::shell::{NodeDecl, NodeShell};
use fjr_ros::sim_clock::{ClockFollower, ClockPublisher};
use fjr_ros::topics::{accept, publisher_of, take_all};
use fjr_ros::wait::on_own_thread;
use ros2_client::{Context, MessageInfo, ReadResult, Subscription};
use std::time::Instant;
use tokio::sync::watch;

mod loops;
mod users;

use users::{UserOutputs, UserTopics};

/// The plant node's declaration: name, parameters, cross-parameter check.
pub const DECL: NodeDecl = NodeDecl {
    name: PLANT_NODE,
    params: PLANT_PARAMS,
    others: &[CONTROLLER_PARAMS],
    check: |p| plant_config(p).map(|_| ()),
};

/// What a finished run reports.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantSummary {
    /// Scenario time reached \[s\].
    pub t: f64,
    /// Counters.
    pub counters: crate::logic::Counters,
    /// Phase at the end.
    pub phase: Phase,
    /// Samples refused and writers replaced, over every publisher (see [`ResilientPublisher`]).
    pub publishers: PublisherHealth,
    /// State-to-command latency and missed periods over the run.
    pub latency: LatencySummary,
}

/// The topic the plant's loop publishes itself (the users' topics are in [`UserTopics`]).
struct Outputs {
    dynamic: ResilientPublisher<DynamicJointState>,
}

fjr_ros::repair_fields!(Outputs { dynamic });

/// The plant node. Its endpoints are declared before the shell, which holds the DDS node: fields
/// drop in order, and endpoints must go first.
pub struct PlantNode {
    out: Outputs,
    clock_follower: Option<ClockFollower>,
    torque_sub: Subscription<JointState>,
    wrench_sub: Subscription<WrenchStamped>,
    /// The users' topics, published by a thread of their own.
    users: UserTopics,
    shell: NodeShell,
    logic: PlantLogic,
    timing: Timing,
    diag_period: f64,
    next_diag: f64,
    foreign_reported: u64,
    sentinel: Option<Sentinel>,
    window: LoopWindow,
    lockstep: Lockstep,
    answers: AnswerTracker,
    last_phase: Phase,
    started: Instant,
}

impl PlantNode {
    /// Creates the node, its topics and its parameter services.
    pub fn new(ctx: &Context, id: NodeIdentity, params: ParamSet) -> Result<Self> {
        let settings = PlantSettings::from_params(&params)?;
        // In lockstep the plant is the clock; with use_sim_time (realtime mode) it follows an
        // external /clock (Gazebo, `ros2 bag play --clock`, an rclpy script) instead of the wall.
        let timing = match (settings.shared.clock_mode, settings.shared.use_sim_time) {
            (ClockMode::Lockstep, _) => Timing::Lockstep,
            (ClockMode::Realtime, true) => Timing::FollowingClock,
            (ClockMode::Realtime, false) => Timing::Realtime,
        };
        let diag_period = settings.shared.diagnostics_period;
        let logic = PlantLogic::from_settings(settings);
        let mut shell = NodeShell::new(ctx, &DECL, id, params)?;
        let out = Outputs {
            dynamic: shell.publisher(&catalogue::DYNAMIC_JOINT_STATES)?,
        };
        let realtime = Realtime::new(
            logic.shared().realtime_priority,
            logic.shared().realtime_cpu,
        );
        let users = UserTopics::start(
            UserOutputs {
                joint: shell.publisher(&catalogue::JOINT_STATES)?,
                motor: shell.publisher(&catalogue::MOTOR_STATES)?,
                wrench: shell.publisher(&catalogue::WRENCH)?,
                clock: match timing {
                    Timing::Lockstep => {
                        let (node, id) = shell.endpoints();
                        Some(ClockPublisher::new(node, id)?)
                    }
                    _ => None,
                },
            },
            realtime,
        )?;
        let clock_follower = match timing {
            Timing::FollowingClock => {
                let (node, id) = shell.endpoints();
                Some(ClockFollower::new(node, id)?)
            }
            _ => None,
        };
        let sentinel = start_sentinel(ctx, &shell)?;
        Ok(Self {
            out,
            clock_follower,
            sentinel,
            torque_sub: shell.subscription(&catalogue::TORQUE_CMD)?,
            wrench_sub: shell.subscription(&catalogue::WRENCH_CMD)?,
            shell,
            last_phase: logic.phase(),
            logic,
            timing,
            diag_period,
            next_diag: 0.0,
            foreign_reported: 0,
            window: LoopWindow::default(),
            lockstep: Lockstep::default(),
            answers: AnswerTracker::default(),
            users,
            started: Instant::now(),
        })
    }

    /// Runs until `stop` turns true or the scenario time reaches `max_time`.
    pub async fn run(
        mut self,
        mut stop: watch::Receiver<bool>,
        max_time: Option<f64>,
    ) -> Result<PlantSummary> {
        self.shell.start();
        self.started = Instant::now();
        self.shell.log().info(format_args!(
            "{} mode at {} Hz; motors braked until the first command on {}",
            self.logic.shared().clock_mode.as_str(),
            1.0 / self.logic.dt(),
            self.shell
                .id()
                .resolve(catalogue::TORQUE_CMD.name)
                .unwrap_or_default()
        ));
        let summary = match self.timing {
            Timing::Lockstep => self.run_lockstep(&mut stop, max_time).await,
            Timing::FollowingClock => self.run_following_clock(&mut stop, max_time).await,
            Timing::Realtime => {
                // A thread of its own: sleeping to a deadline must not wait for the runtime.
                let (r, node) = on_own_thread("fjr-plant-loop", self, move |me: &mut Self| {
                    me.run_realtime(&stop, max_time)
                })
                .await?;
                self = node;
                r
            }
        };
        self.shell.stop_services().await;
        summary
    }

    /// The stamp of state k: the followed /clock, k·dt on simulated time, else the wall clock.
    fn stamp(&self) -> Time {
        match (
            self.timing,
            self.clock_follower.as_ref().and_then(ClockFollower::latest),
        ) {
            (_, Some(c)) => c,
            (Timing::Realtime, None) => Time::now(),
            _ => Time::from_nanos((self.logic.k() as f64 * self.logic.dt() * 1e9).round() as u64),
        }
    }

    /// Publishes state k: the controller's sample (`dynamic_joint_states`) from this thread, the
    /// users' topics through [`UserTopics`]' thread.
    ///
    /// On a CPU shared by both nodes' loops and DDS threads, whatever this thread publishes after
    /// the controller's sample runs while the answer is under way, and the plant's taking of the
    /// answer waits for it: so the loop publishes the controller's sample alone and hands the
    /// state to a thread of normal priority for `joint_states`, `motor_states`, `fjr/wrench` (and
    /// `/clock`), published at once where a CPU is free (the same stamps and values).
    fn publish_state(&mut self, stamp: Time, now: f64, tau: &Vector2<f64>) {
        self.shell.repair(&mut self.out);
        let (node, _) = self.shell.endpoints();
        self.users.repair(node);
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
        // The latency clock starts as the sample is handed to DDS.
        let sample = dynamic_joint_state(stamp, &state);
        self.answers.publishing(stamp.as_nanos(), self.wall_ns());
        self.out.dynamic.publish(sample);
        let wait = self.timing != Timing::Realtime;
        if let Some(n) = self.users.send(stamp, state, wait) {
            self.shell.log().warn(format_args!(
                "the users' topics fell behind: {n} state(s) not published on joint_states, \
                 motor_states, fjr/wrench"
            ));
        }
    }

    /// Takes every pending input; returns the stamp of the newest accepted command.
    fn drain_inputs(&mut self, now: f64) -> Option<Time> {
        if let Some(p) = self.shell.param_changes() {
            match (
                PlantRuntime::from_params(&p),
                SharedSettings::from_params(&p),
            ) {
                (Ok(r), Ok(shared)) => {
                    self.logic.set_settings(Settings::from_runtime(&r));
                    self.diag_period = shared.diagnostics_period;
                }
                (Err(e), _) | (_, Err(e)) => self
                    .shell
                    .log()
                    .error(format_args!("parameters accepted but not applied: {e}")),
            }
        }
        let newest = self.take_commands(now);
        let logic = &mut self.logic;
        take_all(
            &self.wrench_sub,
            |m| wrench_force(m, BASE_FRAME),
            |r| match r {
                Ok(f) => logic.inject_wrench(f, now),
                Err(e) => {
                    logic.reject_wrench();
                    log_rejected("injected wrench", &e, logic.counters().rejected_wrenches);
                }
            },
        );
        newest
    }

    /// Takes every pending torque command (applied from `now`, their arrival timed now); returns
    /// the stamp of the newest accepted one.
    fn take_commands(&mut self, now: f64) -> Option<Time> {
        let mut newest = None;
        loop {
            let sample = match self.torque_sub.take() {
                Ok(Some(s)) => Ok(s),
                Ok(None) => break,
                Err(e) => Err(e),
            };
            newest = self.command(sample, now).or(newest);
        }
        newest
    }

    /// One received torque command: timed, then applied from `now`, or rejected and counted.
    /// Commands of a publisher other than the one the plant follows are ignored and counted
    /// ([`PlantLogic::command_from`]: keep the first).
    fn command(&mut self, sample: ReadResult<(JointState, MessageInfo)>, now: f64) -> Option<Time> {
        let publisher = sample.as_ref().map_or(0, |(_, info)| publisher_of(info));
        match accept(sample, |m| {
            joint_state_effort(m).map(|tau| (tau, m.header.stamp))
        }) {
            Ok((tau, stamp)) => self.command_from(tau, now, publisher).then(|| {
                self.answers.answered(stamp.as_nanos(), self.wall_ns());
                stamp
            }),
            Err(e) => {
                reject_command(&mut self.logic, &e);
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
                    self.shell.log().warn(format_args!(
                        "torque commands from a second publisher ({publisher:024x}) on the command \
                         topic: ignored, following the first (#{n} ignored); is a second \
                         controller running?"
                    ));
                }
                false
            }
        }
    }

    /// One period: inputs, the step, the phase report. Returns the torque applied.
    fn step(&mut self, now: f64) -> Vector2<f64> {
        self.drain_inputs(now);
        let tau = self.logic.step(now).tau;
        self.report_phase();
        tau
    }

    /// Wall time since the run started \[s\].
    fn wall(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// Wall time since the run started \[ns\] (the latency clock).
    fn wall_ns(&self) -> u64 {
        self.started.elapsed().as_nanos() as u64
    }

    fn report_phase(&mut self) {
        let p = self.logic.phase();
        if p != self.last_phase {
            match p {
                Phase::Watchdog => self.shell.log().warn(format_args!("{}", p.as_str())),
                _ => self.shell.log().info(format_args!(
                    "{} (t = {:.3} s)",
                    p.as_str(),
                    self.logic.t()
                )),
            }
            self.last_phase = p;
        }
    }

    fn summary(&mut self) -> PlantSummary {
        // Every state handed to the users' thread is published before the summary is taken.
        self.users.finish();
        PlantSummary {
            t: self.logic.t(),
            counters: self.logic.counters(),
            phase: self.logic.phase(),
            publishers: self.shell.health(&self.out) + self.users.health(),
            latency: self.answers.run(),
        }
    }

    /// Ok while the node's DDS threads live; the error to stop with once one has ended
    /// ([`Sentinel::dds_alive`]).
    fn dds_alive(&self) -> Result<(), DdsEnded> {
        self.sentinel.as_ref().map_or(Ok(()), Sentinel::dds_alive)
    }

    fn maybe_diagnostics(&mut self, now: f64) {
        if now >= self.next_diag {
            self.publish_diagnostics(now);
            self.next_diag = now + self.diag_period;
        }
    }

    fn publish_diagnostics(&mut self, now: f64) {
        let report = PlantReport {
            timing: self.timing,
            phase: self.logic.phase(),
            t: self.logic.t(),
            counters: self.logic.counters(),
            publishers: self.shell.health(&self.out) + self.users.health(),
            window: &self.window,
            lockstep: &self.lockstep,
            latency: self.answers.take_window(),
            now,
            foreign_in_window: self.logic.counters().foreign_commands - self.foreign_reported,
            other_type_publishers: self.sentinel.as_ref().map_or(0, Sentinel::present),
            latency_warn: self.logic.settings().latency_warn,
            missed_warn: self.logic.settings().missed_warn,
            max_torque_step: self.logic.take_max_torque_step(),
        };
        self.foreign_reported = self.logic.counters().foreign_commands;
        let status = diagnostics::status(&report, self.shell.log().name().to_string());
        let sim_time = (self.timing != Timing::Realtime).then(|| self.stamp());
        self.shell.publish_diagnostics(sim_time, status);
        self.window = LoopWindow::starting(now);
    }
}

/// Watches the command topics for publishers of another type (logged, counted on /diagnostics);
/// without the guard's thread the node runs on, saying so.
fn start_sentinel(ctx: &Context, shell: &NodeShell) -> Result<Option<Sentinel>> {
    let watched = vec![
        catalogue::TORQUE_CMD.watched(shell.id())?,
        catalogue::WRENCH_CMD.watched(shell.id())?,
    ];
    Ok(Sentinel::spawn(ctx, watched, shell.log().clone())
        .map_err(|e| {
            shell.log().warn(format_args!(
                "not watching the command topics for publishers of another type ({e})"
            ))
        })
        .ok())
}

fn reject_command(logic: &mut PlantLogic, e: &dyn std::fmt::Display) {
    logic.reject_command();
    log_rejected("torque command", e, logic.counters().rejected_commands);
}
