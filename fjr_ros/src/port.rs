//! The I/O a node's loop needs, as traits: the loops of both nodes are written once against them
//! and run over DDS ([`crate::shell::DdsBase`] and each node's DDS port) or in memory with a manual
//! clock ([`MemoryBase`] and each node's memory port), where their behaviour is tested without a
//! network.
//!
//! A port has two halves:
//! - [`BasePort`], what every node's loop needs: its clock, the stop request, the transport's
//!   liveness, parameter changes, `/diagnostics`, the log, realtime scheduling. Written once for
//!   DDS and once for memory.
//! - the node's own port (`PlantPort`, `ControllerPort` in the node crates), a [`NodePort`]: its
//!   inputs and outputs, and the wait for them.
//!
//! Times are offsets from the loop's start ([`BasePort::now`]): the logic's `now`, the latency
//! clock and the deadlines all read this one clock.

use fjr_core::params::{ParamError, ParamSet};
use fjr_msgs::{DiagnosticStatus, KeyValue, Time};
use std::cell::RefCell;
use std::fmt;
use std::time::Duration;

/// A RustDDS thread of this process has ended: the node can neither hear nor be heard.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "the DDS event loop of this process has ended (RustDDS stops on EINTR after a SIGSTOP/SIGCONT): \
     nothing can come in or go out; stopping"
)]
pub struct DdsEnded;

/// What publishers have suffered: samples refused and writers replaced. Sums over publishers.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PublisherHealth {
    /// Samples the DDS writers refused (a full reliable window, or another write error).
    pub failed: u64,
    /// Writers replaced after a refusal.
    pub rebuilds: u64,
}

impl PublisherHealth {
    /// The `/diagnostics` values: `failed_publishes`, `writer_rebuilds`.
    pub fn key_values(&self) -> [KeyValue; 2] {
        [
            KeyValue::new("failed_publishes", self.failed),
            KeyValue::new("writer_rebuilds", self.rebuilds),
        ]
    }
}

impl std::ops::Add for PublisherHealth {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        PublisherHealth {
            failed: self.failed + o.failed,
            rebuilds: self.rebuilds + o.rebuilds,
        }
    }
}

impl std::iter::Sum for PublisherHealth {
    fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
        iter.fold(Self::default(), |a, b| a + b)
    }
}

/// Why a wait returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// An input the loop waits on may be pending: take it.
    Ready,
    /// The deadline has passed (the port's clock reads at least the deadline).
    Due,
}

/// A log line's level.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Information.
    Info,
    /// Something the user should look at.
    Warn,
    /// Something failed.
    Error,
}

/// A received message as the transport delivered it: the message, or why it could not be read
/// (an unreadable sample counts as rejected), and who published it (the DDS participant, see
/// [`crate::topics::publisher_of`]; 0 when unknown).
#[derive(Debug, Clone, PartialEq)]
pub struct Received<M> {
    /// The message, or why it could not be read.
    pub msg: Result<M, String>,
    /// Its publisher.
    pub publisher: u128,
}

impl<M> Received<M> {
    /// A readable message of `publisher`.
    pub fn ok(msg: M, publisher: u128) -> Self {
        Self {
            msg: Ok(msg),
            publisher,
        }
    }

    /// Converted and validated by `convert`, or why it was refused.
    pub fn accept<T, E: fmt::Display>(
        &self,
        convert: impl FnOnce(&M) -> Result<T, E>,
    ) -> Result<T, String> {
        match &self.msg {
            Ok(m) => convert(m).map_err(|e| e.to_string()),
            Err(e) => Err(e.clone()),
        }
    }
}

