//! The pushing scenario file: the demonstrations, the block, tolerances and the settings.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::demo::PushDemoSpec;
use super::scene::{PushBlock, PushTask};
use crate::error::Result;
use crate::fields::first_not_positive;
use crate::perturbation::Perturbation;
use crate::robot::{Rig, RobotSpec, ToolSpec};
use crate::scenario::{ScenarioFile, arm_error, field_error, scenario_fields, table_error};

/// A pushing scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushScenario {
    /// Seed of the demonstrations and of every random choice of a run.
    pub seed: u64,
    /// The arm (`[robot]`); the repository's panda7, which carries the peg, when absent.
    #[serde(default)]
    pub robot: RobotSpec,
    /// The bar attached to the end effector (`[tool]`); absent: the URDF carries the tool.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool: Option<ToolSpec>,
    /// How the demonstrations are scripted.
    pub demo: PushDemoSpec,
    /// The block the demonstrations push (its `centre` is where they find it).
    pub block: PushBlock,
    /// Points of the GMR reference the KMP adapts.
    #[serde(default = "default_reference_points")]
    pub reference_points: usize,
    /// Tolerances and timing.
    #[serde(default)]
    pub task: PushTolerances,
    /// The task frame demonstrations and constraints are expressed in (`--frame task`).
    #[serde(default)]
    pub frame: crate::task_frame::PushFrameSpec,
    /// Faults every run of the scenario is executed under (none by default).
    #[serde(default, skip_serializing_if = "Perturbation::is_none")]
    pub perturbation: Perturbation,
    /// What the adaptation is asked to do.
    pub settings: Vec<PushSetting>,
}

fn default_reference_points() -> usize {
    100
}

/// Tolerances and timing of the pushing task.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushTolerances {
    /// Largest distance of the block's centre from the target (m).
    pub tolerance: f64,
    /// Tilt beyond which the block counts as toppled (degrees).
    pub topple_degrees: f64,
    /// Time held at the end before scoring (s).
    pub settle: f64,
}

impl Default for PushTolerances {
    fn default() -> Self {
        Self {
            tolerance: 0.02,
            topple_degrees: 30.0,
            settle: 0.5,
        }
    }
}

/// One pushing setting: where the tool starts, where the block is, where it must go.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushSetting {
    /// Short name used in tables.
    pub name: String,
    /// New start of the tool tip (m, world).
    pub start: [f64; 3],
    /// New block position on the table (m).
    pub block: [f64; 2],
    /// New push target (m).
    pub target: [f64; 2],
}

impl ScenarioFile for PushScenario {
    scenario_fields!();

    /// Refuses a scenario whose demonstrations or settings put the tool where the arm cannot
    /// place it (the start, the contact on the block's face, the push's end) or a block inside
    /// the arm's base; the error names the field.
    fn check_reach(&self, path: &Path) -> Result<()> {
        let rig = Rig::new(&self.robot, self.tool.as_ref(), &Default::default())
            .map_err(|e| arm_error(path, e))?;
        let arm = crate::reach::Workspace::of(&rig.world, &rig.home);
        let half = 0.5 * self.block.side * std::f64::consts::SQRT_2;
        let check = |start_field: &str,
                     block_field: &str,
                     target_field: &str,
                     start: [f64; 3],
                     centre: [f64; 2],
                     target: [f64; 2]|
         -> Result<()> {
            let block = PushBlock {
                centre,
                ..self.block
            };
            let tool = PushTask::new(&self.robot.urdf, block, target).tool_orientation();
            arm.reach(start, tool)
                .map_err(|m| field_error(path, start_field, m))?;
            arm.clear_of_base(centre, half)
                .map_err(|m| field_error(path, block_field, m))?;
            let (contact, end) = super::demo::push_points(
                &block,
                target,
                self.demo.push_height,
                self.tool_half_width(),
            )
            .map_err(|e| field_error(path, target_field, e.to_string()))?;
            arm.reach(contact.into(), tool)
                .map_err(|m| field_error(path, block_field, m))?;
            arm.clear_of_base(target, half)
                .and_then(|()| arm.reach(end.into(), tool))
                .map_err(|m| field_error(path, target_field, m))
        };
        check(
            "demo.start",
            "block.centre",
            "demo.target",
            self.demo.start,
            self.block.centre,
            self.demo.target,
        )?;
        for (i, s) in self.settings.iter().enumerate() {
            check(
                &format!("settings[{i}].start"),
                &format!("settings[{i}].block"),
                &format!("settings[{i}].target"),
                s.start,
                s.block,
                s.target,
            )?;
        }
        Ok(())
    }

