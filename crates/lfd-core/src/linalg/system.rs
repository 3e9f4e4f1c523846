//! [`KernelSystem`]: how a primitive describes its matrix `K + D` to the solvers, block by block.

use super::small::{dot, smallest_eigenvalue};

/// A kernel system `A = K + D` described by its blocks: `w` rows per point, row `i·w + p`.
pub trait KernelSystem {
    /// Number of points.
    fn points(&self) -> usize;
    /// Rows per point (1 for a GP, `2·O` for a KMP over positions and velocities).
    fn block_size(&self) -> usize;
    /// The scalar coordinate of point `i` (a time or a phase) the kernel decays along.
    fn coordinate(&self, i: usize) -> f64;
    /// `K`'s `w x w` block between points `i` and `j`, row-major into `out`.
    fn kernel_block(&self, i: usize, j: usize, out: &mut [f64]);
    /// `D`'s block of point `i`, row-major into `out`; symmetric positive definite.
    fn noise_block(&self, i: usize, out: &mut [f64]);
    /// An upper bound on `|K|` entries between points `distance` apart, non-increasing
    /// wherever it is below 1e-3.
    fn kernel_bound(&self, distance: f64) -> f64;
    /// The smallest eigenvalue of `D`'s block of point `i`, `block` (from
    /// [`KernelSystem::noise_block`]); a system that knows it without a decomposition says so.
    fn noise_smallest_eigenvalue(&self, _i: usize, block: &[f64]) -> f64 {
        smallest_eigenvalue(block, self.block_size())
    }
    /// `out = K x` (a system with structure inside its blocks can do this faster).
    fn apply_kernel(&self, x: &[f64], out: &mut [f64]) {
        let (m, w) = (self.points(), self.block_size());
        let mut block = vec![0.0; w * w];
        out.fill(0.0);
        for i in 0..m {
            for j in 0..m {
                self.kernel_block(i, j, &mut block);
                for p in 0..w {
                    let row = &block[p * w..(p + 1) * w];
                    out[i * w + p] += dot(row, &x[j * w..(j + 1) * w]);
                }
            }
        }
    }
}
