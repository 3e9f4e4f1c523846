//! DMP with GP forcing: reproduction, adaptation, exact derivatives, degenerate input.

use lfd_core::dmp::similarity_between;
use lfd_core::letters::letter_demos;
use lfd_core::{ForcingScaling, GpDmp, LfdError, Theta, Trajectory};
use nalgebra::{DMatrix, DVector, dvector};
use proptest::prelude::*;

fn demo_a() -> Trajectory {
    letter_demos('A', 1, 11).unwrap().remove(0)
}

/// `n` uniform samples over `duration` of the planar curve `u -> point(u)`, `u` in [0, 1].
fn planar(n: usize, duration: f64, point: impl Fn(f64) -> [f64; 2]) -> Trajectory {
    let p = DMatrix::from_fn(2, n, |d, k| point(k as f64 / (n - 1) as f64)[d]);
    Trajectory::from_positions(Trajectory::uniform_times(0.0, duration, n), p).unwrap()
}

#[test]
fn reproduces_its_demo_with_small_lambda() {
    let demo = demo_a();
    let dmp = GpDmp::fit(&demo).unwrap();
    let out = dmp
        .adapt(Theta::new(1e5, 1e-6), &demo.start(), &demo.end())
        .unwrap();
    let err = (out.positions() - demo.positions()).abs().max();
    assert!(err < 1e-3 * demo.extent(), "max reproduction error {err}");
}

#[test]
fn adapts_to_a_new_goal() {
    let demo = demo_a();
    let dmp = GpDmp::fit(&demo).unwrap();
    let (s, g) = (dvector![-5.0, -12.0], dvector![12.0, -3.0]);
    let out = dmp.adapt(Theta::new(2e3, 1e-4), &s, &g).unwrap();
    assert_eq!(out.start(), s);
    let end_err = (out.end() - &g).norm();
    assert!(end_err < 0.02 * demo.extent(), "end error {end_err}");
}

fn fd_check(theta: Theta) {
    fd_check_scaled(theta, ForcingScaling::PerAxis);
}

fn fd_check_scaled(theta: Theta, scaling: ForcingScaling) {
    let demo = letter_demos('G', 1, 4).unwrap().remove(0);
    let dmp = GpDmp::fit_scaled(&demo, scaling).unwrap();
    let (s, g) = (dvector![9.0, 7.0], dvector![3.0, -2.0]);
    let (_, d) = dmp.adapt_with_derivatives(theta, &s, &g).unwrap();
    for (which, exact) in [("k_h", &d.k_h), ("lambda", &d.lambda)] {
        // five-point central differences with a relative step: truncation O(h⁴), so h can be
        // large enough that rounding in the GP solve does not dominate
        let h = 1e-3;
        let at = |sign: f64| {
            let t = if which == "k_h" {
                Theta::new(theta.k_h * (1.0 + sign * h), theta.lambda)
            } else {
                Theta::new(theta.k_h, theta.lambda * (1.0 + sign * h))
            };
            dmp.adapt(t, &s, &g).unwrap()
        };
        let step = if which == "k_h" {
            theta.k_h * h
        } else {
            theta.lambda * h
        };
        let (p2, p1, m1, m2) = (at(2.0), at(1.0), at(-1.0), at(-2.0));
        let fd_p = (m2.positions() - p2.positions() + (p1.positions() - m1.positions()) * 8.0)
            / (12.0 * step);
        let fd_v = (m2.velocities() - p2.velocities() + (p1.velocities() - m1.velocities()) * 8.0)
            / (12.0 * step);
        for (fd, ex) in [(&fd_p, &exact.positions), (&fd_v, &exact.velocities)] {
            let scale = ex.abs().max();
            assert!(scale > 0.0, "{which}: derivative vanishes everywhere");
            let mut worst: f64 = 0.0;
            for (a, b) in fd.iter().zip(ex.iter()) {
                if b.abs() > 1e-3 * scale {
                    worst = worst.max((a - b).abs() / b.abs());
                }
            }
            assert!(
                worst <= 1e-5,
                "{which} at {theta:?}: worst relative error {worst:e}"
            );
        }
    }
}

