//! The solver for a kernel system `A = K + D`, chosen from the matrix.
//!
//! `K` is a squared-exponential kernel (or its extension to velocities) over points with a
//! scalar coordinate, `D` block diagonal and SPD. Three factors, each held to a relative error
//! of at most [`SolveOptions::tolerance`] in `A^-1 b` against the exact matrix:
//! - [`SolverKind::Envelope`]: entries between points farther apart than a cut-off are dropped
//!   so that the dropped part `E` has `‖E‖ <= size · bound(cut-off) <= tol · lambda_min(D)`; the
//!   rest, points ordered by coordinate, is an envelope factored exactly
//!   (`‖A_env^-1 - A^-1‖ / ‖A^-1‖ <= tol / (1 - tol)`).
//! - [`SolverKind::LowRank`]: pivoted Cholesky `K ≈ L Lᵀ` until `trace(K - L Lᵀ) <=
//!   tol · lambda_min(D)` over the regular points, Woodbury around `D`, the sharp points (a `D`
//!   block a thousand times smaller than the median) eliminated exactly.
//!   Used only while Woodbury's rounding stays small ([`MAX_CERTIFIED_CONDITION`]).
//!
//! Rounding adds about `eps · cond(A)` to any factor, dense included. Where the cheap bound on
//! the condition number cannot certify 1e-9, a structured factor is kept only if it solves a
//! probe with a known solution to [`PROBE_TOLERANCE`].
//! - [`SolverKind::Dense`]: the whole matrix, faer's Cholesky.
//!
//! The envelope is taken when it costs under a sixteenth of the dense factor's multiply-adds (its
//! scalar loops run at about a sixth of faer's rate, measured); the low-rank factor when a rank
//! of at most an eighth of the size meets the bound; the dense factor otherwise. A failed
//! attempt must stay cheap beside the dense factor a tuner falls back to at most of its Theta.

use faer::Mat;

use super::dense::{MAX_DENSE_SYSTEM, SpdFactor, square_buffer};
use super::envelope::Envelope;
use super::low_rank::LowRankSolve;
use super::small::dot;
use super::system::KernelSystem;
use crate::error::{LfdError, Result};

/// Largest bound on a condition number — `trace(A) / lambda_min(D)` for the whole system,
/// `1 + trace(K_RR) / lambda_min(D_R)` for Woodbury's capacitance matrix — at which rounding
/// (about `eps · cond`) is certified to stay below 1e-9. Woodbury needs it; a system above it
/// takes a structured factor only after a probe.
pub const MAX_CERTIFIED_CONDITION: f64 = 1e7;

/// Largest relative error a structured factor may show on the probe `A x = A 1±` (a known
/// solution) when the condition bound cannot certify it.
pub const PROBE_TOLERANCE: f64 = 1e-9;

/// Which factor a [`StructuredSolve`] holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverKind {
    /// The whole matrix.
    Dense,
    /// Points ordered by coordinate, negligible far entries dropped.
    Envelope,
    /// Pivoted Cholesky of `K` with Woodbury around `D`.
    LowRank,
}

/// Which factors a [`StructuredSolve`] may choose, and the error it is held to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// Bound on the relative error of `A^-1 b` a structured factor must meet (default 1e-12).
    pub tolerance: f64,
    /// Allow [`SolverKind::Envelope`].
    pub envelope: bool,
    /// Allow [`SolverKind::LowRank`].
    pub low_rank: bool,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            tolerance: 1e-12,
            envelope: true,
            low_rank: true,
        }
    }
}

impl SolveOptions {
    /// The dense factor only.
    pub const DENSE: SolveOptions = SolveOptions {
        tolerance: 1e-12,
        envelope: false,
        low_rank: false,
    };
}

/// A factored kernel system.
pub struct StructuredSolve {
    factor: Factor,
}

enum Factor {
    Dense(SpdFactor),
    Envelope {
        envelope: Envelope,
        /// Sorted row -> matrix row.
        order: Vec<usize>,
    },
    LowRank(Box<LowRankSolve>),
}

