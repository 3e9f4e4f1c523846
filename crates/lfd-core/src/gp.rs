//! Gaussian-process regression with the squared-exponential kernel `k(s, s') = exp(-k_h (s - s')²)`,
//! predicted at its own inputs, with exact derivatives with respect to `Theta`.
//!
//! With `A = K + lambda I` and `alpha = A^-1 U`, the prediction at the inputs is
//! `f = K alpha = U - lambda alpha`. Its derivatives follow from `d(A^-1) = -A^-1 dA A^-1`:
//! `df/dlambda = -alpha + lambda A^-1 alpha` and `df/dk_h = lambda A^-1 (dK/dk_h) alpha` with
//! `(dK/dk_h)_ij = -(s_i - s_j)² K_ij`. One Cholesky factor serves all three.

use faer::Mat;

use crate::error::Result;
use crate::linalg::SpdFactor;
use crate::theta::Theta;

/// The squared-exponential kernel.
pub fn kernel(k_h: f64, a: f64, b: f64) -> f64 {
    (-k_h * (a - b) * (a - b)).exp()
}

/// Kernel values below `exp(-700) ≈ 1e-304` are stored as exact zeros: they are far below any
/// rounding of the diagonal, and subnormal arithmetic on them would be slow.
pub(crate) const UNDERFLOW_EXPONENT: f64 = 700.0;

/// Lower triangle (diagonal included) of the Gram matrix `K_ij = exp(-k_h (s_i - s_j)²)`; the
/// strict upper triangle is left zero.
///
/// The Gram matrix costs `M²/2` exponentials, more than the Cholesky factor at `M = 200`, so two
/// exact shortcuts: when `2 k_h max|s|² < 600` the kernel factorises as
/// `exp(-k_h s_i²) exp(-k_h s_j²) exp(2 k_h s_i s_j)` with no overflow, which needs only
/// `O(M)` exponentials when the inputs are a geometric sequence (the DMP phase, where
/// `s_i s_j` depends on `i + j` alone) and `O(M²)` multiplications otherwise; and for sorted inputs
/// a column stops once the entries fall below `exp(-700)`.
pub fn gram_lower(k_h: f64, s: &[f64]) -> Mat<f64> {
    let m = s.len();
    let mut k = Mat::<f64>::zeros(m, m);
    let smax = s.iter().fold(0.0_f64, |acc, v| acc.max(v.abs()));
    if 2.0 * k_h * smax * smax < 600.0 {
        let a: Vec<f64> = s.iter().map(|v| (-k_h * v * v).exp()).collect();
        let ratio = if m > 1 && s[0] != 0.0 {
            s[1] / s[0]
        } else {
            0.0
        };
        let geometric = m > 2
            && s[0] != 0.0
            && s.windows(2)
                .all(|w| (w[1] - ratio * w[0]).abs() <= 1e-12 * w[0].abs());
        if geometric {
            // s_i s_j = s_0² r^(i+j)
            let cross: Vec<f64> = (0..2 * m - 1)
                .map(|p| (2.0 * k_h * s[0] * s[0] * ratio.powi(p as i32)).exp())
                .collect();
            for j in 0..m {
                for i in j..m {
                    k[(i, j)] = a[i] * a[j] * cross[i + j];
                }
            }
        } else {
            for j in 0..m {
                for i in j..m {
                    k[(i, j)] = a[i] * a[j] * (2.0 * k_h * s[i] * s[j]).exp();
                }
            }
        }
        return k;
    }
    let sorted = s.windows(2).all(|w| w[1] <= w[0]) || s.windows(2).all(|w| w[1] >= w[0]);
    for j in 0..m {
        for i in j..m {
            let e = k_h * (s[i] - s[j]) * (s[i] - s[j]);
            if e > UNDERFLOW_EXPONENT {
                if sorted {
                    break;
                }
                continue;
            }
            k[(i, j)] = (-e).exp();
        }
    }
    k
}

/// GP mean at the training inputs and, if asked, its derivatives.
pub struct GpPrediction {
    /// `f`, `M x O` (one row an input).
    pub mean: Mat<f64>,
    /// `df/dk_h` and `df/dlambda`, `M x O` each.
    pub derivatives: Option<[Mat<f64>; 2]>,
}

/// Fits the GP to `targets` (`M x O`) at scalar `inputs` and predicts at the same inputs.
pub fn predict_at_inputs(
    inputs: &[f64],
    targets: &Mat<f64>,
    theta: Theta,
    with_derivatives: bool,
) -> Result<GpPrediction> {
    let m = inputs.len();
    let mut a = gram_lower(theta.k_h, inputs);
    for i in 0..m {
        a[(i, i)] += theta.lambda;
    }
    let factor = SpdFactor::new(&a, "GP Gram matrix K + lambda·I")?;
    let alpha = factor.solve(targets);
    let mean = targets - &alpha * theta.lambda;
    if !with_derivatives {
        return Ok(GpPrediction {
            mean,
            derivatives: None,
        });
    }
    // a's lower triangle holds K + lambda I; mirror K (without lambda) into dK/dk_h
    let dk = Mat::<f64>::from_fn(m, m, |i, j| {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        let d = inputs[i] - inputs[j];
        let kij = if r == c {
            a[(r, c)] - theta.lambda
        } else {
            a[(r, c)]
        };
        -d * d * kij
    });
    let mut rhs_k = &dk * &alpha;
    factor.solve_in_place(&mut rhs_k);
    let d_k_h = rhs_k * theta.lambda;
    let a_inv_alpha = factor.solve(&alpha);
    let d_lambda = a_inv_alpha * theta.lambda - &alpha;
    Ok(GpPrediction {
        mean,
        derivatives: Some([d_k_h, d_lambda]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gram_shortcuts_equal_the_direct_kernel() {
        let geometric: Vec<f64> = (0..120).map(|i| 0.98f64.powi(i)).collect();
        let irregular: Vec<f64> = (0..90).map(|i| ((i * 37) % 91) as f64 / 91.0).collect();
        for s in [&geometric, &irregular] {
            for k_h in [0.1, 6.0, 250.0, 2e3, 1e6] {
                let g = gram_lower(k_h, s);
                for j in 0..s.len() {
                    for i in j..s.len() {
                        let direct = kernel(k_h, s[i], s[j]);
                        assert!(
                            (g[(i, j)] - direct).abs() <= 1e-12,
                            "k_h {k_h} ({i},{j}): {} vs {direct}",
                            g[(i, j)]
                        );
                    }
                }
            }
        }
    }
}
