//! Realtime scheduling of a node's 1 kHz path: a SCHED_FIFO priority for its loop thread and a CPU
//! for it and the DDS threads that carry its samples (parameters `realtime.priority`, `realtime.cpu`),
//! the way ros2_control's controller manager takes `thread_priority` and `cpu_affinity`.
//!
//! A state's round trip crosses six threads: the plant's loop, the plant's RustDDS event loop, the
//! controller's event loop, the controller's loop, and back through both event loops. Two choices
//! make that chain short (measured in BENCHMARKS.md):
//! - **One CPU for all of them** (`realtime.cpu`, the same in both nodes): every hand-off is a
//!   context switch on a running CPU instead of an inter-processor wake-up of an idle one, which
//!   on a virtual machine costs tens of microseconds each.
//! - **SCHED_FIFO for the loops** (`realtime.priority`): a loop runs the moment its sample or
//!   deadline is there, ahead of every normal thread on that CPU. The DDS threads keep normal
//!   scheduling: RustDDS's event loop is not written for a realtime priority — given one (one above
//!   the loops, so that it would carry a written sample at once), it was seen spinning at 100 % of
//!   its CPU right after start-up, starving the threads it waited for (SCHED_FIFO does not share a
//!   CPU between equal priorities), twice in a few dozen runs. A loop always blocks again within its
//!   period, so the DDS threads get the CPU between the loops' turns.
//!
//! RustDDS starts its threads inside `Context::new`; they inherit the CPU affinity of the thread
//! that creates the context, so [`Realtime::for_transport`] wraps that call (pinning, no priority)
//! and then restores the creating thread's own. A loop thread calls [`Realtime::enter_loop`] when it
//! starts.
//! Without the privilege (CAP_SYS_NICE, or an rtprio limit: `ulimit -r`, `/etc/security/limits.conf`)
//! both return the OS error and the node runs on normal scheduling with a warning.

use std::io;
use std::path::Path;

/// A PM QoS request for CPU wake-up latency, held while this value lives (parameter
/// `realtime.cpu_dma_latency`).
///
/// Linux keeps the smallest latency any process asks for on `/dev/cpu_dma_latency` while it keeps
/// the file open, and lets no CPU enter an idle state slower to leave than that. At 0 an idle CPU
/// polls instead of halting. On a virtual machine a halted vCPU exits to the host, and waking it
/// for a sample costs tens of microseconds: every one of the round trip's six thread hand-offs
/// pays it when the thread's CPU had gone idle, which at 1 kHz it always has. A polling CPU is
/// woken by a flag. The price is that idle CPUs spin, for the node's life and for the whole
/// machine (the request is global), as with `cyclictest`, which makes the same request by default.
#[derive(Debug)]
pub struct CpuLatency {
    _file: std::fs::File,
    us: u32,
}

/// Linux's PM QoS device for CPU wake-up latency.
pub const CPU_DMA_LATENCY: &str = "/dev/cpu_dma_latency";

impl CpuLatency {
    /// From the parameter: `None` for -1 (leave it), else a request of that many µs.
    pub fn from_param(us: i64) -> Option<u32> {
        u32::try_from(us).ok()
    }

    /// Asks for wake-up latency ≤ `us` µs until the value is dropped. The error names the device
    /// and the reason (usually: only root may write it).
    pub fn request(us: u32) -> io::Result<Self> {
        Self::request_on(Path::new(CPU_DMA_LATENCY), us)
    }

    fn request_on(path: &Path, us: u32) -> io::Result<Self> {
        use std::io::Write;
        let named = |e: io::Error| io::Error::new(e.kind(), format!("{}: {e}", path.display()));
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(named)?;
        // The device takes the value as a binary s32 (or a hex string).
        let value = i32::try_from(us).unwrap_or(i32::MAX);
        file.write_all(&value.to_ne_bytes()).map_err(named)?;
        Ok(CpuLatency { _file: file, us })
    }

    /// The latency asked for \[µs\].
    pub fn us(&self) -> u32 {
        self.us
    }

    /// The machine's effective limit now (the smallest request of any process) \[µs\].
    pub fn effective() -> io::Result<u32> {
        let bytes = std::fs::read(CPU_DMA_LATENCY)?;
        let raw: [u8; 4] = bytes
            .get(..4)
            .and_then(|b| b.try_into().ok())
            .ok_or_else(|| {
                io::Error::new(io::ErrorKind::InvalidData, "short read of the PM QoS value")
            })?;
        Ok(i32::from_ne_bytes(raw).max(0) as u32)
    }
}

