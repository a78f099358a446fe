//! Intra-process delivery of the control stream between nodes of one process (`fjr launch`), as
//! rclcpp's `use_intra_process_comms` does for components in one container.
//!
//! Over DDS a sample from one node to another in the same process still goes writer thread →
//! participant event loop → UDP on the loopback → event loop → reader thread: 97–111 µs for a
//! round trip back to back on the 2-vCPU VM of BENCHMARKS.md, which is what paces a lockstep run.
//! With intra-process delivery the state and the command also go straight into the peer's
//! [`Inbox`] and wake its loop through a [`mio::Waker`] on the same wait as its subscriptions. The
//! nodes still publish every sample on DDS, so every other program sees the same topics; each
//! node drops the DDS copies of its in-process peer's samples (same writer), so nothing is taken
//! twice.

use crate::port::Received;
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

/// How many samples wait in an inbox at most; a full inbox drops its oldest (keep-last, as the
/// loops' DDS subscriptions do with depth 1; the loops take every pending sample at each wake).
pub const DEPTH: usize = 16;

type Queue<T> = Arc<Mutex<VecDeque<T>>>;

fn locked<T>(q: &Mutex<VecDeque<T>>) -> std::sync::MutexGuard<'_, VecDeque<T>> {
    q.lock().unwrap_or_else(|e| e.into_inner())
}

/// The receiving end: the samples an in-process peer sent, oldest first.
pub struct Inbox<T> {
    queue: Queue<T>,
}

impl<T> Inbox<T> {
    /// The oldest pending sample, if any. Never blocks for long (the sender holds the lock only
    /// to push).
    pub fn take(&self) -> Option<T> {
        locked(&self.queue).pop_front()
    }
}

/// The sending end, held by the peer node: every sample sent wakes the receiver's loop.
pub struct Outbox<T> {
    queue: Queue<T>,
    waker: Arc<mio::Waker>,
    /// The sender's publisher identity on DDS (the GUID prefix of its writer): the receiver drops
    /// the DDS copies of what it already got here.
    from: u128,
}

impl<T> Outbox<T> {
    /// Queues `msg` (dropping the oldest beyond [`DEPTH`]) and wakes the receiver.
    pub fn send(&self, msg: T) {
        {
            let mut q = locked(&self.queue);
            if q.len() >= DEPTH {
                q.pop_front();
            }
            q.push_back(msg);
        }
        // A failed wake leaves the sample for the receiver's next deadline.
        let _ = self.waker.wake();
    }

    /// The sender's DDS publisher identity.
    pub fn from(&self) -> u128 {
        self.from
    }

    /// This outbox for the sender whose DDS writer has identity `from`.
    pub fn with_sender(mut self, from: u128) -> Self {
        self.from = from;
        self
    }
}

/// A connected pair: the receiver's inbox, and the outbox that wakes it with `waker`, for a
/// sender whose DDS publisher identity is set later ([`Outbox::with_sender`]).
pub fn channel<T>(waker: mio::Waker) -> (Inbox<T>, Outbox<T>) {
    let queue: Queue<T> = Arc::new(Mutex::new(VecDeque::with_capacity(DEPTH)));
    (
        Inbox {
            queue: Arc::clone(&queue),
        },
        Outbox {
            queue,
            waker: Arc::new(waker),
            from: 0,
        },
    )
}

/// One node's end of the in-process control stream: the inbox of what its peer sends (`In`) and,
/// once connected, the outbox of what it sends the peer (`Out`).
pub struct Link<In, Out> {
    inbox: Inbox<Received<In>>,
    outbox: Option<Outbox<Received<Out>>>,
    /// The peer's DDS publisher identity: the DDS copies of its samples are dropped.
    peer: Option<u128>,
}

impl<In, Out: Clone> Link<In, Out> {
    /// Receiving on `inbox`; nothing sent, and every DDS sample kept, until [`Link::connect`].
    pub fn new(inbox: Inbox<Received<In>>) -> Self {
        Self {
            inbox,
            outbox: None,
            peer: None,
        }
    }

    /// Sends through `outbox` as the publisher `own` (this node's DDS identity), and takes the
    /// samples of the publisher `peer` from the inbox only.
    pub fn connect(&mut self, outbox: Outbox<Received<Out>>, own: u128, peer: u128) {
        self.outbox = Some(outbox.with_sender(own));
        self.peer = Some(peer);
    }

    /// The next input: the inbox's oldest, else the next of `dds` that is not a DDS copy of the
    /// peer's samples.
    pub fn take(&self, mut dds: impl FnMut() -> Option<Received<In>>) -> Option<Received<In>> {
        self.inbox
            .take()
            .or_else(|| std::iter::from_fn(&mut dds).find(|r| self.peer != Some(r.publisher)))
    }

    /// `msg` to the peer too, once connected (the node publishes it on DDS itself).
    pub fn send(&self, msg: &Out) {
        if let Some(out) = &self.outbox {
            out.send(Received::ok(msg.clone(), out.from()));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    #[test]
    fn a_send_wakes_the_wait_and_the_inbox_keeps_the_newest_in_order() {
        let mut wait = crate::wait::ReadyWait::new().unwrap();
        let (inbox, outbox) = channel::<u32>(wait.waker(7).unwrap());
        let outbox = outbox.with_sender(42);
        assert_eq!(outbox.from(), 42);
        // The outbox lives on after sending (as a node's does): dropping the waker would close it.
        let sender = std::thread::spawn(move || {
            for i in 0..(DEPTH as u32 + 3) {
                outbox.send(i);
            }
            outbox
        });
        let mut woken = None;
        let got = wait
            .until_done(Instant::now() + Duration::from_secs(10), |i| {
                woken = Some(i);
                true
            })
            .unwrap();
        assert!(got, "the send woke the wait before its deadline");
        assert_eq!(woken, Some(7));
        let _outbox = sender.join().unwrap();
        let all: Vec<u32> = std::iter::from_fn(|| inbox.take()).collect();
        let first = DEPTH as u32 + 3 - DEPTH as u32;
        assert_eq!(all, (first..DEPTH as u32 + 3).collect::<Vec<_>>());
        assert_eq!(inbox.take(), None);
    }
}
