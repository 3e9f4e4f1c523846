//! Orientation skills: the quaternion DMP (reproduction, new goals, exact derivatives, turns past
//! half a revolution), KMP in pose coordinates (via orientations, refusal past half a turn,
//! derivatives) and the pose metrics' gradient.

use std::f64::consts::PI;

use lfd_core::gmm::GmmConfig;
use lfd_core::kmp::KmpConfig;
use lfd_core::pose::quaternion::{angle_between, turn};
use lfd_core::pose::{
    PoseConstraints, PoseCoordinates, PoseDmp, PoseKmp, PoseTrajectory, PoseWaypoint,
    QuaternionDmp, metrics,
};
use lfd_core::{ForcingScaling, Theta, Trajectory};
use nalgebra::{DMatrix, Isometry3, Translation3, UnitQuaternion, Vector3};

fn smooth(u: f64) -> f64 {
    u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
}

/// `n` samples over 2 s: a curved reach, and a turn of `turn` rad about a tilted axis with a
/// wobble about x that starts and ends at rest; `phase` varies the wobble between demonstrations.
fn demo(n: usize, total_turn: f64, phase: f64) -> PoseTrajectory {
    let times = Trajectory::uniform_times(0.0, 2.0, n);
    let axis = Vector3::new(0.2 + 0.3 * phase, 0.1 - 0.4 * phase, 1.0).normalize();
    let start = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5);
    let mut positions = DMatrix::zeros(3, n);
    let mut quaternions = Vec::with_capacity(n);
    for (i, &t) in times.iter().enumerate() {
        let u = t / 2.0;
        let s = smooth(u);
        positions[(0, i)] = 0.4 * s + 0.02 * phase * (PI * s).sin();
        positions[(1, i)] = 0.15 * (PI * s).sin() * (1.0 + 0.2 * phase);
        positions[(2, i)] = 0.3 - 0.1 * s + 0.03 * phase * (2.0 * PI * s).sin();
        let wobble = 0.3 * (PI * s).sin().powi(2) * (1.0 + phase);
        let q = UnitQuaternion::from_scaled_axis(axis * total_turn * s)
            * UnitQuaternion::from_scaled_axis(Vector3::x() * wobble)
            * start;
        quaternions.push(q.into_inner());
    }
    PoseTrajectory::new(times, positions, &quaternions).unwrap()
}

fn max_angle(a: &[UnitQuaternion<f64>], b: &[UnitQuaternion<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| angle_between(p, q))
        .fold(0.0, f64::max)
}

#[test]
fn the_quaternion_dmp_reproduces_its_demonstration() {
    let demo = demo(200, 1.5, 0.0);
    let dmp = QuaternionDmp::fit(&demo).unwrap();
    let q = demo.orientations();
    let out = dmp
        .adapt(Theta::new(1e5, 1e-6), &q[0], &q[q.len() - 1])
        .unwrap();
    let err = max_angle(&out, q);
    assert!(err < 1e-3, "largest reproduction error {err} rad");
}

#[test]
fn the_quaternion_dmp_meets_a_new_goal_exactly() {
    let demo = demo(200, 1.5, 0.0);
    let dmp = QuaternionDmp::fit(&demo).unwrap();
    let start = UnitQuaternion::from_euler_angles(-0.4, 0.6, 1.0);
    let goal = UnitQuaternion::from_euler_angles(0.9, 0.1, -2.0);
    for theta in [Theta::new(2e3, 1e-4), Theta::new(10.0, 1.0)] {
        let out = dmp.adapt(theta, &start, &goal).unwrap();
        assert!(angle_between(&out[0], &start) < 1e-12);
        let end = angle_between(&out[out.len() - 1], &goal);
        assert!(end < 1e-9, "end error {end} rad at {theta:?}");
        for pair in out.windows(2) {
            assert!(pair[0].coords.dot(&pair[1].coords) > 0.9, "sign flip");
        }
    }
}

#[test]
fn a_turn_past_half_a_revolution_adapts_the_demonstrated_way_round() {
    // 250° about one axis: the SO(3) logarithm of start-to-goal would say -110°
    let demo = demo(250, 250f64.to_radians(), 0.0);
    let dmp = QuaternionDmp::fit(&demo).unwrap();
    let q = demo.orientations();
    // a new goal 20° further round, given with the sign a user might pick (w > 0)
    let extra = UnitQuaternion::from_scaled_axis(Vector3::new(0.2, 0.1, 1.0).normalize() * 0.35);
    let mut goal = extra * q[q.len() - 1];
    if goal.w < 0.0 {
        goal = UnitQuaternion::new_unchecked(-goal.into_inner());
    }
    let out = dmp.adapt(Theta::new(1e3, 1e-3), &q[0], &goal).unwrap();
    let mut travelled = 0.0;
    for pair in out.windows(2) {
        assert!(pair[0].coords.dot(&pair[1].coords) > 0.9, "sign flip");
        travelled += turn(&pair[0], &pair[1]).norm();
    }
    assert!(angle_between(&out[out.len() - 1], &goal) < 1e-9);
    // the wobble adds a little; the short way round would be about 90°
    assert!(
        travelled > 265f64.to_radians(),
        "travelled {:.1}°",
        travelled.to_degrees()
    );
}

