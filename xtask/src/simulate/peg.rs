//! What `sim peg` shows: the hole block and goal in a recording, side and top views, the
//! insertion's depth, lateral error and contact force.

use std::path::{Path, PathBuf};

use anyhow::Result;
use harness::TaskRun;
use sim::controller::PhaseTracking;
use sim::peg::{PegOutcome, PegScenario};

use super::shown::{SceneMarks, Shown, table_box};
use viz::plot::{self, Curve};

impl Shown for PegScenario {
    fn load(path: &Path, package_paths: &[PathBuf]) -> Result<Self> {
        Ok(PegScenario::load_with_packages(path, package_paths)?)
    }

    fn seed_mut(&mut self) -> &mut u64 {
        &mut self.seed
    }

    fn settings_mut(&mut self) -> &mut Vec<Self::Setting> {
        &mut self.settings
    }

    fn marks(&self, setting: &Self::Setting) -> SceneMarks {
        let hole = self.hole_for(setting);
        let (wall_halves, wall_centres): (Vec<[f64; 3]>, Vec<[f64; 3]>) = hole
            .walls()
            .iter()
            .map(|(half, centre)| (*half, [centre.x, centre.y, centre.z]))
            .unzip();
        let goal = hole.axis_point(self.task.insertion);
        (
            vec![table_box(), ("block", wall_centres, wall_halves)],
            vec![("start", setting.start), ("goal", [goal.x, goal.y, goal.z])],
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
            let hole = self.hole_for(setting);
            let goal = hole.axis_point(self.task.insertion);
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

    fn outcome_json(run: &TaskRun<PegOutcome>) -> serde_json::Value {
        let o = &run.outcome;
        serde_json::json!({
            "insertion_depth": o.insertion_depth,
            "lateral_error": o.lateral_error,
            "max_contact_force": o.max_contact_force,
            "protective_stop": o.protective_stop,
            "tracking_rms": o.tracking_rms,
            "tracking_phases": o.tracking_phases,
            "slowdown": o.slowdown,
            "abort": o.abort,
        })
    }

    fn print_table(runs: &[TaskRun<PegOutcome>]) -> Result<()> {
        outln!(
            "{:<20} {:<8} {:<8} {:<12} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>7}",
            "setting",
            "metric",
            "success",
            "class",
            "depth mm",
            "lat. mm",
            "force N",
            "track mm",
            "desc. mm",
            "learned",
            "mse",
            "wall s"
        )?;
        for run in runs {
            let o = &run.outcome;
            outln!(
                "{:<20} {:<8} {:<8} {:<12} {:>9.1} {:>9.2} {:>9.0} {:>9.3} {:>9.3} {:>9.2} {:>10.2e} {:>7.2}",
                run.setting,
                run.metric.name(),
                if o.success { "yes" } else { "no" },
                o.class.name(),
                o.insertion_depth * 1e3,
                o.lateral_error * 1e3,
                o.max_contact_force,
                o.tracking_rms * 1e3,
                PhaseTracking::rms_of(&o.tracking_phases, "descent").unwrap_or(f64::NAN) * 1e3,
                run.learned_cost.unwrap_or(f64::NAN),
                run.baseline_cost,
                run.tuning_seconds + run.physics_seconds
            )?;
        }
        Ok(())
    }
}
