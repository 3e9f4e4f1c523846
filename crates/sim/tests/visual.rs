//! What the recordings draw: each link's URDF visuals, placed in the link frame rapier moves.

use std::path::PathBuf;

use nalgebra::{Isometry3, Point3, Translation3};
use sim::robot::{Home, Rig, RobotSpec, ToolShape, ToolSpec};
use sim::tool::peg_down;
use sim::visual::VisualGeometry;
use sim::world::PhysicsSettings;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The iiwa's visual meshes are its collision meshes: placed by the link poses rapier holds,
/// each link's visual vertices span the same box as its colliders (convex hulls of the same
/// mesh), so the drawing stands where the physics does.
#[test]
fn iiwa_visuals_stand_where_its_colliders_are() {
    let mut robot = RobotSpec {
        urdf: workspace().join("assets/robots/iiwa14/iiwa14.urdf"),
        end_effector: sim::iiwa14::END_EFFECTOR.into(),
        home: Home::Ik,
        ..RobotSpec::default()
    };
    let mut tool = ToolSpec {
        shape: ToolShape::Square,
        width: 0.02,
        length: 0.12,
        mass: 0.3,
        offset: [0.0; 3],
        rpy: [0.0; 3],
    };
    let target = Isometry3::from_parts(Translation3::new(0.45, 0.1, 0.3), peg_down());
    robot.resolve_home(Some(&mut tool), &[target]).unwrap();
    let rig = Rig::new(&robot, Some(&tool), &PhysicsSettings::default()).unwrap();
    let world = &rig.world;
    let visuals = world.link_visuals().unwrap();
    assert_eq!(visuals.len(), 8, "{:?}", visuals.keys());
    for (link, parts) in &visuals {
        let pose = world.link_pose(link).unwrap();
        let (mut lo, mut hi) = (Point3::from([f64::MAX; 3]), Point3::from([f64::MIN; 3]));
        for part in parts {
            let VisualGeometry::Mesh(mesh) = &part.geometry else {
                panic!("{link}: the iiwa's visuals are meshes");
            };
            assert_eq!(mesh.normals.len(), mesh.vertices.len());
            for v in &mesh.vertices {
                let w = pose * part.origin * Point3::new(v[0] as f64, v[1] as f64, v[2] as f64);
                lo = lo.inf(&w);
                hi = hi.sup(&w);
            }
        }
        let (mut clo, mut chi) = (Point3::from([f64::MAX; 3]), Point3::from([f64::MIN; 3]));
        let body = world.physics.bodies.get(world.arm.bodies[link]).unwrap();
        for handle in &world.arm.colliders[link] {
            if world.arm.tool.contains(handle) {
                continue;
            }
            let collider = world.physics.colliders.get(*handle).unwrap();
            let local = collider.position_wrt_parent().copied().unwrap_or_default();
            let aabb = collider.shape().compute_aabb(&(*body.position() * local));
            clo = clo.inf(&Point3::new(
                aabb.mins.x as f64,
                aabb.mins.y as f64,
                aabb.mins.z as f64,
            ));
            chi = chi.sup(&Point3::new(
                aabb.maxs.x as f64,
                aabb.maxs.y as f64,
                aabb.maxs.z as f64,
            ));
        }
        let gap = (lo - clo).abs().max().max((hi - chi).abs().max());
        assert!(
            gap < 1e-3,
            "{link}: visual box {lo}..{hi}, colliders {clo}..{chi}"
        );
    }
}

/// The repository's arm: capsule and box visuals, one set per link that has collision shapes.
#[test]
fn panda7_visuals_are_its_primitives() {
    let rig = Rig::new(
        &RobotSpec::panda7(&workspace().join("assets/robots/panda7/panda7.urdf")),
        None,
        &PhysicsSettings::default(),
    )
    .unwrap();
    let visuals = rig.world.link_visuals().unwrap();
    for (link, colliders) in &rig.world.arm.colliders {
        assert_eq!(
            visuals.contains_key(link),
            !colliders.is_empty(),
            "{link}: visuals and collision shapes go together in panda7.urdf"
        );
    }
    assert!(
        visuals
            .values()
            .flatten()
            .any(|v| matches!(v.geometry, VisualGeometry::Capsule { .. }))
    );
    assert!(
        visuals["peg"]
            .iter()
            .any(|v| matches!(v.geometry, VisualGeometry::Box { .. }))
    );
}

/// Colours come from the visual's material, inline or named at the robot's level; primitives
/// keep their URDF sizes and origins; a mesh scale is applied; a visual mesh that cannot be
/// read names its link and file.
#[test]
fn materials_primitives_scales_and_bad_meshes() {
    let dir = tempfile::tempdir().unwrap();
    sim::mesh::TriangleMesh::prism(0.05, 0.1, 8)
        .write(&dir.path().join("body.obj"), sim::mesh::MeshFormat::Obj)
        .unwrap();
    let urdf = dir.path().join("robot.urdf");
    let write = |extra: &str| {
        std::fs::write(
            &urdf,
            format!(
                "<robot name=\"r\"><material name=\"blue\"><color rgba=\"0 0 1 1\"/></material>\
                 <link name=\"a\">\
                 <visual><origin xyz=\"0 0 0.2\"/><geometry><sphere radius=\"0.03\"/></geometry>\
                 <material name=\"blue\"/></visual>\
                 <visual><geometry><mesh filename=\"body.obj\" scale=\"2 2 1\"/></geometry>\
                 <material name=\"red\"><color rgba=\"1 0 0 0.5\"/></material></visual>\
                 <visual><geometry><cylinder radius=\"0.02\" length=\"0.3\"/></geometry></visual>\
                 </link>{extra}</robot>"
            ),
        )
        .unwrap();
    };
    write("");
    let robot = sim::description::read_robot(&urdf, &[]).unwrap();
    let visuals = sim::visual::link_visuals(&robot, &urdf).unwrap();
    let parts = &visuals["a"];
    assert_eq!(parts.len(), 3);
    assert!(matches!(parts[0].geometry, VisualGeometry::Sphere { radius } if radius == 0.03));
    assert_eq!(parts[0].origin.translation.vector.z, 0.2);
    assert_eq!(parts[0].rgba, Some([0.0, 0.0, 1.0, 1.0]));
    assert_eq!(parts[1].rgba, Some([1.0, 0.0, 0.0, 0.5]));
    let VisualGeometry::Mesh(mesh) = &parts[1].geometry else {
        panic!("a mesh");
    };
    let widest = mesh.vertices.iter().map(|v| v[0].abs()).fold(0.0, f32::max);
    let tallest = mesh.vertices.iter().map(|v| v[2].abs()).fold(0.0, f32::max);
    assert!(
        (widest - 0.1).abs() < 1e-5 && (tallest - 0.1).abs() < 1e-5,
        "{widest} {tallest}"
    );
    assert!(matches!(parts[2].geometry, VisualGeometry::Cylinder { length, .. } if length == 0.3));
    assert_eq!(parts[2].rgba, None);

    std::fs::write(dir.path().join("broken.stl"), "solid nothing here\nfacet").unwrap();
    write(
        "<link name=\"b\"><visual><geometry><mesh filename=\"broken.stl\"/></geometry></visual>\
         </link><joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>",
    );
    let robot = sim::description::read_robot(&urdf, &[]).unwrap();
    let err = sim::visual::link_visuals(&robot, &urdf)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("robot.urdf") && err.contains("link `b`") && err.contains("broken.stl"),
        "{err}"
    );
}
