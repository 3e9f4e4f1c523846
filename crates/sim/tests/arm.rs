//! The loaded URDF: kinematics against independent numbers, rapier against our model,
//! tracking accuracy in physics.

use std::path::PathBuf;

use lfd_core::trajectory::min_jerk;
use nalgebra::{DVector, Isometry3, Matrix4, Vector3};
use sim::arm::ArmModel;
use sim::world::{ArmSpec, PhysicsSettings, World};

fn urdf() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots/panda7/panda7.urdf")
}

fn model() -> ArmModel {
    ArmModel::from_urdf_file(&urdf(), "link0", "peg_tip", Isometry3::identity()).unwrap()
}

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

const HOME: [f64; 7] = [0.0, 0.0, 0.0, -FRAC_PI_2, 0.0, FRAC_PI_2, -FRAC_PI_4];

/// Craig's modified Denavit–Hartenberg transform, written independently of the URDF.
fn mdh(a: f64, d: f64, alpha: f64, theta: f64) -> Matrix4<f64> {
    let (ca, sa, ct, st) = (alpha.cos(), alpha.sin(), theta.cos(), theta.sin());
    Matrix4::new(
        ct,
        -st,
        0.0,
        a,
        st * ca,
        ct * ca,
        -sa,
        -d * sa,
        st * sa,
        ct * sa,
        ca,
        d * ca,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// The flange (link8) pose of the Panda from its published modified-DH table.
fn flange_by_dh(q: &[f64]) -> Matrix4<f64> {
    const H: f64 = FRAC_PI_2;
    let table = [
        (0.0, 0.333, 0.0),
        (0.0, 0.0, -H),
        (0.0, 0.316, H),
        (0.0825, 0.0, H),
        (-0.0825, 0.384, -H),
        (0.0, 0.0, H),
        (0.088, 0.0, H),
    ];
    let mut t = Matrix4::<f64>::identity();
    for (i, (a, d, alpha)) in table.iter().enumerate() {
        t *= mdh(*a, *d, *alpha, q[i]);
    }
    t * mdh(0.0, 0.107, 0.0, 0.0)
}

#[test]
fn forward_kinematics_matches_the_dh_table_within_a_millimetre() {
    let arm = model();
    assert_eq!(arm.dof(), 7);
    let flange_frame = arm.chain.iter().position(|j| j.child == "link8").unwrap() + 1;
    let mut rng_state = 1u64;
    let mut next = || {
        rng_state = rng_state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng_state >> 11) as f64 / (1u64 << 53) as f64
    };
    for trial in 0..50 {
        let q: Vec<f64> = if trial == 0 {
            HOME.to_vec()
        } else {
            arm.limits
                .iter()
                .map(|l| l.lower + (l.upper - l.lower) * next())
                .collect()
        };
        let ours = arm.poses(&q).frames[flange_frame].to_homogeneous();
        let dh = flange_by_dh(&q);
        let position_error = (ours.fixed_view::<3, 1>(0, 3) - dh.fixed_view::<3, 1>(0, 3)).norm();
        let rotation_error = (ours.fixed_view::<3, 3>(0, 0) - dh.fixed_view::<3, 3>(0, 0)).norm();
        assert!(
            position_error < 1e-3,
            "q = {q:?}: flange off by {position_error} m"
        );
        assert!(
            rotation_error < 1e-6,
            "q = {q:?}: flange rotation off by {rotation_error}"
        );
    }
    // Franka's "ready" pose puts the flange 0.307 m ahead of the base, 0.590 m up.
    let ready = [
        0.0,
        -FRAC_PI_4,
        0.0,
        -3.0 * FRAC_PI_4,
        0.0,
        FRAC_PI_2,
        FRAC_PI_4,
    ];
    let flange = arm.poses(&ready).frames[flange_frame];
    let expected = Vector3::new(0.3069, 0.0, 0.5903);
    assert!(
        (flange.translation.vector - expected).norm() < 1e-3,
        "flange at home: {flange}"
    );
}

#[test]
fn rapier_link_poses_match_the_model() {
    let arm = model();
    let q = DVector::from_vec(vec![0.3, -0.4, 0.2, -2.0, 0.1, 1.8, 0.5]);
    let world = World::with_arm(
        &urdf(),
        arm.clone(),
        &ArmSpec::panda7(),
        &PhysicsSettings::default(),
        &q,
    )
    .unwrap();
    let poses = arm.poses(q.as_slice());
    for (k, joint) in arm.chain.iter().enumerate() {
        let Some(simulated) = world.link_pose(&joint.child) else {
            continue;
        };
        let ours = poses.frames[k + 1];
        let error = (simulated.translation.vector - ours.translation.vector).norm();
        assert!(
            error < 1e-5,
            "{}: rapier {} vs model {}",
            joint.child,
            simulated,
            ours
        );
        assert!(simulated.rotation.angle_to(&ours.rotation) < 1e-5);
    }
    let read_back = world.configuration();
    assert!((read_back - q).norm() < 1e-5);
}

/// A minimum-jerk line or a circle as a 3-D trajectory sampled at 100 Hz.
fn path(duration: f64, f: impl Fn(f64) -> Vector3<f64>) -> lfd_core::Trajectory {
    let n = (duration * 100.0) as usize + 1;
    let times = lfd_core::Trajectory::uniform_times(0.0, duration, n);
    let positions = nalgebra::DMatrix::from_fn(3, n, |r, c| f(times[c] / duration)[r]);
    lfd_core::Trajectory::from_positions(times, positions).unwrap()
}

fn track(trajectory: &lfd_core::Trajectory) -> sim::controller::TrackingReport {
    use sim::controller::{Command, TipPath, Tracker, follow};
    let arm = model();
    let home = DVector::from_row_slice(&HOME);
    let mut world = World::with_arm(
        &urdf(),
        arm.clone(),
        &ArmSpec::panda7(),
        &PhysicsSettings::default(),
        &home,
    )
    .unwrap();
    let down = nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let tip_path = TipPath::new(trajectory, down).unwrap();
    let mut tracker = Tracker::new(&world, home);
    tracker.place(&mut world, &tip_path.pose(0.0)).unwrap();
    let offset = arm.tip_in_link("peg").unwrap();
    let planned = tracker.plan(&arm, &tip_path, world.dt()).unwrap();
    assert_eq!(planned.slowdown, 1.0);
    follow(
        &mut world,
        &mut tracker,
        &planned,
        0.2,
        "peg",
        &offset,
        sim::controller::Phases {
            names: &["path"],
            of: &|_, _| 0,
        },
        |_, _| Command::Continue,
    )
    .unwrap()
}

#[test]
fn tip_tracks_a_line_and_a_circle_within_two_millimetres_rms() {
    let line = path(2.0, |s| {
        Vector3::new(0.45, -0.15, 0.30) + Vector3::new(0.0, 0.30, -0.12) * min_jerk(s)
    });
    let report = track(&line);
    println!("line: {report:?}");
    assert!(report.rms_error < 2e-3, "line: {report:?}");
    let circle = path(2.0, |s| {
        let a = std::f64::consts::TAU * s;
        Vector3::new(0.5 + 0.08 * a.cos(), 0.08 * a.sin(), 0.2)
    });
    let report = track(&circle);
    println!("circle: {report:?}");
    assert!(report.rms_error < 2e-3, "circle: {report:?}");
}

#[test]
fn tracking_resumes_after_a_pause() {
    // Still for the middle second: a sleeping multibody would ignore the targets after it.
    let paused = path(3.0, |s| {
        let phase = if s < 1.0 / 3.0 {
            3.0 * s
        } else if s < 2.0 / 3.0 {
            1.0
        } else {
            1.0 + 3.0 * (s - 2.0 / 3.0)
        };
        let m = |u: f64| u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
        let down = if phase <= 1.0 {
            0.5 * m(phase)
        } else {
            0.5 + 0.5 * m(phase - 1.0)
        };
        Vector3::new(0.5, 0.0, 0.35 - 0.2 * down)
    });
    let report = track(&paused);
    assert!(report.rms_error < 2e-3, "{report:?}");
}

#[test]
fn bad_urdf_files_give_errors_naming_the_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let broken = dir.path().join("broken.urdf");
    std::fs::write(&broken, "<robot name=\"x\"><link name=\"a\"></robot>").unwrap();
    let error = ArmModel::from_urdf_file(&broken, "a", "b", Isometry3::identity())
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("broken.urdf") && error.contains("parse"),
        "{error}"
    );

    let text = std::fs::read_to_string(urdf()).unwrap();
    let no_tip = dir.path().join("no_tip.urdf");
    std::fs::write(&no_tip, &text).unwrap();
    let error = ArmModel::from_urdf_file(&no_tip, "link0", "gripper", Isometry3::identity())
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("no_tip.urdf") && error.contains("`gripper`"),
        "{error}"
    );

    let bad_limit = dir.path().join("bad_limit.urdf");
    std::fs::write(
        &bad_limit,
        text.replacen(
            "lower=\"-2.8973\" upper=\"2.8973\"",
            "lower=\"2.8973\" upper=\"-2.8973\"",
            1,
        ),
    )
    .unwrap();
    let error = ArmModel::from_urdf_file(&bad_limit, "link0", "peg_tip", Isometry3::identity())
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("joint `j1`") && error.contains("limit"),
        "{error}"
    );

    // a loop-closing joint, a massless moved link and an unsupported joint type: each named
    let variants = [
        (
            "loop.urdf",
            "</robot>",
            "  <joint name=\"closing\" type=\"fixed\">\n    <parent link=\"link5\"/>\n    <child link=\"link3\"/>\n  </joint>\n</robot>",
            ["link3", "closing"],
        ),
        (
            "massless.urdf",
            "<mass value=\"3.228604\"/>",
            "<mass value=\"0\"/>",
            ["link3", "j3"],
        ),
        (
            "prismatic.urdf",
            "<joint name=\"j3\" type=\"revolute\">",
            "<joint name=\"j3\" type=\"prismatic\">",
            ["j3", "not supported"],
        ),
    ];
    for (name, from, to, words) in variants {
        assert!(text.contains(from), "the URDF no longer has `{from}`");
        let path = dir.path().join(name);
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        let error = ArmModel::from_urdf_file(&path, "link0", "peg_tip", Isometry3::identity())
            .unwrap_err()
            .to_string();
        assert!(
            error.contains(name) && words.iter().all(|w| error.contains(w)),
            "{error}"
        );
    }

    let missing = dir.path().join("missing.urdf");
    let error = ArmModel::from_urdf_file(&missing, "link0", "peg_tip", Isometry3::identity())
        .unwrap_err()
        .to_string();
    assert!(error.contains("missing.urdf"), "{error}");
}