/// What a node logs about its `realtime.cpu_dma_latency` request: the guard to hold for its life,
/// and the line to log (INFO when granted, WARN when refused); nothing for -1.
pub fn request_cpu_latency(param: i64) -> Option<(Option<CpuLatency>, Result<String, String>)> {
    let us = CpuLatency::from_param(param)?;
    Some(match CpuLatency::request(us) {
        Ok(g) => (
            Some(g),
            Ok(format!(
                "realtime.cpu_dma_latency {us}: CPU wake-up latency ≤ {us} µs requested while \
                 running ({CPU_DMA_LATENCY}){}",
                if us == 0 {
                    "; idle CPUs poll instead of halting"
                } else {
                    ""
                }
            )),
        ),
        Err(e) => (
            None,
            Err(format!(
                "realtime.cpu_dma_latency {us}: not granted ({e}); CPUs idle as before"
            )),
        ),
    })
}

/// Makes the `realtime.cpu_dma_latency` request of `who` (a node's name, `fjr launch`) and logs
/// the outcome; the guard holds it.
pub fn hold_cpu_latency(param: i64, who: &str) -> Option<CpuLatency> {
    let (guard, line) = request_cpu_latency(param)?;
    match line {
        Ok(l) => log::info!("{who}: {l}"),
        Err(l) => log::warn!("{who}: {l}"),
    }
    guard
}

/// The realtime scheduling a node asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Realtime {
    /// SCHED_FIFO priority of the loop thread; 0 = normal.
    pub priority: i32,
    /// The CPU of the loop thread and the DDS threads; None = any.
    pub cpu: Option<usize>,
}

impl Realtime {
    /// From the parameters `realtime.priority` (0 = normal) and `realtime.cpu` (-1 = any).
    pub fn new(priority: i64, cpu: i64) -> Self {
        Realtime {
            priority: priority.clamp(0, 98) as i32,
            cpu: usize::try_from(cpu).ok(),
        }
    }

    /// Nothing asked for.
    pub fn is_off(&self) -> bool {
        self.priority == 0 && self.cpu.is_none()
    }

    /// Runs `f` (creating the DDS context) with the calling thread pinned to the CPU, so that the
    /// threads `f` starts inherit it (on normal scheduling, see the module), then restores the
    /// calling thread's own. The error says what could not be set (the threads then run as they were).
    pub fn for_transport<T>(&self, f: impl FnOnce() -> T) -> (T, io::Result<()>) {
        if self.cpu.is_none() {
            return (f(), Ok(()));
        }
        let saved = imp::Saved::current();
        let set = imp::apply(self.cpu, None);
        let out = f();
        if let Ok(saved) = saved {
            saved.restore();
        }
        (out, set)
    }

    /// Puts the calling thread (a node's loop) on the loop's scheduling: the CPU, the priority.
    pub fn enter_loop(&self) -> io::Result<()> {
        if self.is_off() {
            return Ok(());
        }
        imp::apply(self.cpu, (self.priority > 0).then_some(self.priority))
    }

    /// What was asked for, for a warning: `realtime.priority 50, realtime.cpu 0`.
    pub fn describe(&self) -> String {
        let cpu = self.cpu.map_or("any".to_string(), |c| c.to_string());
        format!("realtime.priority {}, realtime.cpu {cpu}", self.priority)
    }
}

#[cfg(target_os = "linux")]
mod imp {
    use std::io;
    use std::mem::{size_of, zeroed};

    fn check(r: libc::c_int, what: &str) -> io::Result<()> {
        if r == 0 {
            Ok(())
        } else {
            let e = io::Error::last_os_error();
            Err(io::Error::new(e.kind(), format!("{what}: {e}")))
        }
    }

    /// The calling thread's scheduling, to restore.
    pub struct Saved {
        cpus: libc::cpu_set_t,
        policy: libc::c_int,
        param: libc::sched_param,
    }

    impl Saved {
        pub fn current() -> io::Result<Self> {
            // SAFETY: plain C calls on the calling thread (pid 0) with correctly sized out-params.
            unsafe {
                let mut cpus: libc::cpu_set_t = zeroed();
                check(
                    libc::sched_getaffinity(0, size_of::<libc::cpu_set_t>(), &mut cpus),
                    "sched_getaffinity",
                )?;
                let policy = libc::sched_getscheduler(0);
                let mut param: libc::sched_param = zeroed();
                check(libc::sched_getparam(0, &mut param), "sched_getparam")?;
                Ok(Saved {
                    cpus,
                    policy,
                    param,
                })
            }
        }

        pub fn restore(&self) {
            // SAFETY: restoring values read by `current` on this thread.
            unsafe {
                libc::sched_setscheduler(0, self.policy, &self.param);
                libc::sched_setaffinity(0, size_of::<libc::cpu_set_t>(), &self.cpus);
            }
        }
    }

