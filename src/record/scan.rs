//! The file's layout, checked before anything trusts it: every record's length against the bytes
//! that follow it, every chunk's sizes against its record, and the summary's offsets against
//! the records really found there. The mcap crate (0.26) allocates a chunk's
//! `uncompressed_size` as read and slices by lengths it adds without overflow checks (see
//! docs/mcap-crate-panics.md); this module is what stands between a corrupt file and those
//! paths, so a bad file is an error naming the first bad record in file order, never an abort.
//!
//! Chunks are decompressed here too, into a buffer that grows with what the compressor really
//! produces (never sized from the header), and checked against their CRC.

use std::collections::BTreeSet;
use std::io::Read;

use super::corruption::{Bad, Checked, Corruption};

/// The largest chunk (uncompressed) this reader accepts [bytes]. Writers cut chunks of a few
/// MiB (ours 1 MiB, rosbag2's default 768 KiB); a larger claim is a corrupt size field.
pub(crate) const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// MCAP opcodes (the specification's numbers).
mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const METADATA: u8 = 0x0C;
    pub const DATA_END: u8 = 0x0F;
}

/// opcode (1) + record length (8).
const RECORD_HEAD_BYTES: u64 = 9;
/// The footer record's body: summary start, summary offset start, summary CRC.
pub(crate) const FOOTER_BODY_BYTES: u64 = 20;

/// A chunk record as found in the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ChunkAt {
    /// Offset of the chunk record (its opcode).
    pub offset: u64,
    /// The whole record, opcode and length included [bytes] (a chunk index's `chunk_length`).
    pub record_bytes: u64,
    /// What the header says it decompresses to [bytes], at most [`MAX_CHUNK_BYTES`].
    pub uncompressed_bytes: u64,
    /// The CRC32 of the uncompressed records (0: not written).
    pub uncompressed_crc: u32,
    /// `""`, `"zstd"` or `"lz4"`.
    pub compression: String,
    /// Where the (compressed) records are in the file.
    pub records: std::ops::Range<usize>,
}

/// The records of a file, each length checked.
#[derive(Debug, Clone, Default)]
pub(crate) struct Layout {
    /// The header's profile.
    pub profile: String,
    /// Chunks, in file order.
    pub chunks: Vec<ChunkAt>,
    /// Message records outside chunks (unchunked files): their offsets, in file order.
    pub loose_messages: Vec<u64>,
    /// Offsets of message index records.
    pub message_indexes: BTreeSet<u64>,
    /// Metadata records: offset, whole record length [bytes] (a metadata index's fields).
    pub metadata: std::collections::BTreeMap<u64, u64>,
    /// Offsets of every record.
    pub records: BTreeSet<u64>,
    /// The footer's summary start and summary offset start (0: none), when the file is whole.
    pub footer: Option<(u64, u64)>,
    /// Why the scan stopped before a footer and the end magic, if it did.
    pub stopped: Option<Bad>,
    /// The data section's CRC failed: recover reads on (each chunk has its own CRC), readers
    /// of a whole file refuse it.
    pub data_crc_mismatch: Option<Bad>,
    /// Where the last complete record ends.
    pub complete_to: u64,
}

fn u64_at(data: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(
        data.get(at..at.checked_add(8)?)?.try_into().ok()?,
    ))
}

fn u32_at(data: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(
        data.get(at..at.checked_add(4)?)?.try_into().ok()?,
    ))
}

/// A length-prefixed (u32) string inside `body` at `at`: (the string, where it ends).
fn string_at(body: &[u8], at: usize) -> Option<(&str, usize)> {
    let len = u32_at(body, at)? as usize;
    let start = at + 4;
    let end = start.checked_add(len)?;
    Some((std::str::from_utf8(body.get(start..end)?).ok()?, end))
}

