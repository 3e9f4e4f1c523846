//! Typed errors of lfd-core.

use std::path::PathBuf;

/// Everything that can go wrong in lfd-core. Messages say what to fix.
#[derive(Debug, thiserror::Error)]
pub enum LfdError {
    /// Arrays whose shapes do not fit together.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    Dimension {
        /// Which quantity had the wrong size.
        what: String,
        /// The size that was required.
        expected: usize,
        /// The size that was given.
        got: usize,
    },
    /// An input larger than the method can handle within a stated budget.
    #[error("{what} is {size}, above the limit of {limit}: {hint}")]
    TooLarge {
        /// Which quantity.
        what: String,
        /// Its size.
        size: usize,
        /// The largest accepted.
        limit: usize,
        /// Why the limit exists and what to do.
        hint: String,
    },
    /// A value that is NaN or infinite where a finite number is required.
    #[error("{what} contains a non-finite value (NaN or infinity) at index {index}")]
    NonFinite {
        /// Which quantity.
        what: String,
        /// Flat index of the first offending value.
        index: usize,
    },
    /// Input that is well formed but cannot be used, e.g. too few points.
    #[error("invalid input: {0}")]
    Invalid(String),
    /// A DMP demonstration whose start equals its goal in some dimension: the forcing term
    /// `f = (...) / (s (g - xi_0))` is undefined there.
    #[error(
        "degenerate demonstration: start and goal coincide in dimension {dim} (|g - xi_0| = {gap:.3e}); \
         the DMP forcing term divides by it — use KMP or a demo whose endpoints differ"
    )]
    DegenerateDemo {
        /// The dimension in which start and goal coincide.
        dim: usize,
        /// The absolute gap |g - xi_0| found.
        gap: f64,
    },
    /// A DMP demonstration whose start equals its goal, for the similarity-scaled forcing term:
    /// there is no start-to-goal direction to turn onto the new one.
    #[error(
        "degenerate demonstration: its start and goal coincide (|g - xi_0| = {gap:.3e}); \
         a similarity-scaled DMP turns the demo's start-to-goal vector onto the new one and has none \
         here — use KMP or a demo whose endpoints differ"
    )]
    ClosedDemo {
        /// The distance |g - xi_0| found.
        gap: f64,
    },
    /// A hyperparameter outside its documented bounds.
    #[error("hyperparameter {name} = {value} is outside [{lo}, {hi}]")]
    ThetaOutOfBounds {
        /// `k_h` or `lambda`.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// A matrix that should be symmetric positive definite is not.
    #[error("{what} is not symmetric positive definite{hint}")]
    NotPositiveDefinite {
        /// Which matrix.
        what: String,
        /// Extra advice.
        hint: String,
    },
    /// A file that cannot be read or parsed. Names the file and the field.
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the field, line or variable.
        message: String,
    },
    /// Operating-system error while reading or writing a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Result alias for lfd-core.
pub type Result<T, E = LfdError> = std::result::Result<T, E>;

impl LfdError {
    /// Shorthand for a [`LfdError::File`] error.
    pub fn file(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        LfdError::File {
            path: path.into(),
            message: message.into(),
        }
    }

    /// Shorthand for a [`LfdError::Dimension`] error.
    pub fn dimension(what: impl Into<String>, expected: usize, got: usize) -> Self {
        LfdError::Dimension {
            what: what.into(),
            expected,
            got,
        }
    }
}

/// Fails with [`LfdError::NonFinite`] at the first NaN or infinity of `values`.
pub fn ensure_finite<'a>(what: &str, values: impl IntoIterator<Item = &'a f64>) -> Result<()> {
    match values.into_iter().position(|v| !v.is_finite()) {
        Some(index) => Err(LfdError::NonFinite {
            what: what.to_string(),
            index,
        }),
        None => Ok(()),
    }
}
