//! The errors of drawing and recording.

/// Errors of drawing and recording.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// From lfd-core (a trajectory, or staging the output file).
    #[error(transparent)]
    Core(#[from] lfd_core::LfdError),
    /// From the simulation (reading an arm's geometry).
    #[error(transparent)]
    Sim(#[from] sim::SimError),
    /// From the evaluation library (a case adapted for a figure).
    #[error(transparent)]
    Harness(#[from] harness::HarnessError),
    /// Adapting a primitive for a figure failed.
    #[error(transparent)]
    Tuning(#[from] tuner::TuneError),
    /// A folder or file could not be made.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A figure's file name ends in neither `.png` nor `.svg`.
    #[error("{0}: figures are written as .png or .svg")]
    Format(String),
    /// The plotting backend failed (its message).
    #[error("drawing a figure: {0}")]
    Draw(String),
    /// The Rerun SDK failed, or is not built in.
    #[error("{0}")]
    Recording(String),
}

/// Result alias of viz.
pub type Result<T, E = VizError> = std::result::Result<T, E>;

#[cfg(feature = "rerun")]
impl From<rerun::RecordingStreamError> for VizError {
    fn from(e: rerun::RecordingStreamError) -> Self {
        VizError::Recording(format!("writing the Rerun recording: {e}"))
    }
}
