//! [`Theta`] = `[k_h, lambda]`, the hyperparameters every movement primitive here is tuned by.

use serde::{Deserialize, Serialize};

use crate::error::{LfdError, Result};

/// Kernel width `k_h` (in `k(a, b) = exp(-k_h (a - b)^2)`) and regularisation `lambda`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Theta {
    /// Inverse squared length scale of the squared-exponential kernel.
    pub k_h: f64,
    /// Regularisation: the GP noise variance (DMP) or the weight of the reference covariance (KMP).
    pub lambda: f64,
}

/// Box bounds on [`Theta`]; tuners search inside them in log space.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ThetaBounds {
    /// `(min, max)` of `k_h`.
    pub k_h: (f64, f64),
    /// `(min, max)` of `lambda`.
    pub lambda: (f64, f64),
}

impl Theta {
    /// The reference defaults of the KMP code, `k_h = 6`, `lambda = 1`; also the DMP's default.
    pub const DEFAULT: Theta = Theta {
        k_h: 6.0,
        lambda: 1.0,
    };

    /// A new `Theta`.
    pub fn new(k_h: f64, lambda: f64) -> Self {
        Theta { k_h, lambda }
    }

    /// `[ln k_h, ln lambda]`.
    pub fn to_log(self) -> [f64; 2] {
        [self.k_h.ln(), self.lambda.ln()]
    }

    /// Inverse of [`Theta::to_log`].
    pub fn from_log(log: [f64; 2]) -> Self {
        Theta::new(log[0].exp(), log[1].exp())
    }

    /// Fails unless both values are finite and inside `bounds`.
    pub fn check(self, bounds: &ThetaBounds) -> Result<()> {
        for (name, value, (lo, hi)) in [
            ("k_h", self.k_h, bounds.k_h),
            ("lambda", self.lambda, bounds.lambda),
        ] {
            if !value.is_finite() || value < lo || value > hi {
                return Err(LfdError::ThetaOutOfBounds {
                    name,
                    value,
                    lo,
                    hi,
                });
            }
        }
        Ok(())
    }
}

impl Default for Theta {
    fn default() -> Self {
        Theta::DEFAULT
    }
}

impl ThetaBounds {
    /// Bounds within which every primitive here is tested to give finite output:
    /// `k_h` in `[0.1, 1e6]`, `lambda` in `[1e-6, 1e3]`.
    pub const DEFAULT: ThetaBounds = ThetaBounds {
        k_h: (0.1, 1e6),
        lambda: (1e-6, 1e3),
    };

    /// Clamps `theta` into the box.
    pub fn clamp(&self, theta: Theta) -> Theta {
        Theta::new(
            theta.k_h.clamp(self.k_h.0, self.k_h.1),
            theta.lambda.clamp(self.lambda.0, self.lambda.1),
        )
    }

    /// The box in log space: `[(ln min k_h, ln max k_h), (ln min lambda, ln max lambda)]`.
    pub fn log_box(&self) -> [(f64, f64); 2] {
        [
            (self.k_h.0.ln(), self.k_h.1.ln()),
            (self.lambda.0.ln(), self.lambda.1.ln()),
        ]
    }

    /// A `Theta` drawn log-uniformly over the box (`k_h` first, then `lambda`, each from the
    /// half-open range `[ln min, ln max)`): how random starts, random-Theta runs and triplet
    /// samples pick a `Theta`.
    pub fn sample_log_uniform<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> Theta {
        let [k_h, lambda] = self.log_box();
        Theta::from_log([
            rng.random_range(k_h.0..k_h.1),
            rng.random_range(lambda.0..lambda.1),
        ])
    }
}

impl Default for ThetaBounds {
    fn default() -> Self {
        ThetaBounds::DEFAULT
    }
}
