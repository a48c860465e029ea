//! What can be wrong inside an MCAP file, each case carrying the values found (offsets, sizes,
//! CRCs), so the scan, the reader and recover say it the same way. The offset of the record at
//! fault travels beside it in [`Bad`].

use std::sync::Arc;

/// What is wrong, and where: the byte offset of the record that fails.
#[derive(Debug, Clone)]
pub(crate) struct Bad {
    /// Offset of the record (or field) at fault [bytes from the start of the file].
    pub offset: u64,
    /// What is wrong with it.
    pub reason: Corruption,
}

impl std::fmt::Display for Bad {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "at byte {}: {}", self.offset, self.reason)
    }
}

/// Why a CDR message could not be decoded.
#[derive(Debug, Clone, thiserror::Error)]
pub enum CdrError {
    /// The encapsulation is not plain CDR (little or big endian).
    #[error("unsupported CDR encapsulation 0x{:02x}{:02x} (expected plain CDR)", .0[0], .0[1])]
    Encapsulation([u8; 2]),
    /// The message is shorter than its 4-byte header.
    #[error("message shorter than its CDR header")]
    NoHeader,
    /// The payload does not decode as the type: the CDR decoder's error (shared, so a
    /// [`Corruption`] holding it stays `Clone`).
    #[error(transparent)]
    Decode(Arc<cdr_encoding::Error>),
}

/// What a CRC covers, for [`Corruption::CrcMismatch`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Checked {
    /// The summary section (footer CRC).
    Summary,
    /// The data section (data end CRC).
    DataSection,
    /// A chunk's uncompressed records.
    Chunk,
}

