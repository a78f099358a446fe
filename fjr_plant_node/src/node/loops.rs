//! The loop of each clock mode: when to sleep, wait and resend, with the decisions taken by
//! [`crate::schedule`] and the translation done by the rest of [`super`].

use super::{reject_command, PlantNode, PlantSummary};
use crate::schedule::{
    periods_left, ClockAdvance, ClockSteps, Deadlines, Silence, FINAL_ANSWER_TIMEOUT,
    LOCKSTEP_RESEND,
};
use anyhow::Result;
use fjr_core::nalgebra::Vector2;
use fjr_msgs::convert::joint_state_effort;
use fjr_msgs::{JointState, Time};
use fjr_ros::realtime::Realtime;
use fjr_ros::topics::{accept, publisher_of};
use fjr_ros::wait::ReadyWait;
use std::time::{Duration, Instant};
use tokio::sync::watch;

impl PlantNode {
    pub(super) fn run_realtime(
        &mut self,
        stop: &watch::Receiver<bool>,
        max_time: Option<f64>,
    ) -> Result<PlantSummary> {
        reduce_timer_slack();
        let shared = *self.logic.shared();
        let realtime = Realtime::new(shared.realtime_priority, shared.realtime_cpu);
        if let Err(e) = realtime.enter_loop() {
            self.shell.log().warn(format_args!(
                "{}: realtime loop on normal scheduling ({e})",
                realtime.describe()
            ));
        }
        let start = self.started;
        let mut deadlines = Deadlines::new(Duration::from_secs_f64(self.logic.dt()));
        // Wake for each command as it arrives (its arrival is what the latency measures); if the
        // wait cannot be set up, sleep to the deadlines and take commands at the tick.
        let registered = ReadyWait::new().and_then(|mut w| {
            w.register(&mut self.torque_sub, 0)?;
            Ok(w)
        });
        let mut wait = match registered {
            Ok(w) => Some(w),
            Err(e) => {
                self.shell.log().warn(format_args!(
                    "cannot wait for commands and deadlines at once ({e}): commands are timed at \
                     the tick"
                ));
                None
            }
        };
        let mut due = start + deadlines.advance();
        self.arm(&mut wait, due);
        self.publish_state(self.stamp(), 0.0, &Vector2::zeros());
        let mut ended = Ok(());
        while !*stop.borrow() && max_time.map_or(true, |m| self.logic.t() < m) {
            let waited = match wait.as_mut() {
                Some(w) => w.until(due, |_| {
                    let now = self.wall();
                    self.take_commands(now);
                }),
                None => Ok(()),
            };
            if let Err(e) = waited {
                self.shell.log().warn(format_args!(
                    "waiting for commands failed ({e}): commands are timed at the tick from now"
                ));
                if let Some(w) = wait.take() {
                    w.release(&mut self.torque_sub);
                }
            }
            if let Some(left) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(left);
            }
            let woke = start.elapsed();
            let late = deadlines.woke(woke);
            self.window.period(late);
            let now = woke.as_secs_f64();
            // An answer that came while this thread was off the CPU is taken before the watchdog
            // looks; if none came, the time off the CPU beyond a period is not the controller's
            // silence (PlantLogic::held_off: a paused machine stopped the controller too).
            self.take_commands(now);
            self.logic.held_off(late - self.logic.dt(), now);
            let tau = self.step(now);
            // The next deadline is set before the state goes out (see ReadyWait::arm).
            due = start + deadlines.advance();
            self.arm(&mut wait, due);
            self.publish_state(self.stamp(), now, &tau);
            self.logic.state_offered(now);
            self.maybe_diagnostics(now);
            if let Err(e) = self.dds_alive() {
                ended = Err(e.into());
                break;
            }
        }
        if let Some(w) = wait {
            w.release(&mut self.torque_sub);
        }
        ended.map(|()| self.summary())
    }

    /// Sets the wait's timer to `due`; on failure the loop goes on without the wait.
    fn arm(&mut self, wait: &mut Option<ReadyWait>, due: Instant) {
        if let Some(Err(e)) = wait.as_mut().map(|w| w.arm(due)) {
            self.shell.log().warn(format_args!(
                "setting the deadline timer failed ({e}): commands are timed at the tick from now"
            ));
            if let Some(w) = wait.take() {
                w.release(&mut self.torque_sub);
            }
        }
    }

    pub(super) async fn run_lockstep(
        &mut self,
        stop: &mut watch::Receiver<bool>,
        max_time: Option<f64>,
    ) -> Result<PlantSummary> {
        let mut tau = Vector2::zeros();
        while max_time.map_or(true, |m| self.logic.t() < m - 0.5 * self.logic.dt()) {
            // Publish state k, then wait for the command that answers it (same stamp).
            let stamp = self.stamp();
            self.lockstep.sent(stamp.as_nanos(), self.wall());
            self.publish_state(stamp, self.logic.t(), &tau);
            if !self.await_answer(stamp, &tau, stop, None).await {
                self.dds_alive()?;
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
        let answered = self
            .await_answer(stamp, &tau, stop, Some(FINAL_ANSWER_TIMEOUT))
            .await;
        if !answered && !*stop.borrow() {
            self.shell.log().warn(format_args!(
                "the final state (t = {:.3} s) went unanswered",
                self.logic.t()
            ));
        }
        self.publish_diagnostics(self.wall());
        Ok(self.summary())
    }

    /// Waits for the command answering state `stamp` (applying it), republishing the state every
    /// [`LOCKSTEP_RESEND`]. True when it came; false when stopped. With a `deadline` (the final
    /// state of a run), the answer is only awaited, not applied, and false also means it timed out.
    async fn await_answer(
        &mut self,
        stamp: Time,
        tau: &Vector2<f64>,
        stop: &mut watch::Receiver<bool>,
        deadline: Option<Duration>,
    ) -> bool {
        let apply = deadline.is_none();
        let until = tokio::time::Instant::now() + deadline.unwrap_or(Duration::from_secs(1 << 30));
        while !*stop.borrow() && self.dds_alive().is_ok() {
            self.maybe_diagnostics(self.wall());
            let got = tokio::select! {
                r = self.torque_sub.async_take() => Some(r),
                _ = tokio::time::sleep(LOCKSTEP_RESEND) => None,
                _ = tokio::time::sleep_until(until) => return false,
                _ = stop.changed() => continue,
            };
            let now = self.wall();
            let publisher = match &got {
                Some(Ok((_, info))) => publisher_of(info),
                _ => 0,
            };
            let effort = |m: &JointState| joint_state_effort(m).map(|t| (t, m.header.stamp));
            let mut got = got.map(|r| accept(r, effort));
            if let Some(Ok((t, _))) = &got {
                if self.logic.is_foreign(publisher) {
                    // A second publisher's answer is no answer (keep the first): counted, then
                    // handled as silence (resend; after a watchdog timeout, forget the first).
                    self.command_from(*t, self.logic.t(), publisher);
                    got = None;
                }
            }
            if let Some(Ok((_, s))) = &got {
                self.answers.answered(s.as_nanos(), self.wall_ns());
            }
            match got {
                Some(Ok((t, s))) if self.lockstep.answered(s.as_nanos(), now) => {
                    if apply {
                        self.drain_inputs(self.logic.t());
                        self.command_from(t, self.logic.t(), publisher);
                    }
                    return true;
                }
                Some(Ok(_)) => {} // an older state's answer: counted as stale
                Some(Err(e)) => reject_command(&mut self.logic, &e),
                None if apply && self.drain_inputs(self.logic.t()) == Some(stamp) => {
                    // The answer was waiting in the queue after all (drain_inputs applied it).
                    self.lockstep.answered_from_queue();
                    return true;
                }
                None => {
                    self.publish_state(stamp, self.logic.t(), tau);
                    if let Silence::ResendAndWarn(s) = self.lockstep.silent(now, &self.logic) {
                        // Silent for a watchdog timeout of wall time: another publisher may take over.
                        self.logic.forget_publisher();
                        if apply {
                            self.shell.log().warn(format_args!(
                                "no torque command for {s:.2} s: time stopped, waiting"
                            ));
                        }
                    }
                }
            }
        }
        false
    }

    /// use_sim_time in realtime mode: one control period per `dt` of the external /clock (several
    /// if the clock jumps, none while it stands still); stamps are the /clock time.
    pub(super) async fn run_following_clock(
        &mut self,
        stop: &mut watch::Receiver<bool>,
        max_time: Option<f64>,
    ) -> Result<PlantSummary> {
        let mut steps = ClockSteps::new(self.logic.dt());
        self.shell
            .log()
            .info(format_args!("use_sim_time: following /clock"));
        while !*stop.borrow() && max_time.map_or(true, |m| self.logic.t() < m) {
            let Some(follower) = self.clock_follower.as_mut() else {
                break;
            };
            let t = tokio::select! {
                r = follower.next() => match r { Ok(t) => t.as_nanos(), Err(_) => continue },
                // Commands are taken as they arrive (timed then), applied from the clock's time.
                r = self.torque_sub.async_take() => {
                    let now = follower_now(&self.clock_follower);
                    self.command(r, now);
                    self.take_commands(now);
                    continue
                }
                _ = tokio::time::sleep(Duration::from_millis(100)) => {
                    self.maybe_diagnostics(self.wall());
                    continue
                }
                _ = stop.changed() => continue,
            };
            let limit = max_time.map(|m| periods_left(self.logic.t(), m, self.logic.dt()));
            match steps.on_clock(t, limit) {
                ClockAdvance::JumpedBack { from, to } => self.shell.log().warn(format_args!(
                    "/clock jumped back from {:.3} s to {:.3} s; following it",
                    from as f64 * 1e-9,
                    to as f64 * 1e-9
                )),
                ClockAdvance::Steps(n) => {
                    let now = t as f64 * 1e-9;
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
            self.maybe_diagnostics(self.wall());
            self.dds_alive()?;
        }
        Ok(self.summary())
    }
}

/// The followed clock's time \[s\] (0 before its first sample).
fn follower_now(f: &Option<fjr_ros::sim_clock::ClockFollower>) -> f64 {
    f.as_ref()
        .and_then(|f| f.latest())
        .map_or(0.0, |t| t.as_secs_f64())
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
