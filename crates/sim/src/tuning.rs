//! What both tasks' runs share: the optimiser choice and scoring an executed path with the
//! learned metric.

use lfd_core::{Theta, ThetaBounds, Trajectory};
use serde::{Deserialize, Serialize};
use tuner::{
    BoConfig, Evaluation, GdConfig, Objective, TuneReport, bayesian_optimisation, gradient_descent,
};

use crate::error::Result;

/// Which optimiser tunes `Theta`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Optimiser {
    /// Gradient descent with exact gradients.
    Gd(GdConfig),
    /// Bayesian optimisation.
    Bo(BoConfig),
    /// No tuning: this `Theta` (the regress suite's random-Theta runs).
    Fixed(Theta),
}

impl Optimiser {
    /// `gd`, `gd-ls`, `bo` or `fixed`.
    pub fn name(&self) -> &'static str {
        match self {
            Optimiser::Gd(c) if c.line_search => "gd-ls",
            Optimiser::Gd(_) => "gd",
            Optimiser::Bo(_) => "bo",
            Optimiser::Fixed(_) => "fixed",
        }
    }

    /// Minimises `objective` within the default `Theta` bounds.
    pub fn minimise(&self, objective: &Objective) -> Result<TuneReport> {
        let bounds = ThetaBounds::DEFAULT;
        Ok(match self {
            Optimiser::Gd(config) => gradient_descent(objective, &bounds, config)?,
            Optimiser::Bo(config) => bayesian_optimisation(objective, &bounds, config)?,
            Optimiser::Fixed(theta) => {
                let cost = objective.value(*theta)?;
                TuneReport {
                    optimizer: "fixed".into(),
                    metric: objective.kind(),
                    initial_theta: *theta,
                    initial_cost: cost,
                    best_theta: *theta,
                    best_cost: cost,
                    history: vec![Evaluation {
                        theta: *theta,
                        cost,
                    }],
                }
            }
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
