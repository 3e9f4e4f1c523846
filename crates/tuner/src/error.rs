//! The tuner's errors.

/// Errors of the tuner.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// From lfd-core.
    #[error(transparent)]
    Core(#[from] lfd_core::LfdError),
    /// From the learned metric.
    #[error(transparent)]
    Siamese(#[from] siamese::SiameseError),
    /// The metric has no gradient (Fréchet) but gradient descent was asked for.
    #[error("the {0} metric has no gradient; tune it by Bayesian optimization")]
    NoGradient(&'static str),
    /// The Bayesian optimizer failed.
    #[error("Bayesian optimization failed: {0}")]
    Bo(String),
    /// Invalid settings.
    #[error("invalid tuning settings: {0}")]
    Invalid(String),
}

/// Result alias of the tuner.
pub type Result<T, E = TuneError> = std::result::Result<T, E>;
