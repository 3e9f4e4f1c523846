//! Limits on KMP and DMP adaptations: kept at the solver's rows and on the dense grid, exact
//! `Theta` derivatives through the active set, contradictions refused by name.

use lfd_core::gmm::{Gmm, GmmConfig};
use lfd_core::gmr;
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::letters::letter_demos;
use lfd_core::{
    Constraints, GpDmp, Limited, Limits, Quantity, Theta, ThetaDerivatives, Trajectory,
};
use nalgebra::{DVector, dvector};

fn kmp_g() -> Kmp {
    let demos = letter_demos('G', 5, 0).unwrap();
    let gmm = Gmm::fit_demos(&demos, &GmmConfig::default()).unwrap();
    let grid = Trajectory::uniform_times(0.01, 2.0, 200);
    let reference = gmr::regress(&gmm, &grid).unwrap();
    let constraints = Constraints::start_end(dvector![8.0, 10.0], dvector![-3.0, 1.0]);
    Kmp::new(&reference, &constraints, KmpConfig::default()).unwrap()
}

fn dmp_a() -> (GpDmp, DVector<f64>, DVector<f64>) {
    let demo = letter_demos('A', 1, 0).unwrap().remove(0);
    let dmp = GpDmp::fit_scaled(&demo, lfd_core::ForcingScaling::Similarity).unwrap();
    let start = demo.start() + dvector![1.0, -0.5];
    let goal = demo.end() + dvector![2.0, 1.0];
    (dmp, start, goal)
}

/// A bound that cuts `share` of `traj`'s range off the top of axis `axis`.
fn cut(traj: &Trajectory, axis: usize, share: f64, quantity: Quantity) -> Limits {
    let row = match quantity {
        Quantity::Position => traj.positions().row(axis).into_owned(),
        Quantity::Velocity => traj.velocities().row(axis).into_owned(),
    };
    let (lo, hi) = (row.min(), row.max());
    let bound = hi - share * (hi - lo);
    let name = ["x", "y"][axis];
    Limits::parse_bounds(&format!("{name}<={bound}"), quantity, 2).unwrap()
}

fn assert_kept(limited: &Limited, unconstrained: &Trajectory, limits: &Limits) {
    let size = unconstrained.extent();
    let before = limits.violation(unconstrained);
    assert!(
        before.position > 0.02 * size || before.velocity > 0.02 * size,
        "the unconstrained adaptation should break the limits: {before:?}"
    );
    let e = limited.enforcement;
    assert!(
        e.solver_violation <= 1e-6 * size,
        "solver rows: {e:?} (size {size})"
    );
    let dense = limits.violation(&limited.trajectory);
    assert!(dense.position <= 1e-3 * size, "dense {dense:?}");
    assert!(dense.velocity <= 1e-3 * size, "dense {dense:?}");
    assert!(e.active > 0);
}

/// Central differences of the limited trajectory in `ln k_h` and `ln lambda` against the exact
/// derivatives (times `k_h` and `lambda`).
fn check_derivatives(
    f: impl Fn(Theta) -> Limited,
    theta: Theta,
    exact: &ThetaDerivatives,
    size: f64,
) {
    let h = 1e-5;
    for (which, exact) in [(0, &exact.k_h), (1, &exact.lambda)] {
        let at = |s: f64| {
            let mut x = theta.to_log();
            x[which] += s;
            f(Theta::from_log(x)).trajectory
        };
        let (a, b) = (at(h), at(-h));
        let scale = if which == 0 { theta.k_h } else { theta.lambda };
        let numeric = (a.positions() - b.positions()) / (2.0 * h);
        let analytic = &exact.positions * scale;
        let err = (&numeric - &analytic).amax();
        assert!(
            err <= 1e-4 * size.max(numeric.amax()),
            "parameter {which}: max error {err:e} (numeric max {:e})",
            numeric.amax()
        );
    }
}

