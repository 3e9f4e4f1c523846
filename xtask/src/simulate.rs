//! `cargo xtask sim peg`: tune the peg demonstration's DMP for each setting of a scenario with
//! the learned metric and with MSE, execute each result in physics, print a table or JSON.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use sim::peg_run::{Optimiser, PegRun, run_setting, scenario_demo};
use sim::scenario::PegScenario;
use tuner::{BoConfig, GdConfig, MetricKind};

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

/// Metric flag of the pushing task (KMP: learned or MLE).
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum PushMetric {
    /// The learned metric.
    Learned,
    /// Mahalanobis error to the GMR reference.
    Mle,
    /// The learned metric plus a weighted constraint-error term.
    LearnedConstrained,
}

/// `cargo xtask sim push` flags.
#[derive(Args)]
pub struct PushArgs {
    /// Scenario file.
    #[arg(long, default_value = "scenarios/push.toml")]
    scenario: PathBuf,
    /// Metric(s) to tune with; both by default.
    #[arg(long, value_enum)]
    metric: Vec<PushMetric>,
    #[command(flatten)]
    run: RunFlags,
}

/// Flags every `sim` task takes.
#[derive(Args)]
pub struct RunFlags {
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
}

/// Optimiser flag.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum OptimizerArg {
    /// Bayesian optimisation (100 evaluations unless --iters).
    Bo,
    /// Gradient descent with exact gradients (30 updates unless --iters).
    Gd,
    /// Gradient descent with a backtracking line search (30 updates unless --iters).
    #[value(name = "gd-ls")]
    GdLs,
}

/// Metric flag (DMP task: learned or MSE).
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum SimMetric {
    /// The learned metric.
    Learned,
    /// Mean squared error to the demonstration.
    Mse,
    /// The learned metric plus a weighted constraint-error term.
    LearnedConstrained,
}

