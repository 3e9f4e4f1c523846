//! [`TriangleMesh`]: a closed triangle mesh the project generates itself (link outlines for
//! robot descriptions, test geometry), written as STL, Wavefront OBJ or COLLADA.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Result, SimError};

/// Vertices (m) and outward-facing triangles (counter-clockwise seen from outside).
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub vertices: Vec<[f64; 3]>,
    /// Indices into `vertices`, three per triangle.
    pub triangles: Vec<[usize; 3]>,
}

/// A mesh file format, by the extension the URDF loader reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// ASCII STL (`.stl`).
    Stl,
    /// Wavefront OBJ (`.obj`).
    Obj,
    /// COLLADA 1.4.1 (`.dae`).
    Collada,
}

impl MeshFormat {
    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            MeshFormat::Stl => "stl",
            MeshFormat::Obj => "obj",
            MeshFormat::Collada => "dae",
        }
    }
}

impl TriangleMesh {
    /// A closed prism of `sides` faces around z, circumradius `radius`, from `-half_length` to
    /// `half_length`.
    pub fn prism(radius: f64, half_length: f64, sides: usize) -> TriangleMesh {
        Self::frustum(radius, radius, -half_length, half_length, sides)
    }

    /// A closed frustum of `sides` faces around z: circumradius `bottom_radius` at `z0` and
    /// `top_radius` at `z1` (`z0 < z1`).
    pub fn frustum(
        bottom_radius: f64,
        top_radius: f64,
        z0: f64,
        z1: f64,
        sides: usize,
    ) -> TriangleMesh {
        let sides = sides.max(3);
        let mut vertices = Vec::with_capacity(2 * sides + 2);
        for (z, radius) in [(z0, bottom_radius), (z1, top_radius)] {
            for k in 0..sides {
                let a = std::f64::consts::TAU * k as f64 / sides as f64;
                vertices.push([radius * a.cos(), radius * a.sin(), z]);
            }
        }
        vertices.push([0.0, 0.0, z0]);
        vertices.push([0.0, 0.0, z1]);
        let (bottom, top) = (2 * sides, 2 * sides + 1);
        let mut triangles = Vec::with_capacity(4 * sides);
        for k in 0..sides {
            let next = (k + 1) % sides;
            triangles.push([k, next, sides + next]);
            triangles.push([k, sides + next, sides + k]);
            triangles.push([bottom, next, k]);
            triangles.push([top, sides + k, sides + next]);
        }
        TriangleMesh {
            vertices,
            triangles,
        }
    }

    /// The file's text in `format`.
    pub fn to_text(&self, format: MeshFormat) -> String {
        match format {
            MeshFormat::Stl => self.stl(),
            MeshFormat::Obj => self.obj(),
            MeshFormat::Collada => self.collada(),
        }
    }

    /// Writes the mesh to `path` in `format` (through a temporary file, then renamed).
    pub fn write(&self, path: &Path, format: MeshFormat) -> Result<()> {
        let io = |source| SimError::Io {
            path: path.to_path_buf(),
            source,
        };
        let partial = path.with_extension(format!("{}.partial", format.extension()));
        std::fs::write(&partial, self.to_text(format)).map_err(io)?;
        std::fs::rename(&partial, path).map_err(io)
    }

    fn stl(&self) -> String {
        let mut s = String::from("solid mesh\n");
        for tri in &self.triangles {
            let [a, b, c] = tri.map(|i| self.vertices[i]);
            let (u, v) = (sub(b, a), sub(c, a));
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
                .sqrt()
                .max(f64::MIN_POSITIVE);
            let _ = writeln!(
                s,
                " facet normal {} {} {}",
                n[0] / len,
                n[1] / len,
                n[2] / len
            );
            s.push_str("  outer loop\n");
            for p in [a, b, c] {
                let _ = writeln!(s, "   vertex {} {} {}", p[0], p[1], p[2]);
            }
            s.push_str("  endloop\n endfacet\n");
        }
        s.push_str("endsolid mesh\n");
        s
    }

