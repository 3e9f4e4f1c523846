//! `cargo xtask regress`: success rates of every task x metric x optimiser combination over a
//! randomised scenario set (`scenarios/suite.toml`), run in parallel, with Wilson intervals,
//! failure classes, median costs and wall times; the ROC AUC of each metric for predicting
//! physical success (over the tuned runs and runs at random `Theta`); committed floors
//! (`scenarios/floors.toml`) that make it exit non-zero when a rate falls below them.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use lfd_core::{Theta, ThetaBounds, Trajectory, metrics};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sim::peg_run::PegDemo;
use sim::perturbation::Perturbation;
use sim::push_run::PushReference;
use sim::scenario::{PegScenario, PushScenario};
use sim::suite::{SetKind, Suite};
use sim::task_frame::FrameChoice;
use sim::tuning::{Optimiser, Plan, learned_cost, reference_plans};
use tuner::MetricKind;

use crate::simulate::{FrameArg, OptimizerArg, optimiser_for, progress, resolve};
use crate::stats::{auc_lower_is_positive, mcnemar_exact, median, wilson_interval};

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
    /// `target/regress/<set>-<frames>[-shard-I-of-N].jsonl`).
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
    pub(crate) frame: FrameChoice,
    pub(crate) metric: MetricKind,
    pub(crate) weights: Weights,
    /// `bo`, `gd`, a fixed `Theta` or the shape-preserving map.
    pub(crate) plan: Plan,
    /// What the record says the job was.
    pub(crate) kind: JobKind,
    /// Faults the job's scene runs under.
    pub(crate) perturbation: Perturbation,
}

/// Why a job runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum JobKind {
    /// A metric tuned `Theta`: the rates.
    Tuned,
    /// A random `Theta`: the AUCs.
    Random,
    /// A reference no metric chose (shape-preserving map, reference grid): the ceiling.
    Reference,
    /// A tuned job executed under a declared perturbation (`--perturb`): robustness.
    Perturbed,
}

impl JobKind {
    fn name(self) -> &'static str {
        match self {
            JobKind::Tuned => "tuned",
            JobKind::Random => "random",
            JobKind::Reference => "reference",
            JobKind::Perturbed => "perturbed",
        }
    }
}

/// What one job measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Record {
    task: Task,
    set: SetKind,
    setting: String,
    /// The coordinates the primitive adapted in.
    #[serde(default = "world_frame")]
    frame: FrameChoice,
    /// `tuned`, `random` or `reference`.
    kind: String,
    metric: MetricKind,
    /// `letters` or `physics` for learned-metric jobs, `-` otherwise.
    weights: String,
    /// `bo`, `gd`, `fixed` or `shape_map`.
    optimizer: String,
    /// The executed `Theta` (none for the shape-preserving map).
    theta: Option<Theta>,
    pub(crate) success: bool,
    class: String,
    /// How far the task ended from its goal (m): peg, the tip's lateral distance from the hole's
    /// axis at its top; push, the block's final distance from the target.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    task_error: Option<f64>,
    /// Push: distance of the executed path from the contact via-point (m).
    #[serde(default)]
    via_error: Option<f64>,
    /// The perturbation the scene ran under (absent: nominal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    perturbation: Option<String>,
    /// Learned (letter and physics weights), baseline (MSE or MLE) and Fréchet costs of the
    /// executed trajectory.
    learned: Option<f64>,
    learned_physics: Option<f64>,
    baseline: f64,
    frechet: f64,
    wall_seconds: f64,
}

/// Records written before task frames existed adapted in the world.
fn world_frame() -> FrameChoice {
    FrameChoice::World
}

/// A success-rate floor.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct Floor {
    task: Task,
    set: SetKind,
    /// The coordinates the floor's runs adapt in (default `task`).
    #[serde(default)]
    frame: FrameChoice,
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

/// Success of one combination under each declared perturbation, beside its nominal rate.
#[derive(Clone, Debug, Serialize)]
struct Robustness {
    task: Task,
    set: SetKind,
    frame: FrameChoice,
    metric: MetricKind,
    weights: String,
    optimizer: String,
    nominal_successes: usize,
    nominal_runs: usize,
    /// Median task error of the nominal runs (m).
    nominal_median_task_error: f64,
    /// Per perturbation (by name, in the declared order): successes and runs.
    perturbed: Vec<PerturbedRate>,
}

