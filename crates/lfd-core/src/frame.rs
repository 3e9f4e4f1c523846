//! [`TaskFrame`]: the coordinates a task's demonstrations and constraints live in.
//!
//! Task-parameterised learning from demonstrations (TP-GMM, TP-KMP) expresses demonstrations
//! relative to the objects of the task, fits and adapts there, and maps the result back. A frame
//! here is `world = origin + R · diag(scale) · frame`: a rotation `R`, a translation and an
//! optional per-axis scale (1 unless a task asks for one). Its inverse is closed-form,
//! `frame = diag(scale)^-1 · Rᵀ · (world - origin)`, so a round trip is exact to rounding.
//! Positions take the whole map, velocities its linear part, covariances of
//! `[position; velocity]` the linear part on both sides.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::constraints::{Constraints, ViaPoint, Waypoint};
use crate::error::{LfdError, Result, ensure_finite};
use crate::gmr::Reference;
use crate::trajectory::Trajectory;

/// A frame of `O` dimensions: origin, rotation and per-axis scale, all in world units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskFrame {
    origin: DVector<f64>,
    rotation: DMatrix<f64>,
    scale: DVector<f64>,
}

impl TaskFrame {
    /// The world itself in `dim` dimensions: frame coordinates equal world coordinates.
    pub fn identity(dim: usize) -> Self {
        TaskFrame {
            origin: DVector::zeros(dim),
            rotation: DMatrix::identity(dim, dim),
            scale: DVector::from_element(dim, 1.0),
        }
    }

    /// A frame at `origin` with axes `rotation` (columns: the frame's axes in world
    /// coordinates) and unit scale. The rotation must be orthonormal with determinant +1.
    pub fn new(origin: DVector<f64>, rotation: DMatrix<f64>) -> Result<Self> {
        let dim = origin.len();
        if rotation.shape() != (dim, dim) {
            return Err(LfdError::dimension(
                "frame rotation (O x O)",
                dim,
                rotation.nrows(),
            ));
        }
        ensure_finite("frame origin", origin.iter())?;
        ensure_finite("frame rotation", rotation.iter())?;
        let defect = (rotation.transpose() * &rotation - DMatrix::identity(dim, dim)).amax();
        if dim == 0 || defect > 1e-9 || rotation.determinant() < 0.0 {
            return Err(LfdError::Invalid(format!(
                "a frame rotation must be orthonormal with determinant +1 (|RᵀR - I| = {defect:.1e})"
            )));
        }
        Ok(TaskFrame {
            origin,
            rotation,
            scale: DVector::from_element(dim, 1.0),
        })
    }

    /// A tabletop frame in 3-D: origin `origin`, turned by `heading` (rad) about the vertical
    /// (world z), so the frame's x axis points along `(cos heading, sin heading, 0)` and its z
    /// axis stays vertical.
    pub fn tabletop(origin: [f64; 3], heading: f64) -> Result<Self> {
        let (s, c) = heading.sin_cos();
        let rotation = DMatrix::from_row_slice(3, 3, &[c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]);
        TaskFrame::new(DVector::from_row_slice(&origin), rotation)
    }

