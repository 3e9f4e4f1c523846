//! Robot descriptions with mesh geometry: STL, OBJ and COLLADA meshes found through
//! `package://`, relative paths and package paths, turned into convex colliders, and a missing or
//! unreadable mesh named with its link.

use std::path::{Path, PathBuf};

use nalgebra::{DVector, Isometry3};
use sim::ScenarioFile as _;
use sim::arm::ArmModel;
use sim::description::read_robot;
use sim::mesh::capsules_to_meshes;
use sim::peg::{HoleBlock, PegClass, PegScene, PegTask};
use sim::rapier3d::prelude::ShapeType;
use sim::world::{ArmSpec, MeshCollision, PhysicsSettings, World};

fn panda7() -> String {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots/panda7/panda7.urdf");
    std::fs::read_to_string(path).unwrap()
}

/// The repository's arm with every capsule (collision and visual) replaced by an enclosing
/// prism mesh, in turn STL, OBJ and DAE, under `root/panda_meshes/meshes/`, named
/// `reference(file)`; the URDF goes to `urdf`.
fn meshed_panda(root: &Path, urdf: &Path, reference: impl Fn(&str) -> String) -> Vec<PathBuf> {
    let (text, written) =
        capsules_to_meshes(&panda7(), &root.join("panda_meshes/meshes"), reference).unwrap();
    assert!(
        written.len() >= 6,
        "the URDF has {} capsules",
        written.len()
    );
    std::fs::create_dir_all(urdf.parent().unwrap()).unwrap();
    std::fs::write(urdf, text).unwrap();
    written
}

fn spec(package_paths: Vec<PathBuf>, mesh_collision: MeshCollision) -> ArmSpec {
    ArmSpec {
        package_paths,
        mesh_collision,
        ..ArmSpec::panda7()
    }
}

fn world(urdf: &Path, spec: &ArmSpec) -> sim::Result<World> {
    let model = ArmModel::from_urdf_file(urdf, "link0", "peg_tip", Isometry3::identity())?;
    let home = DVector::from_row_slice(&spec.home);
    World::with_arm(urdf, model, spec, &PhysicsSettings::default(), &home)
}

fn shape_types(world: &World, link: &str) -> Vec<ShapeType> {
    world.arm.colliders[link]
        .iter()
        .map(|h| world.physics.colliders[*h].shape().shape_type())
        .collect()
}

#[test]
fn meshes_of_three_formats_load_through_package_urls_and_the_peg_still_inserts() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("panda_meshes/urdf/panda7.urdf");
    meshed_panda(dir.path(), &urdf, |f| {
        format!("package://panda_meshes/meshes/{f}")
    });
    // the package is an ancestor of the URDF: no package path needed
    let robot = read_robot(&urdf, &[]).unwrap();
    let meshes = robot
        .links
        .iter()
        .flat_map(|l| &l.collision)
        .filter(|c| matches!(c.geometry, rapier3d_urdf::urdf_rs::Geometry::Mesh { .. }))
        .count();
    assert!(meshes >= 3);
    let hull = world(&urdf, &spec(Vec::new(), MeshCollision::ConvexHull)).unwrap();
    for link in ["link1", "link2", "link3"] {
        assert_eq!(
            shape_types(&hull, link),
            [ShapeType::ConvexPolyhedron],
            "{link}"
        );
    }
    // the peg itself is primitive geometry and stays a cuboid pair
    assert!(
        shape_types(&hull, "peg")
            .iter()
            .all(|s| *s == ShapeType::Cuboid)
    );

    // a vertical descent into the hole, as in tests/peg.rs, on the meshed arm
    let task = PegTask::new(&urdf, HoleBlock::default());
    let target = task.hole.axis_point(0.03).coords;
    let above = target + nalgebra::Vector3::new(0.0, 0.0, 0.15);
    let path =
        lfd_core::Trajectory::min_jerk_line(above.as_slice(), target.as_slice(), 2.0, 201).unwrap();
    let outcome = PegScene::new(&task).unwrap().run(&path, |_| {}).unwrap();
    assert_eq!(outcome.class, PegClass::Success, "{outcome:?}");
}

