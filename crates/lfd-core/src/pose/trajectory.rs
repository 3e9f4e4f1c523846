//! [`PoseTrajectory`]: positions and sign-continuous unit quaternions with linear and angular
//! velocity.

use nalgebra::{DMatrix, Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::error::{LfdError, Result};
use crate::trajectory::Trajectory;

/// How far a recorded quaternion's norm may be from 1 before it is refused (recorders round;
/// a norm farther off is a wrong column, not rounding).
pub const UNIT_TOLERANCE: f64 = 1e-3;

/// Coordinates per sample in a pose file: position, then the quaternion scalar first.
pub const POSE_COORDINATES: usize = 7;

/// A timed sequence of poses: positions (`3 x N`), unit quaternions whose sign is continuous
/// (neighbours never more than 180° apart on the sphere of quaternions), linear velocities and
/// world-frame angular velocities (`3 x N`, rad/s).
#[derive(Clone, Debug)]
pub struct PoseTrajectory {
    position: Trajectory,
    orientations: Vec<UnitQuaternion<f64>>,
    angular_velocities: DMatrix<f64>,
}

impl PoseTrajectory {
    /// Builds a pose trajectory from times, positions (`3 x N`) and quaternions; refuses a
    /// quaternion whose norm is more than [`UNIT_TOLERANCE`] from 1, naming its sample, and
    /// flips signs so each quaternion lies in its predecessor's hemisphere (`q` and `-q` are
    /// the same orientation; a recorder may switch between them).
    pub fn new(
        times: Vec<f64>,
        positions: DMatrix<f64>,
        orientations: &[Quaternion<f64>],
    ) -> Result<Self> {
        if positions.nrows() != 3 {
            return Err(LfdError::dimension(
                "pose positions (rows)",
                3,
                positions.nrows(),
            ));
        }
        if orientations.len() != positions.ncols() {
            return Err(LfdError::dimension(
                "pose orientations (one per sample)",
                positions.ncols(),
                orientations.len(),
            ));
        }
        let position = Trajectory::from_positions(times, positions)?;
        let mut unit: Vec<UnitQuaternion<f64>> = Vec::with_capacity(orientations.len());
        for (i, q) in orientations.iter().enumerate() {
            let norm = q.norm();
            if !norm.is_finite() || (norm - 1.0).abs() > UNIT_TOLERANCE {
                return Err(LfdError::Invalid(format!(
                    "the orientation of sample {i} is not a unit quaternion (norm {norm:.6}); \
                     give qw, qx, qy, qz with qw² + qx² + qy² + qz² = 1"
                )));
            }
            let mut q = UnitQuaternion::new_normalize(*q);
            if let Some(prev) = unit.last()
                && prev.coords.dot(&q.coords) < 0.0
            {
                q = UnitQuaternion::new_unchecked(-q.into_inner());
            }
            unit.push(q);
        }
        let angular_velocities = angular_velocities(position.times(), &unit);
        Ok(PoseTrajectory {
            position,
            orientations: unit,
            angular_velocities,
        })
    }

    /// A pose trajectory from a 7-coordinate one (`x, y, z, qw, qx, qy, qz` per sample), as
    /// the demonstration readers return it.
    pub fn from_trajectory(samples: &Trajectory) -> Result<Self> {
        let p = samples.positions();
        if p.nrows() != POSE_COORDINATES {
            return Err(LfdError::dimension(
                "pose coordinates per sample (x, y, z, qw, qx, qy, qz)",
                POSE_COORDINATES,
                p.nrows(),
            ));
        }
        let quaternions: Vec<Quaternion<f64>> = p
            .column_iter()
            .map(|c| Quaternion::new(c[3], c[4], c[5], c[6]))
            .collect();
        Self::new(
            samples.times().to_vec(),
            p.rows(0, 3).into_owned(),
            &quaternions,
        )
    }

    /// The position part (times, positions, linear velocities).
    pub fn position(&self) -> &Trajectory {
        &self.position
    }

    /// The orientations, sign-continuous.
    pub fn orientations(&self) -> &[UnitQuaternion<f64>] {
        &self.orientations
    }

    /// World-frame angular velocities (`3 x N`, rad/s).
    pub fn angular_velocities(&self) -> &DMatrix<f64> {
        &self.angular_velocities
    }

    /// Sample `i` as an isometry (position and orientation).
    pub fn pose(&self, i: usize) -> Isometry3<f64> {
        let p = self.position.positions().column(i);
        Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), self.orientations[i])
    }

    /// The same motion at `n` equally spaced times over the same interval: positions as
    /// [`Trajectory::resample`], orientations by slerp between neighbours.
    pub fn resample(&self, n: usize) -> Result<PoseTrajectory> {
        let position = self.position.resample(n)?;
        let times = self.position.times();
        let quaternions: Vec<Quaternion<f64>> = position
            .times()
            .iter()
            .map(|&t| {
                let i = times
                    .partition_point(|&ti| ti <= t)
                    .clamp(1, times.len() - 1)
                    - 1;
                let w = ((t - times[i]) / (times[i + 1] - times[i])).clamp(0.0, 1.0);
                self.orientations[i]
                    .slerp(&self.orientations[i + 1], w)
                    .into_inner()
            })
            .collect();
        PoseTrajectory::new(
            position.times().to_vec(),
            position.positions().clone(),
            &quaternions,
        )
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.orientations.len()
    }

    /// Whether there are no samples (never true for a built trajectory).
    pub fn is_empty(&self) -> bool {
        self.orientations.is_empty()
    }
}

/// World-frame angular velocity by central differences of the log map,
/// `w_i = log(q_{i+1} q_{i-1}^-1) / (t_{i+1} - t_{i-1})`, one-sided at the ends.
fn angular_velocities(times: &[f64], q: &[UnitQuaternion<f64>]) -> DMatrix<f64> {
    let n = q.len();
    let mut w = DMatrix::zeros(3, n);
    if n < 2 {
        return w;
    }
    for i in 0..n {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let turn: Vector3<f64> = (q[b] * q[a].inverse()).scaled_axis();
        w.set_column(i, &(turn / (times[b] - times[a])));
    }
    w
}
