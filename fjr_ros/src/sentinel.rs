//! A node's sentinel: a thread that looks, once a second and never on a control loop, at what the
//! loop cannot see.
//!
//! **Publishers of another message type on the node's input topics.** DDS matches a reader only
//! with writers of its own type name, so a program that publishes, say, `std_msgs/String` on
//! `fjr/torque_cmd` never reaches the plant: nothing arrives, nothing can be rejected, and the
//! mistake stays silent (`ros2 topic info` would list two types). The sentinel reads the
//! participant's discovery database (it takes the participant's lock, hence not on the loop), logs
//! each such writer once when it appears and counts the ones present for `/diagnostics`.
//!
//! Over Zenoh the message type is part of the key, so such a publisher never reaches the node
//! either. There the sentinel reads the graph's liveliness tokens (rmw_zenoh's `MP` tokens, the
//! same a `ros2 topic info -v` on rmw_zenoh reads) instead of DDS discovery, and reports the same.
//!
//! **The DDS threads themselves.** RustDDS 0.15.1 ends its participant event loop and its discovery
//! thread on any error of `epoll_wait`, EINTR included (`dp_event_loop.rs`, `discovery.rs`: `Err(e)
//! => break`). Linux returns EINTR from `epoll_wait` after the process is stopped and continued
//! (SIGSTOP/SIGCONT, a debugger, `kill -STOP`; signal(7)), whatever the signal handlers. After that
//! the node can neither hear nor be heard, for good. The sentinel counts the threads at start and
//! reports when one is gone ([`Sentinel::dds_alive`]); the nodes then stop with an error (exit
//! status 1), so a supervisor (`ros2 launch` with `respawn`, systemd) starts a working process, and
//! the peer's watchdog or stale-state check has already made the robot safe.

use crate::logging::NodeLog;
use crate::topics::message_type_name;
use fjr_msgs::RosMessage;
use std::collections::BTreeSet;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// One watched input: a topic and the type this node reads it with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Watched {
    /// The absolute ROS name (`/fjr/torque_cmd`).
    pub topic: String,
    /// The DDS type name this node uses (`sensor_msgs::msg::dds_::JointState_`).
    pub dds_type: String,
}

impl Watched {
    /// The input `topic` (absolute ROS name) read as `T`.
    pub fn of<T: RosMessage>(topic: &str) -> Self {
        Self {
            topic: topic.to_owned(),
            dds_type: message_type_name::<T>().dds_msg_type(),
        }
    }

    /// The DDS topic name (`rt` + the ROS name).
    fn dds_topic(&self) -> String {
        format!("rt{}", self.topic)
    }
}

/// A writer of another type on a watched topic, as discovery describes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Intruder {
    /// Its GUID, as discovery prints it.
    pub guid: String,
    /// The watched ROS topic.
    pub topic: String,
    /// The DDS type name it publishes.
    pub dds_type: String,
}

/// Which writers of another type are present, from successive snapshots of the discovered writers
/// (plain logic: no DDS).
#[derive(Debug, Default)]
pub struct Intruders {
    known: BTreeSet<String>,
}

impl Intruders {
    /// Takes a snapshot of the discovered writers (GUID, DDS topic, DDS type) and returns the
    /// intruders not seen before; those gone are forgotten.
    pub fn update<'a>(
        &mut self,
        writers: impl IntoIterator<Item = (String, &'a str, &'a str)>,
        watched: &[Watched],
    ) -> Vec<Intruder> {
        let mut present = BTreeSet::new();
        let mut new = Vec::new();
        for (guid, topic, ty) in writers {
            let Some(w) = watched.iter().find(|w| w.dds_topic() == topic) else {
                continue;
            };
            if w.dds_type == ty {
                continue;
            }
            if !self.known.contains(&guid) {
                new.push(Intruder {
                    guid: guid.clone(),
                    topic: w.topic.clone(),
                    dds_type: ty.to_owned(),
                });
            }
            present.insert(guid);
        }
        self.known = present;
        new
    }

    /// How many are present.
    pub fn count(&self) -> usize {
        self.known.len()
    }
}

