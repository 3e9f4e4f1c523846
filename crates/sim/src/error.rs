//! [`SimError`]: everything that can go wrong loading a robot, a scenario or running a scene.

use std::path::PathBuf;

/// Errors of the simulation crate; each names the file and field it concerns where there is one.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A URDF file could not be read or parsed.
    #[error("{path}: {message}")]
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A scenario file could not be read, parsed or holds an invalid value.
    #[error("{path}: field `{field}`: {message}")]
    Scenario {
        /// The scenario file.
        path: PathBuf,
        /// The offending field (dotted path), or `-` for the whole file.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// A target the arm cannot reach.
    #[error("unreachable: {0}")]
    Unreachable(String),
    /// Invalid arguments passed to the simulation (wrong dimensions, NaN ...).
    #[error("{0}")]
    Invalid(String),
    /// An error from the movement-primitive library.
    #[error(transparent)]
    Core(#[from] lfd_core::LfdError),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

impl From<InvalidValue> for SimError {
    fn from(e: InvalidValue) -> Self {
        SimError::Invalid(e.0)
    }
}

/// A value outside its allowed range; the message names the field (`hole: friction must be a
/// finite number >= 0, got -1`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct InvalidValue(pub String);

/// A pose the arm cannot reach with the task's tool, or an object inside the arm's base.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct OutOfReach(pub String);

/// A physics step that panicked inside rapier or left a non-finite or runaway body state.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct UnstableStep(pub String);

/// Result with [`SimError`].
pub type Result<T> = std::result::Result<T, SimError>;
