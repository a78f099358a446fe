//! `fjr record`: a native rosbag2 recorder for the fjr topics, writing a Jazzy-style MCAP bag.
//!
//! The bag is a folder `DIR/` holding `DIR_0.mcap` (named after the folder, as rosbag2 does) and
//! `metadata.yaml` (rosbag2 bagfile version 9, storage `mcap`), so `ros2 bag info/play` and the
//! `rosbags` / `mcap` Python packages read it without any fjr code.
//!
//! How a message gets into the bag:
//! 1. ros2-client deserializes each received sample into the wire struct of `fjr_msgs` (serde, fields
//!    in `.msg` order);
//! 2. [`to_cdr`] serializes it again with `cdr-encoding` (the serializer RustDDS itself uses),
//!    little-endian, behind the 4-byte encapsulation header `00 01 00 00` (CDR_LE): the layout of the
//!    serialized message that rclpy hands out with `raw=True` and that rosbag2 stores;
//! 3. the bytes are written to the topic's MCAP channel with `log_time = publish_time =` the wall-clock
//!    receive time in ns (the recorder's ROS time: it never uses sim time).
//!
//! MCAP layout, as rosbag2's `rosbag2_storage_mcap` writes it: profile `ros2`; one schema per message
//! type, named `pkg/msg/Type`, encoding `ros2msg`, data = the type's `.msg` definition followed by
//! each dependency after a line of 80 `=` and `MSG: pkg/Type` ([`MsgKind::definition`]); one
//! channel per topic with message encoding `cdr` and metadata `offered_qos_profiles` (a YAML list)
//! and `topic_type_hash` (REP-2011 `RIHS01_…`); and a `rosbag2` metadata record holding the same
//! `serialized_metadata` as `metadata.yaml`.
//!
//! Subscriptions: reliable, volatile, keep-last [`READER_DEPTH`] for the streams (fjr publishes them
//! reliable, see [`state_qos`]); reliable, transient-local, keep-last 1 for `fjr/controller/mode`, so its latched
//! value is recorded even when it was published before the recorder started. The QoS written as
//! `offered_qos_profiles` is the profile the fjr nodes publish each topic with, which is what
//! `ros2 bag play` re-offers (so the mode topic is replayed latched).

use anyhow::{anyhow, Context as _, Result};
use byteorder::LittleEndian;
use fjr_msgs::{
    Clock, DiagnosticArray, Float64MultiArray, JointState, RosMessage, StringMsg, WrenchStamped,
};
use fjr_ros::context::{clock_publisher_qos, latched_qos, state_qos};
use fjr_ros::names::NodeIdentity;
use fjr_ros::ros_args::RosArgs;
use fjr_ros::topics;
use futures::stream::{self, LocalBoxStream, StreamExt};
use ros2_client::qos::{Durability, History, Reliability};
use ros2_client::{Node, QosProfile};
use serde::{de::DeserializeOwned, Serialize};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use tokio::sync::watch;

/// The recorder's node name.
pub const NODE_NAME: &str = "fjr_recorder";

/// The CDR encapsulation header for little-endian plain CDR (`CDR_LE`, representation id 0x0001,
/// options 0), as in every serialized ROS 2 message.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Reader-side history depth of the stream subscriptions. A lockstep run publishes about seven
/// thousand samples per second per topic; with rosbag2's depth 10, a moment in which the recorder
/// is not scheduled (2 cores, three busy processes) overwrote unread samples, and with 1000
/// (0.14 s of lockstep) a CI-like full test run still lost 67 of 7797 joint_states once. 10000
/// holds about 1.4 s: at most some 30 MB over all topics.
pub const READER_DEPTH: usize = 10_000;

/// A line of 80 `=`, the separator rosbag2 puts between a type and each of its dependencies.
const SEP: &str =
    "================================================================================";

// ---- Message definitions (ROS 2 Jazzy `.msg` files, comments dropped, constants kept) ----

