//! Gaussian-process regression with the squared-exponential kernel `k(s, s') = exp(-k_h (s - s')²)`,
//! predicted at its own inputs, with exact derivatives with respect to `Theta`.
//!
//! With `A = K + lambda I` and `alpha = A^-1 U`, the prediction at the inputs is
//! `f = K alpha = U - lambda alpha`. Its derivatives follow from `d(A^-1) = -A^-1 dA A^-1`:
//! `df/dlambda = -alpha + lambda A^-1 alpha` and `df/dk_h = lambda A^-1 (dK/dk_h) alpha` with
//! `(dK/dk_h)_ij = -(s_i - s_j)² K_ij`. One Cholesky factor serves all three.

use faer::Mat;

use crate::error::Result;
use crate::linalg::{KernelSystem, SolveOptions, SolverKind, StructuredSolve};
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
/// The Gram matrix costs `M²/2` exponentials, more than a Cholesky factor at `M = 200`, so when
/// the inputs are a geometric sequence (the DMP phase) and `2 k_h max|s|² < 600` the kernel is
/// factorised as `exp(-k_h s_i²) exp(-k_h s_j²) exp(2 k_h s_i s_j)` with `s_i s_j = s_0² r^(i+j)`:
/// `O(M)` exponentials and no overflow.
pub fn gram_lower(k_h: f64, s: &[f64]) -> Mat<f64> {
    let m = s.len();
    let system = GpSystem::new(s, Theta::new(k_h, 0.0));
    let mut k = Mat::<f64>::zeros(m, m);
    let mut entry = [0.0];
    for j in 0..m {
        for i in j..m {
            system.kernel_block(i, j, &mut entry);
            k[(i, j)] = entry[0];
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

/// `K + lambda I` over scalar inputs, for [`StructuredSolve`].
struct GpSystem<'a> {
    inputs: &'a [f64],
    theta: Theta,
    /// For geometric inputs without overflow (the DMP phase), `exp(-k_h s_i²)` and
    /// `exp(2 k_h s_0² r^p)`: then `K_ij` costs two multiplications (see [`gram_lower`]).
    geometric: Option<(Vec<f64>, Vec<f64>)>,
}

impl<'a> GpSystem<'a> {
    fn new(inputs: &'a [f64], theta: Theta) -> Self {
        let (m, k_h) = (inputs.len(), theta.k_h);
        let smax = inputs.iter().fold(0.0_f64, |acc, v| acc.max(v.abs()));
        let s = inputs;
        let ratio = if m > 1 && s[0] != 0.0 {
            s[1] / s[0]
        } else {
            0.0
        };
        let geometric = 2.0 * k_h * smax * smax < 600.0
            && m > 2
            && s[0] != 0.0
            && s.windows(2)
                .all(|w| (w[1] - ratio * w[0]).abs() <= 1e-12 * w[0].abs());
        let geometric = geometric.then(|| {
            let a = s.iter().map(|v| (-k_h * v * v).exp()).collect();
            let cross = (0..2 * m - 1)
                .map(|p| (2.0 * k_h * s[0] * s[0] * ratio.powi(p as i32)).exp())
                .collect();
            (a, cross)
        });
        GpSystem {
            inputs,
            theta,
            geometric,
        }
    }
}

impl KernelSystem for GpSystem<'_> {
    fn points(&self) -> usize {
        self.inputs.len()
    }
    fn block_size(&self) -> usize {
        1
    }
    fn coordinate(&self, i: usize) -> f64 {
        self.inputs[i]
    }
    fn kernel_block(&self, i: usize, j: usize, out: &mut [f64]) {
        if let Some((a, cross)) = &self.geometric {
            out[0] = a[i] * a[j] * cross[i + j];
            return;
        }
        let e = self.theta.k_h * (self.inputs[i] - self.inputs[j]).powi(2);
        out[0] = if e > UNDERFLOW_EXPONENT {
            0.0
        } else {
            (-e).exp()
        };
    }
    fn noise_block(&self, _: usize, out: &mut [f64]) {
        out[0] = self.theta.lambda;
    }
    fn kernel_bound(&self, distance: f64) -> f64 {
        (-self.theta.k_h * distance * distance).exp()
    }
}

/// The factor [`predict_at_inputs_with`] uses for these inputs, `theta` and `options`.
pub fn solver_kind(inputs: &[f64], theta: Theta, options: SolveOptions) -> Result<SolverKind> {
    let system = GpSystem::new(inputs, theta);
    Ok(StructuredSolve::new(&system, options, "GP Gram matrix K + lambda·I")?.kind())
}

/// Fits the GP to `targets` (`M x O`) at scalar `inputs` and predicts at the same inputs.
pub fn predict_at_inputs(
    inputs: &[f64],
    targets: &Mat<f64>,
    theta: Theta,
    with_derivatives: bool,
) -> Result<GpPrediction> {
    predict_at_inputs_with(
        inputs,
        targets,
        theta,
        with_derivatives,
        SolveOptions::default(),
    )
}

/// [`predict_at_inputs`] with the solver held to `options`.
pub fn predict_at_inputs_with(
    inputs: &[f64],
    targets: &Mat<f64>,
    theta: Theta,
    with_derivatives: bool,
    options: SolveOptions,
) -> Result<GpPrediction> {
    let m = inputs.len();
    let system = GpSystem::new(inputs, theta);
    let factor = StructuredSolve::new(&system, options, "GP Gram matrix K + lambda·I")?;
    let alpha = factor.solve(targets);
    let mean = targets - &alpha * theta.lambda;
    if !with_derivatives {
        return Ok(GpPrediction {
            mean,
            derivatives: None,
        });
    }
    let k = gram_lower(theta.k_h, inputs);
    let dk = Mat::<f64>::from_fn(m, m, |i, j| {
        let d = inputs[i] - inputs[j];
        -d * d * if i >= j { k[(i, j)] } else { k[(j, i)] }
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
