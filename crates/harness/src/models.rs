//! Loading encoder weights for a trajectory dimension: 2-D weights score 2-D paths, and 3-D
//! paths take 3-D weights or 2-D ones (scored over the coordinate planes, see
//! [`siamese::LearnedMetric`]); 6-D pose coordinates are two 3-D paths.

use std::path::Path;

use siamese::{Encoder, EncoderMetadata};

use crate::error::{HarnessError, Result};
use crate::suite::{Encoders, TaskKind, physics_weights_name};

/// The weight dimensions that can score `dim`-D trajectories, preferred first.
pub fn scorable_from(dim: usize) -> &'static [usize] {
    match dim {
        2 => &[2],
        3 => &[3, 2],
        // pose coordinates: the position and the orientation's tangent path, each 3-D
        6 => &[3, 2],
        _ => &[],
    }
}

/// Whether the learned metric can score `dim`-D trajectories with some weights.
pub fn learned_metric_supports(dim: usize) -> bool {
    !scorable_from(dim).is_empty()
}

/// Loads the weights at `path` for scoring `dim`-D trajectories.
pub fn load_encoder(path: &Path, dim: usize) -> Result<(Encoder, EncoderMetadata)> {
    if !learned_metric_supports(dim) {
        return Err(HarnessError::Invalid(format!(
            "the learned metric scores 2-D and 3-D trajectories and poses, these are {dim}-D; \
             score them with a classic metric (MSE, MLE or Fréchet)"
        )));
    }
    Ok(Encoder::load_accepting(path, scorable_from(dim))?)
}

/// The letter weights at `letters` and each task's physics-labelled weights found in
/// `physics_dir` (named by [`physics_weights_name`]), for the suite runner.
pub fn load_encoders(letters: &Path, physics_dir: Option<&Path>) -> Result<Encoders> {
    let (letters, _) = load_encoder(letters, 2)?;
    let physics = |task: TaskKind| -> Result<Option<Encoder>> {
        let Some(dir) = physics_dir else {
            return Ok(None);
        };
        let path = dir.join(physics_weights_name(task));
        if !path.exists() {
            return Ok(None);
        }
        Ok(Some(load_encoder(&path, 3)?.0))
    };
    Ok(Encoders::new(
        letters,
        physics(TaskKind::Peg)?,
        physics(TaskKind::Push)?,
    ))
}
