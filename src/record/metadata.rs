//! What a bag holds, as rosbag2 describes it: the per-topic counts ([`RecordSummary`]), the QoS
//! profiles as YAML ([`qos_yaml`]) and `metadata.yaml` (bagfile version 9, storage `mcap`),
//! whose body is also the MCAP `rosbag2` metadata record.

use ros2_client::qos::{Durability, History, Reliability};
use ros2_client::QosProfile;
use std::path::PathBuf;

use super::TopicInfo;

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
    /// Its catalogue entry (type, offered QoS).
    pub spec: TopicInfo,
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
    pub fn metadata_body(&self, indent: &str) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;
    use fjr_ros::catalogue;

    #[test]
    fn qos_yaml_spells_rosbag2s_fields() {
        let latched = qos_yaml(&catalogue::CONTROLLER_MODE.offered_qos(), "  ");
        assert!(
            latched.starts_with("  - history: keep_last\n    depth: 1\n"),
            "{latched}"
        );
        assert!(latched.contains("\n    reliability: reliable\n    durability: transient_local\n"));
        assert!(latched.ends_with("    avoid_ros_namespace_conventions: false\n"));
        let clock = qos_yaml(&catalogue::CLOCK.offered_qos(), "");
        assert!(clock.contains("depth: 1\n  reliability: reliable\n  durability: volatile\n"));
    }

    #[test]
    fn metadata_lists_every_topic() {
        let topic = |t: &catalogue::TopicInfo, name: &str, count| TopicRecord {
            topic: name.into(),
            spec: *t,
            channel: 1,
            count,
        };
        let s = RecordSummary {
            bag: "b".into(),
            mcap: "b/b_0.mcap".into(),
            topics: vec![
                topic(&catalogue::JOINT_STATES, "/joint_states", 3),
                topic(&catalogue::CONTROLLER_MODE, "/fjr/controller/mode", 1),
            ],
            start_ns: 10,
            end_ns: 25,
            dropped: 0,
        };
        let y = s.metadata_yaml();
        assert!(y.starts_with("rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  duration:\n    nanoseconds: 15\n"), "{y}");
        assert!(y.contains("      name: /fjr/controller/mode\n        type: std_msgs/msg/String\n"));
        assert!(y.contains("        type_description_hash: RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18\n      message_count: 1\n"));
        assert!(y.ends_with("  files:\n    - path: b_0.mcap\n      starting_time:\n        nanoseconds_since_epoch: 10\n      duration:\n        nanoseconds: 15\n      message_count: 4\n  custom_data: {}\n  ros_distro: jazzy\n"), "{y}");
        let empty = RecordSummary {
            topics: vec![],
            ..s
        };
        assert!(empty
            .metadata_body("")
            .contains("topics_with_message_count: []\n"));
    }
}
