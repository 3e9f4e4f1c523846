//! The coordinates each task adapts in: the world, or the frame of the task's objects
//! (task-parameterised adaptation, as in TP-GMM and TP-KMP).
//!
//! - Peg: origin at the hole's top centre, turned about the vertical so that the start's
//!   horizontal direction from the hole is the demonstration's.
//! - Push: origin at the block's centre on the table, x from the block toward the target.
//!
//! Tabletop frames turn about the vertical only, so a vertical descent stays vertical. The
//! demonstrations are expressed in the frame of their own scene, the setting's constraints in
//! the frame of the setting's, and the adapted path is mapped back to the world before IK.

use lfd_core::{TaskFrame, Trajectory};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::error::Result;

/// Which coordinates a run fits and adapts in (`--frame`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum FrameChoice {
    /// World coordinates: the demonstration as recorded, constraints as given.
    World,
    /// The task's frame (the scenario's `[frame]`: at the hole for the peg, at the block with
    /// x toward the target for pushing).
    #[default]
    Task,
}

impl FrameChoice {
    /// `world` or `task`.
    pub fn name(self) -> &'static str {
        match self {
            FrameChoice::World => "world",
            FrameChoice::Task => "task",
        }
    }
}

/// How a peg scenario's frame is turned about the vertical (`[frame] heading`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PegHeading {
    /// So that the start's horizontal direction from the hole is the demonstration's.
    #[default]
    StartBearing,
    /// Not turned: world axes at the hole.
    Fixed,
}

/// How a pushing scenario's frame is turned about the vertical (`[frame] heading`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PushHeading {
    /// x from the block toward the target.
    #[default]
    PushDirection,
    /// Not turned: world axes at the block.
    Fixed,
}

/// The `[frame]` table of a peg scenario.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PegFrameSpec {
    /// How the frame turns.
    pub heading: PegHeading,
}

/// The `[frame]` table of a pushing scenario.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PushFrameSpec {
    /// How the frame turns.
    pub heading: PushHeading,
}

/// Horizontal distances below this have no direction (m).
const NO_DIRECTION: f64 = 1e-3;

/// Angle of the horizontal direction from `from` to `to` (rad), if they are apart.
pub fn bearing(from: [f64; 2], to: [f64; 2]) -> Option<f64> {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    (dx.hypot(dy) >= NO_DIRECTION).then(|| dy.atan2(dx))
}

/// A peg frame at `hole_top` for a start at `start`, turned so that the start's bearing from
/// the hole is `demo_bearing` in the frame (not turned where either bearing is undefined).
pub fn peg_frame(
    spec: &PegFrameSpec,
    hole_top: [f64; 3],
    start: [f64; 3],
    demo_bearing: Option<f64>,
) -> Result<TaskFrame> {
    let heading = match spec.heading {
        PegHeading::StartBearing => bearing([hole_top[0], hole_top[1]], [start[0], start[1]])
            .zip(demo_bearing)
            .map_or(0.0, |(b, d)| b - d),
        PegHeading::Fixed => 0.0,
    };
    Ok(TaskFrame::tabletop(hole_top, heading)?)
}

/// A pushing frame at the block's centre on the table, x toward `target`.
pub fn push_frame(spec: &PushFrameSpec, block: [f64; 2], target: [f64; 2]) -> Result<TaskFrame> {
    let heading = match spec.heading {
        PushHeading::PushDirection => bearing(block, target).unwrap_or(0.0),
        PushHeading::Fixed => 0.0,
    };
    Ok(TaskFrame::tabletop([block[0], block[1], 0.0], heading)?)
}

/// The shape-preserving map of `reference` onto `start` and `end` (same coordinates): the
/// tabletop similarity — a turn about the vertical, one horizontal and one vertical scale —
/// that puts the reference's start and end on them. No primitive is involved; it is what a
/// perfectly faithful adaptation of the reference would look like.
pub fn shape_map(reference: &Trajectory, start: &[f64], end: &[f64]) -> Result<Trajectory> {
    let (s0, e0) = (reference.start(), reference.end());
    let d0 = &s0 - &e0;
    let d1 = DVector::from_row_slice(start) - DVector::from_row_slice(end);
    let (h0, h1) = (d0[0].hypot(d0[1]), d1[0].hypot(d1[1]));
    let (turn, horizontal) = if h0 >= NO_DIRECTION && h1 >= NO_DIRECTION {
        (d1[1].atan2(d1[0]) - d0[1].atan2(d0[0]), h1 / h0)
    } else {
        (0.0, 1.0)
    };
    // A vertical gap that changes sign would need a mirror: keep the vertical scale then.
    let vertical = if d0[2].abs() >= NO_DIRECTION && d1[2] / d0[2] > 0.0 {
        d1[2] / d0[2]
    } else {
        1.0
    };
    // world = end + A (p - e0) = (end - A e0) + A p, with A = Rz(turn) diag(h, h, v).
    let linear = TaskFrame::tabletop([0.0; 3], turn)?
        .with_scale(DVector::from_row_slice(&[horizontal, horizontal, vertical]))?;
    let origin = DVector::from_row_slice(end) - linear.vector_to_world(&e0);
    let rotation = linear.rotation().clone();
    let map = TaskFrame::new(origin, rotation)?.with_scale(linear.scale().clone())?;
    Ok(map.trajectory_to_world(reference)?)
}

/// [`shape_map`] for poses: the positions as there, and the orientations turned by an offset
/// that moves from the one putting the reference's start orientation on `start`'s to the one
/// putting its end orientation on `end`'s (slerp, minimum-jerk in time), so that the map meets
/// both desired poses and keeps the reference's turning in between.
pub fn pose_shape_map(
    reference: &lfd_core::pose::PoseTrajectory,
    start: &lfd_core::pose::PoseWaypoint,
    end: &lfd_core::pose::PoseWaypoint,
) -> Result<lfd_core::pose::PoseTrajectory> {
    let positions = shape_map(
        reference.position(),
        start.position.as_slice(),
        end.position.as_slice(),
    )?;
    let q = reference.orientations();
    let n = q.len();
    let from = start.orientation * q[0].inverse();
    let mut to = end.orientation * q[n - 1].inverse();
    if from.coords.dot(&to.coords) < 0.0 {
        to = nalgebra::UnitQuaternion::new_unchecked(-to.into_inner());
    }
    let times = positions.times();
    let (t0, t1) = (times[0], times[n - 1]);
    let quaternions: Vec<_> = q
        .iter()
        .zip(times)
        .map(|(q, t)| {
            let s = lfd_core::trajectory::min_jerk((t - t0) / (t1 - t0));
            (from.slerp(&to, s) * q).into_inner()
        })
        .collect();
    Ok(lfd_core::pose::PoseTrajectory::new(
        times.to_vec(),
        positions.positions().clone(),
        &quaternions,
    )?)
}
