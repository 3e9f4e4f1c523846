//! The peg-in-hole task (experiment E5): the hole block and its scene ([`scene`]), the scripted
//! 3-D demonstration ([`demo`]), the scenario file ([`scenario`]), and the [`Task`] the runs use:
//! a DMP adapts the demonstration to a new start and hole, the goal `insertion` below the
//! hole's top.

pub mod demo;
pub mod scenario;
pub mod scene;

use lfd_core::pose::{PoseConstraints, PoseTrajectory, PoseWaypoint};
use lfd_core::{Constraints, TaskFrame, Trajectory, Waypoint};
use nalgebra::{DVector, Vector3};

pub use demo::{PegDemoSpec, peg_demo, peg_pose_demo};
pub use scenario::{PegScenario, PegSetting, PegTolerances};
pub use scene::{HoleBlock, ObstacleHit, PegClass, PegOutcome, PegScene, PegTask};

use crate::controller::SceneFrame;
use crate::error::Result;
use crate::perturbation::Perturbation;
use crate::task::{Primitive, Task, TaskOutcome};
use crate::task_frame::{FrameChoice, bearing, peg_frame};

impl TaskOutcome for PegOutcome {
    fn success(&self) -> bool {
        self.success
    }

    fn class_name(&self) -> &'static str {
        self.class.name()
    }

    /// The tip's lateral distance from the hole's axis at its top.
    fn task_error(&self) -> f64 {
        self.lateral_error
    }
    fn tracking_rms(&self) -> f64 {
        self.tracking_rms
    }

    fn abort(&self) -> Option<&str> {
        self.abort.as_deref()
    }
}

impl PegScenario {
    /// The scenario's demonstration, in world coordinates (the positions of
    /// [`PegScenario::pose_demonstration`] when the scenario [adapts poses](PegScenario::adapts_poses)).
    pub fn demonstration(&self) -> Result<Trajectory> {
        if self.adapts_poses() {
            return Ok(self.pose_demonstration()?.position().clone());
        }
        let top = self.hole.axis_point(0.0);
        peg_demo(&self.demo, &top, self.task.insertion, self.seed)
    }

    /// The demonstration as poses: into its own hole along the hole's axis, the tool turning
    /// from pointing down to the hole's insertion orientation over the transfer.
    pub fn pose_demonstration(&self) -> Result<lfd_core::pose::PoseTrajectory> {
        peg_pose_demo(&self.demo, &self.hole, self.task.insertion, self.seed)
    }

    /// The frame of `hole` for a start at `start`: at the hole's mouth, turned about the
    /// vertical as `[frame] heading` says and then with the hole's tilt, so that the frame's z
    /// is the hole's axis (an upright hole: the tabletop frame).
    fn hole_frame(
        &self,
        hole: &HoleBlock,
        start: [f64; 3],
        demos: &[Trajectory],
    ) -> Result<TaskFrame> {
        let top = hole.top_centre();
        let tabletop = peg_frame(
            &self.frame,
            [top.x, top.y, top.z],
            start,
            self.demo_bearing(demos),
        )?;
        if !hole.is_tilted() {
            return Ok(tabletop);
        }
        let tilt = hole.rotation().to_rotation_matrix();
        let tilt = nalgebra::DMatrix::from_fn(3, 3, |i, j| tilt[(i, j)]);
        Ok(TaskFrame::new(
            tabletop.origin().clone(),
            tilt * tabletop.rotation(),
        )?)
    }

    /// The demonstration's start bearing from its hole (rad), which setting frames keep.
    fn demo_bearing(&self, demos: &[Trajectory]) -> Option<f64> {
        let top = self.hole.axis_point(0.0);
        let start = demos.first()?.start();
        bearing([top.x, top.y], [start[0], start[1]])
    }
}

impl Task for PegScenario {
    type Setting = PegSetting;
    type Outcome = PegOutcome;
    const NAME: &'static str = "peg";

    fn primitive(&self) -> Primitive {
        Primitive::Dmp
    }

    fn settings(&self) -> &[PegSetting] {
        &self.settings
    }

    fn setting_name(setting: &PegSetting) -> &str {
        &setting.name
    }

    fn demonstrations(&self) -> Result<Vec<Trajectory>> {
        Ok(vec![self.demonstration()?])
    }

    fn demo_frame(&self, choice: FrameChoice, demos: &[Trajectory]) -> Result<TaskFrame> {
        match (choice, demos.first()) {
            (FrameChoice::Task, Some(demo)) => {
                let start = demo.start();
                self.hole_frame(&self.hole, [start[0], start[1], start[2]], demos)
            }
            _ => Ok(TaskFrame::identity(3)),
        }
    }

    fn setting_frame(
        &self,
        choice: FrameChoice,
        demos: &[Trajectory],
        setting: &PegSetting,
    ) -> Result<TaskFrame> {
        match choice {
            FrameChoice::World => Ok(TaskFrame::identity(3)),
            FrameChoice::Task => self.hole_frame(&self.hole_for(setting), setting.start, demos),
        }
    }

    /// The setting's start and the goal `insertion` below its hole's top.
    fn constraints(&self, setting: &PegSetting, _reference: &Trajectory) -> Result<Constraints> {
        let goal = self.hole_for(setting).axis_point(self.task.insertion);
        Ok(Constraints {
            start: Some(Waypoint::position(DVector::from_row_slice(&setting.start))),
            via: Vec::new(),
            end: Some(Waypoint::position(DVector::from_column_slice(
                goal.coords.as_slice(),
            ))),
        })
    }

    /// The pocket's limits and the file's, at the setting's hole.
    fn limits(&self, setting: &PegSetting, demos: &[Trajectory]) -> Result<lfd_core::Limits> {
        self.limits_for(setting, demos)
    }

    fn perturbed(&self, perturbation: Perturbation) -> Self {
        PegScenario {
            perturbation,
            ..self.clone()
        }
    }

    fn execute(
        &self,
        setting: &PegSetting,
        path: &Trajectory,
        observe: impl FnMut(&SceneFrame<'_>),
    ) -> Result<PegOutcome> {
        PegScene::new(&self.task_for(setting))?.run(path, observe)
    }

    fn pose_demonstrations(&self) -> Result<Option<Vec<PoseTrajectory>>> {
        Ok(if self.adapts_poses() {
            Some(vec![self.pose_demonstration()?])
        } else {
            None
        })
    }

    /// The setting's start with the tool pointing down, and the goal `insertion` along its
    /// hole's axis in the hole's insertion orientation.
    fn pose_constraints(&self, setting: &PegSetting) -> Result<PoseConstraints> {
        let hole = self.hole_for(setting);
        let goal = hole.axis_point(self.task.insertion);
        Ok(PoseConstraints {
            start: Some(PoseWaypoint::new(
                Vector3::from(setting.start),
                crate::tool::peg_down(),
            )),
            via: Vec::new(),
            end: Some(PoseWaypoint::new(goal.coords, hole.insertion_orientation())),
        })
    }

    fn execute_poses(
        &self,
        setting: &PegSetting,
        path: &PoseTrajectory,
        observe: impl FnMut(&SceneFrame<'_>),
    ) -> Result<PegOutcome> {
        PegScene::new(&self.task_for(setting))?.run_poses(path, observe)
    }
}