/// Five-point differences of the world-frame turn of every sample along one parameter.
fn fd_turns(at: impl Fn(f64) -> Vec<UnitQuaternion<f64>>, step: f64) -> DMatrix<f64> {
    let (p2, p1, m1, m2) = (at(2.0), at(1.0), at(-1.0), at(-2.0));
    let centre = at(0.0);
    let n = centre.len();
    DMatrix::from_fn(3, n, |d, k| {
        let t = |q: &[UnitQuaternion<f64>]| turn(&centre[k], &q[k])[d];
        (t(&m2) - t(&p2) + 8.0 * (t(&p1) - t(&m1))) / (12.0 * step)
    })
}

fn assert_close(which: &str, fd: &DMatrix<f64>, exact: &DMatrix<f64>) {
    let scale = exact.abs().max();
    assert!(scale > 0.0, "{which}: derivative vanishes everywhere");
    let err = (fd - exact).abs().max();
    assert!(
        err < 1e-5 * scale,
        "{which}: largest error {err:.3e} of {scale:.3e}"
    );
}

#[test]
fn quaternion_dmp_derivatives_match_finite_differences() {
    let demo = demo(120, 2.0, 0.0);
    let dmp = QuaternionDmp::fit(&demo).unwrap();
    let start = UnitQuaternion::from_euler_angles(-0.4, 0.6, 1.0);
    let goal = UnitQuaternion::from_euler_angles(0.9, 0.1, -2.0);
    let theta = Theta::new(40.0, 0.05);
    let (_, d) = dmp.adapt_with_derivatives(theta, &start, &goal).unwrap();
    let h = 1e-3;
    let fd_k = fd_turns(
        |s| {
            dmp.adapt(
                Theta::new(theta.k_h * (1.0 + s * h), theta.lambda),
                &start,
                &goal,
            )
            .unwrap()
        },
        theta.k_h * h,
    );
    let fd_l = fd_turns(
        |s| {
            dmp.adapt(
                Theta::new(theta.k_h, theta.lambda * (1.0 + s * h)),
                &start,
                &goal,
            )
            .unwrap()
        },
        theta.lambda * h,
    );
    assert_close("k_h", &fd_k, &d.k_h);
    assert_close("lambda", &fd_l, &d.lambda);
}

fn isometry(p: [f64; 3], q: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), q)
}

#[test]
fn pose_dmp_coordinates_and_their_derivatives() {
    let demo = demo(120, 2.0, 0.0);
    let dmp = PoseDmp::fit(&demo, ForcingScaling::Similarity).unwrap();
    let coordinates = PoseCoordinates::for_demos(std::slice::from_ref(&demo)).unwrap();
    let start = isometry(
        [0.05, 0.0, 0.3],
        UnitQuaternion::from_euler_angles(0.2, -0.1, 0.7),
    );
    let goal = isometry(
        [0.5, 0.1, 0.25],
        UnitQuaternion::from_euler_angles(0.5, 0.2, 2.4),
    );
    let theta = Theta::new(40.0, 0.05);
    let pose = dmp.adapt(theta, &start, &goal).unwrap();
    let (c, d) = dmp
        .adapt_coordinates_with_derivatives(theta, &start, &goal, &coordinates)
        .unwrap();
    // the coordinates decode to the same poses
    let decoded = coordinates.decode(&c).unwrap();
    assert!(max_angle(decoded.orientations(), pose.orientations()) < 1e-12);
    assert!(
        (decoded.position().positions() - pose.position().positions())
            .abs()
            .max()
            < 1e-12
    );
    let h = 1e-3;
    let at = |t: Theta| {
        dmp.adapt_coordinates_with_derivatives(t, &start, &goal, &coordinates)
            .unwrap()
            .0
            .positions()
            .clone()
    };
    let five = |f: &dyn Fn(f64) -> DMatrix<f64>, step: f64| {
        (f(-2.0) - f(2.0) + (f(1.0) - f(-1.0)) * 8.0) / (12.0 * step)
    };
    let fd_k = five(
        &|s| at(Theta::new(theta.k_h * (1.0 + s * h), theta.lambda)),
        theta.k_h * h,
    );
    let fd_l = five(
        &|s| at(Theta::new(theta.k_h, theta.lambda * (1.0 + s * h))),
        theta.lambda * h,
    );
    assert_close("k_h", &fd_k, &d.k_h.positions);
    assert_close("lambda", &fd_l, &d.lambda.positions);
}

fn demos() -> Vec<PoseTrajectory> {
    (0..4).map(|i| demo(200, 1.2, 0.5 * i as f64)).collect()
}

