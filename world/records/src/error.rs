//! Why a run's records could not be written (shared by the recorder and the plots).

use std::io;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a run could not be recorded.
#[derive(Debug, Error)]
pub enum RecordError {
    /// A file of the run directory could not be written.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: io::Error,
    },
    /// A record could not be read back.
    #[error("{path}: {message}")]
    Replay {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// run.mcap could not be written (the other records are whole).
    #[error("{path}: {message}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A picture could not be drawn.
    #[error("{path}: cannot draw: {message}")]
    Plot {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

pub(crate) fn io_at(path: &Path) -> impl FnOnce(io::Error) -> RecordError + '_ {
    move |source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    }
}
