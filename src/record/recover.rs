//! `quarter-car recover`: rewrite a truncated MCAP file (its writer killed before the summary)
//! into a valid, indexed one holding every message of every complete chunk, with its schemas,
//! channels and metadata.

use std::collections::BTreeMap;
use std::path::Path;

use super::{ChannelId, RecordError, Recorder};

/// What `recover` kept.
#[derive(Debug, Clone, PartialEq)]
pub struct RecoverReport {
    /// Messages written to the output.
    pub messages: u64,
    /// Messages per topic.
    pub messages_per_topic: BTreeMap<String, u64>,
    /// Metadata records kept.
    pub metadata_records: u64,
    /// First and last log time kept [ns].
    pub log_time_bounds_ns: Option<(u64, u64)>,
    /// Why reading stopped before the end of the file, if it did (the truncation).
    pub stopped_at: Option<String>,
}

/// Reads `input` as far as it is intact and writes what it holds to `output`.
pub fn recover(input: &Path, output: &Path) -> Result<RecoverReport, RecordError> {
    let file = std::fs::File::open(input).map_err(|source| RecordError::Io {
        path: input.to_path_buf(),
        source,
    })?;
    // Safety: the input is not modified while read.
    let data = unsafe { memmap2::Mmap::map(&file) }.map_err(|source| RecordError::Io {
        path: input.to_path_buf(),
        source,
    })?;
    if !data.starts_with(mcap::MAGIC) {
        return Err(RecordError::Invalid {
            path: input.to_path_buf(),
            reason: "not an MCAP file (it does not start with the MCAP magic)".into(),
        });
    }
    let lenient = enumset::enum_set!(mcap::read::Options::IgnoreEndMagic);
    let mut recorder = Recorder::create(output)?;

    // Metadata records sit between chunks; keep each one that is whole (not rosbag2's, which the
    // recorder writes anew for what is kept).
    let mut metadata_records = 0;
    let mut stopped_at = None;
    if let Ok(records) = mcap::read::LinearReader::new_with_options(&data, lenient) {
        for record in records {
            match record {
                Ok(mcap::records::Record::Metadata(m)) if m.name != "rosbag2" => {
                    recorder.write_metadata(&m.name, m.metadata)?;
                    metadata_records += 1;
                }
                Ok(_) => {}
                Err(e) => {
                    stopped_at = Some(e.to_string());
                    break;
                }
            }
        }
    }

    let mut channels: BTreeMap<u16, ChannelId> = BTreeMap::new();
    let mut per_topic: BTreeMap<String, u64> = BTreeMap::new();
    let mut messages = 0u64;
    let mut bounds: Option<(u64, u64)> = None;
    let stream = mcap::MessageStream::new_with_options(&data, lenient).map_err(|e| {
        RecordError::Invalid {
            path: input.to_path_buf(),
            reason: e.to_string(),
        }
    })?;
    for message in stream {
        let message = match message {
            Ok(m) => m,
            Err(e) => {
                stopped_at.get_or_insert(e.to_string());
                break;
            }
        };
        let channel = &message.channel;
        let id = match channels.get(&channel.id) {
            Some(id) => *id,
            None => {
                let (name, encoding, schema_data) = match &channel.schema {
                    Some(s) => (s.name.as_str(), s.encoding.as_str(), s.data.as_ref()),
                    None => ("", "", &[][..]),
                };
                let id = recorder.add_channel_raw(
                    &channel.topic,
                    name,
                    encoding,
                    schema_data,
                    &channel.message_encoding,
                    channel.metadata.clone(),
                )?;
                channels.insert(channel.id, id);
                id
            }
        };
        recorder.write_cdr(id, message.log_time, message.publish_time, &message.data)?;
        *per_topic.entry(channel.topic.clone()).or_default() += 1;
        messages += 1;
        bounds = Some(match bounds {
            None => (message.log_time, message.log_time),
            Some((lo, hi)) => (lo.min(message.log_time), hi.max(message.log_time)),
        });
    }
    recorder.finish()?;
    Ok(RecoverReport {
        messages,
        messages_per_topic: per_topic,
        metadata_records,
        log_time_bounds_ns: bounds,
        stopped_at,
    })
}