const TIME_MSG: &str = "int32 sec\nuint32 nanosec\n";
const HEADER_MSG: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const JOINT_STATE_MSG: &str = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n";
const WRENCH_STAMPED_MSG: &str = "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n";
const WRENCH_MSG: &str = "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n";
const VECTOR3_MSG: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const STRING_MSG: &str = "string data\n";
const FLOAT64_MULTI_ARRAY_MSG: &str = "std_msgs/MultiArrayLayout layout\nfloat64[] data\n";
const MULTI_ARRAY_LAYOUT_MSG: &str = "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n";
const MULTI_ARRAY_DIMENSION_MSG: &str = "string label\nuint32 size\nuint32 stride\n";
const DIAGNOSTIC_ARRAY_MSG: &str =
    "std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n";
/// The level constants are part of the type (they change its hash), so they are kept.
const DIAGNOSTIC_STATUS_MSG: &str = "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\ndiagnostic_msgs/KeyValue[] values\n";
const KEY_VALUE_MSG: &str = "string key\nstring value\n";
const CLOCK_MSG: &str = "builtin_interfaces/Time clock\n";

/// The message types fjr publishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MsgKind {
    /// `sensor_msgs/msg/JointState`
    JointState,
    /// `geometry_msgs/msg/WrenchStamped`
    WrenchStamped,
    /// `std_msgs/msg/String`
    String,
    /// `std_msgs/msg/Float64MultiArray`
    Float64MultiArray,
    /// `diagnostic_msgs/msg/DiagnosticArray`
    DiagnosticArray,
    /// `rosgraph_msgs/msg/Clock`
    Clock,
}

impl MsgKind {
    /// Every kind, once.
    pub const ALL: [MsgKind; 6] = [
        MsgKind::JointState,
        MsgKind::WrenchStamped,
        MsgKind::String,
        MsgKind::Float64MultiArray,
        MsgKind::DiagnosticArray,
        MsgKind::Clock,
    ];

    /// `pkg/msg/Type`, from the wire struct's [`RosMessage`] names.
    pub fn type_name(self) -> String {
        match self {
            MsgKind::JointState => JointState::ros_type_name(),
            MsgKind::WrenchStamped => WrenchStamped::ros_type_name(),
            MsgKind::String => StringMsg::ros_type_name(),
            MsgKind::Float64MultiArray => Float64MultiArray::ros_type_name(),
            MsgKind::DiagnosticArray => DiagnosticArray::ros_type_name(),
            MsgKind::Clock => Clock::ros_type_name(),
        }
    }

    /// The type's own `.msg` text and its dependencies `(pkg/Type, .msg text)`, depth first in
    /// order of first use (rosbag2's order).
    fn parts(self) -> (&'static str, &'static [(&'static str, &'static str)]) {
        const HDR: [(&str, &str); 2] = [
            ("std_msgs/Header", HEADER_MSG),
            ("builtin_interfaces/Time", TIME_MSG),
        ];
        match self {
            MsgKind::JointState => (JOINT_STATE_MSG, &HDR),
            MsgKind::WrenchStamped => (
                WRENCH_STAMPED_MSG,
                &[
                    HDR[0],
                    HDR[1],
                    ("geometry_msgs/Wrench", WRENCH_MSG),
                    ("geometry_msgs/Vector3", VECTOR3_MSG),
                ],
            ),
            MsgKind::String => (STRING_MSG, &[]),
            MsgKind::Float64MultiArray => (
                FLOAT64_MULTI_ARRAY_MSG,
                &[
                    ("std_msgs/MultiArrayLayout", MULTI_ARRAY_LAYOUT_MSG),
                    ("std_msgs/MultiArrayDimension", MULTI_ARRAY_DIMENSION_MSG),
                ],
            ),
            MsgKind::DiagnosticArray => (
                DIAGNOSTIC_ARRAY_MSG,
                &[
                    HDR[0],
                    HDR[1],
                    ("diagnostic_msgs/DiagnosticStatus", DIAGNOSTIC_STATUS_MSG),
                    ("diagnostic_msgs/KeyValue", KEY_VALUE_MSG),
                ],
            ),
            MsgKind::Clock => (CLOCK_MSG, &[("builtin_interfaces/Time", TIME_MSG)]),
        }
    }

    /// The MCAP `ros2msg` schema text: the definition, then per dependency a line of 80 `=`, a line
    /// `MSG: pkg/Type` and its definition.
    pub fn definition(self) -> String {
        let (own, deps) = self.parts();
        let mut s = own.to_string();
        for (name, text) in deps {
            s.push_str(SEP);
            s.push_str("\nMSG: ");
            s.push_str(name);
            s.push('\n');
            s.push_str(text);
        }
        s
    }

