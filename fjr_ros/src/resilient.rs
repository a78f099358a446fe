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
//! [`ResilientPublisher`] replaces its DDS writer with a new one on the same topic and QoS at the
//! first refusal: RustDDS refuses a sample only when 8192 are unacknowledged (or not yet sent),
//! which no live reader reaches (RustDDS piggybacks a heartbeat on every sample, so a live reader
//! on the same machine acknowledges within milliseconds). The new writer starts with an empty
//! window: healthy readers match it within milliseconds and lose only the samples of the stall; a
//! reader that is still stuck can block the new writer only after another full window.

/// The node type [`Repair`] takes (re-exported for [`repair_fields!`]).
pub use crate::mw::Node;
use crate::mw::Publisher;
use fjr_msgs::RosMessage;
use ros2_client::{qos::Durability, QosProfile, WriteError};
use serde::Serialize;

use crate::{
    names::{NodeIdentity, ResolveError},
    topics::{self, TopicError},
};

pub use crate::port::PublisherHealth;

/// Something that owns DDS writers which a stall can leave to be replaced: a
/// [`ResilientPublisher`], or a type built on one. A node lists its publishers as `&mut dyn
/// Repair` for [`crate::shell::NodeShell::repair`] (once per loop period) and for summing health.
pub trait Repair {
    /// Replaces the writer if the last publish found it stalled (needs the node, to create it).
    fn repair(&mut self, node: &mut Node);
    /// Samples refused and writers replaced so far.
    fn health(&self) -> PublisherHealth;
}

/// Implements [`Repair`] for a struct of publishers: repairs each listed field, sums their health.
/// ```ignore
/// struct Outputs { cmd: ResilientPublisher<JointState>, clock: Option<ClockPublisher> }
/// fjr_ros::repair_fields!(Outputs { cmd, clock });
/// ```
#[macro_export]
macro_rules! repair_fields {
    ($ty:ty { $($field:ident),+ $(,)? }) => {
        impl $crate::resilient::Repair for $ty {
            fn repair(&mut self, node: &mut $crate::resilient::Node) {
                $( $crate::resilient::Repair::repair(&mut self.$field, node); )+
            }

            fn health(&self) -> $crate::resilient::PublisherHealth {
                [$( $crate::resilient::Repair::health(&self.$field) ),+].into_iter().sum()
            }
        }
    };
}

/// An optional publisher (a topic only some configurations have).
impl<R: Repair> Repair for Option<R> {
    fn repair(&mut self, node: &mut Node) {
        if let Some(r) = self {
            r.repair(node)
        }
    }

    fn health(&self) -> PublisherHealth {
        self.as_ref().map(R::health).unwrap_or_default()
    }
}

/// A publisher that replaces its DDS writer when a stuck reader has stalled it (see the module
/// documentation).
///
/// Publishing does not need the node: a refusal only marks the writer as stalled (and, on a
/// latched topic, keeps the refused sample); [`Repair::repair`], which the node's loop calls once
/// per period with the node, creates the replacement and sends the kept sample. Samples published
/// in between are refused and counted like the first: the writer they would go to is blocked.
pub struct ResilientPublisher<T: RosMessage + Serialize> {
    publisher: Publisher<T>,
    topic: String,
    qos: QosProfile,
    latched: bool,
    stalled: bool,
    pending: Option<T>,
    health: PublisherHealth,
}

impl<T: RosMessage + Serialize> ResilientPublisher<T> {
    /// A publisher of `T` on `topic` as resolved for `id`, with `qos`.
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
            stalled: false,
            pending: None,
            health: PublisherHealth::default(),
        })
    }

    /// The resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Its publisher identity as a receiver sees it ([`crate::topics::publisher_of`]: the GUID
    /// prefix of the writer, the same after a repair).
    pub fn publisher_id(&self) -> u128 {
        topics::publisher_id(&self.publisher.gid())
    }

    /// Publishes `msg` without blocking; false when the sample was refused. A refusal by a full
    /// window marks the writer for replacement at the next [`Repair::repair`]; on a latched
    /// (transient-local) topic the newest refused sample then goes into the new writer, so late
    /// joiners still get the last value.
    pub fn publish(&mut self, msg: T) -> bool {
        if self.stalled {
            self.health.failed += 1;
            if self.latched {
                self.pending = Some(msg);
            }
            return false;
        }
        match self.publisher.publish(msg) {
            Ok(()) => true,
            Err(WriteError::WouldBlock { data }) => {
                self.health.failed += 1;
                self.stalled = true;
                if self.latched {
                    self.pending = Some(data);
                }
                false
            }
            Err(e) => {
                // not back-pressure (serialisation, a dead DDS thread): rebuilding would not help
                self.health.failed += 1;
                let n = self.health.failed;
                if n <= 10 || n % 1000 == 0 {
                    log::error!("{}: publish failed (#{n}): {e}", self.topic);
                }
                false
            }
        }
    }
}

impl<T: RosMessage + Serialize> Repair for ResilientPublisher<T> {
    fn repair(&mut self, node: &mut Node) {
        if !self.stalled {
            return;
        }
        match topics::publisher_abs(node, &self.topic, &self.qos) {
            Ok(p) => {
                self.publisher = p;
                self.stalled = false;
                self.health.rebuilds += 1;
                log::warn!(
                    "{}: DDS refused a sample (8192 outstanding: a matched reader stopped \
                     acknowledging); replaced the writer (#{})",
                    self.topic,
                    self.health.rebuilds
                );
                if let Some(m) = self.pending.take() {
                    if self.publisher.publish(m).is_err() {
                        self.health.failed += 1;
                    }
                }
            }
            // stays stalled: the next repair tries again
            Err(e) => log::error!("{}: replacing a stalled writer failed: {e}", self.topic),
        }
    }

    fn health(&self) -> PublisherHealth {
        self.health
    }
}

#[cfg(test)]
mod tests {
    use super::PublisherHealth;

    #[test]
    fn health_sums_over_publishers() {
        let h = |failed, rebuilds| PublisherHealth { failed, rebuilds };
        assert_eq!(
            [h(1, 1), h(0, 0), h(3, 2)]
                .into_iter()
                .sum::<PublisherHealth>(),
            h(4, 3)
        );
        let kv = h(4, 3).key_values();
        assert_eq!(
            (kv[0].key.as_str(), kv[0].value.as_str()),
            ("failed_publishes", "4")
        );
        assert_eq!(
            (kv[1].key.as_str(), kv[1].value.as_str()),
            ("writer_rebuilds", "3")
        );
    }
}
