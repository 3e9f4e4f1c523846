//! `cargo xtask sim peg|push`: tune a scenario's primitive for each of its settings with the
//! learned metric and with the task's classic one, execute each result in physics, print a
//! table or JSON, and optionally record and plot every run. One generic run ([`simulate`])
//! serves every task; a task adds what it shows ([`Shown`]: its recording marks, figures, JSON
//! fields and table) in its own module.

mod peg;
mod push;
mod shown;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use harness::ceiling::{Attainable, SettingCeiling, ceilings, metric_rates};
use harness::tuning::{Plan, reference_plans};
use harness::{TaskDemos, TaskRun, run_setting};
use indicatif::ProgressBar;
use sim::TaskOutcome;
use tuner::{MetricKind, Optimizer, OptimizerKind};

use shown::{SceneMarks, Shown};

use crate::args::FrameArg;
use crate::models::resolve;
use crate::progress::progress;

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
    metric: Vec<MetricKind>,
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
    /// Optimizer.
    #[arg(long, value_enum, default_value = "bo")]
    optimizer: OptimizerKind,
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
    /// Run only this setting of the scenario (by name); repeatable.
    #[arg(long = "setting", value_name = "NAME")]
    settings: Vec<String>,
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

/// `cargo xtask sim peg` flags.
#[derive(Args)]
pub struct PegArgs {
    /// Scenario file.
    #[arg(long, default_value = "scenarios/peg.toml")]
    scenario: PathBuf,
    /// Metric(s) to tune with: the learned metric and the task's classic one (MSE for the
    /// peg's DMP, MLE for pushing's KMP) by default.
    #[arg(long, value_enum)]
    metric: Vec<MetricKind>,
    #[command(flatten)]
    run: RunFlags,
}

