//! The evaluation judge: shape up to similarity, desired-point errors, and an abrupt change
//! (jerk ratio above 3) judged worse than every smooth adaptation.

use lfd_core::{Constraints, Trajectory};
use nalgebra::{DMatrix, DVector};
use siamese::judge::{ABRUPT_JERK_RATIO, judge};

/// A smooth 2-D curve (a quarter of an S) sampled at `n` points, `f` applied to each point.
fn curve(n: usize, f: impl Fn(f64, f64, f64) -> (f64, f64)) -> Trajectory {
    let times: Vec<f64> = (0..n).map(|k| k as f64 / (n - 1) as f64).collect();
    let positions = DMatrix::from_fn(2, n, |r, k| {
        let s = times[k];
        let (x, y) = f(s, s * 4.0, (s * std::f64::consts::PI).sin());
        [x, y][r]
    });
    Trajectory::from_positions(times, positions).unwrap()
}

fn demo() -> Trajectory {
    curve(200, |_, x, y| (x, y))
}

fn no_constraints() -> Constraints {
    Constraints::default()
}

#[test]
fn a_similar_copy_is_judged_perfect() {
    // turned by 30°, scaled by 2 and moved: the same shape
    let (s, c) = 30f64.to_radians().sin_cos();
    let moved = curve(200, |_, x, y| {
        (2.0 * (c * x - s * y) + 5.0, 2.0 * (s * x + c * y) - 1.0)
    });
    let j = judge(&demo(), &moved, &no_constraints()).unwrap();
    assert!(j.shape < 1e-6, "{j:?}");
    assert!(!j.abrupt && j.total < 1e-6, "{j:?}");
}

#[test]
fn a_missed_desired_point_counts_relative_to_the_demo_size() {
    let d = demo();
    let end = DVector::from_vec(vec![4.0, 1.0]); // the demo ends at (4, ~0)
    let c = Constraints::start_end(d.start(), end);
    let j = judge(&d, &d, &c).unwrap();
    assert!(
        j.constraints > 0.1 && (j.total - j.constraints - j.shape).abs() < 1e-9,
        "{j:?}"
    );
}

#[test]
fn an_abrupt_adaptation_ranks_behind_a_smooth_distorted_one() {
    let d = demo();
    // one sample jumps: the shape barely changes, the jerk ratio explodes
    let mut spiky = d.positions().clone();
    spiky[(1, 100)] += 0.05;
    let spiky = Trajectory::from_positions(d.times().to_vec(), spiky).unwrap();
    // a smooth but clearly distorted adaptation: the bump flattened to half
    let flattened = curve(200, |_, x, y| (x, 0.5 * y));
    let (a, s) = (
        judge(&d, &spiky, &no_constraints()).unwrap(),
        judge(&d, &flattened, &no_constraints()).unwrap(),
    );
    assert!(a.jerk_ratio > ABRUPT_JERK_RATIO && a.abrupt, "{a:?}");
    assert!(
        !s.abrupt && s.shape > a.shape,
        "spike {a:?}, flattened {s:?}"
    );
    assert!(
        a.total > 1.0 && a.total > s.total,
        "spike {a:?}, flattened {s:?}"
    );
}
