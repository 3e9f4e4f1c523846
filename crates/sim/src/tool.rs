//! The tool the arm holds: the repository's URDF carries a 20 mm square peg on its flange, used
//! to insert (peg-in-hole) and, with its side face, to push.

use std::path::{Path, PathBuf};

use nalgebra::{DVector, Isometry3, UnitQuaternion, Vector3};

use crate::arm::ArmModel;
use crate::error::{Result, SimError};
use crate::world::{ArmSpec, PhysicsSettings, World};

/// The name of the arm's tool link in the repository's URDF.
pub const PEG_LINK: &str = "peg";
/// The tip frame of the peg.
pub const PEG_TIP: &str = "peg_tip";
/// Half the width of the tool's pushing face (the URDF's 20 mm square peg).
pub const TOOL_HALF_WIDTH: f64 = 0.01;

/// The tool orientation of the tasks: peg axis pointing down (-Z), its sides along world X and Y.
pub fn peg_down() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
}

/// The repository's arm with its peg as the tool, at its home posture: the world, the tip's pose
/// in the tool link (which the loader merges the tip into) and the home posture;
/// `package_paths` are searched for the URDF's `package://` meshes.
pub fn panda_with_peg(
    urdf: &Path,
    package_paths: &[PathBuf],
    physics: &PhysicsSettings,
) -> Result<(World, Isometry3<f64>, DVector<f64>)> {
    let model = ArmModel::from_urdf_file(urdf, "link0", PEG_TIP, Isometry3::identity())?;
    let spec = ArmSpec {
        package_paths: package_paths.to_vec(),
        ..ArmSpec::panda7()
    };
    let posture = DVector::from_row_slice(&spec.home);
    let world = World::with_arm(urdf, model, &spec, physics, &posture)?;
    let tip_offset = world
        .model
        .tip_in_link(PEG_LINK)
        .ok_or_else(|| SimError::Urdf {
            path: urdf.to_path_buf(),
            message: format!("`{PEG_TIP}` must be fixed to `{PEG_LINK}`"),
        })?;
    Ok((world, tip_offset, posture))
}
