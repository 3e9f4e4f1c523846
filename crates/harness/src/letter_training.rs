//! Training the letter encoder: triplets labelled by generation from the project's handwriting or
//! from recorded letters, an optional recipe departing from the shipped one, an ensemble of
//! members, and the accuracies its report quotes.

use std::collections::BTreeMap;
use std::path::Path;

use lfd_core::Trajectory;
use serde::Serialize;
use siamese::encoder::{EncoderMetadata, FORMAT, Normalisation};
use siamese::train::{self, EpochReport, Progress, TrainConfig};
use siamese::triplets::{self, DemoSource, TripletConfig};
use siamese::{Encoder, EncoderConfig, FrameKind, TripletSet};

use crate::error::{HarnessError, Result};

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
    /// Fraction of plain negatives that are KMP collapsed toward its prior mean under the
    /// setting's desired points.
    pub kmp_collapse: Option<f64>,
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
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| HarnessError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file_error = |message: String| HarnessError::File {
            path: path.to_path_buf(),
            message,
        };
        let recipe: LetterRecipe =
            toml::from_str(&text).map_err(|e| file_error(format!("not a letter recipe: {e}")))?;
        recipe.validate().map_err(file_error)?;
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
            ("kmp_collapse", self.kmp_collapse),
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

    /// The input frame the recipe names.
    pub fn frame(&self) -> FrameKind {
        match self.frame.as_deref() {
            Some("endpoints") => FrameKind::EndpointAligned,
            _ => FrameKind::Demo,
        }
    }

    /// Applies the recipe to one split's triplet configuration.
    fn apply(&self, cfg: &mut TripletConfig) {
        cfg.frame = self.frame();
        cfg.acceleration_weight = self.accelerations;
        cfg.dmp_scaling = self.dmp_negatives.unwrap_or_default();
        if let Some(scale) = self.max_map_scale {
            cfg.max_map_scale = scale;
        }
        let fractions: [(Option<f64>, &mut f64); 7] = [
            (self.dmp_pairs, &mut cfg.dmp_graded_fraction),
            (self.gmr_anchors, &mut cfg.gmr_anchor_fraction),
            (self.endpoint_warps, &mut cfg.endpoint_warp_fraction),
            (self.shrunk, &mut cfg.shrunk_fraction),
            (self.kmp_lost, &mut cfg.kmp_lost_fraction),
            (self.kmp_collapse, &mut cfg.kmp_collapse_fraction),
            (self.blend_pairs, &mut cfg.blend_graded_fraction),
        ];
        for (value, field) in fractions {
            if let Some(f) = value {
                *field = f;
            }
        }
    }
}

/// The 2-D demonstrations of one letter file (`.mat`, `.csv` or `.npy`).
pub fn load_letter_file(path: &Path) -> Result<Vec<Trajectory>> {
    let demos = lfd_core::io::load_demos(path)?;
    if let Some(d) = demos.iter().position(|d| d.dim() != 2) {
        return Err(HarnessError::File {
            path: path.to_path_buf(),
            message: format!(
                "demonstration {d} is {}-D; letters are 2-D (the letter encoder's)",
                demos[d].dim()
            ),
        });
    }
    Ok(demos)
}

/// The recorded letters of `dir`: every `<L>.mat|csv|npy` whose stem is one letter or digit
/// (upper-cased), each with at least two demonstrations.
pub fn read_letter_folder(dir: &Path) -> Result<BTreeMap<char, Vec<Trajectory>>> {
    let folder_error = |message: String| HarnessError::File {
        path: dir.to_path_buf(),
        message,
    };
    let entries = std::fs::read_dir(dir).map_err(|source| HarnessError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut letters = BTreeMap::new();
    let mut paths: Vec<_> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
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
            return Err(folder_error(format!(
                "two files for letter {letter}; keep one"
            )));
        }
        let demos = load_letter_file(&path)?;
        if demos.len() < 2 {
            return Err(HarnessError::File {
                path,
                message: format!(
                    "{} demonstration(s); triplets need at least 2 per letter",
                    demos.len()
                ),
            });
        }
        letters.insert(letter, demos);
    }
    if letters.is_empty() {
        return Err(folder_error(
            "no letter files (`A.mat`, `B.csv`, `C.npy` …)".into(),
        ));
    }
    Ok(letters)
}

