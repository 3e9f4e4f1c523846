//! One run of experiment E6: adapt the pushing demonstrations' KMP to a setting (start, contact
//! via-point, end), tune `Theta` with a metric and an optimiser, execute in physics.

use std::time::Instant;

use lfd_core::gmm::GmmConfig;
use lfd_core::gmr::{self, Reference};
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::{Constraints, Trajectory, ViaPoint, Waypoint, metrics};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use tuner::{Adapter, MetricKind, Objective, TuneReport};

use crate::error::{Result, SimError};
use crate::push::{PushOutcome, PushScene};
use crate::push_demo::{CONTACT_PHASE, push_demos, push_points};
use crate::scenario::{PushScenario, PushSetting};
use crate::tuning::{Optimiser, learned_cost};

/// Half the width of the tool's pushing face (the URDF's 20 mm square peg).
pub const TOOL_HALF_WIDTH: f64 = 0.01;

/// The demonstrations of a scenario and their GMM/GMR reference.
pub fn scenario_reference(scenario: &PushScenario) -> Result<(Vec<Trajectory>, Reference)> {
    let demos = push_demos(
        &scenario.demo,
        &scenario.block,
        TOOL_HALF_WIDTH,
        scenario.seed,
    )?;
    let reference =
        gmr::reference_from_demos(&demos, &GmmConfig::default(), scenario.reference_points)?;
    Ok((demos, reference))
}

/// The KMP's desired points for `setting`: start, contact via-point, end.
pub fn push_constraints(
    scenario: &PushScenario,
    reference: &Reference,
    setting: &PushSetting,
) -> Result<Constraints> {
    let block = crate::push::PushBlock {
        centre: setting.block,
        ..scenario.block
    };
    let (contact, end) = push_points(
        &block,
        setting.target,
        scenario.demo.push_height,
        TOOL_HALF_WIDTH,
    )?;
    let mean = &reference.mean;
    let t_contact = mean.start_time() + CONTACT_PHASE * mean.duration();
    let v = |p: nalgebra::Vector3<f64>| DVector::from_column_slice(p.as_slice());
    Ok(Constraints {
        start: Some(Waypoint::position(DVector::from_row_slice(&setting.start))),
        via: vec![ViaPoint {
            t: t_contact,
            point: Waypoint::position(v(contact)),
        }],
        end: Some(Waypoint::position(v(end))),
    })
}

/// Everything one pushing run produced.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PushRun {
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
    /// MLE of the executed trajectory against the reference.
    pub mle_cost: f64,
    /// What physics made of it.
    pub outcome: PushOutcome,
    /// Wall time of tuning (s).
    pub tuning_seconds: f64,
    /// Wall time of the physics episode (s).
    pub physics_seconds: f64,
    /// The executed trajectory.
    #[serde(skip)]
    pub adapted: Option<Trajectory>,
}

/// Tunes the KMP for `setting` with `metric` and `optimiser`, then executes the best adaptation.
pub fn run_setting(
    scenario: &PushScenario,
    reference: &Reference,
    setting: &PushSetting,
    metric: MetricKind,
    optimiser: &Optimiser,
    encoder: Option<&siamese::Encoder>,
    observe: impl FnMut(&crate::controller::SceneFrame<'_>),
) -> Result<PushRun> {
    if metric == MetricKind::Mse {
        return Err(SimError::Invalid(
            "the pushing task compares the learned metric with MLE; use mle".into(),
        ));
    }
    let started = Instant::now();
    let constraints = push_constraints(scenario, reference, setting)?;
    let kmp = Kmp::new(reference, &constraints, KmpConfig::default())?;
    let objective = Objective::new(
        Adapter::Kmp(&kmp),
        &reference.mean,
        metric,
        encoder,
        Some(&reference.covariances),
    )?;
    let tuning = optimiser.minimise(&objective)?;
    let adapted = kmp.predict(tuning.best_theta)?;
    let tuning_seconds = started.elapsed().as_secs_f64();
    let learned_cost = learned_cost(encoder, &reference.mean, &adapted)?;
    let mle_cost = metrics::mle(
        &adapted,
        &reference.mean,
        &metrics::precisions(&reference.covariances)?,
    )?;
    let physics_started = Instant::now();
    let mut scene = PushScene::new(&scenario.task_for(setting))?;
    let outcome = scene.run(&adapted, observe)?;
    Ok(PushRun {
        setting: setting.name.clone(),
        metric,
        optimizer: optimiser.name().to_string(),
        tuning,
        learned_cost,
        mle_cost,
        outcome,
        tuning_seconds,
        physics_seconds: physics_started.elapsed().as_secs_f64(),
        adapted: Some(adapted),
    })
}
