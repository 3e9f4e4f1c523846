//! The peg-in-hole scenario file: the demonstration, the hole, tolerances and the settings.

use std::path::Path;

use nalgebra::{Isometry3, Translation3, Vector3};

use serde::{Deserialize, Serialize};

use super::demo::PegDemoSpec;
use super::scene::{HoleBlock, PegTask};
use crate::error::Result;
use crate::fields::first_not_positive;
use crate::obstacle::{LimitSpec, Obstacle, Pocket};
use crate::perturbation::Perturbation;
use crate::robot::{Rig, RobotSpec, ToolSpec};
use crate::scenario::{ScenarioFile, arm_error, field_error, scenario_fields, table_error};

/// A peg-in-hole scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PegScenario {
    /// Seed of the demonstration and of every random choice of a run.
    pub seed: u64,
    /// The arm (`[robot]`); the repository's panda7, which carries the peg, when absent.
    #[serde(default)]
    pub robot: RobotSpec,
    /// The bar attached to the end effector (`[tool]`); absent: the URDF carries the tool.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool: Option<ToolSpec>,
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
    /// Walls around the hole's mouth (`[pocket]`); its limits follow from the geometry.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pocket: Option<Pocket>,
    /// Fixed boxes the arm must not touch (`[[obstacles]]`), placed relative to each
    /// setting's hole.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<Obstacle>,
    /// Limits every setting's adaptation keeps (`[[limits]]`, in the hole's coordinates).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub limits: Vec<LimitSpec>,
    /// What the adaptation is asked to do.
    pub settings: Vec<PegSetting>,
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
    /// Largest angle between the tool's and the hole's axis at the end for a success (degrees).
    #[serde(default = "default_axis_tolerance")]
    pub axis_tolerance: f64,
    /// Whether the primitive keeps the scene's limits (the pocket's and `[[limits]]`; default
    /// true). `false` runs it unconstrained among the same obstacles, for comparison.
    #[serde(default = "enforced", skip_serializing_if = "is_enforced")]
    pub enforce_limits: bool,
}

fn enforced() -> bool {
    true
}

fn is_enforced(v: &bool) -> bool {
    *v
}

fn default_axis_tolerance() -> f64 {
    super::scene::AXIS_TOLERANCE
}

