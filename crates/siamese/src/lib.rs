//! siamese: the learned generalisation metric.
//!
//! [`triplets`] generates `<demo, positive, negative>` from the project's handwriting with labels
//! from how each sample was made ([`shape`] holds the operations); [`encoder`] is the trajectory
//! encoder `S` ([`network`] holds its arithmetic: batched forward, backward to weights and input),
//! [`train`] fits it with the triplet loss, [`metric`] is
//! `L = ||S(demo) - S(adapted)||` with its gradient. [`judge`] evaluates adaptations for
//! experiments and is never used for labels or tuning.

// Numerical code indexes several arrays with one loop variable; ranges read clearer there.
#![allow(clippy::needless_range_loop)]

pub mod encoder;
pub mod error;
pub mod frame;
pub mod judge;
pub mod metric;
pub mod network;
pub mod shape;
pub mod train;
pub mod triplets;

pub use encoder::{Encoder, EncoderMetadata};
pub use error::{Result, SiameseError};
pub use frame::{DemoFrame, FrameKind};
pub use metric::LearnedMetric;
pub use network::EncoderConfig;
pub use triplets::{Triplet, TripletConfig, TripletSet};

/// Letters held out of encoder training: the experiments (E1–E4) run on them.
pub const HELDOUT_LETTERS: [char; 2] = ['A', 'G'];

/// Letters the shipped encoder trains on: every built-in letter but the held-out ones.
pub fn train_letters() -> Vec<char> {
    lfd_core::letters::available_letters()
        .into_iter()
        .filter(|c| !HELDOUT_LETTERS.contains(c))
        .collect()
}
