//! `cargo xtask regress`: success rates of every task x metric x optimiser combination over a
//! randomised scenario set (`scenarios/suite.toml`), run in parallel, with Wilson intervals,
//! failure classes, median costs and wall times; the ROC AUC of each metric for predicting
//! physical success (over the tuned runs and runs at random `Theta`); committed floors
//! (`scenarios/floors.toml`) that make it exit non-zero when a rate falls below them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use clap::Args;
use lfd_core::{Theta, ThetaBounds, Trajectory, metrics};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sim::scenario::{PegScenario, PushScenario};
use sim::suite::{SetKind, Suite};
use sim::tuning::Optimiser;
use tuner::MetricKind;

use crate::simulate::{OptimizerArg, optimiser_for, progress, resolve};
use crate::stats::{auc_lower_is_positive, median, wilson_interval};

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
    /// Encoder weights (default: the shipped letter weights).
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Write every record and the summary as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write the report as markdown here.
    #[arg(long)]
    markdown: Option<PathBuf>,
    /// Instead of running: combine the JSON outputs of shards, report and check floors.
    #[arg(long, num_args = 1..)]
    merge: Vec<PathBuf>,
}

/// The two tasks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Task {
    Peg,
    Push,
}

impl Task {
    fn name(self) -> &'static str {
        match self {
            Task::Peg => "peg",
            Task::Push => "push",
        }
    }

    /// The classic metric the paper compares with on this task.
    fn baseline(self) -> MetricKind {
        match self {
            Task::Peg => MetricKind::Mse,
            Task::Push => MetricKind::Mle,
        }
    }
}

/// One unit of work.
#[derive(Clone, Debug)]
struct Job {
    task: Task,
    setting: usize,
    metric: MetricKind,
    /// `bo`, `gd` or a fixed random `Theta`.
    optimiser: Optimiser,
}

/// What one job measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Record {
    task: Task,
    set: SetKind,
    setting: String,
    /// `tuned` or `random`.
    kind: String,
    metric: MetricKind,
    optimizer: String,
    theta: Theta,
    success: bool,
    class: String,
    /// Learned, baseline (MSE or MLE) and Fréchet costs of the executed trajectory.
    learned: Option<f64>,
    baseline: f64,
    frechet: f64,
    wall_seconds: f64,
}

/// A success-rate floor.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct Floor {
    task: Task,
    set: SetKind,
    metric: MetricKind,
    optimizer: String,
    min_success: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FloorsFile {
    #[serde(default)]
    floor: Vec<Floor>,
}

/// Success rate of one combination.
#[derive(Clone, Debug, Serialize)]
struct Rate {
    task: Task,
    set: SetKind,
    metric: MetricKind,
    optimizer: String,
    runs: usize,
    successes: usize,
    rate: f64,
    wilson95: (f64, f64),
    classes: BTreeMap<String, usize>,
    median_learned: f64,
    median_baseline: f64,
    median_wall_seconds: f64,
}

/// ROC AUC of one metric on one task.
#[derive(Clone, Debug, Serialize)]
struct Auc {
    task: Task,
    set: SetKind,
    metric: String,
    auc: Option<f64>,
    successes: usize,
    failures: usize,
}