#[test]
fn kmp_keeps_bounds_on_the_dense_grid_with_exact_derivatives() {
    let kmp = kmp_g();
    let theta = Theta::new(6.0, 1.0);
    let free = kmp.predict(theta).unwrap();
    // in the middle of the skill: the desired start and end lie outside the cuts
    let middle = |l: Limits| Limits {
        limits: l.limits.into_iter().map(|l| l.during(0.3, 1.7)).collect(),
    };
    let limits = middle(cut(&free, 0, 0.15, Quantity::Position)).and(middle(cut(
        &free,
        1,
        0.1,
        Quantity::Position,
    )));
    let limited = kmp.predict_limited(theta, &limits, true).unwrap();
    assert_kept(&limited, &free, &limits);
    // the desired points still hold
    assert!((limited.trajectory.start() - dvector![8.0, 10.0]).norm() < 1e-2);
    check_derivatives(
        |t| kmp.predict_limited(t, &limits, false).unwrap(),
        theta,
        limited.derivatives.as_ref().unwrap(),
        free.extent(),
    );
}

#[test]
fn kmp_keeps_a_velocity_limit_and_a_windowed_half_space() {
    let kmp = kmp_g();
    let theta = Theta::new(30.0, 0.5);
    let free = kmp.predict(theta).unwrap();
    let speed = cut(&free, 0, 0.3, Quantity::Velocity);
    let side = Limits::parse_half_space("1,1>=2@0.5:1.5", Quantity::Position, 2, false).unwrap();
    let limits = speed.and(side);
    let limited = kmp.predict_limited(theta, &limits, false).unwrap();
    assert_kept(&limited, &free, &limits);
}

#[test]
fn dmp_keeps_bounds_with_exact_derivatives() {
    let (dmp, start, goal) = dmp_a();
    let theta = Theta::new(50.0, 0.01);
    let free = dmp.adapt(theta, &start, &goal).unwrap();
    let limits = cut(&free, 1, 0.15, Quantity::Position);
    let limited = dmp
        .adapt_limited(theta, &start, &goal, &limits, true)
        .unwrap();
    assert_kept(&limited, &free, &limits);
    // the start is where it was asked for, the end where the unconstrained rollout ends
    assert!((limited.trajectory.start() - &start).norm() < 1e-12);
    assert!((limited.trajectory.end() - free.end()).norm() < 1e-9 * free.extent());
    check_derivatives(
        |t| dmp.adapt_limited(t, &start, &goal, &limits, false).unwrap(),
        theta,
        limited.derivatives.as_ref().unwrap(),
        free.extent(),
    );
}

#[test]
fn dmp_keeps_a_velocity_bound() {
    let (dmp, start, goal) = dmp_a();
    let theta = Theta::DEFAULT;
    let free = dmp.adapt(theta, &start, &goal).unwrap();
    let limits = cut(&free, 0, 0.25, Quantity::Velocity);
    let limited = dmp
        .adapt_limited(theta, &start, &goal, &limits, false)
        .unwrap();
    assert_kept(&limited, &free, &limits);
}

#[test]
fn limits_that_cannot_hold_together_are_refused_by_name() {
    let kmp = kmp_g();
    // an empty triangle: no pair of these is contradictory, the three are
    let limits = Limits::parse_bounds("x>=1,y>=1@0.4:0.8", Quantity::Position, 2)
        .unwrap()
        .and(Limits::parse_half_space("-1,-1>=-1@0.5:0.7", Quantity::Position, 2, false).unwrap());
    let e = kmp
        .predict_limited(Theta::DEFAULT, &limits, false)
        .unwrap_err()
        .to_string();
    // no desired point lies in the windows, so the refusal comes from the QP's certificate
    assert!(
        e.contains("x>=1@0.4:0.8") && e.contains("-1,-1>=-1"),
        "the refusal should name the conflicting limits: {e}"
    );
    let (dmp, start, goal) = dmp_a();
    let bad =
        Limits::parse_bounds(&format!("x<={}", start[0] - 1.0), Quantity::Position, 2).unwrap();
    let e = dmp
        .adapt_limited(Theta::DEFAULT, &start, &goal, &bad, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("the start"), "{e}");
}

#[test]
fn no_limits_change_nothing() {
    let kmp = kmp_g();
    let theta = Theta::DEFAULT;
    let limited = kmp.predict_limited(theta, &Limits::none(), false).unwrap();
    assert_eq!(limited.trajectory, kmp.predict(theta).unwrap());
}
