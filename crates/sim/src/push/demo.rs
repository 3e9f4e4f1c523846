//! The project's own pushing demonstrations: the tool comes down behind the block, meets it and
//! pushes it to the target. Scripted and seeded; each of the H demonstrations varies its start,
//! timing, approach arc and a fading hand wobble like repeated human demonstrations do.

use lfd_core::Trajectory;
use nalgebra::{DMatrix, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::scene::PushBlock;
use crate::error::{Result, SimError};
use lfd_core::trajectory::min_jerk;

/// How the pushing demonstrations are scripted.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushDemoSpec {
    /// Mean start of the tool tip (m, world).
    pub start: [f64; 3],
    /// Where the demonstrations push the block to (m, world x and y).
    pub target: [f64; 2],
    /// Number of demonstrations.
    pub count: usize,
    /// Duration of each (s).
    pub duration: f64,
    /// Sample rate (Hz).
    pub rate: f64,
    /// Tip height while pushing (m above the table).
    pub push_height: f64,
    /// Spread of the start between demonstrations (m).
    pub start_spread: f64,
    /// Amplitude of the hand's wobble during the approach (m).
    pub wobble: f64,
    /// How much the demonstrator's contact and end points differ between demonstrations, in the
    /// plane (m); without it the reference would pin the push stroke and no KMP could move it.
    pub stroke_spread: f64,
}

/// Most scripted pushing demonstrations a scenario may ask for.
pub const MAX_DEMONSTRATIONS: usize = 100;

impl PushDemoSpec {
    /// Checks the values; `what` names the source in messages.
    pub fn validate(&self, what: &str, block: &PushBlock) -> Result<()> {
        let bad =
            |field: &str, message: &str| SimError::Invalid(format!("{what}.{field}: {message}"));
        if !self.start.iter().chain(&self.target).all(|v| v.is_finite()) {
            return Err(bad("start/target", "must be finite"));
        }
        if self.count < 2 {
            return Err(bad(
                "count",
                "at least 2 demonstrations are needed for a GMM reference",
            ));
        }
        if self.count > MAX_DEMONSTRATIONS {
            return Err(bad(
                "count",
                &format!(
                    "{} demonstrations asked for; at most {MAX_DEMONSTRATIONS} (each one is \
                     scripted, stored and fitted by the GMM: memory and EM time grow with the count)",
                    self.count
                ),
            ));
        }
        crate::scenario::check_timing(self.duration, self.rate, bad)?;
        if !(self.push_height > 0.003 && self.push_height < block.side) {
            return Err(bad(
                "push_height",
                "must lie between 3 mm and the block's side",
            ));
        }
        if !(self.start_spread.is_finite() && (0.0..0.1).contains(&self.start_spread)) {
            return Err(bad("start_spread", "must be in [0, 0.1) m"));
        }
        if !(self.stroke_spread.is_finite() && (0.0..0.05).contains(&self.stroke_spread)) {
            return Err(bad("stroke_spread", "must be in [0, 0.05) m"));
        }
        if !(self.wobble.is_finite() && (0.0..0.02).contains(&self.wobble)) {
            return Err(bad("wobble", "must be in [0, 0.02) m"));
        }
        Ok(())
    }
}

/// Fraction of the duration at which the tool meets the block.
pub const CONTACT_PHASE: f64 = 0.4;

/// Where the tool tip touches the block and where it ends, for a block at `block` pushed to
/// `target` at `height` (the tool's half width `tool_half` behind the block's face).
pub fn push_points(
    block: &PushBlock,
    target: [f64; 2],
    height: f64,
    tool_half: f64,
) -> Result<(Vector3<f64>, Vector3<f64>)> {
    let from = Vector3::new(block.centre[0], block.centre[1], height);
    let to = Vector3::new(target[0], target[1], height);
    let direction = to - from;
    if direction.norm() < 1e-3 {
        return Err(SimError::Invalid(
            "the push target must differ from the block's position".into(),
        ));
    }
    let back = direction.normalize() * (0.5 * block.side + tool_half);
    Ok((from - back, to - back))
}

/// The demonstrations for `block`, seeded by `seed`.
pub fn push_demos(
    spec: &PushDemoSpec,
    block: &PushBlock,
    tool_half: f64,
    seed: u64,
) -> Result<Vec<Trajectory>> {
    spec.validate("demo", block)?;
    let (contact, end) = push_points(block, spec.target, spec.push_height, tool_half)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = (spec.duration * spec.rate).round() as usize + 1;
    let times = Trajectory::uniform_times(0.0, spec.duration, n);
    let mut demos = Vec::with_capacity(spec.count);
    for _ in 0..spec.count {
        let start = Vector3::from(spec.start)
            + Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-0.5..0.5),
            ) * spec.start_spread;
        let mut jitter = || {
            Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                0.0,
            ) * spec.stroke_spread
        };
        let (contact, end) = (contact + jitter(), end + jitter());
        let meet = CONTACT_PHASE + rng.random_range(-0.03..0.03);
        let arc = rng.random_range(0.02..0.05);
        let (amplitude, cycles, phase) = (
            spec.wobble * rng.random_range(0.5..1.0),
            rng.random_range(1.5..3.0),
            rng.random_range(0.0..std::f64::consts::TAU),
        );
        let positions = DMatrix::from_fn(3, n, |r, c| {
            let u = times[c] / spec.duration;
            let p = if u <= meet {
                // Approach: come down behind the block along an arc, wobbling a little.
                let s = min_jerk(u / meet);
                let fade = (std::f64::consts::PI * s).sin().powi(2);
                let mut p = start
                    + (contact - start) * s
                    + Vector3::new(0.0, 0.0, arc * 4.0 * s * (1.0 - s));
                p.y += amplitude * fade * (std::f64::consts::TAU * cycles * s + phase).sin();
                p
            } else {
                // Push: a straight minimum-jerk stroke through the block's centre.
                contact + (end - contact) * min_jerk((u - meet) / (1.0 - meet))
            };
            p[r]
        });
        demos.push(Trajectory::from_positions(times.clone(), positions)?);
    }
    Ok(demos)
}
