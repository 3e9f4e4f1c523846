//! What a robot looks like: the URDF's `<visual>` elements, their meshes read into triangles,
//! for drawing. Physics never reads them — a description's visual meshes (often detailed COLLADA
//! or OBJ files) may differ from its collision geometry, and recordings draw the former.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{Isometry3, Vector3};
use rapier3d_meshloader::mesh_loader;
use rapier3d_urdf::urdf_rs;

use crate::arm::pose_from_urdf;
use crate::description::MESH_EXTENSIONS;
use crate::error::{Result, SimError};

/// One `<visual>` element of a link.
#[derive(Clone, Debug)]
pub struct Visual {
    /// Its pose in the link frame (the URDF `<origin>`).
    pub origin: Isometry3<f64>,
    /// Its shape, in its own frame.
    pub geometry: VisualGeometry,
    /// Its colour (linear RGBA in 0..=1): the URDF material's (inline, or a robot-level
    /// `<material>` named by it), else the mesh file's own, else none.
    pub rgba: Option<[f32; 4]>,
}

/// The shape of a [`Visual`] (m), centred on its frame as URDF defines them.
#[derive(Clone, Debug)]
pub enum VisualGeometry {
    /// A box with these half extents.
    Box {
        /// Half extents along x, y, z.
        half_extents: Vector3<f64>,
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Length along z.
        length: f64,
    },
    /// A capsule along z: a cylinder of `length` with hemispherical caps.
    Capsule {
        /// Radius.
        radius: f64,
        /// Length of the cylindrical part along z.
        length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// A triangle mesh (scaled as the URDF asks).
    Mesh(VisualMesh),
}

/// A triangle mesh for drawing, with a unit normal per vertex.
#[derive(Clone, Debug, Default)]
pub struct VisualMesh {
    /// Vertex positions (m).
    pub vertices: Vec<[f32; 3]>,
    /// Unit vertex normals, one per vertex.
    pub normals: Vec<[f32; 3]>,
    /// Indices into `vertices`, three per triangle.
    pub triangles: Vec<[u32; 3]>,
}

/// The visuals of each link of `robot` (read from `urdf`, its mesh filenames resolved by
/// [`crate::description::resolve_meshes`]), by link name; links without visuals are absent.
/// A mesh in a format the loader does not read (anything but STL, OBJ and COLLADA) is left
/// out; one that cannot be read or holds no valid triangle is an error naming the link and
/// file.
pub fn link_visuals(robot: &urdf_rs::Robot, urdf: &Path) -> Result<BTreeMap<String, Vec<Visual>>> {
    let mut visuals = BTreeMap::new();
    for link in &robot.links {
        let mut parts = Vec::with_capacity(link.visual.len());
        for visual in &link.visual {
            let error = |message: String| SimError::Urdf {
                path: urdf.to_path_buf(),
                message: format!("link `{}`: visual: {message}", link.name),
            };
            let origin = pose_from_urdf(&visual.origin)
                .ok_or_else(|| error("its <origin> is not finite".into()))?;
            let Some((geometry, file_rgba)) = geometry_of(&visual.geometry).map_err(error)? else {
                continue;
            };
            let rgba = visual
                .material
                .as_ref()
                .and_then(|m| material_rgba(m, &robot.materials))
                .or(file_rgba);
            parts.push(Visual {
                origin,
                geometry,
                rgba,
            });
        }
        if !parts.is_empty() {
            visuals.insert(link.name.clone(), parts);
        }
    }
    Ok(visuals)
}

/// The colour of `material`: its own `<color>`, or that of the robot-level material it names.
fn material_rgba(material: &urdf_rs::Material, named: &[urdf_rs::Material]) -> Option<[f32; 4]> {
    let color = material.color.as_ref().or_else(|| {
        named
            .iter()
            .find(|m| m.name == material.name)
            .and_then(|m| m.color.as_ref())
    })?;
    let rgba = color.rgba.0.map(|c| c.clamp(0.0, 1.0) as f32);
    rgba.iter().all(|c| c.is_finite()).then_some(rgba)
}

/// A shape to draw and the colour its file declares.
type Drawn = (VisualGeometry, Option<[f32; 4]>);

/// A URDF geometry as a [`VisualGeometry`], with the colour its mesh file declares; `None`
/// for a mesh in a format the loader does not read.
fn geometry_of(geometry: &urdf_rs::Geometry) -> std::result::Result<Option<Drawn>, String> {
    let positive = |what: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(format!("{what} {v} must be positive"))
        }
    };
    Ok(Some(match geometry {
        urdf_rs::Geometry::Box { size } => {
            let [x, y, z] = size.0;
            let half = Vector3::new(
                positive("box size", x)?,
                positive("box size", y)?,
                positive("box size", z)?,
            ) / 2.0;
            (VisualGeometry::Box { half_extents: half }, None)
        }
        urdf_rs::Geometry::Cylinder { radius, length } => (
            VisualGeometry::Cylinder {
                radius: positive("cylinder radius", *radius)?,
                length: positive("cylinder length", *length)?,
            },
            None,
        ),
        urdf_rs::Geometry::Capsule { radius, length } => (
            VisualGeometry::Capsule {
                radius: positive("capsule radius", *radius)?,
                length: if length.is_finite() && *length >= 0.0 {
                    *length
                } else {
                    return Err(format!("capsule length {length} must be non-negative"));
                },
            },
            None,
        ),
        urdf_rs::Geometry::Sphere { radius } => (
            VisualGeometry::Sphere {
                radius: positive("sphere radius", *radius)?,
            },
            None,
        ),
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let extension = Path::new(filename)
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase)
                .unwrap_or_default();
            if !MESH_EXTENSIONS.contains(&extension.as_str()) {
                return Ok(None);
            }
            let scale = scale.as_ref().map_or([1.0; 3], |s| s.0);
            if !scale.iter().all(|s| s.is_finite() && *s != 0.0) {
                return Err(format!(
                    "mesh `{filename}`: scale {scale:?} must be finite and non-zero"
                ));
            }
            let (mesh, rgba) = read_mesh(Path::new(filename), scale)
                .map_err(|message| format!("mesh `{filename}`: {message}"))?;
            (VisualGeometry::Mesh(mesh), rgba)
        }
    }))
}

