//! The one error type of the `dataset` crate.

use std::path::PathBuf;

/// Result alias for this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong while generating, reading or preprocessing datasets.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file or folder could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// An image could not be decoded or encoded.
    #[error("{path}: {message}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A JSON file (label, manifest, index) is malformed.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A dataset folder is not a valid parallax dataset.
    #[error("{path}: {message}")]
    InvalidDataset {
        /// The folder or file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An argument or option is out of range or contradictory.
    #[error("{0}")]
    InvalidArgument(String),
    /// One pair needed more draws than `recipe.validity.max_attempts` allows.
    #[error(
        "pair {index}: no valid camera pair in {attempts} draws (rejected: {rejections}); \
         check recipe.targets and recipe.validity, or the scene's room sizes"
    )]
    TooManyRejections {
        /// Pair index.
        index: u64,
        /// Draws tried.
        attempts: u32,
        /// Rejections by reason, as text.
        rejections: String,
    },
    /// The output folder cannot be used (a file, not empty, another run's folder).
    #[error("{path}: {message}")]
    OutputFolder {
        /// The folder.
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// Re-rendered files differ from the dataset's (`parallax verify`).
    #[error("{count} file(s) differ from a fresh render, first: {first}")]
    Mismatch {
        /// Number of differing files.
        count: usize,
        /// The first differing path.
        first: String,
    },
    /// The scene could not be loaded.
    #[error(transparent)]
    Scene(#[from] scenes::Error),
    /// Rendering failed.
    #[cfg(feature = "render")]
    #[error(transparent)]
    Render(#[from] renderer::Error),
}
