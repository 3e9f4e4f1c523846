//! Peg-in-hole decided by rapier's contacts: a vertical descent on the axis goes in; oblique
//! approaches and an offset beyond the clearance stop on the rim.

use std::path::PathBuf;

use nalgebra::Vector3;
use sim::peg::{HoleBlock, PegClass, PegOutcome, PegScene, PegTask};

fn task() -> PegTask {
    let urdf =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots/panda7/panda7.urdf");
    PegTask::new(&urdf, HoleBlock::default())
}

/// A minimum-jerk straight line from `from` to `to` in `duration` seconds at 100 Hz.
fn line(from: Vector3<f64>, to: Vector3<f64>, duration: f64) -> lfd_core::Trajectory {
    let n = (duration * 100.0) as usize + 1;
    lfd_core::Trajectory::min_jerk_line(from.as_slice(), to.as_slice(), duration, n).unwrap()
}

/// Descends onto the hole's axis point 30 mm below its top, arriving from `angle` off vertical
/// (in the x-z plane), with a lateral `offset` of the whole path along y.
fn descend(angle_deg: f64, offset: f64) -> PegOutcome {
    let task = task();
    let hole = task.hole;
    let target = hole.axis_point(0.03).coords + Vector3::new(0.0, offset, 0.0);
    let length = 0.15;
    let a = angle_deg.to_radians();
    let start = target + Vector3::new(-a.sin(), 0.0, a.cos()) * length;
    let mut scene = PegScene::new(&task).unwrap();
    let outcome = scene.run(&line(start, target, 2.0), |_| {}).unwrap();
    println!("angle {angle_deg}°, offset {offset}: {outcome:?}");
    outcome
}

#[test]
fn vertical_descent_on_the_axis_inserts() {
    let outcome = descend(0.0, 0.0);
    assert_eq!(outcome.class, PegClass::Success, "{outcome:?}");
    assert!(outcome.insertion_depth >= 0.02);
    assert!(outcome.lateral_error < 5e-4, "{outcome:?}");
    assert!(outcome.tracking_rms < 2e-3, "{outcome:?}");
}

#[test]
fn oblique_approaches_stop_on_the_rim() {
    for angle in [30.0, 45.0] {
        let outcome = descend(angle, 0.0);
        assert_eq!(outcome.class, PegClass::RimContact, "{angle}°: {outcome:?}");
        assert!(outcome.insertion_depth < 0.02);
        assert!(outcome.max_contact_force > 1.0);
    }
}

#[test]
fn an_offset_beyond_the_clearance_jams_and_one_within_it_inserts() {
    let jammed = descend(0.0, 0.0015);
    assert_eq!(jammed.class, PegClass::RimContact, "{jammed:?}");
    let inside = descend(0.0, 0.0003);
    assert_eq!(inside.class, PegClass::Success, "{inside:?}");
}

/// A fast descent onto the block's solid top, 30 mm beside the hole and 30 mm "into" the
/// block, stops on the top face: the peg does not pass through it.
#[test]
fn a_fast_descent_onto_the_solid_block_does_not_tunnel() {
    let task = task();
    let beside = task.hole.axis_point(0.03).coords + Vector3::new(0.03, 0.0, 0.0);
    let path = line(beside + Vector3::new(0.0, 0.0, 0.15), beside, 0.5);
    let mut scene = PegScene::new(&task).unwrap();
    let outcome = scene.run(&path, |_| {}).unwrap();
    println!("onto the block: {outcome:?}");
    assert_eq!(outcome.class, PegClass::RimContact, "{outcome:?}");
    // the tip ends on the top face (within the allowed penetration), never below it
    assert!(outcome.insertion_depth.abs() < 1e-3, "{outcome:?}");
    assert!(outcome.max_contact_force > 1.0, "{outcome:?}");
}

#[test]
fn out_of_reach_paths_are_unreachable_and_a_diverging_world_is_unstable() {
    let task = task();
    let far = line(
        Vector3::new(0.5, 0.0, 0.3),
        Vector3::new(1.4, 0.0, 0.3),
        1.0,
    );
    let outcome = PegScene::new(&task).unwrap().run(&far, |_| {}).unwrap();
    assert_eq!(outcome.class, PegClass::Unreachable, "{outcome:?}");
    assert!(outcome.abort.is_some());

    // A blow-up (here: joint speeds no servo could produce) is reported, not a crash.
    let mut scene = PegScene::new(&task).unwrap();
    let spinning = nalgebra::DVector::from_element(7, 200.0);
    scene.world.set_joint_velocities(&spinning);
    let error = scene.world.step().unwrap_err();
    assert!(error.to_string().contains("speed"), "{error}");
}

