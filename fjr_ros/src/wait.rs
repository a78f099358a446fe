//! A node's loop on a thread of its own: sleep to a deadline, but wake for every sample as it
//! arrives on the subscriptions it waits on — no executor between the DDS reader and the loop.
//!
//! Both nodes' 1 kHz paths run this way (the plant's realtime loop, the controller's answer loop):
//! the time from a sample landing in the RustDDS reader to the loop taking it is one wake-up of
//! this thread, not a waker, a runtime worker and a task poll. RustDDS readers implement mio's
//! `Source`, so [`ReadyWait`] polls them together with a deadline, edge-triggered: each wake must
//! take every pending sample of the ready subscription. On Linux the deadline is a `timerfd`
//! (nanosecond resolution; `epoll_wait`'s own timeout has only milliseconds); elsewhere it is the
//! poll timeout.

use mio::{Events, Interest, Poll, Token};
use std::io;
use std::time::Instant;

/// Waits to deadlines while reporting which registered sources became readable.
pub struct ReadyWait {
    poll: Poll,
    events: Events,
    timer: Timer,
    /// The deadline the timer is set to.
    armed: Option<Instant>,
}

/// The token of the deadline timer (sources use 0, 1, …).
const TIMER: Token = Token(usize::MAX);

impl ReadyWait {
    /// A wait with no sources yet.
    pub fn new() -> io::Result<Self> {
        let poll = Poll::new()?;
        let timer = Timer::new(&poll)?;
        Ok(Self {
            poll,
            events: Events::with_capacity(16),
            timer,
            armed: None,
        })
    }

    /// Reports `source` (a subscription) as `index` from now on.
    pub fn register(
        &mut self,
        source: &mut impl mio::event::Source,
        index: usize,
    ) -> io::Result<()> {
        self.poll
            .registry()
            .register(source, Token(index), Interest::READABLE)
    }

    /// A waker that makes this wait report `index` from any thread (one per wait: mio allows one
    /// waker per poll), for an in-process sender ([`crate::intra`]).
    pub fn waker(&self, index: usize) -> io::Result<mio::Waker> {
        mio::Waker::new(self.poll.registry(), Token(index))
    }

    /// Sets the timer to `deadline` ahead of [`Self::until`] with the same deadline, which then
    /// goes straight to sleep: a loop arms its next deadline before it publishes, so that setting
    /// the timer (a system call, on a virtual machine also an exit to the hypervisor) is not
    /// between its sample and the answer.
    pub fn arm(&mut self, deadline: Instant) -> io::Result<()> {
        if self.armed == Some(deadline) {
            return Ok(());
        }
        match deadline.checked_duration_since(Instant::now()) {
            Some(left) if !left.is_zero() => {
                self.timer.arm(left)?;
                self.armed = Some(deadline);
            }
            _ => {}
        }
        Ok(())
    }

    /// Returns at `deadline` (at once if it has passed); calls `on_ready(index)` whenever a
    /// registered source became readable before it (it must take every pending sample).
    pub fn until(&mut self, deadline: Instant, mut on_ready: impl FnMut(usize)) -> io::Result<()> {
        self.until_done(deadline, |i| {
            on_ready(i);
            false
        })
        .map(|_| ())
    }

    /// Like [`Self::until`], but returns early, with true, as soon as `on_ready` returns true (the
    /// sample waited for has come); false at the deadline.
    pub fn until_done(
        &mut self,
        deadline: Instant,
        mut on_ready: impl FnMut(usize) -> bool,
    ) -> io::Result<bool> {
        if deadline <= Instant::now() {
            return Ok(false);
        }
        self.arm(deadline)?;
        if self.armed != Some(deadline) {
            return Ok(false); // it passed while arming
        }
        loop {
            let timeout = self.timer.poll_timeout(deadline);
            match self.poll.poll(&mut self.events, timeout) {
                Ok(()) => {}
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            }
            let mut expired = self.events.is_empty() && timeout.is_some();
            let mut done = false;
            for ev in self.events.iter() {
                match ev.token() {
                    // A readiness left over from a timer re-armed since is not an expiry.
                    TIMER => expired |= self.timer.clear(),
                    Token(i) => done |= on_ready(i),
                }
            }
            if expired {
                self.armed = None;
                return Ok(done);
            }
            if done {
                return Ok(true);
            }
        }
    }

    /// Unregisters `source` (before the subscription is used elsewhere or dropped).
    pub fn release(&self, source: &mut impl mio::event::Source) {
        let _ = self.poll.registry().deregister(source);
    }
}

#[cfg(target_os = "linux")]
struct Timer(std::os::fd::OwnedFd);

#[cfg(target_os = "linux")]
impl Timer {
    fn new(poll: &Poll) -> io::Result<Self> {
        use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
        // SAFETY: timerfd_create takes plain integer flags and returns a new descriptor or -1.
        let fd = unsafe {
            libc::timerfd_create(
                libc::CLOCK_MONOTONIC,
                libc::TFD_NONBLOCK | libc::TFD_CLOEXEC,
            )
        };
        if fd < 0 {
            return Err(io::Error::last_os_error());
        }
        // SAFETY: fd is a descriptor we just created and own.
        let fd = unsafe { OwnedFd::from_raw_fd(fd) };
        poll.registry().register(
            &mut mio::unix::SourceFd(&fd.as_raw_fd()),
            TIMER,
            Interest::READABLE,
        )?;
        Ok(Timer(fd))
    }

