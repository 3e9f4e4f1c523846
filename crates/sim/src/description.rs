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

/// Reads and parses the URDF at `urdf`, its mesh filenames as written; refuses a xacro file
/// and names used twice.
pub fn parse_robot(urdf: &Path) -> Result<urdf_rs::Robot> {
    let text = std::fs::read_to_string(urdf).map_err(|source| SimError::Io {
        path: urdf.to_path_buf(),
        source,
    })?;
    let error = |message: String| SimError::Urdf {
        path: urdf.to_path_buf(),
        message,
    };
    // a xacro file would parse here and there, its macros and `${…}` unexpanded; a URDF that
    // xacro wrote keeps the namespace declaration but holds neither
    if let Some(what) = xacro_content(&text) {
        return Err(error(format!(
            "this is a xacro file, not a URDF (it holds {what}): expand it first (ROS: `xacro \
             FILE > robot.urdf`) and name the URDF"
        )));
    }
    let robot =
        urdf_rs::read_from_string(&text).map_err(|e| error(format!("cannot parse URDF: {e}")))?;
    for (what, names) in [
        (
            "link",
            robot.links.iter().map(|l| &l.name).collect::<Vec<_>>(),
        ),
        ("joint", robot.joints.iter().map(|j| &j.name).collect()),
    ] {
        let mut seen = std::collections::HashSet::new();
        if let Some(twice) = names.into_iter().find(|name| !seen.insert(*name)) {
            return Err(error(format!(
                "two {what}s are named `{twice}`: every {what} needs its own name"
            )));
        }
    }
    Ok(robot)
}

/// What makes `text` a xacro file rather than a URDF (a xacro element or a substitution), if
/// anything; comments are not read.
fn xacro_content(text: &str) -> Option<&'static str> {
    let mut rest = text;
    let mut content = String::with_capacity(text.len());
    while let Some(start) = rest.find("<!--") {
        content.push_str(&rest[..start]);
        rest = rest[start..]
            .find("-->")
            .map_or("", |end| &rest[start + end + 3..]);
    }
    content.push_str(rest);
    if content.contains("<xacro:") {
        Some("`<xacro:…>` elements")
    } else if content.contains("${") {
        Some("`${…}` substitutions")
    } else if content.contains("$(") {
        Some("`$(…)` substitutions")
    } else {
        None
    }
}

/// A joint type as URDF spells it (`prismatic`, `floating` …).
pub fn joint_type_name(kind: &urdf_rs::JointType) -> &'static str {
    match kind {
        urdf_rs::JointType::Revolute => "revolute",
        urdf_rs::JointType::Continuous => "continuous",
        urdf_rs::JointType::Prismatic => "prismatic",
        urdf_rs::JointType::Fixed => "fixed",
        urdf_rs::JointType::Floating => "floating",
        urdf_rs::JointType::Planar => "planar",
        urdf_rs::JointType::Spherical => "spherical",
    }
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
            let urdf_rs::Geometry::Mesh { filename, scale } = geometry else {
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
            if role == "collision" {
                check_collision_mesh(&found, scale.map(|v| v.0)).map_err(error)?;
            }
            *filename = found.to_string_lossy().into_owned();
        }
    }
    Ok(())
}

/// Collision meshes already found sound, by file, size, modification time and scale: a suite
/// builds its worlds from the same few descriptions many times.
type MeshKey = (PathBuf, u64, Option<std::time::SystemTime>, [u64; 3]);
static SOUND_MESHES: std::sync::Mutex<Vec<MeshKey>> = std::sync::Mutex::new(Vec::new());