/// What is wrong with a record, a chunk or a message. The decompressor's and the mcap crate's
/// errors are held as they came (shared, so a layout that keeps where it stopped stays `Clone`).
#[derive(Debug, Clone, thiserror::Error)]
pub(crate) enum Corruption {
    #[error("not an MCAP file (it does not start with the MCAP magic)")]
    NotMcap,
    #[error("the file ends before its footer (truncated: was its writer killed?)")]
    EndsBeforeFooter,
    #[error(
        "the file ends inside a record's opcode and length ({have_bytes} of 9 bytes; truncated?)"
    )]
    EndsInRecordHead { have_bytes: u64 },
    #[error("record (opcode 0x{opcode:02x}) claims {claimed_bytes} bytes but only {room_bytes} follow (truncated or a corrupt length)")]
    RecordPastEnd {
        opcode: u8,
        claimed_bytes: u64,
        room_bytes: u64,
    },
    #[error("the first record is opcode 0x{opcode:02x}, not a header")]
    FirstNotHeader { opcode: u8 },
    #[error("the footer is not followed by the end magic and the end of the file ({trailing_bytes} bytes follow it)")]
    FooterNotAtEnd { trailing_bytes: u64 },
    #[error("opcode 0x00 is reserved (a zeroed or corrupt range?)")]
    ReservedOpcode,
    #[error("a second header record")]
    SecondHeader,
    #[error("the header's profile runs past the record")]
    HeaderProfileCut,
    #[error("the header's library runs past the record")]
    HeaderLibraryCut,
    #[error("the footer holds {bytes} bytes, not {expected_bytes}")]
    FooterSize { bytes: u64, expected_bytes: u64 },
    #[error("the footer's {field} {offset} is not the start of a record")]
    FooterOffset { field: &'static str, offset: u64 },
    #[error("{}", crc_text(*checked, *stored, *computed))]
    CrcMismatch {
        checked: Checked,
        stored: u32,
        computed: u32,
    },
    #[error("a message record of {bytes} bytes (at least {min_bytes})")]
    ShortMessage { bytes: usize, min_bytes: usize },
    #[error("a data end record without its CRC")]
    DataEndCut,
    #[error("a chunk record too short for its header")]
    ChunkHeaderCut,
    #[error("the chunk's compression name runs past the record")]
    ChunkCompressionCut,
    #[error("the chunk's records length runs past the record")]
    ChunkRecordsLengthCut,
    #[error("the chunk says its records are {said_bytes} bytes but its record holds {room_bytes}")]
    ChunkRecordsLength { said_bytes: u64, room_bytes: u64 },
    #[error("the chunk says it decompresses to {said_bytes} bytes (more than the {max_bytes} this reader accepts: a corrupt size)")]
    ChunkTooLarge { said_bytes: u64, max_bytes: u64 },
    #[error("an uncompressed chunk of {records_bytes} bytes says it holds {said_bytes}")]
    UncompressedSize { records_bytes: u64, said_bytes: u64 },
    #[error("the chunk's compression {name:?} is not one this reader knows (zstd, lz4, none)")]
    UnknownCompression { name: String },
    #[error("the chunk does not decompress ({source})")]
    Decompress { source: Arc<std::io::Error> },
    #[error("the chunk decompresses to {got_bytes}{} bytes, its header says {said_bytes}", if *.more { " or more" } else { "" })]
    DecompressedSize {
        got_bytes: u64,
        more: bool,
        said_bytes: u64,
    },
    #[error("a record at byte {at} of the chunk's data is cut short")]
    InnerCut { at: usize },
    #[error("a record at byte {at} of the chunk's data claims {claimed_bytes} bytes, {room_bytes} follow")]
    InnerPastEnd {
        at: usize,
        claimed_bytes: u64,
        room_bytes: u64,
    },
    #[error("the mcap crate failed on {what} ({text})")]
    CratePanic { what: &'static str, text: String },
    #[error("a chunk index names a chunk of {bytes} bytes here, and there is none")]
    NoChunkAtIndex { bytes: u64 },
    #[error("the chunk at byte {chunk_at} has a message index here, and there is none")]
    NoMessageIndex { chunk_at: u64 },
    #[error("a metadata index names a record of {bytes} bytes here, and there is none")]
    NoMetadataAtIndex { bytes: u64 },
    #[error("a message record at byte {at} is cut short")]
    MessageCut { at: u64 },
    #[error("a message record cut short")]
    MessageCutInChunk,
    #[error(
        "message {sequence} at byte {at} is on channel {channel}, which the file does not declare"
    )]
    UndeclaredChannel {
        sequence: u32,
        at: u64,
        channel: u16,
    },
    #[error("message {sequence} is on channel {channel}, which is not declared before it")]
    ChannelNotYetDeclared { sequence: u32, channel: u16 },
    #[error("channel {channel} ({topic}) names schema {schema}, which is not declared before it")]
    SchemaNotYetDeclared {
        channel: u16,
        topic: String,
        schema: u16,
    },
    #[error("a record of opcode 0x{opcode:02x} does not parse ({source})")]
    Unparsable {
        opcode: u8,
        source: Arc<mcap::McapError>,
    },
    #[error("message {sequence} on {topic}: {source}")]
    Undecodable {
        sequence: u32,
        topic: String,
        source: CdrError,
    },
    #[error("the chunk at byte {chunk_at} is corrupt ({source})")]
    InChunk {
        chunk_at: u64,
        source: Box<Corruption>,
    },
    #[error("at byte {}: the chunk's records do not check ({source})", .chunk_at)]
    ChunkRecords {
        chunk_at: u64,
        source: Box<Corruption>,
    },
    /// A record at fault, with its offset ("at byte N: ...").
    #[error("{0}")]
    At(Box<Bad>),
}

fn crc_text(checked: Checked, stored: u32, computed: u32) -> String {
    let (what, after) = match checked {
        Checked::Summary => ("the summary's", ""),
        Checked::DataSection => (
            "the data section's",
            ": a record outside the chunks is damaged",
        ),
        Checked::Chunk => ("the chunk's", ""),
    };
    format!("{what} CRC does not match (stored 0x{stored:08x}, computed 0x{computed:08x}){after}")
}

/// What is wrong inside an MCAP file, as [`super::RecordError::Invalid`] carries it: opaque
/// outside `record`, its text names the offsets, sizes, CRCs and opcodes found.
#[derive(Debug, Clone, thiserror::Error)]
#[error(transparent)]
pub struct Damage(pub(crate) Corruption);

impl From<Corruption> for Damage {
    fn from(c: Corruption) -> Self {
        Damage(c)
    }
}

impl From<Bad> for Corruption {
    fn from(bad: Bad) -> Self {
        Corruption::At(Box::new(bad))
    }
}
