//! The pushing task (experiment E6): the block and its scene ([`scene`]), the five seeded
//! demonstrations ([`demo`]), the scenario file ([`scenario`]), and the [`Task`] the runs use:
//! KMP adapts the demonstrations' GMM/GMR reference to a new start, a contact via-point behind
//! the block and the push's end.

pub mod demo;
pub mod scenario;
pub mod scene;

use lfd_core::{Constraints, TaskFrame, Trajectory, ViaPoint, Waypoint};
use nalgebra::DVector;

pub use demo::{CONTACT_PHASE, MAX_DEMONSTRATIONS, PushDemoSpec, push_demos, push_points};
pub use scenario::{PushScenario, PushSetting, PushTolerances};
pub use scene::{PushBlock, PushClass, PushOutcome, PushScene, PushTask};

use crate::controller::SceneFrame;
use crate::error::Result;
use crate::perturbation::Perturbation;
use crate::task::{Primitive, Task, TaskOutcome};
use crate::task_frame::{FrameChoice, push_frame};

impl TaskOutcome for PushOutcome {
    fn success(&self) -> bool {
        self.success
    }

    fn class_name(&self) -> &'static str {
        self.class.name()
    }

    /// The block's final distance from the target.
    fn task_error(&self) -> f64 {
        self.target_error
    }
    fn tracking_rms(&self) -> f64 {
        self.tracking_rms
    }

    fn abort(&self) -> Option<&str> {
        self.abort.as_deref()
    }
}

impl PushScenario {
    /// The scenario's demonstrations, in world coordinates.
    pub fn demonstrations(&self) -> Result<Vec<Trajectory>> {
        push_demos(&self.demo, &self.block, self.tool_half_width(), self.seed)
    }
}

impl Task for PushScenario {
    type Setting = PushSetting;
    type Outcome = PushOutcome;
    const NAME: &'static str = "push";

    fn primitive(&self) -> Primitive {
        Primitive::Kmp {
            reference_points: self.reference_points,
        }
    }

    fn settings(&self) -> &[PushSetting] {
        &self.settings
    }

    fn setting_name(setting: &PushSetting) -> &str {
        &setting.name
    }

    fn demonstrations(&self) -> Result<Vec<Trajectory>> {
        PushScenario::demonstrations(self)
    }

    fn demo_frame(&self, choice: FrameChoice, _demos: &[Trajectory]) -> Result<TaskFrame> {
        match choice {
            FrameChoice::World => Ok(TaskFrame::identity(3)),
            FrameChoice::Task => push_frame(&self.frame, self.block.centre, self.demo.target),
        }
    }

    fn setting_frame(
        &self,
        choice: FrameChoice,
        _demos: &[Trajectory],
        setting: &PushSetting,
    ) -> Result<TaskFrame> {
        match choice {
            FrameChoice::World => Ok(TaskFrame::identity(3)),
            FrameChoice::Task => push_frame(&self.frame, setting.block, setting.target),
        }
    }

    /// Start, the contact via-point at the reference's contact time, end.
    fn constraints(&self, setting: &PushSetting, reference: &Trajectory) -> Result<Constraints> {
        let block = PushBlock {
            centre: setting.block,
            ..self.block
        };
        let (contact, end) = push_points(
            &block,
            setting.target,
            self.demo.push_height,
            self.tool_half_width(),
        )?;
        let t_contact = reference.start_time() + CONTACT_PHASE * reference.duration();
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

    fn perturbed(&self, perturbation: Perturbation) -> Self {
        PushScenario {
            perturbation,
            ..self.clone()
        }
    }

    fn execute(
        &self,
        setting: &PushSetting,
        path: &Trajectory,
        observe: impl FnMut(&SceneFrame<'_>),
    ) -> Result<PushOutcome> {
        PushScene::new(&self.task_for(setting))?.run(path, observe)
    }
}
