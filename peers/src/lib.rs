//! Independent implementations autolfd is checked and benchmarked against. Each writes what the
//! project's own tests compare with (`candle_reference`) or runs beside it (`benches/bo.rs`).

/// The Branin function, the free objective the Bayesian optimizers are timed on.
pub fn branin(x: [f64; 2]) -> f64 {
    let pi = std::f64::consts::PI;
    let (b, c, t) = (5.1 / (4.0 * pi * pi), 5.0 / pi, 1.0 / (8.0 * pi));
    (x[1] - b * x[0] * x[0] + c * x[0] - 6.0).powi(2) + 10.0 * (1.0 - t) * x[0].cos() + 10.0
}

/// Branin's usual box.
pub const BRANIN_BOX: [(f64, f64); 2] = [(-5.0, 10.0), (0.0, 15.0)];