/// Whether the collision mesh at `path`, scaled by `scale`, gives the simulator a solid: a
/// scale with no zero or non-finite factor, a file that parses, holds triangles whose indices
/// name its vertices, finite vertices, and a convex hull (what a collider is made of). The
/// loader itself would drop a mesh failing any of these without a word.
fn check_collision_mesh(path: &Path, scale: Option<[f64; 3]>) -> std::result::Result<(), String> {
    let scale = scale.unwrap_or([1.0; 3]);
    if !scale.iter().all(|v| v.is_finite() && *v != 0.0) {
        return Err(format!(
            "scale {scale:?} must be finite and non-zero on every axis"
        ));
    }
    let metadata = std::fs::metadata(path).map_err(|e| e.to_string())?;
    let key = (
        path.to_path_buf(),
        metadata.len(),
        metadata.modified().ok(),
        scale.map(f64::to_bits),
    );
    let mut sound = SOUND_MESHES.lock().unwrap_or_else(|p| p.into_inner());
    if sound.contains(&key) {
        return Ok(());
    }
    let scale_vector = rapier3d::math::Vector::new(
        scale[0] as rapier3d::math::Real,
        scale[1] as rapier3d::math::Real,
        scale[2] as rapier3d::math::Real,
    );
    let loaded = std::panic::catch_unwind(|| {
        rapier3d_meshloader::load_from_path(
            path,
            &rapier3d::prelude::MeshConverter::ConvexHull,
            scale_vector,
        )
    })
    .map_err(|_| "the mesh reader failed on this file (truncated or malformed?)".to_string())?
    .map_err(|e| format!("cannot read the mesh: {e}"))?;
    if loaded.is_empty() {
        return Err("the file holds no mesh".into());
    }
    for (k, part) in loaded.into_iter().enumerate() {
        let part = part.map_err(|e| {
            format!("part {k} gives no solid (its convex hull fails: {e}); is it flat or empty?")
        })?;
        let mesh = &part.raw_mesh;
        if mesh.faces.is_empty() {
            return Err(format!("part {k} has no triangles"));
        }
        let vertices = mesh.vertices.len();
        if let Some(face) = mesh
            .faces
            .iter()
            .find(|f| f.iter().any(|&i| i as usize >= vertices))
        {
            return Err(format!(
                "part {k}: a face names vertex {} of {vertices}",
                face.iter().max().copied().unwrap_or(0)
            ));
        }
        if !mesh.vertices.iter().flatten().all(|v| v.is_finite()) {
            return Err(format!("part {k} has a vertex that is not finite"));
        }
    }
    sound.push(key);
    Ok(())
}

/// The existing file `filename` names, or why there is none (each place looked at with the
/// rule that proposed it).
fn locate(
    filename: &str,
    folder: &Path,
    package_paths: &[PathBuf],
) -> std::result::Result<PathBuf, String> {
    let candidates: Vec<(PathBuf, &str)> = if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inside) = rest.split_once('/').unwrap_or((rest, ""));
        // ROS: the package is a folder of that name up the URDF's path
        let ancestors = folder
            .ancestors()
            .filter(|a| a.file_name().is_some_and(|n| n == package))
            .map(|a| (a.to_path_buf(), "the package is an ancestor of the URDF"));
        // PyBullet: a folder of that name beside the URDF or beside one of its ancestors
        let beside = folder
            .ancestors()
            .map(|a| (a.join(package), "beside the URDF or an ancestor"));
        let searched = package_paths.iter().flat_map(|p| {
            let named = p.file_name().is_some_and(|n| n == package);
            [
                Some((p.join(package), "in a package path")),
                named.then(|| (p.clone(), "a package path")),
            ]
            .into_iter()
            .flatten()
        });
        let mut roots: Vec<(PathBuf, &str)> = Vec::new();
        for (root, rule) in ancestors.chain(beside).chain(searched) {
            if !roots.iter().any(|(r, _)| *r == root) {
                roots.push((root, rule));
            }
        }
        roots
            .into_iter()
            .map(|(root, rule)| (root.join(inside), rule))
            .collect()
    } else {
        let plain = filename.strip_prefix("file://").unwrap_or(filename);
        vec![(folder.join(plain), "relative to the URDF's folder")]
    };
    if let Some((found, _)) = candidates.iter().find(|(c, _)| c.is_file()) {
        return Ok(found.clone());
    }
    let looked: Vec<String> = candidates
        .iter()
        .map(|(c, rule)| format!("{} ({rule})", c.display()))
        .collect();
    let hint = if filename.starts_with("package://") && package_paths.is_empty() {
        "; name the folder that holds the package with `--package-path` or `robot.package_paths`"
    } else {
        ""
    };
    Err(format!(
        "not found (looked for {}){hint}",
        looked.join(", ")
    ))
}
