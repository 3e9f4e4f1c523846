//! One run of a task (experiments E5 and E6): adapt the task's demonstrations to a setting with
//! its primitive, tune `Theta` with a metric and an optimizer (or take the shape-preserving
//! map), execute the result in physics and report the costs beside what the contacts did.
//!
//! The primitive fits and adapts in the coordinates of a [`FrameChoice`]: the world, or the
//! task frame of the setting's objects; the adapted path is mapped back to the world before the
//! arm executes it, and every metric compares reference and adaptation in the frame they were
//! adapted in.

use std::time::Instant;

use lfd_core::gmm::GmmConfig;
use lfd_core::gmr::{self, Reference};
use lfd_core::kmp::KmpConfig;
use lfd_core::pose::{
    PoseCoordinates, PoseTrajectory, pose_constraints_to_frame, pose_to_frame, pose_to_world,
};
use lfd_core::{ConstraintErrors, GpDmp, TaskFrame, Trajectory, Waypoint, metrics};
use nalgebra::UnitQuaternion;
use serde::Serialize;
use sim::controller::SceneFrame;
use sim::task_frame::{FrameChoice, pose_shape_map, shape_map};
use sim::{Primitive, Task};
use tuner::{FittedPrimitive, MetricKind, Objective, TuneReport};

use crate::error::{HarnessError, Result};
use crate::tuning::{Plan, learned_cost};

/// The classic metric the paper compares the learned one with for a primitive: MSE against
/// the demonstration (DMP), MLE against the GMR reference (KMP).
pub fn baseline(primitive: Primitive) -> MetricKind {
    primitive_kind(primitive).baseline()
}

/// Which of the method's primitives a task's `primitive` is.
pub fn primitive_kind(primitive: Primitive) -> tuner::PrimitiveKind {
    match primitive {
        Primitive::Dmp => tuner::PrimitiveKind::Dmp,
        Primitive::Kmp { .. } => tuner::PrimitiveKind::Kmp,
    }
}

/// A task's demonstrations in the coordinates they are fitted in, with what its metrics
/// compare against.
#[derive(Clone, Debug)]
pub struct TaskDemos {
    /// Which coordinates.
    pub choice: FrameChoice,
    /// The demonstrations' own frame (the world for [`FrameChoice::World`]).
    pub frame: TaskFrame,
    /// The demonstrations in world coordinates (setting frames may depend on them).
    pub world: Vec<Trajectory>,
    /// The demonstrations in `frame`'s coordinates.
    pub demos: Vec<Trajectory>,
    /// The GMM/GMR reference in `frame`'s coordinates ([`Primitive::Kmp`] only).
    pub reference: Option<Reference>,
    /// A pose task's demonstrations as poses and the coordinates its metrics compare in; then
    /// `demos` are those coordinates (6-D, [`PoseCoordinates`]).
    pub poses: Option<PoseDemos>,
}

/// A pose task's demonstrations (see [`TaskDemos::poses`]).
#[derive(Clone, Debug)]
pub struct PoseDemos {
    /// In world coordinates.
    pub world: Vec<PoseTrajectory>,
    /// In the demonstrations' frame.
    pub frame: Vec<PoseTrajectory>,
    /// The pose coordinates (at the frame demonstrations' middle orientation).
    pub coordinates: PoseCoordinates,
}

