//! Recordings: MCAP files in the `ros2` profile (INTERFACE.md), written by the node and by
//! batch runs, read back for `info`, `replay`, `recover` and analysis.
//!
//! - [`schema`]: the ros2msg schemas, built from `msg/`.
//! - [`Recorder`]: writing, crash-safe to within a flush interval.
//! - [`LiveRecording`]: the node's recording, fed with [`RecordItem`]s off the loop thread.
//! - [`closed_loop`]: a closed-loop node recording, typed: commands, modes, delays.
//! - [`metadata`]: the `quarter_car` metadata record, one typed contract for every writer and
//!   reader.
//! - [`sim_events`]: what simulation control did (pauses, steps, resets), typed.

pub mod closed_loop;
mod corruption;
pub use corruption::{CdrError, Damage};
pub mod dynamic;
mod live;
pub mod metadata;
mod reader;
mod recover;
mod scan;
pub mod schema;
pub mod sim_events;
mod writer;

use std::path::{Path, PathBuf};

pub use live::{LiveRecording, LiveSummary, LiveTopics, RecordItem};
pub use reader::{decode_cdr, ChannelSummary, Recording, StateSeries, Timed};
pub use recover::{recover, recoverable, RecoverReport};
pub use writer::{
    ChannelId, Overwrite, Qos, Recorder, RecordingSummary, CDR_LE_HEADER, DEFAULT_FLUSH_INTERVAL_NS,
};

/// What can go wrong with a recording. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The folder of the file does not exist.
    #[error("cannot record to {path}: its folder does not exist")]
    NoFolder {
        /// The file.
        path: PathBuf,
    },
    /// An I/O error.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The MCAP library refused or failed.
    #[error("{path}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The mcap crate's error.
        source: mcap::McapError,
    },
    /// A message could not be serialised.
    #[error("{path}: cannot serialise a message: {source}")]
    Serialize {
        /// The file.
        path: PathBuf,
        /// The CDR encoder's error.
        source: cdr_encoding::Error,
    },
    /// A write to a channel that was never added.
    #[error("no channel with id {id} in this recording")]
    UnknownChannel {
        /// The id.
        id: u16,
    },
    /// A write after finish.
    #[error("{path}: the recording is already finished")]
    Finished {
        /// The file.
        path: PathBuf,
    },
    /// The file has no topic of the type (or the name) asked for.
    #[error("{path}: {}", no_topic_text(.wanted, .have))]
    NoTopic {
        /// The file.
        path: PathBuf,
        /// What was asked for.
        wanted: TopicWanted,
        /// The topics the file has: (topic, schema name) of each channel.
        have: Vec<(String, String)>,
    },
    /// The file to write is already there, and replacing it was not asked for.
    #[error("{path} already exists; it is not replaced without --force")]
    Exists {
        /// The file.
        path: PathBuf,
    },
    /// The file to write is (the same file as) one being read.
    #[error("{path} is the input {input}: a run never writes over what it reads")]
    OwnInput {
        /// The file to write.
        path: PathBuf,
        /// The input it is.
        input: PathBuf,
    },
    /// The path is not a regular file (a folder, a device, a FIFO).
    #[error("{path} is {kind}, not a regular file")]
    NotAFile {
        /// The path.
        path: PathBuf,
        /// What it is instead.
        kind: &'static str,
    },
    /// The file is not a usable recording.
    #[error("{path}: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong (boxed: the error is returned by every reader, and most are fine).
        reason: Box<Unusable>,
    },
}

/// What a reader asked a recording for, as [`RecordError::NoTopic`] names it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TopicWanted {
    /// A topic of message type `schema_name`: the topic `topic`, or any when `None`.
    OfType {
        /// The schema name (`quarter_car_msgs/msg/QuarterCarState`).
        schema_name: String,
        /// The topic named, if one was.
        topic: Option<String>,
    },
    /// The topic of this name, of any type.
    Named(String),
}

