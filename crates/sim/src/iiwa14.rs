//! A KUKA LBR iiwa 14 R820 description the project writes itself: joint offsets, limits,
//! speeds and torques from KUKA's published data sheet, link masses and centres of mass from
//! published identified values, inertia tensors as solid cylinders, and each link's geometry a
//! 16-sided frustum from its joint to the next, written as STL and referenced through
//! `package://iiwa14/meshes/`. No tool: scenarios attach one with a `[tool]` table.
//!
//! `cargo xtask robot iiwa14` writes it to `assets/robots/iiwa14/` (a test holds the committed
//! files to this generator).

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Result, SimError};
use crate::mesh::{MeshFormat, TriangleMesh};

/// One moving link: the joint that carries it and its body.
struct Link {
    /// Height of the joint above the previous one in the zero posture (m; every axis lies on
    /// the arm's vertical line there).
    joint_height: f64,
    /// Joint axis in the link's frame.
    axis: [f64; 3],
    /// Position limit (±, degrees).
    limit_degrees: f64,
    /// Speed limit (degrees/s).
    speed_degrees: f64,
    /// Torque limit (N·m).
    effort: f64,
    /// Mass (kg).
    mass: f64,
    /// Centre of mass in the link's frame (m).
    com: [f64; 3],
    /// Frustum radii at the joint and at the next joint (m).
    radii: [f64; 2],
    /// Length of the link's body along its z (m): the distance to the next joint.
    length: f64,
}

/// The seven links, base to flange: joint height, axis, ± limit °, speed °/s, torque N·m,
/// mass kg, centre of mass, frustum radii, body length.
#[rustfmt::skip]
const LINKS: [Link; 7] = [
    link(0.1575, [0., 0., 1.], 170.0, 85.0, 320.0, 6.404, [0.0, -0.014, 0.097], [0.075, 0.07], 0.2025),
    link(0.2025, [0., 1., 0.], 120.0, 85.0, 320.0, 7.89, [0.0, 0.003, 0.064], [0.075, 0.07], 0.2045),
    link(0.2045, [0., 0., 1.], 170.0, 100.0, 176.0, 2.54, [0.0, 0.019, 0.126], [0.07, 0.065], 0.2155),
    link(0.2155, [0., -1., 0.], 120.0, 75.0, 176.0, 4.82, [0.0, -0.009, 0.086], [0.07, 0.065], 0.1845),
    link(0.1845, [0., 0., 1.], 170.0, 130.0, 110.0, 1.76, [0.0, -0.013, 0.094], [0.065, 0.06], 0.2155),
    link(0.2155, [0., 1., 0.], 120.0, 135.0, 40.0, 2.5, [0.0, -0.002, 0.016], [0.06, 0.055], 0.081),
    link(0.081, [0., 0., 1.], 175.0, 135.0, 40.0, 0.42, [0.0, 0.0, 0.0096], [0.045, 0.045], 0.045),
];

#[allow(clippy::too_many_arguments)]
const fn link(
    joint_height: f64,
    axis: [f64; 3],
    limit_degrees: f64,
    speed_degrees: f64,
    effort: f64,
    mass: f64,
    com: [f64; 3],
    radii: [f64; 2],
    length: f64,
) -> Link {
    Link {
        joint_height,
        axis,
        limit_degrees,
        speed_degrees,
        effort,
        mass,
        com,
        radii,
        length,
    }
}

/// Sides of every link's frustum.
const SIDES: usize = 16;
/// The base: radii (m) at the floor and at the first joint, its mass (kg).
const BASE: ([f64; 2], f64) = ([0.11, 0.09], 5.0);
/// The link the tool mounts on: the flange face, on link 7's axis.
pub const END_EFFECTOR: &str = "iiwa_link_ee";

/// The meshes of the description: file name and mesh, base first.
pub fn meshes() -> Vec<(String, TriangleMesh)> {
    let base = TriangleMesh::frustum(BASE.0[0], BASE.0[1], 0.0, LINKS[0].joint_height, SIDES);
    std::iter::once(("link_0.stl".to_string(), base))
        .chain(LINKS.iter().enumerate().map(|(k, l)| {
            let mesh = TriangleMesh::frustum(l.radii[0], l.radii[1], 0.0, l.length, SIDES);
            (format!("link_{}.stl", k + 1), mesh)
        }))
        .collect()
}

