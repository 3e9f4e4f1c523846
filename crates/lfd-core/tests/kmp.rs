//! GMM/GMR reference and KMP: the reference demo's via-points, exact derivatives, bad input.

use lfd_core::gmm::{Gmm, GmmConfig};
use lfd_core::gmr::{self, Reference};
use lfd_core::kmp::{DerivativeKernel, Kmp, KmpConfig};
use lfd_core::letters::letter_demos;
use lfd_core::{Constraints, LfdError, Theta, Trajectory, ViaPoint, Waypoint};
use nalgebra::{DMatrix, dvector};

fn reference_g(n_grid: usize) -> Reference {
    let demos = letter_demos('G', 5, 0).unwrap();
    let gmm = Gmm::fit_demos(&demos, &GmmConfig::default()).unwrap();
    assert!(
        gmm.converged,
        "EM did not converge in {} iterations",
        gmm.iterations
    );
    // 0.005 … 2.0 s: for n_grid = 400 the reference code's grid with dt = 0.005
    let grid = Trajectory::uniform_times(0.005, 2.0, n_grid);
    gmr::regress(&gmm, &grid).unwrap()
}

/// The reference KMP demo's four desired points `[pos, vel]` for letter G.
fn reference_demo_constraints() -> Constraints {
    let via = |t: f64, p: [f64; 4]| ViaPoint {
        t,
        point: Waypoint::with_velocity(dvector![p[0], p[1]], dvector![p[2], p[3]]),
    };
    Constraints {
        start: None,
        via: vec![
            via(0.005, [8.0, 10.0, -50.0, 0.0]),
            via(0.25, [-1.0, 6.0, -25.0, -40.0]),
            via(1.2, [8.0, -4.0, 30.0, 10.0]),
            via(2.0, [-3.0, 1.0, -10.0, 3.0]),
        ],
        end: None,
    }
}

fn max_jerk_ratio(t: &Trajectory, r: &Trajectory) -> f64 {
    // third differences of positions, adapted against reference
    let j = |x: &Trajectory| {
        let p = x.positions();
        (3..x.len())
            .map(|k| {
                (p.column(k) - p.column(k - 1) * 3.0 + p.column(k - 2) * 3.0 - p.column(k - 3))
                    .norm()
            })
            .fold(0.0, f64::max)
    };
    j(t) / j(r)
}

#[test]
fn gmr_reference_follows_the_demos() {
    let r = reference_g(400);
    assert_eq!(r.len(), 400);
    let demos = letter_demos('G', 5, 0).unwrap();
    // the mean of the demos at t = 1 s and the GMR mean there agree to a small fraction of the size
    let (p, _) = r.mean.sample(1.0);
    let avg = demos
        .iter()
        .map(|d| d.sample(1.0).0)
        .fold(dvector![0.0, 0.0], |a, b| a + b)
        / 5.0;
    assert!((&p - &avg).norm() < 1.5, "GMR {p:?} vs demo mean {avg:?}");
    for c in &r.covariances {
        assert!(c.clone().cholesky().is_some());
    }
}

#[test]
fn reference_demo_via_points_are_met_smoothly() {
    let r = reference_g(400);
    let c = reference_demo_constraints();
    let kmp = Kmp::new(&r, &c, KmpConfig::default()).unwrap();
    let out = kmp.predict(Theta::new(6.0, 1.0)).unwrap();
    let size = r.mean.extent();
    for v in &c.via {
        let (p, vel) = out.sample(v.t);
        let e = (p - &v.point.position).norm();
        assert!(
            e < 0.01 * size,
            "via at {} s missed by {e} (size {size})",
            v.t
        );
        let ev = (vel - v.point.velocity.as_ref().unwrap()).norm();
        assert!(ev < 0.05 * 50.0, "velocity at {} s off by {ev}", v.t);
    }
    let ratio = max_jerk_ratio(&out, &r.mean);
    assert!(
        ratio < 20.0,
        "adapted jerk is {ratio}x the reference's: not smooth"
    );
}

#[test]
fn finite_difference_kernel_agrees_with_the_analytic_one() {
    let r = reference_g(200);
    let c = reference_demo_constraints();
    let a = Kmp::new(&r, &c, KmpConfig::default())
        .unwrap()
        .predict(Theta::DEFAULT)
        .unwrap();
    let f = Kmp::new(
        &r,
        &c,
        KmpConfig::default().kernel(DerivativeKernel::FiniteDifference { delta: 1e-3 }),
    )
    .unwrap()
    .predict(Theta::DEFAULT)
    .unwrap();
    let d = (a.positions() - f.positions()).abs().max();
    assert!(d < 0.05, "FD and analytic kernels differ by {d}");
}