    /// The same frame with per-axis `scale` (one world unit is `1 / scale` frame units along
    /// each frame axis). Every factor must be finite and positive.
    pub fn with_scale(mut self, scale: DVector<f64>) -> Result<Self> {
        if scale.len() != self.dim() {
            return Err(LfdError::dimension("frame scale", self.dim(), scale.len()));
        }
        if !scale.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(LfdError::Invalid(
                "every frame scale factor must be finite and positive".into(),
            ));
        }
        self.scale = scale;
        Ok(self)
    }

    /// Dimension `O`.
    pub fn dim(&self) -> usize {
        self.origin.len()
    }

    /// The frame's origin in world coordinates.
    pub fn origin(&self) -> &DVector<f64> {
        &self.origin
    }

    /// The frame's axes in world coordinates (one a column).
    pub fn rotation(&self) -> &DMatrix<f64> {
        &self.rotation
    }

    /// Per-axis scale.
    pub fn scale(&self) -> &DVector<f64> {
        &self.scale
    }

    /// The linear part `R · diag(scale)` (frame to world).
    fn linear(&self) -> DMatrix<f64> {
        let mut a = self.rotation.clone();
        for (j, s) in self.scale.iter().enumerate() {
            a.column_mut(j).scale_mut(*s);
        }
        a
    }

    /// The inverse linear part `diag(scale)^-1 · Rᵀ` (world to frame).
    fn inverse_linear(&self) -> DMatrix<f64> {
        let mut a = self.rotation.transpose();
        for (i, s) in self.scale.iter().enumerate() {
            a.row_mut(i).unscale_mut(*s);
        }
        a
    }

    fn check_dim(&self, what: &str, got: usize) -> Result<()> {
        if got == self.dim() {
            Ok(())
        } else {
            Err(LfdError::dimension(what.to_string(), self.dim(), got))
        }
    }

    /// A world point in frame coordinates.
    pub fn point_to_frame(&self, world: &DVector<f64>) -> DVector<f64> {
        self.inverse_linear() * (world - &self.origin)
    }

    /// A frame point in world coordinates.
    pub fn point_to_world(&self, frame: &DVector<f64>) -> DVector<f64> {
        &self.origin + self.linear() * frame
    }

    /// A world direction or velocity in frame coordinates.
    pub fn vector_to_frame(&self, world: &DVector<f64>) -> DVector<f64> {
        self.inverse_linear() * world
    }

    /// A frame direction or velocity in world coordinates.
    pub fn vector_to_world(&self, frame: &DVector<f64>) -> DVector<f64> {
        self.linear() * frame
    }

    fn map_trajectory(
        &self,
        trajectory: &Trajectory,
        linear: &DMatrix<f64>,
        offset: &DVector<f64>,
    ) -> Result<Trajectory> {
        self.check_dim("trajectory dimension (frame)", trajectory.dim())?;
        let mut positions = linear * trajectory.positions();
        for mut column in positions.column_iter_mut() {
            column += offset;
        }
        Trajectory::new(
            trajectory.times().to_vec(),
            positions,
            linear * trajectory.velocities(),
        )
    }

    /// A world trajectory in frame coordinates (positions and velocities).
    pub fn trajectory_to_frame(&self, world: &Trajectory) -> Result<Trajectory> {
        let inverse = self.inverse_linear();
        let offset = -(&inverse * &self.origin);
        self.map_trajectory(world, &inverse, &offset)
    }

    /// A frame trajectory in world coordinates.
    pub fn trajectory_to_world(&self, frame: &Trajectory) -> Result<Trajectory> {
        self.map_trajectory(frame, &self.linear(), &self.origin)
    }

    /// `B Σ Bᵀ` with `B = diag(linear, linear)` over `[position; velocity]`.
    fn map_covariance(linear: &DMatrix<f64>, covariance: &DMatrix<f64>) -> DMatrix<f64> {
        let o = linear.nrows();
        let mut b = DMatrix::zeros(2 * o, 2 * o);
        b.view_mut((0, 0), (o, o)).copy_from(linear);
        b.view_mut((o, o), (o, o)).copy_from(linear);
        &b * covariance * b.transpose()
    }

    fn waypoint_to_frame(&self, point: &Waypoint, inverse: &DMatrix<f64>) -> Result<Waypoint> {
        self.check_dim("desired point dimension (frame)", point.dim())?;
        if let Some(c) = &point.covariance
            && c.shape() != (2 * self.dim(), 2 * self.dim())
        {
            return Err(LfdError::dimension(
                "desired point covariance (2·O x 2·O)",
                2 * self.dim(),
                c.nrows(),
            ));
        }
        Ok(Waypoint {
            position: self.point_to_frame(&point.position),
            velocity: point.velocity.as_ref().map(|v| inverse * v),
            covariance: point
                .covariance
                .as_ref()
                .map(|c| Self::map_covariance(inverse, c)),
        })
    }

    /// World constraints in frame coordinates (positions, velocities, covariances; times kept).
    pub fn constraints_to_frame(&self, world: &Constraints) -> Result<Constraints> {
        let inverse = self.inverse_linear();
        let map = |p: &Option<Waypoint>| {
            p.as_ref()
                .map(|p| self.waypoint_to_frame(p, &inverse))
                .transpose()
        };
        Ok(Constraints {
            start: map(&world.start)?,
            via: world
                .via
                .iter()
                .map(|v| {
                    Ok(ViaPoint {
                        t: v.t,
                        point: self.waypoint_to_frame(&v.point, &inverse)?,
                    })
                })
                .collect::<Result<_>>()?,
            end: map(&world.end)?,
        })
    }

    /// A world GMR reference in frame coordinates: its mean and every covariance.
    pub fn reference_to_frame(&self, world: &Reference) -> Result<Reference> {
        let inverse = self.inverse_linear();
        let o = self.dim();
        if let Some(c) = world
            .covariances
            .iter()
            .find(|c| c.shape() != (2 * o, 2 * o))
        {
            return Err(LfdError::dimension(
                "reference covariance (2·O x 2·O)",
                2 * o,
                c.nrows(),
            ));
        }
        Ok(Reference {
            mean: self.trajectory_to_frame(&world.mean)?,
            covariances: world
                .covariances
                .iter()
                .map(|c| Self::map_covariance(&inverse, c))
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spiral() -> Trajectory {
        let times = Trajectory::uniform_times(0.0, 2.0, 50);
        let positions = DMatrix::from_fn(3, 50, |r, c| {
            let t = times[c];
            [0.3 * t.cos() + 0.4, 0.2 * t.sin() - 0.1, 0.05 * t + 0.2][r]
        });
        Trajectory::from_positions(times, positions).unwrap()
    }

    #[test]
    fn a_round_trip_through_a_turned_scaled_frame_is_exact() {
        let frame = TaskFrame::tabletop([0.5, -0.2, 0.04], 2.3)
            .unwrap()
            .with_scale(DVector::from_row_slice(&[1.7, 1.7, 0.6]))
            .unwrap();
        let world = spiral();
        let back = frame
            .trajectory_to_world(&frame.trajectory_to_frame(&world).unwrap())
            .unwrap();
        let err = (back.positions() - world.positions())
            .amax()
            .max((back.velocities() - world.velocities()).amax());
        assert!(err < 1e-12, "round trip error {err:e}");
    }

    #[test]
    fn a_tabletop_frame_keeps_the_vertical_and_puts_its_origin_at_zero() {
        let frame = TaskFrame::tabletop([0.5, -0.2, 0.04], 0.7).unwrap();
        let origin = frame.point_to_frame(&DVector::from_row_slice(&[0.5, -0.2, 0.04]));
        assert!(origin.amax() < 1e-15);
        let up = frame.vector_to_frame(&DVector::from_row_slice(&[0.0, 0.0, 1.0]));
        assert!((up - DVector::from_row_slice(&[0.0, 0.0, 1.0])).amax() < 1e-15);
        // The frame's x axis is the heading's direction.
        let x = frame.vector_to_world(&DVector::from_row_slice(&[1.0, 0.0, 0.0]));
        assert!((x[0] - 0.7f64.cos()).abs() < 1e-15 && (x[1] - 0.7f64.sin()).abs() < 1e-15);
    }

    #[test]
    fn covariances_and_constraints_follow_the_frame() {
        let frame = TaskFrame::tabletop([0.1, 0.2, 0.0], 1.0)
            .unwrap()
            .with_scale(DVector::from_row_slice(&[2.0, 2.0, 1.0]))
            .unwrap();
        let mut point = Waypoint::with_velocity(
            DVector::from_row_slice(&[0.4, 0.0, 0.3]),
            DVector::from_row_slice(&[1.0, 0.0, 0.0]),
        );
        point.covariance = Some(DMatrix::identity(6, 6));
        let constraints = Constraints {
            start: Some(point),
            via: Vec::new(),
            end: None,
        };
        let mapped = frame.constraints_to_frame(&constraints).unwrap();
        let start = mapped.start.unwrap();
        let world = frame.point_to_world(&start.position);
        assert!((world - DVector::from_row_slice(&[0.4, 0.0, 0.3])).amax() < 1e-15);
        let v = frame.vector_to_world(start.velocity.as_ref().unwrap());
        assert!((v - DVector::from_row_slice(&[1.0, 0.0, 0.0])).amax() < 1e-15);
        // Scale 2 along the frame's x and y: world variances shrink by 4 there.
        let c = start.covariance.unwrap();
        assert!((c[(0, 0)] - 0.25).abs() < 1e-15 && (c[(2, 2)] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_reflection_or_a_bad_scale_is_refused() {
        let mirror = DMatrix::from_diagonal(&DVector::from_row_slice(&[1.0, -1.0, 1.0]));
        assert!(TaskFrame::new(DVector::zeros(3), mirror).is_err());
        let frame = TaskFrame::identity(3);
        assert!(
            frame
                .clone()
                .with_scale(DVector::from_row_slice(&[1.0, 0.0, 1.0]))
                .is_err()
        );
        assert!(
            frame
                .trajectory_to_frame(
                    &Trajectory::from_positions(vec![0.0, 1.0], DMatrix::zeros(2, 2)).unwrap()
                )
                .is_err()
        );
    }
}
