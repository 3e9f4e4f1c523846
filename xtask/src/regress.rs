//! `cargo xtask regress`: success rates of every task x metric x optimizer combination over a
//! randomised scenario set (`scenarios/suite.toml`), run in parallel, with Wilson intervals,
//! failure classes, median costs and wall times; the ROC AUC of each metric for predicting
//! physical success (over the tuned runs and runs at random `Theta`); committed floors
//! (`scenarios/floors.toml`) that make it exit non-zero when a rate falls below them.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use harness::suite::report::{self, Report};
use harness::suite::{self, JournalAt, JournalEvent, PlanOptions, Record, Scenarios};
use sim::suite::{SetKind, Suite};
use sim::task_frame::FrameChoice;
use tuner::{Optimizer, OptimizerKind};

use crate::models::resolve;
use viz::progress::progress;

/// Flags of `cargo xtask regress`.
#[derive(Args, Debug)]
pub struct RegressArgs {
    /// The quick set (~10 settings per task; the default).
    #[arg(long, conflicts_with_all = ["full", "extrapolation"])]
    quick: bool,
    /// The full set (>= 50 settings per task).
    #[arg(long)]
    full: bool,
    /// The extrapolation set (E7): constraints outside the encoder's training region.
    #[arg(long, conflicts_with = "full")]
    extrapolation: bool,
    /// Suite file.
    #[arg(long, default_value = "scenarios/suite.toml")]
    suite: PathBuf,
    /// Floors file; rates below a floor make the command fail.
    #[arg(long, default_value = "scenarios/floors.toml")]
    floors: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only part `I` of `N` of the job list (`I/N`, 0-based); merge the outputs with
    /// `--merge`.
    #[arg(long)]
    shard: Option<String>,
    /// Random `Theta` runs per setting (for the AUC of each metric).
    #[arg(long, default_value_t = 3)]
    random_thetas: usize,
    /// Coordinates the primitives adapt in; `task,world` runs both into one report.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "task")]
    frame: Vec<FrameChoice>,
    /// Encoder weights (default: the shipped letter weights).
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Folder of physics-labelled weights (`peg-physics.safetensors`, `push-physics…`); each
    /// one found adds a `learned (physics)` combination to its task.
    #[arg(long, default_value = "assets/models")]
    physics_weights: PathBuf,
    /// Write every record and the summary as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write the report as markdown here.
    #[arg(long)]
    markdown: Option<PathBuf>,
    /// Instead of running: combine the JSON outputs of shards, report and check floors.
    #[arg(long, num_args = 1..)]
    merge: Vec<PathBuf>,
    /// Append each finished record to this JSON-lines file as the run goes (default:
    /// `target/regress/<suite>-<set>-<frames>[-shard-I-of-N].jsonl`, `<suite>` the suite
    /// file's stem).
    #[arg(long, conflicts_with = "resume")]
    journal: Option<PathBuf>,
    /// Continue the interrupted run whose journal this is: its finished jobs are not run again
    /// and the report equals an uninterrupted run's.
    #[arg(long, conflicts_with = "merge")]
    resume: Option<PathBuf>,
    /// Also execute every tuned job under each declared perturbation (link masses -20/+20 %,
    /// friction x0.5/x1.5, servo delay 2/5 ms, tip-target noise 0.2 mm) and report success
    /// per perturbation beside the nominal rate.
    #[arg(long)]
    perturb: bool,
}

/// Runs `cargo xtask regress`.
pub fn run(args: &RegressArgs) -> Result<()> {
    crate::args::check_count(
        "--random-thetas",
        args.random_thetas,
        0..=1_000,
        "each one is an executed episode per setting",
    )?;
    if let Some(jobs) = args.jobs {
        crate::args::check_count("--jobs", jobs, 1..=1_024, "worker threads")?;
    }
    crate::args::check_outputs(
        &[
            ("--json", args.json.as_deref()),
            ("--markdown", args.markdown.as_deref()),
        ],
        &[],
    )?;
    let records = if args.merge.is_empty() {
        run_jobs(args)?
    } else {
        let mut all = Vec::new();
        for path in &args.merge {
            all.extend(suite::read_records(path).context("--merge")?);
        }
        all
    };
    let floors = report::load_floors(&resolve(&args.floors))?;
    let report = Report::of(&records, &floors);
    let markdown = report.markdown();
    out!("{markdown}")?;
    if let Some(path) = &args.markdown {
        write_output_file(path, markdown.as_bytes())?;
    }
    if let Some(path) = &args.json {
        let value = report.json(&records);
        write_output_file(path, serde_json::to_string_pretty(&value)?.as_bytes())?;
    }
    let breaches = &report.breaches;
    if !breaches.is_empty() {
        bail!(
            "{} success rate(s) fell below their floor in {}: {}",
            breaches.len(),
            args.floors.display(),
            breaches.join("; ")
        );
    }
    Ok(())
}

