//! [`PoseCoordinates`]: a pose trajectory as a 6-D one, `[x, y, z, ρ·v]` with `v = log(q ⊗ q_b⁻¹)`
//! the rotation vector at a base orientation `q_b` and `ρ` a length per radian, so GMM/GMR, KMP,
//! the classic metrics and the tuner work on poses unchanged (Huang's orientation KMP works in
//! this tangent space). Valid within half a turn of the base: a demonstration farther away is
//! refused, as its rotation vectors would wrap.

use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::quaternion::{self, left_jacobian, left_jacobian_inverse};
use super::trajectory::PoseTrajectory;
use crate::constraints::{ConstraintErrors, Constraints, ViaPoint, Waypoint};
use crate::error::{LfdError, Result};
use crate::trajectory::Trajectory;

/// A desired pose: position, orientation and, optionally, the linear and angular velocity
/// (world frame, rad/s) together.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseWaypoint {
    /// Desired position.
    pub position: Vector3<f64>,
    /// Desired orientation (either sign).
    pub orientation: UnitQuaternion<f64>,
    /// Desired linear and angular velocity; `None` leaves both free.
    pub velocity: Option<(Vector3<f64>, Vector3<f64>)>,
}

impl PoseWaypoint {
    /// A desired pose with free velocity.
    pub fn new(position: Vector3<f64>, orientation: UnitQuaternion<f64>) -> Self {
        PoseWaypoint {
            position,
            orientation,
            velocity: None,
        }
    }
}

/// New start, via poses and end of a pose adaptation. `None` keeps the demonstration's own.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseConstraints {
    /// New start.
    pub start: Option<PoseWaypoint>,
    /// Via poses at times of the demonstration's clock.
    pub via: Vec<(f64, PoseWaypoint)>,
    /// New end.
    pub end: Option<PoseWaypoint>,
}

/// The tangent space at a base orientation, scaled to a length (see the module's documentation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseCoordinates {
    base: UnitQuaternion<f64>,
    length: f64,
}

impl PoseCoordinates {
    /// Coordinates at `base` with `length` metres (or the positions' unit) per radian.
    pub fn new(base: UnitQuaternion<f64>, length: f64) -> Result<Self> {
        if !(length.is_finite() && length > 0.0) {
            return Err(LfdError::Invalid(format!(
                "the pose coordinates' length per radian must be finite and > 0, got {length}"
            )));
        }
        Ok(PoseCoordinates { base, length })
    }

    /// Coordinates for `demos`: the base is the normalised mean of every sample's quaternion
    /// (each demonstration put in the first one's hemisphere), the middle of the orientations
    /// they visit, so a single turn of up to a full revolution stays within half a turn of it;
    /// the length is the demonstrations' mean positional extent over π (half a turn weighs as
    /// much as crossing the motion), or 1 where the positions do not move.
    pub fn for_demos(demos: &[PoseTrajectory]) -> Result<Self> {
        let first = demos
            .first()
            .ok_or_else(|| LfdError::Invalid("pose coordinates need a demonstration".into()))?;
        let reference = first.orientations()[0];
        let mut sum = nalgebra::Vector4::zeros();
        for demo in demos {
            let sign = reference
                .coords
                .dot(&demo.orientations()[0].coords)
                .signum();
            for q in demo.orientations() {
                sum += q.coords * sign;
            }
        }
        if sum.norm() < 1e-9 {
            return Err(LfdError::Invalid(
                "the demonstrations' orientations have no mean (they cover every orientation \
                 evenly); give a base orientation with PoseCoordinates::new"
                    .into(),
            ));
        }
        let base = UnitQuaternion::new_normalize(nalgebra::Quaternion::from(sum));
        let extent = demos.iter().map(|d| d.position().extent()).sum::<f64>() / demos.len() as f64;
        let length = if extent > 0.0 {
            extent / std::f64::consts::PI
        } else {
            1.0
        };
        PoseCoordinates::new(base, length)
    }

    /// The base orientation.
    pub fn base(&self) -> UnitQuaternion<f64> {
        self.base
    }