/// Walks `data` (a whole file) record by record from the magic to the footer and the end
/// magic. Never fails: a file that breaks off or goes bad has `stopped` set, and everything
/// before that point is listed.
pub(crate) fn scan(data: &[u8]) -> Layout {
    let mut layout = Layout::default();
    let magic = mcap::MAGIC.len();
    if !data.starts_with(mcap::MAGIC) {
        layout.stopped = Some(Bad {
            offset: 0,
            reason: Corruption::NotMcap,
        });
        return layout;
    }
    let file_bytes = data.len() as u64;
    let mut at = magic as u64;
    layout.complete_to = at;
    let stop = |layout: &mut Layout, offset: u64, reason: Corruption| {
        layout.stopped = Some(Bad { offset, reason });
    };
    loop {
        if at == file_bytes {
            stop(&mut layout, at, Corruption::EndsBeforeFooter);
            return layout;
        }
        if file_bytes - at < RECORD_HEAD_BYTES {
            stop(
                &mut layout,
                at,
                Corruption::EndsInRecordHead {
                    have_bytes: file_bytes - at,
                },
            );
            return layout;
        }
        let opcode = data[at as usize];
        let len = u64_at(data, at as usize + 1).unwrap_or(u64::MAX);
        let room = file_bytes - at - RECORD_HEAD_BYTES;
        if len > room {
            stop(
                &mut layout,
                at,
                Corruption::RecordPastEnd {
                    opcode,
                    claimed_bytes: len,
                    room_bytes: room,
                },
            );
            return layout;
        }
        let body_start = (at + RECORD_HEAD_BYTES) as usize;
        let first = layout.records.is_empty();
        if first && opcode != op::HEADER {
            stop(&mut layout, at, Corruption::FirstNotHeader { opcode });
            return layout;
        }
        if let Err(reason) = check_record(&mut layout, data, opcode, at, body_start, len) {
            stop(&mut layout, at, reason);
            return layout;
        }
        layout.records.insert(at);
        let next = at + RECORD_HEAD_BYTES + len;
        if opcode == op::FOOTER {
            if file_bytes - next != magic as u64 || !data[next as usize..].eq(mcap::MAGIC) {
                stop(
                    &mut layout,
                    next,
                    Corruption::FooterNotAtEnd {
                        trailing_bytes: file_bytes - next,
                    },
                );
                return layout;
            }
            layout.complete_to = next;
            return layout;
        }
        at = next;
        layout.complete_to = at;
    }
}

/// Checks one record's body; records what readers will look up.
fn check_record(
    layout: &mut Layout,
    data: &[u8],
    opcode: u8,
    at: u64,
    body_start: usize,
    len: u64,
) -> Result<(), Corruption> {
    let body = &data[body_start..body_start + len as usize];
    match opcode {
        0x00 => return Err(Corruption::ReservedOpcode),
        op::HEADER => {
            if !layout.records.is_empty() {
                return Err(Corruption::SecondHeader);
            }
            let (profile, end) = string_at(body, 0).ok_or(Corruption::HeaderProfileCut)?;
            string_at(body, end).ok_or(Corruption::HeaderLibraryCut)?;
            layout.profile = profile.to_string();
        }
        op::FOOTER => {
            if body.len() as u64 != FOOTER_BODY_BYTES {
                return Err(Corruption::FooterSize {
                    bytes: body.len() as u64,
                    expected_bytes: FOOTER_BODY_BYTES,
                });
            }
            let summary_start = u64_at(body, 0).unwrap_or(0);
            let summary_offset_start = u64_at(body, 8).unwrap_or(0);
            for (name, offset) in [
                ("summary start", summary_start),
                ("summary offset start", summary_offset_start),
            ] {
                if offset != 0 && !layout.records.contains(&offset) {
                    return Err(Corruption::FooterOffset {
                        field: name,
                        offset,
                    });
                }
            }
            let crc = u32_at(body, 16).unwrap_or(0);
            if summary_start != 0 && crc != 0 {
                // From the summary's start through the footer's summary offset start field.
                let end = body_start + 16;
                let computed = crc32fast::hash(&data[summary_start as usize..end]);
                if computed != crc {
                    return Err(Corruption::CrcMismatch {
                        checked: Checked::Summary,
                        stored: crc,
                        computed,
                    });
                }
            }
            layout.footer = Some((summary_start, summary_offset_start));
        }
        op::CHUNK => {
            let chunk = check_chunk(at, body, body_start)?;
            layout.chunks.push(chunk);
        }
        op::MESSAGE => {
            if body.len() < MESSAGE_HEAD_BYTES {
                return Err(Corruption::ShortMessage {
                    bytes: body.len(),
                    min_bytes: MESSAGE_HEAD_BYTES,
                });
            }
            layout.loose_messages.push(at);
        }
        op::MESSAGE_INDEX => {
            layout.message_indexes.insert(at);
        }
        op::DATA_END => {
            let crc = u32_at(body, 0).ok_or(Corruption::DataEndCut)?;
            if crc != 0 {
                // Everything before this record, the leading magic included.
                let computed = crc32fast::hash(&data[..at as usize]);
                if computed != crc {
                    layout.data_crc_mismatch = Some(Bad {
                        offset: at,
                        reason: Corruption::CrcMismatch {
                            checked: Checked::DataSection,
                            stored: crc,
                            computed,
                        },
                    });
                }
            }
        }
        op::METADATA => {
            layout
                .metadata
                .insert(at, RECORD_HEAD_BYTES + body.len() as u64);
        }
        _ => {}
    }
    Ok(())
}

