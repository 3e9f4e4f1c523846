//! What both tasks' runs share: the optimiser choice and scoring an executed path with the
//! learned metric.

use lfd_core::{ThetaBounds, Trajectory};
use serde::{Deserialize, Serialize};
use tuner::{BoConfig, GdConfig, Objective, TuneReport, bayesian_optimisation, gradient_descent};

use crate::error::Result;

/// Which optimiser tunes `Theta`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Optimiser {
    /// Gradient descent with exact gradients.
    Gd(GdConfig),
    /// Bayesian optimisation.
    Bo(BoConfig),
}

impl Optimiser {
    /// `gd` or `bo`.
    pub fn name(&self) -> &'static str {
        match self {
            Optimiser::Gd(_) => "gd",
            Optimiser::Bo(_) => "bo",
        }
    }

    /// Minimises `objective` within the default `Theta` bounds.
    pub fn minimise(&self, objective: &Objective) -> Result<TuneReport> {
        let bounds = ThetaBounds::DEFAULT;
        Ok(match self {
            Optimiser::Gd(config) => gradient_descent(objective, &bounds, config)?,
            Optimiser::Bo(config) => bayesian_optimisation(objective, &bounds, config)?,
        })
    }
}

/// The learned cost of `adapted` against `reference`, when weights are given.
pub fn learned_cost(
    encoder: Option<&siamese::Encoder>,
    reference: &Trajectory,
    adapted: &Trajectory,
) -> Result<Option<f64>> {
    encoder
        .map(|e| Ok(siamese::LearnedMetric::new(e, reference)?.cost(adapted)?))
        .transpose()
}