/// `cargo xtask sim peg` flags.
#[derive(Args)]
pub struct PegArgs {
    /// Scenario file.
    #[arg(long, default_value = "scenarios/peg.toml")]
    scenario: PathBuf,
    /// Metric(s) to tune with; both by default.
    #[arg(long, value_enum)]
    metric: Vec<SimMetric>,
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

pub(crate) fn optimiser_for(arg: OptimizerArg, iters: Option<usize>, seed: u64) -> Optimiser {
    match arg {
        OptimizerArg::Bo => Optimiser::Bo(BoConfig {
            evaluations: iters.unwrap_or(100),
            seed,
            ..BoConfig::default()
        }),
        OptimizerArg::Gd | OptimizerArg::GdLs => Optimiser::Gd(GdConfig {
            iterations: iters.unwrap_or(30),
            line_search: arg == OptimizerArg::GdLs,
            ..GdConfig::default()
        }),
    }
}

fn push(args: &PushArgs) -> Result<()> {
    use sim::push_run::{run_setting, scenario_reference};
    use sim::scenario::PushScenario;
    let started = Instant::now();
    let path = resolve(&args.scenario);
    let mut scenario = PushScenario::load(&path)?;
    if let Some(seed) = args.run.seed {
        scenario.seed = seed;
    }
    let metrics = if args.metric.is_empty() {
        vec![PushMetric::Learned, PushMetric::Mle]
    } else {
        args.metric.clone()
    };
    let optimiser = optimiser_for(args.run.optimizer, args.run.iters, scenario.seed);
    let (encoder, _) = crate::models::load_encoder(args.run.weights.as_deref(), 3)?;
    let (demos, reference) = scenario_reference(&scenario)?;
    let mut recorder = crate::record::Recorder::new(args.run.rerun.as_deref())?;
    recorder.static_scene(&demos)?;
    let bar = progress(scenario.settings.len() * metrics.len(), args.run.json);
    let mut runs = Vec::new();
    for setting in &scenario.settings {
        for metric in &metrics {
            let kind = match metric {
                PushMetric::Learned => MetricKind::Learned,
                PushMetric::Mle => MetricKind::Mle,
                PushMetric::LearnedConstrained => MetricKind::LearnedConstrained,
            };
            bar.set_message(format!("{} / {}", setting.name, kind.name()));
            let run_name = format!("{}/{}", setting.name, kind.name());
            let h = scenario.demo.push_height;
            recorder.begin_run(
                &run_name,
                &vec![table_box()],
                &[
                    ("start", setting.start),
                    ("block", [setting.block[0], setting.block[1], h]),
                    ("target", [setting.target[0], setting.target[1], h]),
                ],
            )?;
            let run = run_setting(
                &scenario,
                &reference,
                setting,
                kind,
                &optimiser,
                Some(&encoder),
                |frame| recorder.frame(&run_name, frame),
            )
            .with_context(|| format!("setting `{}` with {}", setting.name, kind.name()))?;
            recorder.end_run(&run_name, run.adapted.as_ref(), &run.tuning)?;
            runs.push(run);
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    recorder.finish()?;
    if let Some(dir) = &args.run.plot {
        for setting in &scenario.settings {
            let mut curves = plot::demo_curves(&demos);
            for run in runs.iter().filter(|r| r.setting == setting.name) {
                let Some(adapted) = &run.adapted else {
                    continue;
                };
                curves.push(Curve {
                    label: format!("{} ({})", run.metric.name(), run.outcome.class.name()),
                    trajectory: adapted,
                    color: if run.metric == MetricKind::Learned {
                        plot::ADAPTED
                    } else {
                        plot::BASELINE
                    },
                    width: 2,
                });
            }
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
    if args.run.json {
        let value = serde_json::json!({
            "scenario": path.display().to_string(),
            "seed": scenario.seed,
            "optimizer": optimiser.name(),
            "runs": runs.iter().map(|r| serde_json::json!({
                "setting": r.setting,
                "metric": r.metric.name(),
                "optimizer": r.optimizer,
                "theta": r.tuning.best_theta,
                "success": r.outcome.success,
                "class": r.outcome.class.name(),
                "failure_class": if r.outcome.success { None } else { Some(r.outcome.class.name()) },
                "target_error": r.outcome.target_error,
                "tilt": r.outcome.tilt,
                "contact_steps": r.outcome.contact_steps,
                "tracking_rms": r.outcome.tracking_rms,
                "costs": { "learned": r.learned_cost, "mle": r.mle_cost },
                "abort": r.outcome.abort,
                "wall_seconds": r.tuning_seconds + r.physics_seconds,
            })).collect::<Vec<_>>(),
            "wall_seconds": started.elapsed().as_secs_f64(),
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!(
            "{:<14} {:<8} {:<8} {:<13} {:>10} {:>8} {:>9} {:>9} {:>10} {:>7}",
            "setting",
            "metric",
            "success",
            "class",
            "target mm",
            "tilt °",
            "contacts",
            "learned",
            "mle",
            "wall s"
        );
        for r in &runs {
            let o = &r.outcome;
            println!(
                "{:<14} {:<8} {:<8} {:<13} {:>10.1} {:>8.1} {:>9} {:>9.2} {:>10.3e} {:>7.2}",
                r.setting,
                r.metric.name(),
                if o.success { "yes" } else { "no" },
                o.class.name(),
                o.target_error * 1e3,
                o.tilt.to_degrees(),
                o.contact_steps,
                r.learned_cost.unwrap_or(f64::NAN),
                r.mle_cost,
                r.tuning_seconds + r.physics_seconds
            );
        }
        println!(
            "scenario {} · seed {} · optimizer {} · {:.1} s",
            path.display(),
            scenario.seed,
            optimiser.name(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

fn peg(args: &PegArgs) -> Result<()> {
    let started = Instant::now();
    let path = resolve(&args.scenario);
    let mut scenario = PegScenario::load(&path)?;
    if let Some(seed) = args.run.seed {
        scenario.seed = seed;
    }
    let metrics = if args.metric.is_empty() {
        vec![SimMetric::Learned, SimMetric::Mse]
    } else {
        args.metric.clone()
    };
    let optimiser = optimiser_for(args.run.optimizer, args.run.iters, scenario.seed);
    // The shipped letter weights are 2-D; a 3-D path is scored over its coordinate planes.
    let (encoder, _) = crate::models::load_encoder(args.run.weights.as_deref(), 3)?;
    let demo = scenario_demo(&scenario)?;
    let jobs: Vec<_> = scenario
        .settings
        .iter()
        .flat_map(|s| metrics.iter().map(move |m| (s, *m)))
        .collect();
    let bar = progress(jobs.len(), args.run.json);
    let mut recorder = crate::record::Recorder::new(args.run.rerun.as_deref())?;
    recorder.static_scene(std::slice::from_ref(&demo))?;
    let mut runs = Vec::new();
    for (setting, metric) in &jobs {
        let kind = match metric {
            SimMetric::Learned => MetricKind::Learned,
            SimMetric::Mse => MetricKind::Mse,
            SimMetric::LearnedConstrained => MetricKind::LearnedConstrained,
        };
        bar.set_message(format!("{} / {}", setting.name, kind.name()));
        let run_name = format!("{}/{}", setting.name, kind.name());
        let hole = scenario.hole_for(setting);
        let (wall_halves, wall_centres): (Vec<[f64; 3]>, Vec<[f64; 3]>) = hole
            .walls()
            .iter()
            .map(|(half, centre)| (*half, [centre.x, centre.y, centre.z]))
            .unzip();
        let goal = hole.axis_point(scenario.task.insertion);
        recorder.begin_run(
            &run_name,
            &vec![table_box(), ("block", wall_centres, wall_halves)],
            &[("start", setting.start), ("goal", [goal.x, goal.y, goal.z])],
        )?;
        let run = run_setting(
            &scenario,
            &demo,
            setting,
            kind,
            &optimiser,
            Some(&encoder),
            |frame| recorder.frame(&run_name, frame),
        )
        .with_context(|| format!("setting `{}` with {}", setting.name, kind.name()))?;
        recorder.end_run(&run_name, run.adapted.as_ref(), &run.tuning)?;
        runs.push(run);
        bar.inc(1);
    }
    bar.finish_and_clear();
    recorder.finish()?;
    if let Some(dir) = &args.run.plot {
        figures(dir, &scenario, &demo, &runs)?;
    }
    if args.run.json {
        let value = serde_json::json!({
            "scenario": path.display().to_string(),
            "seed": scenario.seed,
            "optimizer": optimiser.name(),
            "runs": runs.iter().map(run_json).collect::<Vec<_>>(),
            "wall_seconds": started.elapsed().as_secs_f64(),
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        print_table(&runs);
        println!(
            "scenario {} · seed {} · optimizer {} · {:.1} s",
            path.display(),
            scenario.seed,
            optimiser.name(),
            started.elapsed().as_secs_f64()
        );
        if let Some(rrd) = &args.run.rerun {
            println!(
                "recording: {} (open with `rerun {}`)",
                rrd.display(),
                rrd.display()
            );
        }
    }
    Ok(())
}

fn run_json(run: &PegRun) -> serde_json::Value {
    let o = &run.outcome;
    serde_json::json!({
        "setting": run.setting,
        "metric": run.metric.name(),
        "optimizer": run.optimizer,
        "theta": run.tuning.best_theta,
        "initial_theta": run.tuning.initial_theta,
        "success": o.success,
        "failure_class": if o.success { None } else { Some(o.class.name()) },
        "class": o.class.name(),
        "insertion_depth": o.insertion_depth,
        "lateral_error": o.lateral_error,
        "max_contact_force": o.max_contact_force,
        "protective_stop": o.protective_stop,
        "tracking_rms": o.tracking_rms,
        "costs": { "learned": run.learned_cost, "mse": run.mse_cost },
        "tuned_cost": run.tuning.best_cost,
        "evaluations": run.tuning.history.len(),
        "abort": o.abort,
        "tuning_seconds": run.tuning_seconds,
        "physics_seconds": run.physics_seconds,
        "wall_seconds": run.tuning_seconds + run.physics_seconds,
    })
}

fn print_table(runs: &[PegRun]) {
    println!(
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
    );
    for run in runs {
        let o = &run.outcome;
        println!(
            "{:<20} {:<8} {:<8} {:<12} {:>9.1} {:>9.2} {:>9.0} {:>9.2} {:>10.2e} {:>7.2}",
            run.setting,
            run.metric.name(),
            if o.success { "yes" } else { "no" },
            o.class.name(),
            o.insertion_depth * 1e3,
            o.lateral_error * 1e3,
            o.max_contact_force,
            run.learned_cost.unwrap_or(f64::NAN),
            run.mse_cost,
            run.tuning_seconds + run.physics_seconds
        );
    }
}

fn figures(
    dir: &std::path::Path,
    scenario: &PegScenario,
    demo: &lfd_core::Trajectory,
    runs: &[PegRun],
) -> Result<()> {
    for setting in &scenario.settings {
        let mut curves = plot::demo_curves(std::slice::from_ref(demo));
        for run in runs.iter().filter(|r| r.setting == setting.name) {
            let Some(adapted) = &run.adapted else {
                continue;
            };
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