/// Reads the mesh file at `path` (STL, OBJ or COLLADA; every mesh of the file merged), scaled
/// by `scale`, with the diffuse colour of its first material.
fn read_mesh(
    path: &Path,
    scale: [f64; 3],
) -> std::result::Result<(VisualMesh, Option<[f32; 4]>), String> {
    let scene = mesh_loader::Loader::default()
        .load(path)
        .map_err(|e| format!("cannot read it: {e}"))?;
    let rgba = scene
        .materials
        .iter()
        .find_map(|m| m.color.diffuse)
        .filter(|c| c.iter().all(|v| v.is_finite()))
        .map(|c| c.map(|v| v.clamp(0.0, 1.0)));
    let scale = scale.map(|s| s as f32);
    let mut mesh = VisualMesh::default();
    for part in &scene.meshes {
        let offset = mesh.vertices.len() as u32;
        let count = part.vertices.len() as u32;
        mesh.vertices.extend(
            part.vertices
                .iter()
                .map(|v| [v[0] * scale[0], v[1] * scale[1], v[2] * scale[2]]),
        );
        mesh.triangles.extend(
            part.faces
                .iter()
                .filter(|f| f.iter().all(|&i| i < count))
                .map(|f| f.map(|i| i + offset)),
        );
    }
    if mesh.vertices.iter().flatten().any(|v| !v.is_finite()) {
        return Err("a vertex is not finite".into());
    }
    if mesh.triangles.is_empty() {
        return Err("it holds no triangle".into());
    }
    // a negative scale mirrors the mesh: turn the triangles to keep them facing outward
    if scale.iter().filter(|s| **s < 0.0).count() % 2 == 1 {
        for t in &mut mesh.triangles {
            t.swap(1, 2);
        }
    }
    mesh.normals = vertex_normals(&mesh.vertices, &mesh.triangles);
    Ok((mesh, rgba))
}

/// Area-weighted unit normals at each vertex (+z where a vertex touches no triangle of area).
pub fn vertex_normals(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut sums = vec![Vector3::<f32>::zeros(); vertices.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| Vector3::from(vertices[i as usize]));
        // the cross product's length is twice the area: larger faces weigh more
        let n = (b - a).cross(&(c - a));
        for i in t {
            sums[*i as usize] += n;
        }
    }
    sums.into_iter()
        .map(|n| {
            n.try_normalize(f32::EPSILON)
                .map_or([0.0, 0.0, 1.0], |u| [u.x, u.y, u.z])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_of_a_tetrahedron_point_away_from_its_centre() {
        let vertices = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        // counter-clockwise seen from outside
        let triangles = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let normals = vertex_normals(&vertices, &triangles);
        let centre = Vector3::new(0.25f32, 0.25, 0.25);
        for (v, n) in vertices.iter().zip(&normals) {
            let outward = Vector3::from(*v) - centre;
            let n = Vector3::from(*n);
            assert!((n.norm() - 1.0).abs() < 1e-6);
            assert!(n.dot(&outward) > 0.0, "{n:?} at {v:?}");
        }
    }
}
