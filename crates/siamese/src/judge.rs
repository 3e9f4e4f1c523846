//! The evaluation judge: how good an adaptation is, for *evaluating* metrics and tuners only.
//! It never makes a training label and is never a tuning objective.
//!
//! `J = shape + constraints + roughness + abrupt`:
//! - `shape`: RMS distance between the adapted and the demo positions after the best
//!   similarity alignment (rotation, uniform scale, translation; Procrustes), relative to the
//!   demo's RMS radius, both resampled to 100 points;
//! - `constraints`: the largest desired-point error relative to the demo's RMS radius, plus,
//!   with limits ([`judge_within`]), the largest limit violation on the dense check grid
//!   relative to the same radius and the share of check times at which a limit is broken;
//! - `roughness`: `0.1 · ln(max(1, jerk ratio / 3))`, the largest jerk of the aligned adaptation
//!   over the demo's — abrupt jumps are distortions a shape distance alone misses;
//! - `abrupt`: 1 when the jerk ratio exceeds [`ABRUPT_JERK_RATIO`], else 0. An abrupt change is
//!   a failed adaptation (the method's own reading: such a path loses the block in physics), so
//!   it ranks behind every smooth adaptation whatever its shape; this is a settled definition,
//!   not a knob.

use lfd_core::{Constraints, Limits, Trajectory};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::frame::DemoFrame;

/// The jerk ratio above which an adaptation is abrupt: judged a failure.
pub const ABRUPT_JERK_RATIO: f64 = 3.0;

/// The judge's parts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Judgement {
    /// Procrustes shape residual / demo radius.
    pub shape: f64,
    /// Largest constraint error / demo radius.
    pub constraints: f64,
    /// Jerk ratio of the aligned adaptation to the demo.
    pub jerk_ratio: f64,
    /// The jerk ratio exceeds [`ABRUPT_JERK_RATIO`].
    pub abrupt: bool,
    /// `(limit, check time)` pairs of the dense grid broken by more than
    /// [`LIMIT_SLACK`] of the demo's radius ([`judge_within`]; absent without limits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_violations: Option<usize>,
    /// `shape + constraints + roughness + (1 if abrupt)`: lower is better.
    pub total: f64,
}

const POINTS: usize = 100;

/// Positions of `a` aligned onto `b` (both `O x N`) by the best similarity transform.
pub fn procrustes_align(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.ncols() as f64;
    let ca = a.column_sum() / n;
    let cb = b.column_sum() / n;
    let a0 = DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)] - ca[i]);
    let b0 = DMatrix::from_fn(b.nrows(), b.ncols(), |i, j| b[(i, j)] - cb[i]);
    let m = &b0 * a0.transpose();
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v"));
    let mut d = DMatrix::identity(a.nrows(), a.nrows());
    if (&u * &vt).determinant() < 0.0 {
        let last = a.nrows() - 1;
        d[(last, last)] = -1.0;
    }
    let r = &u * &d * &vt;
    let trace: f64 = (0..a.nrows())
        .map(|i| svd.singular_values[i] * d[(i, i)])
        .sum();
    let s = trace / a0.norm_squared().max(1e-300);
    let mut out = &r * a0 * s;
    for mut c in out.column_iter_mut() {
        c += &cb;
    }
    out
}

/// Largest third difference: an abrupt jump anywhere shows, however short.
fn max_jerk(p: &DMatrix<f64>) -> f64 {
    let n = p.ncols();
    (3..n)
        .map(|k| {
            (p.column(k) - p.column(k - 1) * 3.0 + p.column(k - 2) * 3.0 - p.column(k - 3)).norm()
        })
        .fold(0.0, f64::max)
}

/// Judges `adapted` against `demo` under `constraints`.
pub fn judge(
    demo: &Trajectory,
    adapted: &Trajectory,
    constraints: &Constraints,
) -> Result<Judgement> {
    judge_within(demo, adapted, constraints, &Limits::none())
}

/// A limit broken by less than this share of the demo's radius is not counted broken.
pub const LIMIT_SLACK: f64 = 1e-4;

/// [`judge`] for an adaptation that must keep `limits`: its constraints term adds the largest
/// dense-grid violation (relative to the demo's radius) and the share of broken check pairs.
pub fn judge_within(
    demo: &Trajectory,
    adapted: &Trajectory,
    constraints: &Constraints,
    limits: &Limits,
) -> Result<Judgement> {
    let frame = DemoFrame::of(demo)?;
    let d = demo.resample(POINTS)?;
    let a = adapted.resample(POINTS)?;
    let aligned = procrustes_align(a.positions(), d.positions());
    let shape = ((&aligned - d.positions()).norm_squared() / POINTS as f64).sqrt() / frame.scale;
    let mut constraints_err = constraints.errors(adapted).max() / frame.scale;
    let mut limit_violations = None;
    if !limits.is_empty() {
        let slack = LIMIT_SLACK * frame.scale;
        let speed = slack / demo.duration().max(f64::MIN_POSITIVE);
        let broken = limits.violation_count(adapted, slack, speed);
        let checks: usize = limits
            .check_times(adapted.start_time(), adapted.end_time())
            .iter()
            .map(|&t| limits.limits.iter().filter(|l| l.active_at(t)).count())
            .sum();
        let worst = limits.violation(adapted);
        // a velocity violation counts as the distance it makes over the skill's duration
        constraints_err += (worst.position + worst.velocity * demo.duration()) / frame.scale
            + broken as f64 / checks.max(1) as f64;
        limit_violations = Some(broken);
    }
    let jerk_ratio = max_jerk(&aligned) / max_jerk(d.positions()).max(1e-300);
    let roughness = 0.1 * (jerk_ratio / 3.0).max(1.0).ln();
    let abrupt = jerk_ratio > ABRUPT_JERK_RATIO;
    Ok(Judgement {
        shape,
        constraints: constraints_err,
        jerk_ratio,
        abrupt,
        limit_violations,
        total: shape + constraints_err + roughness + if abrupt { 1.0 } else { 0.0 },
    })
}