/// The recorded letters of `dir` to train on ([`read_letter_folder`]); the held-out letters
/// (A and G, the validation split) must be among them, and two more besides.
pub fn read_training_folder(dir: &Path) -> Result<BTreeMap<char, Vec<Trajectory>>> {
    let letters = read_letter_folder(dir)?;
    let folder_error = |message: String| HarnessError::File {
        path: dir.to_path_buf(),
        message,
    };
    let missing: String = siamese::HELDOUT_LETTERS
        .iter()
        .filter(|c| !letters.contains_key(c))
        .collect();
    if !missing.is_empty() {
        return Err(folder_error(format!(
            "no file for the held-out letter(s) {missing} (`{}.mat`, `.csv` or `.npy`); they are \
             the validation split",
            missing.chars().next().unwrap_or('A')
        )));
    }
    if letters.len() < siamese::HELDOUT_LETTERS.len() + 2 {
        return Err(folder_error(format!(
            "found letters {:?}; training needs at least two besides {:?}",
            letters.keys().collect::<String>(),
            siamese::HELDOUT_LETTERS
        )));
    }
    Ok(letters)
}

/// The letters `source` trains on and all of its letters, the held-out letters (A and G)
/// validating. Recorded letters follow the project's letter order first, so that files of the
/// project's own letters give the built-in triplets exactly.
pub fn letter_split(source: &DemoSource) -> (Vec<char>, Vec<char>) {
    let builtin = lfd_core::letters::available_letters();
    match source {
        DemoSource::Recorded(recorded) => {
            let mut all: Vec<char> = builtin
                .iter()
                .copied()
                .filter(|c| recorded.contains_key(c))
                .collect();
            all.extend(recorded.keys().filter(|c| !builtin.contains(c)));
            let train = all
                .iter()
                .copied()
                .filter(|c| !siamese::HELDOUT_LETTERS.contains(c))
                .collect();
            (train, all)
        }
        DemoSource::Handwriting => (siamese::train_letters(), builtin),
    }
}

/// One letter-encoder training: which letters train and which validate, from which source,
/// with which recipe.
pub struct LetterTraining<'a> {
    /// Where the demonstrations come from.
    pub source: &'a DemoSource,
    /// Letters the training (and extrapolation) triplets are drawn from.
    pub train: Vec<char>,
    /// Letters held out for validation (early stopping and the reported accuracy).
    pub validation: Vec<char>,
    /// Every letter of the source (what validation negatives may be drawn from).
    pub all: Vec<char>,
    /// Training triplets per member.
    pub triplets: usize,
    /// Upper bound on epochs.
    pub epochs: usize,
    /// Members of the ensemble; member `k` trains from seed `seed + k`.
    pub members: usize,
    /// Seed of triplets, initialisation and shuffling.
    pub seed: u64,
    /// Departures from the shipped recipe.
    pub recipe: LetterRecipe,
    /// Provenance of recorded demonstrations, for the metadata.
    pub demos: Option<String>,
}

/// What a letter training reports as it goes.
pub enum TrainingEvent<'a> {
    /// Triplet generation starts: training, validation and extrapolation counts.
    Generating(usize, usize, usize),
    /// Member `k` (0-based) of `members` starts, from this seed.
    Member(usize, usize, u64),
    /// A training step or epoch finished.
    Train(Progress<'a>),
}

/// One ensemble member's training.
#[derive(Clone, Debug, Serialize)]
pub struct MemberReport {
    /// Its seed.
    pub seed: u64,
    /// Its best validation accuracy.
    pub validation_accuracy: f64,
    /// Its epochs.
    pub epochs: Vec<EpochReport>,
}

/// Accuracy on the validation triplets of one negative kind.
#[derive(Clone, Debug, Serialize)]
pub struct KindAccuracy {
    /// The negative kind.
    pub kind: String,
    /// Fraction of its triplets ranked right.
    pub accuracy: f64,
    /// Its triplets.
    pub triplets: usize,
}