pub use crate::port::DdsEnded;

/// The sentinel's thread; stops when dropped.
#[derive(Debug)]
pub struct Sentinel {
    present: Arc<AtomicU64>,
    dds_dead: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

/// The name prefixes (as `/proc` shows them, at most 15 bytes) of the RustDDS threads that must
/// live as long as the participant.
const DDS_THREADS: [&str; 2] = ["RustDDS Partici", "RustDDS discove"];

/// How many threads of this process have a name starting with each of [`DDS_THREADS`].
pub fn dds_thread_counts() -> std::io::Result<[usize; 2]> {
    thread_counts(DDS_THREADS)
}

/// How many threads of this process have a name starting with each of `prefixes`.
fn thread_counts<const N: usize>(prefixes: [&str; N]) -> std::io::Result<[usize; N]> {
    let mut n = [0; N];
    for task in std::fs::read_dir("/proc/self/task")? {
        let Ok(comm) = std::fs::read_to_string(task?.path().join("comm")) else {
            continue; // the thread ended meanwhile
        };
        for (i, prefix) in prefixes.iter().enumerate() {
            if comm.starts_with(prefix) {
                n[i] += 1;
            }
        }
    }
    Ok(n)
}

/// Whether sentinels watch the DDS threads: only where one participant lives as long as the
/// process (the node binaries, [`watch_dds_threads`]). In a process that creates and drops several
/// contexts (tests, `fjr launch`), a participant dropped on purpose would look like a dead one.
static WATCH_DDS_THREADS: AtomicBool = AtomicBool::new(false);

/// Makes sentinels started from now on watch the DDS threads (see the [module](self) docs). For a
/// process with one DDS participant for its whole life.
pub fn watch_dds_threads() {
    WATCH_DDS_THREADS.store(true, Ordering::Relaxed);
}

/// Where the sentinel reads the publishers from.
enum Source {
    /// The DDS participant's discovered writers.
    Dds(ros2_client::dds::rustdds::DomainParticipant),
    /// The Zenoh graph's publisher tokens.
    Zenoh(ros2_client::zenoh::Context),
}

impl Source {
    fn name(&self) -> &'static str {
        match self {
            Source::Dds(_) => "DDS",
            Source::Zenoh(_) => "Zenoh",
        }
    }

    fn who(&self) -> &'static str {
        match self {
            Source::Dds(_) => "writer",
            Source::Zenoh(_) => "publisher",
        }
    }

    /// The publishers now: (identity, DDS topic name `rt/…`, DDS type name).
    fn writers(&self) -> Vec<(String, String, String)> {
        match self {
            Source::Dds(participant) => participant
                .discovered_writers()
                .iter()
                .map(|w| {
                    let t = &w.publication_topic_data;
                    (
                        format!("{:?}", t.key),
                        t.topic_name.clone(),
                        t.type_name.clone(),
                    )
                })
                .collect(),
            Source::Zenoh(ctx) => zenoh_publishers(ctx),
        }
    }
}

/// The publishers of the Zenoh graph (their `MP` liveliness tokens), as [`Source::writers`] gives
/// them; the identity names the publisher's node. Empty when the query fails.
fn zenoh_publishers(ctx: &ros2_client::zenoh::Context) -> Vec<(String, String, String)> {
    use zenoh::Wait;
    let key = format!("@ros2_lv/{}/**", ctx.domain_id());
    let Ok(replies) = ctx
        .session()
        .liveliness()
        .get(key)
        .timeout(Duration::from_millis(500))
        .wait()
    else {
        return Vec::new();
    };
    let mut out = Vec::new();
    while let Ok(r) = replies.recv() {
        if let Ok(sample) = r.result() {
            if let Some(p) = crate::rmw_zenoh::parse_publisher_token(sample.key_expr().as_str()) {
                out.push(p);
            }
        }
    }
    out
}

