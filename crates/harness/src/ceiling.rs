//! The attainable ceiling of a task's settings: each setting executed with the reference plans
//! (the shape-preserving map and the reference `Theta` grid); a setting no reference solves is
//! not attainable by any tuning of the primitive.

use std::collections::BTreeMap;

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

/// How many of a task's settings are attainable (some reference succeeds on them).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Attainable {
    /// Settings.
    pub settings: usize,
    /// Of them, those attainable.
    pub attainable: usize,
    /// `attainable / settings` (0 without settings).
    pub rate: f64,
}

impl Attainable {
    /// Counts the attainable settings among `ceilings`.
    pub fn of(ceilings: &[SettingCeiling]) -> Self {
        let attainable = ceilings.iter().filter(|c| c.attainable()).count();
        Attainable {
            settings: ceilings.len(),
            attainable,
            rate: attainable as f64 / ceilings.len().max(1) as f64,
        }
    }
}

/// One metric's successes over all settings and over the attainable ones.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct MetricRate {
    /// Successful runs.
    pub successes: usize,
    /// Runs.
    pub runs: usize,
    /// Successful runs on attainable settings.
    pub attainable_successes: usize,
    /// Runs on attainable settings.
    pub attainable_runs: usize,
}

/// Per metric, its [`MetricRate`] over `runs` (setting, metric, success) given the settings'
/// `ceilings`.
pub fn metric_rates<'a>(
    ceilings: &[SettingCeiling],
    runs: impl IntoIterator<Item = (&'a str, &'a str, bool)>,
) -> BTreeMap<String, MetricRate> {
    let attainable: Vec<&str> = ceilings
        .iter()
        .filter(|c| c.attainable())
        .map(|c| c.setting.as_str())
        .collect();
    let mut rates = BTreeMap::<String, MetricRate>::new();
    for (setting, metric, success) in runs {
        let rate = rates.entry(metric.to_string()).or_default();
        rate.runs += 1;
        rate.successes += usize::from(success);
        if attainable.contains(&setting) {
            rate.attainable_runs += 1;
            rate.attainable_successes += usize::from(success);
        }
    }
    rates
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_count_the_attainable_settings_apart() {
        let ceilings = [
            SettingCeiling::new("a", &[(true, "success"), (false, "missed")]),
            SettingCeiling::new("b", &[(false, "missed"), (false, "missed")]),
        ];
        assert_eq!(
            Attainable::of(&ceilings),
            Attainable {
                settings: 2,
                attainable: 1,
                rate: 0.5
            }
        );
        let runs = [
            ("a", "learned", true),
            ("b", "learned", false),
            ("a", "mse", false),
            ("b", "mse", true),
        ];
        let rates = metric_rates(&ceilings, runs);
        assert_eq!(
            rates["learned"],
            MetricRate {
                successes: 1,
                runs: 2,
                attainable_successes: 1,
                attainable_runs: 1
            }
        );
        assert_eq!(rates["mse"].attainable_successes, 0);
        assert_eq!(rates["mse"].successes, 1);
    }
}
