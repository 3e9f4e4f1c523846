//! `cargo xtask sim peg`: tune the peg demonstration's DMP for each setting of a scenario with
//! the learned metric and with MSE, execute each result in physics, print a table or JSON.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use harness::ceiling::{SettingCeiling, ceilings};
use harness::tuning::{Plan, reference_plans};
use harness::{Optimiser, TaskDemos, TaskRun, run_setting};
use indicatif::{ProgressBar, ProgressStyle};
use sim::peg::{PegOutcome, PegScenario};
use sim::task_frame::FrameChoice;
use tuner::MetricKind;

use crate::args::{MetricArg, OptimizerArg};
use crate::plot::{self, Curve};

/// `cargo xtask sim …`
#[derive(Args)]
pub struct SimArgs {
    #[command(subcommand)]
    task: SimTask,
}

#[derive(Subcommand)]
enum SimTask {
    /// Peg-in-hole with a DMP (experiment E5).
    Peg(PegArgs),
    /// Pushing a block with KMP from five demonstrations (experiment E6).
    Push(PushArgs),
}

/// `cargo xtask sim push` flags.
#[derive(Args)]
pub struct PushArgs {
    /// Scenario file.
    #[arg(long, default_value = "scenarios/push.toml")]
    scenario: PathBuf,
    /// Metric(s) to tune with: the learned metric and the task's classic one (MSE for the
    /// peg's DMP, MLE for pushing's KMP) by default.
    #[arg(long, value_enum)]
    metric: Vec<MetricArg>,
    #[command(flatten)]
    run: RunFlags,
}

/// Flags every `sim` task takes.
#[derive(Args)]
pub struct RunFlags {
    /// A folder searched for the URDF's `package://NAME/…` meshes (holding `NAME`, or `NAME`
    /// itself), after the scenario's `package_paths`; repeatable.
    #[arg(long = "package-path", value_name = "DIR")]
    package_paths: Vec<PathBuf>,
    /// Optimiser.
    #[arg(long, value_enum, default_value = "bo")]
    optimizer: OptimizerArg,
    /// Evaluations (BO) or updates (GD).
    #[arg(long)]
    iters: Option<usize>,
    /// Seed of the demonstrations and BO (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Encoder weights (default: assets/models/letters.safetensors, scored over the three
    /// coordinate planes).
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Write a Rerun recording of every run to this .rrd file.
    #[arg(long)]
    rerun: Option<PathBuf>,
    /// Write figures of demonstrations and adapted paths into this directory.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Coordinates the primitive fits and adapts in: the task's frame (the scenario's
    /// `[frame]`) or the world.
    #[arg(long, value_enum, default_value = "task")]
    frame: FrameArg,
}

impl RunFlags {
    /// Fails before any tuning when `--rerun` or `--plot` cannot be written.
    fn check_outputs(&self) -> Result<()> {
        if let Some(rrd) = &self.rerun {
            lfd_core::io::check_output(rrd)
                .with_context(|| format!("--rerun {}: cannot be written", rrd.display()))?;
        }
        if let Some(dir) = &self.plot {
            lfd_core::io::check_output_dir(dir)
                .with_context(|| format!("--plot {}: cannot be written", dir.display()))?;
        }
        Ok(())
    }
}

/// `--frame` flag.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum FrameArg {
    /// The task frame: at the hole (peg) or the block, x toward the target (push).
    Task,
    /// World coordinates.
    World,
}

impl FrameArg {
    /// The library's choice.
    pub(crate) fn choice(self) -> FrameChoice {
        match self {
            FrameArg::Task => FrameChoice::Task,
            FrameArg::World => FrameChoice::World,
        }
    }
}

/// `cargo xtask sim peg` flags.
#[derive(Args)]
pub struct PegArgs {
    /// Scenario file.
    #[arg(long, default_value = "scenarios/peg.toml")]
    scenario: PathBuf,
    /// Metric(s) to tune with: the learned metric and the task's classic one (MSE for the
    /// peg's DMP, MLE for pushing's KMP) by default.
    #[arg(long, value_enum)]
    metric: Vec<MetricArg>,
    #[command(flatten)]
    run: RunFlags,
}

