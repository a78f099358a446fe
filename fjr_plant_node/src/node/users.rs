//! The users' topics of each state — `joint_states`, `motor_states`, `fjr/wrench`, and `/clock`
//! in lockstep — published by a thread of their own, so that the loop publishes only the
//! controller's sample (see `PlantNode::publish_state`).
//!
//! The realtime loop hands each state over a bounded channel and never waits: a full channel (the
//! thread starved for 64 periods) drops the state for these topics and counts it. On simulated
//! time (lockstep, following `/clock`) the loop publishes them itself, right after the
//! controller's sample: every step is published, in order. The thread runs on
//! normal scheduling, on the loop's CPU (`realtime.cpu`) if it has one: with the loops on SCHED_FIFO
//! it then runs whenever the answer chain waits, never inside it — every DDS sample goes through the
//! one event-loop thread of the plant's participant, on that CPU, so publishing from another CPU
//! would interleave the users' samples with the answer's hand-offs (measured: a 193 µs median
//! instead of 126 µs). Without realtime scheduling it is a thread like any other. Its publishers are
//! repaired by the loop (which holds the node) without blocking: `try_lock`, else next period.

use fjr_msgs::convert::{joint_state, wrench_stamped, PlantState, BASE_FRAME};
use fjr_msgs::{JointState, Time, WrenchStamped};
use fjr_ros::realtime::Realtime;
use fjr_ros::resilient::{Node, PublisherHealth, Repair, ResilientPublisher};
use fjr_ros::sim_clock::ClockPublisher;
use std::sync::mpsc::{sync_channel, SyncSender, TrySendError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;

/// How many states may wait for the users' thread.
const QUEUE: usize = 64;

/// The users' publishers.
pub struct UserOutputs {
    pub joint: ResilientPublisher<JointState>,
    pub motor: ResilientPublisher<JointState>,
    pub wrench: ResilientPublisher<WrenchStamped>,
    pub clock: Option<ClockPublisher>,
}

fjr_ros::repair_fields!(UserOutputs {
    joint,
    motor,
    wrench,
    clock
});

impl UserOutputs {
    /// The users' topics of state `stamp`.
    fn publish(&mut self, stamp: Time, s: &PlantState) {
        self.joint
            .publish(joint_state(stamp, &s.q, &s.dq, &s.spring));
        self.motor
            .publish(joint_state(stamp, &s.theta, &s.dtheta, &s.tau));
        self.wrench
            .publish(wrench_stamped(stamp, BASE_FRAME, &s.f_e));
    }

    /// `/clock` at `stamp` (lockstep: every step).
    fn tick(&mut self, stamp: Time) {
        if let Some(c) = self.clock.as_mut() {
            c.publish(stamp);
        }
    }
}

/// The users' thread and its queue.
pub struct UserTopics {
    outputs: Arc<Mutex<UserOutputs>>,
    tx: Option<SyncSender<(Time, PlantState)>>,
    thread: Option<JoinHandle<()>>,
    dropped: u64,
}

fn locked(m: &Mutex<UserOutputs>) -> MutexGuard<'_, UserOutputs> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl UserTopics {
    /// Starts the thread (`fjr-plant-users`), on the loop's CPU `realtime.cpu` if any, on normal
    /// scheduling.
    pub fn start(outputs: UserOutputs, loop_realtime: Realtime) -> std::io::Result<Self> {
        let placement = Realtime {
            priority: 0,
            cpu: loop_realtime.cpu,
        };
        let outputs = Arc::new(Mutex::new(outputs));
        let (tx, rx) = sync_channel::<(Time, PlantState)>(QUEUE);
        let shared = outputs.clone();
        let thread = std::thread::Builder::new()
            .name("fjr-plant-users".into())
            .spawn(move || {
                if let Err(e) = placement.enter_loop() {
                    log::warn!(
                        "users' topics thread: {} not applied ({e})",
                        placement.describe()
                    );
                }
                // Realtime only (simulated time publishes in the loop, `send`): no /clock here.
                while let Ok((stamp, s)) = rx.recv() {
                    locked(&shared).publish(stamp, &s);
                }
            })?;
        Ok(Self {
            outputs,
            tx: Some(tx),
            thread: Some(thread),
            dropped: 0,
        })
    }

    /// Realtime (`now` false): hands state `stamp` to the thread without waiting; Some(total
    /// dropped) when it had to be dropped, on the first drop and every 1000th (for a warning). On
    /// simulated time (`now` true) this thread publishes it at once, in the loop's order: the loop
    /// waits for its answer anyway, and every step is on the users' topics before the next one
    /// (a lockstep run can outrun a slow reliable reader such as a Python recorder otherwise).
    /// Only `/clock` unless `users` (`user_topics.rate`).
    pub fn send(&mut self, stamp: Time, s: PlantState, now: bool, users: bool) -> Option<u64> {
        if now {
            let mut o = locked(&self.outputs);
            if users {
                o.publish(stamp, &s);
            }
            o.tick(stamp);
            return None;
        }
        if !users {
            return None;
        }
        let tx = self.tx.as_ref()?;
        let sent = tx.try_send((stamp, s)).map_err(|e| match e {
            TrySendError::Full(_) | TrySendError::Disconnected(_) => (),
        });
        match sent {
            Ok(()) => None,
            Err(()) => {
                self.dropped += 1;
                (self.dropped % 1000 == 1).then_some(self.dropped)
            }
        }
    }

    /// Replaces a stalled writer of the users' topics, unless the thread is publishing just now.
    pub fn repair(&self, node: &mut Node) {
        if let Ok(mut o) = self.outputs.try_lock() {
            o.repair(node);
        }
    }

    /// Samples refused and writers replaced on the users' topics.
    pub fn health(&self) -> PublisherHealth {
        locked(&self.outputs).health()
    }

    /// Publishes every state handed over so far and stops the thread (later states are dropped).
    pub fn finish(&mut self) {
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for UserTopics {
    fn drop(&mut self) {
        self.finish();
    }
}
