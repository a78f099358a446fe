//! Publishers that survive a matched reader that stopped acknowledging.
//!
//! RustDDS 0.15 keeps every sample of a reliable writer until *all* matched reliable readers have
//! acknowledged it, keep-last history or not, and refuses new samples (`WouldBlock`) once 8192 are
//! outstanding. Fast DDS and Cyclone DDS follow the DDS keep-last rule instead: the oldest sample
//! is dropped for the slow reader and the writer goes on. So under RustDDS one reader that never
//! acknowledges stops the topic for *every* reader — after 8 s at 1 kHz — until that reader's
//! participant lease expires (20 s for Fast DDS). Such a reader is easy to get: `ros2 topic echo`
//! suspended with Ctrl-Z, or a reader left waiting for a sample that was never repaired (a CI run
//! showed a Fast DDS reader doing so after a start-up race). For a control loop that is a dead
//! link.
//!
//! [`ResilientPublisher`] watches its own publish results. When every publish has failed for
//! [`StallPolicy::hold`] seconds and at least [`StallPolicy::min_failures`] times (by default:
//! at the first refusal), it replaces the DDS writer with a new one on the same topic and QoS. The new writer starts with an empty
//! window: healthy readers match it within milliseconds and lose only the samples of the stall; a
//! reader that is still stuck can block the new writer only after another full window.

use std::time::Instant;

use fjr_msgs::RosMessage;
use ros2_client::{qos::Durability, Node, Publisher, QosProfile, WriteError};
use serde::Serialize;

use crate::{
    names::{NodeIdentity, ResolveError},
    topics::{self, TopicError},
};

/// When a run of failed publishes counts as a stalled writer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StallPolicy {
    /// Every publish failed for at least this long \[s\].
    pub hold: f64,
    /// ... and at least this many times (a slow topic must not be rebuilt on one failure).
    pub min_failures: u32,
}

impl Default for StallPolicy {
    /// The first refusal. RustDDS refuses a sample only when 8192 are unacknowledged (or not
    /// yet sent), which no live reader reaches (8 s behind at 1 kHz; RustDDS piggybacks a
    /// heartbeat on every sample, so a live reader on the same machine acknowledges within
    /// milliseconds): one refusal already proves a stall, and every further one is a lost sample.
    fn default() -> Self {
        StallPolicy {
            hold: 0.0,
            min_failures: 1,
        }
    }
}

/// Pure bookkeeping of consecutive publish failures; says when to rebuild.
#[derive(Debug, Clone, Default)]
pub struct StallDetector {
    policy: StallPolicy,
    first_failure: Option<f64>,
    failures: u32,
}

impl StallDetector {
    /// A detector with `policy`.
    pub fn new(policy: StallPolicy) -> Self {
        StallDetector {
            policy,
            first_failure: None,
            failures: 0,
        }
    }

    /// Records one publish result at time `now` \[s, any monotonic origin\]; true when the
    /// writer should be rebuilt (the detector then starts over).
    pub fn record(&mut self, ok: bool, now: f64) -> bool {
        if ok {
            self.first_failure = None;
            self.failures = 0;
            return false;
        }
        let since = *self.first_failure.get_or_insert(now);
        self.failures = self.failures.saturating_add(1);
        if self.failures >= self.policy.min_failures && now - since >= self.policy.hold {
            self.first_failure = None;
            self.failures = 0;
            return true;
        }
        false
    }
}

/// A publisher that replaces its DDS writer when a stuck reader has stalled it (see the module
/// documentation). Publishing needs the node, to create the replacement.
pub struct ResilientPublisher<T: RosMessage + Serialize> {
    publisher: Publisher<T>,
    topic: String,
    qos: QosProfile,
    latched: bool,
    detector: StallDetector,
    origin: Instant,
    failed: u64,
    rebuilds: u64,
}