impl StructuredSolve {
    /// Factors `system` with the cheapest factor that meets `options`. `what` names the matrix
    /// in errors.
    pub fn new<S: KernelSystem + ?Sized>(
        system: &S,
        options: SolveOptions,
        what: &str,
    ) -> Result<Self> {
        let (m, w) = (system.points(), system.block_size());
        let size = m * w;
        if size > MAX_DENSE_SYSTEM {
            return Err(LfdError::TooLarge {
                what: what.to_string(),
                size,
                limit: MAX_DENSE_SYSTEM,
                hint: "use fewer points".into(),
            });
        }
        let mut noise = vec![0.0; m * w * w];
        let mut smallest = vec![f64::INFINITY; m];
        for (i, chunk) in noise.chunks_mut(w * w).enumerate() {
            system.noise_block(i, chunk);
            smallest[i] = system.noise_smallest_eigenvalue(i, chunk);
        }
        let lambda_min = smallest.iter().copied().fold(f64::INFINITY, f64::min);
        let structured = lambda_min > 0.0 && lambda_min.is_finite() && size >= 16;
        let dense_cost = (size as f64).powi(3) / 6.0;
        // The bounds above hold in exact arithmetic; rounding adds about eps·cond(A). Where
        // the cheap bound on cond(A) cannot certify that, a probe with a known solution must.
        let kernel_trace_at = |i: usize| -> f64 {
            let mut diagonal = vec![0.0; w * w];
            system.kernel_block(i, i, &mut diagonal);
            (0..w).map(|p| diagonal[p * w + p]).sum()
        };
        let noise_trace: f64 = (0..m)
            .map(|i| (0..w).map(|p| noise[i * w * w + p * w + p]).sum::<f64>())
            .sum();
        let certified = ((0..m).map(kernel_trace_at).sum::<f64>() + noise_trace) / lambda_min
            <= MAX_CERTIFIED_CONDITION;
        let accept = |factor: Factor| -> Option<StructuredSolve> {
            let solve = StructuredSolve { factor };
            (certified || probe_error(system, &noise, &solve) <= PROBE_TOLERANCE).then_some(solve)
        };
        if structured && options.envelope {
            let target = options.tolerance * lambda_min / size as f64;
            if let Some(solve) =
                envelope(system, &noise, target, dense_cost / 16.0).and_then(accept)
            {
                return Ok(solve);
            }
        }
        if structured && options.low_rank {
            let mut sorted = smallest.clone();
            sorted.sort_by(f64::total_cmp);
            let sharp_below = 1e-3 * sorted[m / 2];
            let (sharp, regular): (Vec<usize>, Vec<usize>) =
                (0..m).partition(|&i| smallest[i] < sharp_below);
            let regular_min = regular
                .iter()
                .map(|&i| smallest[i])
                .fold(f64::INFINITY, f64::min);
            let regular_trace: f64 = regular.iter().map(|&i| kernel_trace_at(i)).sum();
            let condition = 1.0 + regular_trace / regular_min;
            if sharp.len() * w <= size / 10 && condition <= MAX_CERTIFIED_CONDITION {
                let stop = options.tolerance * regular_min;
                if let Some(solve) =
                    LowRankSolve::new(system, &noise, &sharp, size / 8, stop, what)?
                        .map(|solve| Factor::LowRank(Box::new(solve)))
                        .and_then(accept)
                {
                    return Ok(solve);
                }
            }
        }
        let mut a = square_buffer(size);
        let mut block = vec![0.0; w * w];
        for j in 0..m {
            for i in j..m {
                system.kernel_block(i, j, &mut block);
                for p in 0..w {
                    for q in 0..w {
                        if i > j || p >= q {
                            let mut v = block[p * w + q];
                            if i == j {
                                v += noise[i * w * w + p * w + q];
                            }
                            a[(i * w + p, j * w + q)] = v;
                        }
                    }
                }
            }
        }
        Ok(StructuredSolve {
            factor: Factor::Dense(SpdFactor::factor(a, what)?),
        })
    }

    /// The factor chosen.
    pub fn kind(&self) -> SolverKind {
        match self.factor {
            Factor::Dense(_) => SolverKind::Dense,
            Factor::Envelope { .. } => SolverKind::Envelope,
            Factor::LowRank(_) => SolverKind::LowRank,
        }
    }

