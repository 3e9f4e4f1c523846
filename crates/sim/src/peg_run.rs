//! One run of experiment E5: adapt the peg demonstration to a setting with a DMP, tune its
//! `Theta` with a metric and an optimiser, execute the result in physics and report both the
//! costs and what the contacts did.

use std::time::Instant;

use lfd_core::metrics;
use lfd_core::{GpDmp, Theta, ThetaBounds, Trajectory};
use serde::{Deserialize, Serialize};
use tuner::{
    Adapter, BoConfig, GdConfig, MetricKind, Objective, TuneReport, bayesian_optimisation,
    gradient_descent,
};

use crate::controller::SceneFrame;
use crate::error::{Result, SimError};
use crate::peg::{PegOutcome, PegScene};
use crate::peg_demo::peg_demo;
use crate::scenario::{PegScenario, PegSetting};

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
}

/// The demonstration of a scenario, in world coordinates.
pub fn scenario_demo(scenario: &PegScenario) -> Result<Trajectory> {
    let top = scenario.hole.axis_point(0.0);
    peg_demo(&scenario.demo, &top, scenario.task.insertion, scenario.seed)
}

/// Everything one run produced.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PegRun {
    /// The setting's name.
    pub setting: String,
    /// The metric tuned.
    pub metric: MetricKind,
    /// The optimiser's name.
    pub optimizer: String,
    /// The tuning history and optimum.
    pub tuning: TuneReport,
    /// Learned cost of the executed trajectory (when weights were given).
    pub learned_cost: Option<f64>,
    /// MSE of the executed trajectory against the demonstration.
    pub mse_cost: f64,
    /// What physics made of it.
    pub outcome: PegOutcome,
    /// Wall time of tuning (s).
    pub tuning_seconds: f64,
    /// Wall time of the physics episode (s).
    pub physics_seconds: f64,
    /// The executed trajectory.
    #[serde(skip)]
    pub adapted: Option<Trajectory>,
}

/// Tunes a DMP for `setting` with `metric` and `optimiser`, then executes the best adaptation;
/// `observe` sees every physics step.
pub fn run_setting(
    scenario: &PegScenario,
    demo: &Trajectory,
    setting: &PegSetting,
    metric: MetricKind,
    optimiser: &Optimiser,
    encoder: Option<&siamese::Encoder>,
    observe: impl FnMut(&SceneFrame<'_>),
) -> Result<PegRun> {
    if metric == MetricKind::Mle {
        return Err(SimError::Invalid(
            "MLE needs a probabilistic reference (KMP); the peg task adapts a DMP: use mse".into(),
        ));
    }
    let started = Instant::now();
    let dmp = GpDmp::fit(demo)?;
    let hole = scenario.hole_for(setting);
    let start = nalgebra::DVector::from_row_slice(&setting.start);
    let goal = hole.axis_point(scenario.task.insertion).coords.into_owned();
    let goal = nalgebra::DVector::from_column_slice(goal.as_slice());
    let adapter = Adapter::Dmp {
        dmp: &dmp,
        start,
        goal,
    };
    let objective = Objective::new(adapter, demo, metric, encoder, None).map_err(tuning_error)?;
    let bounds = ThetaBounds::DEFAULT;
    let tuning = match optimiser {
        Optimiser::Gd(config) => gradient_descent(&objective, &bounds, config),
        Optimiser::Bo(config) => bayesian_optimisation(&objective, &bounds, config),
    }
    .map_err(tuning_error)?;
    let adapted = objective
        .adapter()
        .adapt(tuning.best_theta)
        .map_err(tuning_error)?;
    let tuning_seconds = started.elapsed().as_secs_f64();
    let learned_cost = match encoder {
        Some(e) => Some(
            siamese::LearnedMetric::new(e, demo)
                .and_then(|m| m.cost(&adapted))
                .map_err(|e| SimError::Invalid(e.to_string()))?,
        ),
        None => None,
    };
    let mse_cost = metrics::mse(&adapted, demo)?;
    let physics_started = Instant::now();
    let mut scene = PegScene::new(&scenario.task_for(setting))?;
    let outcome = scene.run(&adapted, observe)?;
    Ok(PegRun {
        setting: setting.name.clone(),
        metric,
        optimizer: optimiser.name().to_string(),
        tuning,
        learned_cost,
        mse_cost,
        outcome,
        tuning_seconds,
        physics_seconds: physics_started.elapsed().as_secs_f64(),
        adapted: Some(adapted),
    })
}

/// Executes the adaptation at a fixed `theta` (no tuning), e.g. the default or a sweep point.
pub fn run_fixed(
    scenario: &PegScenario,
    demo: &Trajectory,
    setting: &PegSetting,
    theta: Theta,
) -> Result<(Trajectory, PegOutcome)> {
    let dmp = GpDmp::fit(demo)?;
    let hole = scenario.hole_for(setting);
    let start = nalgebra::DVector::from_row_slice(&setting.start);
    let goal = nalgebra::DVector::from_column_slice(
        hole.axis_point(scenario.task.insertion).coords.as_slice(),
    );
    let adapted = dmp.adapt(theta, &start, &goal)?;
    let mut scene = PegScene::new(&scenario.task_for(setting))?;
    let outcome = scene.run(&adapted, |_| {})?;
    Ok((adapted, outcome))
}

fn tuning_error(e: tuner::TuneError) -> SimError {
    SimError::Invalid(format!("tuning failed: {e}"))
}
