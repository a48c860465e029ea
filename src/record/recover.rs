//! `quarter-car recover`: rewrite a truncated or damaged MCAP file (its writer killed before the
//! summary, a disk gone bad) into a valid, indexed one holding every message of every chunk that
//! is whole: its CRC matches, it decompresses to the size it states, its records parse and
//! every message is on a channel declared before it. A chunk that fails any of these is left
//! out whole and counted with its reason; reading stops at the first record whose length does
//! not fit the file (nothing after it can be found reliably).

use std::collections::BTreeMap;
use std::path::Path;

use super::corruption::{Bad, Corruption};
use super::scan;
use super::{ChannelId, Overwrite, RecordError, Recorder, Unusable};

const SCHEMA: u8 = 0x03;
const CHANNEL: u8 = 0x04;
const MESSAGE: u8 = 0x05;
const METADATA: u8 = 0x0C;
const DATA_END: u8 = 0x0F;

/// What `recover` kept and what it left out.
#[derive(Debug, Clone, PartialEq)]
pub struct RecoverReport {
    /// Messages written to the output.
    pub messages: u64,
    /// Messages per topic.
    pub messages_per_topic: BTreeMap<String, u64>,
    /// Metadata records kept.
    pub metadata_records: u64,
    /// Chunks written to the output (their messages, that is).
    pub chunks_kept: u64,
    /// Chunks left out, each with its offset and why: "at byte N: reason".
    pub chunks_dropped: Vec<String>,
    /// First and last log time kept [ns].
    pub log_time_bounds_ns: Option<(u64, u64)>,
    /// Why reading stopped before the end of the file, if it did (the truncation, or a record
    /// that does not fit).
    pub stopped_at: Option<String>,
}

/// A schema or channel record as found (ids are the input's).
struct Declared {
    schemas: BTreeMap<u16, (String, String, Vec<u8>)>,
    channels: BTreeMap<u16, mcap::records::Channel>,
}

/// One chunk's (or a loose record's) content, checked whole before anything is written.
#[derive(Default)]
struct Found<'a> {
    schemas: Vec<(u16, String, String, Vec<u8>)>,
    channels: Vec<mcap::records::Channel>,
    /// (channel id, log time, publish time, data).
    messages: Vec<(u16, u64, u64, std::borrow::Cow<'a, [u8]>)>,
}

/// Parses records (opcode, body) into what they declare and hold; the first that does not
/// parse, or a message on a channel not declared, fails the lot.
fn parse_records<'a>(
    records: impl Iterator<Item = Result<(u8, &'a [u8]), Corruption>>,
    declared: &Declared,
) -> Result<Found<'a>, Corruption> {
    let mut found = Found::default();
    for record in records {
        let (opcode, body) = record?;
        if scan::is_message(opcode) {
            let (id, sequence, log_time, publish_time, data) =
                scan::message(body).ok_or(Corruption::MessageCutInChunk)?;
            let known =
                declared.channels.contains_key(&id) || found.channels.iter().any(|c| c.id == id);
            if !known {
                return Err(Corruption::ChannelNotYetDeclared {
                    sequence,
                    channel: id,
                });
            }
            found
                .messages
                .push((id, log_time, publish_time, std::borrow::Cow::Borrowed(data)));
            continue;
        }
        let parsed = scan::contain("a record", || {
            mcap::read::parse_record(opcode, body).map(|r| r.into_owned())
        })?
        .map_err(|e| Corruption::Unparsable {
            opcode,
            source: std::sync::Arc::new(e),
        })?;
        match parsed {
            mcap::records::Record::Schema { header, data } => {
                found
                    .schemas
                    .push((header.id, header.name, header.encoding, data.to_vec()))
            }
            mcap::records::Record::Channel(c) => {
                let known = c.schema_id == 0
                    || declared.schemas.contains_key(&c.schema_id)
                    || found.schemas.iter().any(|s| s.0 == c.schema_id);
                if !known {
                    return Err(Corruption::SchemaNotYetDeclared {
                        channel: c.id,
                        topic: c.topic,
                        schema: c.schema_id,
                    });
                }
                found.channels.push(c)
            }
            _ => {}
        }
    }
    Ok(found)
}

