//! The classic generalisation metrics the paper shows to fail: MSE, MLE and the discrete Fréchet
//! distance. MSE and MLE compare whole points `mu_n = [xi_n ; xi_dot_n]`; Fréchet compares
//! positions.

use nalgebra::DMatrix;

use crate::error::{LfdError, Result};
use crate::trajectory::Trajectory;

fn same_shape(a: &Trajectory, b: &Trajectory) -> Result<()> {
    if a.dim() != b.dim() {
        return Err(LfdError::dimension(
            "trajectory dimension",
            b.dim(),
            a.dim(),
        ));
    }
    if a.len() != b.len() {
        return Err(LfdError::dimension(
            "trajectory length (resample both to the same N first)",
            b.len(),
            a.len(),
        ));
    }
    Ok(())
}

/// `J_MSE = 1/N Σ (mu*_n - mu_hat_n)ᵀ (mu*_n - mu_hat_n)`.
pub fn mse(adapted: &Trajectory, reference: &Trajectory) -> Result<f64> {
    same_shape(adapted, reference)?;
    let n = adapted.len() as f64;
    let dp = (adapted.positions() - reference.positions()).norm_squared();
    let dv = (adapted.velocities() - reference.velocities()).norm_squared();
    Ok((dp + dv) / n)
}

/// Gradient of [`mse`] with respect to the adapted positions and velocities (`O x N` each).
pub fn mse_gradient(
    adapted: &Trajectory,
    reference: &Trajectory,
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    same_shape(adapted, reference)?;
    let s = 2.0 / adapted.len() as f64;
    Ok((
        (adapted.positions() - reference.positions()) * s,
        (adapted.velocities() - reference.velocities()) * s,
    ))
}

/// Precision matrices `Sigma_hat_n^-1` of a reference, checked for symmetric positive
/// definiteness. Compute once, reuse for every [`mle`] call.
pub fn precisions(covariances: &[DMatrix<f64>]) -> Result<Vec<DMatrix<f64>>> {
    covariances
        .iter()
        .enumerate()
        .map(|(n, c)| {
            c.clone().cholesky().map(|ch| ch.inverse()).ok_or_else(|| {
                LfdError::NotPositiveDefinite {
                    what: format!("reference covariance at point {n}"),
                    hint: " (MLE needs invertible covariances)".into(),
                }
            })
        })
        .collect()
}

fn point_diff(adapted: &Trajectory, reference: &Trajectory, n: usize) -> nalgebra::DVector<f64> {
    adapted.point(n) - reference.point(n)
}

/// `J_MLE = 1/N Σ (mu*_n - mu_hat_n)ᵀ Sigma_hat_n^-1 (mu*_n - mu_hat_n)` with precomputed
/// [`precisions`].
pub fn mle(
    adapted: &Trajectory,
    reference: &Trajectory,
    precisions: &[DMatrix<f64>],
) -> Result<f64> {
    same_shape(adapted, reference)?;
    check_precisions(adapted, precisions)?;
    let total: f64 = (0..adapted.len())
        .map(|n| {
            let e = point_diff(adapted, reference, n);
            (e.transpose() * &precisions[n] * &e)[(0, 0)]
        })
        .sum();
    Ok(total / adapted.len() as f64)
}

/// Gradient of [`mle`] with respect to the adapted positions and velocities (`O x N` each).
pub fn mle_gradient(
    adapted: &Trajectory,
    reference: &Trajectory,
    precisions: &[DMatrix<f64>],
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    same_shape(adapted, reference)?;
    check_precisions(adapted, precisions)?;
    let (o, n) = (adapted.dim(), adapted.len());
    let mut gp = DMatrix::zeros(o, n);
    let mut gv = DMatrix::zeros(o, n);
    let s = 2.0 / n as f64;
    for k in 0..n {
        let g = &precisions[k] * point_diff(adapted, reference, k) * s;
        for d in 0..o {
            gp[(d, k)] = g[d];
            gv[(d, k)] = g[o + d];
        }
    }
    Ok((gp, gv))
}