    /// The Jazzy type description hash (REP-2011 RIHS01) of the type.
    pub fn type_hash(self) -> &'static str {
        match self {
            MsgKind::JointState => {
                "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
            }
            MsgKind::WrenchStamped => {
                "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77"
            }
            MsgKind::String => {
                "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
            }
            MsgKind::Float64MultiArray => {
                "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f"
            }
            MsgKind::DiagnosticArray => {
                "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e"
            }
            MsgKind::Clock => {
                "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564"
            }
        }
    }
}

/// One recordable fjr topic.
#[derive(Debug, Clone, Copy)]
pub struct TopicSpec {
    /// The name as fjr's nodes use it (relative names resolve in the recorder's namespace).
    pub name: &'static str,
    /// Its type.
    pub kind: MsgKind,
}

impl TopicSpec {
    /// Latched (transient-local) topic?
    pub fn latched(&self) -> bool {
        self.name == "fjr/controller/mode"
    }

    /// The QoS the recorder subscribes with: the publishers' reliability and durability, with a
    /// deep reader queue ([`READER_DEPTH`]) on the streams.
    pub fn subscription_qos(&self) -> QosProfile {
        if self.latched() {
            latched_qos()
        } else {
            state_qos().history(History::KeepLast {
                depth: READER_DEPTH,
            })
        }
    }

    /// The QoS the fjr node publishes this topic with (the bag's `offered_qos_profiles`).
    pub fn offered_qos(&self) -> QosProfile {
        match (self.latched(), self.name) {
            (true, _) => latched_qos(),
            (false, "/clock") => clock_publisher_qos(),
            _ => state_qos(),
        }
    }
}

/// Every fjr topic, in recording order.
pub const FJR_TOPICS: [TopicSpec; 9] = [
    TopicSpec {
        name: "joint_states",
        kind: MsgKind::JointState,
    },
    TopicSpec {
        name: "motor_states",
        kind: MsgKind::JointState,
    },
    TopicSpec {
        name: "fjr/wrench",
        kind: MsgKind::WrenchStamped,
    },
    TopicSpec {
        name: "fjr/wrench_cmd",
        kind: MsgKind::WrenchStamped,
    },
    TopicSpec {
        name: "fjr/torque_cmd",
        kind: MsgKind::JointState,
    },
    TopicSpec {
        name: "fjr/controller/mode",
        kind: MsgKind::String,
    },
    TopicSpec {
        name: "fjr/controller/state",
        kind: MsgKind::Float64MultiArray,
    },
    TopicSpec {
        name: "/diagnostics",
        kind: MsgKind::DiagnosticArray,
    },
    TopicSpec {
        name: "/clock",
        kind: MsgKind::Clock,
    },
];

/// The topic specs named in `names` (fjr names as in [`FJR_TOPICS`], with or without a leading `/`
/// for the relative ones), in the order given, without duplicates; all of them when `names` is empty.
pub fn select_topics(names: &[String]) -> Result<Vec<TopicSpec>, String> {
    if names.is_empty() {
        return Ok(FJR_TOPICS.to_vec());
    }
    let mut out: Vec<TopicSpec> = Vec::new();
    for n in names {
        let spec = FJR_TOPICS
            .iter()
            .find(|t| t.name == n || t.name.trim_start_matches('/') == n.trim_start_matches('/'))
            .ok_or_else(|| {
                let known: Vec<&str> = FJR_TOPICS.iter().map(|t| t.name).collect();
                format!(
                    "--topics: unknown topic '{n}' (fjr topics: {})",
                    known.join(", ")
                )
            })?;
        if !out.iter().any(|t| t.name == spec.name) {
            out.push(*spec);
        }
    }
    Ok(out)
}