fn declare(declared: &mut Declared, found: &Found) {
    for (id, name, encoding, bytes) in &found.schemas {
        declared
            .schemas
            .insert(*id, (name.clone(), encoding.clone(), bytes.clone()));
    }
    for c in &found.channels {
        declared.channels.insert(c.id, c.clone());
    }
}

/// Reads `input` as far as it is intact and writes every whole chunk's messages to `output`.
/// An input with no message to recover is an error, and no output is written.
pub fn recover(
    input: &Path,
    output: &Path,
    overwrite: Overwrite,
) -> Result<RecoverReport, RecordError> {
    super::refuse_own_input(output, &[input])?;
    recover_to(input, Some((output, overwrite)))
}

/// What [`recover`] would keep of `input`, without writing anything (`metadata_records` is 0):
/// what a damaged recording really holds, for the statistics of a run whose recording failed.
pub fn recoverable(input: &Path) -> Result<RecoverReport, RecordError> {
    recover_to(input, None)
}

fn recover_to(
    input: &Path,
    output: Option<(&Path, Overwrite)>,
) -> Result<RecoverReport, RecordError> {
    let invalid = |reason: Unusable| RecordError::invalid(input, reason);
    let data = super::map_regular(input)?;
    let layout = scan::scan(&data);
    if let Some(bad) = layout.stopped.as_ref().filter(|b| b.offset == 0) {
        return Err(invalid(Unusable::Damaged(bad.reason.clone().into())));
    }
    let stopped_at = layout.stopped.as_ref().map(|b| b.to_string());

    // Two passes over the same checks: the first finds what is whole (and whether anything
    // is), the second writes it. Memory stays one chunk, at the cost of decompressing twice.
    let chunk_at: BTreeMap<u64, &scan::ChunkAt> =
        layout.chunks.iter().map(|c| (c.offset, c)).collect();
    // Past DataEnd come the summary's copies of schemas and channels: not data.
    let data_end = layout
        .records
        .iter()
        .copied()
        .find(|&at| data[at as usize] == DATA_END);
    let units: Vec<u64> = layout
        .records
        .iter()
        .copied()
        .filter(|&at| data_end.is_none_or(|end| at < end))
        .filter(|&at| {
            chunk_at.contains_key(&at) || matches!(data[at as usize], SCHEMA | CHANNEL | MESSAGE)
        })
        .collect();
    // A whole file's summary repeats every schema and channel: with it, the messages of a good
    // chunk are kept even when the chunk that declared their channel is lost.
    let summary: Vec<u64> = layout
        .records
        .iter()
        .copied()
        .filter(|&at| layout.footer.is_some() && data_end.is_some_and(|end| at > end))
        .filter(|&at| matches!(data[at as usize], SCHEMA | CHANNEL))
        .collect();
    let empty = Declared {
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
    };
    let records = summary
        .iter()
        .map(|&at| Ok((data[at as usize], scan::record_body(&data, at))));
    let from_summary = parse_records(records, &empty).unwrap_or_default();
    // Each unit's check, given what was declared before it; `write` gets what is whole.
    let visit = |write: &mut dyn FnMut(&Found, &Declared) -> Result<(), RecordError>| {
        let mut declared = Declared {
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
        };
        declare(&mut declared, &from_summary);
        let mut dropped = Vec::new();
        let mut kept = 0u64;
        for &at in &units {
            let buffer;
            let parsed = match chunk_at.get(&at) {
                Some(chunk) => match scan::decompress(&data, chunk) {
                    Ok(records) => {
                        buffer = records;
                        parse_records(scan::inner_records(&buffer), &declared).map_err(|reason| {
                            Corruption::ChunkRecords {
                                chunk_at: at,
                                source: Box::new(reason),
                            }
                        })
                    }
                    Err(bad) => Err(bad.into()),
                },
                None => parse_records(
                    std::iter::once(Ok((data[at as usize], scan::record_body(&data, at)))),
                    &declared,
                )
                .map_err(|reason| Bad { offset: at, reason }.into()),
            };
            match parsed {
                Ok(found) => {
                    declare(&mut declared, &found);
                    write(&found, &declared)?;
                    kept += chunk_at.contains_key(&at) as u64;
                }
                Err(reason) => dropped.push(reason.to_string()),
            }
        }
        Ok::<_, RecordError>((kept, dropped))
    };
    let mut messages = 0u64;
    let mut found_per_topic: BTreeMap<String, u64> = BTreeMap::new();
    let mut found_bounds: Option<(u64, u64)> = None;
    let (chunks_kept, chunks_dropped) = visit(&mut |found, declared| {
        messages += found.messages.len() as u64;
        for (channel_id, log_time, ..) in &found.messages {
            *found_per_topic
                .entry(declared.channels[channel_id].topic.clone())
                .or_default() += 1;
            found_bounds = Some(match found_bounds {
                None => (*log_time, *log_time),
                Some((lo, hi)) => (lo.min(*log_time), hi.max(*log_time)),
            });
        }
        Ok(())
    })?;
    if messages == 0 {
        return Err(invalid(Unusable::NothingToRecover {
            first_fault: stopped_at
                .clone()
                .or_else(|| chunks_dropped.first().cloned()),
            chunks_left_out: chunks_dropped.len(),
        }));
    }

    let Some((output, overwrite)) = output else {
        return Ok(RecoverReport {
            messages,
            messages_per_topic: found_per_topic,
            metadata_records: 0,
            chunks_kept,
            chunks_dropped,
            log_time_bounds_ns: found_bounds,
            stopped_at,
        });
    };
    let mut recorder = Recorder::create(output, overwrite)?;
    // Metadata records sit between chunks; keep each one that parses (not rosbag2's, which the
    // recorder writes anew for what is kept).
    let mut metadata_records = 0;
    for &at in layout.metadata.keys() {
        let parsed = scan::contain("a metadata record", || {
            mcap::read::parse_record(METADATA, scan::record_body(&data, at)).map(|r| r.into_owned())
        });
        if let Ok(Ok(mcap::records::Record::Metadata(m))) = parsed {
            if m.name != "rosbag2" {
                recorder.write_metadata(&m.name, m.metadata)?;
                metadata_records += 1;
            }
        }
    }
    let mut ids: BTreeMap<u16, ChannelId> = BTreeMap::new();
    let mut per_topic: BTreeMap<String, u64> = BTreeMap::new();
    let mut bounds: Option<(u64, u64)> = None;
    visit(&mut |found, declared| {
        for (channel_id, log_time, publish_time, bytes) in &found.messages {
            let channel = &declared.channels[channel_id];
            let id = match ids.get(channel_id) {
                Some(id) => *id,
                None => {
                    let empty = (String::new(), String::new(), Vec::new());
                    let (name, encoding, schema_data) =
                        declared.schemas.get(&channel.schema_id).unwrap_or(&empty);
                    let id = recorder.add_channel_raw(
                        &channel.topic,
                        name,
                        encoding,
                        schema_data,
                        &channel.message_encoding,
                        channel.metadata.clone(),
                    )?;
                    ids.insert(*channel_id, id);
                    id
                }
            };
            recorder.write_cdr(id, *log_time, *publish_time, bytes)?;
            *per_topic.entry(channel.topic.clone()).or_default() += 1;
            bounds = Some(match bounds {
                None => (*log_time, *log_time),
                Some((lo, hi)) => (lo.min(*log_time), hi.max(*log_time)),
            });
        }
        Ok(())
    })?;
    recorder.finish()?;
    Ok(RecoverReport {
        messages,
        messages_per_topic: per_topic,
        metadata_records,
        chunks_kept,
        chunks_dropped,
        log_time_bounds_ns: bounds,
        stopped_at,
    })
}
