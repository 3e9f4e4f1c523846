//! [`Task`]: what a task the arm is scored on gives a run — its demonstrations, the coordinates
//! they are fitted in, the desired points of a setting, and an episode in physics with its
//! outcome. Tuning and scoring are not here (they live in `harness`); a task is physics only.

use lfd_core::pose::{PoseConstraints, PoseTrajectory};
use lfd_core::{Constraints, TaskFrame, Trajectory};

use crate::controller::SceneFrame;
use crate::error::Result;
use crate::perturbation::Perturbation;
use crate::task_frame::FrameChoice;

/// The movement primitive a task's demonstrations are adapted with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Primitive {
    /// A DMP with a GP forcing term, fitted to the single demonstration; a setting gives its
    /// start and end.
    Dmp,
    /// KMP on the demonstrations' GMM/GMR reference of `reference_points` points; a setting
    /// gives start, via-points and end.
    Kmp {
        /// Points of the GMR reference.
        reference_points: usize,
    },
}

/// What an episode's outcome says, whatever the task.
pub trait TaskOutcome: Clone + std::fmt::Debug + serde::Serialize + Send {
    /// Whether the task succeeded.
    fn success(&self) -> bool;
    /// The outcome class's name (`success`, `missed_hole`, `toppled` …).
    fn class_name(&self) -> &'static str;
    /// How far the task ended from its goal (m); NaN when the episode gave no measure.
    fn task_error(&self) -> f64;
    /// RMS tip tracking error while the path ran (m); NaN when it did not run.
    fn tracking_rms(&self) -> f64;
    /// What stopped the episode early (IK, the velocity limits, a blow-up), if anything.
    fn abort(&self) -> Option<&str>;
}

/// A task: a scenario file's demonstrations, settings and scene.
pub trait Task: Clone + Sync {
    /// One thing a run is asked to do (a new start, hole, block or target).
    type Setting: Sync;
    /// What physics made of an episode.
    type Outcome: TaskOutcome;

    /// The task's name in reports (`peg`, `push`).
    const NAME: &'static str;

    /// The primitive the demonstrations are adapted with.
    fn primitive(&self) -> Primitive;
    /// The settings of the scenario.
    fn settings(&self) -> &[Self::Setting];
    /// A setting's name in tables.
    fn setting_name(setting: &Self::Setting) -> &str;
    /// The demonstrations, in world coordinates (one for [`Primitive::Dmp`]).
    fn demonstrations(&self) -> Result<Vec<Trajectory>>;
    /// The frame the demonstrations (`demos`, world) are fitted in.
    fn demo_frame(&self, choice: FrameChoice, demos: &[Trajectory]) -> Result<TaskFrame>;
    /// The frame `setting` is adapted in; `demos` are the world demonstrations.
    fn setting_frame(
        &self,
        choice: FrameChoice,
        demos: &[Trajectory],
        setting: &Self::Setting,
    ) -> Result<TaskFrame>;
    /// The desired points of `setting` in world coordinates; via-points are timed on
    /// `reference`, the trajectory the primitive adapts.
    fn constraints(&self, setting: &Self::Setting, reference: &Trajectory) -> Result<Constraints>;
    /// The limits `setting`'s adaptation keeps, in world coordinates (obstacles the scene
    /// implies, limits the file gives); `demos` are the world demonstrations. None by default.
    fn limits(&self, _setting: &Self::Setting, _demos: &[Trajectory]) -> Result<lfd_core::Limits> {
        Ok(lfd_core::Limits::none())
    }
    /// The scenario with every episode run under `perturbation`.
    fn perturbed(&self, perturbation: Perturbation) -> Self;
    /// Executes `path` (world) in a fresh scene of `setting`; `observe` sees every step.
    fn execute(
        &self,
        setting: &Self::Setting,
        path: &Trajectory,
        observe: impl FnMut(&SceneFrame<'_>),
    ) -> Result<Self::Outcome>;

    /// The demonstrations as poses (world) when the task turns the tool (a tilted hole);
    /// `None` when it adapts positions with the tool held (then the `pose` hooks are unused).
    fn pose_demonstrations(&self) -> Result<Option<Vec<PoseTrajectory>>> {
        Ok(None)
    }
    /// The desired poses of `setting` in world coordinates (a pose task).
    fn pose_constraints(&self, _setting: &Self::Setting) -> Result<PoseConstraints> {
        Err(positions_only(Self::NAME))
    }
    /// Executes tip poses `path` (world) in a fresh scene of `setting` (a pose task).
    fn execute_poses(
        &self,
        _setting: &Self::Setting,
        _path: &PoseTrajectory,
        _observe: impl FnMut(&SceneFrame<'_>),
    ) -> Result<Self::Outcome> {
        Err(positions_only(Self::NAME))
    }
}

fn positions_only(task: &str) -> crate::error::SimError {
    crate::error::SimError::Invalid(format!(
        "the {task} task adapts positions with the tool held; it has no pose demonstrations"
    ))
}
