//! Helpers on small dense blocks (a point's `w x w` block, `w <= 2·O`) and short vectors.

/// `Σ a_i b_i` with four accumulators, so that the sum vectorises.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        for k in 0..4 {
            acc[k] += a[4 * c + k] * b[4 * c + k];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for k in 4 * chunks..n {
        s += a[k] * b[k];
    }
    s
}

/// In-place Cholesky of a small row-major SPD matrix (lower triangle); `false` if not SPD.
pub(crate) fn cholesky_small(a: &mut [f64], w: usize) -> bool {
    for i in 0..w {
        for j in 0..=i {
            let s = a[i * w + j] - dot(&a[i * w..i * w + j], &a[j * w..j * w + j]);
            if i == j {
                if s <= 0.0 || !s.is_finite() {
                    return false;
                }
                a[i * w + i] = s.sqrt();
            } else {
                a[i * w + j] = s / a[j * w + j];
            }
        }
    }
    true
}

/// `(G Gᵀ)^-1 x` in place for a factor from [`cholesky_small`].
pub(crate) fn solve_small(g: &[f64], w: usize, x: &mut [f64]) {
    for i in 0..w {
        x[i] = (x[i] - dot(&g[i * w..i * w + i], &x[..i])) / g[i * w + i];
    }
    for i in (0..w).rev() {
        x[i] /= g[i * w + i];
        let xi = x[i];
        for k in 0..i {
            x[k] -= g[i * w + k] * xi;
        }
    }
}

/// The smallest eigenvalue of a small symmetric row-major matrix (`-inf` if it is not SPD).
pub(crate) fn smallest_eigenvalue(a: &[f64], w: usize) -> f64 {
    if w == 1 {
        return a[0];
    }
    let mut g = a.to_vec();
    if !cholesky_small(&mut g, w) {
        return f64::NEG_INFINITY;
    }
    let m = nalgebra::DMatrix::from_row_slice(w, w, a);
    m.symmetric_eigenvalues().min()
}
