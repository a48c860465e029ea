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
pub use reader::{decode_cdr, CdrError, ChannelSummary, Recording, StateSeries, Timed};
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
    #[error("{path}: {reason}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What it said.
        reason: String,
    },
    /// A message could not be serialised.
    #[error("{path}: cannot serialise a message: {reason}")]
    Serialize {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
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
    #[error("{path}: {reason}")]
    NoTopic {
        /// The file.
        path: PathBuf,
        /// What was asked for, and which topics the file has.
        reason: String,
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
        /// What is wrong.
        reason: String,
    },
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
        return Err(RecordError::Invalid {
            path: path.to_path_buf(),
            reason: "the file is empty".into(),
        });
    }
    // Safety of the mapping: recordings are not modified while read (a writer still appending
    // leaves no footer, which the scan refuses).
    unsafe { memmap2::Mmap::map(&file) }.map_err(io)
}

impl RecordError {
    fn mcap(path: &Path, e: mcap::McapError) -> Self {
        match e {
            mcap::McapError::Io(source) => RecordError::Io {
                path: path.to_path_buf(),
                source,
            },
            other => RecordError::Mcap {
                path: path.to_path_buf(),
                reason: other.to_string(),
            },
        }
    }
}