impl TaskDemos {
    /// `task`'s demonstrations in the coordinates of `choice` (with their GMR reference for a
    /// KMP task).
    pub fn new<T: Task>(task: &T, choice: FrameChoice) -> Result<Self> {
        let world = task.demonstrations()?;
        let frame = task.demo_frame(choice, &world)?;
        let mut demos = world
            .iter()
            .map(|d| frame.trajectory_to_frame(d))
            .collect::<lfd_core::Result<Vec<_>>>()?;
        let poses = match task.pose_demonstrations()? {
            None => None,
            Some(world_poses) => {
                if task.primitive() != Primitive::Dmp {
                    return Err(HarnessError::Invalid(format!(
                        "the {} task turns the tool: poses are adapted with the DMP, not KMP",
                        T::NAME
                    )));
                }
                let in_frame = world_poses
                    .iter()
                    .map(|p| pose_to_frame(p, &frame))
                    .collect::<lfd_core::Result<Vec<_>>>()?;
                let coordinates = PoseCoordinates::for_demos(&in_frame)?;
                demos = in_frame
                    .iter()
                    .map(|p| coordinates.encode(p, &format!("the {} demonstration", T::NAME)))
                    .collect::<lfd_core::Result<Vec<_>>>()?;
                Some(PoseDemos {
                    world: world_poses,
                    frame: in_frame,
                    coordinates,
                })
            }
        };
        let reference = match task.primitive() {
            Primitive::Dmp if demos.len() != 1 => {
                return Err(HarnessError::Invalid(format!(
                    "the {} task adapts a DMP, which fits one demonstration; it gave {}",
                    T::NAME,
                    demos.len()
                )));
            }
            Primitive::Dmp => None,
            Primitive::Kmp { reference_points } => Some(gmr::reference_from_demos(
                &demos,
                &GmmConfig::default(),
                reference_points,
            )?),
        };
        Ok(TaskDemos {
            choice,
            frame,
            world,
            demos,
            reference,
            poses,
        })
    }

    /// What the metrics compare an adaptation with (in the frame): the demonstration of a DMP
    /// task, the GMR mean of a KMP task.
    pub fn target(&self) -> &Trajectory {
        match &self.reference {
            Some(reference) => &reference.mean,
            None => &self.demos[0],
        }
    }

    /// The baseline cost of `adapted` (in the frame): MSE against the demonstration, or MLE
    /// against the GMR reference.
    pub fn baseline_cost(&self, adapted: &Trajectory) -> Result<f64> {
        Ok(match &self.reference {
            Some(reference) => metrics::mle(
                adapted,
                &reference.mean,
                &metrics::precisions(&reference.covariances)?,
            )?,
            None => match &self.poses {
                Some(p) => lfd_core::pose::metrics::mse(&p.coordinates, adapted, &self.demos[0])?,
                None => metrics::mse(adapted, &self.demos[0])?,
            },
        })
    }
}

/// Everything one run produced.
#[derive(Clone, Debug, Serialize)]
pub struct TaskRun<O> {
    /// The setting's name.
    pub setting: String,
    /// The metric tuned.
    pub metric: MetricKind,
    /// The optimizer, or `shape_map`.
    pub optimizer: tuner::OptimizerKind,
    /// The coordinates the adaptation was made in.
    pub frame_choice: FrameChoice,
    /// The tuning history and optimum (none for the shape-preserving map).
    pub tuning: Option<TuneReport>,
    /// Learned cost of the executed trajectory (when weights were given), in the frame.
    pub learned_cost: Option<f64>,
    /// Baseline cost ([`baseline`]) of the executed trajectory, in the frame.
    pub baseline_cost: f64,
    /// Distance of the executed path from each desired point (start, via-points, end; m).
    pub constraint_errors: ConstraintErrors,
    /// What physics made of it.
    pub outcome: O,
    /// Wall time of tuning (s).
    pub tuning_seconds: f64,
    /// Wall time of the physics episode (s).
    pub physics_seconds: f64,
    /// The setting's frame (world from frame coordinates).
    #[serde(skip)]
    pub frame: TaskFrame,
    /// The executed trajectory (world).
    #[serde(skip)]
    pub adapted: Trajectory,
    /// The executed trajectory in the frame it was adapted in (pose coordinates for a pose
    /// task).
    #[serde(skip)]
    pub adapted_in_frame: Trajectory,
    /// The executed tool orientations (world), for a pose task.
    #[serde(skip)]
    pub orientations: Option<Vec<UnitQuaternion<f64>>>,
}

