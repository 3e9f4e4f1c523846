//! `cargo xtask sim peg|push`: tune a scenario's primitive for each of its settings with the
//! learned metric and with the task's classic one, execute each result in physics, print a
//! table or JSON, and optionally record and plot every run ([`harness::simulate`] runs them,
//! [`viz::task`] draws them).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use clap::{Args, Subcommand};
use harness::TaskDemos;
use harness::ceiling::ceilings;
use harness::simulate::{self, RunEvent};
use harness::tuning::reference_plans;
use sim::task_frame::FrameChoice;
use tuner::{MetricKind, Optimizer, OptimizerKind};

use harness::simulate::Scenario;
use viz::task::TaskView;

use crate::models::resolve;
use viz::progress::progress;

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
    frame: FrameChoice,
}

impl RunFlags {
    /// Fails before any tuning when `--rerun` or `--plot` cannot be written.
    fn check_outputs(&self) -> Result<()> {
        crate::args::check_outputs(
            &[("--rerun", self.rerun.as_deref())],
            &[("--plot", self.plot.as_deref())],
        )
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

/// `cargo xtask sim <task>` for the scenario at `scenario`, tuned with `asked` (or the learned
/// and the classic metric) and the run flags.
fn simulate<T: Scenario + TaskView>(
    scenario: &Path,
    asked: &[MetricKind],
    flags: &RunFlags,
) -> Result<()> {
    let started = Instant::now();
    flags.check_outputs()?;
    let path = resolve(scenario);
    let mut task = T::load_with_packages(&path, &flags.package_paths)?;
    if let Some(seed) = flags.seed {
        *task.seed_mut() = seed;
    }
    let seed = *task.seed_mut();
    simulate::select_settings(&mut task, &flags.settings, &path)?;
    let metrics = simulate::task_metrics(&task, asked)?;
    let optimizer = Optimizer::of_kind(flags.optimizer, flags.iters, seed)?;
    // The shipped letter weights are 2-D; a 3-D path is scored over its coordinate planes.
    let (encoder, _) = crate::models::load_encoder(flags.weights.as_deref(), 3)?;
    let demos = TaskDemos::new(&task, flags.frame)?;
    let mut recorder = viz::record::Recorder::new(flags.rerun.as_deref())?;
    recorder.static_scene(&demos.world)?;
    let bar = progress(
        task.settings().len() * (metrics.len() + reference_plans().len()),
        flags.json,
    );
    let runs = simulate::tuned_runs::<T, anyhow::Error>(
        &task,
        &demos,
        &metrics,
        optimizer,
        &encoder,
        &mut |event| {
            match event {
                RunEvent::Begin(name, setting) => {
                    bar.set_message(name.replace('/', " / "));
                    recorder.begin_run(name, &task, setting)?;
                }
                RunEvent::Frame(name, frame) => recorder.frame(name, frame),
                RunEvent::End(name, run) => {
                    recorder.end_run(name, run)?;
                    bar.inc(1);
                }
            }
            Ok(())
        },
    )?;
    bar.set_message("references");
    let ceilings = ceilings(&task, &demos, &encoder, &|| bar.inc(1))?;
    bar.finish_and_clear();
    recorder.finish()?;
    if let Some(dir) = &flags.plot {
        task.figures(dir, &demos.world, &runs)?;
    }
    let context = simulate::RunContext {
        scenario: &path,
        seed,
        optimizer,
        frame: flags.frame,
    };
    if flags.json {
        let value = simulate::report_json(
            &task,
            &context,
            &runs,
            &ceilings,
            started.elapsed().as_secs_f64(),
        );
        outln!("{}", serde_json::to_string_pretty(&value)?)?;
    } else {
        out!("{}", T::table(&runs))?;
        out!("{}", simulate::ceiling_table(&runs, &ceilings))?;
        outln!(
            "scenario {} · seed {seed} · optimizer {} · frame {} · {:.1} s",
            path.display(),
            optimizer.kind(),
            flags.frame.name(),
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
