//! Scenario files (TOML): the demonstration, the task's geometry and tolerances, and the
//! settings (new start, new hole ...) a run adapts to.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::peg::{HoleBlock, PegTask};
use crate::peg_demo::PegDemoSpec;
use crate::perturbation::Perturbation;

/// A peg-in-hole scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PegScenario {
    /// Seed of the demonstration and of every random choice of a run.
    pub seed: u64,
    /// The arm's URDF, relative to the scenario file.
    #[serde(default = "default_urdf")]
    pub urdf: PathBuf,
    /// How the demonstration is scripted.
    pub demo: PegDemoSpec,
    /// The hole the demonstration goes into.
    pub hole: HoleBlock,
    /// Tolerances and timing.
    #[serde(default)]
    pub task: PegTolerances,
    /// The task frame demonstration and constraints are expressed in (`--frame task`).
    #[serde(default)]
    pub frame: crate::task_frame::PegFrameSpec,
    /// Faults every run of the scenario is executed under (none by default).
    #[serde(default, skip_serializing_if = "Perturbation::is_none")]
    pub perturbation: Perturbation,
    /// What the adaptation is asked to do.
    pub settings: Vec<PegSetting>,
}

fn default_urdf() -> PathBuf {
    PathBuf::from("../assets/robots/panda7/panda7.urdf")
}

/// Tolerances and timing of the peg task.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PegTolerances {
    /// Depth below the hole's top the tip must reach (m).
    pub success_depth: f64,
    /// Depth below the hole's top the demonstration (and every adaptation's goal) ends at (m).
    pub insertion: f64,
    /// Time held at the end before scoring (s).
    pub settle: f64,
    /// Contact force that triggers the protective stop (N).
    pub force_limit: f64,
}

impl Default for PegTolerances {
    fn default() -> Self {
        Self {
            success_depth: 0.02,
            insertion: 0.03,
            settle: 0.5,
            force_limit: 100.0,
        }
    }
}

/// One setting: a new start and optionally a new hole position.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PegSetting {
    /// Short name used in tables.
    pub name: String,
    /// New start of the tip (m, world).
    pub start: [f64; 3],
    /// New hole centre on the table (m); the demonstration's hole when absent.
    #[serde(default)]
    pub hole: Option<[f64; 2]>,
}

/// The error for `field` of the scenario at `path`.
fn field_error(path: &Path, field: &str, message: impl Into<String>) -> SimError {
    SimError::Scenario {
        path: path.to_path_buf(),
        field: field.to_string(),
        message: message.into(),
    }
}

/// Reads a TOML file into `T`; a syntax or schema error names the file and line.
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    toml::from_str(&text).map_err(|e| {
        let location = e
            .span()
            .map(|span| format!(" (line {})", text[..span.start].matches('\n').count() + 1))
            .unwrap_or_default();
        field_error(path, "-", format!("{}{location}", e.message()))
    })
}

/// `file` as written in the scenario at `scenario`: relative paths are relative to its folder.
pub(crate) fn beside(scenario: &Path, file: &Path) -> PathBuf {
    if file.is_relative() {
        scenario.parent().unwrap_or(Path::new(".")).join(file)
    } else {
        file.to_path_buf()
    }
}

impl PegScenario {
    /// Reads and checks a scenario file.
    pub fn load(path: &Path) -> Result<Self> {
        let mut scenario: PegScenario = read_toml(path)?;
        scenario.urdf = beside(path, &scenario.urdf);
        scenario.validate(path)?;
        scenario.check_reach(path)?;
        Ok(scenario)
    }

