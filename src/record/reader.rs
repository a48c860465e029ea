//! Reading recordings back: the summary, the metadata, and the node's messages decoded into
//! columns for analysis. Every error names the file and what is wrong with it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::de::DeserializeOwned;

use super::corruption::{Bad, CdrError, Corruption};
use super::scan;
use super::schema;
use super::{ReadFault, RecordError, TopicWanted, Unusable};
use crate::msgs::{QuarterCarState, RoadProfile, SuspensionParams};

/// A complete (indexed) MCAP file, mapped into memory.
pub struct Recording {
    path: PathBuf,
    data: memmap2::Mmap,
    summary: mcap::Summary,
    layout: scan::Layout,
}

/// Every offset the summary gives points at a record of the kind it names, of the length it
/// names, as the scan found them: what the mcap crate then reads through these is in bounds.
fn check_summary(summary: &mcap::Summary, layout: &scan::Layout) -> Result<(), Bad> {
    let chunks: BTreeMap<u64, u64> = layout
        .chunks
        .iter()
        .map(|c| (c.offset, c.record_bytes))
        .collect();
    let mut indexes: Vec<&mcap::records::ChunkIndex> = summary.chunk_indexes.iter().collect();
    indexes.sort_by_key(|c| c.chunk_start_offset);
    for index in indexes {
        let at = index.chunk_start_offset;
        if chunks.get(&at) != Some(&index.chunk_length) {
            return Err(Bad {
                offset: at,
                reason: Corruption::NoChunkAtIndex {
                    bytes: index.chunk_length,
                },
            });
        }
        if let Some(offset) = index
            .message_index_offsets
            .values()
            .find(|o| !layout.message_indexes.contains(o))
        {
            return Err(Bad {
                offset: *offset,
                reason: Corruption::NoMessageIndex { chunk_at: at },
            });
        }
    }
    for index in &summary.metadata_indexes {
        if layout.metadata.get(&index.offset) != Some(&index.length) {
            return Err(Bad {
                offset: index.offset,
                reason: Corruption::NoMetadataAtIndex {
                    bytes: index.length,
                },
            });
        }
    }
    Ok(())
}

/// One channel of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSummary {
    /// The channel id.
    pub id: u16,
    /// The topic.
    pub topic: String,
    /// The schema name (`pkg/msg/Type`), empty without a schema.
    pub schema_name: String,
    /// The message encoding (`cdr` for ROS 2).
    pub message_encoding: String,
    /// Messages on it, from the statistics.
    pub message_count: u64,
}

/// The states of one topic as columns, in recorded order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StateSeries {
    /// `step` of each state.
    pub step: Vec<u64>,
    /// Stamp of each state [s].
    pub stamp_s: Vec<f64>,
    /// Stamp of each state, exactly [ns] (epoch times lose digits as f64 seconds).
    pub stamp_ns: Vec<i64>,
    /// r [m].
    pub road_displacement_m: Vec<f64>,
    /// y2 [m].
    pub sprung_displacement_m: Vec<f64>,
    /// y1 [m].
    pub unsprung_displacement_m: Vec<f64>,
    /// y2' [m/s].
    pub sprung_velocity_m_per_s: Vec<f64>,
    /// y1' [m/s].
    pub unsprung_velocity_m_per_s: Vec<f64>,
    /// y2'' [m/s^2].
    pub sprung_acceleration_m_per_s2: Vec<f64>,
    /// y1'' [m/s^2].
    pub unsprung_acceleration_m_per_s2: Vec<f64>,
    /// y2 - y1 [m].
    pub suspension_travel_m: Vec<f64>,
    /// y1 - r [m].
    pub tire_deflection_m: Vec<f64>,
}

impl StateSeries {
    /// Number of states.
    pub fn len(&self) -> usize {
        self.step.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.step.is_empty()
    }

    fn push(&mut self, s: &QuarterCarState) {
        self.step.push(s.step);
        self.stamp_s.push(s.header.stamp.to_nanos() as f64 * 1e-9);
        self.stamp_ns.push(s.header.stamp.to_nanos());
        self.road_displacement_m.push(s.road_displacement);
        self.sprung_displacement_m.push(s.sprung_displacement);
        self.unsprung_displacement_m.push(s.unsprung_displacement);
        self.sprung_velocity_m_per_s.push(s.sprung_velocity);
        self.unsprung_velocity_m_per_s.push(s.unsprung_velocity);
        self.sprung_acceleration_m_per_s2
            .push(s.sprung_acceleration);
        self.unsprung_acceleration_m_per_s2
            .push(s.unsprung_acceleration);
        self.suspension_travel_m.push(s.suspension_travel);
        self.tire_deflection_m.push(s.tire_deflection);
    }