impl<T: RosMessage + Serialize> ResilientPublisher<T> {
    /// A publisher of `T` on `topic` as resolved for `id`, with `qos` and the default policy.
    pub fn new(
        node: &mut Node,
        id: &NodeIdentity,
        topic: &str,
        qos: &QosProfile,
    ) -> Result<Self, TopicError> {
        let abs = id.resolve(topic).map_err(ResolveError::from)?;
        Ok(ResilientPublisher {
            publisher: topics::publisher_abs(node, &abs, qos)?,
            topic: abs,
            qos: qos.clone(),
            latched: qos.durability == Durability::TransientLocal,
            detector: StallDetector::new(StallPolicy::default()),
            origin: Instant::now(),
            failed: 0,
            rebuilds: 0,
        })
    }

    /// Publishes `msg` without blocking; false when the sample was refused. Rebuilds the writer
    /// when the refusals amount to a stall. On a latched (transient-local) topic the refused
    /// sample then goes into the new writer, so late joiners still get the last value.
    pub fn publish(&mut self, node: &mut Node, msg: T) -> bool {
        let now = self.origin.elapsed().as_secs_f64();
        match self.publisher.publish(msg) {
            Ok(()) => {
                self.detector.record(true, now);
                true
            }
            Err(WriteError::WouldBlock { data }) => {
                self.failed += 1;
                if self.detector.record(false, now) {
                    self.rebuild(node);
                    if self.latched {
                        return self.publisher.publish(data).is_ok();
                    }
                }
                false
            }
            Err(e) => {
                // not back-pressure (serialisation, a dead DDS thread): rebuilding would not help
                self.failed += 1;
                if self.failed <= 10 || self.failed % 1000 == 0 {
                    log::error!("{}: publish failed (#{}): {e}", self.topic, self.failed);
                }
                false
            }
        }
    }

    fn rebuild(&mut self, node: &mut Node) {
        match topics::publisher_abs(node, &self.topic, &self.qos) {
            Ok(p) => {
                self.publisher = p;
                self.rebuilds += 1;
                log::warn!(
                    "{}: DDS refused a sample (8192 outstanding: a matched reader stopped \
                     acknowledging); replaced the writer (#{})",
                    self.topic,
                    self.rebuilds
                );
            }
            Err(e) => log::error!("{}: replacing a stalled writer failed: {e}", self.topic),
        }
    }

    /// Samples refused so far.
    pub fn failed(&self) -> u64 {
        self.failed
    }

    /// Writers replaced so far.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// The resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The current DDS writer.
    pub fn publisher(&self) -> &Publisher<T> {
        &self.publisher
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PATIENT: StallPolicy = StallPolicy {
        hold: 0.5,
        min_failures: 5,
    };

    #[test]
    fn successes_never_rebuild() {
        for policy in [StallPolicy::default(), PATIENT] {
            let mut d = StallDetector::new(policy);
            assert!((0..10_000).all(|k| !d.record(true, k as f64 * 1e-3)));
        }
    }

    #[test]
    fn by_default_the_first_refusal_rebuilds() {
        let mut d = StallDetector::new(StallPolicy::default());
        assert!(!d.record(true, 0.0));
        assert!(d.record(false, 0.001));
        assert!(d.record(false, 0.002));
    }

    #[test]
    fn a_stall_rebuilds_once_per_hold() {
        let mut d = StallDetector::new(PATIENT);
        let rebuilt: Vec<usize> = (0..2000)
            .filter(|&k| d.record(false, k as f64 * 1e-3))
            .collect();
        // failures from t = 0: rebuild at 0.5 s, then the next run of failures from 0.501 s.
        assert_eq!(rebuilt, vec![500, 1001, 1502]);
    }

    #[test]
    fn a_success_resets_the_run() {
        let mut d = StallDetector::new(PATIENT);
        for k in 0..2000 {
            let ok = k % 400 == 399; // 399 failures, then one success
            assert!(!d.record(ok, k as f64 * 1e-3), "k = {k}");
        }
    }

    #[test]
    fn a_slow_topic_needs_min_failures() {
        // 1 Hz: four failures over 3 s are not yet a stall, the fifth is.
        let mut d = StallDetector::new(PATIENT);
        let r: Vec<bool> = (0..5).map(|k| d.record(false, k as f64)).collect();
        assert_eq!(r, vec![false, false, false, false, true]);
    }
}
