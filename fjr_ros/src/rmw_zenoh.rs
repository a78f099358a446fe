//! fjr's Zenoh publishers, on rmw_zenoh's wire protocol (its `docs/design.md`): the data key
//! `<domain>/<topic>/<dds type>/<type hash>`, a liveliness token
//! `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/MP/<enclave>/<ns>/<node>/<topic>/<type>/<hash>/<qos>`
//! for the graph, a CDR payload, and the attachment (sequence number, source timestamp, gid).
//!
//! Why not ros2-client's Zenoh publisher: it knows the REP-2016 type hash of a few types only
//! (`std_msgs/String`, the parameter and log types) and puts every other type on a placeholder
//! hash, which rmw_zenoh and zenoh-ros2-sdk subscribers, which subscribe with the real hash, never
//! match. fjr's messages carry their Jazzy hashes ([`fjr_msgs::RosMessage::DEFINITION`]), so fjr
//! publishes on the real key. Subscriptions to volatile topics stay ros2-client's: they subscribe
//! with a wildcard in the hash, and hear every publisher of the topic.
//!
//! A latched (transient-local) topic is published through zenoh-ext's `AdvancedPublisher` with a
//! cache of the topic's depth and a heartbeat, as rmw_zenoh does, so a late subscriber that asks
//! for history gets the last value; fjr's own subscriptions to such topics ask
//! ([`LatchedSubscription`]).

use fjr_msgs::RosMessage;
use ros2_client::qos::{Durability, History, Reliability};
use ros2_client::{MessageInfo, ReadError, ReadResult};
use ros2_client::{QosProfile, WriteError, WriteResult};
use serde::{de::DeserializeOwned, Serialize};
use std::hash::{Hash, Hasher};
use std::marker::PhantomData;
use std::sync::atomic::{AtomicI64, Ordering};
use zenoh::Wait;
use zenoh_ext::AdvancedPublisherBuilderExt;

/// Where a publisher's entity sits in the ROS graph: its session, node and entity.
#[derive(Debug, Clone)]
pub struct EntityIds {
    /// The domain (the first chunk of every key).
    pub domain: u16,
    /// The session's Zenoh id.
    pub zid: String,
    /// The node's id in the session (the id of its `NN` token).
    pub node_id: u64,
    /// The entity's id, unique in the node.
    pub entity_id: u64,
    /// The node's namespace (`/` for none).
    pub namespace: String,
    /// The node's base name.
    pub node: String,
}

/// rmw_zenoh's name mangling in liveliness tokens: `/` becomes `%` (an empty name is `%`).
pub fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".into()
    } else {
        name.replace('/', "%")
    }
}

/// The inverse of [`mangle`].
pub fn demangle(name: &str) -> String {
    name.replace('%', "/")
}

/// rmw_zenoh's compact QoS of a liveliness token,
/// `reliability:durability:history,depth:deadline:lifespan:liveliness,lease`, each field empty when
/// it is the default (reliable, volatile, keep-last, no deadline, no lifespan, automatic, no lease).
pub fn encode_qos(q: &QosProfile) -> String {
    let rel = match q.reliability {
        Reliability::Reliable { .. } => "",
        Reliability::BestEffort => "2",
    };
    let dur = match q.durability {
        Durability::Volatile => "",
        Durability::TransientLocal => "1",
    };
    let (hist, depth) = match q.history {
        History::KeepLast { depth } => ("", depth),
        History::KeepAll => ("2", 0),
    };
    format!("{rel}:{dur}:{hist},{depth}:,:,:,,")
}

/// The DDS type name of `M` (`pkg::msg::dds_::Name_`), the key's and the tokens' type chunk.
pub fn dds_type<M: RosMessage>() -> String {
    format!("{}::msg::dds_::{}_", M::PACKAGE, M::NAME)
}

/// The data key of `topic` (absolute) with type `dds_type` and hash `hash`.
pub fn topic_key(domain: u16, topic: &str, dds_type: &str, hash: &str) -> String {
    format!("{domain}/{}/{dds_type}/{hash}", topic.trim_matches('/'))
}

/// The liveliness token of a publisher.
pub fn publisher_token(
    ids: &EntityIds,
    topic: &str,
    dds_type: &str,
    hash: &str,
    qos: &str,
) -> String {
    entity_token("MP", ids, topic, dds_type, hash, qos)
}

/// The liveliness token of a subscription.
pub fn subscription_token(
    ids: &EntityIds,
    topic: &str,
    dds_type: &str,
    hash: &str,
    qos: &str,
) -> String {
    entity_token("MS", ids, topic, dds_type, hash, qos)
}