    /// Appends the model's outputs as the state of `step` stamped `stamp_s` [s], as the node
    /// publishes it: tests build series this way without a recording.
    #[cfg(test)]
    pub(crate) fn push_outputs(&mut self, step: u64, stamp_s: f64, o: &crate::model::Outputs) {
        self.step.push(step);
        self.stamp_s.push(stamp_s);
        self.stamp_ns.push((stamp_s * 1e9).round() as i64);
        self.road_displacement_m.push(o.road_displacement_m);
        self.sprung_displacement_m.push(o.sprung_displacement_m);
        self.unsprung_displacement_m.push(o.unsprung_displacement_m);
        self.sprung_velocity_m_per_s.push(o.sprung_velocity_m_per_s);
        self.unsprung_velocity_m_per_s
            .push(o.unsprung_velocity_m_per_s);
        self.sprung_acceleration_m_per_s2
            .push(o.sprung_acceleration_m_per_s2);
        self.unsprung_acceleration_m_per_s2
            .push(o.unsprung_acceleration_m_per_s2);
        self.suspension_travel_m.push(o.suspension_travel_m);
        self.tire_deflection_m.push(o.tire_deflection_m);
    }

    /// Gaps in `step`: (last step before the gap, number of steps missing), in order.
    pub fn gaps(&self) -> Vec<(u64, u64)> {
        self.step
            .windows(2)
            .filter(|w| w[1] != w[0] + 1)
            .map(|w| (w[0], w[1].saturating_sub(w[0] + 1)))
            .collect()
    }
}

/// A message with its times, decoded.
#[derive(Debug, Clone, PartialEq)]
pub struct Timed<T> {
    /// When the recorder took it [ns].
    pub log_time_ns: u64,
    /// Its stamp [ns].
    pub publish_time_ns: u64,
    /// The message.
    pub message: T,
}

/// Decodes a CDR message (with its 4-byte encapsulation header).
pub fn decode_cdr<T: DeserializeOwned>(data: &[u8]) -> Result<T, CdrError> {
    match data {
        [0x00, 0x01, _, _, payload @ ..] => {
            cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(payload)
                .map(|(value, _)| value)
                .map_err(|e| CdrError::Decode(Arc::new(e)))
        }
        [0x00, 0x00, _, _, payload @ ..] => {
            cdr_encoding::from_bytes::<T, byteorder::BigEndian>(payload)
                .map(|(value, _)| value)
                .map_err(|e| CdrError::Decode(Arc::new(e)))
        }
        [a, b, ..] => Err(CdrError::Encapsulation([*a, *b])),
        _ => Err(CdrError::NoHeader),
    }
}

