//! The distortions a plain negative is made of, at a severity.

use nalgebra::DMatrix;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::setting::{Setting, random_offset};
use crate::shape;

pub(crate) const DISTORTIONS: [&str; 7] = [
    "flattened",
    "oversmoothed",
    "loop",
    "kink",
    "jitter",
    "stretched",
    "squashed",
];

/// Applies distortion `kind` at `severity` in `[0, 1]` to an adaptation `base`, then re-meets
/// the via-point widely so that constraints stay met and only the shape differs.
pub(crate) fn distort(
    kind: &str,
    severity: f64,
    base: &DMatrix<f64>,
    s: &Setting,
    rng: &mut ChaCha8Rng,
) -> DMatrix<f64> {
    let o = base.nrows();
    let sev = severity.clamp(0.0, 1.0);
    let out = match kind {
        "flattened" => shape::flatten(base, 0.9 * sev),
        "oversmoothed" => shape::oversmooth(base, 0.15 * sev),
        "loop" => shape::add_loop(
            base,
            rng.random_range(0.2..0.8),
            rng.random_range(0.08..0.2),
            0.3 * sev * s.size,
        ),
        "kink" => {
            let d = random_offset(rng, o, 0.4 * sev * s.size, 0.4 * sev * s.size + 1e-9);
            shape::bump(
                base,
                rng.random_range(0.15..0.85),
                rng.random_range(0.01..0.03),
                &d,
            )
        }
        "jitter" => shape::jitter(base, 0.05 * sev * s.size, rng),
        "stretched" => shape::stretch_across(base, 1.0 + 1.6 * sev),
        "squashed" => shape::stretch_across(base, 1.0 / (1.0 + 2.0 * sev)),
        other => unreachable!("unknown distortion {other}"),
    };
    s.through_via(&out, 0.15)
}
