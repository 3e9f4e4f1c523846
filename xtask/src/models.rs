//! Where the shipped encoder weights live, and loading them for a task's dimension.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use siamese::{Encoder, EncoderMetadata};

/// The workspace root (the xtask crate's parent).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// `assets/models/letters.safetensors` under the workspace root.
pub fn letters_weights() -> PathBuf {
    workspace_root().join("assets/models/letters.safetensors")
}

/// Loads `path` (default: the letters weights) for `dim`-D trajectories: weights of that
/// dimension, and for 3-D trajectories also 2-D ones (scored over the coordinate planes, see
/// [`siamese::LearnedMetric`]).
pub fn load_encoder(path: Option<&Path>, dim: usize) -> Result<(Encoder, EncoderMetadata)> {
    let p = path.map(Path::to_path_buf).unwrap_or_else(letters_weights);
    if !learned_metric_supports(dim) {
        anyhow::bail!(
            "the learned metric scores 2-D and 3-D trajectories, these are {dim}-D; choose a \
             classic metric (`--metric mse|mle|frechet`)"
        );
    }
    Encoder::load_accepting(&p, scorable_from(dim))
        .with_context(|| format!("loading the learned metric from {}", p.display()))
}

/// The weight dimensions that can score `dim`-D trajectories.
fn scorable_from(dim: usize) -> &'static [usize] {
    match dim {
        2 => &[2],
        3 => &[3, 2],
        _ => &[],
    }
}

/// Whether the learned metric can score `dim`-D trajectories with some weights.
pub fn learned_metric_supports(dim: usize) -> bool {
    !scorable_from(dim).is_empty()
}
