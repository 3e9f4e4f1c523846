//! Matrix products through the `gemm` crate (AVX2/AVX-512 kernels chosen at run time) on
//! strided `f32` views, and the buffers they write.

use gemm::Parallelism;

/// A read-only matrix: element `(i, j)` at `data[i·rs + j·cs]`.
#[derive(Clone, Copy)]
pub(crate) struct Mat<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    rs: usize,
    cs: usize,
}

impl<'a> Mat<'a> {
    pub(crate) fn row_major(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Mat {
            data,
            rows,
            cols,
            rs: cols,
            cs: 1,
        }
    }

    pub(crate) fn t(self) -> Self {
        Mat {
            rows: self.cols,
            cols: self.rows,
            rs: self.cs,
            cs: self.rs,
            ..self
        }
    }
}

/// `dst = a · b`, or `dst += a · b` when `accumulate`; `dst` is row-major `a.rows x b.cols`.
pub(crate) fn matmul(dst: &mut [f32], a: Mat, b: Mat, accumulate: bool, parallelism: Parallelism) {
    assert_eq!(a.cols, b.rows, "inner dimensions of a matrix product");
    assert!(
        dst.len() >= a.rows * b.cols,
        "product's destination too small"
    );
    for m in [&a, &b] {
        if m.rows > 0 && m.cols > 0 {
            assert!(
                (m.rows - 1) * m.rs + (m.cols - 1) * m.cs < m.data.len(),
                "matrix view outside its data"
            );
        }
    }
    if a.rows == 0 || b.cols == 0 {
        return;
    }
    if a.cols == 0 {
        if !accumulate {
            dst[..a.rows * b.cols].fill(0.0);
        }
        return;
    }
    // SAFETY: the asserts above keep every index gemm touches inside `dst`, `a.data` and
    // `b.data`; `dst` is borrowed mutably, so it aliases neither input.
    unsafe {
        gemm::gemm(
            a.rows,
            b.cols,
            a.cols,
            dst.as_mut_ptr(),
            1,
            b.cols as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
}

/// `out` resized to `len` values without clearing them: for outputs written in full.
pub(crate) fn sized(out: &mut Vec<f32>, len: usize) -> &mut Vec<f32> {
    out.resize(len, 0.0);
    out
}
