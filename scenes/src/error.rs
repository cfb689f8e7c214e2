//! The one error type of the `scenes` crate.

use std::path::PathBuf;

/// Result alias for this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong while reading scene files and meshes.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A JSON file is malformed or does not match the schema.
    #[error("{path}:{line}:{column}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line of the fault.
        line: usize,
        /// 1-based column of the fault.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A scene file parsed but its content is invalid (bad number, missing name, ...).
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A mesh file (glTF/OBJ) is malformed.
    #[error("{path}: {message}")]
    Mesh {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A texture image could not be decoded.
    #[error("{path}: cannot decode image: {message}")]
    Image {
        /// The image file (or the mesh that embeds it).
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A value that is not tied to a file is out of range (e.g. a camera).
    #[error("{0}")]
    Value(String),
}