fn no_topic_text(wanted: &TopicWanted, have: &[(String, String)]) -> String {
    let have = if have.is_empty() {
        "no topics".to_string()
    } else {
        have.iter()
            .map(|(topic, schema)| format!("{topic} ({schema})"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match wanted {
        TopicWanted::OfType { schema_name, topic } => format!(
            "no {} topic of type {schema_name}; the file has: {have}",
            topic.as_deref().unwrap_or("usable")
        ),
        TopicWanted::Named(topic) => format!("no topic {topic}; the file has: {have}"),
    }
}

/// Why a file is not a usable recording, with what was found.
#[derive(Debug, thiserror::Error)]
pub enum Unusable {
    /// A file of 0 bytes.
    #[error("the file is empty")]
    Empty,
    /// Not MCAP, or a chunk or message that does not decode.
    #[error(transparent)]
    Damaged(Damage),
    /// The layout stops before a complete summary.
    #[error("the file is truncated or corrupt at byte {offset}: {damage}: there is no complete summary; `quarter-car recover IN OUT` rewrites every complete chunk into a valid file")]
    Truncated {
        /// Where the layout stops [bytes].
        offset: u64,
        /// What is wrong there.
        damage: Damage,
    },
    /// A CRC of the data does not match.
    #[error("the file is corrupt at byte {offset}: {damage}; `quarter-car recover IN OUT` keeps every chunk whose own CRC matches")]
    DataCorrupt {
        /// The damaged record or chunk [bytes].
        offset: u64,
        /// What is wrong there.
        damage: Damage,
    },
    /// The summary section does not parse.
    #[error("the summary section is unreadable: {0}")]
    SummaryUnreadable(ReadFault),
    /// No summary section.
    #[error("the file has no summary section (no index); `quarter-car recover IN OUT` rewrites it into an indexed file")]
    NoSummary,
    /// The summary's indexes disagree with the records.
    #[error("the summary does not match the file at byte {offset}: {damage}; `quarter-car recover IN OUT` rebuilds it")]
    SummaryMismatch {
        /// Where they disagree [bytes].
        offset: u64,
        /// How.
        damage: Damage,
    },
    /// A metadata record an index points at does not parse.
    #[error("the metadata record at byte {offset} is corrupt ({fault})")]
    MetadataRecord {
        /// The record [bytes].
        offset: u64,
        /// The reader's failure.
        fault: ReadFault,
    },
    /// A chunk's message indexes do not parse.
    #[error("the message indexes of the chunk at byte {offset} are corrupt ({fault})")]
    MessageIndexes {
        /// The chunk [bytes].
        offset: u64,
        /// The reader's failure.
        fault: ReadFault,
    },
    /// The topic asked for has another message type.
    #[error("topic {topic} has type {found}, not {expected}")]
    WrongType {
        /// The topic.
        topic: String,
        /// Its schema name.
        found: String,
        /// The schema name asked for.
        expected: String,
    },
    /// A state topic without a message.
    #[error("topic {topic} ({schema}) holds no states: nothing to analyse")]
    NoStates {
        /// The topic.
        topic: String,
        /// Its schema name.
        schema: String,
    },
    /// `recover` found no whole chunk with a message.
    #[error("nothing to recover: no whole chunk holds a message ({}; {chunks_left_out} chunks left out)", .first_fault.as_deref().unwrap_or("the file holds no message"))]
    NothingToRecover {
        /// Where the layout stopped, else the first chunk left out and why.
        first_fault: Option<String>,
        /// How many chunks were left out.
        chunks_left_out: usize,
    },
    /// The `quarter_car` metadata breaks the contract.
    #[error(transparent)]
    Metadata(#[from] metadata::MetadataError),
    /// A node's run-time change record (`suspension_mode`, `command_timeout`) lacks a key.
    #[error("a {record} metadata record has no {key}")]
    RecordKeyMissing {
        /// The record's name.
        record: &'static str,
        /// The key.
        key: &'static str,
    },
    /// A run-time change record's key is not a whole number.
    #[error("a {record} metadata record's {key} is not a whole number")]
    RecordKeyNotWhole {
        /// The record's name.
        record: &'static str,
        /// The key.
        key: &'static str,
    },
    /// A run-time change record lacks a key or holds no whole number there.
    #[error("a {record} metadata record has no whole number {key}")]
    RecordNoWholeNumber {
        /// The record's name.
        record: &'static str,
        /// The key.
        key: &'static str,
    },
    /// A recorded damper change whose settings break the model's rules.
    #[error("the {record} {mode:?} from step {from_step}: {error}")]
    RecordedMode {
        /// The record's name.
        record: &'static str,
        /// The mode's word.
        mode: String,
        /// Its `from_step`.
        from_step: i128,
        /// The rule broken.
        error: crate::model::ModelError,
    },
    /// A recorded damper change to a mode this program does not know.
    #[error("a {record} metadata record names the unknown mode {mode:?}")]
    UnknownMode {
        /// The record's name.
        record: &'static str,
        /// The mode's word.
        mode: String,
    },
}

/// How the mcap crate failed on a record: an error it returned, or a panic caught.
#[derive(Debug, thiserror::Error)]
pub enum ReadFault {
    /// A panic of the mcap crate, caught.
    #[error(transparent)]
    Panicked(Damage),
    /// An error it returned.
    #[error(transparent)]
    Mcap(mcap::McapError),
}

impl From<corruption::Corruption> for ReadFault {
    fn from(c: corruption::Corruption) -> Self {
        ReadFault::Panicked(Damage(c))
    }
}

impl From<mcap::McapError> for ReadFault {
    fn from(e: mcap::McapError) -> Self {
        ReadFault::Mcap(e)
    }
}

/// What `read` gave, or `None` when the file has no topic of what it asked for. Every other
/// error stays one: a topic that is there but cannot be read (a corrupt chunk) is never taken
/// for an absent one.
pub fn optional<T>(read: Result<T, RecordError>) -> Result<Option<T>, RecordError> {
    match read {
        Ok(value) => Ok(Some(value)),
        Err(RecordError::NoTopic { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Refuses `output` when it is the same file as one of `inputs`, by file identity (device and
/// inode), so a symlink or a hard link to an input is caught as well as the input's own name.
/// An output that does not exist yet cannot be an input.
pub fn refuse_own_input(output: &Path, inputs: &[&Path]) -> Result<(), RecordError> {
    use std::os::unix::fs::MetadataExt;
    let Ok(out) = std::fs::metadata(output) else {
        return Ok(());
    };
    for input in inputs {
        if let Ok(i) = std::fs::metadata(input) {
            if (i.dev(), i.ino()) == (out.dev(), out.ino()) {
                return Err(RecordError::OwnInput {
                    path: output.to_path_buf(),
                    input: input.to_path_buf(),
                });
            }
        }
    }
    Ok(())
}

/// Opens a recording to read and maps it: only a regular file (following symlinks), checked
/// before opening, so a FIFO never blocks and a folder or device gets a clear refusal.
fn map_regular(path: &Path) -> Result<memmap2::Mmap, RecordError> {
    use std::os::unix::fs::FileTypeExt;
    let io = |source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    };
    let kind = std::fs::metadata(path).map_err(io)?.file_type();
    let not = |kind| {
        Err(RecordError::NotAFile {
            path: path.to_path_buf(),
            kind,
        })
    };
    if kind.is_dir() {
        return not("a folder");
    } else if kind.is_fifo() {
        return not("a FIFO");
    } else if kind.is_char_device() || kind.is_block_device() {
        return not("a device");
    } else if kind.is_socket() {
        return not("a socket");
    } else if !kind.is_file() {
        return not("not a file");
    }
    let file = std::fs::File::open(path).map_err(io)?;
    if file.metadata().map_err(io)?.len() == 0 {
        return Err(RecordError::invalid(path, Unusable::Empty));
    }
    // Safety of the mapping: recordings are not modified while read (a writer still appending
    // leaves no footer, which the scan refuses).
    unsafe { memmap2::Mmap::map(&file) }.map_err(io)
}

impl RecordError {
    /// [`RecordError::Invalid`]: `path` is not a usable recording, for `reason`.
    pub fn invalid(path: &Path, reason: impl Into<Unusable>) -> Self {
        RecordError::Invalid {
            path: path.to_path_buf(),
            reason: Box::new(reason.into()),
        }
    }

    fn mcap(path: &Path, e: mcap::McapError) -> Self {
        match e {
            mcap::McapError::Io(source) => RecordError::Io {
                path: path.to_path_buf(),
                source,
            },
            source => RecordError::Mcap {
                path: path.to_path_buf(),
                source,
            },
        }
    }
}