    fn obj(&self) -> String {
        let mut s = String::new();
        for p in &self.vertices {
            let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
        }
        for t in &self.triangles {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s
    }

    fn collada(&self) -> String {
        let positions: Vec<String> = self.vertices.iter().flatten().map(f64::to_string).collect();
        let indices: Vec<String> = self
            .triangles
            .iter()
            .flatten()
            .map(usize::to_string)
            .collect();
        format!(
            r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="mesh" name="mesh">
      <mesh>
        <source id="mesh-positions">
          <float_array id="mesh-positions-array" count="{}">{}</float_array>
          <technique_common>
            <accessor source="#mesh-positions-array" count="{}" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="mesh-vertices"><input semantic="POSITION" source="#mesh-positions"/></vertices>
        <triangles count="{}"><input semantic="VERTEX" source="#mesh-vertices" offset="0"/><p>{}</p></triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene"><node id="mesh-node"><instance_geometry url="#mesh"/></node></visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"##,
            positions.len(),
            positions.join(" "),
            self.vertices.len(),
            self.triangles.len(),
            indices.join(" ")
        )
    }
}

/// Rewrites every `<capsule radius length/>` of a URDF's text as a mesh of a 12-sided prism that
/// encloses it, written to `dir` in turn as STL, OBJ and COLLADA (`capsule_<k>.<ext>`) and
/// referenced in the text as `reference(file name)`: a description with mesh geometry made from
/// one with primitives. Returns the new text and the files written.
pub fn capsules_to_meshes(
    urdf: &str,
    dir: &Path,
    reference: impl Fn(&str) -> String,
) -> Result<(String, Vec<std::path::PathBuf>)> {
    const SIDES: usize = 12;
    let formats = [MeshFormat::Stl, MeshFormat::Obj, MeshFormat::Collada];
    let bad = |message: String| SimError::Invalid(format!("capsule to mesh: {message}"));
    std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut text = urdf.to_string();
    let mut written = Vec::new();
    while let Some(start) = text.find("<capsule ") {
        let end = text[start..]
            .find("/>")
            .map(|e| start + e + 2)
            .ok_or_else(|| bad(format!("an unclosed <capsule> at byte {start}")))?;
        let tag = &text[start..end];
        let attribute = |name: &str| -> Result<f64> {
            let key = format!("{name}=\"");
            let at = tag
                .find(&key)
                .map(|i| i + key.len())
                .ok_or_else(|| bad(format!("`{tag}` has no {name}")))?;
            tag[at..]
                .split('"')
                .next()
                .and_then(|v| v.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| bad(format!("`{tag}`: {name} is not a length")))
        };
        let (radius, length) = (attribute("radius")?, attribute("length")?);
        let format = formats[written.len() % formats.len()];
        let file = format!("capsule_{}.{}", written.len(), format.extension());
        // circumscribed, so that the prism encloses the capsule
        let circumradius = radius / (std::f64::consts::PI / SIDES as f64).cos();
        let path = dir.join(&file);
        TriangleMesh::prism(circumradius, 0.5 * length + radius, SIDES).write(&path, format)?;
        written.push(path);
        text.replace_range(
            start..end,
            &format!("<mesh filename=\"{}\"/>", reference(&file)),
        );
    }
    Ok((text, written))
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capsules_become_prism_files_and_bad_capsules_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let urdf = r#"<link name="a"><collision><geometry><capsule radius="0.05" length="0.2"/></geometry></collision></link>"#;
        let (text, files) = capsules_to_meshes(urdf, dir.path(), |f| format!("m/{f}")).unwrap();
        assert_eq!(files.len(), 1);
        assert!(
            text.contains(r#"<mesh filename="m/capsule_0.stl"/>"#),
            "{text}"
        );
        assert!(
            std::fs::read_to_string(&files[0])
                .unwrap()
                .starts_with("solid")
        );
        for bad in [
            r#"<capsule radius="0.05"/>"#,
            r#"<capsule radius="x" length="1"/>"#,
            "<capsule ",
        ] {
            let error = capsules_to_meshes(bad, dir.path(), |f| f.to_string())
                .unwrap_err()
                .to_string();
            assert!(error.contains("capsule"), "{error}");
        }
    }

    #[test]
    fn a_prism_is_closed_and_outward() {
        let m = TriangleMesh::prism(0.1, 0.2, 8);
        // closed: every edge is shared by exactly two triangles, once in each direction
        let mut edges = std::collections::HashMap::new();
        for t in &m.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((a, b)).or_insert(0) += 1;
            }
        }
        assert!(
            edges
                .iter()
                .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1))
        );
        // outward: the signed volume is positive and equals the prism's
        let volume: f64 = m
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.vertices[i]);
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum();
        let area = 0.5 * 8.0 * 0.1 * 0.1 * (std::f64::consts::TAU / 8.0).sin();
        assert!((volume - area * 0.4).abs() < 1e-12, "{volume}");
    }
}
