//! The peg-in-hole task (experiment E5): the hole block and its scene ([`scene`]), the scripted
//! 3-D demonstration ([`demo`]), the scenario file ([`scenario`]), and the [`Task`] the runs use:
//! a DMP adapts the demonstration to a new start and hole, the goal `insertion` below the
//! hole's top.

pub mod demo;
pub mod scenario;
pub mod scene;

use lfd_core::{Constraints, TaskFrame, Trajectory, Waypoint};
use nalgebra::DVector;

pub use demo::{PegDemoSpec, peg_demo};
pub use scenario::{PegScenario, PegSetting, PegTolerances};
pub use scene::{HoleBlock, PegClass, PegOutcome, PegScene, PegTask};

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
    /// The scenario's demonstration, in world coordinates.
    pub fn demonstration(&self) -> Result<Trajectory> {
        let top = self.hole.axis_point(0.0);
        peg_demo(&self.demo, &top, self.task.insertion, self.seed)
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
                let top = self.hole.axis_point(0.0);
                let start = demo.start();
                let start = [start[0], start[1], start[2]];
                peg_frame(
                    &self.frame,
                    [top.x, top.y, top.z],
                    start,
                    self.demo_bearing(demos),
                )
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
            FrameChoice::Task => {
                let top = self.hole_for(setting).axis_point(0.0);
                peg_frame(
                    &self.frame,
                    [top.x, top.y, top.z],
                    setting.start,
                    self.demo_bearing(demos),
                )
            }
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
}
