//! The DDS shell of the plant node: parameters, topics, the realtime and lockstep loops, diagnostics.

use crate::logic::{Phase, PlantLogic, Settings};
use anyhow::{Context as _, Result};
use fjr_core::config::{plant_config, CONTROLLER_PARAMS, PLANT_NODE, PLANT_PARAMS};
use fjr_core::nalgebra::Vector2;
use fjr_core::params::{ParamError, ParamSet};
use fjr_msgs::convert::{
    joint_state, joint_state_effort, wrench_force, wrench_stamped, BASE_FRAME,
};
use fjr_msgs::{
    DiagnosticArray, DiagnosticStatus, Header, JointState, KeyValue, Time, WrenchStamped,
};
use fjr_ros::context::state_qos;
use fjr_ros::logging::log_rejected;
use fjr_ros::names::NodeIdentity;
use fjr_ros::node_params::{self, LiveParams};
use fjr_ros::param_server::{self, ParamServer, ParamStore};
use fjr_ros::resilient::{PublisherHealth, ResilientPublisher};
use fjr_ros::sim_clock::{ClockFollower, ClockPublisher};
use fjr_ros::topics::{self, take_all};
use ros2_client::{Context, Node, Subscription};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tokio::sync::watch;

/// How often, in lockstep, an unanswered state is published again (discovery, lost samples).
const LOCKSTEP_RESEND: Duration = Duration::from_millis(20);

/// How long, at the end of a lockstep run, the plant waits for the answer to its final state.
const FINAL_ANSWER_TIMEOUT: Duration = Duration::from_secs(2);

fn check(p: &ParamSet) -> Result<(), ParamError> {
    plant_config(p).map(|_| ())
}

/// Resolves the plant's parameters from its command line (params files, then `-p`).
pub fn resolve_params(
    args: &fjr_ros::ros_args::RosArgs,
    id: &NodeIdentity,
) -> Result<ParamSet, ParamError> {
    node_params::resolve_checked(args, id, PLANT_PARAMS, &[CONTROLLER_PARAMS], check)
}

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
}

/// The plant node. Fields are dropped in order: endpoints before the node (ros2-client logs errors
/// when a node goes before its endpoints).
pub struct PlantNode {
    param_server: Option<ParamServer>,
    joint_pub: ResilientPublisher<JointState>,
    motor_pub: ResilientPublisher<JointState>,
    wrench_pub: ResilientPublisher<WrenchStamped>,
    diag_pub: ResilientPublisher<DiagnosticArray>,
    clock: Option<ClockPublisher>,
    clock_follower: Option<ClockFollower>,
    torque_sub: Subscription<JointState>,
    wrench_sub: Subscription<WrenchStamped>,
    node: Node,
    id: NodeIdentity,
    logic: PlantLogic,
    live: LiveParams,
    param_rx: mpsc::Receiver<String>,
    lockstep: bool,
    sim_time: bool,
    diag_period: f64,
    stats: Stats,
}

#[derive(Debug, Default, Clone, Copy)]
struct Stats {
    window_start: f64,
    window_steps: u64,
    max_lateness: f64,
    sum_lateness: f64,
    late_commands: u64,
    rtt_sum: f64,
    rtt_n: u64,
    waiting_since: Option<f64>,
}

impl PlantNode {
    /// Creates the node, its topics and its parameter services.
    pub fn new(ctx: &Context, id: NodeIdentity, params: ParamSet) -> Result<Self> {
        let logic = PlantLogic::new(&params).map_err(|e| anyhow::anyhow!("{e}"))?;
        let lockstep = params.str("clock_mode") == "lockstep";
        // In lockstep the plant is the clock; with use_sim_time (realtime mode) it follows an external
        // /clock (Gazebo, `ros2 bag play --clock`, an rclpy script) instead of the wall clock.
        let follow_clock = !lockstep && params.bool("use_sim_time");
        let sim_time = lockstep || follow_clock;
        let diag_period = params.f64("diagnostics_period");
        let (store, live, param_rx) = ParamStore::new(params, check, id.fully_qualified_name());
        let mut node = ctx
            .new_node(id.node_name()?, param_server::node_options())
            .context("creating the plant node")?;
        let q = state_qos();
        let joint_pub = ResilientPublisher::new(&mut node, &id, "joint_states", &q)?;
        let motor_pub = ResilientPublisher::new(&mut node, &id, "motor_states", &q)?;
        let wrench_pub = ResilientPublisher::new(&mut node, &id, "fjr/wrench", &q)?;
        let diag_pub = ResilientPublisher::new(&mut node, &id, "/diagnostics", &q)?;
        let clock = if lockstep {
            Some(ClockPublisher::new(&mut node, &id)?)
        } else {
            None
        };
        let clock_follower = if follow_clock {
            Some(ClockFollower::new(&mut node, &id)?)
        } else {
            None
        };
        let torque_sub = topics::subscription(&mut node, &id, "fjr/torque_cmd", &q)?;
        let wrench_sub = topics::subscription(&mut node, &id, "fjr/wrench_cmd", &q)?;
        let param_server = Some(ParamServer::new(&mut node, store)?);
        Ok(Self {
            param_server,
            joint_pub,
            motor_pub,
            wrench_pub,
            diag_pub,
            clock,
            clock_follower,
            torque_sub,
            wrench_sub,
            node,
            id,
            logic,
            live,
            param_rx,
            lockstep,
            sim_time,
            diag_period,
            stats: Stats::default(),
        })
    }

