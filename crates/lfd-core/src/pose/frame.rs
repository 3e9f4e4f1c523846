//! Poses in a [`TaskFrame`]: positions take the frame's map, orientations its rotation
//! (`q_frame = R⁻¹ ⊗ q_world`). Only frames without a per-axis scale carry orientations (a
//! stretched frame has no rotation to turn them by).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion};

use super::coordinates::{PoseConstraints, PoseWaypoint};
use super::trajectory::PoseTrajectory;
use crate::error::{LfdError, Result};
use crate::frame::TaskFrame;

/// The rotation of `frame` (frame axes in world coordinates) as a quaternion.
pub fn frame_rotation(frame: &TaskFrame) -> Result<UnitQuaternion<f64>> {
    if frame.dim() != 3 {
        return Err(LfdError::dimension(
            "a pose frame's dimension",
            3,
            frame.dim(),
        ));
    }
    if frame.scale().iter().any(|s| (s - 1.0).abs() > 1e-12) {
        return Err(LfdError::Invalid(
            "a frame with a per-axis scale cannot carry orientations; adapt poses in an \
             unscaled frame"
                .into(),
        ));
    }
    let r = frame.rotation();
    let m = Matrix3::from_fn(|i, j| r[(i, j)]);
    Ok(UnitQuaternion::from_rotation_matrix(
        &Rotation3::from_matrix_unchecked(m),
    ))
}

fn map(pose: &PoseTrajectory, frame: &TaskFrame, to_frame: bool) -> Result<PoseTrajectory> {
    let r = frame_rotation(frame)?;
    let position = if to_frame {
        frame.trajectory_to_frame(pose.position())?
    } else {
        frame.trajectory_to_world(pose.position())?
    };
    let turn = if to_frame { r.inverse() } else { r };
    let quaternions: Vec<_> = pose
        .orientations()
        .iter()
        .map(|q| (turn * q).into_inner())
        .collect();
    PoseTrajectory::new(
        position.times().to_vec(),
        position.positions().clone(),
        &quaternions,
    )
}

/// `pose` (world) in `frame`'s coordinates.
pub fn pose_to_frame(pose: &PoseTrajectory, frame: &TaskFrame) -> Result<PoseTrajectory> {
    map(pose, frame, true)
}

/// `pose` (frame) in world coordinates.
pub fn pose_to_world(pose: &PoseTrajectory, frame: &TaskFrame) -> Result<PoseTrajectory> {
    map(pose, frame, false)
}

/// World desired poses in `frame`'s coordinates (velocities turned with them).
pub fn pose_constraints_to_frame(
    world: &PoseConstraints,
    frame: &TaskFrame,
) -> Result<PoseConstraints> {
    let r = frame_rotation(frame)?.inverse();
    let point = |w: &PoseWaypoint| {
        let p = frame.point_to_frame(&nalgebra::DVector::from_column_slice(w.position.as_slice()));
        PoseWaypoint {
            position: nalgebra::Vector3::new(p[0], p[1], p[2]),
            orientation: r * w.orientation,
            velocity: w.velocity.map(|(v, omega)| (r * v, r * omega)),
        }
    };
    Ok(PoseConstraints {
        start: world.start.as_ref().map(point),
        via: world.via.iter().map(|(t, w)| (*t, point(w))).collect(),
        end: world.end.as_ref().map(point),
    })
}
