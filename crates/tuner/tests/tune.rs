//! Objectives' exact gradients, and both optimizers on a letter.

use lfd_core::gmm::GmmConfig;
use lfd_core::gmr;
use lfd_core::kmp::KmpConfig;
use lfd_core::letters::letter_demos;
use lfd_core::{Constraints, GpDmp, Theta, ThetaBounds, Trajectory, ViaPoint, Waypoint};
use nalgebra::dvector;
use siamese::{Encoder, EncoderConfig};
use tuner::{BoConfig, FittedPrimitive, GdConfig, MetricKind, Objective};

fn shipped_encoder() -> Encoder {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/models/letters.safetensors");
    Encoder::load(&path, 2).expect("shipped letter weights").0
}

/// The README's example: A's first demo adapted from (-5, -12) to (1, -1).
fn readme_a(demo: &Trajectory) -> FittedPrimitive {
    let c = Constraints::start_end(dvector![-5.0, -12.0], dvector![1.0, -1.0]);
    FittedPrimitive::from_dmp(GpDmp::fit(demo).unwrap(), &c).unwrap()
}

fn check_log_gradient(obj: &Objective, theta: Theta, tol: f64) {
    let (c, g) = obj.value_and_log_gradient(theta).unwrap();
    assert!((c - obj.value(theta).unwrap()).abs() < 1e-6 * c.abs().max(1.0));
    let h = 1e-3;
    for i in 0..2 {
        let mut lp = theta.to_log();
        let mut lm = theta.to_log();
        lp[i] += h;
        lm[i] -= h;
        let fd = (obj.value(Theta::from_log(lp)).unwrap()
            - obj.value(Theta::from_log(lm)).unwrap())
            / (2.0 * h);
        assert!(
            (fd - g[i]).abs() <= tol * g[i].abs().max(1e-2),
            "component {i}: fd {fd} vs exact {}",
            g[i]
        );
    }
}

#[test]
fn objective_gradients_are_exact() {
    let demo = letter_demos('A', 1, 2).unwrap().remove(0);
    let c = Constraints::start_end(dvector![-9.0, -11.0], dvector![0.0, -1.0]);
    let dmp = FittedPrimitive::from_dmp(GpDmp::fit(&demo).unwrap(), &c).unwrap();
    let enc = Encoder::new(EncoderConfig::letters(), 3).unwrap();
    let mse = Objective::new(&dmp, MetricKind::Mse, None).unwrap();
    check_log_gradient(&mse, Theta::new(50.0, 0.1), 1e-5);
    // the encoder computes in f32: its gradient agrees to single-precision accuracy
    let learned = Objective::new(&dmp, MetricKind::Learned, Some(&enc)).unwrap();
    check_log_gradient(&learned, Theta::new(50.0, 0.1), 2e-2);

    let demos = letter_demos('G', 5, 0).unwrap();
    let r = gmr::reference_from_demos(&demos, &GmmConfig::default(), 100).unwrap();
    let c = Constraints {
        start: Some(Waypoint::position(dvector![9.0, 8.0])),
        via: vec![ViaPoint {
            t: 1.0,
            point: Waypoint::position(dvector![-7.0, -5.0]),
        }],
        end: Some(Waypoint::position(dvector![3.0, 1.0])),
    };
    let kmp = FittedPrimitive::kmp(&r, &c, KmpConfig::default()).unwrap();
    let mle = Objective::new(&kmp, MetricKind::Mle, None).unwrap();
    check_log_gradient(&mle, Theta::new(20.0, 0.5), 1e-4);
    let fr = Objective::new(&kmp, MetricKind::Frechet, None).unwrap();
    assert!(fr.value_and_log_gradient(Theta::DEFAULT).is_err());

    // The composite: L plus the weighted squared constraint errors, with its exact gradient. A
    // soft via-point (a user's loose covariance) lets KMP trade it off: the term is active.
    let mut soft = Waypoint::position(dvector![-7.0, -5.0]);
    soft.covariance = Some(nalgebra::DMatrix::from_diagonal(&dvector![
        4.0, 4.0, 1e3, 1e3
    ]));
    let c = Constraints {
        via: vec![ViaPoint {
            t: 1.0,
            point: soft,
        }],
        ..c
    };
    let kmp = FittedPrimitive::kmp(&r, &c, KmpConfig::default()).unwrap();
    let composite = Objective::new(&kmp, MetricKind::LearnedConstrained, Some(&enc)).unwrap();
    let plain = Objective::new(&kmp, MetricKind::Learned, Some(&enc)).unwrap();
    let radius = r.mean.rms_radius();
    let theta = Theta::new(20.0, 0.5);
    let adapted = kmp.adapt(theta).unwrap();
    let (e2, _) = c.squared_error_and_gradient(&adapted);
    assert!(
        c.errors(&adapted).max() > 0.05 * radius,
        "the term must be active here"
    );
    let expected = plain.value(theta).unwrap() + tuner::CONSTRAINT_WEIGHT * e2 / radius.powi(2);
    assert!((composite.value(theta).unwrap() - expected).abs() < 1e-6 * expected);
    check_log_gradient(&composite, theta, 2e-2);
}

