//! The classic metrics' orientation part on [`PoseCoordinates`] trajectories (6-D: position and
//! `ρ·v`). MSE takes the geodesic angle between orientations (so `ρ²θ²` replaces the squared
//! distance of the rotation vectors, which is close to it only near the base); velocities are
//! compared in coordinates. MLE needs nothing new: [`crate::metrics::mle`] on coordinates weighs
//! the orientation by the reference's tangent-space precision.

use nalgebra::{DMatrix, Vector3};

use super::coordinates::PoseCoordinates;
use super::quaternion::{angle_between, left_jacobian, turn, turned};
use crate::error::{LfdError, Result};
use crate::trajectory::Trajectory;

fn orientation(
    c: &PoseCoordinates,
    t: &Trajectory,
    i: usize,
) -> (Vector3<f64>, nalgebra::UnitQuaternion<f64>) {
    let p = t.positions();
    let v = Vector3::new(p[(3, i)], p[(4, i)], p[(5, i)]) / c.length();
    (v, turned(&v, &c.base()))
}

fn check(adapted: &Trajectory, reference: &Trajectory) -> Result<()> {
    if adapted.dim() != 6 || reference.dim() != 6 {
        return Err(LfdError::dimension(
            "pose coordinates (x, y, z and the rotation vector at the base)",
            6,
            adapted.dim().max(reference.dim()),
        ));
    }
    if adapted.len() != reference.len() {
        return Err(LfdError::dimension(
            "trajectory length (resample both to the same N first)",
            reference.len(),
            adapted.len(),
        ));
    }
    Ok(())
}

/// The geodesic angle (rad) between the orientations of two coordinate trajectories, per sample.
pub fn orientation_errors(
    coordinates: &PoseCoordinates,
    adapted: &Trajectory,
    reference: &Trajectory,
) -> Result<Vec<f64>> {
    check(adapted, reference)?;
    Ok((0..adapted.len())
        .map(|i| {
            angle_between(
                &orientation(coordinates, adapted, i).1,
                &orientation(coordinates, reference, i).1,
            )
        })
        .collect())
}

/// `1/N Σ |Δx|² + ρ²θ² + |Δẋ|²`: the position MSE with the orientation part as the geodesic
/// angle `θ` scaled by the coordinates' length.
pub fn mse(
    coordinates: &PoseCoordinates,
    adapted: &Trajectory,
    reference: &Trajectory,
) -> Result<f64> {
    let angles = orientation_errors(coordinates, adapted, reference)?;
    let rho = coordinates.length();
    let dp = (adapted.positions().rows(0, 3) - reference.positions().rows(0, 3)).norm_squared();
    let dv = (adapted.velocities() - reference.velocities()).norm_squared();
    let da: f64 = angles.iter().map(|a| rho * rho * a * a).sum();
    Ok((dp + da + dv) / adapted.len() as f64)
}

/// Gradient of [`mse`] with respect to the adapted coordinates' positions and velocities
/// (`6 x N` each): `∂(θ²)/∂δ = 2·log(q ⊗ q_ref⁻¹)` for a world-frame turn `δ`, carried to the
/// coordinates by `δ = J_l(v) dv`.
pub fn mse_gradient(
    coordinates: &PoseCoordinates,
    adapted: &Trajectory,
    reference: &Trajectory,
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    check(adapted, reference)?;
    let n = adapted.len();
    let s = 2.0 / n as f64;
    let mut gp = (adapted.positions() - reference.positions()) * s;
    let rho = coordinates.length();
    for i in 0..n {
        let (v, q) = orientation(coordinates, adapted, i);
        let (_, r) = orientation(coordinates, reference, i);
        // the nearer sign of the reference: the geodesic angle is at most half a turn
        let r = if r.coords.dot(&q.coords) < 0.0 {
            nalgebra::UnitQuaternion::new_unchecked(-r.into_inner())
        } else {
            r
        };
        let g = left_jacobian(&v).transpose() * turn(&r, &q) * (rho * s);
        for d in 0..3 {
            gp[(3 + d, i)] = g[d];
        }
    }
    Ok((gp, (adapted.velocities() - reference.velocities()) * s))
}
