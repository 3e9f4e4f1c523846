//! What both tasks' runs share: the optimizer choice and scoring an executed path with the
//! learned metric.

use lfd_core::{Theta, ThetaBounds, Trajectory};
use serde::{Deserialize, Serialize};
use tuner::{Optimizer, OptimizerKind};

use crate::error::Result;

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

/// How a run chooses the adaptation it executes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Plan {
    /// Tune `Theta` (or fix it) and execute the primitive's adaptation.
    Adapt(Optimizer),
    /// Execute the demonstration's shape-preserving map onto the setting (no primitive, no
    /// metric): one of the references that say whether a setting is attainable.
    ShapeMap,
}

impl Plan {
    /// The optimizer's kind, or `shape_map`.
    pub fn kind(&self) -> OptimizerKind {
        match self {
            Plan::Adapt(optimizer) => optimizer.kind(),
            Plan::ShapeMap => OptimizerKind::ShapeMap,
        }
    }
}

/// Points per axis of the reference `Theta` grid.
pub const REFERENCE_GRID_SIDE: usize = 5;

/// The fixed reference grid: [`REFERENCE_GRID_SIDE`]² `Theta`, log-spaced over the default
/// bounds corner to corner. No metric chooses among them; with the shape-preserving map they
/// decide whether a setting is attainable.
pub fn reference_thetas() -> Vec<Theta> {
    let b = ThetaBounds::DEFAULT;
    let side = REFERENCE_GRID_SIDE;
    let axis = |(lo, hi): (f64, f64)| -> Vec<f64> {
        (0..side)
            .map(|i| {
                (lo.ln() + (hi.ln() - lo.ln()) * i as f64 / (side - 1) as f64)
                    .exp()
                    .clamp(lo, hi)
            })
            .collect()
    };
    let (k_h, lambda) = (axis(b.k_h), axis(b.lambda));
    k_h.iter()
        .flat_map(|&k| lambda.iter().map(move |&l| Theta::new(k, l)))
        .collect()
}

/// The references every setting is also executed with: the shape-preserving map, then the
/// reference grid.
pub fn reference_plans() -> Vec<Plan> {
    std::iter::once(Plan::ShapeMap)
        .chain(
            reference_thetas()
                .into_iter()
                .map(|t| Plan::Adapt(Optimizer::Fixed(t))),
        )
        .collect()
}

/// One primitive tuned by `tune`: the optimizer's report, the adaptations at its start and
/// its best `Theta`, every metric's cost and the judge's verdict of the best.
pub struct Tuning {
    /// The optimizer's history and optimum.
    pub report: tuner::TuneReport,
    /// The adaptation at the initial `Theta`.
    pub initial: Trajectory,
    /// The adaptation at the best `Theta`.
    pub best: Trajectory,
    /// Every metric's cost of the best adaptation.
    pub costs: tuner::Costs,
    /// The judge's verdict of the best adaptation.
    pub judgement: siamese::judge::Judgement,
}

/// Tunes `primitive` with `metric` (scored by `encoder` where it is learned) and `optimizer`
/// within the default bounds.
pub fn tune(
    primitive: &tuner::FittedPrimitive,
    metric: tuner::MetricKind,
    encoder: Option<&siamese::Encoder>,
    optimizer: &Optimizer,
) -> Result<Tuning> {
    let objective = tuner::Objective::new(primitive, metric, encoder)?;
    let report = optimizer.minimise(&objective, &ThetaBounds::DEFAULT)?;
    let best = primitive.adapt(report.best_theta)?;
    let initial = primitive.adapt(report.initial_theta)?;
    let costs = primitive.costs(&best, encoder)?;
    let judgement = siamese::judge::judge_within(
        primitive.reference(),
        &best,
        primitive.constraints(),
        primitive.limits(),
    )?;
    Ok(Tuning {
        report,
        initial,
        best,
        costs,
        judgement,
    })
}