#[test]
fn exact_derivatives_match_central_differences() {
    fd_check(Theta::new(6.0, 1.0));
    fd_check(Theta::new(200.0, 0.01));
    fd_check(Theta::new(5e3, 1e-3));
    fd_check_scaled(Theta::new(6.0, 1.0), ForcingScaling::Similarity);
    fd_check_scaled(Theta::new(5e3, 1e-3), ForcingScaling::Similarity);
}

/// With similarity scaling, adapting to endpoints moved by a similarity is that similarity
/// applied to the demo's own reproduction, at any `Theta` (the dynamics are linear).
#[test]
fn similarity_scaling_adapts_by_the_similarity_of_the_endpoints() {
    for (letter, dim) in [('G', 2), ('S', 3)] {
        let mut demo = letter_demos(letter, 1, 3).unwrap().remove(0);
        if dim == 3 {
            // lift the letter into 3-D with some depth so that the rotation is a real 3-D one
            let p = demo.positions();
            let n = p.ncols();
            let q = DMatrix::from_fn(3, n, |d, k| {
                if d < 2 {
                    p[(d, k)]
                } else {
                    3.0 * (k as f64 / n as f64 * 3.0).sin()
                }
            });
            demo = Trajectory::from_positions(demo.times().to_vec(), q).unwrap();
        }
        let dmp = GpDmp::fit_scaled(&demo, ForcingScaling::Similarity).unwrap();
        let (x0, g) = (demo.start(), demo.end());
        let mut offset = DVector::zeros(dim);
        offset[0] = 4.0;
        offset[1] = -7.0;
        let mut turned = DVector::zeros(dim);
        turned[0] = -(g[1] - x0[1]) * 0.6;
        turned[1] = (g[0] - x0[0]) * 0.6;
        if dim == 3 {
            turned[2] = 2.0;
        }
        let (s, e) = (&x0 + &offset, &x0 + &offset + &turned);
        let map = similarity_between(&(&g - &x0), &turned);
        assert!(((&map * (&g - &x0)) - &turned).norm() < 1e-9 * turned.norm());
        for theta in [Theta::new(6.0, 1.0), Theta::new(3e3, 1e-4)] {
            let own = dmp.adapt(theta, &x0, &g).unwrap();
            let adapted = dmp.adapt(theta, &s, &e).unwrap();
            let mut expected = &map * own.positions();
            for mut c in expected.column_iter_mut() {
                c += &s - &map * &x0;
            }
            let err = (adapted.positions() - expected).abs().max();
            assert!(
                err < 1e-9 * demo.extent(),
                "{letter} in {dim}-D at {theta:?}: {err}"
            );
        }
        // half a turn: start and goal swapped
        let flipped = dmp.adapt(Theta::new(3e3, 1e-4), &g, &x0).unwrap();
        assert!((flipped.end() - &x0).norm() < 0.02 * demo.extent());
    }
}

/// A start and goal level in one axis defeat the per-axis forcing (it divides by that gap) but
/// not the similarity's, which keeps the letter's shape when the new endpoints are level too.
#[test]
fn similarity_scaling_keeps_a_shape_whose_endpoints_are_level() {
    let demo = planar(200, 2.0, |u| {
        [10.0 * u, 6.0 * (std::f64::consts::PI * u).sin()]
    });
    assert!(matches!(
        GpDmp::fit(&demo),
        Err(LfdError::DegenerateDemo { dim: 1, .. })
    ));
    let dmp = GpDmp::fit_scaled(&demo, ForcingScaling::Similarity).unwrap();
    // a closed loop has no start-to-goal direction at all
    let angle = |u: f64| std::f64::consts::TAU * u;
    let closed = planar(100, 1.0, |u| [angle(u).cos(), angle(u).sin()]);
    assert!(matches!(
        GpDmp::fit_scaled(&closed, ForcingScaling::Similarity),
        Err(LfdError::ClosedDemo { .. })
    ));
    let (s, g) = (dvector![2.0, 3.0], dvector![2.0, 23.0]);
    let out = dmp.adapt(Theta::new(3e3, 1e-4), &s, &g).unwrap();
    // the arch turned a quarter and doubled: its bulge now points along -x, 12 high
    let bulge = out.positions().row(0).min();
    assert!((bulge - (2.0 - 12.0)).abs() < 0.2, "bulge at x = {bulge}");
    assert!((out.end() - &g).norm() < 0.02 * 20.0);
}

