//! Adapt a handwritten letter to a new start and end with the GP-forcing DMP.
//!
//! `cargo run -p autolfd-tests --example adapt_letter`

use lfd_core::{GpDmp, Theta, letters::letter_demos, metrics};
use nalgebra::DVector;

fn main() -> lfd_core::Result<()> {
    // the project's own handwriting: three seeded demonstrations of `A`
    let demos = letter_demos('A', 3, 0)?;
    let dmp = GpDmp::fit(&demos[0])?;
    let start = DVector::from_vec(vec![-5.0, -12.0]);
    let end = DVector::from_vec(vec![1.0, -1.0]);
    for theta in [Theta::DEFAULT, Theta::new(50.0, 0.1)] {
        let adapted = dmp.adapt(theta, &start, &end)?;
        println!(
            "k_h = {:>5}, lambda = {:>4}: {} points ending at {:.2?}, MSE to the demo {:.1}",
            theta.k_h,
            theta.lambda,
            adapted.len(),
            adapted.end().as_slice(),
            metrics::mse(&adapted, dmp.demo())?
        );
    }
    Ok(())
}
