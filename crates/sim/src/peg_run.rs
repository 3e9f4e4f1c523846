//! One run of experiment E5: adapt the peg demonstration to a setting with a DMP, tune its
//! `Theta` with a metric and an optimiser, execute the result in physics and report both the
//! costs and what the contacts did.
//!
//! The DMP is fitted and adapted in the coordinates of a [`FrameChoice`]: the world, or the
//! task frame at the hole ([`crate::task_frame`]); the adapted path is mapped back to the world
//! before the arm executes it, and every metric compares demonstration and adaptation in the
//! frame they were adapted in.

use std::time::Instant;

use lfd_core::{GpDmp, TaskFrame, Trajectory, metrics};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use tuner::{Adapter, MetricKind, Objective, TuneReport};

use crate::controller::SceneFrame;
use crate::error::{Result, SimError};
use crate::peg::{PegOutcome, PegScene};
use crate::peg_demo::peg_demo;
use crate::scenario::{PegScenario, PegSetting};
use crate::task_frame::{FrameChoice, bearing, peg_frame, shape_map};
pub use crate::tuning::Optimiser;
use crate::tuning::{Plan, learned_cost};

/// The demonstration of a scenario, in world coordinates.
pub fn scenario_demo(scenario: &PegScenario) -> Result<Trajectory> {
    let top = scenario.hole.axis_point(0.0);
    peg_demo(&scenario.demo, &top, scenario.task.insertion, scenario.seed)
}

/// The demonstration in the coordinates it is fitted in, and the frame of those coordinates.
#[derive(Clone, Debug)]
pub struct PegDemo {
    /// Which coordinates.
    pub choice: FrameChoice,
    /// The demonstration's own frame (the world for [`FrameChoice::World`]).
    pub frame: TaskFrame,
    /// The demonstration in `frame`'s coordinates.
    pub demo: Trajectory,
    /// The demonstration's start bearing from its hole (rad), which setting frames keep.
    bearing: Option<f64>,
}

impl PegDemo {
    /// `demo` (world coordinates, from [`scenario_demo`]) in the coordinates of `choice`.
    pub fn new(scenario: &PegScenario, demo: &Trajectory, choice: FrameChoice) -> Result<Self> {
        let top = scenario.hole.axis_point(0.0);
        let start = demo.start();
        let bearing = bearing([top.x, top.y], [start[0], start[1]]);
        let frame = match choice {
            FrameChoice::World => TaskFrame::identity(3),
            FrameChoice::Task => {
                let start = [start[0], start[1], start[2]];
                peg_frame(&scenario.frame, [top.x, top.y, top.z], start, bearing)?
            }
        };
        Ok(PegDemo {
            choice,
            demo: frame.trajectory_to_frame(demo)?,
            frame,
            bearing,
        })
    }

    /// The frame `setting` is adapted in: the world, or the setting's hole frame.
    pub fn frame_for(&self, scenario: &PegScenario, setting: &PegSetting) -> Result<TaskFrame> {
        match self.choice {
            FrameChoice::World => Ok(TaskFrame::identity(3)),
            FrameChoice::Task => {
                let top = scenario.hole_for(setting).axis_point(0.0);
                peg_frame(
                    &scenario.frame,
                    [top.x, top.y, top.z],
                    setting.start,
                    self.bearing,
                )
            }
        }
    }
}

/// Everything one run produced.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PegRun {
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
    /// MSE of the executed trajectory against the demonstration, in the frame.
    pub mse_cost: f64,
    /// What physics made of it.
    pub outcome: PegOutcome,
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

/// Adapts the demonstration to `setting` as `plan` says (tuning `Theta` with `metric`, or the
/// shape-preserving map), then executes the result; `observe` sees every physics step.
pub fn run_setting(
    scenario: &PegScenario,
    demo: &PegDemo,
    setting: &PegSetting,
    metric: MetricKind,
    plan: &Plan,
    encoder: Option<&siamese::Encoder>,
    observe: impl FnMut(&SceneFrame<'_>),
) -> Result<PegRun> {
    if metric == MetricKind::Mle {
        return Err(SimError::Invalid(
            "MLE needs a probabilistic reference (KMP); the peg task adapts a DMP: use mse".into(),
        ));
    }
    let started = Instant::now();
    let frame = demo.frame_for(scenario, setting)?;
    let hole = scenario.hole_for(setting);
    let to_frame = |p: nalgebra::Point3<f64>| {
        frame.point_to_frame(&DVector::from_column_slice(p.coords.as_slice()))
    };
    let start = frame.point_to_frame(&DVector::from_row_slice(&setting.start));
    let goal = to_frame(hole.axis_point(scenario.task.insertion));
    let (tuning, adapted_in_frame) = match plan {
        Plan::Adapt(optimiser) => {
            let dmp = GpDmp::fit(&demo.demo)?;
            let adapter = Adapter::Dmp {
                dmp: &dmp,
                start,
                goal,
            };
            let objective = Objective::new(adapter, &demo.demo, metric, encoder, None)?;
            let tuning = optimiser.minimise(&objective)?;
            let adapted = objective.adapter().adapt(tuning.best_theta)?;
            (Some(tuning), adapted)
        }
        Plan::ShapeMap => (
            None,
            shape_map(&demo.demo, start.as_slice(), goal.as_slice())?,
        ),
    };
    let adapted = frame.trajectory_to_world(&adapted_in_frame)?;
    let tuning_seconds = started.elapsed().as_secs_f64();
    let learned_cost = learned_cost(encoder, &demo.demo, &adapted_in_frame)?;
    let mse_cost = metrics::mse(&adapted_in_frame, &demo.demo)?;
    let physics_started = Instant::now();
    let mut scene = PegScene::new(&scenario.task_for(setting))?;
    let outcome = scene.run(&adapted, observe)?;
    Ok(PegRun {
        setting: setting.name.clone(),
        metric,
        optimizer: plan.name().to_string(),
        frame_choice: demo.choice,
        tuning,
        learned_cost,
        mse_cost,
        outcome,
        tuning_seconds,
        physics_seconds: physics_started.elapsed().as_secs_f64(),
        frame: Some(frame),
        adapted: Some(adapted),
        adapted_in_frame: Some(adapted_in_frame),
    })
}