/// Serializes a message as it travels on the wire and as rosbag2 stores it: [`CDR_LE_HEADER`],
/// little-endian CDR, then zero bytes up to a multiple of 4.
///
/// The final padding is what RustDDS appends to every DATA payload (RTPS submessages are 4-byte
/// aligned) and what an rclpy `raw=True` subscription to an fjr topic hands out, so the bag holds
/// the bytes a `ros2 bag record` of the same topic would. CDR readers ignore it (rosbags'
/// `serialize_cdr` and rclpy's `serialize_message` leave it out).
pub fn to_cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>, cdr_encoding::Error> {
    let mut buf = Vec::with_capacity(128);
    buf.extend_from_slice(&CDR_LE_HEADER);
    // Alignment in CDR is relative to the start of the body, i.e. after the header: the
    // serializer counts from its own start, which is exactly that.
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut buf, msg)?;
    buf.resize(buf.len().next_multiple_of(4), 0);
    Ok(buf)
}

// ---- QoS and metadata as YAML ----

fn history_yaml(h: &History) -> (&'static str, usize) {
    match h {
        History::KeepLast { depth } => ("keep_last", *depth),
        History::KeepAll => ("keep_all", 0),
    }
}

/// One QoS profile as a rosbag2 YAML list item, every line prefixed by `indent`.
///
/// Field names and enum spellings are those of rosbag2 Jazzy (and `rosbags`' version-9 writer);
/// deadline, lifespan and lease duration are 0 (= the default, unlimited), liveliness automatic.
pub fn qos_yaml(q: &QosProfile, indent: &str) -> String {
    let (history, depth) = history_yaml(&q.history);
    let reliability = match q.reliability {
        Reliability::Reliable { .. } => "reliable",
        Reliability::BestEffort => "best_effort",
    };
    let durability = match q.durability {
        Durability::Volatile => "volatile",
        Durability::TransientLocal => "transient_local",
    };
    let zero = |name: &str| format!("{indent}  {name}:\n{indent}    sec: 0\n{indent}    nsec: 0\n");
    let mut s = format!("{indent}- history: {history}\n{indent}  depth: {depth}\n");
    s.push_str(&format!("{indent}  reliability: {reliability}\n"));
    s.push_str(&format!("{indent}  durability: {durability}\n"));
    s.push_str(&zero("deadline"));
    s.push_str(&zero("lifespan"));
    s.push_str(&format!("{indent}  liveliness: automatic\n"));
    s.push_str(&zero("liveliness_lease_duration"));
    s.push_str(&format!(
        "{indent}  avoid_ros_namespace_conventions: false\n"
    ));
    s
}

/// What was recorded on one topic.
#[derive(Debug, Clone)]
pub struct TopicRecord {
    /// Absolute topic name.
    pub topic: String,
    /// Its spec.
    pub spec: TopicSpec,
    /// MCAP channel id.
    pub channel: u16,
    /// Messages written.
    pub count: u64,
}

/// The result of a recording.
#[derive(Debug, Clone)]
pub struct RecordSummary {
    /// The bag folder.
    pub bag: PathBuf,
    /// The `.mcap` file.
    pub mcap: PathBuf,
    /// Per topic, in recording order.
    pub topics: Vec<TopicRecord>,
    /// Receive time of the first message \[ns since the epoch\] (0 if none).
    pub start_ns: u64,
    /// Receive time of the last message \[ns\].
    pub end_ns: u64,
    /// Messages that could not be read or re-serialized (not in the bag).
    pub dropped: u64,
}

impl RecordSummary {
    /// All messages written.
    pub fn message_count(&self) -> u64 {
        self.topics.iter().map(|t| t.count).sum()
    }

    /// Bag duration \[ns\].
    pub fn duration_ns(&self) -> u64 {
        self.end_ns.saturating_sub(self.start_ns)
    }

