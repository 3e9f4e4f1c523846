//! `cargo xtask regress`: success rates of every task x metric x optimiser combination over a
//! randomised scenario set (`scenarios/suite.toml`), run in parallel, with Wilson intervals,
//! failure classes, median costs and wall times; the ROC AUC of each metric for predicting
//! physical success (over the tuned runs and runs at random `Theta`); committed floors
//! (`scenarios/floors.toml`) that make it exit non-zero when a rate falls below them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use lfd_core::gmr::Reference;
use lfd_core::{Theta, ThetaBounds, Trajectory, metrics};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sim::scenario::{PegScenario, PushScenario};
use sim::suite::{SetKind, Suite};
use sim::tuning::{Optimiser, learned_cost};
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
}

/// The two tasks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Task {
    /// Peg-in-hole.
    Peg,
    /// Pushing.
    Push,
}

impl Task {
    pub(crate) fn name(self) -> &'static str {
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

/// Which weights a learned-metric job tunes with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Weights {
    /// The letter-trained encoder, scored over the coordinate planes.
    Letters,
    /// The task's physics-labelled encoder.
    Physics,
}

impl Weights {
    fn name(self) -> &'static str {
        match self {
            Weights::Letters => "letters",
            Weights::Physics => "physics",
        }
    }
}

/// One unit of work.
#[derive(Clone, Debug)]
pub(crate) struct Job {
    pub(crate) task: Task,
    pub(crate) setting: usize,
    pub(crate) metric: MetricKind,
    pub(crate) weights: Weights,
    /// `bo`, `gd` or a fixed random `Theta`.
    pub(crate) optimiser: Optimiser,
}

/// What one job measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Record {
    task: Task,
    set: SetKind,
    setting: String,
    /// `tuned` or `random`.
    kind: String,
    metric: MetricKind,
    /// `letters` or `physics` for learned-metric jobs, `-` otherwise.
    weights: String,
    optimizer: String,
    theta: Theta,
    pub(crate) success: bool,
    class: String,
    /// Learned (letter and physics weights), baseline (MSE or MLE) and Fréchet costs of the
    /// executed trajectory.
    learned: Option<f64>,
    learned_physics: Option<f64>,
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
    /// `letters` or `physics` for the learned metric (default `letters`); ignored otherwise.
    #[serde(default = "letters_weights")]
    weights: String,
    optimizer: String,
    min_success: f64,
}

fn letters_weights() -> String {
    "letters".into()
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
    weights: String,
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

/// The drawn scenarios of one set, with what their runs compare against.
pub(crate) struct Scenarios {
    set: SetKind,
    peg: PegScenario,
    peg_demo: Trajectory,
    push: PushScenario,
    push_reference: Reference,
}

impl Scenarios {
    /// Draws `set` of `suite`.
    pub(crate) fn draw(suite: &Suite, set: SetKind) -> Result<Self> {
        let (peg, peg_demo) = suite.peg_scenario(set)?;
        let push = suite.push_scenario(set)?;
        let (_, push_reference) = sim::push_run::scenario_reference(&push)?;
        Ok(Scenarios {
            set,
            peg,
            peg_demo,
            push,
            push_reference,
        })
    }

    /// Number of settings of `task`.
    pub(crate) fn settings(&self, task: Task) -> usize {
        match task {
            Task::Peg => self.peg.settings.len(),
            Task::Push => self.push.settings.len(),
        }
    }

    /// What the metrics of `task` compare with: the demonstration or the GMR mean.
    pub(crate) fn reference(&self, task: Task) -> &Trajectory {
        match task {
            Task::Peg => &self.peg_demo,
            Task::Push => &self.push_reference.mean,
        }
    }
}

/// The letter encoder and, where trained, each task's physics-labelled encoder.
pub(crate) struct Encoders {
    letters: siamese::Encoder,
    peg_physics: Option<siamese::Encoder>,
    push_physics: Option<siamese::Encoder>,
}

impl Encoders {
    /// The letter weights (default: shipped) and the physics weights in `physics_dir`, if any.
    pub(crate) fn load(letters: Option<&Path>, physics_dir: Option<&Path>) -> Result<Self> {
        let (letters, _) = crate::models::load_encoder(letters, 2)?;
        let physics = |task: Task| -> Result<Option<siamese::Encoder>> {
            let Some(dir) = physics_dir else {
                return Ok(None);
            };
            let path = dir.join(physics_weights_name(task));
            if !path.exists() {
                return Ok(None);
            }
            Ok(Some(crate::models::load_encoder(Some(&path), 3)?.0))
        };
        Ok(Encoders {
            letters,
            peg_physics: physics(Task::Peg)?,
            push_physics: physics(Task::Push)?,
        })
    }

    fn physics(&self, task: Task) -> Option<&siamese::Encoder> {
        match task {
            Task::Peg => self.peg_physics.as_ref(),
            Task::Push => self.push_physics.as_ref(),
        }
    }

    fn get(&self, task: Task, weights: Weights) -> Option<&siamese::Encoder> {
        match weights {
            Weights::Letters => Some(&self.letters),
            Weights::Physics => self.physics(task),
        }
    }
}

/// File name of a task's physics-labelled weights.
pub(crate) fn physics_weights_name(task: Task) -> String {
    format!("{}-physics.safetensors", task.name())
}

/// `count` log-uniform random `Theta` in the default bounds for one setting, seeded.
pub(crate) fn random_thetas(seed: u64, task: Task, setting: usize, count: usize) -> Vec<Theta> {
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed ^ (setting as u64) << 8 ^ (task as u64) << 32 ^ 0x7e7a);
    let b = ThetaBounds::DEFAULT;
    let log_uniform =
        |rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)| rng.random_range(lo.ln()..=hi.ln()).exp();
    (0..count)
        .map(|_| {
            Theta::new(
                log_uniform(&mut rng, b.k_h),
                log_uniform(&mut rng, b.lambda),
            )
        })
        .collect()
}