/// A message record's fixed part: channel id, sequence, log time, publish time.
pub(crate) const MESSAGE_HEAD_BYTES: usize = 2 + 4 + 8 + 8;

fn check_chunk(at: u64, body: &[u8], body_start: usize) -> Result<ChunkAt, Corruption> {
    let uncompressed_bytes = u64_at(body, 16).ok_or(Corruption::ChunkHeaderCut)?;
    let uncompressed_crc = u32_at(body, 24).ok_or(Corruption::ChunkHeaderCut)?;
    let (compression, end) = string_at(body, 28).ok_or(Corruption::ChunkCompressionCut)?;
    let records_len = u64_at(body, end).ok_or(Corruption::ChunkRecordsLengthCut)?;
    let records_start = end + 8;
    let room = (body.len() - records_start) as u64;
    if records_len != room {
        return Err(Corruption::ChunkRecordsLength {
            said_bytes: records_len,
            room_bytes: room,
        });
    }
    if uncompressed_bytes > MAX_CHUNK_BYTES {
        return Err(Corruption::ChunkTooLarge {
            said_bytes: uncompressed_bytes,
            max_bytes: MAX_CHUNK_BYTES,
        });
    }
    match compression {
        "" if uncompressed_bytes != records_len => {
            return Err(Corruption::UncompressedSize {
                records_bytes: records_len,
                said_bytes: uncompressed_bytes,
            })
        }
        "" | "zstd" | "lz4" => {}
        other => {
            return Err(Corruption::UnknownCompression {
                name: other.chars().take(40).collect(),
            })
        }
    }
    Ok(ChunkAt {
        offset: at,
        record_bytes: RECORD_HEAD_BYTES + body.len() as u64,
        uncompressed_bytes,
        uncompressed_crc,
        compression: compression.to_string(),
        records: body_start + records_start..body_start + body.len(),
    })
}

/// Decompresses a chunk and checks it: exactly the size its header says, and the CRC when one
/// is written. The buffer grows with the output, so a lying header costs nothing.
pub(crate) fn decompress(data: &[u8], chunk: &ChunkAt) -> Result<Vec<u8>, Bad> {
    let bad = |reason: Corruption| Bad {
        offset: chunk.offset,
        reason,
    };
    let src = &data[chunk.records.clone()];
    let want = chunk.uncompressed_bytes;
    let mut out = Vec::with_capacity(want.min(64 << 20) as usize);
    let read = match chunk.compression.as_str() {
        "" => {
            out.extend_from_slice(src);
            Ok(out.len())
        }
        "zstd" => zstd::stream::read::Decoder::with_buffer(src)
            .and_then(|d| d.take(want + 1).read_to_end(&mut out)),
        _ => lz4::Decoder::new(src).and_then(|d| d.take(want + 1).read_to_end(&mut out)),
    };
    read.map_err(|e| {
        bad(Corruption::Decompress {
            source: std::sync::Arc::new(e),
        })
    })?;
    if out.len() as u64 != want {
        return Err(bad(Corruption::DecompressedSize {
            got_bytes: out.len() as u64,
            more: out.len() as u64 > want,
            said_bytes: want,
        }));
    }
    if chunk.uncompressed_crc != 0 {
        let crc = crc32fast::hash(&out);
        if crc != chunk.uncompressed_crc {
            return Err(bad(Corruption::CrcMismatch {
                checked: Checked::Chunk,
                stored: chunk.uncompressed_crc,
                computed: crc,
            }));
        }
    }
    Ok(out)
}