/// How often discovery is read.
const PERIOD: Duration = Duration::from_secs(1);

impl Sentinel {
    /// Starts watching `watched` on `ctx` (the DDS participant's discovery, or the Zenoh graph's
    /// tokens), logging through `log`.
    pub fn spawn(
        ctx: &crate::mw::Context,
        watched: Vec<Watched>,
        log: NodeLog,
    ) -> std::io::Result<Self> {
        let present = Arc::new(AtomicU64::new(0));
        let dds_dead = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let source = match ctx {
            crate::mw::Context::Dds(c) => Source::Dds(c.domain_participant()),
            crate::mw::Context::Zenoh(z) => Source::Zenoh(z.inner().clone()),
        };
        let (p, d, s) = (
            Arc::clone(&present),
            Arc::clone(&dds_dead),
            Arc::clone(&stop),
        );
        let at_start = match source {
            Source::Dds(_) => WATCH_DDS_THREADS
                .load(Ordering::Relaxed)
                .then(dds_thread_counts)
                .transpose()?,
            Source::Zenoh(_) => None,
        };
        let thread = std::thread::Builder::new()
            .name("fjr-sentinel".into())
            .spawn(move || {
                let mut intruders = Intruders::default();
                while !s.load(Ordering::Relaxed) {
                    if let (Some(at_start), Ok(now)) = (at_start, dds_thread_counts()) {
                        if !d.load(Ordering::Relaxed)
                            && now.iter().zip(at_start).any(|(n, a)| *n < a)
                        {
                            log.error(format_args!(
                                "a DDS thread of this process has ended (RustDDS event loop and \
                                 discovery threads: {now:?}, at start {at_start:?}; RustDDS ends \
                                 them on EINTR, which follows a SIGSTOP/SIGCONT): this node can no \
                                 longer communicate and stops"
                            ));
                            d.store(true, Ordering::Relaxed);
                        }
                    }
                    let writers = source.writers();
                    let snapshot = writers
                        .iter()
                        .map(|(id, topic, ty)| (id.clone(), topic.as_str(), ty.as_str()));
                    for i in intruders.update(snapshot, &watched) {
                        log.warn(format_args!(
                            "a publisher of another type ({}) is on {} (this node reads it as {}): \
                             {} does not deliver its samples; {} {}",
                            i.dds_type,
                            i.topic,
                            watched
                                .iter()
                                .find(|w| w.topic == i.topic)
                                .map_or("?", |w| w.dds_type.as_str()),
                            source.name(),
                            source.who(),
                            i.guid
                        ));
                    }
                    p.store(intruders.count() as u64, Ordering::Relaxed);
                    let mut slept = Duration::ZERO;
                    while slept < PERIOD && !s.load(Ordering::Relaxed) {
                        std::thread::sleep(Duration::from_millis(50));
                        slept += Duration::from_millis(50);
                    }
                }
            })?;
        Ok(Self {
            present,
            dds_dead,
            stop,
            thread: Some(thread),
        })
    }

    /// Writers of another type on the watched topics at the last look.
    pub fn present(&self) -> u64 {
        self.present.load(Ordering::Relaxed)
    }

    /// Ok while the RustDDS threads of this process live; [`DdsEnded`] once one has ended (see the
    /// [module](self) docs): the node cannot communicate any more and should stop with it.
    pub fn dds_alive(&self) -> Result<(), DdsEnded> {
        match self.dds_dead.load(Ordering::Relaxed) {
            false => Ok(()),
            true => Err(DdsEnded),
        }
    }
}