/// Runs `cargo xtask sim …`.
pub fn run(args: &SimArgs) -> Result<()> {
    match &args.task {
        SimTask::Peg(a) => simulate::<sim::peg::PegScenario>(&a.scenario, &a.metric, &a.run),
        SimTask::Push(a) => simulate::<sim::push::PushScenario>(&a.scenario, &a.metric, &a.run),
    }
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

/// `cargo xtask sim <task>` for the scenario at `scenario`, tuned with `asked` (or the learned
/// and the classic metric) and the run flags.
fn simulate<T: Shown>(scenario: &Path, asked: &[MetricKind], flags: &RunFlags) -> Result<()> {
    let started = Instant::now();
    flags.check_outputs()?;
    let path = resolve(scenario);
    let mut task = T::load(&path, &flags.package_paths)?;
    if let Some(seed) = flags.seed {
        *task.seed_mut() = seed;
    }
    let seed = *task.seed_mut();
    select_settings(&mut task, &flags.settings, &path)?;
    let metrics = task_metrics(&task, asked)?;
    let optimizer = Optimizer::of_kind(flags.optimizer, flags.iters, seed)?;
    // The shipped letter weights are 2-D; a 3-D path is scored over its coordinate planes.
    let (encoder, _) = crate::models::load_encoder(flags.weights.as_deref(), 3)?;
    let demos = TaskDemos::new(&task, flags.frame.choice())?;
    let mut recorder = viz::record::Recorder::new(flags.rerun.as_deref())?;
    recorder.static_scene(&demos.world)?;
    let bar = progress(
        task.settings().len() * (metrics.len() + reference_plans().len()),
        flags.json,
    );
    let runs = tuned_runs(
        &task,
        &demos,
        &metrics,
        optimizer,
        &encoder,
        &mut recorder,
        &bar,
        |setting| task.marks(setting),
    )?;
    bar.set_message("references");
    let ceilings = ceilings(&task, &demos, &encoder, &|| bar.inc(1))?;
    bar.finish_and_clear();
    recorder.finish()?;
    if let Some(dir) = &flags.plot {
        task.figures(dir, &demos.world, &runs)?;
    }
    let summary = || {
        runs.iter()
            .map(|r| (r.setting.as_str(), r.metric.name(), r.outcome.success()))
    };
    if flags.json {
        let baseline = harness::baseline(task.primitive()).name();
        let value = serde_json::json!({
            "scenario": path.display().to_string(),
            "seed": seed,
            "optimizer": optimizer.kind(),
            "frame": flags.frame.choice().name(),
            "runs": runs.iter().map(|r| run_json::<T>(r, baseline)).collect::<Vec<_>>(),
            "references": ceilings.iter().map(ceiling_json).collect::<Vec<_>>(),
            "attainable": Attainable::of(&ceilings),
            "rates": metric_rates(&ceilings, summary()),
            "wall_seconds": started.elapsed().as_secs_f64(),
        });
        outln!("{}", serde_json::to_string_pretty(&value)?)?;
    } else {
        T::print_table(&runs)?;
        print_ceiling(&ceilings, summary())?;
        outln!(
            "scenario {} · seed {seed} · optimizer {} · frame {} · {:.1} s",
            path.display(),
            optimizer.kind(),
            flags.frame.choice().name(),
            started.elapsed().as_secs_f64()
        )?;
        if let Some(rrd) = &flags.rerun {
            outln!(
                "recording: {} (open with `rerun {}`)",
                rrd.display(),
                rrd.display()
            )?;
        }
    }
    Ok(())
}

/// Keeps the settings of `task` (read from `path`) that `names` name, in the scenario's order
/// (all when `names` is empty); a name the scenario lacks is an error listing those it has.
fn select_settings<T: Shown>(task: &mut T, names: &[String], path: &Path) -> Result<()> {
    if names.is_empty() {
        return Ok(());
    }
    let settings = task.settings_mut();
    let known: Vec<&str> = settings.iter().map(|s| T::setting_name(s)).collect();
    if let Some(unknown) = names.iter().find(|n| !known.contains(&n.as_str())) {
        anyhow::bail!(
            "--setting {unknown}: {} has no such setting (it has {})",
            path.display(),
            known.join(", ")
        );
    }
    settings.retain(|s| names.iter().any(|n| n == T::setting_name(s)));
    Ok(())
}

/// A run as the `--json` report gives it: what every task's run holds, its outcome's fields,
/// and its costs under the learned metric and the classic one (`baseline`).
fn run_json<T: Shown>(run: &TaskRun<T::Outcome>, baseline: &str) -> serde_json::Value {
    let o = &run.outcome;
    let mut value = serde_json::json!({
        "setting": run.setting,
        "metric": run.metric.name(),
        "optimizer": run.optimizer,
        "theta": run.tuning.as_ref().map(|t| t.best_theta),
        "initial_theta": run.tuning.as_ref().map(|t| t.initial_theta),
        "success": o.success(),
        "failure_class": if o.success() { None } else { Some(o.class_name()) },
        "class": o.class_name(),
        "costs": { "learned": run.learned_cost, baseline: run.baseline_cost },
        "tuned_cost": run.tuning.as_ref().map(|t| t.best_cost),
        "evaluations": run.tuning.as_ref().map_or(0, |t| t.history.len()),
        "tuning_seconds": run.tuning_seconds,
        "physics_seconds": run.physics_seconds,
        "wall_seconds": run.tuning_seconds + run.physics_seconds,
    });
    if let (Some(all), serde_json::Value::Object(own)) =
        (value.as_object_mut(), T::outcome_json(run))
    {
        all.extend(own);
    }
    value
}

/// Tunes every setting of `task` with each of `metrics` and executes the result, recording each
/// run (named `setting/metric`) with the boxes and points `marks` gives for its setting.
#[allow(clippy::too_many_arguments)]
fn tuned_runs<T: sim::Task>(
    task: &T,
    demos: &TaskDemos,
    metrics: &[MetricKind],
    optimizer: Optimizer,
    encoder: &siamese::Encoder,
    recorder: &mut viz::record::Recorder,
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
                &Plan::Adapt(optimizer),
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

/// The metrics `sim` tunes `task` with: those asked for, or the learned metric and the task's
/// baseline; a metric the task cannot be compared with is refused before any run.
fn task_metrics<T: sim::Task>(task: &T, asked: &[MetricKind]) -> Result<Vec<MetricKind>> {
    let metrics: Vec<MetricKind> = if asked.is_empty() {
        vec![MetricKind::Learned, harness::baseline(task.primitive())]
    } else {
        asked.to_vec()
    };
    for &metric in &metrics {
        harness::run::check_metric::<T>(task.primitive(), metric)
            .with_context(|| format!("--metric {}", metric.name()))?;
    }
    Ok(metrics)
}

/// Prints the ceiling and the rates beside it.
fn print_ceiling<'a>(
    ceilings: &[SettingCeiling],
    runs: impl IntoIterator<Item = (&'a str, &'a str, bool)>,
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
    let attainable = Attainable::of(ceilings);
    outln!(
        "attainable {}/{} settings",
        attainable.attainable,
        attainable.settings
    )?;
    for (metric, r) in metric_rates(ceilings, runs) {
        outln!(
            "{metric:<20} {}/{} over all settings, {}/{} over the attainable ones",
            r.successes,
            r.runs,
            r.attainable_successes,
            r.attainable_runs
        )?;
    }
    Ok(())
}
