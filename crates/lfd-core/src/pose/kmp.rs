//! [`PoseKmp`]: KMP on poses, in [`PoseCoordinates`] (the tangent space at a base orientation):
//! the demonstrations and their GMM/GMR are 6-D there, desired poses (orientations, angular
//! velocities optional) become 6-D desired points, and predictions are mapped back by the
//! exponential map. Derivatives are the position KMP's, exact.

use nalgebra::DMatrix;

use super::coordinates::{PoseConstraints, PoseCoordinates};
use super::dmp::OrientationDerivatives;
use super::trajectory::PoseTrajectory;
use crate::constraints::{FREE_VARIANCE, PINNED_VARIANCE, Waypoint};
use crate::dmp::ThetaDerivatives;
use crate::error::Result;
use crate::gmm::GmmConfig;
use crate::gmr::{Reference, reference_from_demos};
use crate::kmp::{Kmp, KmpConfig};
use crate::theta::Theta;

/// The covariance of a desired pose: pinned at [`PINNED_VARIANCE`] times the reference's
/// *smallest* variance there, not its diagonal's. A few demonstrations of six coordinates leave
/// the reference's covariance nearly singular in some directions (four demonstrations span at
/// most three of its twelve); a pin relative to the diagonal is then looser than what the
/// reference holds in those directions, and a desired orientation was missed by 0.02 rad.
/// Velocities are pinned alike when given, else free ([`FREE_VARIANCE`] times the diagonal).
fn pinned_covariance(w: &Waypoint, reference: &DMatrix<f64>) -> DMatrix<f64> {
    let smallest = reference
        .clone()
        .symmetric_eigenvalues()
        .min()
        .max(1e-12 * reference.diagonal().max())
        .max(f64::MIN_POSITIVE);
    let o = w.dim();
    DMatrix::from_fn(2 * o, 2 * o, |i, j| {
        match (i == j, i < o, w.velocity.is_some()) {
            (false, _, _) => 0.0,
            (true, true, _) | (true, false, true) => PINNED_VARIANCE * smallest,
            (true, false, false) => FREE_VARIANCE * reference[(i, i)],
        }
    })
}

/// A KMP on pose demonstrations with one setting's desired poses inserted.
#[derive(Clone, Debug)]
pub struct PoseKmp {
    coordinates: PoseCoordinates,
    reference: Reference,
    kmp: Kmp,
}

impl PoseKmp {
    /// Fits GMM/GMR on `demos` in coordinates chosen for them ([`PoseCoordinates::for_demos`])
    /// at `points` reference times and inserts `constraints`.
    pub fn new(
        demos: &[PoseTrajectory],
        constraints: &PoseConstraints,
        gmm: &GmmConfig,
        points: usize,
        config: KmpConfig,
    ) -> Result<Self> {
        let coordinates = PoseCoordinates::for_demos(demos)?;
        Self::in_coordinates(coordinates, demos, constraints, gmm, points, config)
    }

    /// As [`PoseKmp::new`] in given coordinates; a demonstration sample more than half a turn
    /// from their base is refused, naming the demonstration and sample.
    pub fn in_coordinates(
        coordinates: PoseCoordinates,
        demos: &[PoseTrajectory],
        constraints: &PoseConstraints,
        gmm: &GmmConfig,
        points: usize,
        config: KmpConfig,
    ) -> Result<Self> {
        let encoded = demos
            .iter()
            .enumerate()
            .map(|(i, d)| coordinates.encode(d, &format!("pose demonstration {i}")))
            .collect::<Result<Vec<_>>>()?;
        let reference = reference_from_demos(&encoded, gmm, points)?;
        let mut desired = coordinates.constraints(constraints);
        let grid = reference.mean.times();
        let pin = |t: f64, w: &mut Waypoint| {
            if w.covariance.is_none() {
                let g = grid.partition_point(|&x| x < t).min(grid.len() - 1);
                w.covariance = Some(pinned_covariance(w, &reference.covariances[g]));
            }
        };
        if let Some(w) = desired.start.as_mut() {
            pin(grid[0], w);
        }
        for v in &mut desired.via {
            pin(v.t, &mut v.point);
        }
        if let Some(w) = desired.end.as_mut() {
            pin(grid[grid.len() - 1], w);
        }
        let kmp = Kmp::new(&reference, &desired, config)?;
        Ok(PoseKmp {
            coordinates,
            reference,
            kmp,
        })
    }

    /// The coordinates the KMP works in.
    pub fn coordinates(&self) -> &PoseCoordinates {
        &self.coordinates
    }

    /// The 6-D GMR reference (means and covariances in coordinates).
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// The 6-D KMP.
    pub fn kmp(&self) -> &Kmp {
        &self.kmp
    }

    /// The adapted poses at `theta`.
    pub fn predict(&self, theta: Theta) -> Result<PoseTrajectory> {
        self.coordinates.decode(&self.kmp.predict(theta)?)
    }

    /// The adapted poses and the world-frame turns of their orientations along `k_h` and
    /// `lambda` (the coordinates' own derivatives are [`Kmp::predict_with_derivatives`]'s).
    pub fn predict_with_derivatives(
        &self,
        theta: Theta,
    ) -> Result<(PoseTrajectory, OrientationDerivatives, ThetaDerivatives)> {
        let (c, d) = self.kmp.predict_with_derivatives(theta)?;
        let turns = OrientationDerivatives {
            k_h: self
                .coordinates
                .orientation_derivative(&c, &d.k_h.positions),
            lambda: self
                .coordinates
                .orientation_derivative(&c, &d.lambda.positions),
        };
        Ok((self.coordinates.decode(&c)?, turns, d))
    }
}
