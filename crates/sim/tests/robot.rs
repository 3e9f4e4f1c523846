//! The `[robot]` and `[tool]` tables: which chains are accepted, the tool a scenario attaches,
//! the home posture solved by IK, the iiwa 14 description the project generates, and what the
//! recordings draw of an arm (each link's URDF visuals, placed in the link frame rapier moves).

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Translation3};
use sim::robot::{Home, Rig, RobotSpec, ToolShape, ToolSpec};
use sim::tool::peg_down;
use sim::visual::VisualGeometry;
use sim::world::PhysicsSettings;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn panda7() -> PathBuf {
    workspace().join("assets/robots/panda7/panda7.urdf")
}

/// The repository's arm with the peg its description carries.
fn panda7_rig() -> Rig {
    Rig::new(
        &RobotSpec::panda7(&panda7()),
        None,
        &PhysicsSettings::default(),
    )
    .unwrap()
}

fn iiwa14() -> RobotSpec {
    RobotSpec {
        urdf: workspace().join("assets/robots/iiwa14/iiwa14.urdf"),
        end_effector: sim::iiwa14::END_EFFECTOR.into(),
        home: Home::Ik,
        gains: None,
        ..RobotSpec::default()
    }
}

fn peg() -> ToolSpec {
    ToolSpec {
        shape: ToolShape::Square,
        width: 0.02,
        length: 0.12,
        mass: 0.3,
        offset: [0.0; 3],
        rpy: [0.0; 3],
    }
}

