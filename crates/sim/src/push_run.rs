//! One run of experiment E6: adapt the pushing demonstrations' KMP to a setting (start, contact
//! via-point, end), tune `Theta` with a metric and an optimiser, execute in physics.
//!
//! The GMM/GMR reference is fitted and the KMP adapted in the coordinates of a
//! [`FrameChoice`]: the world, or the task frame at the block with x toward the target
//! ([`crate::task_frame`]); the adapted path is mapped back to the world before the arm executes
//! it, and the metrics compare reference and adaptation in the frame.

use std::time::Instant;

use lfd_core::gmm::GmmConfig;
use lfd_core::gmr::{self, Reference};
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::{Constraints, TaskFrame, Trajectory, ViaPoint, Waypoint, metrics};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use tuner::{Adapter, MetricKind, Objective, TuneReport};

use crate::error::{Result, SimError};
use crate::push::{PushOutcome, PushScene};
use crate::push_demo::{CONTACT_PHASE, push_demos, push_points};
use crate::scenario::{PushScenario, PushSetting};
use crate::task_frame::{FrameChoice, push_frame, shape_map};
use crate::tuning::{Plan, learned_cost};

/// Half the width of the tool's pushing face (the URDF's 20 mm square peg).
pub const TOOL_HALF_WIDTH: f64 = 0.01;

/// The demonstrations of a scenario (world coordinates).
pub fn scenario_demos(scenario: &PushScenario) -> Result<Vec<Trajectory>> {
    push_demos(
        &scenario.demo,
        &scenario.block,
        TOOL_HALF_WIDTH,
        scenario.seed,
    )
}

/// The demonstrations and their GMM/GMR reference in the coordinates they are fitted in.
#[derive(Clone, Debug)]
pub struct PushReference {
    /// Which coordinates.
    pub choice: FrameChoice,
    /// The demonstrations' own frame (the world for [`FrameChoice::World`]).
    pub frame: TaskFrame,
    /// The demonstrations in `frame`'s coordinates.
    pub demos: Vec<Trajectory>,
    /// Their GMM/GMR reference in `frame`'s coordinates.
    pub reference: Reference,
}

impl PushReference {
    /// The scenario's demonstrations and reference in the coordinates of `choice`.
    pub fn new(scenario: &PushScenario, choice: FrameChoice) -> Result<Self> {
        let frame = match choice {
            FrameChoice::World => TaskFrame::identity(3),
            FrameChoice::Task => {
                push_frame(&scenario.frame, scenario.block.centre, scenario.demo.target)?
            }
        };
        let demos = scenario_demos(scenario)?
            .iter()
            .map(|d| frame.trajectory_to_frame(d))
            .collect::<lfd_core::Result<Vec<_>>>()?;
        let reference =
            gmr::reference_from_demos(&demos, &GmmConfig::default(), scenario.reference_points)?;
        Ok(PushReference {
            choice,
            frame,
            demos,
            reference,
        })
    }

    /// The frame `setting` is adapted in: the world, or the setting's block frame.
    pub fn frame_for(&self, scenario: &PushScenario, setting: &PushSetting) -> Result<TaskFrame> {
        match self.choice {
            FrameChoice::World => Ok(TaskFrame::identity(3)),
            FrameChoice::Task => push_frame(&scenario.frame, setting.block, setting.target),
        }
    }
}

/// The KMP's desired points for `setting` in world coordinates: start, contact via-point at
/// the reference's contact time, end.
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
    /// The optimiser's name, or `shape_map`.
    pub optimizer: String,
    /// The coordinates the adaptation was made in.
    pub frame_choice: FrameChoice,
    /// The tuning history and optimum (none for the shape-preserving map).
    pub tuning: Option<TuneReport>,
    /// Learned cost of the executed trajectory (when weights were given), in the frame.
    pub learned_cost: Option<f64>,
    /// MLE of the executed trajectory against the reference, in the frame.
    pub mle_cost: f64,
    /// Distance of the executed path from each desired point (start, contact, end; m).
    pub constraint_errors: lfd_core::ConstraintErrors,
    /// What physics made of it.
    pub outcome: PushOutcome,
    /// Wall time of tuning (s).
    pub tuning_seconds: f64,
    /// Wall time of the physics episode (s).
    pub physics_seconds: f64,
    /// The setting's frame (world from frame coordinates).
    #[serde(skip)]
    pub frame: Option<TaskFrame>,
    /// The executed trajectory (world).
    #[serde(skip)]
    pub adapted: Option<Trajectory>,
    /// The executed trajectory in the frame it was adapted in.
    #[serde(skip)]
    pub adapted_in_frame: Option<Trajectory>,
}

/// Adapts the reference to `setting` as `plan` says (tuning the KMP's `Theta` with `metric`,
/// or the shape-preserving map), then executes the result.
pub fn run_setting(
    scenario: &PushScenario,
    reference: &PushReference,
    setting: &PushSetting,
    metric: MetricKind,
    plan: &Plan,
    encoder: Option<&siamese::Encoder>,
    observe: impl FnMut(&crate::controller::SceneFrame<'_>),
) -> Result<PushRun> {
    if metric == MetricKind::Mse {
        return Err(SimError::Invalid(
            "the pushing task compares the learned metric with MLE; use mle".into(),
        ));
    }
    let started = Instant::now();
    let frame = reference.frame_for(scenario, setting)?;
    let world_constraints = push_constraints(scenario, &reference.reference, setting)?;
    let constraints = frame.constraints_to_frame(&world_constraints)?;
    let frame_choice = reference.choice;
    let reference = &reference.reference;
    let (tuning, adapted_in_frame) = match plan {
        Plan::Adapt(optimiser) => {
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
            (Some(tuning), adapted)
        }
        Plan::ShapeMap => {
            let point = |w: &Option<Waypoint>| w.as_ref().map(|w| w.position.clone());
            let (Some(start), Some(end)) = (point(&constraints.start), point(&constraints.end))
            else {
                return Err(SimError::Invalid("a push needs a start and an end".into()));
            };
            (
                None,
                shape_map(&reference.mean, start.as_slice(), end.as_slice())?,
            )
        }
    };
    let adapted = frame.trajectory_to_world(&adapted_in_frame)?;
    let tuning_seconds = started.elapsed().as_secs_f64();
    let learned_cost = learned_cost(encoder, &reference.mean, &adapted_in_frame)?;
    let mle_cost = metrics::mle(
        &adapted_in_frame,
        &reference.mean,
        &metrics::precisions(&reference.covariances)?,
    )?;
    let constraint_errors = world_constraints.errors(&adapted);
    let physics_started = Instant::now();
    let mut scene = PushScene::new(&scenario.task_for(setting))?;
    let outcome = scene.run(&adapted, observe)?;
    Ok(PushRun {
        setting: setting.name.clone(),
        metric,
        optimizer: plan.name().to_string(),
        frame_choice,
        tuning,
        learned_cost,
        mle_cost,
        constraint_errors,
        outcome,
        tuning_seconds,
        physics_seconds: physics_started.elapsed().as_secs_f64(),
        frame: Some(frame),
        adapted: Some(adapted),
        adapted_in_frame: Some(adapted_in_frame),
    })
}