    /// Runs until `stop` turns true or the scenario time reaches `max_time`.
    pub async fn run(
        mut self,
        mut stop: watch::Receiver<bool>,
        max_time: Option<f64>,
    ) -> Result<PlantSummary> {
        let serving = self
            .param_server
            .take()
            .context("the node has already run")?
            .spawn();
        log::info!(
            "{}: {} mode at {} Hz; motors braked until the first command on {}",
            self.id.fully_qualified_name(),
            if self.lockstep {
                "lockstep"
            } else {
                "realtime"
            },
            1.0 / self.logic.dt(),
            self.id.resolve("fjr/torque_cmd").unwrap_or_default()
        );
        let summary = if self.lockstep {
            self.run_lockstep(&mut stop, max_time).await
        } else if self.clock_follower.is_some() {
            self.run_following_clock(&mut stop, max_time).await
        } else {
            let (tx, rx) = tokio::sync::oneshot::channel();
            let stop2 = stop.clone();
            let mut me = self;
            std::thread::Builder::new()
                .name("fjr-plant-loop".into())
                .spawn(move || {
                    let r = me.run_realtime(&stop2, max_time);
                    let _ = tx.send((r, me));
                })?;
            let (r, node) = rx.await.context("plant loop thread ended")?;
            self = node;
            r
        };
        fjr_ros::shutdown_node(self, serving).await;
        summary
    }

    fn stamp(&self, wall: Time) -> Time {
        if let Some(c) = self.clock_follower.as_ref().and_then(|c| c.latest()) {
            c
        } else if self.sim_time {
            Time::from_nanos((self.logic.k() as f64 * self.logic.dt() * 1e9).round() as u64)
        } else {
            wall
        }
    }

    fn publish_state(&mut self, stamp: Time, now: f64, tau: &Vector2<f64>) {
        let x = *self.logic.plant().state();
        let spring = self.logic.plant().spring_torque();
        let f = self.logic.measured_force(now);
        let node = &mut self.node;
        self.joint_pub
            .publish(node, joint_state(stamp, &x.q, &x.dq, &spring));
        self.motor_pub
            .publish(node, joint_state(stamp, &x.theta, &x.dtheta, tau));
        self.wrench_pub
            .publish(node, wrench_stamped(stamp, BASE_FRAME, &f));
        if let Some(c) = self.clock.as_mut() {
            c.publish(node, stamp);
        }
    }

