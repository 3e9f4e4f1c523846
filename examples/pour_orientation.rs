//! Adapt a pour — position and orientation — to a new bowl and a different tip, tune its
//! `Theta` with the learned metric by Bayesian optimization, and check the goal pose.
//!
//! `cargo run --release -p autolfd-tests --example pour_orientation`

use lfd_core::pose::quaternion::angle_between;
use lfd_core::pose::{PoseConstraints, PoseWaypoint, pour_demos};
use lfd_core::{ForcingScaling, ThetaBounds};
use nalgebra::{UnitQuaternion, Vector3};
use tuner::{BoConfig, FittedPrimitive, MetricKind, Objective, bayesian_optimization};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let demo = pour_demos(1, 0)?.remove(0);
    // the bowl moved 20 cm to the left, the cup turned towards it and tipped 2.4 rad
    let heading = UnitQuaternion::from_scaled_axis(Vector3::z() * 1.1);
    let tipped = UnitQuaternion::from_scaled_axis(heading * Vector3::x() * 2.4) * heading;
    let end = PoseWaypoint::new(Vector3::new(0.4, 0.3, 0.3), tipped);
    let constraints = PoseConstraints {
        end: Some(end.clone()),
        ..PoseConstraints::default()
    };
    let dmp = FittedPrimitive::pose_dmp(&demo, ForcingScaling::Similarity, &constraints)?;
    let weights = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/models/letters.safetensors");
    let (encoder, _) = siamese::encoder::Encoder::load(&weights, 2)?;
    let objective = Objective::new(&dmp, MetricKind::Learned, Some(&encoder))?;
    let config = BoConfig {
        evaluations: 30,
        ..BoConfig::default()
    };
    let report = bayesian_optimization(&objective, &ThetaBounds::DEFAULT, &config)?;
    let pour = dmp.adapt_pose(report.best_theta)?;
    let last = pour.len() - 1;
    println!(
        "BO, {} evaluations: L {:.3} -> {:.3} at k_h = {:.3e}, lambda = {:.3e}; the cup ends \
         {:.1e} rad from the goal orientation, {:.1e} m from the goal position",
        report.history.len(),
        report.initial_cost,
        report.best_cost,
        report.best_theta.k_h,
        report.best_theta.lambda,
        angle_between(&pour.orientations()[last], &end.orientation),
        (pour.pose(last).translation.vector - end.position).norm(),
    );
    Ok(())
}
