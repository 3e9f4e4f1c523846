//! Reading and writing demonstrations: CSV, NPY and the PbDlib 2-D letters MAT format.
//!
//! Every error names the file and what in it is wrong. Writers go through [`write_output`]: a
//! regular file is written to a temporary file beside it and renamed, so a failed write never
//! leaves a partial file behind; a device or FIFO is written directly; a directory is refused.

pub mod csv;
pub mod mat;
pub mod npy;
mod output;

pub use output::{StagedOutput, check_output, check_output_dir, write_output};

use std::path::Path;

use crate::error::{LfdError, Result};
use crate::trajectory::Trajectory;

/// Loads every pose demonstration in `path` (`.csv` with columns `t, x, y, z, qw, qx, qy, qz`,
/// or `.npy`/`.mat` with seven coordinates per sample in that order: position, then the
/// quaternion scalar first); errors name the file, the demonstration and the sample.
pub fn load_poses(path: &Path) -> Result<Vec<crate::pose::PoseTrajectory>> {
    let demos = if path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
    {
        let bytes = std::fs::read(path).map_err(|source| LfdError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        csv::parse(&csv::pose_columns_as_coordinates(&bytes, path)?, path)?
    } else {
        load_demos(path)?
    };
    demos
        .iter()
        .enumerate()
        .map(|(k, d)| {
            crate::pose::PoseTrajectory::from_trajectory(d)
                .map_err(|e| LfdError::file(path, format!("demonstration {k}: {e}")))
        })
        .collect()
}

/// Loads every demonstration in `path`, choosing the format by extension
/// (`.csv`, `.npy`, `.mat`).
pub fn load_demos(path: &Path) -> Result<Vec<Trajectory>> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let bytes = std::fs::read(path).map_err(|source| LfdError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let demos = match ext.as_deref() {
        Some("csv") => csv::parse(&bytes, path)?,
        Some("npy") => npy::parse(&bytes, path)?,
        Some("mat") => mat::parse_demos(&bytes, path)?,
        _ => {
            return Err(LfdError::file(
                path,
                "unknown demonstration format: use a .csv, .npy or .mat file",
            ));
        }
    };
    if demos.is_empty() {
        return Err(LfdError::file(path, "the file holds no demonstrations"));
    }
    Ok(demos)
}
