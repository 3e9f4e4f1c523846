//! Pose problems tuned by the same loop: exact gradients of every metric in pose coordinates,
//! and GD and BO on a pose DMP and a pose KMP.

use std::f64::consts::PI;

use lfd_core::gmm::GmmConfig;
use lfd_core::kmp::KmpConfig;
use lfd_core::pose::quaternion::angle_between;
use lfd_core::pose::{PoseConstraints, PoseKmp, PoseTrajectory, PoseWaypoint};
use lfd_core::{ForcingScaling, Theta, ThetaBounds, Trajectory};
use nalgebra::{DMatrix, UnitQuaternion, Vector3};
use siamese::{Encoder, EncoderConfig};
use tuner::{BoConfig, FittedPrimitive, GdConfig, MetricKind, Objective};

/// A reach over 2 s turning 1.4 rad about a tilted axis with a wobble; `phase` varies it.
fn demo(phase: f64) -> PoseTrajectory {
    let n = 150;
    let times = Trajectory::uniform_times(0.0, 2.0, n);
    let axis = Vector3::new(0.2 + 0.3 * phase, 0.1 - 0.4 * phase, 1.0).normalize();
    let start = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5);
    let mut positions = DMatrix::zeros(3, n);
    let mut quaternions = Vec::new();
    for (i, &t) in times.iter().enumerate() {
        let u = t / 2.0;
        let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
        positions[(0, i)] = 0.4 * s + 0.02 * phase * (PI * s).sin();
        positions[(1, i)] = 0.15 * (PI * s).sin() * (1.0 + 0.2 * phase);
        positions[(2, i)] = 0.3 - 0.1 * s + 0.03 * phase * (2.0 * PI * s).sin();
        let wobble = 0.3 * (PI * s).sin().powi(2) * (1.0 + phase);
        let q = UnitQuaternion::from_scaled_axis(axis * 1.4 * s)
            * UnitQuaternion::from_scaled_axis(Vector3::x() * wobble)
            * start;
        quaternions.push(q.into_inner());
    }
    PoseTrajectory::new(times, positions, &quaternions).unwrap()
}

fn new_end() -> PoseWaypoint {
    PoseWaypoint::new(
        Vector3::new(0.3, -0.1, 0.15),
        UnitQuaternion::from_euler_angles(0.6, 0.3, 2.2),
    )
}

fn pose_dmp() -> FittedPrimitive {
    let constraints = PoseConstraints {
        start: Some(PoseWaypoint::new(
            Vector3::new(0.05, 0.05, 0.32),
            UnitQuaternion::from_euler_angles(0.1, -0.3, 0.2),
        )),
        via: Vec::new(),
        end: Some(new_end()),
    };
    FittedPrimitive::pose_dmp(&demo(0.0), ForcingScaling::Similarity, &constraints).unwrap()
}

fn pose_kmp() -> FittedPrimitive {
    let demos: Vec<_> = (0..4).map(|i| demo(0.5 * i as f64)).collect();
    let constraints = PoseConstraints {
        start: None,
        via: vec![(
            1.0,
            PoseWaypoint::new(
                Vector3::new(0.25, 0.2, 0.27),
                UnitQuaternion::from_euler_angles(0.1, 0.4, 1.3),
            ),
        )],
        end: Some(new_end()),
    };
    let kmp = PoseKmp::new(
        &demos,
        &constraints,
        &GmmConfig::default(),
        150,
        KmpConfig::default(),
    )
    .unwrap();
    FittedPrimitive::pose_kmp(kmp)
}

