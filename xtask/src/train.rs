//! `cargo xtask train letters`: triplets, training, validation and extrapolation accuracy,
//! weights with metadata.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use siamese::encoder::{EncoderMetadata, FORMAT, Normalisation};
use siamese::train::{self, Progress, TrainConfig};
use siamese::triplets::{self, DemoSource, TripletConfig};
use siamese::{Encoder, EncoderConfig, FrameKind, HELDOUT_LETTERS, train_letters};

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
    /// `endpoint_warps`, `shrunk`, `kmp_lost`, `dmp_negatives`, `frame`, `accelerations`,
    /// `max_map_scale`, `average_epochs`, `positive_pull`.
    #[arg(long)]
    pub recipe: Option<PathBuf>,
    /// Peg and push: the coordinates the executed adaptations are made and encoded in, `task`
    /// (the default) or `world`.
    #[arg(long)]
    pub frame: Option<String>,
    /// Train on recorded letters instead of the project's handwriting: a folder with one file
    /// per letter named by it (`A.mat`, `B.csv`, …; 2-D, at least two demonstrations each).
    /// A and G must be among them: they are held out for validation.
    #[arg(long)]
    pub demos: Option<PathBuf>,
}

/// A letter recipe's departures from the shipped one (`train letters --recipe FILE`); a field
/// left out keeps the shipped value.
#[derive(Clone, Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LetterRecipe {
    /// Fraction of the graded triplets that are graded GP-DMP pairs.
    pub dmp_pairs: Option<f64>,
    /// Fraction of the graded triplets that are graded blends.
    pub blend_pairs: Option<f64>,
    /// Fraction of triplets whose anchor is a GMR reference mean of five demos.
    pub gmr_anchors: Option<f64>,
    /// Fraction of plain positives that are wide endpoint warps of the demo.
    pub endpoint_warps: Option<f64>,
    /// Fraction of plain negatives that are the demo shrunk in place.
    pub shrunk: Option<f64>,
    /// Fraction of plain negatives that are KMP failing its own GMR reference.
    pub kmp_lost: Option<f64>,
    /// Forcing scaling of the GP-DMP behind the DMP negatives.
    pub dmp_negatives: Option<lfd_core::ForcingScaling>,
    /// `demo` (the shipped frame) or `endpoints`.
    pub frame: Option<String>,
    /// Accelerations as input channels, with this weight.
    pub accelerations: Option<f64>,
    /// Largest scale factor of the start–end map behind letter settings.
    pub max_map_scale: Option<f64>,
    /// Weights averaged over this many epochs ending at the best one.
    pub average_epochs: Option<usize>,
    /// Weight of the positive pull added to the triplet loss.
    pub positive_pull: Option<f64>,
}

impl LetterRecipe {
    /// Reads and checks `path`; errors name the file and the field.
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("--recipe {}: cannot read the recipe", path.display()))?;
        let recipe: LetterRecipe = toml::from_str(&text)
            .with_context(|| format!("{}: not a letter recipe", path.display()))?;
        recipe
            .validate()
            .map_err(|m| anyhow::anyhow!("{}: {m}", path.display()))?;
        Ok(recipe)
    }

    fn validate(&self) -> std::result::Result<(), String> {
        for (field, value) in [
            ("dmp_pairs", self.dmp_pairs),
            ("blend_pairs", self.blend_pairs),
            ("gmr_anchors", self.gmr_anchors),
            ("endpoint_warps", self.endpoint_warps),
            ("shrunk", self.shrunk),
            ("kmp_lost", self.kmp_lost),
        ] {
            if let Some(f) = value
                && !(0.0..=1.0).contains(&f)
            {
                return Err(format!("{field} must be a fraction in [0, 1], got {f}"));
            }
        }
        if let Some(w) = self.accelerations
            && !(w.is_finite() && w > 0.0)
        {
            return Err(format!("accelerations takes a positive weight, got {w}"));
        }
        if let Some(scale) = self.max_map_scale
            && !(scale.is_finite() && scale > 1.0)
        {
            return Err(format!(
                "max_map_scale must be a factor above 1, got {scale}"
            ));
        }
        if let Some(b) = self.positive_pull
            && !(b.is_finite() && b >= 0.0)
        {
            return Err(format!(
                "positive_pull must be a weight of 0 or more, got {b}"
            ));
        }
        if self.average_epochs == Some(0) {
            return Err("average_epochs must be at least 1".into());
        }
        match self.frame.as_deref() {
            None | Some("demo" | "endpoints") => Ok(()),
            Some(other) => Err(format!(
                "frame must be `demo` or `endpoints`, got `{other}`"
            )),
        }
    }
}