fn entity_token(
    kind: &str,
    ids: &EntityIds,
    topic: &str,
    dds_type: &str,
    hash: &str,
    qos: &str,
) -> String {
    format!(
        "@ros2_lv/{}/{}/{}/{}/{kind}/%/{}/{}/{}/{dds_type}/{hash}/{qos}",
        ids.domain,
        ids.zid,
        ids.node_id,
        ids.entity_id,
        mangle(&ids.namespace),
        mangle(&ids.node),
        mangle(topic),
    )
}

/// (identity, `rt` + topic, DDS type) of an rmw_zenoh publisher token
/// `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/MP/<enclave>/<ns>/<node>/<topic>/<type>/<hash>/<qos>`
/// (names with `/` as `%`); None for any other token.
pub fn parse_publisher_token(key: &str) -> Option<(String, String, String)> {
    let p: Vec<&str> = key.split('/').collect();
    if p.len() < 13 || p[0] != "@ros2_lv" || p[5] != "MP" {
        return None;
    }
    let ns = demangle(p[7]);
    let node = format!("{}/{}", ns.trim_end_matches('/'), demangle(p[8]));
    Some((
        format!("of the node {node} (session {}, entity {})", p[2], p[4]),
        format!("rt{}", demangle(p[9])),
        p[10].to_owned(),
    ))
}

/// A 16-byte gid from the token (distinct tokens, distinct gids; the same token, the same gid).
fn gid_of(token: &str) -> [u8; 16] {
    let half = |salt: u8| {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        salt.hash(&mut h);
        token.hash(&mut h);
        h.finish().to_le_bytes()
    };
    let mut g = [0u8; 16];
    g[..8].copy_from_slice(&half(0));
    g[8..].copy_from_slice(&half(1));
    g
}

/// rmw_zenoh's attachment: sequence number and source timestamp (i64, little-endian), then the
/// gid as a length-prefixed byte array (zenoh-ext's serialization: one varint byte, 16).
pub fn attachment(seq: i64, stamp_ns: i64, gid: &[u8; 16]) -> [u8; 33] {
    let mut a = [0u8; 33];
    a[..8].copy_from_slice(&seq.to_le_bytes());
    a[8..16].copy_from_slice(&stamp_ns.to_le_bytes());
    a[16] = 16;
    a[17..].copy_from_slice(gid);
    a
}

/// (sequence number, source timestamp, gid) of an [`attachment`]; None for any other layout.
pub fn parse_attachment(a: &[u8]) -> Option<(i64, i64, [u8; 16])> {
    if a.len() != 33 || a[16] != 16 {
        return None;
    }
    let i = |r: std::ops::Range<usize>| i64::from_le_bytes(a[r].try_into().unwrap_or_default());
    Some((i(0..8), i(8..16), a[17..].try_into().ok()?))
}

/// Period of a latched publisher's heartbeat (its last sequence number), by which a late
/// subscriber that has not got the held samples yet recovers them.
pub const LATCH_HEARTBEAT: std::time::Duration = std::time::Duration::from_secs(1);