/// Runs `cargo xtask regress`.
pub fn run(args: &RegressArgs) -> Result<()> {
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
            all.extend(records);
        }
        all
    };
    let rates = rates(&records);
    let aucs = aucs(&records);
    let floors = load_floors(&resolve(&args.floors))?;
    let breaches = check_floors(&rates, &floors);
    let report = markdown(&rates, &aucs, &breaches);
    print!("{report}");
    if let Some(path) = &args.markdown {
        write_atomically(path, report.as_bytes())?;
    }
    if let Some(path) = &args.json {
        let value = serde_json::json!({
            "records": records,
            "rates": rates,
            "auc": aucs,
            "floor_breaches": breaches,
        });
        write_atomically(path, serde_json::to_string_pretty(&value)?.as_bytes())?;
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
    let suite_path = resolve(&args.suite);
    let suite = Suite::load(&suite_path)?;
    let (encoder, _) = crate::models::load_encoder(args.weights.as_deref(), 2)?;
    let peg_demo_probe = sim::peg_run::scenario_demo(&PegScenario::load(&suite.peg.base)?)?;
    let peg = suite.peg_scenario(set, &peg_demo_probe)?;
    let peg_demo = sim::peg_run::scenario_demo(&peg)?;
    let push = suite.push_scenario(set)?;
    let (_, push_reference) = sim::push_run::scenario_reference(&push)?;

    let mut jobs = Vec::new();
    for (task, count) in [
        (Task::Peg, peg.settings.len()),
        (Task::Push, push.settings.len()),
    ] {
        for setting in 0..count {
            for metric in [MetricKind::Learned, task.baseline()] {
                for opt in [OptimizerArg::Bo, OptimizerArg::Gd] {
                    jobs.push(Job {
                        task,
                        setting,
                        metric,
                        optimiser: optimiser_for(opt, None, suite.seed),
                    });
                }
            }
            let mut rng = ChaCha8Rng::seed_from_u64(
                suite.seed ^ (setting as u64) << 8 ^ (task as u64) << 32 ^ 0x7e7a,
            );
            let b = ThetaBounds::DEFAULT;
            for _ in 0..args.random_thetas {
                let log_uniform = |rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)| {
                    rng.random_range(lo.ln()..=hi.ln()).exp()
                };
                let theta = Theta::new(
                    log_uniform(&mut rng, b.k_h),
                    log_uniform(&mut rng, b.lambda),
                );
                jobs.push(Job {
                    task,
                    setting,
                    metric: MetricKind::Learned,
                    optimiser: Optimiser::Fixed(theta),
                });
            }
        }
    }
    if let Some(shard) = &args.shard {
        let (i, n) = parse_shard(shard)?;
        jobs = jobs
            .into_iter()
            .enumerate()
            .filter(|(k, _)| k % n == i)
            .map(|(_, j)| j)
            .collect();
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("starting the worker threads")?;
    let bar = progress(jobs.len(), false);
    bar.set_message(format!("regress {}", set.name()));
    let failed = AtomicUsize::new(0);
    let results: Vec<Result<Record>> = pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                let started = std::time::Instant::now();
                let record = match job.task {
                    Task::Peg => peg_job(&peg, &peg_demo, job, &encoder, set),
                    Task::Push => push_job(&push, &push_reference, job, &encoder, set),
                }
                .map(|mut r| {
                    r.wall_seconds = started.elapsed().as_secs_f64();
                    r
                });
                if record.is_err() {
                    failed.fetch_add(1, Ordering::Relaxed);
                }
                bar.inc(1);
                record
            })
            .collect()
    });
    bar.finish_and_clear();
    results.into_iter().collect()
}

fn frechet(adapted: Option<&Trajectory>, reference: &Trajectory) -> Result<f64> {
    let adapted = adapted.context("the run kept no trajectory")?;
    Ok(metrics::frechet(adapted, reference)?)
}

fn kind_of(job: &Job) -> &'static str {
    match job.optimiser {
        Optimiser::Fixed(_) => "random",
        _ => "tuned",
    }
}

fn peg_job(
    scenario: &PegScenario,
    demo: &Trajectory,
    job: &Job,
    encoder: &siamese::Encoder,
    set: SetKind,
) -> Result<Record> {
    let setting = &scenario.settings[job.setting];
    let run = sim::peg_run::run_setting(
        scenario,
        demo,
        setting,
        job.metric,
        &job.optimiser,
        Some(encoder),
        |_| {},
    )
    .with_context(|| format!("peg setting {}", setting.name))?;
    Ok(Record {
        task: Task::Peg,
        set,
        setting: setting.name.clone(),
        kind: kind_of(job).into(),
        metric: job.metric,
        optimizer: run.optimizer.clone(),
        theta: run.tuning.best_theta,
        success: run.outcome.success,
        class: run.outcome.class.name().into(),
        learned: run.learned_cost,
        baseline: run.mse_cost,
        frechet: frechet(run.adapted.as_ref(), demo)?,
        wall_seconds: 0.0,
    })
}

fn push_job(
    scenario: &PushScenario,
    reference: &lfd_core::gmr::Reference,
    job: &Job,
    encoder: &siamese::Encoder,
    set: SetKind,
) -> Result<Record> {
    let setting = &scenario.settings[job.setting];
    let run = sim::push_run::run_setting(
        scenario,
        reference,
        setting,
        job.metric,
        &job.optimiser,
        Some(encoder),
        |_| {},
    )
    .with_context(|| format!("push setting {}", setting.name))?;
    Ok(Record {
        task: Task::Push,
        set,
        setting: setting.name.clone(),
        kind: kind_of(job).into(),
        metric: job.metric,
        optimizer: run.optimizer.clone(),
        theta: run.tuning.best_theta,
        success: run.outcome.success,
        class: run.outcome.class.name().into(),
        learned: run.learned_cost,
        baseline: run.mle_cost,
        frechet: frechet(run.adapted.as_ref(), &reference.mean)?,
        wall_seconds: 0.0,
    })
}

