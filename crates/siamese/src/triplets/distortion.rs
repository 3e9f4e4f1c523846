//! The distortions a plain negative is made of, at a severity.

use nalgebra::DMatrix;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::setting::{Setting, random_offset};
use crate::shape;

/// A way of distorting an adaptation into a plain negative while keeping its constraints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Distortion {
    /// Blended toward the straight line between its endpoints.
    Flattened,
    /// Smoothed in time until its corners go.
    Oversmoothed,
    /// A full circle traced somewhere along it.
    Loop,
    /// A narrow bump.
    Kink,
    /// Band-limited jitter (12–40 cycles per trajectory).
    Jitter,
    /// Stretched perpendicular to the line from its start to its end.
    Stretched,
    /// Squashed toward the line from its start to its end.
    Squashed,
}

impl Distortion {
    /// Every distortion, in the order draws index them (the triplet data hash depends on it).
    pub const ALL: [Distortion; 7] = [
        Distortion::Flattened,
        Distortion::Oversmoothed,
        Distortion::Loop,
        Distortion::Kink,
        Distortion::Jitter,
        Distortion::Stretched,
        Distortion::Squashed,
    ];

    /// The name reports print.
    pub fn name(self) -> &'static str {
        match self {
            Distortion::Flattened => "flattened",
            Distortion::Oversmoothed => "oversmoothed",
            Distortion::Loop => "loop",
            Distortion::Kink => "kink",
            Distortion::Jitter => "jitter",
            Distortion::Stretched => "stretched",
            Distortion::Squashed => "squashed",
        }
    }
}

/// Applies distortion `kind` at `severity` in `[0, 1]` to an adaptation `base`, then re-meets
/// the via-point widely so that constraints stay met and only the shape differs.
pub(crate) fn distort(
    kind: Distortion,
    severity: f64,
    base: &DMatrix<f64>,
    s: &Setting,
    rng: &mut ChaCha8Rng,
) -> DMatrix<f64> {
    let o = base.nrows();
    let sev = severity.clamp(0.0, 1.0);
    let out = match kind {
        Distortion::Flattened => shape::flatten(base, 0.9 * sev),
        Distortion::Oversmoothed => shape::oversmooth(base, 0.15 * sev),
        Distortion::Loop => shape::add_loop(
            base,
            rng.random_range(0.2..0.8),
            rng.random_range(0.08..0.2),
            0.3 * sev * s.size,
        ),
        Distortion::Kink => {
            let d = random_offset(rng, o, 0.4 * sev * s.size, 0.4 * sev * s.size + 1e-9);
            shape::bump(
                base,
                rng.random_range(0.15..0.85),
                rng.random_range(0.01..0.03),
                &d,
            )
        }
        Distortion::Jitter => shape::jitter(base, 0.05 * sev * s.size, rng),
        Distortion::Stretched => shape::stretch_across(base, 1.0 + 1.6 * sev),
        Distortion::Squashed => shape::stretch_across(base, 1.0 / (1.0 + 2.0 * sev)),
    };
    s.through_via(&out, 0.15)
}
