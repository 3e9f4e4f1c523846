//! Reading a robot description: the URDF parsed, and every mesh it names found on disk before
//! the loader sees it (the loader would silently drop a mesh it cannot open).
//!
//! A mesh filename is resolved the way ROS tools resolve it: `package://NAME/rest` against a
//! folder `NAME` that is one of the URDF's ancestors or lies in one of the package paths (or is
//! a package path itself), `file://` as a plain path, and a relative path against the URDF's
//! folder. Collision meshes are STL, Wavefront OBJ or COLLADA (`.stl`, `.obj`, `.dae`); a
//! visual mesh of another format is found but not drawn.

use std::path::{Path, PathBuf};

use rapier3d_urdf::urdf_rs;

use crate::error::{Result, SimError};

/// Mesh formats the loader reads, by file extension (lower case).
pub const MESH_EXTENSIONS: [&str; 3] = ["stl", "obj", "dae"];

/// Reads and parses the URDF at `urdf`, then rewrites every `<mesh filename>` of its links'
/// collision and visual geometry to the existing file it names; `package_paths` are the folders
/// searched for `package://` packages besides the URDF's ancestors.
pub fn read_robot(urdf: &Path, package_paths: &[PathBuf]) -> Result<urdf_rs::Robot> {
    let mut robot = parse_robot(urdf)?;
    resolve_meshes(&mut robot, urdf, package_paths)?;
    Ok(robot)
}

/// Reads and parses the URDF at `urdf`, its mesh filenames as written.
pub fn parse_robot(urdf: &Path) -> Result<urdf_rs::Robot> {
    let text = std::fs::read_to_string(urdf).map_err(|source| SimError::Io {
        path: urdf.to_path_buf(),
        source,
    })?;
    // a xacro file would parse here and there, its macros and `${…}` unexpanded
    if urdf.extension().is_some_and(|e| e == "xacro") || text.contains("xmlns:xacro") {
        return Err(SimError::Urdf {
            path: urdf.to_path_buf(),
            message: "this is a xacro file, not a URDF: expand it first (ROS: `xacro FILE > \
                      robot.urdf`) and name the URDF"
                .into(),
        });
    }
    urdf_rs::read_from_string(&text).map_err(|e| SimError::Urdf {
        path: urdf.to_path_buf(),
        message: format!("cannot parse URDF: {e}"),
    })
}

/// Rewrites every mesh filename of `robot` (read from `urdf`) to the existing file it names.
pub fn resolve_meshes(
    robot: &mut urdf_rs::Robot,
    urdf: &Path,
    package_paths: &[PathBuf],
) -> Result<()> {
    let folder = urdf.parent().unwrap_or(Path::new("."));
    for link in &mut robot.links {
        let geometries = link
            .collision
            .iter_mut()
            .map(|c| ("collision", &mut c.geometry))
            .chain(link.visual.iter_mut().map(|v| ("visual", &mut v.geometry)));
        for (role, geometry) in geometries {
            let urdf_rs::Geometry::Mesh { filename, .. } = geometry else {
                continue;
            };
            let error = |message: String| SimError::Urdf {
                path: urdf.to_path_buf(),
                message: format!("link `{}`: {role} mesh `{filename}`: {message}", link.name),
            };
            let found = locate(filename, folder, package_paths).map_err(error)?;
            let extension = found
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase)
                .unwrap_or_default();
            // physics reads only the collision meshes; a visual in another format (glTF,
            // PLY …) is left out of the drawings instead (`crate::visual`)
            if role == "collision" && !MESH_EXTENSIONS.contains(&extension.as_str()) {
                return Err(error(format!(
                    "unsupported mesh format `.{extension}` (STL, OBJ or DAE are read)"
                )));
            }
            *filename = found.to_string_lossy().into_owned();
        }
    }
    Ok(())
}

/// The existing file `filename` names, or why there is none.
fn locate(
    filename: &str,
    folder: &Path,
    package_paths: &[PathBuf],
) -> std::result::Result<PathBuf, String> {
    let candidates: Vec<PathBuf> = if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inside) = rest.split_once('/').unwrap_or((rest, ""));
        let ancestors = folder
            .ancestors()
            .filter(|a| a.file_name().is_some_and(|n| n == package))
            .map(Path::to_path_buf);
        let searched = package_paths.iter().flat_map(|p| {
            let named = p.file_name().is_some_and(|n| n == package);
            [Some(p.join(package)), named.then(|| p.clone())]
                .into_iter()
                .flatten()
        });
        let roots: Vec<PathBuf> = ancestors.chain(searched).collect();
        if roots.is_empty() {
            return Err(format!(
                "no folder for package `{package}`: it is no ancestor of the URDF and the \
                 package paths are empty; add the folder that holds `{package}` to them"
            ));
        }
        roots.into_iter().map(|root| root.join(inside)).collect()
    } else {
        let plain = filename.strip_prefix("file://").unwrap_or(filename);
        vec![folder.join(plain)]
    };
    candidates
        .iter()
        .find(|c| c.is_file())
        .cloned()
        .ok_or_else(|| {
            let looked: Vec<String> = candidates.iter().map(|c| c.display().to_string()).collect();
            format!("not found (looked for {})", looked.join(", "))
        })
}