enum Put {
    Plain(zenoh::pubsub::Publisher<'static>),
    Latched(zenoh_ext::AdvancedPublisher<'static>),
}

/// A publisher of `M` on rmw_zenoh's key for its type and Jazzy type hash, with its graph token.
pub struct ZenohPublisher<M> {
    put: Put,
    _token: zenoh::liveliness::LivelinessToken,
    gid: [u8; 16],
    seq: AtomicI64,
    _m: PhantomData<fn(M)>,
}

impl<M: RosMessage + Serialize> ZenohPublisher<M> {
    /// Declares the publisher on `topic` (absolute) of the node `ids` in `session`, offering `qos`.
    pub fn new(
        session: &zenoh::Session,
        ids: &EntityIds,
        topic: &str,
        qos: &QosProfile,
    ) -> zenoh::Result<Self> {
        let dds_type = dds_type::<M>();
        let hash = M::DEFINITION.type_hash;
        let key = topic_key(ids.domain, topic, &dds_type, hash);
        let token = publisher_token(ids, topic, &dds_type, hash, &encode_qos(qos));
        let latched = match (qos.durability, qos.history) {
            (Durability::TransientLocal, History::KeepLast { depth }) => session
                .declare_publisher(key.clone())
                .cache(zenoh_ext::CacheConfig::default().max_samples(depth.max(1)))
                // The last sequence number every second: a subscriber whose first query for the
                // history went unanswered (sent before its session reached this one) asks again.
                .sample_miss_detection(
                    zenoh_ext::MissDetectionConfig::default().heartbeat(LATCH_HEARTBEAT),
                )
                .publisher_detection()
                .wait()
                .map(Some)
                .unwrap_or_else(|e| {
                    // A session configured without timestamps cannot cache (zenoh-ext's rule).
                    log::warn!("{topic}: latched, but late subscribers get no history: {e}");
                    None
                }),
            _ => None,
        };
        let put = match latched {
            Some(p) => Put::Latched(p),
            None => Put::Plain(session.declare_publisher(key).wait()?),
        };
        Ok(Self {
            put,
            gid: gid_of(&token),
            _token: session.liveliness().declare_token(token).wait()?,
            seq: AtomicI64::new(0),
            _m: PhantomData,
        })
    }

    /// Publishes `msg`.
    pub fn publish(&self, msg: M) -> WriteResult<(), M> {
        let payload = match crate::cdr::encode(&msg) {
            Ok(p) => p,
            Err(e) => {
                return Err(WriteError::Serialization {
                    reason: e.to_string(),
                    data: msg,
                })
            }
        };
        let seq = self.seq.fetch_add(1, Ordering::Relaxed) + 1;
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as i64);
        let a = attachment(seq, stamp, &self.gid).to_vec();
        let r = match &self.put {
            Put::Plain(p) => p.put(payload).attachment(a).wait(),
            Put::Latched(p) => p.put(payload).attachment(a).wait(),
        };
        r.map_err(|e| WriteError::Middleware {
            reason: e.to_string(),
            data: msg,
        })
    }

    /// Its gid, as receivers see it in the attachment.
    pub fn gid(&self) -> ros2_client::Gid {
        ros2_client::Gid::from(self.gid)
    }
}

/// A subscription to a latched (transient-local) topic, as rmw_zenoh makes one: zenoh-ext's
/// `AdvancedSubscriber` asking every publisher's cache for its history (late publishers too), so a
/// subscriber started after the publisher still gets the last value. Live samples and history are
/// merged in publication order without duplicates (by the publisher's sequence numbers, or by the
/// samples' timestamps for a publisher without them). A query sent before the session reached
/// the publisher goes unanswered; the publisher's heartbeat ([`LATCH_HEARTBEAT`]) makes the
/// subscription ask again (without it, 2 of 8 `fjr record` runs started mid-run here missed the
/// held mode; with it, none of 14). Its graph token is rmw_zenoh's (`MS`). ros2-client's Zenoh
/// subscription has no history; fjr keeps it for volatile topics.
pub struct LatchedSubscription<M> {
    sub: zenoh_ext::AdvancedSubscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    _token: zenoh::liveliness::LivelinessToken,
    _m: PhantomData<fn() -> M>,
}

impl<M: RosMessage + DeserializeOwned> LatchedSubscription<M> {
    /// Declares the subscription on `topic` (absolute) of the node `ids` in `session`, asking for
    /// `qos` (its depth is the history asked of each publisher). Any type hash is heard, as
    /// ros2-client's subscriptions do.
    pub fn new(
        session: &zenoh::Session,
        ids: &EntityIds,
        topic: &str,
        qos: &QosProfile,
    ) -> zenoh::Result<Self> {
        use zenoh_ext::AdvancedSubscriberBuilderExt;
        let dds_type = dds_type::<M>();
        let depth = match qos.history {
            History::KeepLast { depth } => depth.max(1),
            History::KeepAll => usize::MAX,
        };
        let sub = session
            .declare_subscriber(topic_key(ids.domain, topic, &dds_type, "*"))
            .history(
                zenoh_ext::HistoryConfig::default()
                    .detect_late_publishers()
                    .max_samples(depth),
            )
            .recovery(zenoh_ext::RecoveryConfig::default().heartbeat())
            .subscriber_detection()
            .wait()?;
        let token = subscription_token(
            ids,
            topic,
            &dds_type,
            M::DEFINITION.type_hash,
            &encode_qos(qos),
        );
        Ok(Self {
            sub,
            _token: session.liveliness().declare_token(token).wait()?,
            _m: PhantomData,
        })
    }
}

impl<M: DeserializeOwned> LatchedSubscription<M> {
    fn decode(s: &zenoh::sample::Sample) -> ReadResult<(M, MessageInfo)> {
        let msg = crate::cdr::decode(&s.payload().to_bytes())
            .map_err(|reason| ReadError::Deserialization { reason })?;
        let info = match s.attachment() {
            Some(a) => {
                let (seq, stamp, gid) =
                    parse_attachment(&a.to_bytes()).ok_or(ReadError::Malformed)?;
                MessageInfo::new(
                    None,
                    Some(ros2_client::ROSTime::from_nanos(stamp)),
                    seq,
                    ros2_client::Gid::from(gid),
                    None,
                )
            }
            None => MessageInfo::new(None, None, 0, ros2_client::Gid::default(), None),
        };
        Ok((msg, info))
    }

    /// The next sample, when it arrives.
    pub async fn async_take(&self) -> ReadResult<(M, MessageInfo)> {
        let s = self.sub.recv_async().await.map_err(|_| ReadError::Closed)?;
        Self::decode(&s)
    }

