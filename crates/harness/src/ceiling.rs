//! The attainable ceiling of a task's settings: each setting executed with the reference plans
//! (the shape-preserving map and the reference `Theta` grid); a setting no reference solves is
//! not attainable by any tuning of the primitive.

use rayon::prelude::*;
use serde::Serialize;
use sim::{Task, TaskOutcome};
use tuner::MetricKind;

use crate::error::{HarnessError, Result};
use crate::run::{TaskDemos, run_setting};
use crate::tuning::reference_plans;

/// What the references of one setting showed (its part of the attainable ceiling).
#[derive(Clone, Debug, Serialize)]
pub struct SettingCeiling {
    /// The setting's name.
    pub setting: String,
    /// Whether the shape-preserving map succeeded, and its outcome class.
    pub shape_map: (bool, &'static str),
    /// Successes among the reference `Theta` grid.
    pub grid_successes: usize,
    /// Points of the reference grid.
    pub grid_size: usize,
}

impl SettingCeiling {
    /// From the outcomes of [`reference_plans`] in order (the map first): success and class.
    pub fn new(setting: &str, outcomes: &[(bool, &'static str)]) -> Self {
        SettingCeiling {
            setting: setting.to_string(),
            shape_map: outcomes[0],
            grid_successes: outcomes[1..].iter().filter(|o| o.0).count(),
            grid_size: outcomes.len() - 1,
        }
    }

    /// Whether any reference succeeded.
    pub fn attainable(&self) -> bool {
        self.shape_map.0 || self.grid_successes > 0
    }
}

/// Executes the references of every setting of `task` (in parallel over the references) and
/// sums up each setting's ceiling; `done` is called after each executed reference.
pub fn ceilings<T: Task>(
    task: &T,
    demos: &TaskDemos,
    encoder: &siamese::Encoder,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<SettingCeiling>> {
    let references = reference_plans();
    task.settings()
        .iter()
        .map(|setting| {
            let name = T::setting_name(setting);
            let outcomes = references
                .par_iter()
                .map(|plan| {
                    let run = run_setting(
                        task,
                        demos,
                        setting,
                        MetricKind::Learned,
                        plan,
                        Some(encoder),
                        |_| {},
                    );
                    done();
                    run.map(|r| (r.outcome.success(), r.outcome.class_name()))
                })
                .collect::<Result<Vec<_>>>()
                .map_err(|e| HarnessError::Setting {
                    task: T::NAME,
                    setting: format!("{name} (references)"),
                    source: Box::new(e),
                })?;
            Ok(SettingCeiling::new(name, &outcomes))
        })
        .collect()
}