/// One record inside decompressed chunk data: (opcode, body).
pub(crate) fn inner_records(
    records: &[u8],
) -> impl Iterator<Item = Result<(u8, &[u8]), Corruption>> + '_ {
    let mut at = 0usize;
    let mut failed = false;
    std::iter::from_fn(move || {
        if failed || at == records.len() {
            return None;
        }
        let item = (|| {
            let opcode = records[at];
            let len = u64_at(records, at + 1).ok_or(Corruption::InnerCut { at })?;
            let start = at + RECORD_HEAD_BYTES as usize;
            let room = (records.len() - start) as u64;
            if len > room {
                return Err(Corruption::InnerPastEnd {
                    at,
                    claimed_bytes: len,
                    room_bytes: room,
                });
            }
            at = start + len as usize;
            Ok((opcode, &records[start..at]))
        })();
        failed = item.is_err();
        Some(item)
    })
}

/// A message record's body: (channel id, sequence, log time, publish time, data).
pub(crate) fn message(body: &[u8]) -> Option<(u16, u32, u64, u64, &[u8])> {
    if body.len() < MESSAGE_HEAD_BYTES {
        return None;
    }
    Some((
        u16::from_le_bytes([body[0], body[1]]),
        u32_at(body, 2)?,
        u64_at(body, 6)?,
        u64_at(body, 14)?,
        &body[MESSAGE_HEAD_BYTES..],
    ))
}

/// Whether `opcode` is a message record.
pub(crate) fn is_message(opcode: u8) -> bool {
    opcode == op::MESSAGE
}

/// The body of the whole-file record at `offset` (which [`scan`] found).
pub(crate) fn record_body(data: &[u8], offset: u64) -> &[u8] {
    let start = offset as usize + RECORD_HEAD_BYTES as usize;
    let len = u64_at(data, offset as usize + 1).unwrap_or(0) as usize;
    &data[start..start + len]
}

/// Runs `f`, turning a panic into an error: the last line of defence around the mcap crate's
/// parsers, which the checks above keep to records whose lengths are sound.
pub(crate) fn contain<T>(what: &'static str, f: impl FnOnce() -> T) -> Result<T, Corruption> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|panic| {
        let text = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        Corruption::CratePanic { what, text }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corrupt(name: &str) -> Vec<u8> {
        let path = format!("{}/tests/data/corrupt/{name}", env!("CARGO_MANIFEST_DIR"));
        std::fs::read(path).unwrap()
    }

    /// The canary of docs/mcap-crate-panics.md (issue 2 there): when this starts failing, the
    /// crate no longer panics on the input, and the note can go upstream's way (and this test).
    #[test]
    fn the_crate_still_panics_on_a_header_length_of_all_ones() {
        let data = corrupt("issue16_header_length_max.mcap");
        let crate_result = contain("the file", || {
            // As quarter-car 0.1.0's recover read it.
            let lenient = enumset::enum_set!(mcap::read::Options::IgnoreEndMagic);
            mcap::MessageStream::new_with_options(&data, lenient).map(|stream| stream.count())
        });
        let panic = crate_result.expect_err("the mcap crate no longer panics here");
        // (A build with overflow checks panics one step earlier, at the addition.)
        let panic = panic.to_string();
        assert!(
            panic.contains("out of range for slice") || panic.contains("overflow"),
            "{panic}"
        );
        // Ours names the record and its offset instead.
        let layout = scan(&data);
        let bad = layout.stopped.expect("refused");
        assert_eq!(bad.offset, 8, "{bad}");
        assert!(
            bad.reason
                .to_string()
                .contains("claims 18446744073709551615 bytes"),
            "{bad}"
        );
    }

    /// Issue 1 there aborts the process, so it is not run against the crate; ours finds the
    /// damaged chunk by its CRC before any record in it is trusted.
    #[test]
    fn a_damaged_chunk_is_caught_by_its_crc_before_its_records_are_read() {
        let data = corrupt("issue16_zeroed_chunk.mcap");
        let layout = scan(&data);
        assert!(layout.stopped.is_none(), "{:?}", layout.stopped);
        let bad = layout
            .chunks
            .iter()
            .find_map(|c| decompress(&data, c).err())
            .expect("a chunk fails");
        assert_eq!(bad.offset, 46, "{bad}");
        assert!(
            matches!(
                bad.reason,
                Corruption::CrcMismatch { .. }
                    | Corruption::Decompress { .. }
                    | Corruption::DecompressedSize { .. }
            ),
            "{bad}"
        );
    }
}