#[test]
fn pose_kmp_meets_via_orientations() {
    let demos = demos();
    let via_q = UnitQuaternion::from_euler_angles(0.1, 0.4, 1.3);
    let end_q = UnitQuaternion::from_euler_angles(-0.2, 0.1, 2.0);
    let constraints = PoseConstraints {
        start: None,
        via: vec![(1.0, PoseWaypoint::new(Vector3::new(0.25, 0.2, 0.27), via_q))],
        end: Some(PoseWaypoint::new(Vector3::new(0.45, 0.0, 0.2), end_q)),
    };
    let kmp = PoseKmp::new(
        &demos,
        &constraints,
        &GmmConfig::default(),
        200,
        KmpConfig::default(),
    )
    .unwrap();
    for theta in [Theta::new(100.0, 0.1), Theta::new(20.0, 10.0)] {
        let out = kmp.predict(theta).unwrap();
        let times = out.position().times();
        let at = |t: f64| {
            times
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - t).abs().total_cmp(&(b.1 - t).abs()))
                .unwrap()
                .0
        };
        let via = angle_between(&out.orientations()[at(1.0)], &via_q);
        let end = angle_between(&out.orientations()[out.len() - 1], &end_q);
        assert!(
            via < 1e-4 && end < 1e-4,
            "via {via:.2e}, end {end:.2e} rad at {theta:?}"
        );
    }
}

/// The coordinates' derivatives (the position KMP's, exact: crates/lfd-core/tests/kmp.rs) carried
/// to world-frame turns of the orientations by the left Jacobian.
#[test]
fn coordinate_derivatives_become_orientation_turns() {
    let coordinates = PoseCoordinates::for_demos(&demos()).unwrap();
    let c = coordinates.encode(&demo(80, 2.5, 0.3), "c").unwrap();
    let direction = DMatrix::from_fn(6, c.len(), |r, k| ((r * 7 + k) as f64 * 0.37).sin() * 0.05);
    let exact = coordinates.orientation_derivative(&c, &direction);
    let h = 1e-4;
    let fd = fd_turns(
        |s| {
            let p = c.positions() + &direction * (s * h);
            let t = Trajectory::from_positions(c.times().to_vec(), p).unwrap();
            coordinates.decode(&t).unwrap().orientations().to_vec()
        },
        h,
    );
    assert_close("turns", &fd, &exact);
}

#[test]
fn a_demonstration_past_half_a_turn_from_the_base_is_refused() {
    let demos = vec![demo(100, 200f64.to_radians(), 0.0)];
    let base = demos[0].orientations()[0];
    let coordinates = PoseCoordinates::new(base, 0.1).unwrap();
    let err = PoseKmp::in_coordinates(
        coordinates,
        &demos,
        &PoseConstraints::default(),
        &GmmConfig::default(),
        100,
        KmpConfig::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("pose demonstration 0, sample") && err.contains("180°"),
        "{err}"
    );
    // the middle of the motion as base takes it
    assert!(
        PoseCoordinates::for_demos(&demos)
            .unwrap()
            .encode(&demos[0], "demo")
            .is_ok()
    );
}

#[test]
fn pose_mse_takes_the_geodesic_angle_and_its_gradient_is_exact() {
    let coordinates = PoseCoordinates::for_demos(&demos()).unwrap();
    let a = coordinates.encode(&demo(60, 1.2, 0.0), "a").unwrap();
    let b = coordinates.encode(&demo(60, 1.6, 0.4), "b").unwrap();
    let angles = metrics::orientation_errors(&coordinates, &a, &b).unwrap();
    let pa = coordinates.decode(&a).unwrap();
    let pb = coordinates.decode(&b).unwrap();
    for (i, angle) in angles.iter().enumerate() {
        let direct = angle_between(&pa.orientations()[i], &pb.orientations()[i]);
        assert!((angle - direct).abs() < 1e-12);
    }
    let (gp, _) = metrics::mse_gradient(&coordinates, &a, &b).unwrap();
    let h = 1e-6;
    for (row, col) in [(0, 10), (3, 20), (4, 30), (5, 45)] {
        let shifted = |s: f64| {
            let mut p = a.positions().clone();
            p[(row, col)] += s * h;
            let t = Trajectory::new(a.times().to_vec(), p, a.velocities().clone()).unwrap();
            metrics::mse(&coordinates, &t, &b).unwrap()
        };
        let fd = (shifted(1.0) - shifted(-1.0)) / (2.0 * h);
        assert!(
            (fd - gp[(row, col)]).abs() < 1e-6 * gp[(row, col)].abs().max(1e-3),
            "({row}, {col}): {fd} vs {}",
            gp[(row, col)]
        );
    }
}

#[test]
fn the_same_orientation_given_with_either_sign_is_one_desired_point() {
    let coordinates = PoseCoordinates::for_demos(&demos()).unwrap();
    let q = UnitQuaternion::from_euler_angles(0.3, 0.2, 2.9);
    let minus = UnitQuaternion::new_unchecked(-q.into_inner());
    assert!((coordinates.tangent(&q) - coordinates.tangent(&minus)).norm() < 1e-12);
}