/// The recorded letters of `dir`: every `<L>.mat|csv|npy` whose stem is one letter or digit.
fn recorded_letters(dir: &std::path::Path) -> Result<BTreeMap<char, Vec<lfd_core::Trajectory>>> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("--demos {}: cannot read the folder", dir.display()))?;
    let mut letters = BTreeMap::new();
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for path in paths {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        let mut chars = stem.chars();
        let (Some(c), None) = (chars.next(), chars.next()) else {
            continue;
        };
        if !c.is_ascii_alphanumeric() || !matches!(ext, "mat" | "csv" | "npy") {
            continue;
        }
        let letter = c.to_ascii_uppercase();
        if letters.contains_key(&letter) {
            bail!(
                "--demos {}: two files for letter {letter}; keep one",
                dir.display()
            );
        }
        let demos = crate::demos::load_letter_file(&path)?;
        if demos.len() < 2 {
            bail!(
                "{}: {} demonstration(s); triplets need at least 2 per letter",
                path.display(),
                demos.len()
            );
        }
        letters.insert(letter, demos);
    }
    let missing: String = HELDOUT_LETTERS
        .iter()
        .filter(|c| !letters.contains_key(c))
        .collect();
    if !missing.is_empty() {
        bail!(
            "--demos {}: no file for the held-out letter(s) {missing} (`{}.mat`, `.csv` or \
             `.npy`); they are the validation split",
            dir.display(),
            missing.chars().next().unwrap_or('A')
        );
    }
    if letters.len() < HELDOUT_LETTERS.len() + 2 {
        bail!(
            "--demos {}: found letters {:?}; training needs at least two besides {:?}",
            dir.display(),
            letters.keys().collect::<String>(),
            HELDOUT_LETTERS
        );
    }
    Ok(letters)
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
        Some(dir) => DemoSource::Recorded(recorded_letters(dir)?),
        None => DemoSource::Handwriting,
    };
    let (letters, all): (Vec<char>, Vec<char>) = match &source {
        DemoSource::Recorded(recorded) => {
            // the project's letter order first, so that files of the project's own letters
            // give the built-in triplets exactly
            let builtin = lfd_core::letters::available_letters();
            let mut all: Vec<char> = builtin
                .iter()
                .copied()
                .filter(|c| recorded.contains_key(c))
                .collect();
            all.extend(recorded.keys().filter(|c| !builtin.contains(c)));
            let train = all
                .iter()
                .copied()
                .filter(|c| !HELDOUT_LETTERS.contains(c))
                .collect();
            (train, all)
        }
        DemoSource::Handwriting => (train_letters(), lfd_core::letters::available_letters()),
    };
    // the seed is set per member below
    let mut train_cfg = TripletConfig::letters(&letters, args.triplets, args.seed);
    let mut val_cfg = TripletConfig::letters(&HELDOUT_LETTERS, 3000, args.seed + 1);
    val_cfg.seed = args.seed.wrapping_add(1);
    // extrapolation: start and end moved 30–60 % of the letter's size, beyond training's 0–25 %
    let mut extra_cfg = TripletConfig::letters(&letters, 3000, args.seed.wrapping_add(2));
    extra_cfg.offset = (0.3, 0.6);
    if args.frame.is_some() {
        bail!("--frame is for `train peg|push`; a letter recipe sets `frame` in --recipe FILE");
    }
    let recipe = match &args.recipe {
        Some(path) => LetterRecipe::load(path)?,
        None => LetterRecipe::default(),
    };
    let frame = match recipe.frame.as_deref() {
        Some("endpoints") => FrameKind::EndpointAligned,
        _ => FrameKind::Demo,
    };
    for cfg in [&mut train_cfg, &mut val_cfg, &mut extra_cfg] {
        cfg.frame = frame;
        cfg.acceleration_weight = recipe.accelerations;
        cfg.dmp_scaling = recipe.dmp_negatives.unwrap_or_default();
        if let Some(scale) = recipe.max_map_scale {
            cfg.max_map_scale = scale;
        }
    }
    // Recipe fractions: each one given sets one field of every split's config.
    type SetFraction = fn(&mut TripletConfig, f64);
    let fractions: [(Option<f64>, SetFraction); 6] = [
        (recipe.dmp_pairs, |c, f| c.dmp_graded_fraction = f),
        (recipe.gmr_anchors, |c, f| c.gmr_anchor_fraction = f),
        (recipe.endpoint_warps, |c, f| c.endpoint_warp_fraction = f),
        (recipe.shrunk, |c, f| c.shrunk_fraction = f),
        (recipe.kmp_lost, |c, f| c.kmp_lost_fraction = f),
        (recipe.blend_pairs, |c, f| c.blend_graded_fraction = f),
    ];
    for (value, set) in fractions {
        let Some(f) = value else { continue };
        for cfg in [&mut train_cfg, &mut val_cfg, &mut extra_cfg] {
            set(cfg, f);
        }
    }
    let average_epochs = recipe.average_epochs.unwrap_or(1);
    let positive_pull = recipe.positive_pull.unwrap_or(0.0);
    eprintln!(
        "generating {} training, {} validation (held-out letters {:?}) and {} extrapolation triplets …",
        train_cfg.count, val_cfg.count, HELDOUT_LETTERS, extra_cfg.count
    );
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
    let val_set = triplets::generate_from(&val_cfg, &all, &source)?;
    let extra_set = triplets::generate_from(&extra_cfg, &letters, &source)?;
    let mut generated = started.elapsed().as_secs_f64();
    let mut members = Vec::with_capacity(args.members);
    let mut member_reports = Vec::with_capacity(args.members);
    let mut first: Option<(siamese::TripletSet, usize)> = None;
    for k in 0..args.members as u64 {
        let seed = args.seed.wrapping_add(k);
        train_cfg.seed = seed;
        let t = Instant::now();
        let set = triplets::generate_from(&train_cfg, &letters, &source)?;
        generated += t.elapsed().as_secs_f64();
        let architecture = EncoderConfig {
            accelerations: recipe.accelerations.is_some(),
            ..EncoderConfig::letters()
        };
        let mut encoder = Encoder::new(architecture, seed)?;
        encoder.acceleration_weight = recipe.accelerations;
        encoder.frame = frame;
        let config = TrainConfig {
            epochs: args.epochs,
            average_epochs,
            positive_pull,
            seed,
            ..Default::default()
        };
        if args.members > 1 {
            eprintln!("member {} of {} (seed {seed})", k + 1, args.members);
        }
        let (reports, best) = train_with_progress(&mut encoder, &set, &val_set, &config)?;
        members.push(encoder);
        let epochs = reports.len();
        member_reports.push(json!({"seed": seed, "validation_accuracy": best, "epochs": reports}));
        first.get_or_insert((set, epochs));
    }
    let (train_set, epochs) = first.expect("at least one member");
    let encoder = Encoder::ensemble(members)?;
    let best = train::accuracy(&encoder, &val_set.triplets)?;
    let extrapolation = train::accuracy(&encoder, &extra_set.triplets)?;
    let per_kind = per_kind_accuracy(&encoder, &val_set)?;
    let (positive_distance, distance_ratio) = train::distance_medians(&encoder, &val_set.triplets)?;
    let meta = EncoderMetadata {
        format: FORMAT.into(),
        config: encoder.config.clone(),
        normalisation: Normalisation::current(frame).with_accelerations(recipe.accelerations),
        seed: args.seed,
        data_hash: train_set.hash(),
        validation_accuracy: best,
        extrapolation_accuracy: Some(extrapolation),
        train_letters: letters.iter().collect(),
        heldout_letters: HELDOUT_LETTERS.iter().collect(),
        triplets: train_set.triplets.len(),
        epochs,
        members: args.members,
        demos: args.demos.as_ref().map(|d| d.display().to_string()),
    };
    encoder.save(&out, &meta)?;
    let report = json!({
        "weights": out.display().to_string(),
        "seed": args.seed,
        "triplets": {"train": train_set.triplets.len(), "validation": val_set.triplets.len(), "extrapolation": extra_set.triplets.len()},
        "recipe": &train_cfg,
        "average_epochs": average_epochs,
        "positive_pull": positive_pull,
        "validation_median_positive_distance": positive_distance,
        "validation_median_distance_ratio": distance_ratio,
        "negative_kinds": train_set.negative_kinds(),
        "validation_accuracy": best,
        "extrapolation_accuracy": extrapolation,
        "validation_accuracy_by_negative_kind": per_kind,
        "members": member_reports,
        "seconds": {"generate": generated, "total": started.elapsed().as_secs_f64()},
    });
    write_report(&out, &report, args.json)?;
    if !args.json {
        outln!(
            "held-out-letter triplet accuracy {best:.3}, extrapolation-region accuracy {extrapolation:.3}"
        )?;
        outln!(
            "held-out medians: d(demo, positive) {positive_distance:.2}, d(demo, negative) / d(demo, positive) {distance_ratio:.2}"
        )?;
        for (k, a, n) in &per_kind {
            outln!("  {k:>22}: {a:.3} ({n})")?;
        }
        outln!(
            "wrote {} (and its .json metadata and .train-report.json) in {:.0} s",
            out.display(),
            started.elapsed().as_secs_f64()
        )?;
    }
    Ok(())
}

