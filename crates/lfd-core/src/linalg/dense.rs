//! Dense symmetric positive-definite solves. faer's Cholesky is about 4x faster than
//! nalgebra's at the sizes used here (measured in BENCHMARKS.md); every system the structured
//! solves cannot take goes through this factor.

use std::cell::RefCell;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::{Conj, Mat, Par};

use crate::error::{LfdError, Result};

thread_local! {
    /// Square buffers of finished factors, reused so that repeated solves of one size (a tuner
    /// evaluating a KMP a hundred times) neither allocate nor fault in fresh pages.
    static SQUARE_BUFFERS: RefCell<Vec<Mat<f64>>> = const { RefCell::new(Vec::new()) };
}

/// Largest dense SPD system the primitives factor: 5 000 x 5 000 is 200 MB and about 4e10
/// flops, tens of seconds on two cores. A GP-DMP's demonstration points and a KMP's
/// `2 x O x N` system stay within it; a larger input is refused with
/// [`crate::LfdError::TooLarge`] before anything is allocated.
pub const MAX_DENSE_SYSTEM: usize = 5_000;

/// A `size x size` matrix for [`SpdFactor::factor`]; its contents are unspecified (a reused
/// buffer), so the caller writes every entry of the lower triangle.
pub fn square_buffer(size: usize) -> Mat<f64> {
    SQUARE_BUFFERS
        .with(|pool| {
            let mut pool = pool.borrow_mut();
            let i = pool.iter().position(|m| m.nrows() == size)?;
            Some(pool.swap_remove(i))
        })
        .unwrap_or_else(|| Mat::zeros(size, size))
}

/// A Cholesky factor `A = L Lᵀ` of an SPD matrix, held in the matrix's own storage.
pub struct SpdFactor {
    /// `L` in the lower triangle; the strict upper triangle is not meaningful.
    l: Mat<f64>,
}

impl SpdFactor {
    /// Factors `a` (only its lower triangle is read). `what` names the matrix in the error.
    pub fn new(a: &Mat<f64>, what: &str) -> Result<Self> {
        let mut buffer = square_buffer(a.nrows());
        buffer.copy_from(a);
        Self::factor(buffer, what)
    }

    /// Factors `a` in place (only its lower triangle is read), without a copy.
    pub fn factor(mut a: Mat<f64>, what: &str) -> Result<Self> {
        let _ftz = FlushSubnormals::enable();
        let n = a.nrows();
        let mut scratch = MemBuffer::new(llt::factor::cholesky_in_place_scratch::<f64>(
            n,
            Par::Seq,
            Default::default(),
        ));
        let factored = llt::factor::cholesky_in_place(
            a.as_mut(),
            Default::default(),
            Par::Seq,
            MemStack::new(&mut scratch),
            Default::default(),
        );
        let factor = SpdFactor { l: a };
        match factored {
            Ok(_) => Ok(factor),
            Err(_) => Err(LfdError::NotPositiveDefinite {
                what: what.to_string(),
                hint: " (Cholesky failed; raise lambda or regularise the covariances)".into(),
            }),
        }
    }

    /// `A^-1 rhs`.
    pub fn solve(&self, rhs: &Mat<f64>) -> Mat<f64> {
        let mut x = rhs.clone();
        self.solve_in_place(&mut x);
        x
    }

    /// `A^-1 rhs` in place.
    pub fn solve_in_place(&self, rhs: &mut Mat<f64>) {
        let _ftz = FlushSubnormals::enable();
        llt::solve::solve_in_place_with_conj(
            self.l.as_ref(),
            Conj::No,
            rhs.as_mut(),
            Par::Seq,
            MemStack::new(&mut []),
        );
    }
}

impl Drop for SpdFactor {
    fn drop(&mut self) {
        let l = std::mem::replace(&mut self.l, Mat::new());
        // A few buffers per thread cover nested solves; more would only hold memory.
        let _ = SQUARE_BUFFERS.try_with(|pool| {
            let mut pool = pool.borrow_mut();
            if pool.len() < 4 {
                pool.push(l);
            }
        });
    }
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