#[test]
fn degenerate_inputs_are_typed_errors() {
    // start = goal in y
    let closed = planar(50, 1.0, |u| [u, (std::f64::consts::PI * u).sin()]);
    assert!(matches!(
        GpDmp::fit(&closed),
        Err(LfdError::DegenerateDemo { dim: 1, .. })
    ));

    let short =
        Trajectory::from_positions(vec![0.0, 1.0], DMatrix::from_row_slice(1, 2, &[0.0, 1.0]))
            .unwrap();
    assert!(matches!(GpDmp::fit(&short), Err(LfdError::Invalid(_))));

    let dmp = GpDmp::fit(&demo_a()).unwrap();
    let nan = dvector![f64::NAN, 0.0];
    assert!(matches!(
        dmp.adapt(Theta::DEFAULT, &nan, &dvector![1.0, 1.0]),
        Err(LfdError::NonFinite { .. })
    ));
    assert!(matches!(
        dmp.adapt(
            Theta::DEFAULT,
            &dvector![0.0, 0.0, 0.0],
            &dvector![1.0, 1.0]
        ),
        Err(LfdError::Dimension { .. })
    ));
    assert!(matches!(
        dmp.adapt(
            Theta::new(f64::NAN, 1.0),
            &dvector![0.0, 0.0],
            &dvector![1.0, 1.0]
        ),
        Err(LfdError::ThetaOutOfBounds { .. })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn output_is_finite_within_bounds(log_k in (0.1f64).ln()..(1e6f64).ln(), log_l in (1e-6f64).ln()..(1e3f64).ln(),
                                       sx in -15.0f64..15.0, sy in -15.0f64..15.0, gx in -15.0f64..15.0, gy in -15.0f64..15.0) {
        let dmp = GpDmp::fit(&demo_a()).unwrap();
        let theta = Theta::new(log_k.exp(), log_l.exp());
        let (out, d) = dmp.adapt_with_derivatives(theta, &DVector::from_vec(vec![sx, sy]), &DVector::from_vec(vec![gx, gy])).unwrap();
        prop_assert!(out.positions().iter().all(|v| v.is_finite()));
        prop_assert!(d.k_h.positions.iter().chain(d.lambda.positions.iter()).all(|v| v.is_finite()));
    }

    #[test]
    fn unchanged_endpoints_reproduce_the_demo(seed in 0u64..1000) {
        let demo = letter_demos('G', 1, seed).unwrap().remove(0);
        let dmp = GpDmp::fit(&demo).unwrap();
        let out = dmp.adapt(Theta::new(1e4, 1e-5), &demo.start(), &demo.end()).unwrap();
        let err = (out.positions() - demo.positions()).abs().max();
        prop_assert!(err < 0.01 * demo.extent(), "reproduction error {}", err);
    }

    #[test]
    fn new_goal_is_reached(gx in -15.0f64..15.0, gy in -15.0f64..15.0) {
        let demo = demo_a();
        let dmp = GpDmp::fit(&demo).unwrap();
        let g = DVector::from_vec(vec![gx, gy]);
        let out = dmp.adapt(Theta::new(1e3, 1e-3), &demo.start(), &g).unwrap();
        prop_assert!((out.end() - &g).norm() < 0.02 * demo.extent());
    }
}

#[test]
fn log_uniform_theta_stays_in_the_bounds_and_follows_its_seed() {
    use rand::SeedableRng;
    let bounds = lfd_core::ThetaBounds::DEFAULT;
    let draw = |seed| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..200)
            .map(|_| bounds.sample_log_uniform(&mut rng))
            .collect::<Vec<_>>()
    };
    let thetas = draw(7);
    assert_eq!(thetas, draw(7));
    assert_ne!(thetas, draw(8));
    for t in &thetas {
        t.check(&bounds).expect("inside the bounds");
    }
    // log-uniform: about half the draws below the log-midpoint of k_h
    let mid = (bounds.k_h.0.ln() + bounds.k_h.1.ln()) / 2.0;
    let below = thetas.iter().filter(|t| t.k_h.ln() < mid).count();
    assert!(
        (60..140).contains(&below),
        "{below} of 200 below the midpoint"
    );
}