impl Default for PegTolerances {
    fn default() -> Self {
        Self {
            success_depth: 0.02,
            insertion: 0.03,
            settle: 0.5,
            force_limit: 100.0,
            axis_tolerance: super::scene::AXIS_TOLERANCE,
            enforce_limits: true,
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
    /// The hole's tilt (degrees); the demonstration's hole's when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt: Option<f64>,
    /// The direction the hole's axis leans toward (degrees); the demonstration's when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt_heading: Option<f64>,
    /// Limits of this setting only, besides the scenario's (in its hole's coordinates).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub limits: Vec<LimitSpec>,
    /// Obstacles of this setting only, besides the scenario's (placed relative to its hole).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<Obstacle>,
}

impl ScenarioFile for PegScenario {
    scenario_fields!();

    /// Checks every value; errors name the field.
    fn validate(&self, path: &Path) -> Result<()> {
        self.demo
            .validate("demo")
            .map_err(|e| table_error(path, "demo", e))?;
        self.hole
            .validate("hole")
            .map_err(|m| table_error(path, "hole", m))?;
        self.perturbation
            .validate("perturbation")
            .map_err(|m| table_error(path, "perturbation", m))?;
        if let Some(tool) = &self.tool {
            tool.validate().map_err(|e| arm_error(path, e))?;
            let hole_side = 2.0 * self.hole.hole_half_side();
            if tool.width >= hole_side {
                return Err(field_error(
                    path,
                    "tool.width",
                    format!(
                        "the tool ({} m) is as wide as the hole ({hole_side} m) or wider: it \
                         cannot go in (hole.peg_side is the peg this hole is made for)",
                        tool.width
                    ),
                ));
            }
        }
        let t = &self.task;
        if let Some((name, what)) = first_not_positive(&[
            ("task.success_depth", t.success_depth),
            ("task.insertion", t.insertion),
            ("task.settle", t.settle),
            ("task.force_limit", t.force_limit),
            ("task.axis_tolerance", t.axis_tolerance),
        ]) {
            return Err(field_error(path, name, what));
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
        if let Some(pocket) = &self.pocket {
            pocket
                .validate("pocket", self.hole.peg_side)
                .map_err(|m| table_error(path, "pocket", m))?;
            if self.adapts_poses() {
                return Err(field_error(
                    path,
                    "pocket",
                    "a pocket stands on an upright hole only; remove the tilt or the pocket",
                ));
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            o.validate(&format!("obstacles[{i}]"))
                .map_err(|m| table_error(path, &format!("obstacles[{i}]"), m))?;
        }
        let mouth = self.hole.top_centre();
        for (i, l) in self.limits.iter().enumerate() {
            l.to_world([mouth.x, mouth.y, mouth.z])
                .map_err(|m| table_error(path, &format!("limits[{i}]"), m))?;
        }
        if (!self.limits.is_empty() || self.settings.iter().any(|s| !s.limits.is_empty()))
            && self.adapts_poses()
        {
            return Err(field_error(
                path,
                "limits",
                "limits on a tilted hole's pose skill are not supported yet",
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
            self.hole_for(s)
                .validate(&format!("settings[{i}]"))
                .map_err(|m| table_error(path, &format!("settings[{i}]"), m))?;
            for (j, o) in s.obstacles.iter().enumerate() {
                o.validate(&format!("settings[{i}].obstacles[{j}]"))
                    .map_err(|m| table_error(path, &format!("settings[{i}].obstacles[{j}]"), m))?;
            }
            for (j, l) in s.limits.iter().enumerate() {
                l.to_world([mouth.x, mouth.y, mouth.z])
                    .map_err(|m| table_error(path, &format!("settings[{i}].limits[{j}]"), m))?;
            }
        }
        Ok(())
    }

    /// Refuses a scenario whose demonstration or settings put the peg where the arm cannot
    /// place it (the start, the hole's top, the insertion's end) or a hole block inside the
    /// arm's base; the error names the field.
    fn check_reach(&self, path: &Path) -> Result<()> {
        let rig = Rig::new(&self.robot, self.tool.as_ref(), &Default::default())
            .map_err(|e| arm_error(path, e))?;
        let arm = crate::reach::Workspace::of(&rig.world, &rig.home);
        let down = crate::tool::peg_down();
        // the block's corner is its farthest point from the centre
        let half = 0.5 * self.hole.outer_side * std::f64::consts::SQRT_2;
        let check_hole = |field: &str, hole: &HoleBlock| {
            let along = hole.insertion_orientation();
            arm.clear_of_base(hole.centre, half)
                .and_then(|()| arm.reach(hole.axis_point(0.0).coords.into(), along))
                .and_then(|()| arm.reach(hole.axis_point(self.task.insertion).coords.into(), along))
                .map_err(|m| field_error(path, field, m))
        };
        arm.reach(self.demo.start, down)
            .map_err(|m| field_error(path, "demo.start", m))?;
        check_hole("hole.centre", &self.hole)?;
        for (i, setting) in self.settings.iter().enumerate() {
            arm.reach(setting.start, down)
                .map_err(|m| field_error(path, &format!("settings[{i}].start"), m))?;
            if setting.hole.is_some() || setting.tilt.is_some() || setting.tilt_heading.is_some() {
                check_hole(&format!("settings[{i}].hole"), &self.hole_for(setting))?;
            }
        }
        Ok(())
    }

    /// Where the tool must go, pointing down: the demonstration's start first, then the hole's
    /// top and insertion end, then each setting's start and hole.
    fn reach_targets(&self) -> Vec<Isometry3<f64>> {
        let down = crate::tool::peg_down();
        let at =
            |p: nalgebra::Point3<f64>, q| Isometry3::from_parts(Translation3::from(p.coords), q);
        let point = |v: [f64; 3]| nalgebra::Point3::from(Vector3::from(v));
        let mut targets = vec![at(point(self.demo.start), down)];
        for hole in std::iter::once(self.hole).chain(self.settings.iter().map(|s| self.hole_for(s)))
        {
            let along = hole.insertion_orientation();
            targets.push(at(hole.axis_point(0.0), along));
            targets.push(at(hole.axis_point(self.task.insertion), along));
        }
        targets.extend(self.settings.iter().map(|s| at(point(s.start), down)));
        targets
    }
}

impl PegScenario {
    /// The hole of `setting`.
    pub fn hole_for(&self, setting: &PegSetting) -> HoleBlock {
        HoleBlock {
            centre: setting.hole.unwrap_or(self.hole.centre),
            tilt: setting.tilt.unwrap_or(self.hole.tilt),
            tilt_heading: setting.tilt_heading.unwrap_or(self.hole.tilt_heading),
            ..self.hole
        }
    }

    /// Whether the scenario turns the tool: its hole or a setting's is tilted. Such a scenario
    /// adapts poses (position and orientation) with the pose DMP; an upright one positions,
    /// the tool held pointing down.
    pub fn adapts_poses(&self) -> bool {
        self.hole.is_tilted() || self.settings.iter().any(|s| self.hole_for(s).is_tilted())
    }

    /// The physics task of `setting`.
    pub fn task_for(&self, setting: &PegSetting) -> PegTask {
        let mut task = PegTask::new(&self.robot.urdf, self.hole_for(setting));
        task.robot = self.robot.clone();
        task.tool = self.tool;
        task.success_depth = self.task.success_depth;
        task.settle = self.task.settle;
        task.force_limit = self.task.force_limit;
        task.axis_tolerance = self.task.axis_tolerance;
        task.perturbation = self.perturbation;
        let hole = self.hole_for(setting);
        task.obstacles = self
            .pocket
            .iter()
            .flat_map(|p| p.walls(hole.top()))
            .chain(self.obstacles.iter().cloned())
            .chain(setting.obstacles.iter().cloned())
            .collect();
        task
    }

    /// The limits `setting`'s adaptation keeps (world coordinates): the pocket's, derived from
    /// its geometry and the demonstration's timing, then the scenario's and the setting's own.
    pub fn limits_for(
        &self,
        setting: &PegSetting,
        demos: &[lfd_core::Trajectory],
    ) -> Result<lfd_core::Limits> {
        let mut all = lfd_core::Limits::none();
        if !self.task.enforce_limits {
            return Ok(all);
        }
        let mouth = self.hole_for(setting).top_centre();
        let mouth = [mouth.x, mouth.y, mouth.z];
        if let (Some(pocket), Some(demo)) = (&self.pocket, demos.first()) {
            all = all.and(pocket.limits(mouth, self.hole.peg_side, demo, self.hole.top()));
        }
        for spec in self.limits.iter().chain(&setting.limits) {
            let limits = spec.to_world(mouth).map_err(|m| {
                crate::SimError::Invalid(format!("limits of {}: {m}", setting.name))
            })?;
            all = all.and(limits);
        }
        Ok(all)
    }
}
