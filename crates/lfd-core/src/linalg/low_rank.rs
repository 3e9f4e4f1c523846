//! `K + D` with `K` numerically low rank: a pivoted (partial) Cholesky factor `K ≈ L Lᵀ` that
//! stops at a stated residual, and the Woodbury identity around the block-diagonal `D`.
//!
//! Points whose `D` block is far smaller than the rest ("sharp" points: desired points pinned
//! with a variance of 1e-6) would make the residual bound `trace(E) / lambda_min(D)` useless, so
//! they are eliminated exactly by a Schur complement: with `R` the regular rows and `P` the
//! sharp ones, `A_RR` is solved by Woodbury and `S = A_PP - A_PR A_RR^-1 A_RP` (a few rows) by a
//! dense factor.

use faer::Mat;
use faer::linalg::matmul::matmul;
use faer::{Accum, Par};

use super::dense::SpdFactor;
use super::small::{cholesky_small, dot, solve_small};
use super::system::KernelSystem;
use crate::error::Result;

/// `K_RR ≈ L Lᵀ` from pivoted Cholesky, `L` is `|R| x rank`.
pub struct PivotedCholesky {
    /// The factor, one column per pivot.
    pub l: Mat<f64>,
    /// `trace(K_RR - L Lᵀ)`, an upper bound on the spectral norm of the residual.
    pub residual_trace: f64,
}

/// Pivoted Cholesky of `K` restricted to the scalar rows `rows` (whole points, `w` rows each,
/// in order). Stops once the residual trace is at most
/// `stop`; `None` if that needs more than `max_rank` columns.
pub fn pivoted_cholesky<S: KernelSystem + ?Sized>(
    system: &S,
    rows: &[usize],
    max_rank: usize,
    stop: f64,
) -> Option<PivotedCholesky> {
    let w = system.block_size();
    let n = rows.len();
    let mut block = vec![0.0; w * w];
    let mut residual: Vec<f64> = rows
        .iter()
        .map(|&r| {
            system.kernel_block(r / w, r / w, &mut block);
            let p = r % w;
            block[p * w + p]
        })
        .collect();
    // columns of L, stored contiguously (column k at k*n)
    let mut columns: Vec<f64> = Vec::with_capacity(n * max_rank.min(n));
    let mut pivot_rows: Vec<usize> = Vec::new();
    let mut column = vec![0.0; n];
    let mut trace: f64 = residual.iter().sum();
    let mut history = vec![trace];
    while trace > stop {
        let k = pivot_rows.len();
        if k == max_rank || k == n {
            return None;
        }
        // A squared-exponential spectrum decays at least geometrically, ever faster: if the
        // rate of the last eight pivots cannot reach `stop` within `max_rank`, stop trying.
        if k >= 16 && k >= max_rank / 3 {
            let rate = (trace / history[k - 8]).powf(1.0 / 8.0);
            if rate >= 1.0 || trace * rate.powi((max_rank - k) as i32) > stop {
                return None;
            }
        }
        let (pivot, &d) = residual
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))?;
        if d <= 0.0 {
            break;
        }
        // K between every row and the pivot row, one block per point (rows come in whole points)
        let (pp, pq) = (rows[pivot] / w, rows[pivot] % w);
        for (chunk, out) in rows.chunks(w).zip(column.chunks_mut(w)) {
            system.kernel_block(chunk[0] / w, pp, &mut block);
            for (p, c) in out.iter_mut().enumerate() {
                *c = block[p * w + pq];
            }
        }
        // subtract the earlier columns' contribution: column -= L[:, :k] L[pivot, :k]ᵀ
        for j in 0..k {
            let lj = &columns[j * n..(j + 1) * n];
            let coefficient = lj[pivot];
            if coefficient != 0.0 {
                for (c, l) in column.iter_mut().zip(lj) {
                    *c -= coefficient * l;
                }
            }
        }
        let scale = 1.0 / d.sqrt();
        for c in column.iter_mut() {
            *c *= scale;
        }
        column[pivot] = d.sqrt();
        for (r, c) in residual.iter_mut().zip(&column) {
            *r = (*r - c * c).max(0.0);
        }
        // an earlier pivot's residual stays 0: the new column vanishes there
        residual[pivot] = 0.0;
        columns.extend_from_slice(&column);
        pivot_rows.push(pivot);
        trace = residual.iter().sum();
        history.push(trace);
    }
    let rank = pivot_rows.len();
    let l = Mat::<f64>::from_fn(n, rank, |i, j| columns[j * n + i]);
    Some(PivotedCholesky {
        l,
        residual_trace: trace,
    })
}

