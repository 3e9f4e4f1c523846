//! The `[robot]` and `[tool]` tables: which chains are accepted, the tool a scenario attaches,
//! the home posture solved by IK, and the iiwa 14 description the project generates.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Translation3};
use sim::robot::{Home, Rig, RobotSpec, ToolShape, ToolSpec};
use sim::tool::peg_down;
use sim::world::PhysicsSettings;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn panda7() -> PathBuf {
    workspace().join("assets/robots/panda7/panda7.urdf")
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
            "continuous.urdf",
            "<joint name=\"j3\" type=\"revolute\">",
            "<joint name=\"j3\" type=\"continuous\">",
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
        gains: Some(vec![
            sim::world::ServoGains {
                kp: 100.0,
                kv: 10.0
            };
            3
        ]),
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
    let rig = Rig::new(
        &RobotSpec::panda7(&panda7()),
        None,
        &PhysicsSettings::default(),
    )
    .unwrap();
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
    let push = suite.push_scenario(SetKind::Quick).unwrap();
    for (name, settings) in [
        (peg.robot.name(), peg.settings.len()),
        (push.robot.name(), push.settings.len()),
    ] {
        assert_eq!(name, "iiwa14");
        assert_eq!(settings, suite.size(SetKind::Quick));
    }
    assert!(peg.tool.is_some() && push.tool.is_some());
}