fn run_jobs(args: &RegressArgs) -> Result<Vec<Record>> {
    let set = set_kind(args);
    let suite = Suite::load(&resolve(&args.suite))?;
    let encoders = Encoders::load(
        args.weights.as_deref(),
        Some(&resolve(&args.physics_weights)),
    )?;
    let scenarios = Scenarios::draw(&suite, set)?;
    let mut jobs = Vec::new();
    for task in [Task::Peg, Task::Push] {
        let mut learned = vec![(MetricKind::Learned, Weights::Letters)];
        if encoders.physics(task).is_some() {
            learned.push((MetricKind::Learned, Weights::Physics));
        }
        learned.push((task.baseline(), Weights::Letters));
        for setting in 0..scenarios.settings(task) {
            for &(metric, weights) in &learned {
                for opt in [OptimizerArg::Bo, OptimizerArg::Gd] {
                    jobs.push(Job {
                        task,
                        setting,
                        metric,
                        weights,
                        optimiser: optimiser_for(opt, None, suite.seed),
                    });
                }
            }
            for theta in random_thetas(suite.seed, task, setting, args.random_thetas) {
                jobs.push(Job {
                    task,
                    setting,
                    metric: MetricKind::Learned,
                    weights: Weights::Letters,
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
    let bar = progress(jobs.len(), false);
    bar.set_message(format!("regress {}", set.name()));
    let results = execute_all(&scenarios, &jobs, &encoders, args.jobs, &|| bar.inc(1))?;
    bar.finish_and_clear();
    Ok(results.into_iter().map(|e| e.record).collect())
}

/// One executed job.
pub(crate) struct Executed {
    /// What it measured.
    pub(crate) record: Record,
    /// The executed trajectory.
    pub(crate) adapted: Trajectory,
    /// Its outcome class.
    pub(crate) class: &'static str,
}

/// Runs `jobs` in parallel on `threads` workers (all cores by default), in job order; `tick`
/// after each.
pub(crate) fn execute_all(
    scenarios: &Scenarios,
    jobs: &[Job],
    encoders: &Encoders,
    threads: Option<usize>,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<Executed>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("starting the worker threads")?;
    let results: Vec<Result<Executed>> = pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                let out = execute(scenarios, job, encoders);
                tick();
                out
            })
            .collect()
    });
    results.into_iter().collect()
}

/// Tunes (or fixes) `Theta` for one job, executes it and scores it with every metric.
fn execute(scenarios: &Scenarios, job: &Job, encoders: &Encoders) -> Result<Executed> {
    let started = std::time::Instant::now();
    let encoder = encoders
        .get(job.task, job.weights)
        .context("no physics-labelled weights for this task")?;
    let (setting, optimizer, theta, success, class, baseline, tuned_learned, adapted) =
        match job.task {
            Task::Peg => {
                let setting = &scenarios.peg.settings[job.setting];
                let run = sim::peg_run::run_setting(
                    &scenarios.peg,
                    &scenarios.peg_demo,
                    setting,
                    job.metric,
                    &job.optimiser,
                    Some(encoder),
                    |_| {},
                )
                .with_context(|| format!("peg setting {}", setting.name))?;
                (
                    setting.name.clone(),
                    run.optimizer,
                    run.tuning.best_theta,
                    run.outcome.success,
                    run.outcome.class.name(),
                    run.mse_cost,
                    run.learned_cost,
                    run.adapted,
                )
            }
            Task::Push => {
                let setting = &scenarios.push.settings[job.setting];
                let run = sim::push_run::run_setting(
                    &scenarios.push,
                    &scenarios.push_reference,
                    setting,
                    job.metric,
                    &job.optimiser,
                    Some(encoder),
                    |_| {},
                )
                .with_context(|| format!("push setting {}", setting.name))?;
                (
                    setting.name.clone(),
                    run.optimizer,
                    run.tuning.best_theta,
                    run.outcome.success,
                    run.outcome.class.name(),
                    run.mle_cost,
                    run.learned_cost,
                    run.adapted,
                )
            }
        };
    let adapted = adapted.context("the run kept no trajectory")?;
    let reference = scenarios.reference(job.task);
    // The run already scored the trajectory with the job's own weights; score it with the other.
    let (learned, learned_physics) = match job.weights {
        Weights::Letters => (
            tuned_learned,
            learned_cost(encoders.physics(job.task), reference, &adapted)?,
        ),
        Weights::Physics => (
            learned_cost(Some(&encoders.letters), reference, &adapted)?,
            tuned_learned,
        ),
    };
    let record = Record {
        task: job.task,
        set: scenarios.set,
        setting,
        kind: match job.optimiser {
            Optimiser::Fixed(_) => "random".into(),
            _ => "tuned".into(),
        },
        metric: job.metric,
        weights: if job.metric == MetricKind::Learned {
            job.weights.name().into()
        } else {
            "-".into()
        },
        optimizer,
        theta,
        success,
        class: class.into(),
        learned,
        learned_physics,
        baseline,
        frechet: metrics::frechet(&adapted, reference)?,
        wall_seconds: started.elapsed().as_secs_f64(),
    };
    Ok(Executed {
        record,
        adapted,
        class,
    })
}

fn rates(records: &[Record]) -> Vec<Rate> {
    let mut groups: BTreeMap<(Task, SetKind, &str, &str, String), Vec<&Record>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.kind == "tuned") {
        groups
            .entry((
                r.task,
                r.set,
                r.metric.name(),
                &r.weights,
                r.optimizer.clone(),
            ))
            .or_default()
            .push(r);
    }
    groups
        .into_iter()
        .map(|((task, set, _, weights, optimizer), rs)| {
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
                weights: weights.to_string(),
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
        let mut columns: Vec<(&str, Vec<f64>)> = vec![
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
        if rs.iter().all(|r| r.learned_physics.is_some()) {
            let physics = rs.iter().filter_map(|r| r.learned_physics).collect();
            columns.insert(1, ("learned (physics)", physics));
        }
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
                    && (r.metric != MetricKind::Learned || r.weights == f.weights)
                    && r.optimizer == f.optimizer
            })?;
            (rate.rate < f.min_success).then(|| {
                format!(
                    "{} {} {} {}: {:.0} % < floor {:.0} %",
                    f.task.name(),
                    f.set.name(),
                    metric_label(rate.metric, &rate.weights),
                    f.optimizer,
                    100.0 * rate.rate,
                    100.0 * f.min_success
                )
            })
        })
        .collect()
}