/// What every node's loop needs of its surroundings.
pub trait BasePort {
    /// Time since the loop started.
    fn now(&self) -> Duration;
    /// The ROS time to stamp a realtime sample with (the wall clock over DDS).
    fn wall_stamp(&self) -> Time;
    /// Sets the wake-up timer for a deadline before the loop publishes (so a fast answer cannot
    /// race the timer's setting); [`NodePort::wait`] sets it too.
    fn arm(&mut self, _until: Duration) {}
    /// True once the node was asked to stop.
    fn stopped(&self) -> bool;
    /// Ok while the transport lives (over DDS, [`crate::sentinel::Sentinel::dds_alive`]).
    fn alive(&self) -> Result<(), DdsEnded>;
    /// The parameters after the runtime changes accepted since the last call, or `None`.
    fn param_changes(&mut self) -> Option<ParamSet>;
    /// Publishes one `/diagnostics` status, stamped with `sim_time` on simulated time.
    fn publish_diagnostics(&mut self, sim_time: Option<Time>, status: DiagnosticStatus);
    /// Writers of another type on the node's inputs (the sentinel's count).
    fn other_type_publishers(&self) -> u64;
    /// A log line of the node.
    fn log(&self, level: Level, msg: fmt::Arguments<'_>);
    /// The node's fully qualified name (the `/diagnostics` hardware id).
    fn name(&self) -> &str;
    /// This thread becomes the node's loop: realtime scheduling and CPU as the parameters ask.
    /// `what` names the loop in the warning when that is not possible.
    fn enter_loop(&mut self, _what: &str) {}

    /// Logs a rejected message: the first ten, then every thousandth (a flood of bad messages
    /// must not flood the log; `/diagnostics` carries the exact count).
    fn log_rejected(&self, what: &str, e: &dyn fmt::Display, count: u64) {
        if count <= 10 || count % 1000 == 0 {
            self.log(Level::Warn, format_args!("rejected {what} #{count}: {e}"));
        }
    }

    /// Applies the runtime parameter changes accepted since the last call with `apply`; a change
    /// the parameter services accepted but the loop cannot apply is logged as an error.
    fn apply_param_changes(&mut self, apply: impl FnOnce(&ParamSet) -> Result<(), ParamError>)
    where
        Self: Sized,
    {
        if let Some(p) = self.param_changes() {
            if let Err(e) = apply(&p) {
                self.log(
                    Level::Error,
                    format_args!("parameters accepted but not applied: {e}"),
                );
            }
        }
    }
}

/// A node's port: a [`BasePort`] and the wait for the node's inputs.
pub trait NodePort {
    /// The half every node shares.
    type Base: BasePort;
    /// The shared half.
    fn base(&self) -> &Self::Base;
    /// The shared half, mutably.
    fn base_mut(&mut self) -> &mut Self::Base;
    /// Waits until an input the loop waits on may be pending ([`Wake::Ready`]) or the clock reads
    /// `until` ([`Wake::Due`], at once when it already does).
    fn wait(&mut self, until: Duration) -> Wake;
    /// Replaces writers a stalled reader left blocked (over DDS; once per period).
    fn repair(&mut self) {}
    /// Samples refused and writers replaced over the node's publishers.
    fn health(&self) -> PublisherHealth {
        PublisherHealth::default()
    }
}

/// Implements [`NodePort`] for a memory port struct whose [`MemoryBase`] is its field `$base`,
/// with an [`Inbox`] field `$inbox`: its wait wakes for the inputs `$wakes(&port)` picks, as the
/// DDS port registers them (over DDS: [`crate::dds_node_port`]).
#[macro_export]
macro_rules! memory_node_port {
    ($ty:ty, $base:ident, $inbox:ident, $wakes:expr) => {
        impl $crate::port::NodePort for $ty {
            type Base = $crate::port::MemoryBase;
            fn base(&self) -> &Self::Base {
                &self.$base
            }
            fn base_mut(&mut self) -> &mut Self::Base {
                &mut self.$base
            }
            fn wait(&mut self, until: std::time::Duration) -> $crate::port::Wake {
                let wakes = $wakes(&*self);
                $crate::port::memory_wait(&mut self.$base, &self.$inbox, until, wakes)
            }
        }
    };
}

/// When the next `/diagnostics` status is due: the first at once, then `period` of the loop's
/// clock after the last (a runtime change of the period applies at once).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cadence {
    last: Option<f64>,
}

impl Cadence {
    /// The first status is due at once.
    pub fn new() -> Self {
        Self::default()
    }

    /// True (and counted as published) when a status is due at `now` \[s\].
    pub fn due(&mut self, now: f64, period: f64) -> bool {
        let due = self.last.map_or(true, |last| now >= last + period);
        if due {
            self.last = Some(now);
        }
        due
    }
}

