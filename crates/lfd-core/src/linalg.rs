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
        let _ftz = FlushSubnormals::enable();
        a.llt(Side::Lower)
            .map(|llt| SpdFactor { llt })
            .map_err(|_| LfdError::NotPositiveDefinite {
                what: what.to_string(),
                hint: " (Cholesky failed; raise lambda or regularise the covariances)".into(),
            })
    }

    /// `A^-1 rhs`.
    pub fn solve(&self, rhs: &Mat<f64>) -> Mat<f64> {
        let _ftz = FlushSubnormals::enable();
        self.llt.solve(rhs)
    }

    /// `A^-1 rhs` in place.
    pub fn solve_in_place(&self, rhs: &mut Mat<f64>) {
        let _ftz = FlushSubnormals::enable();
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

/// While alive, the current thread treats subnormal floats (below 2.2e-308) as zero.
///
/// Squared-exponential Gram matrices with large `k_h` hold entries that decay far below 1e-300,
/// and a Cholesky factor of them fills with subnormal products that x86 processes ~100x slower
/// (measured: an 800 x 800 KMP factor took 150 ms instead of 9 ms). Values that small are far
/// below the rounding of the O(1) entries, so flushing them changes no result.
pub struct FlushSubnormals {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

impl FlushSubnormals {
    /// Sets the flush-to-zero and denormals-are-zero bits; dropping restores the previous mode.
    pub fn enable() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let mut saved: u32 = 0;
            // SAFETY: stmxcsr/ldmxcsr read and write this thread's SSE control register only;
            // the pointers are to live local variables.
            unsafe {
                std::arch::asm!("stmxcsr [{}]", in(reg) &mut saved, options(nostack, preserves_flags));
                let flushed = saved | 0x8040;
                std::arch::asm!("ldmxcsr [{}]", in(reg) &flushed, options(nostack, preserves_flags, readonly));
            }
            FlushSubnormals { saved }
        }
        #[cfg(not(target_arch = "x86_64"))]
        FlushSubnormals {}
    }
}

impl Drop for FlushSubnormals {
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: restores the value read in `enable`.
        unsafe {
            std::arch::asm!("ldmxcsr [{}]", in(reg) &self.saved, options(nostack, preserves_flags, readonly));
        }
    }
}
