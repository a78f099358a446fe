//! The realtime loop's wait: sleep to the next deadline, but wake for every torque command as it
//! arrives, so that its arrival time is measured (not the next tick's) — one thread, no executor.
//!
//! The deadline is a `timerfd` (nanosecond resolution; `epoll_wait`'s own timeout has only
//! milliseconds), polled by mio together with the subscription's readiness (RustDDS implements
//! mio's `Source` for its readers). Both are edge-triggered: each wake takes every pending command.

#[cfg(target_os = "linux")]
mod imp {
    use mio::{unix::SourceFd, Events, Interest, Poll, Token};
    use std::io;
    use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
    use std::time::Instant;

    const COMMANDS: Token = Token(0);
    const TIMER: Token = Token(1);

    /// Waits to deadlines while reporting command arrivals.
    pub struct CommandWait {
        poll: Poll,
        events: Events,
        timer: OwnedFd,
    }

    impl CommandWait {
        /// Registers `source` (the torque command subscription) and a deadline timer.
        pub fn new(source: &mut impl mio::event::Source) -> io::Result<Self> {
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
            let timer = unsafe { OwnedFd::from_raw_fd(fd) };
            let poll = Poll::new()?;
            poll.registry()
                .register(source, COMMANDS, Interest::READABLE)?;
            poll.registry().register(
                &mut SourceFd(&timer.as_raw_fd()),
                TIMER,
                Interest::READABLE,
            )?;
            Ok(Self {
                poll,
                events: Events::with_capacity(8),
                timer,
            })
        }

        /// Returns at `deadline`; calls `on_commands` whenever the subscription became readable
        /// before it (it must take every pending command).
        pub fn until(
            &mut self,
            deadline: Instant,
            mut on_commands: impl FnMut(),
        ) -> io::Result<()> {
            let Some(left) = deadline.checked_duration_since(Instant::now()) else {
                return Ok(());
            };
            if left.is_zero() {
                return Ok(());
            }
            self.arm(left)?;
            loop {
                match self.poll.poll(&mut self.events, None) {
                    Ok(()) => {}
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                    Err(e) => return Err(e),
                }
                let mut expired = false;
                for ev in self.events.iter() {
                    match ev.token() {
                        COMMANDS => on_commands(),
                        _ => expired = true,
                    }
                }
                if expired {
                    self.clear();
                    return Ok(());
                }
            }
        }

        fn arm(&self, left: std::time::Duration) -> io::Result<()> {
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
            let r = unsafe {
                libc::timerfd_settime(self.timer.as_raw_fd(), 0, &spec, std::ptr::null_mut())
            };
            if r < 0 {
                return Err(io::Error::last_os_error());
            }
            Ok(())
        }

        /// Consumes the expiration count (non-blocking).
        fn clear(&self) {
            let mut buf = [0u8; 8];
            // SAFETY: reading at most 8 bytes into an 8-byte buffer from our own descriptor.
            unsafe {
                libc::read(self.timer.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len());
            }
        }

        /// Unregisters `source` (before the subscription is used elsewhere or dropped).
        pub fn release(self, source: &mut impl mio::event::Source) {
            let _ = self.poll.registry().deregister(source);
        }
    }
}

/// Elsewhere the loop sleeps to its deadlines and takes commands at the tick.
#[cfg(not(target_os = "linux"))]
mod imp {
    use std::io;
    use std::time::Instant;

    /// Not available: [`CommandWait::new`] fails and the loop falls back to sleeping.
    pub struct CommandWait;

    impl CommandWait {
        /// Always unsupported here.
        pub fn new(_: &mut impl mio::event::Source) -> io::Result<Self> {
            Err(io::ErrorKind::Unsupported.into())
        }

        /// Never called (no instance exists).
        pub fn until(&mut self, _: Instant, _: impl FnMut()) -> io::Result<()> {
            Ok(())
        }

        /// Nothing to release.
        pub fn release(self, _: &mut impl mio::event::Source) {}
    }
}

pub use imp::CommandWait;
