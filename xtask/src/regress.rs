//! `cargo xtask regress`: success rates of every task x metric x optimizer combination over a
//! randomised scenario set (`scenarios/suite.toml`), run in parallel, with Wilson intervals,
//! failure classes, median costs and wall times; the ROC AUC of each metric for predicting
//! physical success (over the tuned runs and runs at random `Theta`); committed floors
//! (`scenarios/floors.toml`) that make it exit non-zero when a rate falls below them.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use harness::suite::{self, Job, PlanOptions, Record, Scenarios, execute_all, report};
use sim::suite::{SetKind, Suite};
use sim::task_frame::FrameChoice;
use tuner::{Optimizer, OptimizerKind};

use crate::args::FrameArg;
use crate::models::resolve;
use crate::progress::progress;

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
    frame: Vec<FrameArg>,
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
    for (flag, path) in [("--json", &args.json), ("--markdown", &args.markdown)] {
        if let Some(path) = path {
            lfd_core::io::check_output(path)
                .with_context(|| format!("{flag} {}: cannot be written", path.display()))?;
        }
    }
    let records = if args.merge.is_empty() {
        run_jobs(args)?
    } else {
        let mut all = Vec::new();
        for path in &args.merge {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading shard output {}", path.display()))?;
            let value: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("{} is not JSON", path.display()))?;
            let records: Vec<Record> = serde_json::from_value(
                value
                    .get("records")
                    .cloned()
                    .with_context(|| format!("{}: no `records` field", path.display()))?,
            )
            .with_context(|| format!("{}: field `records`", path.display()))?;
            if records.is_empty() {
                bail!(
                    "{}: `records` is empty; merge the JSON that `regress --json` wrote",
                    path.display()
                );
            }
            all.extend(records);
        }
        all
    };
    let attainable = report::attainable_settings(&records);
    let rates = report::rates(&records, &attainable);
    let ceilings = report::ceilings(&records, &attainable);
    let separations = report::separations(&records);
    let aucs = report::aucs(&records);
    let robustness = report::robustness(&records);
    let floors = report::load_floors(&resolve(&args.floors))?;
    let breaches = report::check_floors(&rates, &floors);
    let mut report = report::markdown(&rates, &ceilings, &separations, &aucs, &breaches);
    report.push_str(&report::robustness_markdown(&robustness));
    out!("{report}")?;
    if let Some(path) = &args.markdown {
        write_output_file(path, report.as_bytes())?;
    }
    if let Some(path) = &args.json {
        let value = serde_json::json!({
            "records": records,
            "rates": rates,
            "ceilings": ceilings,
            "separations": separations,
            "auc": aucs,
            "perturbations": robustness,
            "floor_breaches": breaches,
        });
        write_output_file(path, serde_json::to_string_pretty(&value)?.as_bytes())?;
    }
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

/// `I/N` into `(I, N)`.
fn parse_shard(text: &str) -> Result<(usize, usize)> {
    let parsed = text
        .split_once('/')
        .and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
    match parsed {
        Some((i, n)) if n > 0 && i < n => Ok((i, n)),
        _ => bail!("--shard must be I/N with 0 <= I < N, e.g. 0/4; got `{text}`"),
    }
}

fn run_jobs(args: &RegressArgs) -> Result<Vec<Record>> {
    let set = set_kind(args);
    let suite = Suite::load(&resolve(&args.suite))?;
    let encoders = crate::models::load_encoders(
        args.weights.as_deref(),
        Some(&resolve(&args.physics_weights)),
    )?;
    let mut frames: Vec<FrameChoice> = args.frame.iter().map(|f| f.choice()).collect();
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
    if let Some(shard) = &args.shard {
        let (i, n) = parse_shard(shard)?;
        jobs = jobs
            .into_iter()
            .enumerate()
            .filter(|(k, _)| k % n == i)
            .map(|(_, j)| j)
            .collect();
    }
    let keys: Vec<String> = jobs.iter().map(|job| format!("{job:?}")).collect();
    let run = format!(
        "regress {} · frames {} · suite {} · shard {} · weights {} · physics weights {}",
        set.name(),
        frames
            .iter()
            .map(|f| f.name())
            .collect::<Vec<_>>()
            .join(","),
        args.suite.display(),
        args.shard.as_deref().unwrap_or("all"),
        args.weights
            .as_deref()
            .map_or("shipped".into(), |w| w.display().to_string()),
        args.physics_weights.display(),
    );
    let fingerprint = suite::journal::fingerprint(
        std::iter::once(run.as_str()).chain(keys.iter().map(String::as_str)),
    );
    let (journal, mut finished) = match &args.resume {
        Some(path) => suite::Journal::resume::<Record>(path, &fingerprint)
            .with_context(|| format!("--resume {}", path.display()))?,
        None => {
            let path = args
                .journal
                .clone()
                .unwrap_or_else(|| default_journal(args, set, &frames));
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
            }
            let journal = suite::Journal::create(&path, &run, &fingerprint, jobs.len())
                .with_context(|| format!("starting the journal {}", path.display()))?;
            (journal, HashMap::new())
        }
    };
    let pending: Vec<usize> = (0..jobs.len())
        .filter(|&k| !finished.contains_key(&keys[k]))
        .collect();
    eprintln!(
        "journal: {} ({} of {} jobs finished before; after an interruption, `--resume {}` \
         continues)",
        journal.path().display(),
        jobs.len() - pending.len(),
        jobs.len(),
        journal.path().display()
    );
    let pending_jobs: Vec<Job> = pending.iter().map(|&k| jobs[k].clone()).collect();
    let bar = progress(pending_jobs.len(), false);
    bar.set_message(format!("regress {}", set.name()));
    let results = execute_all::<anyhow::Error>(
        &scenarios,
        &pending_jobs,
        &encoders,
        args.jobs,
        &|k, executed| {
            bar.inc(1);
            journal
                .append(&keys[pending[k]], &executed.record)
                .map_err(anyhow::Error::from)
        },
    )?;
    bar.finish_and_clear();
    for (k, executed) in pending.into_iter().zip(results) {
        finished.insert(keys[k].clone(), executed.record);
    }
    // in job order, as an uninterrupted run reports them
    keys.iter()
        .map(|key| {
            finished
                .remove(key)
                .context("a job of the run has no record (it was listed twice)")
        })
        .collect()
}

/// Where a run's journal goes unless `--journal` says.
fn default_journal(args: &RegressArgs, set: SetKind, frames: &[FrameChoice]) -> PathBuf {
    // the suite's file stem keeps two suites' runs (two arms, say) from sharing a journal
    let suite = args
        .suite
        .file_stem()
        .map_or_else(|| "suite".into(), |s| s.to_string_lossy());
    let mut name = format!(
        "{suite}-{}-{}",
        set.name(),
        frames
            .iter()
            .map(|f| f.name())
            .collect::<Vec<_>>()
            .join("-")
    );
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
