//! The tool's conventions shared by the tasks: it points down, and the repository's arm carries
//! a 20 mm square peg on its flange (a scenario's `[tool]` table attaches another, see
//! [`crate::robot::ToolSpec`]).

use nalgebra::{UnitQuaternion, Vector3};

/// Half the width of the pushing face of the repository arm's peg (its URDF's 20 mm square
/// peg), used when a scenario's URDF carries the tool.
pub const TOOL_HALF_WIDTH: f64 = 0.01;

/// The tool orientation of the tasks: tool axis pointing down (-Z), its sides along world X
/// and Y.
pub fn peg_down() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
}