fn set_kind(args: &RegressArgs) -> SetKind {
    if args.full {
        SetKind::Full
    } else if args.extrapolation {
        SetKind::Extrapolation
    } else {
        SetKind::Quick
    }
}

fn run_jobs(args: &RegressArgs) -> Result<Vec<Record>> {
    let set = set_kind(args);
    let suite = Suite::load(&resolve(&args.suite))?;
    let encoders = crate::models::load_encoders(
        args.weights.as_deref(),
        Some(&resolve(&args.physics_weights)),
    )?;
    let mut frames: Vec<FrameChoice> = args.frame.clone();
    frames.dedup();
    let scenarios = Scenarios::draw(&suite, set, &frames)?;
    let options = PlanOptions {
        optimizers: [OptimizerKind::Bo, OptimizerKind::Gd]
            .into_iter()
            .map(|kind| Optimizer::of_kind(kind, None, suite.seed))
            .collect::<Result<_, _>>()?,
        random_thetas: args.random_thetas,
        perturb: args.perturb,
        seed: suite.seed,
    };
    let mut jobs = suite::plan(&scenarios, &encoders, &frames, &options);
    if let Some(text) = &args.shard {
        jobs = suite::shard(jobs, text)?;
    }
    let run = format!(
        "regress {} · frames {} · suite {} · shard {} · weights {} · physics weights {}",
        set.name(),
        frame_names(&frames, ","),
        args.suite.display(),
        args.shard.as_deref().unwrap_or("all"),
        args.weights
            .as_deref()
            .map_or("shipped".into(), |w| w.display().to_string()),
        args.physics_weights.display(),
    );
    let at = match &args.resume {
        Some(path) => JournalAt::Resume(path),
        None => JournalAt::New(
            args.journal
                .clone()
                .unwrap_or_else(|| default_journal(args, set, &frames)),
        ),
    };
    let bar = progress(0, false);
    bar.set_message(format!("regress {}", set.name()));
    let records = suite::run_journaled(
        &scenarios,
        &jobs,
        &encoders,
        args.jobs,
        &run,
        at,
        &|event| match event {
            JournalEvent::Opened(path, before, all) => {
                eprintln!(
                    "journal: {} ({before} of {all} jobs finished before; after an \
                     interruption, `--resume {}` continues)",
                    path.display(),
                    path.display()
                );
                bar.set_length((all - before) as u64);
            }
            JournalEvent::Finished => bar.inc(1),
        },
    )?;
    bar.finish_and_clear();
    Ok(records)
}

/// The frames' names joined by `separator`.
fn frame_names(frames: &[FrameChoice], separator: &str) -> String {
    let names: Vec<&str> = frames.iter().map(|f| f.name()).collect();
    names.join(separator)
}

/// Where a run's journal goes unless `--journal` says.
fn default_journal(args: &RegressArgs, set: SetKind, frames: &[FrameChoice]) -> PathBuf {
    // the suite's file stem keeps two suites' runs (two arms, say) from sharing a journal
    let suite = args
        .suite
        .file_stem()
        .map_or_else(|| "suite".into(), |s| s.to_string_lossy());
    let mut name = format!("{suite}-{}-{}", set.name(), frame_names(frames, "-"));
    if let Some(shard) = &args.shard {
        name.push_str(&format!("-shard-{}", shard.replace('/', "-of-")));
    }
    crate::models::workspace_root()
        .join("target/regress")
        .join(format!("{name}.jsonl"))
}

fn write_output_file(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    lfd_core::io::write_output(path, bytes).with_context(|| format!("writing {}", path.display()))
}
