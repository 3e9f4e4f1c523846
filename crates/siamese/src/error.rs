//! Typed errors of the siamese crate.

use std::path::PathBuf;

/// What can go wrong while generating triplets, training, or loading weights.
#[derive(Debug, thiserror::Error)]
pub enum SiameseError {
    /// An error from lfd-core (bad trajectory, dimension, …).
    #[error(transparent)]
    Core(#[from] lfd_core::LfdError),
    /// Weights whose metadata does not fit what is asked of them.
    #[error("{}: {message}", path.display())]
    Metadata {
        /// The weights or metadata file.
        path: PathBuf,
        /// What does not match, and what to do.
        message: String,
    },
    /// File-system error.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Invalid settings or input.
    #[error("invalid input: {0}")]
    Invalid(String),
}

/// Result alias of the siamese crate.
pub type Result<T, E = SiameseError> = std::result::Result<T, E>;