    /// The body of `metadata.yaml` under `rosbag2_bagfile_information:` (also the MCAP
    /// `serialized_metadata`), with every line prefixed by `indent`.
    fn metadata_body(&self, indent: &str) -> String {
        let i = indent;
        let file = self
            .mcap
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let (start, dur, n) = (self.start_ns, self.duration_ns(), self.message_count());
        let mut s = format!("{i}version: 9\n{i}storage_identifier: mcap\n");
        s.push_str(&format!("{i}duration:\n{i}  nanoseconds: {dur}\n"));
        s.push_str(&format!(
            "{i}starting_time:\n{i}  nanoseconds_since_epoch: {start}\n"
        ));
        s.push_str(&format!("{i}message_count: {n}\n"));
        if self.topics.is_empty() {
            s.push_str(&format!("{i}topics_with_message_count: []\n"));
        } else {
            s.push_str(&format!("{i}topics_with_message_count:\n"));
        }
        for t in &self.topics {
            s.push_str(&format!("{i}  - topic_metadata:\n"));
            s.push_str(&format!("{i}      name: {}\n", t.topic));
            s.push_str(&format!("{i}      type: {}\n", t.spec.kind.type_name()));
            s.push_str(&format!("{i}      serialization_format: cdr\n"));
            s.push_str(&format!("{i}      offered_qos_profiles:\n"));
            s.push_str(&qos_yaml(&t.spec.offered_qos(), &format!("{i}        ")));
            s.push_str(&format!(
                "{i}      type_description_hash: {}\n",
                t.spec.kind.type_hash()
            ));
            s.push_str(&format!("{i}    message_count: {}\n", t.count));
        }
        s.push_str(&format!(
            "{i}compression_format: \"\"\n{i}compression_mode: \"\"\n"
        ));
        s.push_str(&format!("{i}relative_file_paths:\n{i}  - {file}\n"));
        s.push_str(&format!("{i}files:\n{i}  - path: {file}\n"));
        s.push_str(&format!(
            "{i}    starting_time:\n{i}      nanoseconds_since_epoch: {start}\n"
        ));
        s.push_str(&format!("{i}    duration:\n{i}      nanoseconds: {dur}\n"));
        s.push_str(&format!("{i}    message_count: {n}\n"));
        s.push_str(&format!("{i}custom_data: {{}}\n{i}ros_distro: jazzy\n"));
        s
    }

    /// The full `metadata.yaml`.
    pub fn metadata_yaml(&self) -> String {
        format!("rosbag2_bagfile_information:\n{}", self.metadata_body("  "))
    }
}

// ---- The bag writer ----

/// An open bag: the MCAP writer plus the bookkeeping for `metadata.yaml`.
pub struct BagWriter {
    mcap: mcap::Writer<BufWriter<File>>,
    summary: RecordSummary,
    sequence: u32,
}

/// The `.mcap` path of a bag folder: `DIR/DIR_basename_0.mcap`.
pub fn mcap_path(dir: &Path) -> PathBuf {
    let base = dir
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| "bag".into());
    dir.join(format!("{base}_0.mcap"))
}

fn mcap_err(what: &str, e: mcap::McapError) -> anyhow::Error {
    anyhow!("{what}: {e}")
}