#[test]
fn exact_derivatives_match_central_differences() {
    let r = reference_g(100);
    let mut c = reference_demo_constraints();
    c.via[1].point.velocity = None; // one free velocity
    // delta = 0.05: with 1e-3 the kernel's own second difference carries rounding noise that the
    // finite-difference *check* amplifies (its error falls as 1/h); the formulas are the same.
    for kernel in [
        DerivativeKernel::Analytic,
        DerivativeKernel::FiniteDifference { delta: 0.05 },
    ] {
        let kmp = Kmp::new(&r, &c, KmpConfig::default().kernel(kernel)).unwrap();
        for theta in [Theta::new(6.0, 1.0), Theta::new(60.0, 0.05)] {
            let (_, d) = kmp.predict_with_derivatives(theta).unwrap();
            // five-point central differences: truncation O(h⁴) lets h be large enough that the
            // rounding noise of the stiff solve (pinned points have variance 1e-6) stays small
            let h = 1e-3;
            for (which, exact) in [("k_h", &d.k_h), ("lambda", &d.lambda)] {
                let shift = |s: f64| {
                    if which == "k_h" {
                        Theta::new(theta.k_h * (1.0 + s * h), theta.lambda)
                    } else {
                        Theta::new(theta.k_h, theta.lambda * (1.0 + s * h))
                    }
                };
                let step = if which == "k_h" {
                    theta.k_h * h
                } else {
                    theta.lambda * h
                };
                let at: Vec<Trajectory> = [2.0, 1.0, -1.0, -2.0]
                    .iter()
                    .map(|&s| kmp.predict(shift(s)).unwrap())
                    .collect();
                let stencil = |f: &dyn Fn(&Trajectory) -> DMatrix<f64>| {
                    (f(&at[3]) - f(&at[0]) + (f(&at[1]) - f(&at[2])) * 8.0) / (12.0 * step)
                };
                for (fd, ex) in [
                    (stencil(&|t| t.positions().clone()), &exact.positions),
                    (stencil(&|t| t.velocities().clone()), &exact.velocities),
                ] {
                    let scale = ex.abs().max();
                    let worst = fd
                        .iter()
                        .zip(ex.iter())
                        .filter(|(_, b)| b.abs() > 1e-3 * scale)
                        .map(|(a, b)| (a - b).abs() / b.abs())
                        .fold(0.0, f64::max);
                    assert!(
                        worst <= 1e-5,
                        "{kernel:?} {which} at {theta:?}: relative error {worst:e}"
                    );
                }
            }
        }
    }
}

#[test]
fn insertion_replaces_near_points_and_appends_others() {
    let r = reference_g(100); // grid step 0.0201 s
    let n = r.len();
    let near = Constraints {
        via: vec![ViaPoint {
            t: 0.505,
            point: Waypoint::position(dvector![0.0, 0.0]),
        }],
        ..Default::default()
    };
    assert_eq!(
        Kmp::new(&r, &near, KmpConfig::default())
            .unwrap()
            .training_len(),
        n
    );
    // a reference with a gap in time: a desired point inside the gap is appended
    let demos = letter_demos('G', 5, 0).unwrap();
    let gmm = Gmm::fit_demos(&demos, &GmmConfig::default()).unwrap();
    let mut times = Trajectory::uniform_times(0.0, 1.0, 50);
    times.extend(Trajectory::uniform_times(1.5, 2.0, 25));
    let gapped = gmr::regress(&gmm, &times).unwrap();
    let inside_gap = Constraints {
        via: vec![ViaPoint {
            t: 1.25,
            point: Waypoint::position(dvector![0.0, 0.0]),
        }],
        ..Default::default()
    };
    let kmp = Kmp::new(&gapped, &inside_gap, KmpConfig::default()).unwrap();
    assert_eq!(kmp.training_len(), 76);
    let out = kmp.predict(Theta::DEFAULT).unwrap();
    assert_eq!(
        out.len(),
        75,
        "predictions stay on the reference's own times"
    );
}

#[test]
fn start_and_end_pin_the_first_and_last_grid_points() {
    let r = reference_g(200);
    let c = Constraints::start_end(dvector![-9.0, 3.0], dvector![10.0, -8.0]);
    let out = Kmp::new(&r, &c, KmpConfig::default())
        .unwrap()
        .predict(Theta::DEFAULT)
        .unwrap();
    assert!((out.start() - dvector![-9.0, 3.0]).norm() < 0.05);
    assert!((out.end() - dvector![10.0, -8.0]).norm() < 0.05);
}