    /// Checks every value; errors name the field.
    fn validate(&self, path: &Path) -> Result<()> {
        self.block
            .validate("block")
            .map_err(|m| table_error(path, "block", m))?;
        self.perturbation
            .validate("perturbation")
            .map_err(|m| table_error(path, "perturbation", m))?;
        self.demo
            .validate("demo", &self.block)
            .map_err(|e| table_error(path, "demo", e))?;
        if !(10..=400).contains(&self.reference_points) {
            return Err(field_error(
                path,
                "reference_points",
                "must be between 10 and 400",
            ));
        }
        let t = &self.task;
        if let Some((name, what)) = first_not_positive(&[
            ("task.tolerance", t.tolerance),
            ("task.topple_degrees", t.topple_degrees),
            ("task.settle", t.settle),
        ]) {
            return Err(field_error(path, name, what));
        }
        if self.settings.is_empty() {
            return Err(field_error(
                path,
                "settings",
                "at least one [[settings]] entry is needed",
            ));
        }
        for (i, s) in self.settings.iter().enumerate() {
            let finite = s
                .start
                .iter()
                .chain(&s.block)
                .chain(&s.target)
                .all(|v| v.is_finite());
            if !finite {
                return Err(field_error(
                    path,
                    &format!("settings[{i}]"),
                    "start, block and target must be finite",
                ));
            }
            let d =
                ((s.block[0] - s.target[0]).powi(2) + (s.block[1] - s.target[1]).powi(2)).sqrt();
            if d < 0.01 {
                return Err(field_error(
                    path,
                    &format!("settings[{i}].target"),
                    "must be at least 1 cm from the block",
                ));
            }
        }
        Ok(())
    }

    /// Where the tool must go, turned to its push: the demonstrations' start first, then their
    /// contact on the block's face and push end, then each setting's start, contact and end (a
    /// push whose points cannot be placed contributes its start only).
    fn reach_targets(&self) -> Vec<nalgebra::Isometry3<f64>> {
        let pushes = std::iter::once((self.demo.start, self.block.centre, self.demo.target))
            .chain(self.settings.iter().map(|s| (s.start, s.block, s.target)));
        let mut targets = Vec::new();
        for (start, centre, target) in pushes {
            let block = PushBlock {
                centre,
                ..self.block
            };
            let tool = PushTask::new(&self.robot.urdf, block, target).tool_orientation();
            let at = |p: [f64; 3]| {
                nalgebra::Isometry3::from_parts(nalgebra::Translation3::new(p[0], p[1], p[2]), tool)
            };
            targets.push(at(start));
            let points = super::demo::push_points(
                &block,
                target,
                self.demo.push_height,
                self.tool_half_width(),
            );
            if let Ok((contact, end)) = points {
                targets.push(at(contact.into()));
                targets.push(at(end.into()));
            }
        }
        targets
    }
}

impl PushScenario {
    /// Half the width of the tool's pushing face (m): the `[tool]` bar's, or the repository
    /// peg's when the URDF carries the tool.
    pub fn tool_half_width(&self) -> f64 {
        self.tool
            .map_or(crate::tool::TOOL_HALF_WIDTH, |tool| tool.half_width())
    }

    /// The physics task of `setting`.
    pub fn task_for(&self, setting: &PushSetting) -> PushTask {
        let block = PushBlock {
            centre: setting.block,
            ..self.block
        };
        let mut task = PushTask::new(&self.robot.urdf, block, setting.target);
        task.robot = self.robot.clone();
        task.tool = self.tool;
        task.tolerance = self.task.tolerance;
        task.topple_angle = self.task.topple_degrees.to_radians();
        task.settle = self.task.settle;
        task.perturbation = self.perturbation;
        task
    }
}