impl BagWriter {
    /// Creates the bag folder (which must not exist, or be empty) and its `.mcap` file, with one
    /// schema per type and one channel per topic. `topics` pairs each spec with its absolute name.
    pub fn create(dir: &Path, topics: &[(TopicSpec, String)]) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = mcap_path(dir);
        let file = File::create(&path).with_context(|| format!("creating {}", path.display()))?;
        let opts = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("fjr record {}", env!("CARGO_PKG_VERSION")))
            .compression(None);
        let mut mcap = mcap::Writer::with_options(BufWriter::new(file), opts)
            .map_err(|e| mcap_err("starting the MCAP file", e))?;
        let mut schemas: BTreeMap<String, u16> = BTreeMap::new();
        let mut records = Vec::new();
        for (spec, topic) in topics {
            let ty = spec.kind.type_name();
            let schema = match schemas.get(&ty) {
                Some(id) => *id,
                None => {
                    let id = mcap
                        .add_schema(&ty, "ros2msg", spec.kind.definition().as_bytes())
                        .map_err(|e| mcap_err("adding a schema", e))?;
                    schemas.insert(ty, id);
                    id
                }
            };
            let meta = BTreeMap::from([
                (
                    "offered_qos_profiles".to_string(),
                    qos_yaml(&spec.offered_qos(), "").trim_end().to_string(),
                ),
                (
                    "topic_type_hash".to_string(),
                    spec.kind.type_hash().to_string(),
                ),
            ]);
            let channel = mcap
                .add_channel(schema, topic, "cdr", &meta)
                .map_err(|e| mcap_err("adding a channel", e))?;
            records.push(TopicRecord {
                topic: topic.clone(),
                spec: *spec,
                channel,
                count: 0,
            });
        }
        Ok(BagWriter {
            mcap,
            summary: RecordSummary {
                bag: dir.to_path_buf(),
                mcap: path,
                topics: records,
                start_ns: 0,
                end_ns: 0,
                dropped: 0,
            },
            sequence: 0,
        })
    }

    /// Writes one serialized message of topic index `idx` received at `recv_ns`.
    pub fn write(&mut self, idx: usize, recv_ns: u64, data: &[u8]) -> Result<()> {
        let rec = &mut self.summary.topics[idx];
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: rec.channel,
            sequence: self.sequence,
            log_time: recv_ns,
            publish_time: recv_ns,
        };
        self.mcap
            .write_to_known_channel(&header, data)
            .map_err(|e| mcap_err("writing a message", e))?;
        rec.count += 1;
        let s = &mut self.summary;
        if s.message_count() == 1 {
            s.start_ns = recv_ns;
            s.end_ns = recv_ns;
        } else {
            s.start_ns = s.start_ns.min(recv_ns);
            s.end_ns = s.end_ns.max(recv_ns);
        }
        Ok(())
    }

    /// Counts a message that could not be recorded.
    pub fn drop_one(&mut self) {
        self.summary.dropped += 1;
    }

    /// The counts so far.
    pub fn summary(&self) -> &RecordSummary {
        &self.summary
    }

    /// Writes the `rosbag2` metadata record and the MCAP summary, then `metadata.yaml`.
    pub fn finish(mut self) -> Result<RecordSummary> {
        let meta = mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: BTreeMap::from([(
                "serialized_metadata".to_string(),
                self.summary.metadata_body(""),
            )]),
        };
        self.mcap
            .write_metadata(&meta)
            .map_err(|e| mcap_err("writing the rosbag2 metadata record", e))?;
        self.mcap
            .finish()
            .map_err(|e| mcap_err("finishing the MCAP file", e))?;
        let mut w = self.mcap.into_inner();
        w.flush()
            .with_context(|| format!("writing {}", self.summary.mcap.display()))?;
        let yaml = self.summary.bag.join("metadata.yaml");
        std::fs::write(&yaml, self.summary.metadata_yaml())
            .with_context(|| format!("writing {}", yaml.display()))?;
        Ok(self.summary)
    }
}

// ---- Recording ----

/// What to record.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// The bag folder to create.
    pub output: PathBuf,
    /// Stop after this much wall time \[s\] (None: until the stop signal).
    pub duration: Option<f64>,
    /// Namespace relative topic names resolve in (that of the fjr nodes).
    pub namespace: String,
    /// Topics to record (empty: all of [`FJR_TOPICS`]).
    pub topics: Vec<String>,
    /// DDS domain (None: `ROS_DOMAIN_ID`).
    pub domain: Option<u16>,
}

/// Checks the options before anything is created; the error is a bad-argument message.
pub fn validate(opts: &RecordOptions) -> Result<(NodeIdentity, Vec<(TopicSpec, String)>), String> {
    if let Some(d) = opts.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(format!("--duration {d}: must be finite and > 0"));
        }
    }
    let out = &opts.output;
    if out.as_os_str().is_empty() || out.file_name().is_none() {
        return Err(format!("--output '{}': not a folder name", out.display()));
    }
    if out.exists() {
        let empty_dir =
            out.is_dir() && std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_none());
        if !empty_dir {
            return Err(format!(
                "--output {}: already exists (rosbag2 never overwrites a bag)",
                out.display()
            ));
        }
    }
    let ns = fjr_ros::names::absolute_namespace(&opts.namespace);
    let id = NodeIdentity::from_args(&RosArgs::default(), NODE_NAME, &ns)
        .map_err(|e| format!("--namespace {}: {e}", opts.namespace))?;
    let specs = select_topics(&opts.topics)?;
    let mut resolved = Vec::new();
    for s in specs {
        let abs = id.resolve(s.name).map_err(|e| e.to_string())?;
        resolved.push((s, abs));
    }
    Ok((id, resolved))
}

/// One received sample: topic index, and its CDR bytes or why it could not be had.
type Received = (usize, Result<Vec<u8>, String>);