/// Successes under one perturbation.
#[derive(Clone, Debug, Serialize)]
struct PerturbedRate {
    perturbation: String,
    successes: usize,
    runs: usize,
    /// Median task error (m): the peg's lateral error at the hole, the block's distance from
    /// its target.
    median_task_error: f64,
}

/// Success rate of one combination.
#[derive(Clone, Debug, Serialize)]
struct Rate {
    task: Task,
    set: SetKind,
    frame: FrameChoice,
    metric: MetricKind,
    weights: String,
    optimizer: String,
    runs: usize,
    successes: usize,
    rate: f64,
    wilson95: (f64, f64),
    /// Runs and successes on the attainable settings only.
    attainable_runs: usize,
    attainable_successes: usize,
    classes: BTreeMap<String, usize>,
    median_learned: f64,
    median_baseline: f64,
    /// Push: median distance from the contact via-point (m); NaN for the peg.
    median_via_error: f64,
    median_wall_seconds: f64,
}

/// How many settings of one task, set and frame some reference succeeded on.
#[derive(Clone, Debug, Serialize)]
struct Ceiling {
    task: Task,
    set: SetKind,
    frame: FrameChoice,
    settings: usize,
    attainable: usize,
    /// Settings the shape-preserving map alone succeeded on.
    shape_map: usize,
    /// Successes among the reference grid's runs, and the runs.
    grid_successes: usize,
    grid_runs: usize,
}

/// Learned against the task's classic metric on the same settings (same optimiser, letter
/// weights): McNemar's exact test on the discordant pairs.
#[derive(Clone, Debug, Serialize)]
struct Separation {
    task: Task,
    set: SetKind,
    frame: FrameChoice,
    optimizer: String,
    baseline: MetricKind,
    pairs: usize,
    learned_successes: usize,
    baseline_successes: usize,
    /// Settings only the learned metric solved, and only the baseline.
    only_learned: usize,
    only_baseline: usize,
    p_value: f64,
}

/// ROC AUC of one metric on one task.
#[derive(Clone, Debug, Serialize)]
struct Auc {
    task: Task,
    set: SetKind,
    frame: FrameChoice,
    metric: String,
    auc: Option<f64>,
    successes: usize,
    failures: usize,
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
    let attainable = attainable_settings(&records);
    let rates = rates(&records, &attainable);
    let ceilings = ceilings(&records, &attainable);
    let separations = separations(&records);
    let aucs = aucs(&records);
    let robustness = robustness(&records);
    let floors = load_floors(&resolve(&args.floors))?;
    let breaches = check_floors(&rates, &floors);
    let mut report = markdown(&rates, &ceilings, &separations, &aucs, &breaches);
    report.push_str(&robustness_markdown(&robustness));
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

/// The drawn scenarios of one set, with what their runs compare against in each frame.
pub(crate) struct Scenarios {
    set: SetKind,
    peg: PegScenario,
    push: PushScenario,
    /// Per frame drawn: the peg demonstration and the pushing reference in its coordinates.
    frames: Vec<(FrameChoice, PegDemo, PushReference)>,
}

impl Scenarios {
    /// Draws `set` of `suite`, with the demonstrations in each of `frames`.
    pub(crate) fn draw(suite: &Suite, set: SetKind, frames: &[FrameChoice]) -> Result<Self> {
        let (peg, peg_demo) = suite.peg_scenario(set)?;
        let push = suite.push_scenario(set)?;
        let frames = frames
            .iter()
            .map(|&f| {
                Ok((
                    f,
                    PegDemo::new(&peg, &peg_demo, f)?,
                    PushReference::new(&push, f)?,
                ))
            })
            .collect::<Result<_>>()?;
        Ok(Scenarios {
            set,
            peg,
            push,
            frames,
        })
    }

    /// Number of settings of `task`.
    pub(crate) fn settings(&self, task: Task) -> usize {
        match task {
            Task::Peg => self.peg.settings.len(),
            Task::Push => self.push.settings.len(),
        }
    }