#[test]
fn package_paths_relative_paths_and_convex_decomposition() {
    let dir = tempfile::tempdir().unwrap();
    // the URDF outside the package, which is neither its ancestor nor beside one: found only
    // through a package path
    let urdf = dir.path().join("elsewhere/panda7.urdf");
    let packages_dir = dir.path().join("packages");
    meshed_panda(&packages_dir, &urdf, |f| {
        format!("package://panda_meshes/meshes/{f}")
    });
    let error = world(&urdf, &spec(Vec::new(), MeshCollision::ConvexHull))
        .err()
        .unwrap()
        .to_string();
    assert!(
        error.contains("panda7.urdf")
            && error.contains("link `link0`")
            && error.contains("beside the URDF or an ancestor")
            && error.contains("--package-path"),
        "{error}"
    );
    let packages = vec![packages_dir.clone()];
    world(&urdf, &spec(packages.clone(), MeshCollision::ConvexHull)).unwrap();
    // a package path may also be the package folder itself
    let itself = vec![packages_dir.join("panda_meshes")];
    world(&urdf, &spec(itself, MeshCollision::ConvexHull)).unwrap();
    let parts = world(&urdf, &spec(packages, MeshCollision::ConvexDecomposition)).unwrap();
    // V-HACD gives a compound of convex parts (one part for a prism that is convex already)
    for handle in &parts.arm.colliders["link2"] {
        let shape = parts.physics.colliders[*handle].shape();
        let compound = shape.as_compound().expect("a compound");
        assert!(
            compound
                .shapes()
                .iter()
                .all(|(_, part)| part.shape_type() == ShapeType::ConvexPolyhedron)
        );
    }

    // relative to the URDF's folder
    let relative = dir.path().join("panda_meshes/relative.urdf");
    meshed_panda(dir.path(), &relative, |f| format!("meshes/{f}"));
    world(&relative, &spec(Vec::new(), MeshCollision::ConvexHull)).unwrap();
}

#[test]
fn a_missing_or_unreadable_mesh_names_its_link_and_file() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("panda_meshes/urdf/panda7.urdf");
    let written = meshed_panda(dir.path(), &urdf, |f| {
        format!("package://panda_meshes/meshes/{f}")
    });
    std::fs::remove_file(&written[2]).unwrap();
    let error = read_robot(&urdf, &[]).unwrap_err().to_string();
    assert!(
        error.contains("panda7.urdf")
            && error.contains("link `link1`")
            && error.contains("capsule_2.dae")
            && error.contains("not found"),
        "{error}"
    );

    // link1's collision mesh in a format the loader does not read: refused; as its visual
    // mesh, it is found and only left out of the drawings
    let ply = dir.path().join("panda_meshes/urdf/ply.urdf");
    let text = std::fs::read_to_string(&urdf).unwrap();
    for name in ["capsule_2.ply", "capsule_3.ply"] {
        std::fs::write(dir.path().join("panda_meshes/meshes").join(name), "ply\n").unwrap();
    }
    std::fs::write(&ply, text.replace("capsule_3.stl", "capsule_3.ply")).unwrap();
    let error = read_robot(&ply, &[]).unwrap_err().to_string();
    assert!(
        error.contains("link `link1`")
            && error.contains("collision mesh")
            && error.contains("unsupported mesh format `.ply`"),
        "{error}"
    );
    std::fs::write(&ply, text.replace("capsule_2.dae", "capsule_2.ply")).unwrap();
    let robot = read_robot(&ply, &[]).unwrap();
    let visuals = sim::visual::link_visuals(&robot, &ply).unwrap();
    assert!(
        !visuals.contains_key("link1"),
        "the PLY visual is not drawn"
    );
    assert!(visuals.contains_key("link2"));
}

/// A xacro file is refused with the command that expands it, not parsed half-way.
#[test]
fn a_xacro_file_is_refused_with_how_to_expand_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("arm.urdf.xacro");
    std::fs::write(
        &path,
        "<?xml version=\"1.0\"?>\n<robot name=\"arm\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\
         <xacro:property name=\"l\" value=\"0.3\"/><link name=\"base\"/></robot>\n",
    )
    .unwrap();
    let error = read_robot(&path, &[]).unwrap_err().to_string();
    assert!(
        error.contains("arm.urdf.xacro") && error.contains("xacro FILE > robot.urdf"),
        "{error}"
    );
}

/// What xacro writes keeps the namespace on `<robot>`; PyBullet-style `package://meshes/…`
/// names a folder beside the URDF. Such a description loads with no flag and runs the peg.
#[test]
fn a_description_as_xacro_and_pybullet_ship_it_loads_and_inserts() {
    let dir = tempfile::tempdir().unwrap();
    sim::iiwa14::write(dir.path()).unwrap();
    let generated = dir.path().join("iiwa14.urdf");
    let text = std::fs::read_to_string(&generated)
        .unwrap()
        .replace(
            "<robot name=\"iiwa14\">",
            "<robot name=\"iiwa14\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">",
        )
        .replace("package://iiwa14/meshes/", "package://meshes/");
    assert!(text.contains("xmlns:xacro") && text.contains("package://meshes/"));
    // the description in a folder of its own, its meshes beside it
    let shipped = dir.path().join("arm_description");
    std::fs::create_dir_all(&shipped).unwrap();
    std::fs::rename(dir.path().join("meshes"), shipped.join("meshes")).unwrap();
    std::fs::write(shipped.join("arm.urdf"), &text).unwrap();
    std::fs::remove_file(&generated).unwrap();
    let scenario_text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/peg-iiwa.toml"),
    )
    .unwrap()
    .replace(
        "urdf = \"../assets/robots/iiwa14/iiwa14.urdf\"",
        "urdf = \"arm_description/arm.urdf\"",
    );
    let scenario_path = dir.path().join("peg.toml");
    std::fs::write(&scenario_path, scenario_text).unwrap();
    let scenario = sim::peg::PegScenario::load(&scenario_path).unwrap();
    let demo = scenario.demonstration().unwrap();
    let mut task = scenario.task_for(&scenario.settings[0]);
    task.hole = scenario.hole;
    let mut scene = PegScene::new(&task).unwrap();
    let outcome = scene.run(&demo, |_| {}).unwrap();
    assert_eq!(outcome.class, PegClass::Success, "{outcome:?}");
    let descent = outcome
        .tracking_phases
        .iter()
        .find(|p| p.phase == "descent")
        .unwrap();
    assert!(descent.rms_error < 2e-4, "{outcome:?}");
}