/// A trained letter encoder with its metadata and what the training measured.
pub struct TrainedLetters {
    /// The encoder (an ensemble when several members were trained).
    pub encoder: Encoder,
    /// Its metadata (written beside the weights).
    pub metadata: EncoderMetadata,
    /// The first member's training set (its recipe, kinds and hash).
    pub train_set: TripletSet,
    /// The training triplets' configuration (with the last member's seed).
    pub train_config: TripletConfig,
    /// Validation triplets.
    pub validation_triplets: usize,
    /// Extrapolation triplets.
    pub extrapolation_triplets: usize,
    /// The ensemble's validation accuracy.
    pub validation_accuracy: f64,
    /// The ensemble's accuracy on endpoints moved 30–60 % of the letter's size.
    pub extrapolation_accuracy: f64,
    /// Validation accuracy per negative kind.
    pub by_kind: Vec<KindAccuracy>,
    /// Median validation distance demo–positive.
    pub positive_distance: f64,
    /// Median validation ratio d(demo, negative) / d(demo, positive).
    pub distance_ratio: f64,
    /// Each member's training.
    pub members: Vec<MemberReport>,
    /// Seconds spent generating triplets.
    pub generate_seconds: f64,
}

impl TrainedLetters {
    /// The training report written beside the weights (`letters.train-report.json`):
    /// `weights`, the `seed`, the triplet counts and recipe (`recipe`'s departures), the
    /// validation distances and accuracies, the members and the seconds (`total_seconds`
    /// with the generation's).
    pub fn report(
        &self,
        weights: &Path,
        seed: u64,
        recipe: &LetterRecipe,
        total_seconds: f64,
    ) -> serde_json::Value {
        let per_kind: Vec<(&str, f64, usize)> = self
            .by_kind
            .iter()
            .map(|k| (k.kind.as_str(), k.accuracy, k.triplets))
            .collect();
        serde_json::json!({
            "weights": weights.display().to_string(),
            "seed": seed,
            "triplets": {"train": self.train_set.triplets.len(), "validation": self.validation_triplets, "extrapolation": self.extrapolation_triplets},
            "recipe": &self.train_config,
            "average_epochs": recipe.average_epochs.unwrap_or(1),
            "positive_pull": recipe.positive_pull.unwrap_or(0.0),
            "validation_median_positive_distance": self.positive_distance,
            "validation_median_distance_ratio": self.distance_ratio,
            "negative_kinds": self.train_set.negative_kinds(),
            "validation_accuracy": self.validation_accuracy,
            "extrapolation_accuracy": self.extrapolation_accuracy,
            "validation_accuracy_by_negative_kind": per_kind,
            "members": self.members,
            "seconds": {"generate": self.generate_seconds, "total": total_seconds},
        })
    }
}

