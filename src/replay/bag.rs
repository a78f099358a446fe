//! Reading a rosbag2 bag: the folder (its `metadata.yaml` and `.mcap` files) or one `.mcap` file,
//! the messages of the topics asked for, and their CDR bytes decoded into `fjr_msgs` types.
//!
//! Read with the `mcap` crate (foxglove's reader, the one `fjr record` writes with), so a bag
//! written by `fjr record`, by `ros2 bag record` or by the `rosbags` library (an rclpy run, e.g.
//! `examples/record_bag.py`) reads the same way. Compressed chunks are refused with a message (the
//! crate is built without zstd/lz4: `fjr record`, rosbag2's default and `rosbags` write none). A bag
//! cut short (a recorder killed, a file truncated in a copy) or with damaged bytes is an error
//! naming the file and what is wrong, never a panic.

use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// Why a bag cannot be read: the file (or folder) and the reason.
#[derive(Debug, Clone, PartialEq)]
pub struct BagError {
    /// The bag folder, its metadata or the `.mcap` file concerned.
    pub path: PathBuf,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for BagError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "bag {}: {}", self.path.display(), self.reason)
    }
}

impl std::error::Error for BagError {}

fn bag_err(path: &Path, reason: impl Into<String>) -> BagError {
    BagError {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// One recorded message: the recorder's receive time and the serialized bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    /// MCAP `log_time` \[ns\] (rosbag2: the recorder's receive time).
    pub log_time: u64,
    /// The serialized message (CDR with its 4-byte encapsulation header).
    pub data: Vec<u8>,
}

/// One topic of a bag.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct BagTopic {
    /// Message type, `pkg/msg/Type` (the MCAP schema name).
    pub type_name: String,
    /// Its messages in file order (kept only for the topics asked for).
    pub messages: Vec<RawMessage>,
}

/// The topics of a bag (by absolute name) and the messages of those asked for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Bag {
    /// The path given (folder or `.mcap` file).
    pub path: PathBuf,
    /// The `.mcap` files read, in order.
    pub files: Vec<PathBuf>,
    /// Every topic with a channel in the bag; messages only for those asked for.
    pub topics: BTreeMap<String, BagTopic>,
}

impl Bag {
    /// Reads the bag at `path` (a rosbag2 folder or an `.mcap` file), keeping the messages of
    /// `keep` (absolute topic names).
    pub fn read(path: &Path, keep: &[String]) -> Result<Bag, BagError> {
        let files = mcap_files(path)?;
        let mut topics: BTreeMap<String, BagTopic> = BTreeMap::new();
        for file in &files {
            read_mcap(file, keep, &mut topics)?;
        }
        Ok(Bag {
            path: path.to_path_buf(),
            files,
            topics,
        })
    }

    /// The messages of `topic` (empty if the bag has none).
    pub fn messages(&self, topic: &str) -> &[RawMessage] {
        self.topics
            .get(topic)
            .map_or(&[][..], |t| t.messages.as_slice())
    }

    /// True when `topic` has at least one message.
    pub fn has(&self, topic: &str) -> bool {
        !self.messages(topic).is_empty()
    }

    /// The topics with messages, `name (count)`, for error messages.
    pub fn listing(&self) -> String {
        let v: Vec<String> = self
            .topics
            .iter()
            .map(|(n, t)| format!("{n} ({})", t.type_name))
            .collect();
        if v.is_empty() {
            "none".into()
        } else {
            v.join(", ")
        }
    }

    /// Checks that `topic`, if present, has the type `expected`.
    pub fn check_type(&self, topic: &str, expected: &str) -> Result<(), BagError> {
        match self.topics.get(topic) {
            Some(t) if t.type_name != expected => Err(bag_err(
                &self.path,
                format!(
                    "topic {topic} has type {}, expected {expected}",
                    t.type_name
                ),
            )),
            _ => Ok(()),
        }
    }

    /// Decodes every message of `topic` as `T`, with its receive time.
    pub fn decode_all<T: DeserializeOwned>(&self, topic: &str) -> Result<Vec<(u64, T)>, BagError> {
        self.messages(topic)
            .iter()
            .enumerate()
            .map(|(i, m)| {
                decode::<T>(&m.data).map(|v| (m.log_time, v)).map_err(|e| {
                    bag_err(
                        &self.path,
                        format!("message {} of {topic} is not a valid message: {e}", i + 1),
                    )
                })
            })
            .collect()
    }
}

