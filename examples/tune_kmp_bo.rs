//! Tune KMP's `Theta` on a GMM/GMR reference by Bayesian optimization with the learned metric.
//!
//! `cargo run -p autolfd-tests --example tune_kmp_bo`

use lfd_core::gmm::GmmConfig;
use lfd_core::kmp::KmpConfig;
use lfd_core::{Constraints, gmr, letters::letter_demos};
use nalgebra::DVector;
use tuner::{BoConfig, FittedPrimitive, MetricKind, Objective, bayesian_optimization};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let demos = letter_demos('G', 5, 0)?;
    let reference = gmr::reference_from_demos(&demos, &GmmConfig::default(), 200)?;
    // a new start and end; the via-points stay the reference's
    let constraints = Constraints::start_end(
        DVector::from_vec(vec![-4.0, 6.0]),
        DVector::from_vec(vec![2.0, -9.0]),
    );
    let kmp = FittedPrimitive::kmp(&reference, &constraints, KmpConfig::default())?;
    let weights = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/models/letters.safetensors");
    let (encoder, _) = siamese::encoder::Encoder::load(&weights, 2)?;
    let objective = Objective::new(&kmp, MetricKind::Learned, Some(&encoder))?;
    let config = BoConfig {
        evaluations: 30,
        ..BoConfig::default()
    };
    let report = bayesian_optimization(&objective, &lfd_core::ThetaBounds::DEFAULT, &config)?;
    println!(
        "BO, {} evaluations: L {:.3} at (6, 1) -> {:.3} at k_h = {:.3e}, lambda = {:.3e}",
        report.history.len(),
        report.initial_cost,
        report.best_cost,
        report.best_theta.k_h,
        report.best_theta.lambda
    );
    Ok(())
}