/// rapier's servos are implicit springs: any positive stiffness stays stable (1e6 x the
/// gains still ends on the rim, measured). A stiffness of the wrong sign with no effort limit
/// runs away; that is the outcome `unstable`, not a panic.
#[test]
fn servo_gains_of_the_wrong_sign_end_the_episode_as_unstable() {
    let task = task();
    let target = task.hole.axis_point(0.03).coords;
    let mut scene = PegScene::new(&task).unwrap();
    for gains in &mut scene.world.arm.gains {
        gains.kp = -gains.kp;
    }
    for limits in &mut scene.world.model.limits {
        limits.effort = 1e12;
    }
    let path = line(target + Vector3::new(0.0, 0.0, 0.15), target, 1.0);
    let outcome = scene.run(&path, |_| {}).unwrap();
    assert_eq!(outcome.class, PegClass::Unstable, "{outcome:?}");
    assert!(!outcome.success);
    assert!(outcome.abort.is_some());
}

/// Every declared perturbation changes the scene as it says and still yields an outcome.
#[test]
fn declared_perturbations_change_the_scene_and_still_give_outcomes() {
    use sim::perturbation::{Perturbation, declared};
    let nominal = descend(0.0, 0.0);
    for perturbation in declared(7) {
        let task = PegTask {
            perturbation,
            ..task()
        };
        let mut scene = PegScene::new(&task).unwrap();
        let mut reference = PegScene::new(&self::task()).unwrap();
        // rapier folds new mass properties in at the next step
        scene.world.step().unwrap();
        reference.world.step().unwrap();
        let mass = |s: &PegScene| {
            let body = s.world.arm.bodies["link3"];
            s.world.physics.bodies[body].mass()
        };
        let friction = |s: &PegScene| s.world.physics.colliders[s.block[0]].friction();
        let ratio = |a: f32, b: f32| (a / b) as f64;
        assert!(
            (ratio(mass(&scene), mass(&reference)) - perturbation.link_mass_scale).abs() < 1e-5
        );
        assert!(
            (ratio(friction(&scene), friction(&reference)) - perturbation.friction_scale).abs()
                < 1e-5
        );
        let hole = task.hole;
        let target = hole.axis_point(0.03).coords;
        let outcome = scene
            .run(
                &line(target + Vector3::new(0.0, 0.0, 0.15), target, 2.0),
                |_| {},
            )
            .unwrap();
        println!("{}: {outcome:?}", perturbation.name());
        assert!(outcome.tracking_rms.is_finite(), "{outcome:?}");
        // white tip-target noise at the control rate is filtered by the servos: the episode
        // differs, its tracking error barely (measured 0.136 vs 0.137 mm)
        if perturbation.tip_noise_mm > 0.0 {
            assert_ne!(outcome, nominal);
        }
        if perturbation.servo_delay_ms > 0.0 {
            assert!(
                outcome.tracking_rms > nominal.tracking_rms,
                "{}: {} vs nominal {}",
                perturbation.name(),
                outcome.tracking_rms,
                nominal.tracking_rms
            );
        }
    }
    assert!(
        Perturbation {
            link_mass_scale: 0.0,
            ..Perturbation::NONE
        }
        .validate("perturbation")
        .is_err()
    );
}

#[test]
fn wrong_inertias_and_a_heavier_tool_still_insert_with_the_nominal_model() {
    // the physics' links x1.5 (masses and inertias) or x0.5, or the tool x2, while the
    // controller keeps the description's numbers: the integral removes what the model misses
    for perturbation in [
        sim::perturbation::Perturbation {
            link_mass_scale: 1.5,
            ..Default::default()
        },
        sim::perturbation::Perturbation {
            link_mass_scale: 0.5,
            ..Default::default()
        },
        sim::perturbation::Perturbation {
            tool_mass_scale: 2.0,
            ..Default::default()
        },
    ] {
        let mut task = task();
        task.perturbation = perturbation;
        let hole = task.hole;
        let target = hole.axis_point(0.03).coords;
        let start = target + Vector3::new(-0.1, 0.05, 0.15);
        let hover = target + Vector3::new(0.0, 0.0, 0.07);
        let mut scene = PegScene::new(&task).unwrap();
        let approach = line(start, hover, 1.5);
        let descent = line(hover, target, 1.5);
        let times: Vec<f64> = approach
            .times()
            .iter()
            .copied()
            .chain(descent.times().iter().skip(1).map(|t| t + 1.5))
            .collect();
        let mut positions = nalgebra::DMatrix::zeros(3, times.len());
        let n = approach.len();
        for k in 0..times.len() {
            let column = if k < n {
                approach.positions().column(k).into_owned()
            } else {
                descent.positions().column(k - n + 1).into_owned()
            };
            positions.set_column(k, &column);
        }
        let path = lfd_core::Trajectory::from_positions(times, positions).unwrap();
        let outcome = scene.run(&path, |_| {}).unwrap();
        let name = perturbation.name();
        assert_eq!(outcome.class, PegClass::Success, "{name}: {outcome:?}");
        let descent = outcome
            .tracking_phases
            .iter()
            .find(|p| p.phase == "descent")
            .unwrap();
        assert!(descent.rms_error < 2e-4, "{name}: {outcome:?}");
    }
}