#[test]
fn the_models_mass_matrix_is_rapiers() {
    // rapier builds its own joint-space inertia from the same description: the model's
    // inverse diagonal must agree (armature included), at home and at another posture
    let arm = model();
    let spec = ArmSpec::panda7();
    for q in [HOME.to_vec(), vec![0.4, -0.3, 0.5, -2.0, -0.6, 1.2, 0.3]] {
        let q = DVector::from_vec(q);
        let mut world =
            World::with_arm(&urdf(), arm.clone(), &spec, &PhysicsSettings::default(), &q).unwrap();
        // rapier folds the links' inertials into their bodies at the first step
        world.step().unwrap();
        world.set_configuration(&q);
        let rapier = world.joint_inverse_inertia();
        let mass =
            arm.mass_matrix(q.as_slice()) + nalgebra::DMatrix::identity(7, 7) * spec.armature;
        let ours = mass.try_inverse().unwrap().diagonal();
        for i in 0..7 {
            let relative = (ours[i] - rapier[i]).abs() / rapier[i];
            assert!(
                relative < 1e-3,
                "joint {i}: ours {} rapier {}",
                ours[i],
                rapier[i]
            );
        }
    }
}

#[test]
fn inverse_dynamics_holds_gravity_and_is_linear_in_the_acceleration() {
    let arm = model();
    let q = [0.3, -0.5, 0.2, -1.8, 0.4, 1.4, -0.6];
    let qdot = [0.5, -0.4, 0.3, 0.6, -0.7, 0.2, 0.9];
    let qddot = [1.0, -2.0, 0.5, 1.5, -1.0, 2.0, -0.5];
    let g = sim::arm::GRAVITY;
    let zero = [0.0; 7];
    // at rest it is the torque that holds the arm: the gradient of potential energy
    let hold = arm.gravity_torques(&q, &g);
    let potential = |q: &[f64]| -> f64 {
        let poses = arm.poses(q);
        arm.masses
            .iter()
            .map(|m| -(poses.frames[m.frame] * m.com).coords.dot(&g) * m.mass)
            .sum()
    };
    for i in 0..7 {
        let mut up = q;
        let mut down = q;
        up[i] += 1e-6;
        down[i] -= 1e-6;
        let slope = (potential(&up) - potential(&down)) / 2e-6;
        assert!(
            (slope - hold[i]).abs() < 1e-5,
            "joint {i}: {slope} vs {}",
            hold[i]
        );
    }
    // M qddot + (the velocity and gravity terms), M from the same recursion
    let full = arm.inverse_dynamics(&q, &qdot, &qddot, &g);
    let bias = arm.inverse_dynamics(&q, &qdot, &zero, &g);
    let mass = arm.mass_matrix(&q);
    let expected = bias + &mass * DVector::from_row_slice(&qddot);
    assert!((full - expected).norm() < 1e-9);
    // the velocity terms do no work: qdot' (C qdot) = qdot' Mdot qdot / 2
    let coriolis = arm.inverse_dynamics(&q, &qdot, &zero, &nalgebra::Vector3::zeros());
    let v = DVector::from_row_slice(&qdot);
    let h = 1e-6;
    let shifted: Vec<f64> = q.iter().zip(&qdot).map(|(a, b)| a + b * h).collect();
    let mass_dot = (arm.mass_matrix(&shifted) - &mass) / h;
    let work = v.dot(&coriolis);
    let expected = 0.5 * v.dot(&(&mass_dot * &v));
    assert!(
        (work - expected).abs() < 1e-4 * expected.abs().max(1.0),
        "{work} vs {expected}"
    );
}
