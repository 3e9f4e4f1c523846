//! Where the shipped encoder weights live; loading them ([`harness::models`]) with the flag that
//! fixes a failure.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use harness::suite::Encoders;
use siamese::{Encoder, EncoderMetadata};

pub use harness::models::learned_metric_supports;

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
    if !learned_metric_supports(dim) {
        anyhow::bail!(
            "the learned metric scores 2-D and 3-D trajectories and poses, these are {dim}-D; choose a \
             classic metric (`--metric mse|mle|frechet`)"
        );
    }
    let p = path.map(Path::to_path_buf).unwrap_or_else(letters_weights);
    harness::models::load_encoder(&p, dim)
        .with_context(|| format!("loading the learned metric from {}", p.display()))
}

/// The letter weights (default: shipped; `--weights`) and the physics weights in `physics_dir`.
pub fn load_encoders(letters: Option<&Path>, physics_dir: Option<&Path>) -> Result<Encoders> {
    let p = letters
        .map(Path::to_path_buf)
        .unwrap_or_else(letters_weights);
    harness::models::load_encoders(&p, physics_dir).with_context(|| {
        format!(
            "loading the learned metrics ({} and the physics weights)",
            p.display()
        )
    })
}

/// A flag's relative path that does not exist here, taken from the workspace root (the
/// shipped scenarios and suites), otherwise as given.
pub fn resolve(path: &std::path::Path) -> std::path::PathBuf {
    if path.is_relative() && !path.exists() {
        crate::models::workspace_root().join(path)
    } else {
        path.to_path_buf()
    }
}
