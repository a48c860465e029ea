//! Writing recordings: MCAP, `ros2` profile, zstd chunks, indexed, with statistics and the
//! rosbag2 metadata record, so Foxglove, Rerun, rosbags and `ros2 bag` all open the file.
//!
//! Crash safety: schemas and channels are flushed to disk as soon as they are added, and the
//! open chunk is closed and flushed to the OS whenever `flush_interval_ns` of log time has
//! passed since the last flush, so a killed writer loses at most that much (1 s by default).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::schema::Schema;
use super::RecordError;

/// The 4-byte CDR encapsulation header: plain CDR, little endian.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// The default flush interval: at most this much log time is lost if the writer dies [ns].
pub const DEFAULT_FLUSH_INTERVAL_NS: u64 = 1_000_000_000;

/// A channel's QoS as rosbag2 records it in `offered_qos_profiles`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Keep-last depth.
    pub depth: u32,
    /// Reliable (true) or best effort.
    pub reliable: bool,
    /// Transient local (true) or volatile.
    pub transient_local: bool,
}

impl Qos {
    /// INTERFACE.md's default: reliable, volatile, keep-last 10.
    pub const DEFAULT: Qos = Qos {
        depth: 10,
        reliable: true,
        transient_local: false,
    };

    /// The YAML rosbag2 (Jazzy) writes for one offered profile.
    pub fn offered_qos_profiles_yaml(&self) -> String {
        let infinite = "\n    sec: 2147483647\n    nsec: 4294967295";
        format!(
            "- history: 1\n  depth: {}\n  reliability: {}\n  durability: {}\n  deadline:{infinite}\n  lifespan:{infinite}\n  liveliness: 1\n  liveliness_lease_duration:{infinite}\n  avoid_ros_namespace_conventions: false",
            self.depth,
            if self.reliable { 1 } else { 2 },
            if self.transient_local { 1 } else { 2 },
        )
    }
}

/// A channel of an open recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelId(u16);

#[derive(Debug, Clone)]
struct ChannelInfo {
    id: u16,
    topic: String,
    schema_name: String,
    offered_qos_profiles: String,
    type_hash: String,
    message_count: u64,
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSummary {
    /// The file.
    pub path: PathBuf,
    /// Messages per topic.
    pub message_counts: BTreeMap<String, u64>,
    /// First and last log time [ns], if any message was written.
    pub log_time_bounds_ns: Option<(u64, u64)>,
}

/// Whether creating a recording may replace a file already at its path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overwrite {
    /// An existing file is an error ([`RecordError::Exists`]): nothing is lost by a typo.
    Refuse,
    /// An existing file is replaced (`--force`).
    Replace,
}

impl Overwrite {
    /// `--force` given or not.
    pub fn from_force(force: bool) -> Self {
        if force {
            Overwrite::Replace
        } else {
            Overwrite::Refuse
        }
    }
}

/// An MCAP recording being written.
pub struct Recorder {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    path: PathBuf,
    channels: Vec<ChannelInfo>,
    cdr: Vec<u8>,
    flush_interval_ns: u64,
    last_flush_log_ns: Option<u64>,
    bounds_ns: Option<(u64, u64)>,
}

impl Recorder {
    /// Creates the file (its folder must exist) and writes the MCAP header. An existing file is
    /// replaced only with [`Overwrite::Replace`].
    pub fn create(path: &Path, overwrite: Overwrite) -> Result<Self, RecordError> {
        Self::with_flush_interval(path, overwrite, DEFAULT_FLUSH_INTERVAL_NS)
    }

