//! `cargo xtask train letters`: triplets, training, validation and extrapolation accuracy,
//! weights with metadata.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use harness::letter_training::{
    LetterRecipe, LetterTraining, TrainedLetters, TrainingEvent, letter_split,
    read_training_folder, train_letters,
};
use siamese::HELDOUT_LETTERS;
use siamese::triplets::DemoSource;
use viz::progress::EpochBar;

/// Default location of the shipped letter encoder.
pub const LETTERS_WEIGHTS: &str = "assets/models/letters.safetensors";

/// Flags of `cargo xtask train`.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// The task: `letters` (generation labels), `peg` or `push` (with `--labels physics`).
    pub task: String,
    /// Where labels come from: `generation` (letters) or `physics` (peg, push: executed in
    /// simulation, success or failure).
    #[arg(long, default_value = "generation")]
    pub labels: String,
    /// Seed of triplets, initialisation and shuffling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Where to write the weights (a `.json` metadata file goes beside them); default
    /// `assets/models/letters.safetensors` or `assets/models/<task>-physics.safetensors`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Suite file the physics-labelled settings are drawn from (its `training` set).
    #[arg(long, default_value = "scenarios/suite.toml")]
    pub suite: PathBuf,
    /// Random `Theta` executed per setting (physics labels).
    #[arg(long, default_value_t = 12)]
    pub thetas: usize,
    /// At most this many (success, failure) pairs per setting (physics labels).
    #[arg(long, default_value_t = 20)]
    pub pairs_per_setting: usize,
    /// Training triplets.
    #[arg(long, default_value_t = 60000)]
    pub triplets: usize,
    /// Upper bound on epochs (early stopping usually ends sooner).
    #[arg(long, default_value_t = 20)]
    pub epochs: usize,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Encoders trained (letters), member `k` from seed `seed + k` (its triplets,
    /// initialisation and shuffling; validation and extrapolation sets are shared) and saved as
    /// one ensemble whose embedding is the members' end to end.
    #[arg(long, default_value_t = 1)]
    pub members: usize,
    /// Letters: a recipe file (TOML) departing from the shipped recipe; the measured variants
    /// are in docs/research/recipes/. Fields: `dmp_pairs`, `blend_pairs`, `gmr_anchors`,
    /// `endpoint_warps`, `shrunk`, `kmp_lost`, `kmp_collapse`, `dmp_negatives`, `frame`, `accelerations`,
    /// `max_map_scale`, `average_epochs`, `positive_pull`.
    #[arg(long)]
    pub recipe: Option<PathBuf>,
    /// Peg and push: the coordinates the executed adaptations are made and encoded in, `task`
    /// (the default) or `world`.
    #[arg(long, value_enum)]
    pub frame: Option<sim::task_frame::FrameChoice>,
    /// Train on recorded letters instead of the project's handwriting: a folder with one file
    /// per letter named by it (`A.mat`, `B.csv`, …; 2-D, at least two demonstrations each).
    /// A and G must be among them: they are held out for validation.
    #[arg(long)]
    pub demos: Option<PathBuf>,
}

/// What `cargo xtask train TASK --labels LABELS` trains.
pub enum Training {
    /// Letter triplets labelled by generation.
    Letters,
    /// A task's encoder from physics-labelled triplets.
    Physics(harness::suite::TaskKind),
}

impl TrainArgs {
    /// The training the task and labels name.
    pub fn training(&self) -> Result<Training> {
        use harness::suite::TaskKind;
        Ok(match (self.task.as_str(), self.labels.as_str()) {
            ("letters", "generation") => Training::Letters,
            ("peg", "physics") => Training::Physics(TaskKind::Peg),
            ("push", "physics") => Training::Physics(TaskKind::Push),
            ("peg" | "push", _) => bail!("`train {}` needs `--labels physics`", self.task),
            ("letters", other) => bail!("letters are labelled by generation, not `{other}`"),
            (other, _) => bail!("unknown task `{other}`: use letters, peg or push"),
        })
    }
}