fn check_precisions(adapted: &Trajectory, precisions: &[DMatrix<f64>]) -> Result<()> {
    if precisions.len() != adapted.len() {
        return Err(LfdError::dimension(
            "number of reference covariances",
            adapted.len(),
            precisions.len(),
        ));
    }
    let o2 = 2 * adapted.dim();
    if let Some(p) = precisions.iter().find(|p| p.shape() != (o2, o2)) {
        return Err(LfdError::dimension(
            "reference covariance (2·O x 2·O)",
            o2,
            p.nrows(),
        ));
    }
    Ok(())
}

/// Discrete Fréchet distance between the position sequences of `a` and `b` (any lengths).
pub fn frechet(a: &Trajectory, b: &Trajectory) -> Result<f64> {
    if a.dim() != b.dim() {
        return Err(LfdError::dimension(
            "trajectory dimension",
            b.dim(),
            a.dim(),
        ));
    }
    let (pa, pb) = (a.positions(), b.positions());
    let (n, m) = (pa.ncols(), pb.ncols());
    let dist = |i: usize, j: usize| (pa.column(i) - pb.column(j)).norm();
    // Row-by-row dynamic programme: O(n·m) time, O(m) memory.
    let mut prev = vec![0.0_f64; m];
    let mut cur = vec![0.0_f64; m];
    for i in 0..n {
        for j in 0..m {
            let d = dist(i, j);
            cur[j] = match (i, j) {
                (0, 0) => d,
                (0, _) => cur[j - 1].max(d),
                (_, 0) => prev[0].max(d),
                _ => prev[j].min(prev[j - 1]).min(cur[j - 1]).max(d),
            };
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    Ok(prev[m - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traj(points: &[[f64; 2]]) -> Trajectory {
        let n = points.len();
        let t = Trajectory::uniform_times(0.0, 1.0, n);
        Trajectory::from_positions(t, DMatrix::from_fn(2, n, |d, k| points[k][d])).unwrap()
    }

    #[test]
    fn frechet_of_shifted_copy_is_the_shift() {
        let a = traj(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]);
        let b = traj(&[[0.0, 1.0], [1.0, 1.0], [2.0, 1.0]]);
        assert!((frechet(&a, &b).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(frechet(&a, &a).unwrap(), 0.0);
    }

    #[test]
    fn frechet_sees_the_leash_not_the_average() {
        // b detours far away at one point: Fréchet is the detour, MSE averages it out.
        let a = traj(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]);
        let b = traj(&[[0.0, 0.0], [1.0, 5.0], [2.0, 0.0], [3.0, 0.0]]);
        assert!((frechet(&a, &b).unwrap() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn mle_with_identity_covariance_is_mse() {
        let a = traj(&[[0.0, 0.0], [1.0, 0.5], [2.0, 0.0]]);
        let b = traj(&[[0.0, 0.2], [1.0, 0.0], [2.5, 0.0]]);
        let p = precisions(&vec![DMatrix::identity(4, 4); 3]).unwrap();
        let m = mle(&a, &b, &p).unwrap();
        assert!((m - mse(&a, &b).unwrap()).abs() < 1e-12);
    }

    #[test]
    fn mse_gradient_matches_finite_differences() {
        let a = traj(&[[0.0, 0.0], [1.0, 0.5], [2.0, 0.0]]);
        let b = traj(&[[0.0, 0.2], [1.0, 0.0], [2.5, 0.0]]);
        let (gp, _) = mse_gradient(&a, &b).unwrap();
        let h = 1e-6;
        let mut p = a.positions().clone();
        p[(1, 1)] += h;
        let ah = Trajectory::new(a.times().to_vec(), p, a.velocities().clone()).unwrap();
        let fd = (mse(&ah, &b).unwrap() - mse(&a, &b).unwrap()) / h;
        assert!((fd - gp[(1, 1)]).abs() < 1e-5);
    }

    #[test]
    fn singular_covariance_is_a_typed_error() {
        let c = vec![DMatrix::zeros(4, 4)];
        assert!(matches!(
            precisions(&c),
            Err(LfdError::NotPositiveDefinite { .. })
        ));
    }
}