    /// Takes every pending input; returns the stamp of the newest accepted command.
    fn drain_inputs(&mut self, now: f64) -> Option<Time> {
        while let Ok(name) = self.param_rx.try_recv() {
            let p = self.live.snapshot();
            self.logic.set_settings(Settings::from_params(&p));
            log::info!(
                "{}: parameter '{name}' set to {}",
                self.id.fully_qualified_name(),
                p.get(&name)
            );
        }
        let mut newest = None;
        let logic = &mut self.logic;
        take_all(
            &self.torque_sub,
            |m| joint_state_effort(m).map(|tau| (tau, m.header.stamp)),
            |r| match r {
                Ok((tau, stamp)) => {
                    logic.command(tau, now);
                    newest = Some(stamp);
                }
                Err(e) => {
                    logic.reject_command();
                    log_rejected("torque command", &e, logic.counters().rejected_commands);
                }
            },
        );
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

    fn run_realtime(
        &mut self,
        stop: &watch::Receiver<bool>,
        max_time: Option<f64>,
    ) -> Result<PlantSummary> {
        let dt = self.logic.dt();
        let period = Duration::from_secs_f64(dt);
        reduce_timer_slack();
        let start = Instant::now();
        let mut next = start;
        let mut next_diag = 0.0;
        let mut last_phase = self.logic.phase();
        let mut tau = Vector2::zeros();
        self.publish_state(self.stamp(Time::now()), 0.0, &tau);
        while !*stop.borrow() && max_time.map_or(true, |m| self.logic.t() < m) {
            next += period;
            let now_i = Instant::now();
            if next > now_i {
                std::thread::sleep(next - now_i);
            }
            let now = start.elapsed().as_secs_f64();
            let late = (now - next.duration_since(start).as_secs_f64()).max(0.0);
            self.stats.max_lateness = self.stats.max_lateness.max(late);
            self.stats.sum_lateness += late;
            self.stats.window_steps += 1;
            if late > 0.1 {
                // A long stall (machine suspended, debugger): do not try to catch up in a burst.
                next = Instant::now();
            }
            self.drain_inputs(now);
            tau = self.logic.step(now).tau;
            self.publish_state(self.stamp(Time::now()), now, &tau);
            self.report_phase(&mut last_phase);
            if now >= next_diag {
                self.publish_diagnostics(now);
                next_diag = now + self.diag_period;
            }
        }
        Ok(self.summary())
    }

    async fn run_lockstep(
        &mut self,
        stop: &mut watch::Receiver<bool>,
        max_time: Option<f64>,
    ) -> Result<PlantSummary> {
        let wall = Instant::now();
        let mut next_diag = 0.0;
        let mut last_phase = self.logic.phase();
        let mut tau = Vector2::zeros();
        let watchdog = Settings::from_params(&self.live.snapshot()).watchdog_timeout;
        'run: while max_time.map_or(true, |m| self.logic.t() < m - 0.5 * self.logic.dt()) {
            // Publish state k, then wait for the command that answers it (same stamp).
            let stamp = self.stamp(Time::ZERO);
            let sent = wall.elapsed().as_secs_f64();
            self.publish_state(stamp, self.logic.t(), &tau);
            loop {
                if *stop.borrow() {
                    break 'run;
                }
                let now_wall = wall.elapsed().as_secs_f64();
                if now_wall >= next_diag {
                    self.publish_diagnostics(now_wall);
                    next_diag = now_wall + self.diag_period;
                }
                let got = tokio::select! {
                    r = self.torque_sub.async_take() => Some(r),
                    _ = tokio::time::sleep(LOCKSTEP_RESEND) => None,
                    _ = stop.changed() => continue,
                };
                match got {
                    Some(Ok((msg, _))) => match joint_state_effort(&msg) {
                        Ok(t) if msg.header.stamp == stamp => {
                            self.drain_inputs(self.logic.t());
                            self.logic.command(t, self.logic.t());
                            self.stats.rtt_sum += wall.elapsed().as_secs_f64() - sent;
                            self.stats.rtt_n += 1;
                            self.stats.waiting_since = None;
                            break;
                        }
                        Ok(_) => self.stats.late_commands += 1,
                        Err(e) => {
                            self.logic.reject_command();
                            log_rejected(
                                "torque command",
                                &e,
                                self.logic.counters().rejected_commands,
                            );
                        }
                    },
                    Some(Err(e)) => {
                        self.logic.reject_command();
                        log::warn!("torque command could not be read: {e:?}");
                    }
                    None => {
                        // Unanswered: publish the same state again (it may have been sent before the
                        // controller matched). Time stands still while the controller is silent.
                        if self.drain_inputs(self.logic.t()) == Some(stamp) {
                            // The answer was waiting in the queue after all (drain_inputs applied it).
                            self.stats.waiting_since = None;
                            break;
                        }
                        self.publish_state(stamp, self.logic.t(), &tau);
                        let since = *self.stats.waiting_since.get_or_insert(now_wall);
                        if self.logic.phase() == Phase::Running && now_wall - since > watchdog {
                            log::warn!(
                                "{}: no torque command for {:.2} s: time stopped, waiting",
                                self.id.fully_qualified_name(),
                                now_wall - since
                            );
                            self.stats.waiting_since = Some(now_wall);
                        }
                    }
                }
            }
            tau = self.logic.step(self.logic.t()).tau;
            self.report_phase(&mut last_phase);
        }
        // Publish the final state so every step has its state on the wire, and wait (bounded) for
        // its answer: only that proves the state left this process before the writers go (on a
        // loaded machine a sample still queued at exit is lost). The answer is not applied.
        let stamp = self.stamp(Time::ZERO);
        self.publish_state(stamp, self.logic.t(), &tau);
        if !*stop.borrow() {
            self.await_answer(stamp, stop, &tau).await;
        }
        self.publish_diagnostics(wall.elapsed().as_secs_f64());
        Ok(self.summary())
    }