/// Runs `cargo xtask train letters` (`train peg|push` is [`crate::physics_training`]).
pub fn run(args: &TrainArgs) -> Result<()> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(LETTERS_WEIGHTS));
    check_weights_output(&out)?;
    let started = Instant::now();
    let source = match &args.demos {
        Some(dir) => DemoSource::Recorded(read_training_folder(dir).context("--demos")?),
        None => DemoSource::Handwriting,
    };
    let (letters, all) = letter_split(&source);
    if args.frame.is_some() {
        bail!("--frame is for `train peg|push`; a letter recipe sets `frame` in --recipe FILE");
    }
    let recipe = match &args.recipe {
        Some(path) => LetterRecipe::load(path).context("--recipe")?,
        None => LetterRecipe::default(),
    };
    use crate::args::check_count;
    check_count(
        "--members",
        args.members,
        1..=siamese::encoder::MAX_MEMBERS,
        "an ensemble's members are trained one after the other",
    )?;
    check_count(
        "--triplets",
        args.triplets,
        1..=1_000_000,
        "the training set is held in memory",
    )?;
    check_epochs(args)?;
    let training = LetterTraining {
        source: &source,
        train: letters,
        validation: HELDOUT_LETTERS.to_vec(),
        all,
        triplets: args.triplets,
        epochs: args.epochs,
        members: args.members,
        seed: args.seed,
        recipe,
        demos: args.demos.as_ref().map(|d| d.display().to_string()),
    };
    let trained = train_with_progress(&training)?;
    trained.encoder.save(&out, &trained.metadata)?;
    let report = trained.report(
        &out,
        args.seed,
        &training.recipe,
        started.elapsed().as_secs_f64(),
    );
    let (best, extrapolation) = (trained.validation_accuracy, trained.extrapolation_accuracy);
    let (positive_distance, distance_ratio) = (trained.positive_distance, trained.distance_ratio);
    write_report(&out, &report, args.json)?;
    if !args.json {
        outln!(
            "held-out-letter triplet accuracy {best:.3}, extrapolation-region accuracy {extrapolation:.3}"
        )?;
        outln!(
            "held-out medians: d(demo, positive) {positive_distance:.2}, d(demo, negative) / d(demo, positive) {distance_ratio:.2}"
        )?;
        for k in &trained.by_kind {
            outln!("  {:>22}: {:.3} ({})", k.kind, k.accuracy, k.triplets)?;
        }
        crate::train::wrote(&out, started)?;
    }
    Ok(())
}

/// Both trainings bound `--epochs`: an upper bound on training, at least one pass.
pub fn check_epochs(args: &TrainArgs) -> Result<()> {
    crate::args::check_count(
        "--epochs",
        args.epochs,
        1..=1_000,
        "an upper bound on training",
    )
}

/// Checks that the weights, their metadata and the training report can be written, before any
/// training, so that a bad `--out` fails at once rather than after minutes of work.
pub fn check_weights_output(weights: &std::path::Path) -> Result<()> {
    for path in [
        weights.to_path_buf(),
        siamese::encoder::metadata_path(weights),
        weights.with_extension("train-report.json"),
    ] {
        lfd_core::io::check_output(&path).with_context(|| {
            format!("--out {}: the weights cannot be written", weights.display())
        })?;
    }
    Ok(())
}

/// Writes the training report beside the weights (`letters.safetensors` ->
/// `letters.train-report.json`) and prints it when `print` (`--json`).
pub fn write_report(
    weights: &std::path::Path,
    report: &serde_json::Value,
    print: bool,
) -> Result<()> {
    let text = serde_json::to_string_pretty(report)?;
    lfd_core::io::write_output(
        &weights.with_extension("train-report.json"),
        text.as_bytes(),
    )?;
    if print {
        outln!("{text}")?;
    }
    Ok(())
}

/// Says where the weights went and how long the training took.
pub fn wrote(weights: &std::path::Path, started: Instant) -> Result<()> {
    outln!(
        "wrote {} (and its .json metadata and .train-report.json) in {:.0} s",
        weights.display(),
        started.elapsed().as_secs_f64()
    )
}

/// Trains `training` with a progress bar per member.
pub fn train_with_progress(training: &LetterTraining) -> harness::Result<TrainedLetters> {
    let mut bar = EpochBar::new();
    train_letters(training, &mut |event| match event {
        TrainingEvent::Generating(train, validation, extrapolation) => eprintln!(
            "generating {train} training, {validation} validation (held-out letters {:?}) and \
             {extrapolation} extrapolation triplets …",
            training.validation
        ),
        TrainingEvent::Member(k, members, seed) => {
            if members > 1 {
                bar = EpochBar::new();
                eprintln!("member {} of {members} (seed {seed})", k + 1);
            }
        }
        TrainingEvent::Train(p) => bar.update(p),
    })
}