/// A factored `K + D` with low-rank `K`, the sharp points eliminated by a Schur complement.
pub struct LowRankSolve {
    size: usize,
    block_size: usize,
    /// Scalar rows of the regular points, then of the sharp points.
    regular: Vec<usize>,
    sharp: Vec<usize>,
    /// Inverses of the regular points' `D` blocks, row-major.
    noise_factors: Vec<f64>,
    l: Mat<f64>,
    /// `D_R^-1 L`.
    v: Mat<f64>,
    capacitance: SpdFactor,
    /// `A_RR^-1 A_RP` and `A_PR`.
    regular_of_sharp: Mat<f64>,
    sharp_rows: Mat<f64>,
    schur: Option<SpdFactor>,
}

impl LowRankSolve {
    /// Factors `K + D` with the points `sharp_points` eliminated exactly; `None` when `K`
    /// restricted to the other points needs more than `max_rank` columns to bring the residual
    /// trace to `stop`.
    pub fn new<S: KernelSystem + ?Sized>(
        system: &S,
        noise: &[f64],
        sharp_points: &[usize],
        max_rank: usize,
        stop: f64,
        what: &str,
    ) -> Result<Option<Self>> {
        let w = system.block_size();
        let m = system.points();
        let mut is_sharp = vec![false; m];
        for &p in sharp_points {
            is_sharp[p] = true;
        }
        let rows_of = |pick: bool| -> Vec<usize> {
            (0..m)
                .filter(|&p| is_sharp[p] == pick)
                .flat_map(|p| p * w..(p + 1) * w)
                .collect()
        };
        let (regular, sharp) = (rows_of(false), rows_of(true));
        let Some(factor) = pivoted_cholesky(system, &regular, max_rank, stop) else {
            return Ok(None);
        };
        let (nr, rank) = (regular.len(), factor.l.ncols());
        // the inverse of each regular D block (w x w, SPD), through its Cholesky factor
        let mut noise_factors = Vec::with_capacity(nr * w);
        for chunk in regular.chunks(w) {
            let p = chunk[0] / w;
            let mut g = noise[p * w * w..(p + 1) * w * w].to_vec();
            if !cholesky_small(&mut g, w) {
                return Ok(None);
            }
            let mut inverse = vec![0.0; w * w];
            let mut unit = vec![0.0; w];
            for q in 0..w {
                unit.fill(0.0);
                unit[q] = 1.0;
                solve_small(&g, w, &mut unit);
                for p in 0..w {
                    inverse[p * w + q] = unit[p];
                }
            }
            noise_factors.extend_from_slice(&inverse);
        }
        let mut v = factor.l.clone();
        noise_solve(&noise_factors, w, &mut v);
        let mut c = Mat::<f64>::identity(rank, rank);
        matmul(
            c.as_mut(),
            Accum::Add,
            factor.l.transpose(),
            v.as_ref(),
            1.0,
            Par::Seq,
        );
        let Ok(capacitance) = SpdFactor::factor(c, what) else {
            return Ok(None);
        };
        let mut solve = LowRankSolve {
            size: m * w,
            block_size: w,
            regular,
            sharp,
            noise_factors,
            v,
            l: factor.l,
            capacitance,
            regular_of_sharp: Mat::zeros(0, 0),
            sharp_rows: Mat::zeros(0, 0),
            schur: None,
        };
        if !solve.sharp.is_empty() {
            let np = solve.sharp.len();
            let mut block = vec![0.0; w * w];
            let mut a_rp = Mat::<f64>::zeros(nr, np);
            let mut a_pp = Mat::<f64>::zeros(np, np);
            for (b, chunk) in solve.sharp.chunks(w).enumerate() {
                let sp = chunk[0] / w;
                for (a, rchunk) in solve.regular.chunks(w).enumerate() {
                    system.kernel_block(rchunk[0] / w, sp, &mut block);
                    for p in 0..w {
                        for q in 0..w {
                            a_rp[(a * w + p, b * w + q)] = block[p * w + q];
                        }
                    }
                }
                for (a, pchunk) in solve.sharp.chunks(w).enumerate() {
                    let pp = pchunk[0] / w;
                    system.kernel_block(pp, sp, &mut block);
                    for p in 0..w {
                        for q in 0..w {
                            let mut v = block[p * w + q];
                            if pp == sp {
                                v += noise[pp * w * w + p * w + q];
                            }
                            a_pp[(a * w + p, b * w + q)] = v;
                        }
                    }
                }
            }
            let mut x = a_rp.clone();
            solve.solve_regular(&mut x);
            let mut schur = a_pp;
            matmul(
                schur.as_mut(),
                Accum::Add,
                a_rp.transpose(),
                x.as_ref(),
                -1.0,
                Par::Seq,
            );
            // S loses digits to cancellation when the sharp points are nearly determined by
            // the rest; a factor that fails here is left to the dense solve
            let Ok(schur) = SpdFactor::factor(schur, what) else {
                return Ok(None);
            };
            solve.schur = Some(schur);
            solve.regular_of_sharp = x;
            solve.sharp_rows = a_rp.transpose().to_owned();
        }
        Ok(Some(solve))
    }