    /// Waits up to [`FINAL_ANSWER_TIMEOUT`] (or until stopped) for a command stamped `stamp`,
    /// republishing the state every [`LOCKSTEP_RESEND`]; false when none came.
    async fn await_answer(
        &mut self,
        stamp: Time,
        stop: &mut watch::Receiver<bool>,
        tau: &Vector2<f64>,
    ) -> bool {
        let deadline = tokio::time::Instant::now() + FINAL_ANSWER_TIMEOUT;
        while !*stop.borrow() {
            let got = tokio::select! {
                r = self.torque_sub.async_take() => Some(r),
                _ = tokio::time::sleep(LOCKSTEP_RESEND) => None,
                _ = tokio::time::sleep_until(deadline) => break,
                _ = stop.changed() => continue,
            };
            match got {
                Some(Ok((msg, _))) if msg.header.stamp == stamp => return true,
                Some(_) => {}
                None => self.publish_state(stamp, self.logic.t(), tau),
            }
        }
        if !*stop.borrow() {
            log::warn!(
                "{}: the final state (t = {:.3} s) went unanswered",
                self.id.fully_qualified_name(),
                self.logic.t()
            );
        }
        false
    }

    /// use_sim_time in realtime mode: one control period per `dt` of the external /clock (several if
    /// the clock jumps, none while it stands still); stamps are the /clock time.
    async fn run_following_clock(
        &mut self,
        stop: &mut watch::Receiver<bool>,
        max_time: Option<f64>,
    ) -> Result<PlantSummary> {
        let wall = Instant::now();
        let dt = self.logic.dt();
        let mut next_diag = 0.0;
        let mut last_phase = self.logic.phase();
        let mut tau = Vector2::zeros();
        // Clock arithmetic in integer nanoseconds: accumulating f64 seconds near t = 100 s drifts by
        // more than any epsilon after a few hundred periods and would drop a step.
        let dt_ns = (dt * 1e9).round() as i64;
        let mut stepped_to: Option<i64> = None;
        log::info!(
            "{}: use_sim_time: following /clock",
            self.id.fully_qualified_name()
        );
        while !*stop.borrow() && max_time.map_or(true, |m| self.logic.t() < m) {
            let Some(follower) = self.clock_follower.as_mut() else {
                break;
            };
            let t = tokio::select! {
                r = follower.next() => match r { Ok(t) => t.as_nanos(), Err(_) => continue },
                _ = tokio::time::sleep(Duration::from_millis(100)) => { self.maybe_diagnostics(&wall, &mut next_diag); continue }
                _ = stop.changed() => continue,
            };
            let from = *stepped_to.get_or_insert(t);
            if t < from {
                log::warn!(
                    "{}: /clock jumped back from {:.3} s to {:.3} s; following it",
                    self.id.fully_qualified_name(),
                    from as f64 * 1e-9,
                    t as f64 * 1e-9
                );
                stepped_to = Some(t);
                continue;
            }
            let mut periods = ((t - from) / dt_ns) as u64;
            let now = t as f64 * 1e-9;
            if let Some(m) = max_time {
                let left = ((m - self.logic.t()) / dt - 1e-9).ceil().max(0.0) as u64;
                periods = periods.min(left);
            }
            for _ in 0..periods {
                self.drain_inputs(now);
                tau = self.logic.step(now).tau;
                self.report_phase(&mut last_phase);
            }
            stepped_to = Some(from + periods as i64 * dt_ns);
            if periods > 0 {
                self.publish_state(self.stamp(Time::ZERO), now, &tau);
            }
            self.maybe_diagnostics(&wall, &mut next_diag);
        }
        Ok(self.summary())
    }

    fn maybe_diagnostics(&mut self, wall: &Instant, next_diag: &mut f64) {
        let now = wall.elapsed().as_secs_f64();
        if now >= *next_diag {
            self.publish_diagnostics(now);
            *next_diag = now + self.diag_period;
        }
    }

