//! What `sim push` shows: the block and its target in a recording, a top view with the block's
//! outline, the block's distance from its target, its tilt and the contact.

use std::path::{Path, PathBuf};

use anyhow::Result;
use harness::TaskRun;
use sim::controller::PhaseTracking;
use sim::push::{PushOutcome, PushScenario};

use super::shown::{SceneMarks, Shown, table_box};
use viz::plot::{self, Curve};

impl Shown for PushScenario {
    fn load(path: &Path, package_paths: &[PathBuf]) -> Result<Self> {
        Ok(PushScenario::load_with_packages(path, package_paths)?)
    }

    fn seed_mut(&mut self) -> &mut u64 {
        &mut self.seed
    }

    fn settings_mut(&mut self) -> &mut Vec<Self::Setting> {
        &mut self.settings
    }

    fn marks(&self, setting: &Self::Setting) -> SceneMarks {
        let h = self.demo.push_height;
        (
            vec![table_box()],
            vec![
                ("start", setting.start),
                ("block", [setting.block[0], setting.block[1], h]),
                ("target", [setting.target[0], setting.target[1], h]),
            ],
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
                curves.push(Curve {
                    label: format!(
                        "{} ({}, via {:.1} mm)",
                        run.metric.name(),
                        run.outcome.class.name(),
                        run.constraint_errors
                            .via
                            .first()
                            .copied()
                            .unwrap_or(f64::NAN)
                            * 1e3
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

    fn outcome_json(run: &TaskRun<PushOutcome>) -> serde_json::Value {
        let o = &run.outcome;
        serde_json::json!({
            "target_error": o.target_error,
            "tilt": o.tilt,
            "contact_steps": o.contact_steps,
            "tracking_rms": o.tracking_rms,
            "tracking_phases": o.tracking_phases,
            "slowdown": o.slowdown,
            "constraint_errors": run.constraint_errors,
            "abort": o.abort,
        })
    }

    fn print_table(runs: &[TaskRun<PushOutcome>]) -> Result<()> {
        outln!(
            "{:<14} {:<8} {:<8} {:<13} {:>10} {:>8} {:>9} {:>8} {:>8} {:>9} {:>9} {:>9} {:>10} {:>7}",
            "setting",
            "metric",
            "success",
            "class",
            "target mm",
            "tilt °",
            "contacts",
            "via mm",
            "end mm",
            "track mm",
            "push mm",
            "learned",
            "mle",
            "wall s"
        )?;
        for r in runs {
            let o = &r.outcome;
            let e = &r.constraint_errors;
            outln!(
                "{:<14} {:<8} {:<8} {:<13} {:>10.1} {:>8.1} {:>9} {:>8.1} {:>8.1} {:>9.3} {:>9.3} {:>9.2} {:>10.3e} {:>7.2}",
                r.setting,
                r.metric.name(),
                if o.success { "yes" } else { "no" },
                o.class.name(),
                o.target_error * 1e3,
                o.tilt.to_degrees(),
                o.contact_steps,
                e.via.first().copied().unwrap_or(f64::NAN) * 1e3,
                e.end.unwrap_or(f64::NAN) * 1e3,
                o.tracking_rms * 1e3,
                PhaseTracking::rms_of(&o.tracking_phases, "push").unwrap_or(f64::NAN) * 1e3,
                r.learned_cost.unwrap_or(f64::NAN),
                r.baseline_cost,
                r.tuning_seconds + r.physics_seconds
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