/// `learned`, `learned (physics)`, `mse` …
fn metric_label(metric: MetricKind, weights: &str) -> String {
    if metric == MetricKind::Learned && weights == "physics" {
        "learned (physics)".into()
    } else {
        metric.name().into()
    }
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
            metric_label(r.metric, &r.weights),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn rate(weights: &str, value: f64) -> Rate {
        Rate {
            task: Task::Peg,
            set: SetKind::Quick,
            metric: MetricKind::Learned,
            weights: weights.into(),
            optimizer: "gd".into(),
            runs: 10,
            successes: (10.0 * value) as usize,
            rate: value,
            wilson95: (0.0, 1.0),
            classes: BTreeMap::new(),
            median_learned: 0.0,
            median_baseline: 0.0,
            median_wall_seconds: 0.0,
        }
    }

    fn floor(weights: &str, min_success: f64) -> Floor {
        Floor {
            task: Task::Peg,
            set: SetKind::Quick,
            metric: MetricKind::Learned,
            weights: weights.into(),
            optimizer: "gd".into(),
            min_success,
        }
    }

    #[test]
    fn a_floor_checks_the_rate_of_its_own_weights() {
        let rates = [rate("letters", 0.0), rate("physics", 1.0)];
        assert!(check_floors(&rates, &[floor("physics", 0.8)]).is_empty());
        let breaches = check_floors(&rates, &[floor("letters", 0.5)]);
        assert_eq!(breaches.len(), 1, "{breaches:?}");
        assert!(breaches[0].contains("0 % < floor 50 %"), "{breaches:?}");
    }
}
