//! Pose trajectories: sign continuity, angular velocity, refusal of non-unit quaternions, and
//! the pose file layout.

use lfd_core::io::load_poses;
use lfd_core::pose::PoseTrajectory;
use nalgebra::{DMatrix, Quaternion, UnitQuaternion, Vector3};

/// A turn of 1.2 pi about z at 1 rad/s, every other quaternion given with the opposite sign.
fn flipping_turn(n: usize) -> (Vec<f64>, DMatrix<f64>, Vec<Quaternion<f64>>) {
    let duration = 1.2 * std::f64::consts::PI;
    let times: Vec<f64> = (0..n)
        .map(|i| duration * i as f64 / (n - 1) as f64)
        .collect();
    let positions = DMatrix::from_fn(3, n, |r, c| r as f64 + 0.01 * c as f64);
    let quaternions = times
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), t).into_inner();
            if i % 2 == 1 { -q } else { q }
        })
        .collect();
    (times, positions, quaternions)
}

#[test]
fn a_turn_past_half_a_revolution_keeps_its_sign_and_its_rate() {
    let (times, positions, quaternions) = flipping_turn(200);
    let pose = PoseTrajectory::new(times, positions, &quaternions).unwrap();
    let q = pose.orientations();
    for pair in q.windows(2) {
        assert!(pair[0].coords.dot(&pair[1].coords) > 0.99, "sign flip");
    }
    // the last orientation is 1.2 pi about z: w = cos(0.6 pi) < 0 once the sign is continuous
    assert!(q[q.len() - 1].w < -0.3, "{}", q[q.len() - 1]);
    for w in pose.angular_velocities().column_iter() {
        assert!((w - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-3, "{w}");
    }
}

#[test]
fn a_non_unit_quaternion_is_refused_naming_its_sample() {
    let (times, positions, mut quaternions) = flipping_turn(20);
    quaternions[5] *= 1.1;
    let err = PoseTrajectory::new(times, positions, &quaternions)
        .unwrap_err()
        .to_string();
    assert!(err.contains("sample 5") && err.contains("qw"), "{err}");
}

#[test]
fn a_pose_csv_loads_and_a_wrong_one_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (times, positions, quaternions) = flipping_turn(50);
    let mut text = String::from("t,x,y,z,qw,qx,qy,qz\n");
    for (i, t) in times.iter().enumerate() {
        let (p, q) = (positions.column(i), quaternions[i]);
        text.push_str(&format!(
            "{t},{},{},{},{},{},{},{}\n",
            p[0], p[1], p[2], q.w, q.i, q.j, q.k
        ));
    }
    let good = dir.path().join("turn.csv");
    std::fs::write(&good, &text).unwrap();
    let poses = load_poses(&good).unwrap();
    assert_eq!(poses.len(), 1);
    assert_eq!(poses[0].len(), 50);
    assert!((poses[0].position().positions() - &positions).norm() < 1e-12);
    assert!(poses[0].orientations()[49].w < -0.3);

    let no_quaternion = dir.path().join("position-only.csv");
    std::fs::write(&no_quaternion, "t,x,y,z\n0,0,0,0\n1,1,1,1\n").unwrap();
    let err = load_poses(&no_quaternion).unwrap_err().to_string();
    assert!(
        err.contains("position-only.csv") && err.contains("qw"),
        "{err}"
    );

    let stretched = dir.path().join("stretched.csv");
    std::fs::write(
        &stretched,
        "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,1,1,1,2,0,0,0\n",
    )
    .unwrap();
    let err = load_poses(&stretched).unwrap_err().to_string();
    assert!(
        err.contains("stretched.csv")
            && err.contains("demonstration 0")
            && err.contains("sample 1"),
        "{err}"
    );
}

#[test]
fn seven_coordinates_are_required() {
    let t = lfd_core::Trajectory::from_positions(vec![0.0, 1.0], DMatrix::zeros(6, 2)).unwrap();
    let err = PoseTrajectory::from_trajectory(&t).unwrap_err().to_string();
    assert!(err.contains("qw"), "{err}");
}

#[test]
fn written_poses_read_back() {
    let (times, positions, quaternions) = flipping_turn(30);
    let pose = PoseTrajectory::new(times, positions, &quaternions).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("poses.csv");
    lfd_core::io::csv::write_poses(&path, &[pose.clone(), pose.clone()]).unwrap();
    let back = load_poses(&path).unwrap();
    assert_eq!(back.len(), 2);
    for (a, b) in back[1].orientations().iter().zip(pose.orientations()) {
        assert!(a.angle_to(b) < 1e-12);
    }
    assert!(
        (back[0].position().positions() - pose.position().positions())
            .abs()
            .max()
            < 1e-12
    );
}