    /// The next pending sample without blocking; `Ok(None)` when there is none.
    pub fn try_take(&self) -> ReadResult<Option<(M, MessageInfo)>> {
        match self.sub.try_recv() {
            Ok(Some(s)) => Self::decode(&s).map(Some),
            Ok(None) => Ok(None),
            Err(_) => Err(ReadError::Closed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::context::{latched_qos, state_qos};

    #[test]
    fn keys_tokens_and_qos_as_rmw_zenoh_writes_them() {
        let ids = EntityIds {
            domain: 3,
            zid: "aac3178e146ba6f1fc6e6a4085e77f21".into(),
            node_id: 0,
            entity_id: 7,
            namespace: "/robot1".into(),
            node: "fjr_plant_node".into(),
        };
        let ty = "sensor_msgs::msg::dds_::JointState_";
        let h = fjr_msgs::JointState::DEFINITION.type_hash;
        assert_eq!(dds_type::<fjr_msgs::JointState>(), ty);
        assert_eq!(
            topic_key(3, "/robot1/joint_states", ty, h),
            format!("3/robot1/joint_states/{ty}/{h}")
        );
        assert_eq!(encode_qos(&state_qos()), "::,10:,:,:,,");
        assert_eq!(encode_qos(&latched_qos()), ":1:,1:,:,:,,");
        assert_eq!(
            publisher_token(&ids, "/robot1/joint_states", ty, h, "::,10:,:,:,,"),
            format!(
                "@ros2_lv/3/aac3178e146ba6f1fc6e6a4085e77f21/0/7/MP/%/%robot1/fjr_plant_node/\
                 %robot1%joint_states/{ty}/{h}/::,10:,:,:,,"
            )
        );
        assert_eq!(mangle("/"), "%");
    }

    #[test]
    fn publisher_tokens_parse_to_their_node_topic_and_type() {
        let key = "@ros2_lv/7/0123abcd/2/9/MP/%/%robot1/pusher/%robot1%fjr%torque_cmd/\
                   std_msgs::msg::dds_::String_/RIHS01_df66/::,10:,:,:,,";
        let (who, topic, ty) = parse_publisher_token(key).unwrap();
        assert_eq!(topic, "rt/robot1/fjr/torque_cmd");
        assert_eq!(ty, "std_msgs::msg::dds_::String_");
        assert!(
            who.contains("/robot1/pusher") && who.contains("0123abcd"),
            "{who}"
        );
        let root =
            "@ros2_lv/7/z/0/4/MP/%/%/n/%joint_states/sensor_msgs::msg::dds_::JointState_/h/q";
        assert!(parse_publisher_token(root).unwrap().0.contains("node /n "));
        // other entities, and other shapes, are not publishers
        assert!(parse_publisher_token(&key.replace("/MP/", "/MS/")).is_none());
        assert!(parse_publisher_token("@ros2_lv/7/z/0/0/NN/%/%/n").is_none());
        assert!(parse_publisher_token("7/joint_states/x/y").is_none());
    }

    #[test]
    fn payloads_and_attachments_read_back() {
        let m = fjr_msgs::StringMsg::from("mode");
        let back: fjr_msgs::StringMsg =
            crate::cdr::decode(&crate::cdr::encode(&m).unwrap()).unwrap();
        assert_eq!(back.data, "mode");
        // big-endian (CDR_BE): the length the other way round
        let be = [0, 0, 0, 0, 0, 0, 0, 3, b'h', b'i', 0];
        assert_eq!(
            crate::cdr::decode::<fjr_msgs::StringMsg>(&be).unwrap().data,
            "hi"
        );
        assert!(crate::cdr::decode::<fjr_msgs::StringMsg>(&[0, 1]).is_err());
        let a = attachment(-5, 42, &[7; 16]);
        assert_eq!(parse_attachment(&a), Some((-5, 42, [7; 16])));
        assert_eq!(parse_attachment(&a[..32]), None);
    }

    #[test]
    fn attachment_layout_and_payload_header() {
        let a = attachment(7, 0x0102_0304_0506_0708, &[0xab; 16]);
        assert_eq!(&a[..8], &7i64.to_le_bytes());
        assert_eq!(&a[8..16], &0x0102_0304_0506_0708i64.to_le_bytes());
        assert_eq!(a[16], 16);
        assert_eq!(&a[17..], &[0xab; 16]);
        let p = crate::cdr::encode(&fjr_msgs::StringMsg::from("hi")).unwrap();
        // header, then the string: length 3 (with the NUL), "hi\0"
        assert_eq!(p, [0, 1, 0, 0, 3, 0, 0, 0, b'h', b'i', 0]);
        assert_ne!(gid_of("a"), gid_of("b"));
        assert_eq!(gid_of("a"), gid_of("a"));
    }
}
