//! Pose trajectories: a position and a unit quaternion per sample, with linear and angular
//! velocity. Files hold seven coordinates per sample, `x, y, z, qw, qx, qy, qz` (the scalar
//! part first); see [`crate::io::load_poses`].
//!
//! Primitives on poses: [`QuaternionDmp`] and [`PoseDmp`] (the DMP on orientations), [`PoseKmp`]
//! (KMP in [`PoseCoordinates`], the tangent space at a base orientation), each with exact
//! `Theta` derivatives; [`metrics`] gives the classic metrics their orientation part;
//! [`pour_demos`] the project's own scripted pose demonstrations.

mod coordinates;
mod dmp;
mod frame;
mod kmp;
pub mod metrics;
mod pour;
pub mod quaternion;
mod trajectory;

pub use coordinates::{
    PoseConstraints, PoseCoordinates, PoseWaypoint, position_constraints, position_part,
    tangent_constraints, tangent_part,
};
pub use dmp::{CLOSED_TURN, OrientationDerivatives, PoseDmp, QuaternionDmp};
pub use frame::{frame_rotation, pose_constraints_to_frame, pose_to_frame, pose_to_world};
pub use kmp::PoseKmp;
pub use pour::pour_demos;
pub use trajectory::{POSE_COORDINATES, PoseTrajectory, UNIT_TOLERANCE};