fn error_of(robot: &RobotSpec) -> String {
    match robot.chain(None) {
        Ok(_) => panic!("{} loaded", robot.urdf.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_committed_iiwa14_files_are_what_the_generator_writes() {
    let dir = tempfile::tempdir().unwrap();
    sim::iiwa14::write(dir.path()).unwrap();
    let shipped = workspace().join("assets/robots/iiwa14");
    let mut files = vec![PathBuf::from("iiwa14.urdf")];
    files.extend(
        sim::iiwa14::meshes()
            .into_iter()
            .map(|(name, _)| Path::new("meshes").join(name)),
    );
    for file in files {
        let written = std::fs::read_to_string(dir.path().join(&file)).unwrap();
        let committed = std::fs::read_to_string(shipped.join(&file))
            .unwrap_or_else(|e| panic!("{}: {e} (run `cargo xtask robot iiwa14`)", file.display()));
        assert!(
            written == committed,
            "{} differs from the generator's output: run `cargo xtask robot iiwa14`",
            file.display()
        );
    }
}

#[test]
fn home_ik_puts_the_tool_tip_at_the_first_point_inside_the_limits() {
    let mut robot = iiwa14();
    let target = Isometry3::from_parts(Translation3::new(0.35, -0.25, 0.30), peg_down());
    let mut tool = peg();
    robot.resolve_home(Some(&mut tool), &[target]).unwrap();
    // at most a quarter turn of the square bar about its own axis: the same tool
    assert_eq!(
        (tool.width, tool.length, tool.offset),
        (0.02, 0.12, [0.0; 3])
    );
    let Home::Joints(q) = &robot.home else {
        panic!("home stayed ik")
    };
    let (_, model) = robot.chain(Some(&tool)).unwrap();
    assert_eq!(model.dof(), 7);
    assert!(model.within_limits(q, 0.0), "{q:?}");
    let tip = model.tip_pose(q);
    let error = (tip.translation.vector - target.translation.vector).norm();
    assert!(error < 5e-4, "tip {error} m from the target");
    assert!(tip.rotation.angle_to(&target.rotation) < 5e-3);
    // the rig stands there, and rapier's carrier link agrees with the model's tip
    let rig = Rig::new(&robot, Some(&tool), &PhysicsSettings::default()).unwrap();
    let (link, offset) = &rig.tip;
    let simulated = rig.world.link_pose(link).unwrap() * offset;
    assert!(
        (simulated.translation.vector - tip.translation.vector).norm() < 1e-4,
        "{link}: rapier {simulated:?} vs model {tip:?}"
    );
    assert_eq!(rig.tool_colliders().len(), 1);
    // the attached tool's mass is held against gravity
    let (_, bare) = robot.chain(None).unwrap();
    let with_tool = model.gravity_torques(q, &sim::arm::GRAVITY);
    let without = bare.gravity_torques(q, &sim::arm::GRAVITY);
    assert!((with_tool - without).norm() > 0.1);
}

#[test]
fn an_unreachable_home_target_is_refused_with_the_field() {
    let mut robot = iiwa14();
    let far = Isometry3::from_parts(Translation3::new(2.0, 0.0, 0.3), peg_down());
    let error = robot
        .resolve_home(Some(&mut peg()), &[far])
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("robot.home") && error.contains("ik"),
        "{error}"
    );
    let mut wrong = iiwa14();
    wrong.home = Home::Joints(vec![0.0; 6]);
    let error = wrong.resolve_home(None, &[far]).unwrap_err().to_string();
    assert!(
        error.contains("home") && error.contains("7 joints"),
        "{error}"
    );
}

#[test]
fn chains_the_arm_cannot_drive_are_refused_naming_the_joint() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(panda7()).unwrap();
    // too few joints to the end effector
    let short = RobotSpec {
        end_effector: "link5".into(),
        ..RobotSpec::panda7(&panda7())
    };
    let error = error_of(&short);
    assert!(
        error.contains("5 revolute joints") && error.contains("6 or 7"),
        "{error}"
    );
    for (name, from, to, words) in [
        (
            "prismatic.urdf",
            "<joint name=\"j3\" type=\"revolute\">",
            "<joint name=\"j3\" type=\"prismatic\">",
            ["j3", "not supported"],
        ),
        (
            "mimic.urdf",
            "<joint name=\"j2\" type=\"revolute\">",
            "<joint name=\"j2\" type=\"revolute\"><mimic joint=\"j1\"/>",
            ["j2", "mimics `j1`"],
        ),
        (
            "two_roots.urdf",
            "</robot>",
            "<link name=\"stray\"/></robot>",
            ["stray", "robot.base"],
        ),
    ] {
        assert!(text.contains(from), "the URDF no longer has `{from}`");
        let path = dir.path().join(name);
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        let error = error_of(&RobotSpec::panda7(&path));
        assert!(
            error.contains(name) && words.iter().all(|w| error.contains(w)),
            "{error}"
        );
    }
    // a named base link makes the stray root harmless
    let path = dir.path().join("two_roots.urdf");
    let based = RobotSpec {
        base: Some("link0".into()),
        ..RobotSpec::panda7(&path)
    };
    assert!(based.chain(None).is_ok());
}

/// A continuous joint (as Kinova arms have) is a revolute joint of two turns' travel in the
/// model and unlimited in rapier; the arm stands and the rapier link agrees with the model.
#[test]
fn a_continuous_joint_is_revolute_over_two_turns() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(panda7()).unwrap();
    let from = "<joint name=\"j3\" type=\"revolute\">";
    assert!(text.contains(from));
    let path = dir.path().join("continuous.urdf");
    std::fs::write(
        &path,
        text.replacen(from, "<joint name=\"j3\" type=\"continuous\">", 1),
    )
    .unwrap();
    let robot = RobotSpec::panda7(&path);
    let (_, model) = robot.chain(None).unwrap();
    assert_eq!(model.dof(), 7);
    let tau = std::f64::consts::TAU;
    assert_eq!((model.limits[2].lower, model.limits[2].upper), (-tau, tau));
    let rig = Rig::new(&robot, None, &PhysicsSettings::default()).unwrap();
    let tip = rig.world.link_pose(&rig.tip.0).unwrap() * rig.tip.1;
    let model_tip = rig.world.model.tip_pose(rig.home.as_slice());
    assert!((tip.translation.vector - model_tip.translation.vector).norm() < 1e-4);
}

#[test]
fn bad_tool_and_gain_values_name_the_field() {
    for (tool, field) in [
        (
            ToolSpec {
                width: 0.0,
                ..peg()
            },
            "tool.width",
        ),
        (
            ToolSpec {
                mass: f64::NAN,
                ..peg()
            },
            "tool.mass",
        ),
        (
            ToolSpec {
                offset: [f64::INFINITY, 0.0, 0.0],
                ..peg()
            },
            "tool.offset",
        ),
    ] {
        let error = tool.validate().unwrap_err().to_string();
        assert!(error.contains(field), "{error}");
    }
    let robot = RobotSpec {
        gains: Some(vec![sim::world::ServoGains::stiffness(100.0); 3]),
        ..RobotSpec::panda7(&panda7())
    };
    let error = Rig::new(&robot, None, &PhysicsSettings::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        error.contains("gains") && error.contains("7 joints"),
        "{error}"
    );
}