    fn frame(&self, frame: FrameChoice) -> Result<&(FrameChoice, PegDemo, PushReference)> {
        self.frames
            .iter()
            .find(|f| f.0 == frame)
            .with_context(|| format!("the {} frame was not drawn", frame.name()))
    }

    /// What the metrics of `task` compare with in `frame`: the demonstration or the GMR mean.
    pub(crate) fn reference(&self, task: Task, frame: FrameChoice) -> Result<&Trajectory> {
        let (_, peg, push) = self.frame(frame)?;
        Ok(match task {
            Task::Peg => &peg.demo,
            Task::Push => &push.reference.mean,
        })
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
    let mut frames: Vec<FrameChoice> = args.frame.iter().map(|f| f.choice()).collect();
    frames.dedup();
    let scenarios = Scenarios::draw(&suite, set, &frames)?;
    let references = reference_plans();
    let mut jobs = Vec::new();
    for &frame in &frames {
        for task in [Task::Peg, Task::Push] {
            let mut learned = vec![(MetricKind::Learned, Weights::Letters)];
            if encoders.physics(task).is_some() {
                learned.push((MetricKind::Learned, Weights::Physics));
            }
            learned.push((task.baseline(), Weights::Letters));
            for setting in 0..scenarios.settings(task) {
                let job = |metric, weights, plan, kind| Job {
                    task,
                    setting,
                    frame,
                    metric,
                    weights,
                    plan,
                    kind,
                    perturbation: Perturbation::NONE,
                };
                for &(metric, weights) in &learned {
                    for opt in [OptimizerArg::Bo, OptimizerArg::Gd] {
                        let plan = Plan::Adapt(optimiser_for(opt, None, suite.seed));
                        jobs.push(job(metric, weights, plan, JobKind::Tuned));
                        if args.perturb {
                            for perturbation in sim::perturbation::declared(suite.seed) {
                                jobs.push(Job {
                                    perturbation,
                                    ..job(metric, weights, plan, JobKind::Perturbed)
                                });
                            }
                        }
                    }
                }
                for theta in random_thetas(suite.seed, task, setting, args.random_thetas) {
                    let plan = Plan::Adapt(Optimiser::Fixed(theta));
                    jobs.push(job(
                        MetricKind::Learned,
                        Weights::Letters,
                        plan,
                        JobKind::Random,
                    ));
                }
                for plan in &references {
                    jobs.push(job(
                        MetricKind::Learned,
                        Weights::Letters,
                        *plan,
                        JobKind::Reference,
                    ));
                }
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
    let fingerprint = crate::journal::fingerprint(
        std::iter::once(run.as_str()).chain(keys.iter().map(String::as_str)),
    );
    let (journal, mut finished) = match &args.resume {
        Some(path) => crate::journal::Journal::resume::<Record>(path, &fingerprint)?,
        None => {
            let path = args
                .journal
                .clone()
                .unwrap_or_else(|| default_journal(args, set, &frames));
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
            }
            let journal = crate::journal::Journal::create(&path, &run, &fingerprint, jobs.len())?;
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
    let results = execute_all(
        &scenarios,
        &pending_jobs,
        &encoders,
        args.jobs,
        &|k, executed| {
            bar.inc(1);
            journal.append(&keys[pending[k]], &executed.record)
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
    let mut name = format!(
        "{}-{}",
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

/// One executed job.
pub(crate) struct Executed {
    /// What it measured.
    pub(crate) record: Record,
    /// The executed trajectory in the coordinates it was adapted in.
    pub(crate) adapted: Trajectory,
    /// Its outcome class.
    pub(crate) class: &'static str,
}

/// Runs `jobs` in parallel on `threads` workers (all cores by default), in job order; `done`
/// with each job's index and result as it finishes.
pub(crate) fn execute_all(
    scenarios: &Scenarios,
    jobs: &[Job],
    encoders: &Encoders,
    threads: Option<usize>,
    done: &(dyn Fn(usize, &Executed) -> Result<()> + Sync),
) -> Result<Vec<Executed>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("starting the worker threads")?;
    let results: Vec<Result<Executed>> = pool.install(|| {
        jobs.par_iter()
            .enumerate()
            .map(|(k, job)| {
                let executed = execute(scenarios, job, encoders)?;
                done(k, &executed)?;
                Ok(executed)
            })
            .collect()
    });
    results.into_iter().collect()
}

/// Adapts as one job says, executes it and scores it with every metric.
fn execute(scenarios: &Scenarios, job: &Job, encoders: &Encoders) -> Result<Executed> {
    let started = std::time::Instant::now();
    let encoder = encoders
        .get(job.task, job.weights)
        .context("no physics-labelled weights for this task")?;
    let (_, peg_demo, push_reference) = scenarios.frame(job.frame)?;
    let (
        setting,
        optimizer,
        tuning,
        success,
        class,
        task_error,
        baseline,
        tuned_learned,
        via_error,
        adapted,
    ) = match job.task {
        Task::Peg => {
            let setting = &scenarios.peg.settings[job.setting];
            let scenario = sim::scenario::PegScenario {
                perturbation: job.perturbation,
                ..scenarios.peg.clone()
            };
            let run = sim::peg_run::run_setting(
                &scenario,
                peg_demo,
                setting,
                job.metric,
                &job.plan,
                Some(encoder),
                |_| {},
            )
            .with_context(|| format!("peg setting {}", setting.name))?;
            (
                setting.name.clone(),
                run.optimizer,
                run.tuning,
                run.outcome.success,
                run.outcome.class.name(),
                run.outcome.lateral_error,
                run.mse_cost,
                run.learned_cost,
                None,
                run.adapted_in_frame,
            )
        }
        Task::Push => {
            let setting = &scenarios.push.settings[job.setting];
            let scenario = sim::scenario::PushScenario {
                perturbation: job.perturbation,
                ..scenarios.push.clone()
            };
            let run = sim::push_run::run_setting(
                &scenario,
                push_reference,
                setting,
                job.metric,
                &job.plan,
                Some(encoder),
                |_| {},
            )
            .with_context(|| format!("push setting {}", setting.name))?;
            (
                setting.name.clone(),
                run.optimizer,
                run.tuning,
                run.outcome.success,
                run.outcome.class.name(),
                run.outcome.target_error,
                run.mle_cost,
                run.learned_cost,
                run.constraint_errors.via.first().copied(),
                run.adapted_in_frame,
            )
        }
    };
    let adapted = adapted.context("the run kept no trajectory")?;
    let reference = scenarios.reference(job.task, job.frame)?;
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
        frame: job.frame,
        kind: job.kind.name().into(),
        metric: job.metric,
        weights: if job.metric == MetricKind::Learned {
            job.weights.name().into()
        } else {
            "-".into()
        },
        optimizer,
        theta: tuning.map(|t| t.best_theta),
        success,
        class: class.into(),
        task_error: task_error.is_finite().then_some(task_error),
        via_error,
        perturbation: (!job.perturbation.is_none()).then(|| job.perturbation.name()),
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

/// Success per combination under each perturbation (tuned jobs beside their perturbed
/// executions); empty without `--perturb`.
fn robustness(records: &[Record]) -> Vec<Robustness> {
    type Key = (Task, SetKind, FrameChoice, &'static str, String, String);
    let mut groups: BTreeMap<Key, Vec<&Record>> = BTreeMap::new();
    for r in records
        .iter()
        .filter(|r| r.kind == JobKind::Tuned.name() || r.kind == JobKind::Perturbed.name())
    {
        let key = (
            r.task,
            r.set,
            r.frame,
            r.metric.name(),
            r.weights.clone(),
            r.optimizer.clone(),
        );
        groups.entry(key).or_default().push(r);
    }
    groups
        .into_values()
        .filter(|rs| rs.iter().any(|r| r.perturbation.is_some()))
        .map(|rs| {
            let count = |name: Option<&str>| {
                let of: Vec<_> = rs
                    .iter()
                    .filter(|r| r.perturbation.as_deref() == name)
                    .collect();
                let errors: Vec<f64> = of.iter().filter_map(|r| r.task_error).collect();
                (
                    of.iter().filter(|r| r.success).count(),
                    of.len(),
                    median(&errors),
                )
            };
            let (nominal_successes, nominal_runs, nominal_median_task_error) = count(None);
            let mut names: Vec<&str> = Vec::new();
            for r in &rs {
                if let Some(name) = r.perturbation.as_deref()
                    && !names.contains(&name)
                {
                    names.push(name);
                }
            }
            let perturbed = names
                .into_iter()
                .map(|name| {
                    let (successes, runs, median_task_error) = count(Some(name));
                    PerturbedRate {
                        perturbation: name.to_string(),
                        successes,
                        runs,
                        median_task_error,
                    }
                })
                .collect();
            let r = rs[0];
            Robustness {
                task: r.task,
                set: r.set,
                frame: r.frame,
                metric: r.metric,
                weights: r.weights.clone(),
                optimizer: r.optimizer.clone(),
                nominal_successes,
                nominal_runs,
                nominal_median_task_error,
                perturbed,
            }
        })
        .collect()
}

/// The perturbation table, or nothing without perturbed runs.
fn robustness_markdown(rows: &[Robustness]) -> String {
    use std::fmt::Write as _;
    let Some(first) = rows.first() else {
        return String::new();
    };
    let mut s = String::from(
        "\n## Under perturbations\n\nThe tuned adaptations executed again with faults the controller's model does not know; successes of runs (median task error in mm: the peg's lateral error at the hole, the block's distance from its target).\n\n| task | set | frame | metric | optimizer | nominal |",
    );
    for p in &first.perturbed {
        let _ = write!(s, " {} |", p.perturbation);
    }
    s.push_str("\n|---|---|---|---|---|---|");
    s.push_str(&"---|".repeat(first.perturbed.len()));
    s.push('\n');
    for r in rows {
        let metric = if r.weights == Weights::Physics.name() {
            format!("{} (physics)", r.metric.name())
        } else {
            r.metric.name().to_string()
        };
        let _ = write!(
            s,
            "| {} | {} | {} | {metric} | {} | {}/{} ({:.1}) |",
            r.task.name(),
            r.set.name(),
            r.frame.name(),
            r.optimizer,
            r.nominal_successes,
            r.nominal_runs,
            r.nominal_median_task_error * 1e3
        );
        for p in &r.perturbed {
            let _ = write!(
                s,
                " {}/{} ({:.1}) |",
                p.successes,
                p.runs,
                p.median_task_error * 1e3
            );
        }
        s.push('\n');
    }
    s
}

/// A setting of one task, set and frame.
type SettingKey = (Task, SetKind, FrameChoice, String);

/// The settings on which some reference (shape-preserving map or reference grid) succeeded.
fn attainable_settings(records: &[Record]) -> std::collections::BTreeSet<SettingKey> {
    records
        .iter()
        .filter(|r| r.kind == JobKind::Reference.name() && r.success)
        .map(|r| (r.task, r.set, r.frame, r.setting.clone()))
        .collect()
}

fn rates(records: &[Record], attainable: &std::collections::BTreeSet<SettingKey>) -> Vec<Rate> {
    type Key<'a> = (Task, SetKind, FrameChoice, &'a str, &'a str, String);
    let mut groups: BTreeMap<Key, Vec<&Record>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.kind == JobKind::Tuned.name()) {
        groups
            .entry((
                r.task,
                r.set,
                r.frame,
                r.metric.name(),
                &r.weights,
                r.optimizer.clone(),
            ))
            .or_default()
            .push(r);
    }
    groups
        .into_iter()
        .map(|((task, set, frame, _, weights, optimizer), rs)| {
            let successes = rs.iter().filter(|r| r.success).count();
            let on_attainable: Vec<&&Record> = rs
                .iter()
                .filter(|r| attainable.contains(&(r.task, r.set, r.frame, r.setting.clone())))
                .collect();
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
                frame,
                metric: rs[0].metric,
                weights: weights.to_string(),
                optimizer,
                runs: rs.len(),
                successes,
                rate: successes as f64 / rs.len() as f64,
                wilson95: wilson_interval(successes, rs.len()),
                attainable_runs: on_attainable.len(),
                attainable_successes: on_attainable.iter().filter(|r| r.success).count(),
                classes,
                median_learned: col(&|r| r.learned),
                median_baseline: col(&|r| Some(r.baseline)),
                median_via_error: col(&|r| r.via_error),
                median_wall_seconds: col(&|r| Some(r.wall_seconds)),
            }
        })
        .collect()
}

/// Per task, set and frame: how many settings are attainable, and what the references did.
fn ceilings(
    records: &[Record],
    attainable: &std::collections::BTreeSet<SettingKey>,
) -> Vec<Ceiling> {
    let mut groups: BTreeMap<(Task, SetKind, FrameChoice), Vec<&Record>> = BTreeMap::new();
    for r in records
        .iter()
        .filter(|r| r.kind == JobKind::Reference.name())
    {
        groups.entry((r.task, r.set, r.frame)).or_default().push(r);
    }
    groups
        .into_iter()
        .map(|((task, set, frame), rs)| {
            let settings: std::collections::BTreeSet<&str> =
                rs.iter().map(|r| r.setting.as_str()).collect();
            let grid: Vec<&&Record> = rs.iter().filter(|r| r.optimizer != "shape_map").collect();
            Ceiling {
                task,
                set,
                frame,
                settings: settings.len(),
                attainable: settings
                    .iter()
                    .filter(|s| attainable.contains(&(task, set, frame, s.to_string())))
                    .count(),
                shape_map: rs
                    .iter()
                    .filter(|r| r.optimizer == "shape_map" && r.success)
                    .count(),
                grid_successes: grid.iter().filter(|r| r.success).count(),
                grid_runs: grid.len(),
            }
        })
        .collect()
}

/// Per task, set, frame and optimiser: the learned metric (letter weights) against the task's
/// classic metric, paired by setting.
fn separations(records: &[Record]) -> Vec<Separation> {
    type Key = (Task, SetKind, FrameChoice, String);
    let mut learned: BTreeMap<Key, BTreeMap<&str, bool>> = BTreeMap::new();
    let mut baseline: BTreeMap<Key, BTreeMap<&str, bool>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.kind == JobKind::Tuned.name()) {
        let key = (r.task, r.set, r.frame, r.optimizer.clone());
        if r.metric == MetricKind::Learned && r.weights == Weights::Letters.name() {
            learned
                .entry(key)
                .or_default()
                .insert(&r.setting, r.success);
        } else if r.metric == r.task.baseline() {
            baseline
                .entry(key)
                .or_default()
                .insert(&r.setting, r.success);
        }
    }
    learned
        .into_iter()
        .filter_map(|(key, mine)| {
            let theirs = baseline.get(&key)?;
            let pairs: Vec<(bool, bool)> = mine
                .iter()
                .filter_map(|(s, ok)| Some((*ok, *theirs.get(s)?)))
                .collect();
            let only_learned = pairs.iter().filter(|p| p.0 && !p.1).count();
            let only_baseline = pairs.iter().filter(|p| !p.0 && p.1).count();
            let (task, set, frame, optimizer) = key;
            Some(Separation {
                task,
                set,
                frame,
                optimizer,
                baseline: task.baseline(),
                pairs: pairs.len(),
                learned_successes: pairs.iter().filter(|p| p.0).count(),
                baseline_successes: pairs.iter().filter(|p| p.1).count(),
                only_learned,
                only_baseline,
                p_value: mcnemar_exact(only_learned, only_baseline),
            })
        })
        .collect()
}

fn aucs(records: &[Record]) -> Vec<Auc> {
    let mut groups: BTreeMap<(Task, SetKind, FrameChoice), Vec<&Record>> = BTreeMap::new();
    // The references are not a metric's choice, and the grid would weigh them heavily: the AUC
    // stays over tuned and random-Theta runs.
    for r in records
        .iter()
        .filter(|r| r.kind == JobKind::Tuned.name() || r.kind == JobKind::Random.name())
    {
        groups.entry((r.task, r.set, r.frame)).or_default().push(r);
    }
    let mut out = Vec::new();
    for ((task, set, frame), rs) in groups {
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
                frame,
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
                    && r.frame == f.frame
                    && r.metric == f.metric
                    && (r.metric != MetricKind::Learned || r.weights == f.weights)
                    && r.optimizer == f.optimizer
            })?;
            (rate.rate < f.min_success).then(|| {
                format!(
                    "{} {} {} {} {}: {:.0} % < floor {:.0} %",
                    f.task.name(),
                    f.set.name(),
                    f.frame.name(),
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

fn markdown(
    rates: &[Rate],
    ceilings: &[Ceiling],
    separations: &[Separation],
    aucs: &[Auc],
    breaches: &[String],
) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "# Scenario suite\n\nAttainable settings: some reference that no metric chose (the demonstration's shape-preserving map, or one of a fixed 5 x 5 log grid of Theta) succeeded there.\n\n| task | set | frame | settings | attainable | shape map succeeds | grid successes |\n|---|---|---|---|---|---|---|\n",
    );
    for c in ceilings {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} ({:.0} %) | {} | {}/{} |",
            c.task.name(),
            c.set.name(),
            c.frame.name(),
            c.settings,
            c.attainable,
            100.0 * c.attainable as f64 / c.settings.max(1) as f64,
            c.shape_map,
            c.grid_successes,
            c.grid_runs
        );
    }
    s.push_str(
        "\n| task | set | frame | metric | optimizer | runs | success | Wilson 95 % | on attainable | failure classes | median learned | median MSE/MLE | median via mm | median wall s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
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
            "| {} | {} | {} | {} | {} | {} | {:.0} % | [{:.0}, {:.0}] % | {}/{} | {} | {:.2} | {:.3e} | {} | {:.2} |",
            r.task.name(),
            r.set.name(),
            r.frame.name(),
            metric_label(r.metric, &r.weights),
            r.optimizer,
            r.runs,
            100.0 * r.rate,
            100.0 * r.wilson95.0,
            100.0 * r.wilson95.1,
            r.attainable_successes,
            r.attainable_runs,
            if classes.is_empty() {
                "–".into()
            } else {
                classes.join(", ")
            },
            r.median_learned,
            r.median_baseline,
            if r.median_via_error.is_nan() {
                "–".into()
            } else {
                format!("{:.1}", 1e3 * r.median_via_error)
            },
            r.median_wall_seconds
        );
    }
    if !separations.is_empty() {
        s.push_str("\nDoes the learned metric (letter weights) solve settings its classic rival does not? McNemar's exact test on the settings only one of them solved:\n\n");
        for p in separations {
            let verdict = if p.p_value < 0.05 && p.only_learned > p.only_baseline {
                "the learned metric is better (p < 0.05)"
            } else if p.p_value < 0.05 {
                "the classic metric is better (p < 0.05)"
            } else {
                "no significant difference"
            };
            let _ = writeln!(
                s,
                "- {} {} {} {}: learned {}/{} vs {} {}/{}; only learned {}, only {} {}; p = {}: {verdict}",
                p.task.name(),
                p.set.name(),
                p.frame.name(),
                p.optimizer,
                p.learned_successes,
                p.pairs,
                p.baseline.name(),
                p.baseline_successes,
                p.pairs,
                p.only_learned,
                p.baseline.name(),
                p.only_baseline,
                if p.p_value < 1e-3 {
                    format!("{:.1e}", p.p_value)
                } else {
                    format!("{:.3}", p.p_value)
                }
            );
        }
    }
    s.push_str("\nROC AUC of each metric for predicting physical success (lower cost = success), over the tuned runs and the random-Theta runs:\n\n| task | set | frame | metric | AUC | successes | failures |\n|---|---|---|---|---|---|---|\n");
    for a in aucs {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            a.task.name(),
            a.set.name(),
            a.frame.name(),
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

fn write_output_file(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    lfd_core::io::write_output(path, bytes).with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rate(weights: &str, value: f64) -> Rate {
        Rate {
            task: Task::Peg,
            set: SetKind::Quick,
            frame: FrameChoice::Task,
            metric: MetricKind::Learned,
            weights: weights.into(),
            optimizer: "gd".into(),
            runs: 10,
            successes: (10.0 * value) as usize,
            rate: value,
            wilson95: (0.0, 1.0),
            attainable_runs: 10,
            attainable_successes: (10.0 * value) as usize,
            classes: BTreeMap::new(),
            median_learned: 0.0,
            median_baseline: 0.0,
            median_via_error: f64::NAN,
            median_wall_seconds: 0.0,
        }
    }

    fn floor(weights: &str, min_success: f64) -> Floor {
        Floor {
            task: Task::Peg,
            set: SetKind::Quick,
            frame: FrameChoice::Task,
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