/// The `/diagnostics` message's note on writers of another type on a node's `inputs` (the
/// sentinel's count `n`): empty when there are none.
pub fn other_type_note(n: u64, inputs: &str) -> String {
    match n {
        0 => String::new(),
        n => format!("; {n} publishers of another type on the {inputs}"),
    }
}

/// The [`BasePort`] of a loop run in memory: a manual clock that moves only when the loop waits,
/// recorded logs and statuses, scripted stops, parameter changes, machine pauses and transport
/// failures. The node crates' memory ports add their inputs and outputs.
#[derive(Debug, Default)]
pub struct MemoryBase {
    clock: Duration,
    /// ROS time of the clock's zero, for realtime stamps.
    pub epoch: Time,
    /// The machine stops for `.1` when the clock first passes `.0` (a paused VM): a wait across
    /// it wakes that much later.
    pub pauses: Vec<(Duration, Duration)>,
    /// The node is asked to stop at this time.
    pub stop_at: Option<Duration>,
    /// The transport ends at this time.
    pub transport_ends_at: Option<Duration>,
    /// Parameter sets accepted at the given times, oldest first.
    pub param_changes: Vec<(Duration, ParamSet)>,
    /// Every status published: when, its stamp, the status.
    pub diagnostics: Vec<(Duration, Option<Time>, DiagnosticStatus)>,
    /// Every log line: when, its level, its text.
    pub logs: RefCell<Vec<(Duration, Level, String)>>,
    /// Writers of another type the sentinel would report.
    pub other_type_publishers: u64,
    /// True once the loop called [`BasePort::enter_loop`].
    pub entered_loop: bool,
    /// The node's name.
    pub name: String,
}

impl MemoryBase {
    /// A base for the node `name`, its clock at 0.
    pub fn new(name: &str) -> Self {
        Self {
            name: name.into(),
            ..Self::default()
        }
    }

    /// Moves the clock to `t` (never back), through any pause it crosses.
    pub fn advance_to(&mut self, t: Duration) {
        let mut to = t.max(self.clock);
        for &(at, length) in &self.pauses {
            if at > self.clock && at <= to {
                to += length;
            }
        }
        self.clock = to;
    }

    /// The log lines of `level` containing `text`.
    pub fn logged(&self, level: Level, text: &str) -> Vec<String> {
        self.logs
            .borrow()
            .iter()
            .filter(|(_, l, s)| *l == level && s.contains(text))
            .map(|(_, _, s)| s.clone())
            .collect()
    }
}

impl BasePort for MemoryBase {
    fn now(&self) -> Duration {
        self.clock
    }

    fn wall_stamp(&self) -> Time {
        Time::from_nanos_i64(self.epoch.as_nanos() + self.clock.as_nanos() as i64)
    }

    fn stopped(&self) -> bool {
        self.stop_at.is_some_and(|t| self.clock >= t)
    }

    fn alive(&self) -> Result<(), DdsEnded> {
        match self.transport_ends_at {
            Some(t) if self.clock >= t => Err(DdsEnded),
            _ => Ok(()),
        }
    }

    fn param_changes(&mut self) -> Option<ParamSet> {
        let due = self
            .param_changes
            .iter()
            .take_while(|(at, _)| *at <= self.clock)
            .count();
        self.param_changes.drain(..due).next_back().map(|(_, p)| p)
    }

    fn publish_diagnostics(&mut self, sim_time: Option<Time>, status: DiagnosticStatus) {
        self.diagnostics.push((self.clock, sim_time, status));
    }

    fn other_type_publishers(&self) -> u64 {
        self.other_type_publishers
    }

    fn log(&self, level: Level, msg: fmt::Arguments<'_>) {
        self.logs
            .borrow_mut()
            .push((self.clock, level, msg.to_string()));
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn enter_loop(&mut self, _what: &str) {
        self.entered_loop = true;
    }
}

/// Inputs scheduled to arrive at given times on a [`MemoryBase`]'s clock, for the memory ports.
#[derive(Debug, Clone)]
pub struct Inbox<T> {
    items: Vec<(Duration, u64, T)>,
    seq: u64,
}

impl<T> Default for Inbox<T> {
    fn default() -> Self {
        Self {
            items: Vec::new(),
            seq: 0,
        }
    }
}

impl<T> Inbox<T> {
    /// `item` arrives at `at` (after everything already scheduled for the same time).
    pub fn push(&mut self, at: Duration, item: T) {
        let seq = self.seq;
        self.seq += 1;
        let i = self
            .items
            .partition_point(|(t, s, _)| (*t, *s) <= (at, seq));
        self.items.insert(i, (at, seq, item));
    }