    /// As [`Recorder::create`], with a flush interval of log time [ns].
    pub fn with_flush_interval(
        path: &Path,
        overwrite: Overwrite,
        flush_interval_ns: u64,
    ) -> Result<Self, RecordError> {
        let io = |source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            if !parent.is_dir() {
                return Err(RecordError::NoFolder {
                    path: path.to_path_buf(),
                });
            }
        }
        let file = match overwrite {
            // create_new: atomic, so no file appearing in between is replaced either.
            Overwrite::Refuse => File::options().write(true).create_new(true).open(path),
            Overwrite::Replace => File::create(path),
        }
        .map_err(|source| match source.kind() {
            std::io::ErrorKind::AlreadyExists => RecordError::Exists {
                path: path.to_path_buf(),
            },
            _ => io(source),
        })?;
        let options = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("quarter-car ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(1024 * 1024));
        let writer = options
            .create(BufWriter::with_capacity(256 * 1024, file))
            .map_err(|e| RecordError::mcap(path, e))?;
        Ok(Self {
            writer: Some(writer),
            path: path.to_path_buf(),
            channels: Vec::new(),
            cdr: Vec::with_capacity(512),
            flush_interval_ns,
            last_flush_log_ns: None,
            bounds_ns: None,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>, RecordError> {
        self.writer.as_mut().ok_or_else(|| RecordError::Finished {
            path: self.path.clone(),
        })
    }

    /// Adds a topic and flushes it to disk at once, so even an early crash keeps it.
    pub fn add_channel(
        &mut self,
        topic: &str,
        schema: &Schema,
        qos: Qos,
    ) -> Result<ChannelId, RecordError> {
        let metadata = BTreeMap::from([
            (
                "offered_qos_profiles".to_string(),
                qos.offered_qos_profiles_yaml(),
            ),
            ("topic_type_hash".to_string(), schema.type_hash()),
        ]);
        self.add_channel_raw(
            topic,
            schema.name,
            "ros2msg",
            schema.data().as_bytes(),
            "cdr",
            metadata,
        )
    }

    /// Adds a topic with a schema and channel metadata given as they are (for rewriting another
    /// file), and flushes it to disk.
    pub fn add_channel_raw(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema_data: &[u8],
        message_encoding: &str,
        metadata: BTreeMap<String, String>,
    ) -> Result<ChannelId, RecordError> {
        let path = self.path.clone();
        let writer = self.writer()?;
        let schema_id = writer
            .add_schema(schema_name, schema_encoding, schema_data)
            .map_err(|e| RecordError::mcap(&path, e))?;
        let id = writer
            .add_channel(schema_id, topic, message_encoding, &metadata)
            .map_err(|e| RecordError::mcap(&path, e))?;
        writer.flush().map_err(|e| RecordError::mcap(&path, e))?;
        self.channels.push(ChannelInfo {
            id,
            topic: topic.to_string(),
            schema_name: schema_name.to_string(),
            offered_qos_profiles: metadata
                .get("offered_qos_profiles")
                .cloned()
                .unwrap_or_default(),
            type_hash: metadata.get("topic_type_hash").cloned().unwrap_or_default(),
            message_count: 0,
        });
        Ok(ChannelId(id))
    }

    /// Serialises `message` as CDR and writes it. `log_time_ns` is when the recorder took it,
    /// `publish_time_ns` the message's own stamp.
    pub fn write<T: Serialize>(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        publish_time_ns: u64,
        message: &T,
    ) -> Result<(), RecordError> {
        let mut cdr = std::mem::take(&mut self.cdr);
        cdr.clear();
        cdr.extend_from_slice(&CDR_LE_HEADER);
        let serialised =
            cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut cdr, message);
        let result = match serialised {
            Ok(()) => self.write_cdr(channel, log_time_ns, publish_time_ns, &cdr),
            Err(source) => Err(RecordError::Serialize {
                path: self.path.clone(),
                source,
            }),
        };
        self.cdr = cdr;
        result
    }

    /// Writes an already CDR-encoded message (with its encapsulation header).
    pub fn write_cdr(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<(), RecordError> {
        let path = self.path.clone();
        let info = self
            .channels
            .iter_mut()
            .find(|c| c.id == channel.0)
            .ok_or(RecordError::UnknownChannel { id: channel.0 })?;
        info.message_count += 1;
        // rosbag2 numbers messages per channel from 1; MCAP's field is 32 bits.
        let sequence = info.message_count as u32;
        let header = mcap::records::MessageHeader {
            channel_id: channel.0,
            sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        let writer = self
            .writer
            .as_mut()
            .ok_or_else(|| RecordError::Finished { path: path.clone() })?;
        writer
            .write_to_known_channel(&header, cdr)
            .map_err(|e| RecordError::mcap(&path, e))?;
        self.bounds_ns = Some(match self.bounds_ns {
            None => (log_time_ns, log_time_ns),
            Some((lo, hi)) => (lo.min(log_time_ns), hi.max(log_time_ns)),
        });
        match self.last_flush_log_ns {
            None => self.last_flush_log_ns = Some(log_time_ns),
            Some(last) if log_time_ns.saturating_sub(last) >= self.flush_interval_ns => {
                self.flush()?;
                self.last_flush_log_ns = Some(log_time_ns);
            }
            Some(_) => {}
        }
        Ok(())
    }

    /// Writes a metadata record (name and string map).
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        let path = self.path.clone();
        self.writer()?
            .write_metadata(&mcap::records::Metadata {
                name: name.to_string(),
                metadata: entries,
            })
            .map_err(|e| RecordError::mcap(&path, e))
    }

    /// Closes the open chunk and hands everything to the OS.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        let path = self.path.clone();
        self.writer()?
            .flush()
            .map_err(|e| RecordError::mcap(&path, e))
    }

    /// Writes the rosbag2 metadata record, the summary and the footer, and closes the file.
    pub fn finish(mut self) -> Result<RecordingSummary, RecordError> {
        self.finish_in_place()
    }

    fn finish_in_place(&mut self) -> Result<RecordingSummary, RecordError> {
        let path = self.path.clone();
        let rosbag2 = self.rosbag2_metadata_yaml();
        self.write_metadata(
            "rosbag2",
            BTreeMap::from([("serialized_metadata".to_string(), rosbag2)]),
        )?;
        let mut writer = self
            .writer
            .take()
            .ok_or_else(|| RecordError::Finished { path: path.clone() })?;
        writer.finish().map_err(|e| RecordError::mcap(&path, e))?;
        let mut file = writer.into_inner();
        file.flush().map_err(|source| RecordError::Io {
            path: path.clone(),
            source,
        })?;
        Ok(RecordingSummary {
            path,
            message_counts: self
                .channels
                .iter()
                .map(|c| (c.topic.clone(), c.message_count))
                .collect(),
            log_time_bounds_ns: self.bounds_ns,
        })
    }

    /// The bag metadata rosbag2's MCAP storage plugin writes (`ros2 bag info` reads it).
    fn rosbag2_metadata_yaml(&self) -> String {
        let (start, end) = self.bounds_ns.unwrap_or((0, 0));
        let total: u64 = self.channels.iter().map(|c| c.message_count).sum();
        let file_name = self
            .path
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let mut topics = String::new();
        for c in &self.channels {
            let qos = c
                .offered_qos_profiles
                .replace('"', "\\\"")
                .replace('\n', "\\n");
            topics.push_str(&format!(
                "    - topic_metadata:\n        name: {}\n        type: {}\n        serialization_format: cdr\n        offered_qos_profiles: \"{}\"\n        type_description_hash: {}\n      message_count: {}\n",
                c.topic,
                c.schema_name,
                qos,
                if c.type_hash.is_empty() { "\"\"" } else { c.type_hash.as_str() },
                c.message_count
            ));
        }
        format!(
            "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  duration:\n    nanoseconds: {}\n  starting_time:\n    nanoseconds_since_epoch: {}\n  message_count: {}\n  topics_with_message_count:\n{}  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - {}\n  files:\n    - path: {}\n      starting_time:\n        nanoseconds_since_epoch: {}\n      duration:\n        nanoseconds: {}\n      message_count: {}\n  custom_data: ~\n  ros_distro: jazzy\n",
            end - start,
            start,
            total,
            topics,
            file_name,
            file_name,
            start,
            end - start,
            total
        )
    }
}

impl Drop for Recorder {
    /// A backstop: a recorder dropped without [`Recorder::finish`] still closes its file. Call
    /// `finish` to see the error, if any.
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = self.finish_in_place();
        }
    }
}