    /// Checks every value; errors name the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        self.demo
            .validate("demo")
            .map_err(|e| field_error(path, "demo", e.to_string()))?;
        self.hole
            .validate("hole")
            .map_err(|m| field_error(path, "hole", m))?;
        self.perturbation
            .validate("perturbation")
            .map_err(|m| field_error(path, "perturbation", m))?;
        let t = &self.task;
        for (name, value) in [
            ("task.success_depth", t.success_depth),
            ("task.insertion", t.insertion),
            ("task.settle", t.settle),
            ("task.force_limit", t.force_limit),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(field_error(
                    path,
                    name,
                    format!("must be a positive number, got {value}"),
                ));
            }
        }
        if t.insertion < t.success_depth || t.insertion >= self.hole.depth {
            return Err(field_error(
                path,
                "task.insertion",
                format!(
                    "must lie between success_depth ({}) and the hole's depth ({})",
                    t.success_depth, self.hole.depth
                ),
            ));
        }
        if self.settings.is_empty() {
            return Err(field_error(
                path,
                "settings",
                "at least one [[settings]] entry is needed",
            ));
        }
        for (i, s) in self.settings.iter().enumerate() {
            if !s.start.iter().all(|v| v.is_finite()) {
                return Err(field_error(
                    path,
                    &format!("settings[{i}].start"),
                    "must be finite",
                ));
            }
            if s.start[2] <= self.hole.depth + 0.02 {
                return Err(field_error(
                    path,
                    &format!("settings[{i}].start"),
                    "must be at least 20 mm above the hole block's top",
                ));
            }
            if let Some(h) = s.hole
                && !h.iter().all(|v| v.is_finite())
            {
                return Err(field_error(
                    path,
                    &format!("settings[{i}].hole"),
                    "must be finite",
                ));
            }
        }
        Ok(())
    }

    /// Refuses a scenario whose demonstration or settings put the peg where the arm cannot
    /// place it (the start, the hole's top, the insertion's end) or a hole block inside the
    /// arm's base; the error names the field.
    pub fn check_reach(&self, path: &Path) -> Result<()> {
        let (world, _, home) = crate::world::panda_with_peg(&self.urdf, &Default::default())?;
        let arm = crate::reach::Workspace::of(&world, &home);
        let down = crate::peg::peg_down();
        // the block's corner is its farthest point from the centre
        let half = 0.5 * self.hole.outer_side * std::f64::consts::SQRT_2;
        let check_hole = |field: &str, hole: &HoleBlock| {
            arm.clear_of_base(hole.centre, half)
                .and_then(|()| arm.reach(hole.axis_point(0.0).coords.into(), down))
                .and_then(|()| arm.reach(hole.axis_point(self.task.insertion).coords.into(), down))
                .map_err(|m| field_error(path, field, m))
        };
        arm.reach(self.demo.start, down)
            .map_err(|m| field_error(path, "demo.start", m))?;
        check_hole("hole.centre", &self.hole)?;
        for (i, setting) in self.settings.iter().enumerate() {
            arm.reach(setting.start, down)
                .map_err(|m| field_error(path, &format!("settings[{i}].start"), m))?;
            if setting.hole.is_some() {
                check_hole(&format!("settings[{i}].hole"), &self.hole_for(setting))?;
            }
        }
        Ok(())
    }

    /// The hole of `setting`.
    pub fn hole_for(&self, setting: &PegSetting) -> HoleBlock {
        HoleBlock {
            centre: setting.hole.unwrap_or(self.hole.centre),
            ..self.hole
        }
    }

    /// The physics task of `setting`.
    pub fn task_for(&self, setting: &PegSetting) -> PegTask {
        let mut task = PegTask::new(&self.urdf, self.hole_for(setting));
        task.success_depth = self.task.success_depth;
        task.settle = self.task.settle;
        task.force_limit = self.task.force_limit;
        task.perturbation = self.perturbation;
        task
    }
}

/// A pushing scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushScenario {
    /// Seed of the demonstrations and of every random choice of a run.
    pub seed: u64,
    /// The arm's URDF, relative to the scenario file.
    #[serde(default = "default_urdf")]
    pub urdf: PathBuf,
    /// How the demonstrations are scripted.
    pub demo: crate::push_demo::PushDemoSpec,
    /// The block the demonstrations push (its `centre` is where they find it).
    pub block: crate::push::PushBlock,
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

impl PushScenario {
    /// Reads and checks a scenario file.
    pub fn load(path: &Path) -> Result<Self> {
        let mut scenario: PushScenario = read_toml(path)?;
        scenario.urdf = beside(path, &scenario.urdf);
        scenario.validate(path)?;
        scenario.check_reach(path)?;
        Ok(scenario)
    }

    /// Refuses a scenario whose demonstrations or settings put the tool where the arm cannot
    /// place it (the start, the contact on the block's face, the push's end) or a block inside
    /// the arm's base; the error names the field.
    pub fn check_reach(&self, path: &Path) -> Result<()> {
        let (world, _, home) = crate::world::panda_with_peg(&self.urdf, &Default::default())?;
        let arm = crate::reach::Workspace::of(&world, &home);
        let half = 0.5 * self.block.side * std::f64::consts::SQRT_2;
        let check = |start_field: &str,
                     block_field: &str,
                     target_field: &str,
                     start: [f64; 3],
                     centre: [f64; 2],
                     target: [f64; 2]|
         -> Result<()> {
            let block = crate::push::PushBlock {
                centre,
                ..self.block
            };
            let task = crate::push::PushTask::new(&self.urdf, block, target);
            let tool = task.tool_orientation();
            arm.reach(start, tool)
                .map_err(|m| field_error(path, start_field, m))?;
            arm.clear_of_base(centre, half)
                .map_err(|m| field_error(path, block_field, m))?;
            let (contact, end) = crate::push_demo::push_points(
                &block,
                target,
                self.demo.push_height,
                crate::push_run::TOOL_HALF_WIDTH,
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
    pub fn validate(&self, path: &Path) -> Result<()> {
        self.block
            .validate("block")
            .map_err(|m| field_error(path, "block", m))?;
        self.perturbation
            .validate("perturbation")
            .map_err(|m| field_error(path, "perturbation", m))?;
        self.demo
            .validate("demo", &self.block)
            .map_err(|e| field_error(path, "demo", e.to_string()))?;
        if !(10..=400).contains(&self.reference_points) {
            return Err(field_error(
                path,
                "reference_points",
                "must be between 10 and 400",
            ));
        }
        let t = &self.task;
        for (name, value) in [
            ("task.tolerance", t.tolerance),
            ("task.topple_degrees", t.topple_degrees),
            ("task.settle", t.settle),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(field_error(
                    path,
                    name,
                    format!("must be a positive number, got {value}"),
                ));
            }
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

    /// The physics task of `setting`.
    pub fn task_for(&self, setting: &PushSetting) -> crate::push::PushTask {
        let block = crate::push::PushBlock {
            centre: setting.block,
            ..self.block
        };
        let mut task = crate::push::PushTask::new(&self.urdf, block, setting.target);
        task.tolerance = self.task.tolerance;
        task.topple_angle = self.task.topple_degrees.to_radians();
        task.settle = self.task.settle;
        task.perturbation = self.perturbation;
        task
    }
}