/// Trains a letter encoder as `t` says, reporting progress to `progress`.
pub fn train_letters(
    t: &LetterTraining,
    progress: &mut dyn FnMut(TrainingEvent),
) -> Result<TrainedLetters> {
    if t.train.is_empty() || t.validation.is_empty() {
        return Err(HarnessError::Invalid(format!(
            "a letter training needs training and validation letters, got {:?} and {:?}",
            t.train, t.validation
        )));
    }
    if !(1..=siamese::encoder::MAX_MEMBERS).contains(&t.members) {
        return Err(HarnessError::Invalid(format!(
            "{} members: an ensemble has 1 to {}",
            t.members,
            siamese::encoder::MAX_MEMBERS
        )));
    }
    let seed = t.seed;
    // the seed is set per member below
    let mut train_cfg = TripletConfig::letters(&t.train, t.triplets, seed);
    let mut val_cfg = TripletConfig::letters(&t.validation, 3000, seed + 1);
    val_cfg.seed = seed.wrapping_add(1);
    // extrapolation: start and end moved 30–60 % of the letter's size, beyond training's 0–25 %
    let mut extra_cfg = TripletConfig::letters(&t.train, 3000, seed.wrapping_add(2));
    extra_cfg.offset = (0.3, 0.6);
    for cfg in [&mut train_cfg, &mut val_cfg, &mut extra_cfg] {
        t.recipe.apply(cfg);
    }
    let frame = t.recipe.frame();
    let average_epochs = t.recipe.average_epochs.unwrap_or(1);
    let positive_pull = t.recipe.positive_pull.unwrap_or(0.0);
    progress(TrainingEvent::Generating(
        train_cfg.count,
        val_cfg.count,
        extra_cfg.count,
    ));
    let started = std::time::Instant::now();
    let val_set = triplets::generate_from(&val_cfg, &t.all, t.source)?;
    let extra_set = triplets::generate_from(&extra_cfg, &t.train, t.source)?;
    let mut generate_seconds = started.elapsed().as_secs_f64();
    let mut encoders = Vec::with_capacity(t.members);
    let mut members = Vec::with_capacity(t.members);
    let mut first: Option<(TripletSet, usize)> = None;
    for k in 0..t.members {
        let member_seed = seed.wrapping_add(k as u64);
        train_cfg.seed = member_seed;
        let started = std::time::Instant::now();
        let set = triplets::generate_from(&train_cfg, &t.train, t.source)?;
        generate_seconds += started.elapsed().as_secs_f64();
        let architecture = EncoderConfig {
            accelerations: t.recipe.accelerations.is_some(),
            ..EncoderConfig::letters()
        };
        let mut encoder = Encoder::new(architecture, member_seed)?;
        encoder.acceleration_weight = t.recipe.accelerations;
        encoder.frame = frame;
        let config = TrainConfig {
            epochs: t.epochs,
            average_epochs,
            positive_pull,
            seed: member_seed,
            ..Default::default()
        };
        progress(TrainingEvent::Member(k, t.members, member_seed));
        let (reports, best) = train::train(&mut encoder, &set, &val_set, &config, &mut |p| {
            progress(TrainingEvent::Train(p))
        })?;
        encoders.push(encoder);
        let epochs = reports.len();
        members.push(MemberReport {
            seed: member_seed,
            validation_accuracy: best,
            epochs: reports,
        });
        first.get_or_insert((set, epochs));
    }
    let Some((train_set, epochs)) = first else {
        unreachable!("members >= 1 was checked above")
    };
    let encoder = Encoder::ensemble(encoders)?;
    let validation_accuracy = train::accuracy(&encoder, &val_set.triplets)?;
    let extrapolation_accuracy = train::accuracy(&encoder, &extra_set.triplets)?;
    let by_kind = kind_accuracy(&encoder, &val_set)?;
    let (positive_distance, distance_ratio) = train::distance_medians(&encoder, &val_set.triplets)?;
    let metadata = EncoderMetadata {
        format: FORMAT.into(),
        config: encoder.config.clone(),
        normalisation: Normalisation::current(frame).with_accelerations(t.recipe.accelerations),
        seed,
        data_hash: train_set.hash(),
        validation_accuracy,
        extrapolation_accuracy: Some(extrapolation_accuracy),
        train_letters: t.train.iter().collect(),
        heldout_letters: t.validation.iter().collect(),
        triplets: train_set.triplets.len(),
        epochs,
        members: t.members,
        demos: t.demos.clone(),
    };
    Ok(TrainedLetters {
        encoder,
        metadata,
        train_set,
        train_config: train_cfg,
        validation_triplets: val_set.triplets.len(),
        extrapolation_triplets: extra_set.triplets.len(),
        validation_accuracy,
        extrapolation_accuracy,
        by_kind,
        positive_distance,
        distance_ratio,
        members,
        generate_seconds,
    })
}

/// Validation accuracy per negative kind, kinds in name order.
fn kind_accuracy(encoder: &Encoder, set: &TripletSet) -> Result<Vec<KindAccuracy>> {
    let gaps = train::gaps(encoder, &set.triplets)?;
    let mut kinds: Vec<String> = set
        .triplets
        .iter()
        .map(|t| t.negative_kind.name())
        .collect();
    kinds.sort();
    kinds.dedup();
    Ok(kinds
        .into_iter()
        .map(|kind| {
            let g: Vec<f64> = set
                .triplets
                .iter()
                .zip(&gaps)
                .filter(|(t, _)| t.negative_kind.name() == kind)
                .map(|(_, g)| *g)
                .collect();
            KindAccuracy {
                kind,
                accuracy: g.iter().filter(|&&x| x > 0.0).count() as f64 / g.len() as f64,
                triplets: g.len(),
            }
        })
        .collect())
}
