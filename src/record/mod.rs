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
//! | module | what |
//! |---|---|
//! | [`schema`] | the `ros2msg` schema and type hash of a message type (from its definition in `fjr_msgs`), and [`to_cdr`] |
//! | [`metadata`] | [`RecordSummary`], `metadata.yaml` and the QoS profiles as rosbag2 YAML |
//! | [`writer`] | [`BagWriter`]: the MCAP file as `rosbag2_storage_mcap` lays it out |
//! | [`recorder`] | [`RecordOptions`], [`validate`], the subscriptions and the [`record`] loop |
//!
//! The topics, their types and the QoS their publishers offer come from
//! [`fjr_ros::catalogue`] ([`catalogue::RECORDED`](fjr_ros::catalogue::RECORDED)). Subscriptions:
//! reliable, volatile, keep-last [`READER_DEPTH`] for the streams (fjr publishes them reliable);
//! the publishers' latched profile (reliable, transient-local, keep-last 1) for a latched topic
//! (`fjr/controller/mode`), so its value is recorded even when it was published before the
//! recorder started. The QoS written as `offered_qos_profiles` is the profile the fjr nodes publish
//! each topic with, which is what `ros2 bag play` re-offers (so the mode topic is replayed latched).

pub mod metadata;
pub mod recorder;
pub mod schema;
pub mod writer;

pub use fjr_ros::catalogue::{MsgKind, TopicInfo};
pub use metadata::{qos_yaml, RecordSummary, TopicRecord};
pub use recorder::{
    record, select_topics, subscription_qos, validate, RecordError, RecordOptions, NODE_NAME,
    READER_DEPTH,
};
pub use schema::{schema_text, to_cdr, CDR_LE_HEADER};
pub use writer::{mcap_path, BagError, BagWriter};
