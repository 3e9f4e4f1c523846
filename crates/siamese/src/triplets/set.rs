//! [`Triplet`] and [`TripletSet`]: what a split holds, its kinds and its data hash.

use std::collections::HashMap;

use sha2::{Digest, Sha256};

use super::kind::{NegativeKind, PositiveKind};
use crate::frame::FrameKind;

/// One triplet, each member encoded in the demo's frame (`2·O x N`, row-major).
#[derive(Clone, Debug, PartialEq)]
pub struct Triplet {
    /// The demonstration.
    pub anchor: Vec<f32>,
    /// A shape-preserving adaptation.
    pub positive: Vec<f32>,
    /// A distorted adaptation to the same constraints.
    pub negative: Vec<f32>,
    /// How the positive was made.
    pub positive_kind: PositiveKind,
    /// How the negative was made.
    pub negative_kind: NegativeKind,
    /// The letter.
    pub letter: char,
}

impl Triplet {
    /// Whether the positive is a shape-preserving adaptation, not merely the milder of two
    /// failures.
    pub fn positive_preserves_shape(&self) -> bool {
        self.positive_kind.preserves_shape()
    }
}

/// A split of triplets.
#[derive(Clone, Debug)]
pub struct TripletSet {
    /// The triplets.
    pub triplets: Vec<Triplet>,
    /// Points per trajectory.
    pub n_points: usize,
    /// Position dimension.
    pub dim: usize,
    /// How members were placed before encoding.
    pub frame: FrameKind,
}

impl TripletSet {
    /// SHA-256 of every number in the set, hex: identifies the training data in weights' metadata.
    pub fn hash(&self) -> String {
        let mut h = Sha256::new();
        for t in &self.triplets {
            for v in t.anchor.iter().chain(&t.positive).chain(&t.negative) {
                h.update(v.to_le_bytes());
            }
        }
        format!("{:x}", h.finalize())
    }

    /// Number of triplets of each negative kind, by name in name order.
    pub fn negative_kinds(&self) -> Vec<(String, usize)> {
        let mut m: HashMap<String, usize> = HashMap::new();
        for t in &self.triplets {
            *m.entry(t.negative_kind.name()).or_default() += 1;
        }
        let mut v: Vec<(String, usize)> = m.into_iter().collect();
        v.sort();
        v
    }
}
