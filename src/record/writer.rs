//! The bag writer: one MCAP file as rosbag2's `rosbag2_storage_mcap` writes it, plus its
//! `metadata.yaml`.
//!
//! MCAP layout: profile `ros2`; one schema per message type, named `pkg/msg/Type`, encoding
//! `ros2msg`, data = [`schema_text`]; one channel per topic with message encoding `cdr` and
//! metadata `offered_qos_profiles` (a YAML list, [`qos_yaml`]) and `topic_type_hash` (REP-2011
//! `RIHS01_…`); and a `rosbag2` metadata record holding the same `serialized_metadata` as
//! `metadata.yaml`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use super::metadata::{qos_yaml, RecordSummary, TopicRecord};
use super::schema::{schema_text, MESSAGE_ENCODING, SCHEMA_ENCODING};
use super::TopicInfo;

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

/// Writing the bag failed.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// A file or folder.
    #[error("{what} {}", .path.display())]
    Io {
        /// "creating" or "writing".
        what: &'static str,
        /// Which.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The MCAP writer.
    #[error("{what}")]
    Mcap {
        /// What it was doing.
        what: &'static str,
        /// Cause.
        source: mcap::McapError,
    },
}

type Result<T> = std::result::Result<T, BagError>;

fn mcap_err(what: &'static str) -> impl FnOnce(mcap::McapError) -> BagError {
    move |source| BagError::Mcap { what, source }
}

fn io_err(what: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> BagError {
    let path = path.to_path_buf();
    move |source| BagError::Io { what, path, source }
}

impl BagWriter {
    /// Creates the bag folder (which must not exist, or be empty) and its `.mcap` file, with one
    /// schema per type and one channel per topic. `topics` pairs each entry with its absolute name.
    pub fn create(dir: &Path, topics: &[(TopicInfo, String)]) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(io_err("creating", dir))?;
        let path = mcap_path(dir);
        let file = File::create(&path).map_err(io_err("creating", &path))?;
        let opts = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("fjr record {}", env!("CARGO_PKG_VERSION")))
            .compression(None);
        let mut mcap = mcap::Writer::with_options(BufWriter::new(file), opts)
            .map_err(mcap_err("starting the MCAP file"))?;
        let mut schemas: BTreeMap<String, u16> = BTreeMap::new();
        let mut records = Vec::new();
        for (spec, topic) in topics {
            let ty = spec.kind.type_name();
            let schema = match schemas.get(&ty) {
                Some(id) => *id,
                None => {
                    let id = mcap
                        .add_schema(&ty, SCHEMA_ENCODING, schema_text(spec.kind).as_bytes())
                        .map_err(mcap_err("adding a schema"))?;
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
                .add_channel(schema, topic, MESSAGE_ENCODING, &meta)
                .map_err(mcap_err("adding a channel"))?;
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
            .map_err(mcap_err("writing a message"))?;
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
            .map_err(mcap_err("writing the rosbag2 metadata record"))?;
        self.mcap
            .finish()
            .map_err(mcap_err("finishing the MCAP file"))?;
        let mut w = self.mcap.into_inner();
        w.flush().map_err(io_err("writing", &self.summary.mcap))?;
        let yaml = self.summary.bag.join("metadata.yaml");
        std::fs::write(&yaml, self.summary.metadata_yaml()).map_err(io_err("writing", &yaml))?;
        Ok(self.summary)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fjr_ros::catalogue;

    #[test]
    fn writes_a_bag_folder() {
        let dir = std::env::temp_dir().join(format!("fjr_writer_unit_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let topics = [
            (catalogue::JOINT_STATES.info, "/joint_states".to_string()),
            (catalogue::TORQUE_CMD.info, "/fjr/torque_cmd".to_string()),
        ];
        let mut bag = BagWriter::create(&dir, &topics).unwrap();
        bag.write(1, 20, &[0, 1, 0, 0]).unwrap();
        bag.write(0, 10, &[0, 1, 0, 0]).unwrap();
        bag.drop_one();
        let s = bag.finish().unwrap();
        assert_eq!(
            (s.message_count(), s.start_ns, s.end_ns, s.dropped),
            (2, 10, 20, 1)
        );
        assert_eq!(
            s.mcap,
            dir.join(format!(
                "{}_0.mcap",
                dir.file_name().unwrap().to_string_lossy()
            ))
        );
        let yaml = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
        assert_eq!(yaml, s.metadata_yaml());
        assert!(std::fs::metadata(&s.mcap).unwrap().len() > 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