/// The `.mcap` files of the bag at `path`: the file itself, or a folder's files as its
/// `metadata.yaml` lists them (`relative_file_paths`), or, without metadata, the folder's `.mcap`
/// files in name order (a bag whose recorder died before writing its metadata).
pub fn mcap_files(path: &Path) -> Result<Vec<PathBuf>, BagError> {
    if !path.exists() {
        return Err(bag_err(path, "no such file or folder"));
    }
    if path.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let meta = path.join("metadata.yaml");
    if meta.is_file() {
        let text = std::fs::read_to_string(&meta).map_err(|e| bag_err(&meta, e.to_string()))?;
        let files = metadata_files(&text).map_err(|e| bag_err(&meta, e))?;
        return Ok(files.into_iter().map(|f| path.join(f)).collect());
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| bag_err(path, e.to_string()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(bag_err(
            path,
            "not a rosbag2 bag: no metadata.yaml and no .mcap file in the folder",
        ));
    }
    Ok(files)
}

/// The files `metadata.yaml` lists (`rosbag2_bagfile_information.relative_file_paths`), checked:
/// storage `mcap`, at least one file.
pub fn metadata_files(text: &str) -> Result<Vec<String>, String> {
    use yaml_rust2::{Yaml, YamlLoader};
    let docs = YamlLoader::load_from_str(text).map_err(|e| format!("not valid YAML: {e}"))?;
    let info = docs
        .first()
        .map(|d| &d["rosbag2_bagfile_information"])
        .filter(|i| !i.is_badvalue())
        .ok_or("no rosbag2_bagfile_information: not a rosbag2 metadata file")?;
    match info["storage_identifier"].as_str() {
        Some("mcap") => {}
        Some(other) => {
            return Err(format!(
                "storage '{other}': fjr replay reads MCAP bags only (rosbag2's default since Iron; \
                 `ros2 bag convert` converts others)"
            ))
        }
        None => return Err("no storage_identifier".into()),
    }
    let files: Vec<String> = match &info["relative_file_paths"] {
        Yaml::Array(a) => a
            .iter()
            .map(|f| f.as_str().map(str::to_string))
            .collect::<Option<_>>()
            .ok_or("relative_file_paths: not a list of file names")?,
        _ => return Err("no relative_file_paths".into()),
    };
    if files.is_empty() {
        return Err("relative_file_paths is empty: the bag has no file".into());
    }
    Ok(files)
}

/// What an MCAP reading error means to a user.
fn mcap_reason(e: &mcap::McapError) -> String {
    use mcap::McapError as E;
    match e {
        E::UnexpectedEof | E::UnexpectedEoc => {
            format!("truncated: {e} (the recording was cut short or the file is incomplete)")
        }
        E::BadMagic => "not an MCAP file (bad magic bytes)".into(),
        E::UnsupportedCompression(c) => format!(
            "compressed with {c}: fjr replay reads uncompressed bags only (fjr record, rosbag2's \
             default and rosbags write none; `ros2 bag convert` can decompress)"
        ),
        E::BadDataCrc { .. } | E::BadChunkCrc { .. } | E::BadSummaryCrc { .. } => {
            format!("corrupt: {e} (damaged bytes)")
        }
        _ => format!("corrupt MCAP data: {e}"),
    }
}

fn read_mcap(
    file: &Path,
    keep: &[String],
    topics: &mut BTreeMap<String, BagTopic>,
) -> Result<(), BagError> {
    let buf = std::fs::read(file).map_err(|e| bag_err(file, e.to_string()))?;
    check_crcs(&buf).map_err(|e| bag_err(file, mcap_reason(&e)))?;
    // Every record a summary or chunk index may hold is also in the data section, which the
    // stream reads front to back: a file without its summary (a recorder killed) still fails
    // at its end, as it should (its last record is incomplete or the end magic is missing).
    let stream = mcap::MessageStream::new(&buf).map_err(|e| bag_err(file, mcap_reason(&e)))?;
    for m in stream {
        let m = m.map_err(|e| bag_err(file, mcap_reason(&e)))?;
        let topic = topics.entry(m.channel.topic.clone()).or_default();
        if topic.type_name.is_empty() {
            topic.type_name = m
                .channel
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default();
        }
        if m.channel.message_encoding != "cdr" {
            return Err(bag_err(
                file,
                format!(
                    "topic {} is encoded '{}', expected cdr",
                    m.channel.topic, m.channel.message_encoding
                ),
            ));
        }
        if keep.iter().any(|k| *k == m.channel.topic) {
            topic.messages.push(RawMessage {
                log_time: m.log_time,
                data: m.data.into_owned(),
            });
        }
    }
    // Channels without messages are topics too (a recorded topic nobody published).
    if let Ok(Some(summary)) = mcap::Summary::read(&buf) {
        for c in summary.channels.values() {
            let t = topics.entry(c.topic.clone()).or_default();
            if t.type_name.is_empty() {
                t.type_name = c
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default();
            }
        }
    }
    Ok(())
}

/// Reads the whole file once checking what the writer checksummed (the data and summary sections,
/// each chunk; a writer that stored 0 computed none): a damaged byte anywhere in a bag written by
/// `fjr record` or rosbag2 is found here, not taken for a recorded value.
fn check_crcs(buf: &[u8]) -> mcap::McapResult<()> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(buf.len()),
    );
    let mut rest = buf;
    while let Some(event) = reader.next_event() {
        if let LinearReadEvent::ReadRequest(n) = event? {
            let k = n.min(rest.len());
            reader.insert(k).copy_from_slice(&rest[..k]);
            reader.notify_read(k);
            rest = &rest[k..];
        }
    }
    Ok(())
}

