//! Reading and writing demonstrations: CSV, NPY and the PbDlib 2-D letters MAT format.
//!
//! Every error names the file and what in it is wrong. Writers write to a temporary file
//! beside the target and rename it, so a failed write never leaves a partial file behind.

pub mod csv;
pub mod mat;
pub mod npy;

use std::io::Write;
use std::path::Path;

use crate::error::{LfdError, Result};
use crate::trajectory::Trajectory;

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

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io_err = |source| LfdError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io_err)
}
