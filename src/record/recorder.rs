//! The recording loop: which topics ([`select_topics`], [`validate`]), the subscriptions (one per
//! topic, [`subscription_qos`]), and [`record`], which writes what arrives until the duration or
//! a stop signal.

use fjr_ros::catalogue::{self, FjrMessage, KindVisitor};
use fjr_ros::context::{ToolNode, ToolNodeError};
use fjr_ros::mw::Node;
use fjr_ros::names::{NameError, NodeIdentity};
use fjr_ros::ros_args::RosArgs;
use fjr_ros::topics::{self, TopicError};
use futures::stream::{self, LocalBoxStream, StreamExt};
use ros2_client::qos::History;
use ros2_client::QosProfile;
use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use tokio::sync::watch;

use super::metadata::RecordSummary;
use super::schema::to_cdr;
use super::writer::{BagError, BagWriter};
use super::TopicInfo;

/// Why a recording failed or did not start.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// `--duration` is not a positive time.
    #[error("--duration {0}: must be finite and > 0")]
    Duration(f64),
    /// `--output` names no folder.
    #[error("--output '{}': not a folder name", .0.display())]
    OutputName(PathBuf),
    /// `--output` exists and is not an empty folder.
    #[error("--output {}: already exists (rosbag2 never overwrites a bag)", .0.display())]
    OutputExists(PathBuf),
    /// `--namespace` breaks the ROS 2 rules.
    #[error("--namespace {namespace}")]
    Namespace {
        /// As given.
        namespace: String,
        /// The rule it breaks.
        source: NameError,
    },
    /// `--topics` names a topic that is not an fjr topic.
    #[error("--topics: unknown topic '{name}' (fjr topics: {known})")]
    UnknownTopic {
        /// As given.
        name: String,
        /// The recordable topics, comma-separated.
        known: String,
    },
    /// A topic's name does not resolve in the namespace.
    #[error("topic {topic}")]
    TopicName {
        /// The fjr name.
        topic: &'static str,
        /// Why.
        source: NameError,
    },
    /// The recorder's context or node.
    #[error("the recorder node")]
    Node(#[source] ToolNodeError),
    /// A subscription.
    #[error("subscribing to {topic}")]
    Subscribe {
        /// The fjr name.
        topic: &'static str,
        /// Cause.
        source: TopicError,
    },
    /// Writing the bag.
    #[error(transparent)]
    Bag(#[from] BagError),
}

impl RecordError {
    /// Whether this is a bad argument (or `ROS_DOMAIN_ID`), found before anything was created.
    pub fn is_bad_argument(&self) -> bool {
        matches!(
            self,
            Self::Duration(_)
                | Self::OutputName(_)
                | Self::OutputExists(_)
                | Self::Namespace { .. }
                | Self::UnknownTopic { .. }
                | Self::TopicName { .. }
        ) || matches!(self, Self::Node(ToolNodeError::Context(e)) if e.is_bad_config())
    }
}

/// The recorder's node name.
pub const NODE_NAME: &str = "fjr_recorder";

/// Reader-side history depth of the stream subscriptions. A lockstep run publishes about seven
/// thousand samples per second per topic; with rosbag2's depth 10, a moment in which the recorder
/// is not scheduled (2 cores, three busy processes) overwrote unread samples, and with 1000
/// (0.14 s of lockstep) a CI-like full test run still lost 67 of 7797 joint_states once. 10000
/// holds about 1.4 s: at most some 30 MB over all topics.
pub const READER_DEPTH: usize = 10_000;

/// The QoS the recorder subscribes to `topic` with, always with a deep reader queue
/// ([`READER_DEPTH`]): for a latched topic the publishers' reliability and durability (so its value
/// is recorded even when it was published before the recorder started), otherwise reliable and
/// volatile like [`fjr_ros::context::state_qos`]; `/clock` too, reliable (its publisher offers
/// reliable). The latch's depth too: its writer keeps one sample for late joiners, but live
/// changes can come faster than the recorder reads (transition and compliance 1 ms apart), and a
/// reader of depth 1 would drop one (a full test run lost two mode changes that way).
pub fn subscription_qos(topic: &TopicInfo) -> QosProfile {
    let deep = History::KeepLast {
        depth: READER_DEPTH,
    };
    if topic.latched() {
        topic.offered_qos().history(deep)
    } else {
        fjr_ros::context::state_qos().history(deep)
    }
}

/// The catalogue entries named in `names` (fjr names as in [`catalogue::RECORDED`], with or
/// without a leading `/` for the relative ones, as [`catalogue::find`] takes them), in the order
/// given, without duplicates; all of them when `names` is empty.
pub fn select_topics(names: &[String]) -> Result<Vec<TopicInfo>, RecordError> {
    let all = &catalogue::RECORDED;
    if names.is_empty() {
        return Ok(all.to_vec());
    }
    let mut out: Vec<TopicInfo> = Vec::new();
    for n in names {
        let spec = catalogue::find(n)
            .filter(|t| all.contains(t))
            .ok_or_else(|| RecordError::UnknownTopic {
                name: n.clone(),
                known: all.iter().map(|t| t.name).collect::<Vec<_>>().join(", "),
            })?;
        if !out.iter().any(|t| t.name == spec.name) {
            out.push(*spec);
        }
    }
    Ok(out)
}

/// What to record.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// The bag folder to create.
    pub output: PathBuf,
    /// Stop after this much wall time \[s\] (None: until the stop signal).
    pub duration: Option<f64>,
    /// Namespace relative topic names resolve in (that of the fjr nodes).
    pub namespace: String,
    /// Topics to record (empty: all of [`catalogue::RECORDED`]).
    pub topics: Vec<String>,
    /// DDS domain (None: `ROS_DOMAIN_ID`).
    pub domain: Option<u16>,
}