    /// `A^-1 rhs` in place.
    pub fn solve_in_place(&self, rhs: &mut Mat<f64>) {
        match &self.factor {
            Factor::Dense(f) => f.solve_in_place(rhs),
            Factor::LowRank(f) => f.solve_in_place(rhs),
            Factor::Envelope { envelope, order } => {
                let mut x = vec![0.0; order.len()];
                for c in 0..rhs.ncols() {
                    for (k, &r) in order.iter().enumerate() {
                        x[k] = rhs[(r, c)];
                    }
                    envelope.solve_in_place(&mut x);
                    for (k, &r) in order.iter().enumerate() {
                        rhs[(r, c)] = x[k];
                    }
                }
            }
        }
    }

    /// `A^-1 rhs`.
    pub fn solve(&self, rhs: &Mat<f64>) -> Mat<f64> {
        let mut x = rhs.clone();
        self.solve_in_place(&mut x);
        x
    }
}

/// The envelope factor of `system` with entries below `target` dropped, or `None` if there is
/// no such cut-off or the envelope would cost more than `budget` multiply-adds.
fn envelope<S: KernelSystem + ?Sized>(
    system: &S,
    noise: &[f64],
    target: f64,
    budget: f64,
) -> Option<Factor> {
    let (m, w) = (system.points(), system.block_size());
    let mut points: Vec<usize> = (0..m).collect();
    points.sort_by(|&a, &b| system.coordinate(a).total_cmp(&system.coordinate(b)));
    let coordinate: Vec<f64> = points.iter().map(|&p| system.coordinate(p)).collect();
    let span = coordinate[m - 1] - coordinate[0];
    if span.is_nan() || span <= 0.0 || system.kernel_bound(span) > target {
        return None;
    }
    // the smallest distance beyond which the bound stays below the target
    let (mut lo, mut hi) = (0.0, span);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if system.kernel_bound(mid) <= target {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let cut = hi;
    let mut first_point = vec![0; m];
    let mut f = 0;
    for a in 0..m {
        while coordinate[a] - coordinate[f] > cut {
            f += 1;
        }
        first_point[a] = f;
    }
    let first: Vec<usize> = (0..m * w).map(|r| first_point[r / w] * w).collect();
    if Envelope::factor_cost(&first) > budget {
        return None;
    }
    let mut env = Envelope::zeros(first);
    let mut block = vec![0.0; w * w];
    for a in 0..m {
        for b in first_point[a]..=a {
            system.kernel_block(points[a], points[b], &mut block);
            for p in 0..w {
                let row = a * w + p;
                let f = env.first(row);
                let entries = env.row_mut(row);
                let columns = if a == b { p + 1 } else { w };
                for q in 0..columns {
                    let mut v = block[p * w + q];
                    if a == b {
                        v += noise[points[a] * w * w + p * w + q];
                    }
                    entries[b * w + q - f] = v;
                }
            }
        }
    }
    env.factor_in_place().ok()?;
    let order = (0..m * w).map(|r| points[r / w] * w + r % w).collect();
    Some(Factor::Envelope {
        envelope: env,
        order,
    })
}

/// Relative error of `solve` on `A x = b` with `b = A x_true` and `x_true` a fixed sign pattern,
/// `A` applied exactly from the system's blocks.
fn probe_error<S: KernelSystem + ?Sized>(
    system: &S,
    noise: &[f64],
    solve: &StructuredSolve,
) -> f64 {
    let (m, w) = (system.points(), system.block_size());
    let size = m * w;
    // a deterministic pattern of ±1 that no smooth kernel direction dominates
    let truth: Vec<f64> = (0..size)
        .map(|r| {
            let h = (r as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            if h >> 63 == 0 { 1.0 } else { -1.0 }
        })
        .collect();
    let mut kx = vec![0.0; size];
    system.apply_kernel(&truth, &mut kx);
    let mut b = Mat::<f64>::from_fn(size, 1, |r, _| {
        let (i, p) = (r / w, r % w);
        let noise_row = &noise[i * w * w + p * w..i * w * w + (p + 1) * w];
        kx[r] + dot(noise_row, &truth[i * w..(i + 1) * w])
    });
    solve.solve_in_place(&mut b);
    (0..size)
        .map(|r| (b[(r, 0)] - truth[r]).abs())
        .fold(0.0, f64::max)
}