    /// `A_RR^-1 x` in place (`x` has `|R|` rows): Woodbury.
    fn solve_regular(&self, x: &mut Mat<f64>) {
        noise_solve(&self.noise_factors, self.block_size, x);
        let mut u = Mat::<f64>::zeros(self.l.ncols(), x.ncols());
        matmul(
            u.as_mut(),
            Accum::Replace,
            self.l.transpose(),
            x.as_ref(),
            1.0,
            Par::Seq,
        );
        self.capacitance.solve_in_place(&mut u);
        matmul(
            x.as_mut(),
            Accum::Add,
            self.v.as_ref(),
            u.as_ref(),
            -1.0,
            Par::Seq,
        );
    }

    /// `A^-1 rhs` in place.
    pub fn solve_in_place(&self, rhs: &mut Mat<f64>) {
        debug_assert_eq!(rhs.nrows(), self.size);
        let cols = rhs.ncols();
        let mut y = Mat::<f64>::from_fn(self.regular.len(), cols, |i, c| rhs[(self.regular[i], c)]);
        self.solve_regular(&mut y);
        if let Some(schur) = &self.schur {
            let mut t = Mat::<f64>::from_fn(self.sharp.len(), cols, |i, c| rhs[(self.sharp[i], c)]);
            matmul(
                t.as_mut(),
                Accum::Add,
                self.sharp_rows.as_ref(),
                y.as_ref(),
                -1.0,
                Par::Seq,
            );
            schur.solve_in_place(&mut t);
            matmul(
                y.as_mut(),
                Accum::Add,
                self.regular_of_sharp.as_ref(),
                t.as_ref(),
                -1.0,
                Par::Seq,
            );
            for (i, &r) in self.sharp.iter().enumerate() {
                for c in 0..cols {
                    rhs[(r, c)] = t[(i, c)];
                }
            }
        }
        for (i, &r) in self.regular.iter().enumerate() {
            for c in 0..cols {
                rhs[(r, c)] = y[(i, c)];
            }
        }
    }
}

/// `D^-1 x` in place, `D` block diagonal given by the inverses of its `w x w` blocks.
fn noise_solve(inverses: &[f64], w: usize, x: &mut Mat<f64>) {
    let mut block = vec![0.0; w];
    for c in 0..x.ncols() {
        let col = x
            .col_mut(c)
            .try_as_col_major_mut()
            .expect("a Mat column is contiguous");
        let col = col.as_slice_mut();
        if w == 1 {
            for (v, inverse) in col.iter_mut().zip(inverses) {
                *v *= inverse;
            }
            continue;
        }
        for (inverse, x) in inverses.chunks(w * w).zip(col.chunks_mut(w)) {
            block.copy_from_slice(x);
            for (p, v) in x.iter_mut().enumerate() {
                *v = dot(&inverse[p * w..(p + 1) * w], &block);
            }
        }
    }
}