#[test]
fn bad_constraints_are_clear_errors() {
    let r = reference_g(100);
    let outside = Constraints {
        via: vec![ViaPoint {
            t: 2.5,
            point: Waypoint::position(dvector![0.0, 0.0]),
        }],
        ..Default::default()
    };
    let msg = Kmp::new(&r, &outside, KmpConfig::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("outside the demonstration's time range"),
        "{msg}"
    );

    let mut singular = Waypoint::position(dvector![0.0, 0.0]);
    singular.covariance = Some(DMatrix::zeros(4, 4));
    let c = Constraints {
        start: Some(singular),
        ..Default::default()
    };
    assert!(matches!(
        Kmp::new(&r, &c, KmpConfig::default()),
        Err(LfdError::NotPositiveDefinite { .. })
    ));

    let mut bad_ref = r.clone();
    bad_ref.covariances[10] = DMatrix::from_diagonal(&dvector![1.0, 1.0, -1e-12, 1.0]);
    let kmp = Kmp::new(&bad_ref, &Constraints::default(), KmpConfig::default()).unwrap();
    assert_eq!(kmp.warnings().len(), 1, "{:?}", kmp.warnings());
    let c3 = Constraints::start_end(dvector![0.0, 0.0, 0.0], dvector![1.0, 1.0, 1.0]);
    assert!(matches!(
        Kmp::new(&r, &c3, KmpConfig::default()),
        Err(LfdError::Dimension { .. })
    ));
}

#[test]
fn predictive_covariance_shrinks_at_pinned_points() {
    let r = reference_g(100);
    let c = Constraints {
        via: vec![ViaPoint {
            t: 1.0,
            point: Waypoint::position(dvector![0.0, 0.0]),
        }],
        ..Default::default()
    };
    let kmp = Kmp::new(&r, &c, KmpConfig::default()).unwrap();
    let pinned = kmp.predict_covariance(Theta::DEFAULT, 1.0).unwrap();
    let free = kmp.predict_covariance(Theta::DEFAULT, 1.5).unwrap();
    assert!(
        pinned[(0, 0)] < 0.1 * free[(0, 0)],
        "pinned {} vs free {}",
        pinned[(0, 0)],
        free[(0, 0)]
    );
}

#[test]
fn a_via_point_between_grid_times_is_met_at_its_own_time_even_with_a_narrow_kernel() {
    let reference = reference_g(100);
    let grid = reference.mean.times().to_vec();
    // a third of a step after a grid time: it replaces that grid point
    let t = grid[40] + (grid[41] - grid[40]) / 3.0;
    let target = reference.mean.sample(t).0 + dvector![3.0, -2.0];
    let constraints = Constraints {
        start: None,
        via: vec![ViaPoint {
            t,
            point: Waypoint::position(target.clone()),
        }],
        end: None,
    };
    let kmp = Kmp::new(&reference, &constraints, KmpConfig::default()).unwrap();
    assert_eq!(kmp.output_times()[40], t);
    for k_h in [10.0, 1e3, 1e5] {
        let out = kmp.predict(Theta::new(k_h, 1e-3)).unwrap();
        assert_eq!(out.len(), grid.len());
        let error = (out.position(40) - &target).norm();
        assert!(error < 1e-2, "k_h = {k_h}: via missed by {error}");
        // nowhere does the narrow kernel leave a hole in the trajectory
        let far = (0..out.len())
            .map(|k| (out.position(k) - reference.mean.position(k)).norm())
            .fold(0.0, f64::max);
        assert!(
            far < 4.0,
            "k_h = {k_h}: a point {far} away from the reference"
        );
    }
}

/// The same letter in centimetres and in metres: the default pins are relative to the
/// reference's own variances, so the adaptation is the same up to the unit (lambda weighs
/// covariances, in units of length^-2, so it scales by 100^2 with them).
#[test]
fn desired_points_are_pinned_alike_in_any_unit() {
    let cm = reference_g(100);
    let to_m = |r: &Reference| Reference {
        mean: Trajectory::new(
            r.mean.times().to_vec(),
            r.mean.positions() * 0.01,
            r.mean.velocities() * 0.01,
        )
        .unwrap(),
        covariances: r.covariances.iter().map(|c| c * 1e-4).collect(),
    };
    let m = to_m(&cm);
    let constraints = |s: f64| Constraints {
        start: Some(Waypoint::position(dvector![9.0, 8.0] * s)),
        via: vec![ViaPoint {
            t: 1.0,
            point: Waypoint::position(dvector![-7.0, -5.0] * s),
        }],
        end: Some(Waypoint::position(dvector![3.0, 1.0] * s)),
    };
    let out_cm = Kmp::new(&cm, &constraints(1.0), KmpConfig::default())
        .unwrap()
        .predict(Theta::new(1.0, 1e-3))
        .unwrap();
    let out_m = Kmp::new(&m, &constraints(0.01), KmpConfig::default())
        .unwrap()
        .predict(Theta::new(1.0, 10.0))
        .unwrap();
    let worst = (out_cm.positions() * 0.01 - out_m.positions()).abs().max();
    assert!(worst < 1e-6 * cm.mean.extent(), "differ by {worst} m");
    assert!(constraints(0.01).errors(&out_m).max() < 1e-3 * m.mean.extent());
}
