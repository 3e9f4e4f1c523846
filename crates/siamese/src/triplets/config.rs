//! [`TripletConfig`]: the recipe a split is drawn by, and whether an optional part of it is
//! drawn.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::frame::FrameKind;

/// How a split's triplets are drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TripletConfig {
    /// Letters whose demonstrations are used.
    pub letters: Vec<char>,
    /// Number of triplets.
    pub count: usize,
    /// Points a trajectory is resampled to for the encoder.
    pub n_points: usize,
    /// Demonstrations generated per letter.
    pub demos_per_letter: usize,
    /// Seed of the handwriting generator.
    pub demo_seed: u64,
    /// Start and end displacements, as fractions `(min, max)` of the letter's size.
    pub offset: (f64, f64),
    /// Probability that a triplet also has a via-point.
    pub via_probability: f64,
    /// Fraction of graded triplets (the same distortion, milder as positive, stronger as negative).
    pub graded_fraction: f64,
    /// Fraction of the graded triplets that are graded GP-DMP pairs instead (two `Theta`s; the
    /// one whose DMP reproduces its own demonstration better is the positive).
    pub dmp_graded_fraction: f64,
    /// Rotate each whole triplet by a random angle (the encoder then ignores orientation).
    pub rotate: bool,
    /// How members are placed before encoding (weights trained on the set must use the same).
    #[serde(default)]
    pub frame: FrameKind,
    /// The multiplier of members' accelerations when they are encoded with them (for weights
    /// with `EncoderConfig::accelerations`); `None`: positions and velocities only.
    #[serde(default)]
    pub acceleration_weight: Option<f64>,
    /// Fraction of triplets whose anchor is a GMR reference mean of [`GMR_DEMOS`] of the
    /// letter's demos instead of one demo (what a KMP case compares with).
    #[serde(default)]
    pub gmr_anchor_fraction: f64,
    /// Fraction of the plain positives that are `endpoint_warp`s: the demo left in place, its
    /// start and end moved onto the new ones by tapers over 35–70 % of the duration (how KMP
    /// with a wide kernel adapts).
    #[serde(default)]
    pub endpoint_warp_fraction: f64,
    /// Fraction of the plain negatives that are `shrunk`: the demo left in place, pulled toward
    /// a point near its centre by 20–60 %, the desired points then met (how KMP with a large
    /// `lambda` fails: the reference pulled toward the prior mean, the pinned points kept).
    #[serde(default)]
    pub shrunk_fraction: f64,
    /// Fraction of the plain negatives that are `kmp_shape_lost`: KMP on a GMR reference of
    /// [`GMR_DEMOS`] demos (the anchor's own, or a run holding the anchor's demo) adapted at a
    /// `Theta` whose KMP cannot reproduce that reference (KMP's own failure, as
    /// `dmp_shape_lost` is the DMP's).
    #[serde(default)]
    pub kmp_lost_fraction: f64,
    /// Fraction of the plain negatives that are `kmp_collapse`: KMP on a GMR reference adapted
    /// to the setting's own desired points at a `Theta` drawn log-uniformly from `k_h` 0.5–10 and
    /// `lambda` 100–1000, where the path between the pinned points falls toward KMP's zero prior mean;
    /// labelled by how it was made, not by a reproduction error.
    #[serde(default)]
    pub kmp_collapse_fraction: f64,
    /// Largest factor by which the start–end map may scale the demo (and its inverse the
    /// smallest): new endpoints are redrawn, up to [`SETTING_DRAWS`] times, until the map
    /// scales within it. `0` leaves every draw (a short start–end baseline, as in B, D or O,
    /// then gives similarity-map positives scaled 0.4–3 times).
    #[serde(default)]
    pub max_map_scale: f64,
    /// Fraction of the graded triplets that are graded blends instead: a plain negative (any
    /// failure kind) blended into the triplet's shape-preserving adaptation at two weights, the
    /// smaller weight as positive, so the cost rises along the way from a good adaptation to
    /// every failure, not only along the seven parametric distortions.
    #[serde(default)]
    pub blend_graded_fraction: f64,
    /// How the GP-DMP behind `dmp_shape_lost` and `graded_dmp` carries its forcing term to new
    /// endpoints (labels are unchanged: at its own endpoints either scaling reproduces alike).
    #[serde(default)]
    pub dmp_scaling: lfd_core::ForcingScaling,
    /// Seed of this split.
    pub seed: u64,
}

impl TripletConfig {
    /// The defaults for letters: 100 points, 10 demos a letter, offsets up to 25 % of the size,
    /// half the triplets with a via-point, a quarter graded, no graded GP-DMP pairs (measured,
    /// not in the shipped recipe: see the crate README), rotated, in the plain demo frame
    /// (endpoint alignment was measured and not shipped: see the crate README).
    pub fn letters(letters: &[char], count: usize, seed: u64) -> Self {
        TripletConfig {
            letters: letters.to_vec(),
            count,
            n_points: 100,
            demos_per_letter: 10,
            demo_seed: 1000,
            offset: (0.0, 0.25),
            via_probability: 0.5,
            graded_fraction: 0.25,
            dmp_graded_fraction: 0.0,
            rotate: true,
            frame: FrameKind::Demo,
            acceleration_weight: None,
            gmr_anchor_fraction: 0.0,
            endpoint_warp_fraction: 0.0,
            shrunk_fraction: 0.0,
            kmp_lost_fraction: 0.0,
            kmp_collapse_fraction: 0.0,
            max_map_scale: 0.0,
            blend_graded_fraction: 0.0,
            dmp_scaling: lfd_core::ForcingScaling::PerAxis,
            seed,
        }
    }
}

/// True with probability `fraction`, for an optional part of the recipe: the random stream is
/// only touched when `fraction > 0`, so recipes without that part keep their triplets.
pub(crate) fn optional_draw(rng: &mut ChaCha8Rng, fraction: f64) -> bool {
    fraction > 0.0 && rng.random_bool(fraction.min(1.0))
}
