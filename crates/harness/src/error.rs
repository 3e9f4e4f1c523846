//! [`HarnessError`]: what can go wrong running, tuning or scoring a task.

/// Errors of the evaluation library; each says which part failed.
#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    /// An argument the run cannot use (a metric the task does not compare with …).
    #[error("{0}")]
    Invalid(String),
    /// The physics or a scenario file failed.
    #[error(transparent)]
    Sim(#[from] sim::SimError),
    /// Tuning `Theta` failed.
    #[error("tuning failed: {0}")]
    Tuning(#[from] tuner::TuneError),
    /// The learned metric failed.
    #[error(transparent)]
    Siamese(#[from] siamese::SiameseError),
    /// One setting of a task failed.
    #[error("{task} setting {setting}: {source}")]
    Setting {
        /// The task's name.
        task: &'static str,
        /// The setting's name.
        setting: String,
        /// What went wrong.
        source: Box<HarnessError>,
    },
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file's contents are invalid.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// An error from the movement-primitive library.
    #[error(transparent)]
    Core(#[from] lfd_core::LfdError),
}

/// Result with [`HarnessError`].
pub type Result<T> = std::result::Result<T, HarnessError>;