#[test]
fn the_integral_winds_down_after_a_protective_stop() {
    use sim::controller::Tracker;
    // press the peg onto the block's solid top until the force limit, hold, then take the
    // block away: a push stored in the integral would now drive the arm down
    let task = task();
    let hole = task.hole;
    let beside = hole.axis_point(0.03).coords + Vector3::new(0.03, 0.0, 0.0);
    let start = beside + Vector3::new(0.0, 0.0, 0.1);
    let mut scene = PegScene::new(&task).unwrap();
    let path =
        sim::controller::TipPath::new(&line(start, beside, 1.0), sim::tool::peg_down()).unwrap();
    let mut tracker = Tracker::new(&scene.world, scene.posture.clone());
    tracker
        .place(&mut scene.world, &path.pose(path.start_time()))
        .unwrap();
    let dt = scene.world.dt();
    let ticks = (1.0 / dt) as usize;
    let plan = tracker.plan(&scene.world.model, &path, dt).unwrap().joints;
    let tool = scene.world.arm.tool.clone();
    let mut stopped = None;
    for k in 1..=ticks {
        let time = k as f64 * dt;
        tracker
            .tick(&mut scene.world, &plan, k, &path.pose(time), time)
            .unwrap();
        let (_, force) = scene.world.contacts_between(&tool, &scene.block);
        if force > task.force_limit {
            stopped = Some(scene.world.configuration());
            break;
        }
    }
    let q = stopped.expect("the peg reaches the block's top");
    let pushed = tracker.integral_torques(&scene.world).norm();
    for k in 0..300 {
        tracker.hold(&mut scene.world, &q, k as f64 * dt).unwrap();
    }
    let held = tracker.integral_torques(&scene.world).norm();
    assert!(
        held < 0.01 * pushed,
        "integral {pushed} N·m at the stop, {held} after"
    );
    let before = scene.tip();
    for handle in scene.block.clone() {
        let physics = &mut scene.world.physics;
        physics.colliders.remove(
            handle,
            &mut physics.islands,
            &mut physics.bodies,
            &mut physics.soft_bodies,
            false,
        );
    }
    let mut moved: f64 = 0.0;
    for k in 0..300 {
        tracker.hold(&mut scene.world, &q, k as f64 * dt).unwrap();
        moved = moved.max((scene.tip() - before).norm());
    }
    assert!(moved < 1e-3, "the tip moved {moved} m when contact ended");
}

#[test]
fn a_path_faster_than_the_joints_allow_runs_slowed_down_or_is_refused() {
    let shipped = std::fs::read_to_string(task().robot.urdf).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let slow_arm = |factor: f64, name: &str| {
        // every velocity limit divided by `factor`
        let mut text = String::new();
        for piece in shipped.split_inclusive("velocity=\"") {
            if let Some(rest) = text.strip_suffix("velocity=\"").map(str::to_string) {
                let (value, tail) = piece.split_once('"').unwrap();
                let slowed = value.parse::<f64>().unwrap() / factor;
                text = format!("{rest}velocity=\"{slowed}\"{tail}");
            } else {
                text.push_str(piece);
            }
        }
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let run = |urdf: PathBuf| {
        let mut task = task();
        task.robot.urdf = urdf;
        let target = task.hole.axis_point(0.03).coords;
        let start = target + Vector3::new(-0.2, 0.1, 0.15);
        let mut scene = PegScene::new(&task).unwrap();
        let hover = target + Vector3::new(0.0, 0.0, 0.06);
        let approach = line(start, hover, 2.0);
        let mut times = approach.times().to_vec();
        let mut positions: Vec<_> = (0..approach.len())
            .map(|k| approach.positions().column(k).into_owned())
            .collect();
        let descent = line(hover, target, 1.5);
        for k in 1..descent.len() {
            times.push(2.0 + descent.times()[k]);
            positions.push(descent.positions().column(k).into_owned());
        }
        let path = lfd_core::Trajectory::from_positions(
            times,
            nalgebra::DMatrix::from_columns(&positions),
        )
        .unwrap();
        scene.run(&path, |_| {}).unwrap()
    };
    let nominal = run(task().robot.urdf);
    assert_eq!(nominal.slowdown, 1.0, "{nominal:?}");
    let slowed = run(slow_arm(5.0, "slow.urdf"));
    assert!(
        slowed.slowdown > 1.0 && slowed.slowdown <= 4.0,
        "{slowed:?}"
    );
    assert_eq!(slowed.class, PegClass::Success, "{slowed:?}");
    let refused = run(slow_arm(100.0, "still.urdf"));
    assert_eq!(refused.class, PegClass::Unreachable, "{refused:?}");
    assert!(
        refused
            .abort
            .as_deref()
            .unwrap_or("")
            .contains("velocity limit"),
        "{refused:?}"
    );
}