/// The URDF's text.
pub fn urdf_text() -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n\
         <!-- iiwa14: a KUKA LBR iiwa 14 R820, written for autolfd by `cargo xtask robot iiwa14`.\n     \
         Joint offsets, limits, speeds and torques: KUKA's data sheet; masses and centres of\n     \
         mass: published identified values; inertia tensors: solid cylinders; geometry:\n     \
         generated frustums (meshes/), coloured link by link to tell them apart. No tool:\n     \
         scenarios attach one with [tool]. -->\n\
         <robot name=\"iiwa14\">\n  \
         <material name=\"base_grey\"><color rgba=\"0.35 0.35 0.38 1\"/></material>\n  \
         <material name=\"link_grey\"><color rgba=\"0.85 0.86 0.88 1\"/></material>\n  \
         <material name=\"link_orange\"><color rgba=\"1 0.45 0.05 1\"/></material>\n",
    );
    let base_inertia = cylinder_inertia(BASE.1, BASE.0[0], LINKS[0].joint_height);
    write_link(
        &mut s,
        "iiwa_link_0",
        BASE.1,
        [0.0, 0.0, 0.07],
        base_inertia,
        "link_0.stl",
        "base_grey",
    );
    for (k, l) in LINKS.iter().enumerate() {
        let name = format!("iiwa_link_{}", k + 1);
        let inertia = cylinder_inertia(l.mass, l.radii[0], l.length);
        write_link(
            &mut s,
            &name,
            l.mass,
            l.com,
            inertia,
            &format!("link_{}.stl", k + 1),
            if k % 2 == 0 {
                "link_orange"
            } else {
                "link_grey"
            },
        );
        let _ = write!(
            s,
            "  <joint name=\"iiwa_joint_{j}\" type=\"revolute\">\n    <parent link=\"iiwa_link_{k}\"/>\n    \
             <child link=\"{name}\"/>\n    <origin xyz=\"0 0 {h}\" rpy=\"0 0 0\"/>\n    \
             <axis xyz=\"{ax} {ay} {az}\"/>\n    <limit lower=\"{lo}\" upper=\"{hi}\" \
             velocity=\"{v}\" effort=\"{e}\"/>\n  </joint>\n",
            j = k + 1,
            h = l.joint_height,
            ax = l.axis[0],
            ay = l.axis[1],
            az = l.axis[2],
            lo = -l.limit_degrees.to_radians(),
            hi = l.limit_degrees.to_radians(),
            v = l.speed_degrees.to_radians(),
            e = l.effort,
        );
    }
    let flange = LINKS[6].length;
    let _ = write!(
        s,
        "  <link name=\"{END_EFFECTOR}\"/>\n  <joint name=\"iiwa_joint_ee\" type=\"fixed\">\n    \
         <parent link=\"iiwa_link_7\"/>\n    <child link=\"{END_EFFECTOR}\"/>\n    \
         <origin xyz=\"0 0 {flange}\" rpy=\"0 0 0\"/>\n  </joint>\n</robot>\n"
    );
    s
}

/// Writes the URDF (`iiwa14.urdf`) and `meshes/` into `dir`, each file through a temporary one.
pub fn write(dir: &Path) -> Result<()> {
    let meshes_dir = dir.join("meshes");
    std::fs::create_dir_all(&meshes_dir).map_err(|source| SimError::Io {
        path: meshes_dir.clone(),
        source,
    })?;
    for (name, mesh) in meshes() {
        mesh.write(&meshes_dir.join(name), MeshFormat::Stl)?;
    }
    let urdf = dir.join("iiwa14.urdf");
    let partial = dir.join("iiwa14.urdf.partial");
    let io = |source| SimError::Io {
        path: urdf.clone(),
        source,
    };
    std::fs::write(&partial, urdf_text()).map_err(io)?;
    std::fs::rename(&partial, &urdf).map_err(io)
}

/// `[ixx, iyy, izz]` of a solid cylinder along z about its centre of mass.
fn cylinder_inertia(mass: f64, radius: f64, length: f64) -> [f64; 3] {
    let side = mass * (3.0 * radius * radius + length * length) / 12.0;
    [side, side, 0.5 * mass * radius * radius]
}

fn write_link(
    s: &mut String,
    name: &str,
    mass: f64,
    com: [f64; 3],
    inertia: [f64; 3],
    mesh: &str,
    material: &str,
) {
    let geometry = format!(
        "<origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n      <geometry><mesh \
         filename=\"package://iiwa14/meshes/{mesh}\"/></geometry>"
    );
    let _ = write!(
        s,
        "  <link name=\"{name}\">\n    <inertial>\n      <origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/>\n      \
         <mass value=\"{mass}\"/>\n      <inertia ixx=\"{:.6}\" ixy=\"0\" ixz=\"0\" iyy=\"{:.6}\" \
         iyz=\"0\" izz=\"{:.6}\"/>\n    </inertial>\n    <visual>\n      {geometry}\n      <material name=\"{material}\"/>\n    </visual>\n    \
         <collision>\n      {geometry}\n    </collision>\n  </link>\n",
        com[0], com[1], com[2], inertia[0], inertia[1], inertia[2],
    );
}