/// Subscribes to `spec` and turns the subscription into a stream of serialized samples (the stream
/// owns the subscription: dropping it unsubscribes).
fn subscribe<T>(
    node: &mut Node,
    id: &NodeIdentity,
    idx: usize,
    spec: &TopicSpec,
) -> Result<LocalBoxStream<'static, Received>>
where
    T: RosMessage + Serialize + DeserializeOwned + 'static,
{
    let sub = topics::subscription::<T>(node, id, spec.name, &spec.subscription_qos())?;
    Ok(stream::unfold(sub, move |sub| async move {
        let r = match sub.async_take().await {
            Ok((msg, _info)) => to_cdr(&msg).map_err(|e| format!("re-serializing: {e}")),
            Err(e) => Err(format!("reading: {e:?}")),
        };
        Some(((idx, r), sub))
    })
    .boxed_local())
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
) -> Result<RecordSummary> {
    let (id, resolved) = validate(opts).map_err(|e| anyhow!(e))?;
    let ctx = match opts.domain {
        Some(d) => fjr_ros::context::create_context_in_domain(d)?,
        None => fjr_ros::context::create_context()?,
    };
    let mut node = ctx.new_node(
        id.node_name()?,
        ros2_client::NodeOptions::new().enable_rosout(false),
    )?;
    let mut streams: Vec<LocalBoxStream<'static, Received>> = Vec::new();
    for (idx, (spec, _)) in resolved.iter().enumerate() {
        let s = match spec.kind {
            MsgKind::JointState => subscribe::<JointState>(&mut node, &id, idx, spec),
            MsgKind::WrenchStamped => subscribe::<WrenchStamped>(&mut node, &id, idx, spec),
            MsgKind::String => subscribe::<StringMsg>(&mut node, &id, idx, spec),
            MsgKind::Float64MultiArray => subscribe::<Float64MultiArray>(&mut node, &id, idx, spec),
            MsgKind::DiagnosticArray => subscribe::<DiagnosticArray>(&mut node, &id, idx, spec),
            MsgKind::Clock => subscribe::<Clock>(&mut node, &id, idx, spec),
        };
        streams.push(s?);
    }
    let mut bag = BagWriter::create(&opts.output, &resolved)?;
    on_ready(bag.summary());

    let mut merged = stream::select_all(streams);
    let deadline = opts
        .duration
        .map(|d| Instant::now() + Duration::from_secs_f64(d));
    let mut first_error: Option<anyhow::Error> = None;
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
    drop(node);
    drop(ctx);
    let summary = bag.finish();
    match first_error {
        Some(e) => Err(e),
        None => summary,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fjr_msgs::{Header, Time};

    fn hex(b: &[u8]) -> String {
        b.iter().map(|x| format!("{x:02x}")).collect()
    }

    #[test]
    fn cdr_matches_rosbags_serialize_cdr() {
        // Reference bytes from rosbags' typestore.serialize_cdr (Jazzy store), plus the zero
        // padding to 4 bytes that the wire carries.
        assert_eq!(
            hex(&to_cdr(&StringMsg::from("ab")).unwrap()),
            "000100000300000061620000"
        );
        assert_eq!(
            hex(&to_cdr(&StringMsg::from("abc")).unwrap()),
            "000100000400000061626300"
        );
        let js = JointState {
            header: Header::new(Time { sec: 1, nanosec: 2 }, "base"),
            name: vec!["joint1".into(), "joint2".into()],
            position: vec![1.0, 2.0],
            velocity: vec![],
            effort: vec![-0.5, 3.25],
        };
        assert_eq!(
            hex(&to_cdr(&js).unwrap()),
            "00010000010000000200000005000000626173650000000002000000070000006a6f696e74310000\
             070000006a6f696e743200000200000000000000000000000000f03f0000000000000040000000000\
             2000000000000000000e0bf0000000000000a40"
        );
    }

    #[test]
    fn definitions_have_rosbag2_layout() {
        let d = MsgKind::Clock.definition();
        assert_eq!(
            d,
            format!("builtin_interfaces/Time clock\n{SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
        );
        assert_eq!(SEP.len(), 80);
        assert!(MsgKind::DiagnosticArray
            .definition()
            .contains("byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n"));
        for k in MsgKind::ALL {
            assert!(k.type_hash().starts_with("RIHS01_") && k.type_hash().len() == 71);
        }
    }

    #[test]
    fn topics_are_selected_by_fjr_name() {
        assert_eq!(select_topics(&[]).unwrap().len(), 9);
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