#[test]
fn gd_and_bo_lower_the_learned_cost_of_a_dmp_adaptation() {
    let enc = shipped_encoder();
    let demo = letter_demos('A', 10, 0).unwrap().remove(0);
    let g = dvector![1.0, -1.0];
    let dmp = readme_a(&demo);
    let obj = Objective::new(&dmp, MetricKind::Learned, Some(&enc)).unwrap();
    let bounds = ThetaBounds::DEFAULT;
    let gd = tuner::gradient_descent(&obj, &bounds, &GdConfig::default()).unwrap();
    assert_eq!(gd.history.len(), 31);
    assert_eq!(gd.initial_theta, Theta::DEFAULT);
    assert!(
        gd.best_cost < 0.8 * gd.initial_cost,
        "GD: {} -> {}",
        gd.initial_cost,
        gd.best_cost
    );
    let bo_cfg = BoConfig {
        evaluations: 40,
        ..Default::default()
    };
    let bo = tuner::bayesian_optimization(&obj, &bounds, &bo_cfg).unwrap();
    assert_eq!(bo.history.len(), 40);
    assert!(
        bo.best_cost < obj.value(Theta::DEFAULT).unwrap(),
        "BO best {} vs default",
        bo.best_cost
    );
    let again = tuner::bayesian_optimization(&obj, &bounds, &bo_cfg).unwrap();
    assert_eq!(bo.best_theta, again.best_theta, "same seed, same result");
    let best = dmp.adapt(bo.best_theta).unwrap();
    assert!((best.end() - &g).norm() < 0.05 * demo.extent());
}

/// With a step far too large for the valley, the fixed-step descent climbs out of it while the
/// line search halves its steps until each one descends.
#[test]
fn line_search_descends_where_a_fixed_step_overshoots() {
    let enc = shipped_encoder();
    let demo = letter_demos('A', 10, 0).unwrap().remove(0);
    let dmp = readme_a(&demo);
    let obj = Objective::new(&dmp, MetricKind::Learned, Some(&enc)).unwrap();
    let bounds = ThetaBounds::DEFAULT;
    let config = |line_search| GdConfig {
        learning_rate: 50.0,
        max_step: 3.0,
        line_search,
        ..GdConfig::default()
    };
    let fixed = tuner::gradient_descent(&obj, &bounds, &config(false)).unwrap();
    let searched = tuner::gradient_descent(&obj, &bounds, &config(true)).unwrap();
    assert_eq!(searched.optimizer, tuner::OptimizerKind::GdLs);
    let last = fixed.history.last().unwrap().cost;
    assert!(
        last > 1.2 * fixed.best_cost,
        "the fixed step should climb out of the valley it reached: last {last}, best {}",
        fixed.best_cost
    );
    assert!(
        searched.best_cost <= fixed.best_cost,
        "line search {} against fixed step {}",
        searched.best_cost,
        fixed.best_cost
    );
    assert!(
        searched.best_cost < 0.2 * searched.initial_cost,
        "GD with line search: {} -> {}",
        searched.initial_cost,
        searched.best_cost
    );
}

/// A negative or NaN learning rate and iteration counts past the caps are refused before any
/// work, naming what is wrong.
#[test]
fn hostile_optimizer_settings_are_refused() {
    let demo = letter_demos('A', 1, 0).unwrap().remove(0);
    let dmp = readme_a(&demo);
    let objective = Objective::new(&dmp, MetricKind::Mse, None).unwrap();
    let bounds = ThetaBounds::DEFAULT;
    for learning_rate in [-5.0, 0.0, f64::NAN, f64::INFINITY] {
        let config = GdConfig {
            learning_rate,
            ..GdConfig::default()
        };
        let message = tuner::gradient_descent(&objective, &bounds, &config)
            .unwrap_err()
            .to_string();
        assert!(message.contains("learning rate"), "{message}");
    }
    let config = GdConfig {
        iterations: usize::MAX,
        ..GdConfig::default()
    };
    let message = tuner::gradient_descent(&objective, &bounds, &config)
        .unwrap_err()
        .to_string();
    assert!(message.contains("at most 10000"), "{message}");
    let config = BoConfig {
        evaluations: 1_000_000_000,
        ..BoConfig::default()
    };
    let message = tuner::bayesian_optimization(&objective, &bounds, &config)
        .unwrap_err()
        .to_string();
    assert!(message.contains("at most 2000"), "{message}");
}

/// Tuning under limits: every evaluation is the limited adaptation (the learned cost's exact
/// gradient holds through the active set), GD and BO both lower the cost, and the best
/// adaptation keeps the limits on the dense grid.
#[test]
fn tuning_under_limits_keeps_them_and_lowers_the_learned_cost() {
    let enc = shipped_encoder();
    let demo = letter_demos('A', 10, 0).unwrap().remove(0);
    let free = readme_a(&demo);
    let unlimited = free.adapt(Theta::DEFAULT).unwrap();
    // cut the top fifth of the letter off in the middle of the skill
    let (lo, hi) = (
        unlimited.positions().row(1).min(),
        unlimited.positions().row(1).max(),
    );
    let bound = hi - 0.2 * (hi - lo);
    let limits = lfd_core::Limits::parse_bounds(
        &format!("y<={bound}@0.3:1.7"),
        lfd_core::Quantity::Position,
        2,
    )
    .unwrap();
    assert!(limits.violation(&unlimited).position > 0.05 * demo.extent());
    let dmp = readme_a(&demo).with_limits(limits.clone()).unwrap();
    let obj = Objective::new(&dmp, MetricKind::Learned, Some(&enc)).unwrap();
    check_log_gradient(&obj, Theta::new(20.0, 0.1), 2e-2);
    let bounds = ThetaBounds::DEFAULT;
    let gd = tuner::gradient_descent(&obj, &bounds, &GdConfig::default()).unwrap();
    assert!(
        gd.best_cost < gd.initial_cost,
        "GD: {} -> {}",
        gd.initial_cost,
        gd.best_cost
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
    assert!(bo.best_cost <= bo.history[0].cost);
    for theta in [gd.best_theta, bo.best_theta] {
        let best = dmp.adapt(theta).unwrap();
        let v = limits.violation(&best);
        assert!(v.position <= 1e-6 * demo.extent(), "{theta:?}: {v:?}");
    }
}
