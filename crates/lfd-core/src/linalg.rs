//! Dense symmetric positive-definite solves. faer's Cholesky is about 4x faster than
//! nalgebra's at the sizes used here (measured in BENCHMARKS.md), so the heavy solves go through
//! this one module; nalgebra stays the public currency.

use faer::linalg::solvers::{Llt, Solve};
use faer::{Mat, Side};

use crate::error::{LfdError, Result};

/// A Cholesky factor `A = L Lᵀ` of an SPD matrix.
pub struct SpdFactor {
    llt: Llt<f64>,
}

impl SpdFactor {
    /// Factors `a` (only its lower triangle is read). `what` names the matrix in the error.
    pub fn new(a: &Mat<f64>, what: &str) -> Result<Self> {
        a.llt(Side::Lower)
            .map(|llt| SpdFactor { llt })
            .map_err(|_| LfdError::NotPositiveDefinite {
                what: what.to_string(),
                hint: " (Cholesky failed; raise lambda or regularise the covariances)".into(),
            })
    }

    /// `A^-1 rhs`.
    pub fn solve(&self, rhs: &Mat<f64>) -> Mat<f64> {
        self.llt.solve(rhs)
    }

    /// `A^-1 rhs` in place.
    pub fn solve_in_place(&self, rhs: &mut Mat<f64>) {
        self.llt.solve_in_place(rhs.as_mut());
    }

    /// The lower-triangular factor `L`.
    pub fn l(&self) -> faer::MatRef<'_, f64> {
        self.llt.L()
    }
}

/// `a b` for faer matrices.
pub fn matmul(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    a * b
}
