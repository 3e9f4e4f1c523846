//! DMP with GP forcing: reproduction, adaptation, exact derivatives, degenerate input.

use lfd_core::letters::letter_demos;
use lfd_core::{GpDmp, LfdError, Theta, Trajectory};
use nalgebra::{DMatrix, DVector, dvector};
use proptest::prelude::*;

fn demo_a() -> Trajectory {
    letter_demos('A', 1, 11).unwrap().remove(0)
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
    let demo = letter_demos('G', 1, 4).unwrap().remove(0);
    let dmp = GpDmp::fit(&demo).unwrap();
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
}

#[test]
fn degenerate_inputs_are_typed_errors() {
    // start = goal in y
    let n = 50;
    let t = Trajectory::uniform_times(0.0, 1.0, n);
    let p = DMatrix::from_fn(2, n, |d, k| {
        let u = k as f64 / (n - 1) as f64;
        if d == 0 {
            u
        } else {
            (std::f64::consts::PI * u).sin()
        }
    });
    let closed = Trajectory::from_positions(t.clone(), p).unwrap();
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