/// Checks the options before anything is created; every error is a bad argument.
pub fn validate(
    opts: &RecordOptions,
) -> Result<(NodeIdentity, Vec<(TopicInfo, String)>), RecordError> {
    if let Some(d) = opts.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(RecordError::Duration(d));
        }
    }
    let out = &opts.output;
    if out.as_os_str().is_empty() || out.file_name().is_none() {
        return Err(RecordError::OutputName(out.clone()));
    }
    if out.exists() {
        let empty_dir =
            out.is_dir() && std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_none());
        if !empty_dir {
            return Err(RecordError::OutputExists(out.clone()));
        }
    }
    let ns = fjr_ros::names::absolute_namespace(&opts.namespace);
    let id = NodeIdentity::from_args(&RosArgs::default(), NODE_NAME, &ns).map_err(|source| {
        RecordError::Namespace {
            namespace: opts.namespace.clone(),
            source,
        }
    })?;
    let specs = select_topics(&opts.topics)?;
    let mut resolved = Vec::new();
    for s in specs {
        let abs = id
            .resolve(s.name)
            .map_err(|source| RecordError::TopicName {
                topic: s.name,
                source,
            })?;
        resolved.push((s, abs));
    }
    Ok((id, resolved))
}

/// Why a received sample could not be recorded (it is counted and logged, not fatal).
#[derive(Debug, thiserror::Error)]
enum SampleError {
    /// ros2-client could not take it.
    #[error("reading: {0:?}")]
    Read(ros2_client::ReadError),
    /// cdr-encoding could not serialize it again.
    #[error("re-serializing: {0}")]
    Cdr(cdr_encoding::Error),
}

/// One received sample: topic index, and its CDR bytes or why it could not be had.
type Received = (usize, Result<Vec<u8>, SampleError>);

/// Subscribes to one topic with its wire type and turns the subscription into a stream of
/// serialized samples (the stream owns the subscription: dropping it unsubscribes).
struct Subscribe<'a> {
    node: &'a mut Node,
    id: &'a NodeIdentity,
    idx: usize,
    topic: &'a TopicInfo,
}

impl KindVisitor for Subscribe<'_> {
    type Output = Result<LocalBoxStream<'static, Received>, RecordError>;

    fn visit<M: FjrMessage>(self) -> Self::Output {
        let qos = subscription_qos(self.topic);
        let sub = topics::subscription::<M>(self.node, self.id, self.topic.name, &qos).map_err(
            |source| RecordError::Subscribe {
                topic: self.topic.name,
                source,
            },
        )?;
        let idx = self.idx;
        Ok(stream::unfold(sub, move |sub| async move {
            let r = match sub.async_take().await {
                Ok((msg, _info)) => to_cdr(&msg).map_err(SampleError::Cdr),
                Err(e) => Err(SampleError::Read(e)),
            };
            Some(((idx, r), sub))
        })
        .boxed_local())
    }
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos().min(u64::MAX as u128) as u64)
}