/// Adapts `demos` to `setting` as `plan` says (tuning `Theta` with `metric`, or the
/// shape-preserving map), then executes the result; `observe` sees every physics step.
pub fn run_setting<T: Task>(
    task: &T,
    demos: &TaskDemos,
    setting: &T::Setting,
    metric: MetricKind,
    plan: &Plan,
    encoder: Option<&siamese::Encoder>,
    observe: impl FnMut(&SceneFrame<'_>),
) -> Result<TaskRun<T::Outcome>> {
    check_metric::<T>(task.primitive(), metric)?;
    if let Some(poses) = &demos.poses {
        return run_pose_setting(task, demos, poses, setting, metric, plan, encoder, observe);
    }
    let started = Instant::now();
    let frame = task.setting_frame(demos.choice, &demos.world, setting)?;
    let target = demos.target();
    let world_constraints = task.constraints(setting, target)?;
    let constraints = frame.constraints_to_frame(&world_constraints)?;
    let point = |w: &Option<Waypoint>| w.as_ref().map(|w| w.position.clone());
    let (tuning, adapted_in_frame) = match plan {
        Plan::Adapt(optimizer) => {
            let limits = task.limits(setting, &demos.world)?.to_frame(&frame)?;
            let primitive = match &demos.reference {
                None => {
                    if point(&constraints.start).is_none() || point(&constraints.end).is_none() {
                        return Err(HarnessError::Invalid(format!(
                            "a {} setting needs a start and an end for the DMP",
                            T::NAME
                        )));
                    }
                    FittedPrimitive::from_dmp(GpDmp::fit(target)?, &constraints)?
                }
                Some(reference) => {
                    FittedPrimitive::kmp(reference, &constraints, KmpConfig::default())?
                }
            }
            .with_limits(limits)?;
            let objective = Objective::new(&primitive, metric, encoder)?;
            let tuning = optimizer.minimise(&objective, &lfd_core::ThetaBounds::DEFAULT)?;
            let adapted = primitive.adapt(tuning.best_theta)?;
            (Some(tuning), adapted)
        }
        Plan::ShapeMap => {
            let (Some(start), Some(end)) = (point(&constraints.start), point(&constraints.end))
            else {
                return Err(HarnessError::Invalid(format!(
                    "the shape-preserving map needs a {} setting's start and end",
                    T::NAME
                )));
            };
            (None, shape_map(target, start.as_slice(), end.as_slice())?)
        }
    };
    let path = ExecutedPath::Positions(frame.trajectory_to_world(&adapted_in_frame)?);
    let adaptation = Adaptation {
        started,
        frame,
        tuning,
        adapted_in_frame,
        world_constraints,
        path,
    };
    execute_adaptation(
        task, demos, setting, metric, plan, encoder, adaptation, observe,
    )
}

/// The world path a run executes: positions with the tool held, or poses.
enum ExecutedPath {
    Positions(Trajectory),
    Poses(PoseTrajectory),
}

/// What a run adapted, before it is scored and executed.
struct Adaptation {
    /// When the run started.
    started: Instant,
    frame: TaskFrame,
    tuning: Option<TuneReport>,
    adapted_in_frame: Trajectory,
    /// The setting's desired points (world), the executed positions' errors are measured from.
    world_constraints: lfd_core::Constraints,
    path: ExecutedPath,
}

/// Scores `adaptation` in its frame, executes its world path and reports the run.
#[allow(clippy::too_many_arguments)]
fn execute_adaptation<T: Task>(
    task: &T,
    demos: &TaskDemos,
    setting: &T::Setting,
    metric: MetricKind,
    plan: &Plan,
    encoder: Option<&siamese::Encoder>,
    adaptation: Adaptation,
    observe: impl FnMut(&SceneFrame<'_>),
) -> Result<TaskRun<T::Outcome>> {
    let Adaptation {
        started,
        frame,
        tuning,
        adapted_in_frame,
        world_constraints,
        path,
    } = adaptation;
    let tuning_seconds = started.elapsed().as_secs_f64();
    let target = demos.target();
    let learned_cost = learned_cost(encoder, target, &adapted_in_frame)?;
    let baseline_cost = demos.baseline_cost(&adapted_in_frame)?;
    let (adapted, orientations) = match &path {
        ExecutedPath::Positions(p) => (p.clone(), None),
        ExecutedPath::Poses(p) => (p.position().clone(), Some(p.orientations().to_vec())),
    };
    let constraint_errors = world_constraints.errors(&adapted);
    let physics_started = Instant::now();
    let outcome = match &path {
        ExecutedPath::Positions(p) => task.execute(setting, p, observe)?,
        ExecutedPath::Poses(p) => task.execute_poses(setting, p, observe)?,
    };
    Ok(TaskRun {
        setting: T::setting_name(setting).to_string(),
        metric,
        optimizer: plan.kind(),
        frame_choice: demos.choice,
        tuning,
        learned_cost,
        baseline_cost,
        constraint_errors,
        outcome,
        tuning_seconds,
        physics_seconds: physics_started.elapsed().as_secs_f64(),
        frame,
        adapted,
        adapted_in_frame,
        orientations,
    })
}

/// [`run_setting`] for a pose task: the pose DMP (position and quaternion DMP under one
/// `Theta`) adapts the frame demonstration to the setting's desired poses, or the pose shape
/// map does; the metrics compare in pose coordinates; the arm executes the poses.
#[allow(clippy::too_many_arguments)]
fn run_pose_setting<T: Task>(
    task: &T,
    demos: &TaskDemos,
    poses: &PoseDemos,
    setting: &T::Setting,
    metric: MetricKind,
    plan: &Plan,
    encoder: Option<&siamese::Encoder>,
    observe: impl FnMut(&SceneFrame<'_>),
) -> Result<TaskRun<T::Outcome>> {
    let started = Instant::now();
    let frame = task.setting_frame(demos.choice, &demos.world, setting)?;
    let world_poses = task.pose_constraints(setting)?;
    let desired = pose_constraints_to_frame(&world_poses, &frame)?;
    let (Some(start), Some(end)) = (&desired.start, &desired.end) else {
        return Err(HarnessError::Invalid(format!(
            "a {} setting needs a start and an end pose for the DMP",
            T::NAME
        )));
    };
    let coordinates = &poses.coordinates;
    let (tuning, adapted_in_frame) = match plan {
        Plan::Adapt(optimizer) => {
            // per axis, as the position DMP of the tasks (in the task frame both coincide)
            let primitive = FittedPrimitive::pose_dmp(
                &poses.frame[0],
                lfd_core::ForcingScaling::PerAxis,
                &desired,
            )?;
            let objective = Objective::new(&primitive, metric, encoder)?;
            let tuning = optimizer.minimise(&objective, &lfd_core::ThetaBounds::DEFAULT)?;
            let adapted = primitive.adapt(tuning.best_theta)?;
            (Some(tuning), adapted)
        }
        Plan::ShapeMap => {
            let mapped = pose_shape_map(&poses.frame[0], start, end)?;
            (None, coordinates.encode(&mapped, "the shape map")?)
        }
    };
    let executed = pose_to_world(&coordinates.decode(&adapted_in_frame)?, &frame)?;
    let adaptation = Adaptation {
        started,
        frame,
        tuning,
        adapted_in_frame,
        world_constraints: task.constraints(setting, &demos.world[0])?,
        path: ExecutedPath::Poses(executed),
    };
    execute_adaptation(
        task, demos, setting, metric, plan, encoder, adaptation, observe,
    )
}

/// Refuses the other primitive's classic metric for `T`: MLE needs a KMP's covariances, and a
/// KMP task is compared with MLE, not MSE. The learned metrics and Fréchet suit both.
pub fn check_metric<T: Task>(primitive: Primitive, metric: MetricKind) -> Result<()> {
    let (name, refused, why) = match primitive {
        Primitive::Dmp => (
            "DMP",
            MetricKind::Mle,
            "MLE needs a probabilistic reference (KMP)",
        ),
        Primitive::Kmp { .. } => (
            "KMP",
            MetricKind::Mse,
            "a KMP task compares the learned metric with MLE",
        ),
    };
    if metric != refused {
        return Ok(());
    }
    Err(HarnessError::Invalid(format!(
        "the {} task adapts a {name}: {why}; tune with {} or a learned metric",
        T::NAME,
        baseline(primitive).name()
    )))
}