fn per_kind_accuracy(
    encoder: &Encoder,
    set: &siamese::TripletSet,
) -> Result<Vec<(String, f64, usize)>> {
    let gaps = train::gaps(encoder, &set.triplets)?;
    let mut kinds: Vec<&str> = set.triplets.iter().map(|t| t.negative_kind).collect();
    kinds.sort();
    kinds.dedup();
    Ok(kinds
        .into_iter()
        .map(|k| {
            let g: Vec<f64> = set
                .triplets
                .iter()
                .zip(&gaps)
                .filter(|(t, _)| t.negative_kind == k)
                .map(|(_, g)| *g)
                .collect();
            (
                k.to_string(),
                g.iter().filter(|&&x| x > 0.0).count() as f64 / g.len() as f64,
                g.len(),
            )
        })
        .collect())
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

/// Trains with a progress bar of steps per epoch and a line per epoch.
pub fn train_with_progress(
    encoder: &mut Encoder,
    train_set: &siamese::TripletSet,
    val_set: &siamese::TripletSet,
    config: &TrainConfig,
) -> Result<(Vec<train::EpochReport>, f64)> {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("epoch {prefix} [{bar:30}] {pos}/{len} steps {msg}")
            .expect("template")
            .progress_chars("=> "),
    );
    let mut epoch = 1;
    bar.set_prefix("1");
    let (reports, best) = train::train(encoder, train_set, val_set, config, &mut |p| match p {
        Progress::Step(s, n) => {
            bar.set_length(n as u64);
            bar.set_position(s as u64);
        }
        Progress::Epoch(r) => {
            let line = format!(
                "epoch {:>2}: loss {:.4}, train accuracy {:.3}, validation accuracy {:.3}",
                r.epoch, r.train_loss, r.train_accuracy, r.validation_accuracy
            );
            if bar.is_hidden() {
                eprintln!("{line}");
            } else {
                bar.println(line);
            }
            epoch = r.epoch + 1;
            bar.set_prefix(epoch.to_string());
            bar.set_position(0);
        }
    })?;
    bar.finish_and_clear();
    Ok((reports, best))
}
