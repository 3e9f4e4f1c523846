//! [`TaskView`]: what a recording and the figures show of each task beyond what every task
//! shares — its fixed boxes and desired points, its figures of the adapted paths — and a run's
//! outcome as the recording's text view shows it.

use std::path::Path;

use harness::TaskRun;
use sim::peg::{PegOutcome, PegScenario};
use sim::push::{PushOutcome, PushScenario};

use crate::Result;
use crate::plot::{self, Curve};

/// One entity of fixed boxes: name, centres, half extents (m) and rotations (`x, y, z, w`;
/// none: axis-aligned).
pub type BoxSet = (&'static str, Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<[f64; 4]>);

/// Fixed boxes of a scene.
pub type StaticBoxes = Vec<BoxSet>;

/// Fixed arrows of a scene: entity name, origin and vector (m).
pub type StaticArrows = Vec<(&'static str, [f64; 3], [f64; 3])>;

/// What a recording shows of a setting besides the arm: boxes, named desired points, arrows.
pub type SceneMarks = (StaticBoxes, Vec<(&'static str, [f64; 3])>, StaticArrows);

/// What a recording and the figures show of a task.
pub trait TaskView: sim::Task {
    /// What a recording shows of `setting` besides the arm.
    fn marks(&self, setting: &Self::Setting) -> SceneMarks;
    /// Writes the figures of `runs` (demonstrated in the world as `demos`) into `dir`.
    fn figures(
        &self,
        dir: &Path,
        demos: &[lfd_core::Trajectory],
        runs: &[TaskRun<Self::Outcome>],
    ) -> Result<()>;
}

/// The table as a fixed box of a recording.
fn table_box() -> BoxSet {
    (
        "table",
        vec![sim::world::TABLE_CENTRE],
        vec![sim::world::TABLE_HALF_EXTENTS],
        Vec::new(),
    )
}

/// Length of the axis arrows a recording draws (m).
pub const AXIS_ARROW: f64 = 0.08;

impl TaskView for PegScenario {
    fn marks(&self, setting: &Self::Setting) -> SceneMarks {
        let hole = self.hole_for(setting);
        let walls = hole.walls();
        let halves = walls.iter().map(|(half, _)| *half).collect();
        let centres = walls
            .iter()
            .map(|(_, pose)| pose.translation.vector.into())
            .collect();
        let rotations = walls
            .iter()
            .map(|(_, pose)| {
                let q = pose.rotation;
                [q.i, q.j, q.k, q.w]
            })
            .collect();
        let goal = hole.axis_point(self.task.insertion);
        let (top, axis) = (hole.top_centre(), hole.axis() * AXIS_ARROW);
        let mut boxes = vec![table_box(), ("block", centres, halves, rotations)];
        let obstacles = self.task_for(setting).obstacles;
        if !obstacles.is_empty() {
            let poses: Vec<_> = obstacles.iter().map(|o| o.pose(hole.centre)).collect();
            boxes.push((
                "obstacles",
                poses.iter().map(|p| p.translation.vector.into()).collect(),
                obstacles.iter().map(|o| o.half_extents()).collect(),
                poses
                    .iter()
                    .map(|p| {
                        let q = p.rotation;
                        [q.i, q.j, q.k, q.w]
                    })
                    .collect(),
            ));
        }
        (
            boxes,
            vec![("start", setting.start), ("goal", [goal.x, goal.y, goal.z])],
            vec![("hole_axis", top.coords.into(), axis.into())],
        )
    }

    fn figures(
        &self,
        dir: &Path,
        demos: &[lfd_core::Trajectory],
        runs: &[TaskRun<PegOutcome>],
    ) -> Result<()> {
        for setting in &self.settings {
            let mut curves = plot::demo_curves(&demos[..demos.len().min(1)]);
            let frame = runs
                .iter()
                .find(|r| r.setting == setting.name)
                .map(|r| &r.frame);
            let axes = frame.map_or(Ok(Vec::new()), |f| plot::frame_axes(f, 0.08))?;
            for run in runs.iter().filter(|r| r.setting == setting.name) {
                curves.push(Curve {
                    label: format!(
                        "{} ({}, depth {:.0} mm)",
                        run.metric.name(),
                        run.outcome.class.name(),
                        run.outcome.insertion_depth * 1e3
                    ),
                    trajectory: &run.adapted,
                    color: plot::metric_color(run.metric),
                    width: 2,
                });
            }
            curves.extend(plot::frame_curves(&axes, "task frame"));
            let goal = self.hole_for(setting).axis_point(self.task.insertion);
            let (start, goal) = (setting.start, [goal.x, goal.y, goal.z]);
            for (view, axes) in [("side", [0, 2]), ("top", [0, 1])] {
                let [a, b] = axes;
                plot::plane(
                    &dir.join(format!("peg-{}-{view}.png", setting.name)),
                    &format!(
                        "peg {}: {view} view (x-{}, m)",
                        setting.name,
                        ["x", "y", "z"][b]
                    ),
                    &curves,
                    &[(start[a], start[b]), (goal[a], goal[b])],
                    axes,
                )?;
            }
        }
        Ok(())
    }
}

impl TaskView for PushScenario {
    fn marks(&self, setting: &Self::Setting) -> SceneMarks {
        let h = self.demo.push_height;
        (
            vec![table_box()],
            vec![
                ("start", setting.start),
                ("block", [setting.block[0], setting.block[1], h]),
                ("target", [setting.target[0], setting.target[1], h]),
            ],
            Vec::new(),
        )
    }

    fn figures(
        &self,
        dir: &Path,
        demos: &[lfd_core::Trajectory],
        runs: &[TaskRun<PushOutcome>],
    ) -> Result<()> {
        for setting in &self.settings {
            let mut curves = plot::demo_curves(demos);
            let mut axes = Vec::new();
            for run in runs.iter().filter(|r| r.setting == setting.name) {
                let via = run.constraint_errors.via.first().copied();
                curves.push(Curve {
                    label: format!(
                        "{} ({}, via {:.1} mm)",
                        run.metric.name(),
                        run.outcome.class.name(),
                        via.unwrap_or(f64::NAN) * 1e3
                    ),
                    trajectory: &run.adapted,
                    color: plot::metric_color(run.metric),
                    width: 2,
                });
                if axes.is_empty() {
                    axes = plot::frame_axes(&run.frame, 0.08)?;
                }
            }
            curves.extend(plot::frame_curves(&axes, "task frame"));
            let task = self.task_for(setting);
            let block = block_outline(setting.block, 0.5 * task.block.side, task.block_yaw())?;
            curves.push(Curve {
                label: "block".into(),
                trajectory: &block,
                color: plot::DESIRED,
                width: 1,
            });
            let points = [
                (setting.start[0], setting.start[1]),
                (setting.block[0], setting.block[1]),
                (setting.target[0], setting.target[1]),
            ];
            plot::plane(
                &dir.join(format!("push-{}-top.png", setting.name)),
                &format!("push {}: top view (x-y, m)", setting.name),
                &curves,
                &points,
                [0, 1],
            )?;
        }
        Ok(())
    }
}

/// The pushed block's outline on the table (a closed square turned by `yaw`).
fn block_outline(centre: [f64; 2], half: f64, yaw: f64) -> Result<lfd_core::Trajectory> {
    let (s, c) = yaw.sin_cos();
    let corners = [
        (1.0, 1.0),
        (-1.0, 1.0),
        (-1.0, -1.0),
        (1.0, -1.0),
        (1.0, 1.0),
    ];
    let positions = nalgebra::DMatrix::from_fn(3, corners.len(), |r, k| {
        let (u, v) = (corners[k].0 * half, corners[k].1 * half);
        [centre[0] + c * u - s * v, centre[1] + s * u + c * v, 0.0][r]
    });
    let times = (0..corners.len()).map(|k| k as f64).collect();
    Ok(lfd_core::Trajectory::from_positions(times, positions)?)
}

/// A run's outcome as the recording's text view shows it (markdown).
pub fn outcome_text<O: sim::TaskOutcome>(name: &str, run: &TaskRun<O>) -> String {
    let theta = run
        .tuning
        .as_ref()
        .map(|t| {
            format!(
                "k_h = {:.4}, lambda = {:.4e}",
                t.best_theta.k_h, t.best_theta.lambda
            )
        })
        .unwrap_or_else(|| "none (shape-preserving map)".into());
    let learned = run
        .learned_cost
        .map_or_else(|| "–".to_string(), |c| format!("{c:.4}"));
    format!(
        "# {name}\n\n**{}** ({})\n\n| | |\n|---|---|\n| task error | {:.2} mm |\n| tuned Theta | {theta} |\n| learned cost | {learned} |\n| baseline cost | {:.4e} |\n| optimizer | {} |\n",
        run.outcome.class_name(),
        if run.outcome.success() {
            "success"
        } else {
            "failure"
        },
        run.outcome.task_error() * 1e3,
        run.baseline_cost,
        run.optimizer,
    )
}