    /// Length per radian `ρ`.
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The rotation vector of `q` at the base, its sign chosen nearest the base (a desired
    /// orientation: any orientation is within half a turn of the base this way).
    pub fn tangent(&self, q: &UnitQuaternion<f64>) -> Vector3<f64> {
        let near = if q.coords.dot(&self.base.coords) < 0.0 {
            UnitQuaternion::new_unchecked(-q.into_inner())
        } else {
            *q
        };
        quaternion::turn(&self.base, &near)
    }

    /// The 6-D coordinates of `pose` (velocities: the linear ones, and `ρ J_l(v)⁻¹ ω`). `which`
    /// names the trajectory in the error when a sample is more than half a turn from the base.
    pub fn encode(&self, pose: &PoseTrajectory, which: &str) -> Result<Trajectory> {
        let n = pose.len();
        let sign = if pose.orientations()[0].coords.dot(&self.base.coords) < 0.0 {
            -1.0
        } else {
            1.0
        };
        let mut positions = DMatrix::zeros(6, n);
        let mut velocities = DMatrix::zeros(6, n);
        let p = pose.position();
        for (i, q) in pose.orientations().iter().enumerate() {
            let q = UnitQuaternion::new_unchecked(q.into_inner() * sign);
            let v = quaternion::turn(&self.base, &q);
            if v.norm() > std::f64::consts::PI + 1e-9 {
                return Err(LfdError::Invalid(format!(
                    "{which}, sample {i}: the orientation is {:.1}° from the base orientation; \
                     orientation KMP works in the tangent space at the base, valid within 180° \
                     (give a base nearer the motion's middle, or split the demonstration)",
                    v.norm().to_degrees()
                )));
            }
            let w: Vector3<f64> = pose
                .angular_velocities()
                .fixed_view::<3, 1>(0, i)
                .into_owned();
            let vd = left_jacobian_inverse(&v) * w * self.length;
            for d in 0..3 {
                positions[(d, i)] = p.positions()[(d, i)];
                velocities[(d, i)] = p.velocities()[(d, i)];
                positions[(3 + d, i)] = v[d] * self.length;
                velocities[(3 + d, i)] = vd[d];
            }
        }
        Trajectory::new(p.times().to_vec(), positions, velocities)
    }

    /// The pose trajectory of 6-D coordinates (orientations `exp(v) ⊗ q_b`; velocities from the
    /// samples, as for any demonstration).
    pub fn decode(&self, coordinates: &Trajectory) -> Result<PoseTrajectory> {
        if coordinates.dim() != 6 {
            return Err(LfdError::dimension(
                "pose coordinates (x, y, z and the rotation vector at the base)",
                6,
                coordinates.dim(),
            ));
        }
        let c = coordinates.positions();
        let quaternions: Vec<nalgebra::Quaternion<f64>> = c
            .column_iter()
            .map(|col| {
                let v = Vector3::new(col[3], col[4], col[5]) / self.length;
                quaternion::turned(&v, &self.base).into_inner()
            })
            .collect();
        PoseTrajectory::new(
            coordinates.times().to_vec(),
            c.rows(0, 3).into_owned(),
            &quaternions,
        )
    }

    /// A desired pose as a 6-D desired point.
    pub fn waypoint(&self, w: &PoseWaypoint) -> Waypoint {
        let v = self.tangent(&w.orientation);
        let position = DVector::from_fn(6, |i, _| {
            if i < 3 {
                w.position[i]
            } else {
                v[i - 3] * self.length
            }
        });
        match &w.velocity {
            None => Waypoint::position(position),
            Some((linear, angular)) => {
                let vd = left_jacobian_inverse(&v) * angular * self.length;
                let velocity =
                    DVector::from_fn(6, |i, _| if i < 3 { linear[i] } else { vd[i - 3] });
                Waypoint::with_velocity(position, velocity)
            }
        }
    }

    /// Pose constraints as 6-D ones.
    pub fn constraints(&self, c: &PoseConstraints) -> Constraints {
        Constraints {
            start: c.start.as_ref().map(|w| self.waypoint(w)),
            via: c
                .via
                .iter()
                .map(|(t, w)| ViaPoint {
                    t: *t,
                    point: self.waypoint(w),
                })
                .collect(),
            end: c.end.as_ref().map(|w| self.waypoint(w)),
        }
    }

    /// How far `adapted` (coordinates) is from each desired point of `desired` (coordinates):
    /// the position part in the positions' unit and the orientation part as the geodesic
    /// angle (rad), as separate errors.
    pub fn errors(
        &self,
        desired: &Constraints,
        adapted: &Trajectory,
    ) -> Result<(ConstraintErrors, ConstraintErrors)> {
        let positions = position_part(adapted)?;
        let position = position_constraints(desired).errors(&positions);
        let orientation_at = |c: &DVector<f64>| {
            let v = Vector3::new(c[3], c[4], c[5]) / self.length;
            quaternion::turned(&v, &self.base)
        };
        let angle = |t: f64, w: &Waypoint| {
            let (c, _) = adapted.sample(t);
            quaternion::angle_between(&orientation_at(&c), &orientation_at(&w.position))
        };
        let orientation = ConstraintErrors {
            start: desired
                .start
                .as_ref()
                .map(|w| angle(adapted.start_time(), w)),
            end: desired.end.as_ref().map(|w| angle(adapted.end_time(), w)),
            via: desired.via.iter().map(|v| angle(v.t, &v.point)).collect(),
        };
        Ok((position, orientation))
    }

    /// Derivatives of coordinates (`6 x N`, along one parameter) as world-frame turns of the
    /// orientations (`3 x N`, rad per unit parameter): `J_l(v) dv / ρ`.
    pub fn orientation_derivative(
        &self,
        coordinates: &Trajectory,
        derivative: &DMatrix<f64>,
    ) -> DMatrix<f64> {
        let c = coordinates.positions();
        let mut out = DMatrix::zeros(3, c.ncols());
        for i in 0..c.ncols() {
            let v = Vector3::new(c[(3, i)], c[(4, i)], c[(5, i)]) / self.length;
            let dv = Vector3::new(derivative[(3, i)], derivative[(4, i)], derivative[(5, i)])
                / self.length;
            out.set_column(i, &(left_jacobian(&v) * dv));
        }
        out
    }
}

/// The position part (rows 0–2) of a coordinate trajectory, for figures and position errors.
pub fn position_part(coordinates: &Trajectory) -> Result<Trajectory> {
    let rows = [0, 1, 2];
    Trajectory::new(
        coordinates.times().to_vec(),
        coordinates.positions().select_rows(&rows),
        coordinates.velocities().select_rows(&rows),
    )
}

/// The orientation part (rows 3–5) of a coordinate trajectory in radians: the rotation vectors
/// at the base, for figures.
pub fn tangent_part(coordinates: &Trajectory, frame: &PoseCoordinates) -> Result<Trajectory> {
    let rows = [3, 4, 5];
    Trajectory::new(
        coordinates.times().to_vec(),
        coordinates.positions().select_rows(&rows) / frame.length,
        coordinates.velocities().select_rows(&rows) / frame.length,
    )
}

/// The orientation part of coordinate desired points in radians (see [`tangent_part`]).
pub fn tangent_constraints(desired: &Constraints, frame: &PoseCoordinates) -> Constraints {
    part_of(desired, 3, 1.0 / frame.length)
}

/// The position part of coordinate desired points (a given covariance is dropped: it is over
/// all six coordinates).
pub fn position_constraints(desired: &Constraints) -> Constraints {
    part_of(desired, 0, 1.0)
}

/// Rows `first..first + 3` of every desired point, times `scale`, without covariances.
fn part_of(desired: &Constraints, first: usize, scale: f64) -> Constraints {
    let part = |w: &Waypoint| Waypoint {
        position: w.position.rows(first, 3) * scale,
        velocity: w.velocity.as_ref().map(|v| v.rows(first, 3) * scale),
        covariance: None,
    };
    Constraints {
        start: desired.start.as_ref().map(part),
        via: desired
            .via
            .iter()
            .map(|v| ViaPoint {
                t: v.t,
                point: part(&v.point),
            })
            .collect(),
        end: desired.end.as_ref().map(part),
    }
}