/// Descriptions that parse but would change the physics without a word are refused, naming
/// the link, joint or mesh.
#[test]
fn unsound_descriptions_are_refused_naming_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let text = panda7();
    let refused = |name: &str, text: &str| -> String {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        match ArmModel::from_urdf_file(&path, "link0", "peg_tip", Isometry3::identity())
            .and_then(|_| read_robot(&path, &[]).map(|_| ()))
        {
            Ok(()) => panic!("{name} loaded"),
            Err(e) => e.to_string(),
        }
    };
    // a second link called link3
    let twice = text.replacen("<link name=\"link4\"", "<link name=\"link3\"", 1);
    let error = refused("twice.urdf", &twice);
    assert!(error.contains("two links are named `link3`"), "{error}");
    // inertias no rigid body has
    let inertia = regex_free_inertia(
        &text,
        "link2",
        "ixx=\"0.05\" ixy=\"0\" ixz=\"0\" iyy=\"0.05\" iyz=\"0\" izz=\"0.5\"",
    );
    let error = refused("triangle.urdf", &inertia);
    assert!(
        error.contains("link `link2`") && error.contains("triangle inequality"),
        "{error}"
    );
    let negative = regex_free_inertia(
        &text,
        "link2",
        "ixx=\"-0.05\" ixy=\"0\" ixz=\"0\" iyy=\"0.05\" iyz=\"0\" izz=\"0.05\"",
    );
    let error = refused("negative.urdf", &negative);
    assert!(
        error.contains("link `link2`") && error.contains("positive definite"),
        "{error}"
    );
    // a joint that may not move
    let still = text.replacen("velocity=\"2.175\"", "velocity=\"0\"", 1);
    let error = refused("still.urdf", &still);
    assert!(
        error.contains("joint `j1`") && error.contains("<limit velocity>"),
        "{error}"
    );
    // a prismatic joint on the chain, in URDF's spelling
    let prismatic = text.replacen("type=\"revolute\"", "type=\"prismatic\"", 1);
    let error = refused("prismatic.urdf", &prismatic);
    assert!(error.contains("type `prismatic`"), "{error}");
    // a xacro file is one with xacro content, whatever it declares
    let xacro = text.replacen(
        "<link name=\"link0\"",
        "<xacro:property name=\"a\" value=\"1\"/><link name=\"link0\"",
        1,
    );
    let error = refused("macro.urdf", &xacro);
    assert!(error.contains("xacro"), "{error}");
    // collision meshes whose content gives no solid
    let meshes = dir.path().join("meshes");
    std::fs::create_dir_all(&meshes).unwrap();
    std::fs::write(meshes.join("empty.obj"), "").unwrap();
    std::fs::write(
        meshes.join("faces.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 9\n",
    )
    .unwrap();
    std::fs::write(
        meshes.join("good.obj"),
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n",
    )
    .unwrap();
    let with_mesh = |file: &str, scale: &str| {
        text.replacen(
            "<collision>",
            &format!("<collision><geometry><mesh filename=\"meshes/{file}\"{scale}/></geometry></collision><collision>"),
            1,
        )
    };
    for (file, scale, what) in [
        ("empty.obj", "", "empty.obj"),
        ("faces.obj", "", "faces.obj"),
        ("good.obj", " scale=\"1 0 1\"", "non-zero"),
    ] {
        let error = refused(&format!("mesh-{file}.urdf"), &with_mesh(file, scale));
        assert!(
            error.contains("collision mesh") && error.contains(what),
            "{file}: {error}"
        );
    }
    let path = dir.path().join("good.urdf");
    std::fs::write(&path, with_mesh("good.obj", "")).unwrap();
    read_robot(&path, &[]).unwrap();
}

/// `text` with the `<inertia …/>` of `link` replaced by one with `attributes`.
fn regex_free_inertia(text: &str, link: &str, attributes: &str) -> String {
    let start = text.find(&format!("<link name=\"{link}\"")).unwrap();
    let at = start + text[start..].find("<inertia ").unwrap();
    let end = at + text[at..].find("/>").unwrap() + 2;
    format!("{}<inertia {attributes}/>{}", &text[..at], &text[end..])
}