    /// Pins the calling thread to `cpu` and sets SCHED_FIFO `priority`, each when given.
    pub fn apply(cpu: Option<usize>, priority: Option<i32>) -> io::Result<()> {
        // SAFETY: plain C calls on the calling thread (pid 0) with initialised arguments.
        unsafe {
            if let Some(cpu) = cpu {
                if cpu >= libc::CPU_SETSIZE as usize {
                    return Err(io::Error::new(
                        io::ErrorKind::InvalidInput,
                        format!("CPU {cpu} is beyond CPU_SETSIZE"),
                    ));
                }
                let mut set: libc::cpu_set_t = zeroed();
                libc::CPU_SET(cpu, &mut set);
                check(
                    libc::sched_setaffinity(0, size_of::<libc::cpu_set_t>(), &set),
                    &format!("pinning to CPU {cpu}"),
                )?;
            }
            if let Some(p) = priority {
                let param = libc::sched_param { sched_priority: p };
                check(
                    libc::sched_setscheduler(0, libc::SCHED_FIFO, &param),
                    &format!(
                        "SCHED_FIFO priority {p} (needs CAP_SYS_NICE or an rtprio limit, ulimit -r)"
                    ),
                )?;
            }
            Ok(())
        }
    }
}

#[cfg(not(target_os = "linux"))]
mod imp {
    use std::io;

    pub struct Saved;

    impl Saved {
        pub fn current() -> io::Result<Self> {
            Ok(Saved)
        }
        pub fn restore(&self) {}
    }

    pub fn apply(_: Option<usize>, _: Option<i32>) -> io::Result<()> {
        Err(io::Error::new(
            io::ErrorKind::Unsupported,
            "realtime scheduling is implemented for Linux only",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_map_to_settings() {
        assert!(Realtime::new(0, -1).is_off());
        assert_eq!(
            Realtime::new(50, 1),
            Realtime {
                priority: 50,
                cpu: Some(1)
            }
        );
        assert_eq!(Realtime::new(50, -1).cpu, None);
        assert_eq!(
            Realtime::new(50, 0).describe(),
            "realtime.priority 50, realtime.cpu 0"
        );
    }

    #[test]
    fn cpu_latency_parameter_and_request() {
        assert_eq!(CpuLatency::from_param(-1), None);
        assert_eq!(CpuLatency::from_param(0), Some(0));
        assert!(request_cpu_latency(-1).is_none());
        // A file stands in for the device: the request writes one binary s32 and keeps it open.
        let dir = std::env::temp_dir().join(format!("fjr_pmqos_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("cpu_dma_latency");
        std::fs::write(&f, b"").unwrap();
        let g = CpuLatency::request_on(&f, 17).unwrap();
        assert_eq!(g.us(), 17);
        assert_eq!(std::fs::read(&f).unwrap(), 17i32.to_ne_bytes());
        let e = CpuLatency::request_on(&dir.join("missing"), 0).unwrap_err();
        assert!(e.to_string().contains("missing"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// On the real device: granted (root), the machine's limit is at most what was asked while
    /// it is held; refused, the message names the device.
    #[cfg(target_os = "linux")]
    #[test]
    fn cpu_latency_on_the_device() {
        if !Path::new(CPU_DMA_LATENCY).exists() {
            return; // a kernel without PM QoS: nothing to ask
        }
        match request_cpu_latency(3) {
            Some((Some(g), Ok(line))) => {
                assert!(line.contains("≤ 3 µs"), "{line}");
                assert!(CpuLatency::effective().unwrap() <= 3);
                drop(g);
            }
            Some((None, Err(line))) => assert!(line.contains(CPU_DMA_LATENCY), "{line}"),
            other => panic!("unexpected {other:?}"),
        }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn pinning_applies_to_the_thread_and_transport_restores_it() {
        let cpu0 = |_: ()| {
            let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
            unsafe { libc::sched_getaffinity(0, std::mem::size_of_val(&set), &mut set) };
            (0..64)
                .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
                .collect::<Vec<_>>()
        };
        std::thread::spawn(move || {
            let before = cpu0(());
            let rt = Realtime::new(0, 0);
            let (inside, set) = rt.for_transport(|| {
                // A thread started here inherits the transport's CPU.
                std::thread::spawn(move || cpu0(())).join().unwrap()
            });
            set.unwrap();
            assert_eq!(inside, [0]);
            assert_eq!(cpu0(()), before, "the creating thread got its CPUs back");
            rt.enter_loop().unwrap();
            assert_eq!(cpu0(()), [0]);
        })
        .join()
        .unwrap();
    }
}