/// Records until `opts.duration` of wall time has passed or `stop` turns true, then closes the bag.
///
/// `on_ready` is called once every subscription exists (before any message is taken).
pub async fn record(
    opts: &RecordOptions,
    mut stop: watch::Receiver<bool>,
    on_ready: impl FnOnce(&RecordSummary),
) -> Result<RecordSummary, RecordError> {
    let (id, resolved) = validate(opts)?;
    let mut tool = ToolNode::new(opts.domain, &id).map_err(RecordError::Node)?;
    let mut streams: Vec<LocalBoxStream<'static, Received>> = Vec::new();
    for (idx, (topic, _)) in resolved.iter().enumerate() {
        let subscribe = Subscribe {
            node: &mut tool.node,
            id: &id,
            idx,
            topic,
        };
        streams.push(topic.kind.visit(subscribe)?);
    }
    let mut bag = BagWriter::create(&opts.output, &resolved)?;
    on_ready(bag.summary());

    let mut merged = stream::select_all(streams);
    let deadline = opts
        .duration
        .map(|d| Instant::now() + Duration::from_secs_f64(d));
    let mut first_error: Option<BagError> = None;
    loop {
        if *stop.borrow() {
            break;
        }
        let until_deadline = async {
            match deadline {
                Some(d) => tokio::time::sleep_until(d.into()).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            item = merged.next() => match item {
                Some((idx, Ok(bytes))) => {
                    if let Err(e) = bag.write(idx, now_ns(), &bytes) {
                        first_error = Some(e);
                        break;
                    }
                }
                Some((idx, Err(e))) => {
                    bag.drop_one();
                    log::warn!("{}: message not recorded: {e}", resolved[idx].1);
                }
                None => break,
            },
            _ = until_deadline => break,
            r = stop.changed() => if r.is_err() { break },
        }
    }
    // Endpoints before the node, the node before the context (avoids shutdown errors).
    drop(merged);
    drop(tool);
    let summary = bag.finish();
    match first_error {
        Some(e) => Err(e.into()),
        None => Ok(summary?),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fjr_ros::context::{latched_qos, state_qos};
    use ros2_client::qos::Durability;

    #[test]
    fn topics_are_selected_by_fjr_name() {
        assert_eq!(select_topics(&[]).unwrap().len(), catalogue::RECORDED.len());
        let t = select_topics(&[
            "/joint_states".into(),
            "diagnostics".into(),
            "joint_states".into(),
        ])
        .unwrap();
        assert_eq!(
            t.iter().map(|t| t.name).collect::<Vec<_>>(),
            ["joint_states", "/diagnostics"]
        );
        assert!(select_topics(&["nope".into()]).is_err());
    }

    #[test]
    fn subscriptions_are_deep_and_the_latch_keeps_its_durability() {
        let latch = subscription_qos(&catalogue::CONTROLLER_MODE);
        assert_eq!(
            (latch.durability, latch.reliability),
            (latched_qos().durability, latched_qos().reliability)
        );
        for t in catalogue::RECORDED.iter() {
            let q = subscription_qos(t);
            assert_eq!(
                q.history,
                History::KeepLast {
                    depth: READER_DEPTH
                },
                "{}",
                t.name
            );
            let durability = if t.latched() {
                Durability::TransientLocal
            } else {
                Durability::Volatile
            };
            assert_eq!(q.durability, durability, "{}", t.name);
            assert_eq!(q.reliability, state_qos().reliability);
        }
    }

    #[test]
    fn options_are_validated() {
        let base = RecordOptions {
            output: std::env::temp_dir().join("fjr_record_unit_never_created"),
            duration: Some(1.0),
            namespace: "/robot".into(),
            topics: vec![],
            domain: None,
        };
        let (_, r) = validate(&base).unwrap();
        assert_eq!(r[0].1, "/robot/joint_states");
        assert_eq!(r[7].1, "/diagnostics");
        for bad in [Some(0.0), Some(f64::NAN), Some(-1.0)] {
            assert!(validate(&RecordOptions {
                duration: bad,
                ..base.clone()
            })
            .is_err());
        }
        assert!(validate(&RecordOptions {
            namespace: "/1x".into(),
            ..base.clone()
        })
        .is_err());
        assert!(validate(&RecordOptions {
            output: std::env::temp_dir(),
            ..base
        })
        .is_err());
    }
}