    fn arm(&self, left: std::time::Duration) -> io::Result<()> {
        use std::os::fd::AsRawFd;
        let spec = libc::itimerspec {
            it_interval: libc::timespec {
                tv_sec: 0,
                tv_nsec: 0,
            },
            it_value: libc::timespec {
                tv_sec: left.as_secs() as libc::time_t,
                tv_nsec: left.subsec_nanos() as libc::c_long,
            },
        };
        // SAFETY: a valid timerfd and a fully initialised itimerspec; no old value requested.
        let r =
            unsafe { libc::timerfd_settime(self.0.as_raw_fd(), 0, &spec, std::ptr::null_mut()) };
        if r < 0 {
            return Err(io::Error::last_os_error());
        }
        Ok(())
    }

    /// The timerfd wakes the poll: no timeout.
    fn poll_timeout(&self, _deadline: Instant) -> Option<std::time::Duration> {
        None
    }

    /// Consumes the expiration count (non-blocking): true when the timer had expired.
    fn clear(&self) -> bool {
        use std::os::fd::AsRawFd;
        let mut buf = [0u8; 8];
        // SAFETY: reading at most 8 bytes into an 8-byte buffer from our own descriptor.
        let n = unsafe { libc::read(self.0.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
        n == 8
    }
}

/// Elsewhere the deadline is the poll's own timeout (millisecond resolution).
#[cfg(not(target_os = "linux"))]
struct Timer;

#[cfg(not(target_os = "linux"))]
impl Timer {
    fn new(_: &Poll) -> io::Result<Self> {
        Ok(Timer)
    }
    fn arm(&self, _: std::time::Duration) -> io::Result<()> {
        Ok(())
    }
    fn poll_timeout(&self, deadline: Instant) -> Option<std::time::Duration> {
        Some(deadline.saturating_duration_since(Instant::now()))
    }
    fn clear(&self) -> bool {
        true
    }
}

/// Runs `f(&mut value)` on a new thread named `name` and hands back its result and `value`: a
/// loop that sleeps to deadlines must not wait for (or block) the async runtime.
pub async fn on_own_thread<T, R>(
    name: &str,
    mut value: T,
    f: impl FnOnce(&mut T) -> R + Send + 'static,
) -> anyhow::Result<(R, T)>
where
    T: Send + 'static,
    R: Send + 'static,
{
    let (tx, rx) = tokio::sync::oneshot::channel();
    std::thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            let r = f(&mut value);
            let _ = tx.send((r, value));
        })?;
    rx.await
        .map_err(|_| anyhow::anyhow!("the {name} thread ended without a result"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn returns_at_the_deadline_with_nothing_ready() {
        let mut w = ReadyWait::new().unwrap();
        let start = Instant::now();
        let deadline = start + Duration::from_millis(3);
        let mut ready = 0;
        w.until(deadline, |_| ready += 1).unwrap();
        assert!(Instant::now() >= deadline);
        assert_eq!(ready, 0);
        // A deadline in the past returns at once.
        w.until(start, |_| ready += 1).unwrap();
        assert_eq!(ready, 0);
    }

    #[test]
    fn a_deadline_armed_ahead_is_the_one_waited_for() {
        let mut w = ReadyWait::new().unwrap();
        let deadline = Instant::now() + Duration::from_millis(3);
        w.arm(deadline).unwrap();
        w.until(deadline, |_| {}).unwrap();
        assert!(Instant::now() >= deadline);
        // The timer is free again: a later deadline is armed afresh and waited for.
        let later = Instant::now() + Duration::from_millis(2);
        w.until(later, |_| {}).unwrap();
        assert!(Instant::now() >= later);
    }

    #[test]
    fn until_done_returns_when_the_sample_has_come() {
        use std::io::Write;
        let (mut a, mut b) = mio::net::UnixStream::pair().unwrap();
        let mut w = ReadyWait::new().unwrap();
        w.register(&mut b, 1).unwrap();
        a.write_all(b"x").unwrap();
        let far = Instant::now() + Duration::from_secs(60);
        assert!(w.until_done(far, |i| i == 1).unwrap());
        assert!(Instant::now() < far);
        // A nearer deadline next: the 60 s timer is re-armed, not waited for.
        let near = Instant::now() + Duration::from_millis(2);
        assert!(!w.until_done(near, |_| false).unwrap());
        assert!(Instant::now() >= near);
        w.release(&mut b);
    }

    #[test]
    fn reports_a_readable_source_by_its_index() {
        use std::io::Write;
        let (mut a, b) = mio::net::UnixStream::pair().unwrap();
        let mut b = b;
        let mut w = ReadyWait::new().unwrap();
        w.register(&mut b, 7).unwrap();
        a.write_all(b"x").unwrap();
        let mut seen = Vec::new();
        w.until(Instant::now() + Duration::from_millis(20), |i| seen.push(i))
            .unwrap();
        assert_eq!(seen, [7]);
        w.release(&mut b);
    }

    #[tokio::test]
    async fn on_own_thread_hands_back_the_value() {
        let (r, v) = on_own_thread("t", vec![1, 2], |v: &mut Vec<i32>| {
            v.push(3);
            std::thread::current().name().map(str::to_owned)
        })
        .await
        .unwrap();
        assert_eq!(v, [1, 2, 3]);
        assert_eq!(r.as_deref(), Some("t"));
    }
}
