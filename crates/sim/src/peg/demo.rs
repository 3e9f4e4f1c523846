//! The project's own peg-in-hole demonstration: a human-like 3-D approach over the table that
//! ends with a pause above the hole and a vertical descent into it.
//!
//! Scripted and seeded: phase timing, arc height and a fading hand wobble vary from seed to seed,
//! the last part (hover, descent) is exactly vertical as a careful demonstrator's would be.

use lfd_core::Trajectory;
use nalgebra::{DMatrix, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use lfd_core::trajectory::min_jerk;

/// How a peg demonstration is scripted.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PegDemoSpec {
    /// Where the tip starts (m, world).
    pub start: [f64; 3],
    /// Duration (s).
    pub duration: f64,
    /// Sample rate (Hz).
    #[serde(default = "default_rate")]
    pub rate: f64,
    /// Height of the hover point above the hole's top (m).
    #[serde(default = "default_hover")]
    pub hover: f64,
    /// Amplitude of the hand's wobble during the transfer (m).
    #[serde(default = "default_wobble")]
    pub wobble: f64,
}

fn default_rate() -> f64 {
    100.0
}
fn default_hover() -> f64 {
    0.06
}
fn default_wobble() -> f64 {
    0.0015
}

impl PegDemoSpec {
    /// Checks the values; `what` names the source in messages.
    pub fn validate(&self, what: &str) -> Result<()> {
        let bad =
            |field: &str, message: &str| SimError::Invalid(format!("{what}.{field}: {message}"));
        if !self.start.iter().all(|v| v.is_finite()) {
            return Err(bad("start", "must be finite"));
        }
        crate::scenario::check_timing(self.duration, self.rate, bad)?;
        if !(self.hover.is_finite() && self.hover > 0.005) {
            return Err(bad("hover", "must be above 5 mm"));
        }
        if !(self.wobble.is_finite() && (0.0..0.02).contains(&self.wobble)) {
            return Err(bad("wobble", "must be in [0, 0.02) m"));
        }
        Ok(())
    }
}

/// A demonstration that ends `insertion` below the hole's top at `hole_top` (the point on the
/// hole's axis at the top face), seeded by `seed`.
pub fn peg_demo(
    spec: &PegDemoSpec,
    hole_top: &Point3<f64>,
    insertion: f64,
    seed: u64,
) -> Result<Trajectory> {
    Ok(scripted(spec, hole_top, &Vector3::z(), insertion, seed)?.0)
}

/// The demonstration into `hole` as poses: the hover and the descent along the hole's axis,
/// the tool turning from pointing down at the start to the hole's insertion orientation over
/// the transfer (minimum jerk, with it), then held. For an upright hole the positions are
/// [`peg_demo`]'s.
pub fn peg_pose_demo(
    spec: &PegDemoSpec,
    hole: &super::scene::HoleBlock,
    insertion: f64,
    seed: u64,
) -> Result<lfd_core::pose::PoseTrajectory> {
    let (positions, transfer_end) =
        scripted(spec, &hole.top_centre(), &hole.axis(), insertion, seed)?;
    let (from, to) = (crate::tool::peg_down(), hole.insertion_orientation());
    let quaternions: Vec<_> = positions
        .times()
        .iter()
        .map(|t| {
            let s = min_jerk((t / spec.duration / transfer_end).min(1.0));
            from.slerp(&to, s).into_inner()
        })
        .collect();
    Ok(lfd_core::pose::PoseTrajectory::new(
        positions.times().to_vec(),
        positions.positions().clone(),
        &quaternions,
    )?)
}

/// The scripted positions along the hole's `axis` (unit, out of the hole) and the fraction of
/// the duration the transfer ends at.
fn scripted(
    spec: &PegDemoSpec,
    hole_top: &Point3<f64>,
    axis: &Vector3<f64>,
    insertion: f64,
    seed: u64,
) -> Result<(Trajectory, f64)> {
    spec.validate("demo")?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = Point3::from(spec.start);
    let hover = hole_top + axis * spec.hover;
    let end = hole_top - axis * insertion;
    // Phase boundaries (fractions of the duration): transfer, hover pause, descent.
    let transfer_end = 0.62 + rng.random_range(-0.03..0.03);
    let descent_start = transfer_end + 0.06 + rng.random_range(0.0..0.03);
    let arc = 0.03 + rng.random_range(0.0..0.03);
    let wobble: Vec<(f64, f64, f64)> = (0..3)
        .map(|_| {
            (
                spec.wobble * rng.random_range(0.5..1.0),
                rng.random_range(2.0..4.0),
                rng.random_range(0.0..std::f64::consts::TAU),
            )
        })
        .collect();
    let n = (spec.duration * spec.rate).round() as usize + 1;
    let times = Trajectory::uniform_times(0.0, spec.duration, n);
    let mut positions = DMatrix::zeros(3, n);
    for (k, t) in times.iter().enumerate() {
        let u = t / spec.duration;
        let p = if u <= transfer_end {
            let s = min_jerk(u / transfer_end);
            let bump = 4.0 * s * (1.0 - s);
            let fade = (std::f64::consts::PI * s).sin().powi(2);
            let mut p = start + (hover - start) * s + Vector3::new(0.0, 0.0, arc * bump);
            for (axis, (amplitude, cycles, phase)) in wobble.iter().enumerate() {
                p[axis] += amplitude * fade * (std::f64::consts::TAU * cycles * s + phase).sin();
            }
            p
        } else if u < descent_start {
            hover
        } else {
            let s = min_jerk((u - descent_start) / (1.0 - descent_start));
            hover + (end - hover) * s
        };
        positions.set_column(k, &p.coords);
    }
    Ok((Trajectory::from_positions(times, positions)?, transfer_end))
}