    /// When the first item matching `wakes` arrives.
    pub fn next_arrival(&self, wakes: impl Fn(&T) -> bool) -> Option<Duration> {
        self.items
            .iter()
            .find(|(_, _, x)| wakes(x))
            .map(|(t, _, _)| *t)
    }

    /// Takes the first item that has arrived by `now` and matches `pick`.
    pub fn take(&mut self, now: Duration, pick: impl Fn(&T) -> bool) -> Option<T> {
        let i = self
            .items
            .iter()
            .take_while(|(t, _, _)| *t <= now)
            .position(|(_, _, x)| pick(x))?;
        Some(self.items.remove(i).2)
    }

    /// How many items are scheduled.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when nothing is scheduled.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

/// The wait of a memory port over `inbox`: [`Wake::Ready`] at the first arrival matching
/// `wakes` (the inputs the DDS port registers) by `until`, the clock moved there; else the clock
/// moves to `until`.
pub fn memory_wait<T>(
    base: &mut MemoryBase,
    inbox: &Inbox<T>,
    until: Duration,
    wakes: impl Fn(&T) -> bool,
) -> Wake {
    match inbox.next_arrival(wakes) {
        Some(t) if t <= until.max(base.now()) => {
            base.advance_to(t);
            Wake::Ready
        }
        _ => {
            base.advance_to(until);
            Wake::Due
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(x: u64) -> Duration {
        Duration::from_millis(x)
    }

    #[test]
    fn the_cadence_is_due_at_once_then_every_period() {
        let mut c = Cadence::new();
        assert!(c.due(0.0, 1.0));
        assert!(!c.due(0.5, 1.0));
        assert!(c.due(1.0, 1.0));
        assert!(!c.due(1.9, 1.0));
        // A shorter period applies at once.
        assert!(c.due(1.2, 0.1));
    }

    #[test]
    fn a_pause_makes_a_wait_across_it_wake_late() {
        let mut b = MemoryBase::new("/n");
        b.pauses.push((ms(5), ms(100)));
        b.advance_to(ms(3));
        assert_eq!(b.now(), ms(3));
        b.advance_to(ms(6));
        assert_eq!(b.now(), ms(106));
        b.advance_to(ms(50)); // never back
        assert_eq!(b.now(), ms(106));
    }

    #[test]
    fn the_inbox_delivers_in_arrival_order_and_the_wait_stops_at_the_first() {
        let mut inbox = Inbox::default();
        inbox.push(ms(7), "b");
        inbox.push(ms(3), "a");
        inbox.push(ms(7), "c");
        let mut b = MemoryBase::new("/n");
        assert_eq!(memory_wait(&mut b, &inbox, ms(2), |_| true), Wake::Due);
        assert_eq!(b.now(), ms(2));
        assert_eq!(memory_wait(&mut b, &inbox, ms(10), |_| true), Wake::Ready);
        assert_eq!(b.now(), ms(3));
        assert_eq!(inbox.take(b.now(), |_| true), Some("a"));
        assert_eq!(inbox.take(b.now(), |_| true), None);
        assert_eq!(
            memory_wait(&mut b, &inbox, ms(10), |x| *x == "c"),
            Wake::Ready
        );
        assert_eq!(inbox.take(b.now(), |_| true), Some("b"));
        assert_eq!(inbox.take(b.now(), |_| true), Some("c"));
    }

    #[test]
    fn parameter_changes_arrive_when_their_time_comes() {
        let mut b = MemoryBase::new("/n");
        let p = ParamSet::defaults(fjr_core::config::PLANT_PARAMS);
        b.param_changes.push((ms(5), p.clone()));
        assert!(b.param_changes().is_none());
        b.advance_to(ms(5));
        assert_eq!(b.param_changes(), Some(p));
        assert!(b.param_changes().is_none());
    }
}