fn rates(records: &[Record]) -> Vec<Rate> {
    let mut groups: BTreeMap<(Task, SetKind, &str, String), Vec<&Record>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.kind == "tuned") {
        groups
            .entry((r.task, r.set, r.metric.name(), r.optimizer.clone()))
            .or_default()
            .push(r);
    }
    groups
        .into_iter()
        .map(|((task, set, _, optimizer), rs)| {
            let successes = rs.iter().filter(|r| r.success).count();
            let mut classes = BTreeMap::new();
            for r in &rs {
                *classes.entry(r.class.clone()).or_insert(0) += 1;
            }
            let col = |f: &dyn Fn(&Record) -> Option<f64>| {
                median(&rs.iter().filter_map(|r| f(r)).collect::<Vec<_>>())
            };
            Rate {
                task,
                set,
                metric: rs[0].metric,
                optimizer,
                runs: rs.len(),
                successes,
                rate: successes as f64 / rs.len() as f64,
                wilson95: wilson_interval(successes, rs.len()),
                classes,
                median_learned: col(&|r| r.learned),
                median_baseline: col(&|r| Some(r.baseline)),
                median_wall_seconds: col(&|r| Some(r.wall_seconds)),
            }
        })
        .collect()
}

fn aucs(records: &[Record]) -> Vec<Auc> {
    let mut groups: BTreeMap<(Task, SetKind), Vec<&Record>> = BTreeMap::new();
    for r in records {
        groups.entry((r.task, r.set)).or_default().push(r);
    }
    let mut out = Vec::new();
    for ((task, set), rs) in groups {
        let success: Vec<bool> = rs.iter().map(|r| r.success).collect();
        let columns: [(&str, Vec<f64>); 3] = [
            (
                "learned",
                rs.iter().map(|r| r.learned.unwrap_or(f64::NAN)).collect(),
            ),
            (
                task.baseline().name(),
                rs.iter().map(|r| r.baseline).collect(),
            ),
            ("frechet", rs.iter().map(|r| r.frechet).collect()),
        ];
        for (name, costs) in columns {
            out.push(Auc {
                task,
                set,
                metric: name.into(),
                auc: auc_lower_is_positive(&costs, &success),
                successes: success.iter().filter(|s| **s).count(),
                failures: success.iter().filter(|s| !**s).count(),
            });
        }
    }
    out
}

fn load_floors(path: &Path) -> Result<Vec<Floor>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the floors file {}", path.display()))?;
    let file: FloorsFile =
        toml::from_str(&text).with_context(|| format!("{}: bad floors file", path.display()))?;
    for (i, f) in file.floor.iter().enumerate() {
        if !(0.0..=1.0).contains(&f.min_success) {
            bail!(
                "{}: floor[{i}].min_success must lie in [0, 1], got {}",
                path.display(),
                f.min_success
            );
        }
    }
    Ok(file.floor)
}

/// Every floor whose combination ran and fell below it, as a sentence.
fn check_floors(rates: &[Rate], floors: &[Floor]) -> Vec<String> {
    floors
        .iter()
        .filter_map(|f| {
            let rate = rates.iter().find(|r| {
                r.task == f.task
                    && r.set == f.set
                    && r.metric == f.metric
                    && r.optimizer == f.optimizer
            })?;
            (rate.rate < f.min_success).then(|| {
                format!(
                    "{} {} {} {}: {:.0} % < floor {:.0} %",
                    f.task.name(),
                    f.set.name(),
                    f.metric.name(),
                    f.optimizer,
                    100.0 * rate.rate,
                    100.0 * f.min_success
                )
            })
        })
        .collect()
}

fn markdown(rates: &[Rate], aucs: &[Auc], breaches: &[String]) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "# Scenario suite\n\n| task | set | metric | optimizer | runs | success | Wilson 95 % | failure classes | median learned | median MSE/MLE | median wall s |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rates {
        let classes: Vec<String> = r
            .classes
            .iter()
            .filter(|(c, _)| c.as_str() != "success")
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {:.0} % | [{:.0}, {:.0}] % | {} | {:.2} | {:.3e} | {:.2} |",
            r.task.name(),
            r.set.name(),
            r.metric.name(),
            r.optimizer,
            r.runs,
            100.0 * r.rate,
            100.0 * r.wilson95.0,
            100.0 * r.wilson95.1,
            if classes.is_empty() {
                "–".into()
            } else {
                classes.join(", ")
            },
            r.median_learned,
            r.median_baseline,
            r.median_wall_seconds
        );
    }
    s.push_str("\nROC AUC of each metric for predicting physical success (lower cost = success), over the tuned runs and the random-Theta runs:\n\n| task | set | metric | AUC | successes | failures |\n|---|---|---|---|---|---|\n");
    for a in aucs {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            a.task.name(),
            a.set.name(),
            a.metric,
            a.auc
                .map_or("– (one class only)".into(), |v| format!("{v:.2}")),
            a.successes,
            a.failures
        );
    }
    if breaches.is_empty() {
        s.push_str("\nAll floors met.\n");
    } else {
        s.push_str("\nBelow floor:\n");
        for b in breaches {
            let _ = writeln!(s, "- {b}");
        }
    }
    s
}

fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    lfd_core::io::write_atomic(path, bytes).with_context(|| format!("writing {}", path.display()))
}
