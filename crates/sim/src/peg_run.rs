//! One run of experiment E5: adapt the peg demonstration to a setting with a DMP, tune its
//! `Theta` with a metric and an optimiser, execute the result in physics and report both the
//! costs and what the contacts did.

use std::time::Instant;

use lfd_core::metrics;
use lfd_core::{GpDmp, Trajectory};
use serde::{Deserialize, Serialize};
use tuner::{Adapter, MetricKind, Objective, TuneReport};

use crate::controller::SceneFrame;
use crate::error::{Result, SimError};
use crate::peg::{PegOutcome, PegScene};
use crate::peg_demo::peg_demo;
use crate::scenario::{PegScenario, PegSetting};
pub use crate::tuning::Optimiser;
use crate::tuning::learned_cost;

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
    let objective = Objective::new(adapter, demo, metric, encoder, None)?;
    let tuning = optimiser.minimise(&objective)?;
    let adapted = objective.adapter().adapt(tuning.best_theta)?;
    let tuning_seconds = started.elapsed().as_secs_f64();
    let learned_cost = learned_cost(encoder, demo, &adapted)?;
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