pub use fjr_ros::cdr::decode;

/// The absolute name of the fjr topic `name` (relative ones in `namespace`), as the nodes in
/// `namespace` resolve it.
pub fn resolve(name: &str, namespace: &str) -> Result<String, String> {
    let ns = fjr_ros::names::absolute_namespace(namespace);
    fjr_ros::names::expand_topic_name(name, "fjr_replay", &ns)
        .map_err(|e| format!("--namespace {namespace}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::to_cdr;
    use byteorder::BigEndian;
    use fjr_msgs::{Header, JointState, StringMsg, Time};

    #[test]
    fn decodes_what_record_encodes_in_both_byte_orders() {
        let js = JointState {
            header: Header::new(Time { sec: 3, nanosec: 7 }, ""),
            name: vec!["joint1".into(), "joint2".into()],
            position: vec![],
            velocity: vec![],
            effort: vec![0.25, -1.5],
        };
        let le = to_cdr(&js).unwrap();
        assert_eq!(decode::<JointState>(&le).unwrap(), js);
        let mut be = vec![0, 0, 0, 0];
        be.extend(cdr_encoding::to_vec::<_, BigEndian>(&js).unwrap());
        assert_eq!(decode::<JointState>(&be).unwrap(), js);
        assert!(decode::<JointState>(&le[..3])
            .unwrap_err()
            .contains("shorter"));
        assert!(decode::<JointState>(&le[..le.len() / 2]).is_err());
        let mut xcdr = le.clone();
        xcdr[1] = 0x07;
        assert!(decode::<JointState>(&xcdr)
            .unwrap_err()
            .contains("not plain CDR"));
        assert_eq!(
            decode::<StringMsg>(&to_cdr(&StringMsg::from("compliance")).unwrap()).unwrap(),
            StringMsg::from("compliance")
        );
    }

    #[test]
    fn topic_names_resolve_in_the_namespace() {
        assert_eq!(resolve("joint_states", "/").unwrap(), "/joint_states");
        assert_eq!(
            resolve("fjr/torque_cmd", "robot1").unwrap(),
            "/robot1/fjr/torque_cmd"
        );
        assert_eq!(resolve("/diagnostics", "/robot1").unwrap(), "/diagnostics");
        assert!(resolve("joint_states", "/1x").is_err());
    }

    #[test]
    fn metadata_lists_the_files() {
        let ok = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  relative_file_paths:\n    - b_0.mcap\n";
        assert_eq!(metadata_files(ok).unwrap(), ["b_0.mcap"]);
        let sqlite = ok.replace("mcap\n  rel", "sqlite3\n  rel");
        assert!(metadata_files(&sqlite).unwrap_err().contains("sqlite3"));
        assert!(metadata_files("a: [").unwrap_err().contains("YAML"));
        assert!(metadata_files("x: 1\n")
            .unwrap_err()
            .contains("rosbag2_bagfile_information"));
        let none =
            "rosbag2_bagfile_information:\n  storage_identifier: mcap\n  relative_file_paths: []\n";
        assert!(metadata_files(none).unwrap_err().contains("empty"));
    }
}
