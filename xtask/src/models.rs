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

/// Loads `path` (default: the letters weights) for `dim`-D trajectories.
pub fn load_encoder(path: Option<&Path>, dim: usize) -> Result<(Encoder, EncoderMetadata)> {
    let p = path.map(Path::to_path_buf).unwrap_or_else(letters_weights);
    Encoder::load(&p, dim)
        .with_context(|| format!("loading the learned metric from {}", p.display()))
}

/// Weights for a 3-D task: 3-D (task-trained) or 2-D (letters, over the coordinate planes).
pub fn load_task_encoder(path: Option<&Path>) -> Result<(Encoder, EncoderMetadata)> {
    let p = path.map(Path::to_path_buf).unwrap_or_else(letters_weights);
    Encoder::load_accepting(&p, &[3, 2])
        .with_context(|| format!("loading the learned metric from {}", p.display()))
}