/// Runs `cargo xtask sim …`.
pub fn run(args: &SimArgs) -> Result<()> {
    match &args.task {
        SimTask::Peg(a) => peg(a),
        SimTask::Push(a) => push(a),
    }
}

pub(crate) fn resolve(path: &std::path::Path) -> PathBuf {
    if path.is_relative() && !path.exists() {
        crate::models::workspace_root().join(path)
    } else {
        path.to_path_buf()
    }
}

/// A progress bar over `len` runs on a terminal, hidden otherwise or with `--json`.
pub(crate) fn progress(len: usize, json: bool) -> ProgressBar {
    if !std::io::stderr().is_terminal() || json {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} {msg} [{elapsed}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// The table as a fixed box of a recording.
fn table_box() -> (&'static str, Vec<[f64; 3]>, Vec<[f64; 3]>) {
    (
        "table",
        vec![sim::world::TABLE_CENTRE],
        vec![sim::world::TABLE_HALF_EXTENTS],
    )
}

/// One setting's ceiling as the `--json` report gives it.
fn ceiling_json(c: &SettingCeiling) -> serde_json::Value {
    serde_json::json!({
        "setting": c.setting,
        "attainable": c.attainable(),
        "shape_map": { "success": c.shape_map.0, "class": c.shape_map.1 },
        "grid_successes": c.grid_successes,
        "grid_size": c.grid_size,
    })
}

/// What a recording shows of a setting besides the arm: boxes, and named desired points.
type SceneMarks = (crate::record::StaticBoxes, Vec<(&'static str, [f64; 3])>);

/// Tunes every setting of `task` with each of `metrics` and executes the result, recording each
/// run (named `setting/metric`) with the boxes and points `marks` gives for its setting.
#[allow(clippy::too_many_arguments)]
fn tuned_runs<T: sim::Task>(
    task: &T,
    demos: &TaskDemos,
    metrics: &[MetricKind],
    optimiser: Optimiser,
    encoder: &siamese::Encoder,
    recorder: &mut crate::record::Recorder,
    bar: &ProgressBar,
    marks: impl Fn(&T::Setting) -> SceneMarks,
) -> Result<Vec<TaskRun<T::Outcome>>> {
    let mut runs = Vec::new();
    for setting in task.settings() {
        let name = T::setting_name(setting);
        for &kind in metrics {
            bar.set_message(format!("{name} / {}", kind.name()));
            let run_name = format!("{name}/{}", kind.name());
            let (boxes, points) = marks(setting);
            recorder.begin_run(&run_name, &boxes, &points)?;
            let run = run_setting(
                task,
                demos,
                setting,
                kind,
                &Plan::Adapt(optimiser),
                Some(encoder),
                |frame| recorder.frame(&run_name, frame),
            )
            .with_context(|| format!("setting `{name}` with {}", kind.name()))?;
            recorder.end_run(
                &run_name,
                Some(&run.adapted),
                run.tuning.as_ref(),
                Some(&run.frame),
                &outcome_text(&run_name, &run),
            )?;
            runs.push(run);
            bar.inc(1);
        }
    }
    Ok(runs)
}

/// A run's outcome as the recording's text view shows it (markdown).
fn outcome_text<O: sim::TaskOutcome>(name: &str, run: &TaskRun<O>) -> String {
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
        "# {name}\n\n**{}** ({})\n\n| | |\n|---|---|\n| task error | {:.2} mm |\n| tuned Theta | {theta} |\n| learned cost | {learned} |\n| baseline cost | {:.4e} |\n| optimiser | {} |\n",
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

/// The metrics `sim` tunes `task` with: those asked for, or the learned metric and the task's
/// baseline; a metric the task cannot be compared with is refused before any run.
fn task_metrics<T: sim::Task>(task: &T, asked: &[MetricArg]) -> Result<Vec<MetricKind>> {
    let metrics: Vec<MetricKind> = if asked.is_empty() {
        vec![MetricKind::Learned, harness::baseline(task.primitive())]
    } else {
        asked.iter().map(|&m| m.into()).collect()
    };
    for &metric in &metrics {
        harness::run::check_metric::<T>(task.primitive(), metric)
            .with_context(|| format!("--metric {}", metric.name()))?;
    }
    Ok(metrics)
}

/// How many of the settings are attainable.
fn attainable_json(ceilings: &[SettingCeiling]) -> serde_json::Value {
    let attainable = ceilings.iter().filter(|c| c.attainable()).count();
    serde_json::json!({
        "settings": ceilings.len(),
        "attainable": attainable,
        "rate": attainable as f64 / ceilings.len().max(1) as f64,
    })
}

/// Per metric: successes over all settings and over the attainable ones.
fn rates_json<'a>(
    ceilings: &[SettingCeiling],
    runs: impl Iterator<Item = (&'a str, &'a str, bool)> + Clone,
) -> serde_json::Value {
    let attainable: Vec<&str> = ceilings
        .iter()
        .filter(|c| c.attainable())
        .map(|c| c.setting.as_str())
        .collect();
    let mut metrics: Vec<&str> = runs.clone().map(|r| r.1).collect();
    metrics.dedup();
    let mut out = serde_json::Map::new();
    for metric in metrics {
        let mine: Vec<_> = runs.clone().filter(|r| r.1 == metric).collect();
        let over_attainable: Vec<_> = mine.iter().filter(|r| attainable.contains(&r.0)).collect();
        out.insert(
            metric.to_string(),
            serde_json::json!({
                "successes": mine.iter().filter(|r| r.2).count(),
                "runs": mine.len(),
                "attainable_successes": over_attainable.iter().filter(|r| r.2).count(),
                "attainable_runs": over_attainable.len(),
            }),
        );
    }
    serde_json::Value::Object(out)
}

/// Prints the ceiling and the rates beside it.
fn print_ceiling<'a>(
    ceilings: &[SettingCeiling],
    runs: impl Iterator<Item = (&'a str, &'a str, bool)> + Clone,
) -> Result<()> {
    for c in ceilings {
        outln!(
            "reference  {:<20} shape map {:<13} grid {:>2}/{} succeed -> {}",
            c.setting,
            c.shape_map.1,
            c.grid_successes,
            c.grid_size,
            if c.attainable() {
                "attainable"
            } else {
                "not attainable"
            }
        )?;
    }
    let attainable = ceilings.iter().filter(|c| c.attainable()).count();
    outln!("attainable {attainable}/{} settings", ceilings.len())?;
    if let serde_json::Value::Object(rates) = rates_json(ceilings, runs) {
        for (metric, r) in rates {
            outln!(
                "{metric:<20} {}/{} over all settings, {}/{} over the attainable ones",
                r["successes"],
                r["runs"],
                r["attainable_successes"],
                r["attainable_runs"]
            )?;
        }
    }
    Ok(())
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

fn push(args: &PushArgs) -> Result<()> {
    use sim::push::PushScenario;
    let started = Instant::now();
    args.run.check_outputs()?;
    let path = resolve(&args.scenario);
    let mut scenario = PushScenario::load_with_packages(&path, &args.run.package_paths)?;
    if let Some(seed) = args.run.seed {
        scenario.seed = seed;
    }
    let metrics = task_metrics(&scenario, &args.metric)?;
    let optimiser = args.run.optimizer.optimiser(args.run.iters, scenario.seed);
    let (encoder, _) = crate::models::load_encoder(args.run.weights.as_deref(), 3)?;
    let reference = TaskDemos::new(&scenario, args.run.frame.choice())?;
    let demos = &reference.world;
    let mut recorder = crate::record::Recorder::new(args.run.rerun.as_deref())?;
    recorder.static_scene(demos)?;
    let bar = progress(
        scenario.settings.len() * (metrics.len() + reference_plans().len()),
        args.run.json,
    );
    let h = scenario.demo.push_height;
    let runs = tuned_runs(
        &scenario,
        &reference,
        &metrics,
        optimiser,
        &encoder,
        &mut recorder,
        &bar,
        |setting| {
            (
                vec![table_box()],
                vec![
                    ("start", setting.start),
                    ("block", [setting.block[0], setting.block[1], h]),
                    ("target", [setting.target[0], setting.target[1], h]),
                ],
            )
        },
    )?;
    bar.set_message("references");
    let ceilings = ceilings(&scenario, &reference, &encoder, &|| bar.inc(1))?;
    bar.finish_and_clear();
    recorder.finish()?;
    if let Some(dir) = &args.run.plot {
        for setting in &scenario.settings {
            let mut curves = plot::demo_curves(demos);
            let mut axes = Vec::new();
            for run in runs.iter().filter(|r| r.setting == setting.name) {
                let adapted = &run.adapted;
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
                    trajectory: adapted,
                    color: if run.metric == MetricKind::Learned {
                        plot::ADAPTED
                    } else {
                        plot::BASELINE
                    },
                    width: 2,
                });
                if axes.is_empty() {
                    axes = plot::frame_axes(&run.frame, 0.08)?;
                }
            }
            curves.extend(plot::frame_curves(&axes, "task frame"));
            let task = scenario.task_for(setting);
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
    }
    let summary = || {
        runs.iter()
            .map(|r| (r.setting.as_str(), r.metric.name(), r.outcome.success))
    };
    if args.run.json {
        let value = serde_json::json!({
            "scenario": path.display().to_string(),
            "seed": scenario.seed,
            "optimizer": optimiser.name(),
            "frame": args.run.frame.choice().name(),
            "runs": runs.iter().map(|r| serde_json::json!({
                "setting": r.setting,
                "metric": r.metric.name(),
                "optimizer": r.optimizer,
                "theta": r.tuning.as_ref().map(|t| t.best_theta),
                "success": r.outcome.success,
                "class": r.outcome.class.name(),
                "failure_class": if r.outcome.success { None } else { Some(r.outcome.class.name()) },
                "target_error": r.outcome.target_error,
                "tilt": r.outcome.tilt,
                "contact_steps": r.outcome.contact_steps,
                "tracking_rms": r.outcome.tracking_rms,
                "constraint_errors": r.constraint_errors,
                "costs": { "learned": r.learned_cost, "mle": r.baseline_cost },
                "abort": r.outcome.abort,
                "wall_seconds": r.tuning_seconds + r.physics_seconds,
            })).collect::<Vec<_>>(),
            "references": ceilings.iter().map(ceiling_json).collect::<Vec<_>>(),
            "attainable": attainable_json(&ceilings),
            "rates": rates_json(&ceilings, summary()),
            "wall_seconds": started.elapsed().as_secs_f64(),
        });
        outln!("{}", serde_json::to_string_pretty(&value)?)?;
    } else {
        outln!(
            "{:<14} {:<8} {:<8} {:<13} {:>10} {:>8} {:>9} {:>8} {:>8} {:>9} {:>10} {:>7}",
            "setting",
            "metric",
            "success",
            "class",
            "target mm",
            "tilt °",
            "contacts",
            "via mm",
            "end mm",
            "learned",
            "mle",
            "wall s"
        )?;
        for r in &runs {
            let o = &r.outcome;
            let e = &r.constraint_errors;
            outln!(
                "{:<14} {:<8} {:<8} {:<13} {:>10.1} {:>8.1} {:>9} {:>8.1} {:>8.1} {:>9.2} {:>10.3e} {:>7.2}",
                r.setting,
                r.metric.name(),
                if o.success { "yes" } else { "no" },
                o.class.name(),
                o.target_error * 1e3,
                o.tilt.to_degrees(),
                o.contact_steps,
                e.via.first().copied().unwrap_or(f64::NAN) * 1e3,
                e.end.unwrap_or(f64::NAN) * 1e3,
                r.learned_cost.unwrap_or(f64::NAN),
                r.baseline_cost,
                r.tuning_seconds + r.physics_seconds
            )?;
        }
        print_ceiling(&ceilings, summary())?;
        outln!(
            "scenario {} · seed {} · optimizer {} · frame {} · {:.1} s",
            path.display(),
            scenario.seed,
            optimiser.name(),
            args.run.frame.choice().name(),
            started.elapsed().as_secs_f64()
        )?;
    }
    Ok(())
}

fn peg(args: &PegArgs) -> Result<()> {
    let started = Instant::now();
    args.run.check_outputs()?;
    let path = resolve(&args.scenario);
    let mut scenario = PegScenario::load_with_packages(&path, &args.run.package_paths)?;
    if let Some(seed) = args.run.seed {
        scenario.seed = seed;
    }
    let metrics = task_metrics(&scenario, &args.metric)?;
    let optimiser = args.run.optimizer.optimiser(args.run.iters, scenario.seed);
    // The shipped letter weights are 2-D; a 3-D path is scored over its coordinate planes.
    let (encoder, _) = crate::models::load_encoder(args.run.weights.as_deref(), 3)?;
    let demo = TaskDemos::new(&scenario, args.run.frame.choice())?;
    let demo_world = &demo.world[0];
    let bar = progress(
        scenario.settings.len() * (metrics.len() + reference_plans().len()),
        args.run.json,
    );
    let mut recorder = crate::record::Recorder::new(args.run.rerun.as_deref())?;
    recorder.static_scene(&demo.world)?;
    let runs = tuned_runs(
        &scenario,
        &demo,
        &metrics,
        optimiser,
        &encoder,
        &mut recorder,
        &bar,
        |setting| {
            let hole = scenario.hole_for(setting);
            let (wall_halves, wall_centres): (Vec<[f64; 3]>, Vec<[f64; 3]>) = hole
                .walls()
                .iter()
                .map(|(half, centre)| (*half, [centre.x, centre.y, centre.z]))
                .unzip();
            let goal = hole.axis_point(scenario.task.insertion);
            (
                vec![table_box(), ("block", wall_centres, wall_halves)],
                vec![("start", setting.start), ("goal", [goal.x, goal.y, goal.z])],
            )
        },
    )?;
    bar.set_message("references");
    let ceilings = ceilings(&scenario, &demo, &encoder, &|| bar.inc(1))?;
    bar.finish_and_clear();
    recorder.finish()?;
    if let Some(dir) = &args.run.plot {
        figures(dir, &scenario, demo_world, &runs)?;
    }
    let summary = || {
        runs.iter()
            .map(|r| (r.setting.as_str(), r.metric.name(), r.outcome.success))
    };
    if args.run.json {
        let value = serde_json::json!({
            "scenario": path.display().to_string(),
            "seed": scenario.seed,
            "optimizer": optimiser.name(),
            "frame": args.run.frame.choice().name(),
            "runs": runs.iter().map(run_json).collect::<Vec<_>>(),
            "references": ceilings.iter().map(ceiling_json).collect::<Vec<_>>(),
            "attainable": attainable_json(&ceilings),
            "rates": rates_json(&ceilings, summary()),
            "wall_seconds": started.elapsed().as_secs_f64(),
        });
        outln!("{}", serde_json::to_string_pretty(&value)?)?;
    } else {
        print_table(&runs)?;
        print_ceiling(&ceilings, summary())?;
        outln!(
            "scenario {} · seed {} · optimizer {} · frame {} · {:.1} s",
            path.display(),
            scenario.seed,
            optimiser.name(),
            args.run.frame.choice().name(),
            started.elapsed().as_secs_f64()
        )?;
        if let Some(rrd) = &args.run.rerun {
            outln!(
                "recording: {} (open with `rerun {}`)",
                rrd.display(),
                rrd.display()
            )?;
        }
    }
    Ok(())
}

fn run_json(run: &TaskRun<PegOutcome>) -> serde_json::Value {
    let o = &run.outcome;
    serde_json::json!({
        "setting": run.setting,
        "metric": run.metric.name(),
        "optimizer": run.optimizer,
        "theta": run.tuning.as_ref().map(|t| t.best_theta),
        "initial_theta": run.tuning.as_ref().map(|t| t.initial_theta),
        "success": o.success,
        "failure_class": if o.success { None } else { Some(o.class.name()) },
        "class": o.class.name(),
        "insertion_depth": o.insertion_depth,
        "lateral_error": o.lateral_error,
        "max_contact_force": o.max_contact_force,
        "protective_stop": o.protective_stop,
        "tracking_rms": o.tracking_rms,
        "costs": { "learned": run.learned_cost, "mse": run.baseline_cost },
        "tuned_cost": run.tuning.as_ref().map(|t| t.best_cost),
        "evaluations": run.tuning.as_ref().map_or(0, |t| t.history.len()),
        "abort": o.abort,
        "tuning_seconds": run.tuning_seconds,
        "physics_seconds": run.physics_seconds,
        "wall_seconds": run.tuning_seconds + run.physics_seconds,
    })
}

fn print_table(runs: &[TaskRun<PegOutcome>]) -> Result<()> {
    outln!(
        "{:<20} {:<8} {:<8} {:<12} {:>9} {:>9} {:>9} {:>9} {:>10} {:>7}",
        "setting",
        "metric",
        "success",
        "class",
        "depth mm",
        "lat. mm",
        "force N",
        "learned",
        "mse",
        "wall s"
    )?;
    for run in runs {
        let o = &run.outcome;
        outln!(
            "{:<20} {:<8} {:<8} {:<12} {:>9.1} {:>9.2} {:>9.0} {:>9.2} {:>10.2e} {:>7.2}",
            run.setting,
            run.metric.name(),
            if o.success { "yes" } else { "no" },
            o.class.name(),
            o.insertion_depth * 1e3,
            o.lateral_error * 1e3,
            o.max_contact_force,
            run.learned_cost.unwrap_or(f64::NAN),
            run.baseline_cost,
            run.tuning_seconds + run.physics_seconds
        )?;
    }
    Ok(())
}

fn figures(
    dir: &std::path::Path,
    scenario: &PegScenario,
    demo: &lfd_core::Trajectory,
    runs: &[TaskRun<PegOutcome>],
) -> Result<()> {
    for setting in &scenario.settings {
        let mut curves = plot::demo_curves(std::slice::from_ref(demo));
        let frame = runs
            .iter()
            .find(|r| r.setting == setting.name)
            .map(|r| &r.frame);
        let axes = frame.map_or(Ok(Vec::new()), |f| plot::frame_axes(f, 0.08))?;
        for run in runs.iter().filter(|r| r.setting == setting.name) {
            let adapted = &run.adapted;
            curves.push(Curve {
                label: format!(
                    "{} ({}, depth {:.0} mm)",
                    run.metric.name(),
                    run.outcome.class.name(),
                    run.outcome.insertion_depth * 1e3
                ),
                trajectory: adapted,
                color: if run.metric == MetricKind::Learned {
                    plot::ADAPTED
                } else {
                    plot::BASELINE
                },
                width: 2,
            });
        }
        curves.extend(plot::frame_curves(&axes, "task frame"));
        let hole = scenario.hole_for(setting);
        let goal = hole.axis_point(scenario.task.insertion);
        let start = setting.start;
        plot::plane(
            &dir.join(format!("peg-{}-side.png", setting.name)),
            &format!("peg {}: side view (x-z, m)", setting.name),
            &curves,
            &[(start[0], start[2]), (goal.x, goal.z)],
            [0, 2],
        )?;
        plot::plane(
            &dir.join(format!("peg-{}-top.png", setting.name)),
            &format!("peg {}: top view (x-y, m)", setting.name),
            &curves,
            &[(start[0], start[1]), (goal.x, goal.y)],
            [0, 1],
        )?;
    }
    Ok(())
}