#[test]
fn the_panda7_rig_uses_the_peg_its_description_carries() {
    let rig = panda7_rig();
    assert_eq!(rig.tip.0, "peg");
    assert_eq!(
        rig.tool_colliders(),
        rig.world.arm.colliders["peg"].as_slice()
    );
    let tip = rig.world.link_pose("peg").unwrap() * rig.tip.1;
    let model_tip = rig.world.model.tip_pose(rig.home.as_slice());
    assert!((tip.translation.vector - model_tip.translation.vector).norm() < 1e-4);
    assert!(Point3::from(tip.translation.vector).z > 0.0);
}

#[test]
fn the_iiwa_suite_draws_its_settings_for_the_iiwa() {
    use sim::suite::{SetKind, Suite};
    let suite = Suite::load(&workspace().join("scenarios/suite-iiwa.toml")).unwrap();
    let (peg, _) = suite.peg_scenario(SetKind::Quick).unwrap();
    let push = suite
        .push_scenario(SetKind::Quick)
        .unwrap()
        .expect("the iiwa suite has a [push] table");
    for (name, settings) in [
        (peg.robot.name(), peg.settings.len()),
        (push.robot.name(), push.settings.len()),
    ] {
        assert_eq!(name, "iiwa14");
        assert_eq!(settings, suite.size(SetKind::Quick));
    }
    assert!(peg.tool.is_some() && push.tool.is_some());
}

/// The iiwa's visual meshes are its collision meshes: placed by the link poses rapier holds,
/// each link's visual vertices span the same box as its colliders (convex hulls of the same
/// mesh), so the drawing stands where the physics does.
#[test]
fn iiwa_visuals_stand_where_its_colliders_are() {
    let mut robot = iiwa14();
    let mut tool = peg();
    let target = Isometry3::from_parts(Translation3::new(0.45, 0.1, 0.3), peg_down());
    robot.resolve_home(Some(&mut tool), &[target]).unwrap();
    let rig = Rig::new(&robot, Some(&tool), &PhysicsSettings::default()).unwrap();
    let world = &rig.world;
    let visuals = world.link_visuals().unwrap();
    assert_eq!(visuals.len(), 8, "{:?}", visuals.keys());
    // the description's robot-level materials, named by each visual
    assert_eq!(visuals["iiwa_link_1"][0].rgba, Some([1.0, 0.45, 0.05, 1.0]));
    assert_eq!(
        visuals["iiwa_link_2"][0].rgba,
        Some([0.85, 0.86, 0.88, 1.0])
    );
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
    let rig = panda7_rig();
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

    // a visual in a format the loader does not read is left out, the link's others kept;
    // a link with no other visual is drawn by its collision shapes
    std::fs::write(dir.path().join("scan.glb"), "glTF").unwrap();
    write(
        "<link name=\"c\"><visual><geometry><mesh filename=\"scan.glb\"/></geometry></visual>\
         <visual><geometry><box size=\"0.1 0.1 0.1\"/></geometry></visual></link>\
         <link name=\"d\"><visual><geometry><mesh filename=\"scan.glb\"/></geometry></visual>\
         <collision><geometry><box size=\"0.1 0.1 0.1\"/></geometry></collision></link>\
         <joint name=\"jc\" type=\"fixed\"><parent link=\"a\"/><child link=\"c\"/></joint>\
         <joint name=\"jd\" type=\"fixed\"><parent link=\"a\"/><child link=\"d\"/></joint>",
    );
    let robot = sim::description::read_robot(&urdf, &[]).unwrap();
    let visuals = sim::visual::link_visuals(&robot, &urdf).unwrap();
    assert_eq!(visuals["c"].len(), 1);
    assert!(matches!(
        visuals["c"][0].geometry,
        VisualGeometry::Box { .. }
    ));
    assert!(!visuals.contains_key("d"));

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
