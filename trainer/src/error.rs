//! The one error type of the `trainer` crate.

use std::path::PathBuf;

/// Result alias for this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong while training, evaluating or predicting.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading a dataset or preprocessing an image failed.
    #[error(transparent)]
    Dataset(#[from] dataset::Error),
    /// A file or folder could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A JSON file (run config, model config, checkpoint state) is malformed.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Weights or optimiser state could not be saved or loaded.
    #[error("{path}: {message}")]
    Record {
        /// The record file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A run folder is missing a file or does not match what is asked of it.
    #[error("{path}: {message}")]
    Run {
        /// The run folder or file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An option, model config or input is out of range or contradictory.
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Error {
        let path = path.into();
        move |source| Error::Io { path, source }
    }
}