impl Recording {
    /// Opens a complete MCAP file. Its layout is checked first (every record's length, every
    /// chunk's sizes, the summary's offsets): a truncated file (its writer killed) is refused
    /// with a pointer to `quarter-car recover`, a corrupt one with the first bad record's
    /// offset, something else than MCAP as such.
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let invalid = |reason: Unusable| RecordError::invalid(path, reason);
        let data = super::map_regular(path)?;
        let layout = scan::scan(&data);
        if let Some(bad) = &layout.stopped {
            if bad.offset == 0 {
                return Err(invalid(Unusable::Damaged(bad.reason.clone().into())));
            }
            return Err(invalid(Unusable::Truncated {
                offset: bad.offset,
                damage: bad.reason.clone().into(),
            }));
        }
        if let Some(bad) = &layout.data_crc_mismatch {
            // Name the damaged chunk when it is one (the first in file order).
            let chunk = layout
                .chunks
                .iter()
                .find_map(|c| scan::decompress(&data, c).err());
            let bad = chunk.as_ref().unwrap_or(bad);
            return Err(invalid(Unusable::DataCorrupt {
                offset: bad.offset,
                damage: bad.reason.clone().into(),
            }));
        }
        let summary = match scan::contain("the summary", || mcap::Summary::read(&data))
            .map_err(|e| invalid(Unusable::SummaryUnreadable(e.into())))?
        {
            Ok(Some(summary)) => summary,
            Ok(None) => return Err(invalid(Unusable::NoSummary)),
            Err(e) => return Err(invalid(Unusable::SummaryUnreadable(e.into()))),
        };
        check_summary(&summary, &layout).map_err(|bad| {
            invalid(Unusable::SummaryMismatch {
                offset: bad.offset,
                damage: bad.reason.into(),
            })
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            data,
            summary,
            layout,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file's size [bytes].
    pub fn size_bytes(&self) -> u64 {
        self.data.len() as u64
    }

    /// The header's profile (`ros2` for our files).
    pub fn profile(&self) -> Option<String> {
        Some(self.layout.profile.clone())
    }

    /// Every channel, ordered by topic.
    pub fn channels(&self) -> Vec<ChannelSummary> {
        let counts = self
            .summary
            .stats
            .as_ref()
            .map(|s| s.channel_message_counts.clone())
            .unwrap_or_default();
        let mut channels: Vec<ChannelSummary> = self
            .summary
            .channels
            .values()
            .map(|c| ChannelSummary {
                id: c.id,
                topic: c.topic.clone(),
                schema_name: c
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                message_encoding: c.message_encoding.clone(),
                message_count: counts.get(&c.id).copied().unwrap_or(0),
            })
            .collect();
        channels.sort_by(|a, b| a.topic.cmp(&b.topic).then(a.id.cmp(&b.id)));
        channels
    }

    /// First and last message log times [ns].
    pub fn log_time_bounds_ns(&self) -> Option<(u64, u64)> {
        self.summary
            .stats
            .as_ref()
            .filter(|s| s.message_count > 0)
            .map(|s| (s.message_start_time, s.message_end_time))
    }

    /// The metadata record an index points at (the scan checked it is there, of its length).
    fn metadata_record(
        &self,
        index: &mcap::records::MetadataIndex,
    ) -> Result<mcap::records::Metadata, RecordError> {
        let invalid = |fault: ReadFault| {
            RecordError::invalid(
                &self.path,
                Unusable::MetadataRecord {
                    offset: index.offset,
                    fault,
                },
            )
        };
        scan::contain("a metadata record", || {
            mcap::read::metadata(&self.data, index)
        })
        .map_err(|e| invalid(e.into()))?
        .map_err(|e| invalid(e.into()))
    }

    /// Every metadata record, by name (a later record of the same name wins).
    pub fn metadata(&self) -> Result<BTreeMap<String, BTreeMap<String, String>>, RecordError> {
        let mut out = BTreeMap::new();
        for index in &self.summary.metadata_indexes {
            let record = self.metadata_record(index)?;
            out.insert(record.name, record.metadata);
        }
        Ok(out)
    }

    /// Every metadata record named `name`, in the order written.
    pub fn metadata_records(
        &self,
        name: &str,
    ) -> Result<Vec<BTreeMap<String, String>>, RecordError> {
        let mut indexes: Vec<_> = self
            .summary
            .metadata_indexes
            .iter()
            .filter(|i| i.name == name)
            .collect();
        indexes.sort_by_key(|i| i.offset);
        let mut out = Vec::with_capacity(indexes.len());
        for index in indexes {
            out.push(self.metadata_record(index)?.metadata);
        }
        Ok(out)
    }

    /// The first channel whose schema is `schema_name`, preferring `topic` when given.
    pub fn find_channel(
        &self,
        schema_name: &str,
        topic: Option<&str>,
    ) -> Result<ChannelSummary, RecordError> {
        let channels = self.channels();
        let found = match topic {
            Some(t) => channels.iter().find(|c| c.topic == t),
            None => channels.iter().find(|c| c.schema_name == schema_name),
        };
        match found {
            Some(c) if c.schema_name == schema_name => Ok(c.clone()),
            Some(c) => Err(RecordError::invalid(
                &self.path,
                Unusable::WrongType {
                    topic: c.topic.clone(),
                    found: c.schema_name.clone(),
                    expected: schema_name.to_owned(),
                },
            )),
            None => Err(RecordError::NoTopic {
                path: self.path.clone(),
                wanted: TopicWanted::OfType {
                    schema_name: schema_name.to_owned(),
                    topic: topic.map(str::to_owned),
                },
                have: topics_of(&channels),
            }),
        }
    }

    /// The schema of a channel: (name, encoding, data).
    pub fn schema_of(&self, channel_id: u16) -> Option<(String, String, Vec<u8>)> {
        let channel = self.summary.channels.get(&channel_id)?;
        let schema = channel.schema.as_ref()?;
        Some((
            schema.name.clone(),
            schema.encoding.clone(),
            schema.data.to_vec(),
        ))
    }

    /// Every message of a channel as stored: (log time [ns], publish time [ns], bytes).
    pub fn raw_messages(&self, channel_id: u16) -> Result<Vec<(u64, u64, Vec<u8>)>, RecordError> {
        self.decode_channel_with(Some(channel_id), |m| {
            Ok((m.log_time, m.publish_time, m.data.to_vec()))
        })
    }

    /// Every message of `channel_id` (all, for None) mapped by `f`, chunk by chunk in file
    /// order, each chunk decompressed here (see [`scan`]) and its CRC checked. The chunks are
    /// decompressed and mapped on all cores, and a chunk whose index says it holds no message
    /// of the channel is not read at all. Messages outside chunks come in their place. The error
    /// is that of the first bad chunk in file order, however the decoding was scheduled.
    fn map_chunks<R: Send>(
        &self,
        channel_id: Option<u16>,
        f: impl Fn(&mcap::Message) -> Result<R, CdrError> + Sync,
    ) -> Result<Vec<Vec<R>>, RecordError> {
        use rayon::prelude::*;
        enum Unit<'a> {
            Chunk(&'a scan::ChunkAt),
            Loose(u64),
        }
        let wanted = |id: u16| channel_id.is_none_or(|c| c == id);
        let holds: BTreeMap<u64, bool> = self
            .summary
            .chunk_indexes
            .iter()
            .map(|c| {
                let holds = c.message_index_offsets.is_empty()
                    || channel_id.is_none_or(|id| c.message_index_offsets.contains_key(&id));
                (c.chunk_start_offset, holds)
            })
            .collect();
        let mut units: Vec<(u64, Unit)> = self
            .layout
            .chunks
            .iter()
            .filter(|c| holds.get(&c.offset).copied().unwrap_or(true))
            .map(|c| (c.offset, Unit::Chunk(c)))
            .chain(
                self.layout
                    .loose_messages
                    .iter()
                    .map(|&at| (at, Unit::Loose(at))),
            )
            .collect();
        units.sort_by_key(|u| u.0);
        let message = |offset: u64, body: &[u8], out: &mut Vec<R>| -> Result<(), Corruption> {
            let (id, sequence, log_time, publish_time, data) =
                scan::message(body).ok_or(Corruption::MessageCut { at: offset })?;
            if !wanted(id) {
                return Ok(());
            }
            let channel = self
                .summary
                .channels
                .get(&id)
                .ok_or(Corruption::UndeclaredChannel {
                    sequence,
                    at: offset,
                    channel: id,
                })?;
            let m = mcap::Message {
                channel: channel.clone(),
                sequence,
                log_time,
                publish_time,
                data: std::borrow::Cow::Borrowed(data),
            };
            out.push(f(&m).map_err(|source| Corruption::Undecodable {
                sequence: m.sequence,
                topic: m.channel.topic.clone(),
                source,
            })?);
            Ok(())
        };
        let decoded: Vec<Result<Vec<R>, Corruption>> = units
            .par_iter()
            .map(|(_, unit)| {
                let mut out = Vec::new();
                match unit {
                    Unit::Loose(at) => message(*at, scan::record_body(&self.data, *at), &mut out)?,
                    Unit::Chunk(chunk) => {
                        let records = scan::decompress(&self.data, chunk)?;
                        for record in scan::inner_records(&records) {
                            let (opcode, body) = record.map_err(|e| Corruption::InChunk {
                                chunk_at: chunk.offset,
                                source: Box::new(e),
                            })?;
                            if scan::is_message(opcode) {
                                message(chunk.offset, body, &mut out)?;
                            }
                        }
                    }
                }
                Ok(out)
            })
            .collect();
        decoded
            .into_iter()
            .collect::<Result<Vec<_>, Corruption>>()
            .map_err(|reason| RecordError::invalid(&self.path, Unusable::Damaged(reason.into())))
    }

    /// Every message of every channel mapped by `f`, in file order (the order written).
    pub fn map_all_messages<R: Send>(
        &self,
        f: impl Fn(&mcap::Message) -> Result<R, CdrError> + Sync,
    ) -> Result<Vec<R>, RecordError> {
        self.decode_channel_with(None, f)
    }

    /// [`Self::map_chunks`], flattened.
    fn decode_channel_with<R: Send>(
        &self,
        channel_id: Option<u16>,
        f: impl Fn(&mcap::Message) -> Result<R, CdrError> + Sync,
    ) -> Result<Vec<R>, RecordError> {
        Ok(self
            .map_chunks(channel_id, f)?
            .into_iter()
            .flatten()
            .collect())
    }

    /// First and last log time [ns] of every channel that has messages, by channel id. From the
    /// message indexes beside each chunk when the file has them (nothing decompressed), else
    /// one pass over the file, without decoding.
    pub fn channel_time_bounds_ns(&self) -> Result<BTreeMap<u16, (u64, u64)>, RecordError> {
        let mut bounds: BTreeMap<u16, (u64, u64)> = BTreeMap::new();
        let mut widen = |channel_id: u16, t: u64| {
            bounds
                .entry(channel_id)
                .and_modify(|b| *b = (b.0.min(t), b.1.max(t)))
                .or_insert((t, t));
        };
        // A writer writes message indexes for every chunk or for none; a chunk with none then
        // holds no message (ours: the schemas and channels flushed at the start).
        let indexed = self
            .summary
            .chunk_indexes
            .iter()
            .any(|c| !c.message_index_offsets.is_empty());
        if indexed {
            for chunk in self
                .summary
                .chunk_indexes
                .iter()
                .filter(|c| !c.message_index_offsets.is_empty())
            {
                let corrupt = |fault: ReadFault| {
                    RecordError::invalid(
                        &self.path,
                        Unusable::MessageIndexes {
                            offset: chunk.chunk_start_offset,
                            fault,
                        },
                    )
                };
                let indexes = scan::contain("a message index", || {
                    self.summary.read_message_indexes(&self.data, chunk)
                })
                .map_err(|e| corrupt(e.into()))?
                .map_err(|e| corrupt(e.into()))?;
                for (channel, entries) in indexes {
                    for entry in entries {
                        widen(channel.id, entry.log_time);
                    }
                }
            }
        } else {
            for chunk in self.map_chunks(None, |m| Ok((m.channel.id, m.log_time)))? {
                for (id, t) in chunk {
                    widen(id, t);
                }
            }
        }
        Ok(bounds)
    }

    /// The channel on `topic`, of any type.
    pub fn channel_by_topic(&self, topic: &str) -> Result<ChannelSummary, RecordError> {
        let channels = self.channels();
        channels
            .iter()
            .find(|c| c.topic == topic)
            .cloned()
            .ok_or_else(|| RecordError::NoTopic {
                path: self.path.clone(),
                wanted: TopicWanted::Named(topic.to_owned()),
                have: topics_of(&channels),
            })
    }

    /// Every message of a channel, decoded, in file order, with chunk CRCs checked.
    pub fn decode_channel<T: DeserializeOwned + Send>(
        &self,
        channel_id: u16,
    ) -> Result<Vec<Timed<T>>, RecordError> {
        self.decode_channel_with(Some(channel_id), |m| {
            Ok(Timed {
                log_time_ns: m.log_time,
                publish_time_ns: m.publish_time,
                message: decode_cdr::<T>(&m.data)?,
            })
        })
    }

    /// The states of a QuarterCarState topic (the first one when `topic` is None).
    pub fn states(
        &self,
        topic: Option<&str>,
    ) -> Result<(ChannelSummary, StateSeries), RecordError> {
        let channel = self.find_channel(schema::QUARTER_CAR_STATE.name, topic)?;
        let chunks =
            self.map_chunks(Some(channel.id), |m| decode_cdr::<QuarterCarState>(&m.data))?;
        let mut series = StateSeries::default();
        for state in chunks.iter().flatten() {
            series.push(state);
        }
        Ok((channel, series))
    }

    /// The road samples of a RoadProfile topic.
    pub fn road_samples(
        &self,
        topic: Option<&str>,
    ) -> Result<(ChannelSummary, Vec<Timed<RoadProfile>>), RecordError> {
        let channel = self.find_channel(schema::ROAD_PROFILE.name, topic)?;
        let samples = self.decode_channel(channel.id)?;
        Ok((channel, samples))
    }

    /// The actuator commands of an ActuatorCommand topic (a closed-loop node recording).
    pub fn actuator_commands(
        &self,
        topic: Option<&str>,
    ) -> Result<(ChannelSummary, Vec<Timed<crate::msgs::ActuatorCommand>>), RecordError> {
        let channel = self.find_channel(schema::ACTUATOR_COMMAND.name, topic)?;
        let commands = self.decode_channel(channel.id)?;
        Ok((channel, commands))
    }

    /// The parameter sets of a SuspensionParams topic.
    pub fn parameter_sets(
        &self,
        topic: Option<&str>,
    ) -> Result<(ChannelSummary, Vec<Timed<SuspensionParams>>), RecordError> {
        let channel = self.find_channel(schema::SUSPENSION_PARAMS.name, topic)?;
        let sets = self.decode_channel(channel.id)?;
        Ok((channel, sets))
    }
}

/// (topic, schema name) of each channel, for [`RecordError::NoTopic`].
fn topics_of(channels: &[ChannelSummary]) -> Vec<(String, String)> {
    channels
        .iter()
        .map(|c| (c.topic.clone(), c.schema_name.clone()))
        .collect()
}