    fn report_phase(&self, last: &mut Phase) {
        let p = self.logic.phase();
        if p != *last {
            match p {
                Phase::Watchdog => log::warn!("{}: {}", self.id.fully_qualified_name(), p.as_str()),
                _ => log::info!(
                    "{}: {} (t = {:.3} s)",
                    self.id.fully_qualified_name(),
                    p.as_str(),
                    self.logic.t()
                ),
            }
            *last = p;
        }
    }

    fn summary(&self) -> PlantSummary {
        PlantSummary {
            t: self.logic.t(),
            counters: self.logic.counters(),
            phase: self.logic.phase(),
            publishers: self.publisher_health(),
        }
    }

    /// Samples refused and writers replaced, over every publisher.
    fn publisher_health(&self) -> PublisherHealth {
        [
            self.joint_pub.health(),
            self.motor_pub.health(),
            self.wrench_pub.health(),
            self.diag_pub.health(),
        ]
        .into_iter()
        .chain(self.clock.as_ref().map(ClockPublisher::health))
        .sum()
    }

    fn publish_diagnostics(&mut self, now: f64) {
        let health = self.publisher_health();
        let c = self.logic.counters();
        let stamp = self.stamp(Time::now());
        let s = &mut self.stats;
        let window = (now - s.window_start).max(1e-9);
        let rate = s.window_steps as f64 / window;
        let mean_late = if s.window_steps > 0 {
            s.sum_lateness / s.window_steps as f64
        } else {
            0.0
        };
        let phase = self.logic.phase();
        let level = match phase {
            Phase::Running if c.rejected_commands == 0 => DiagnosticStatus::OK,
            Phase::Watchdog => DiagnosticStatus::ERROR,
            _ => DiagnosticStatus::WARN,
        };
        let mut values = vec![
            KeyValue::new("phase", phase.as_str()),
            KeyValue::new(
                "clock_mode",
                if self.lockstep {
                    "lockstep"
                } else if self.clock_follower.is_some() {
                    "following /clock"
                } else {
                    "realtime"
                },
            ),
            KeyValue::new("scenario_time_s", format!("{:.6}", self.logic.t())),
            KeyValue::new("steps", c.steps),
            KeyValue::new("torque_commands", c.commands),
            KeyValue::new("rejected_torque_commands", c.rejected_commands),
            KeyValue::new("injected_wrenches", c.wrenches),
            KeyValue::new("rejected_wrenches", c.rejected_wrenches),
            KeyValue::new("watchdog_trips", c.watchdog_trips),
        ];
        values.extend(health.key_values());
        if self.lockstep {
            let rtt = if s.rtt_n > 0 {
                s.rtt_sum / s.rtt_n as f64
            } else {
                0.0
            };
            values.push(KeyValue::new(
                "mean_round_trip_us",
                format!("{:.1}", rtt * 1e6),
            ));
            values.push(KeyValue::new("stale_commands", s.late_commands));
        } else {
            values.push(KeyValue::new("loop_rate_hz", format!("{rate:.1}")));
            values.push(KeyValue::new(
                "mean_lateness_us",
                format!("{:.1}", mean_late * 1e6),
            ));
            values.push(KeyValue::new(
                "max_lateness_us",
                format!("{:.1}", s.max_lateness * 1e6),
            ));
        }
        let status = DiagnosticStatus {
            level,
            name: format!("{}: simulation loop", PLANT_NODE),
            message: phase.as_str().to_string(),
            hardware_id: self.id.fully_qualified_name(),
            values,
        };
        let msg = DiagnosticArray {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            status: vec![status],
        };
        self.diag_pub.publish(&mut self.node, msg);
        *s = Stats {
            window_start: now,
            late_commands: s.late_commands,
            rtt_sum: s.rtt_sum,
            rtt_n: s.rtt_n,
            waiting_since: s.waiting_since,
            ..Default::default()
        };
    }
}

/// Linux lets a sleeping thread wake up to 50 µs late by default ("timer slack"), which at 1 kHz is
/// 5 % of the period on every tick; a loop thread asks for 1 ns. Best effort: failure leaves the
/// default, visible as lateness in /diagnostics.
fn reduce_timer_slack() {
    #[cfg(target_os = "linux")]
    // SAFETY: PR_SET_TIMERSLACK takes an integer argument and affects only the calling thread.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0);
    }
}
