//! Recordings: MCAP files in the `ros2` profile (INTERFACE.md), written by the node and by
//! batch runs, read back for `info`, `replay`, `recover` and analysis.
//!
//! - [`schema`]: the ros2msg schemas, built from `msg/`.
//! - [`Recorder`]: writing, crash-safe to within a flush interval.
//! - [`LiveRecording`]: the node's recording, fed with [`RecordItem`]s off the loop thread.
//! - [`metadata`]: the `quarter_car` metadata record, one typed contract for every writer and
//!   reader.

pub mod dynamic;
mod live;
pub mod metadata;
mod reader;
mod recover;
pub mod schema;
mod writer;

use std::path::{Path, PathBuf};

pub use live::{LiveRecording, LiveSummary, LiveTopics, RecordItem};
pub use reader::{decode_cdr, ChannelSummary, Recording, StateSeries, Timed};
pub use recover::{recover, RecoverReport};
pub use writer::{
    ChannelId, Qos, Recorder, RecordingSummary, CDR_LE_HEADER, DEFAULT_FLUSH_INTERVAL_NS,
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