impl Drop for Sentinel {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zenoh_publisher_of_another_type_is_an_intruder() {
        let key = "@ros2_lv/7/0123abcd/2/9/MP/%/%robot1/pusher/%robot1%fjr%torque_cmd/\
                   std_msgs::msg::dds_::String_/RIHS01_df66/::,10:,:,:,,";
        let (who, topic, ty) = crate::rmw_zenoh::parse_publisher_token(key).unwrap();
        // an intruder on the plant's input, as the DDS one
        let mut i = Intruders::default();
        let w = vec![Watched::of::<fjr_msgs::JointState>(
            "/robot1/fjr/torque_cmd",
        )];
        let snap = [(who.clone(), topic.as_str(), ty.as_str())];
        assert_eq!(i.update(snap.iter().cloned(), &w).len(), 1);
        assert_eq!(i.count(), 1);
    }

    fn watched() -> Vec<Watched> {
        vec![
            Watched {
                topic: "/fjr/torque_cmd".into(),
                dds_type: "sensor_msgs::msg::dds_::JointState_".into(),
            },
            Watched {
                topic: "/fjr/wrench_cmd".into(),
                dds_type: "geometry_msgs::msg::dds_::WrenchStamped_".into(),
            },
        ]
    }

    #[test]
    fn only_other_types_on_watched_topics_are_intruders_reported_once() {
        let w = watched();
        let mut i = Intruders::default();
        let ours = (
            "a".to_string(),
            "rt/fjr/torque_cmd",
            "sensor_msgs::msg::dds_::JointState_",
        );
        let string = (
            "b".to_string(),
            "rt/fjr/torque_cmd",
            "std_msgs::msg::dds_::String_",
        );
        let elsewhere = (
            "c".to_string(),
            "rt/chatter",
            "std_msgs::msg::dds_::String_",
        );
        let wrench = (
            "d".to_string(),
            "rt/fjr/wrench_cmd",
            "std_msgs::msg::dds_::Float64MultiArray_",
        );
        let new = i.update([ours.clone(), string.clone(), elsewhere.clone()], &w);
        assert_eq!(
            new,
            [Intruder {
                guid: "b".into(),
                topic: "/fjr/torque_cmd".into(),
                dds_type: "std_msgs::msg::dds_::String_".into()
            }]
        );
        assert_eq!(i.count(), 1);
        let new = i.update([ours.clone(), string.clone(), wrench.clone()], &w);
        assert_eq!(new.len(), 1, "b again is not new: {new:?}");
        assert_eq!(new[0].topic, "/fjr/wrench_cmd");
        assert_eq!(i.count(), 2);
        // Gone, then back: reported again.
        assert!(i.update([ours.clone()], &w).is_empty());
        assert_eq!(i.count(), 0);
        assert_eq!(i.update([string], &w).len(), 1);
    }

    #[test]
    fn dds_threads_are_counted_by_name() {
        // Names of this test's own (other tests of this process may start DDS threads meanwhile).
        let names = ["fjr-count-me-a", "fjr-count-me-b"];
        let before = thread_counts(names).unwrap();
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let (ready_tx, ready) = std::sync::mpsc::channel::<()>();
        let t = std::thread::Builder::new()
            .name("fjr-count-me-a thread".into())
            .spawn(move || {
                // The thread names itself as it starts: say when that is done.
                ready_tx.send(()).unwrap();
                rx.recv().ok()
            })
            .unwrap();
        ready.recv().unwrap();
        let during = thread_counts(names).unwrap();
        assert_eq!(during[0], before[0] + 1, "{before:?} {during:?}");
        assert_eq!(during[1], before[1]);
        drop(tx);
        t.join().unwrap();
        assert_eq!(thread_counts(names).unwrap()[0], before[0]);
        assert_eq!(
            DDS_THREADS.map(str::len),
            [15, 15],
            "/proc shows 15 bytes of a name"
        );
        dds_thread_counts().unwrap();
    }

    #[test]
    fn the_dds_type_name_is_ros2_clients() {
        let w = Watched::of::<fjr_msgs::JointState>("/fjr/torque_cmd");
        assert_eq!(w.dds_type, "sensor_msgs::msg::dds_::JointState_");
        assert_eq!(w.dds_topic(), "rt/fjr/torque_cmd");
    }
}