fn check_log_gradient(obj: &Objective, theta: Theta, tol: f64) {
    let (c, g) = obj.value_and_log_gradient(theta).unwrap();
    assert!((c - obj.value(theta).unwrap()).abs() < 1e-6 * c.abs().max(1.0));
    let h = 1e-3;
    for i in 0..2 {
        let (mut lp, mut lm) = (theta.to_log(), theta.to_log());
        lp[i] += h;
        lm[i] -= h;
        let fd = (obj.value(Theta::from_log(lp)).unwrap()
            - obj.value(Theta::from_log(lm)).unwrap())
            / (2.0 * h);
        assert!(
            (fd - g[i]).abs() <= tol * g[i].abs().max(1e-2 * c.abs()),
            "{:?} component {i}: fd {fd} vs exact {}",
            obj.kind(),
            g[i]
        );
    }
}

#[test]
fn pose_objectives_have_exact_gradients() {
    let dmp = pose_dmp();
    let enc = Encoder::new(EncoderConfig::letters(), 3).unwrap();
    let theta = Theta::new(50.0, 0.1);
    check_log_gradient(
        &Objective::new(&dmp, MetricKind::Mse, None).unwrap(),
        theta,
        1e-5,
    );
    // the encoder computes in f32
    let learned = Objective::new(&dmp, MetricKind::Learned, Some(&enc)).unwrap();
    check_log_gradient(&learned, theta, 2e-2);
    let kmp = pose_kmp();
    let theta = Theta::new(20.0, 5.0);
    check_log_gradient(
        &Objective::new(&kmp, MetricKind::Mle, None).unwrap(),
        theta,
        1e-4,
    );
    check_log_gradient(
        &Objective::new(&kmp, MetricKind::Mse, None).unwrap(),
        theta,
        1e-4,
    );
}

#[test]
fn pose_mse_is_the_geodesic_one() {
    let dmp = pose_dmp();
    let theta = Theta::new(50.0, 0.1);
    let adapted = dmp.adapt(theta).unwrap();
    let costs = dmp.costs(&adapted, None).unwrap();
    let coordinates = dmp.pose_coordinates().unwrap();
    let geodesic = lfd_core::pose::metrics::mse(coordinates, &adapted, dmp.reference()).unwrap();
    let chordal = lfd_core::metrics::mse(&adapted, dmp.reference()).unwrap();
    assert_eq!(costs.mse, geodesic);
    assert!(
        (geodesic - chordal).abs() > 1e-9 * geodesic,
        "the two should differ here"
    );
}

#[test]
fn gd_and_bo_tune_a_pose_dmp_and_the_goal_pose_stays_met() {
    let dmp = pose_dmp();
    let enc = Encoder::new(EncoderConfig::letters(), 7).unwrap();
    let bounds = ThetaBounds::DEFAULT;
    for metric in [MetricKind::Learned, MetricKind::Mse] {
        let obj = Objective::new(&dmp, metric, Some(&enc)).unwrap();
        let gd = tuner::gradient_descent(&obj, &bounds, &GdConfig::default()).unwrap();
        assert!(
            gd.best_cost < gd.initial_cost,
            "{metric:?} GD did not improve"
        );
        let bo = tuner::bayesian_optimization(
            &obj,
            &bounds,
            &BoConfig {
                evaluations: 30,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(bo.best_cost <= bo.initial_cost, "{metric:?} BO");
        let pose = dmp.adapt_pose(bo.best_theta).unwrap();
        let end = angle_between(&pose.orientations()[pose.len() - 1], &new_end().orientation);
        assert!(end < 1e-9, "{metric:?}: goal orientation missed by {end}");
    }
}

#[test]
fn bo_tunes_a_pose_kmp_by_mle() {
    let kmp = pose_kmp();
    let obj = Objective::new(&kmp, MetricKind::Mle, None).unwrap();
    let bo = tuner::bayesian_optimization(
        &obj,
        &ThetaBounds::DEFAULT,
        &BoConfig {
            evaluations: 30,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(bo.best_cost <= bo.initial_cost);
    let pose = kmp.adapt_pose(bo.best_theta).unwrap();
    let end = angle_between(&pose.orientations()[pose.len() - 1], &new_end().orientation);
    assert!(end < 1e-4, "goal orientation missed by {end}");
}
