//! Training a task's encoder on physics labels: random-`Theta` adaptations of a suite's
//! `training` settings executed in physics, each setting's successes paired with its failures
//! ([`crate::physics_labels`]), a 3-D encoder trained on them. Validation: held-out settings
//! (the last fifth); extrapolation: the `training_extrapolation` settings.

use lfd_core::Trajectory;
use siamese::encoder::{EncoderMetadata, FORMAT, Normalisation};
use siamese::train::{self, EpochReport, Progress, TrainConfig};
use siamese::{Encoder, EncoderConfig, TripletSet};
use sim::perturbation::Perturbation;
use sim::suite::{SetKind, Suite};
use sim::task_frame::FrameChoice;
use tuner::MetricKind;

use crate::error::{HarnessError, Result};
use crate::physics_labels::{LabelledRun, triplets};
use crate::suite::{
    Encoders, Job, JobKind, Scenarios, TaskKind, Weights, execute_all, random_thetas,
};
use crate::tuning::Plan;
use tuner::Optimizer;

/// One physics-labelled training.
pub struct PhysicsTraining<'a> {
    /// The suite whose `training` and `training_extrapolation` sets are executed.
    pub suite: &'a Suite,
    /// The task.
    pub task: TaskKind,
    /// The coordinates adaptations are made and encoded in.
    pub frame: FrameChoice,
    /// Random `Theta` executed per setting.
    pub thetas: usize,
    /// At most this many (success, failure) pairs per setting.
    pub pairs_per_setting: usize,
    /// Upper bound on epochs.
    pub epochs: usize,
    /// Seed of pairing, initialisation and shuffling.
    pub seed: u64,
}

/// What a physics training reports as it goes.
pub enum PhysicsEvent<'a> {
    /// The episodes of `set` start: how many.
    Executing(SetKind, usize),
    /// One episode finished.
    Executed,
    /// The set's episodes are done.
    SetDone,
    /// The episodes are paired into triplets.
    Labelled {
        /// Training-set episodes.
        runs: usize,
        /// The fraction of them that succeeded.
        success_rate: f64,
        /// Training triplets.
        train: usize,
        /// Validation triplets.
        validation: usize,
        /// Extrapolation triplets.
        extrapolation: usize,
    },
    /// A training step or epoch finished.
    Train(Progress<'a>),
}

/// A physics-trained encoder, its metadata and what the training measured.
pub struct TrainedPhysics {
    /// The encoder.
    pub encoder: Encoder,
    /// Its metadata.
    pub metadata: EncoderMetadata,
    /// Training-set episodes and the fraction that succeeded.
    pub runs: (usize, f64),
    /// Extrapolation-set episodes and the fraction that succeeded.
    pub extrapolation_runs: (usize, f64),
    /// The training triplets.
    pub train_set: TripletSet,
    /// Validation triplets (held-out settings).
    pub validation_triplets: usize,
    /// Extrapolation triplets (0 when no setting there had both outcomes).
    pub extrapolation_triplets: usize,
    /// Best validation accuracy.
    pub validation_accuracy: f64,
    /// Extrapolation accuracy, where there are extrapolation triplets.
    pub extrapolation_accuracy: Option<f64>,
    /// The epochs.
    pub epochs: Vec<EpochReport>,
    /// Seconds spent in physics.
    pub simulate_seconds: f64,
}

impl TrainedPhysics {
    /// The training report written beside the weights: `weights`, how `training` was asked,
    /// the runs and their success rates, the triplets, the accuracies and the seconds
    /// (`total_seconds` with the simulation's).
    pub fn report(
        &self,
        weights: &std::path::Path,
        training: &PhysicsTraining,
        total_seconds: f64,
    ) -> serde_json::Value {
        serde_json::json!({
            "weights": weights.display().to_string(),
            "task": training.task.name(),
            "labels": "physics",
            "frame": training.frame.name(),
            "seed": training.seed,
            "runs": {"training": self.runs.0, "extrapolation": self.extrapolation_runs.0,
                     "training_success_rate": self.runs.1,
                     "extrapolation_success_rate": self.extrapolation_runs.1},
            "triplets": {"train": self.train_set.triplets.len(), "validation": self.validation_triplets,
                         "extrapolation": self.extrapolation_triplets},
            "negative_kinds": self.train_set.negative_kinds(),
            "validation_accuracy": self.validation_accuracy,
            "extrapolation_accuracy": self.extrapolation_accuracy,
            "epochs": self.epochs,
            "seconds": {"simulate": self.simulate_seconds, "total": total_seconds},
        })
    }
}

/// Executes `t.thetas` random adaptations of every setting of `set`; returns the scenarios' demo
/// (or reference mean) and the labelled runs, both in the frame's coordinates.
pub fn labelled_runs(
    t: &PhysicsTraining,
    set: SetKind,
    encoders: &Encoders,
    progress: &(dyn Fn(PhysicsEvent) + Sync),
) -> Result<(Trajectory, Vec<LabelledRun>)> {
    let (task, frame) = (t.task, t.frame);
    let scenarios = Scenarios::draw(t.suite, set, &[frame])?;
    let jobs: Vec<Job> = (0..scenarios.settings(task))
        .flat_map(|setting| {
            random_thetas(t.suite.seed ^ 0x7a11, task, setting, t.thetas)
                .into_iter()
                .map(move |theta| Job {
                    task,
                    setting,
                    frame,
                    metric: MetricKind::Learned,
                    weights: Weights::Letters,
                    plan: Plan::Adapt(Optimizer::Fixed(theta)),
                    kind: JobKind::Random,
                    perturbation: Perturbation::NONE,
                })
        })
        .collect();
    progress(PhysicsEvent::Executing(set, jobs.len()));
    let executed = execute_all::<HarnessError>(&scenarios, &jobs, encoders, None, &|_, _| {
        progress(PhysicsEvent::Executed);
        Ok(())
    })?;
    progress(PhysicsEvent::SetDone);
    let runs = jobs
        .iter()
        .zip(executed)
        .map(|(job, e)| LabelledRun {
            setting: job.setting,
            success: e.record.success,
            adapted: e.adapted,
            class: e.class,
        })
        .collect();
    Ok((scenarios.reference(task, frame)?.clone(), runs))
}

/// Runs the training `t` describes.
pub fn train_physics(
    t: &PhysicsTraining,
    encoders: &Encoders,
    progress: &(dyn Fn(PhysicsEvent) + Sync),
) -> Result<TrainedPhysics> {
    let n_settings = t.suite.size(SetKind::Training);
    if n_settings < 5 {
        return Err(HarnessError::Invalid(format!(
            "sets.training has {n_settings} settings; physics training needs at least 5 to hold \
             some out for validation"
        )));
    }
    let started = std::time::Instant::now();
    let (demo, runs) = labelled_runs(t, SetKind::Training, encoders, progress)?;
    let (_, extra_runs) = labelled_runs(t, SetKind::TrainingExtrapolation, encoders, progress)?;
    let simulate_seconds = started.elapsed().as_secs_f64();
    let split = n_settings - n_settings / 5;
    let (train_runs, val_runs): (Vec<LabelledRun>, Vec<LabelledRun>) =
        runs.iter().cloned().partition(|r| r.setting < split);
    let config = EncoderConfig {
        dim: demo.dim(),
        ..EncoderConfig::letters()
    };
    let tag = t.task.name().chars().next().unwrap_or('t');
    let pairs = t.pairs_per_setting;
    let train_set = triplets(&demo, &train_runs, config.n_points, pairs, tag, t.seed)?;
    let val_set = triplets(&demo, &val_runs, config.n_points, pairs, tag, t.seed + 1)?;
    // Random Theta far outside the demonstrations' region may never succeed: then there is no
    // extrapolation triplet and no accuracy to report.
    let extra_set = triplets(&demo, &extra_runs, config.n_points, pairs, tag, t.seed + 2).ok();
    let success_rate = |rs: &[LabelledRun]| {
        rs.iter().filter(|r| r.success).count() as f64 / rs.len().max(1) as f64
    };
    progress(PhysicsEvent::Labelled {
        runs: runs.len(),
        success_rate: success_rate(&runs),
        train: train_set.triplets.len(),
        validation: val_set.triplets.len(),
        extrapolation: extra_set.as_ref().map_or(0, |s| s.triplets.len()),
    });
    let mut encoder = Encoder::new(config, t.seed)?;
    let train_config = TrainConfig {
        epochs: t.epochs,
        seed: t.seed,
        ..Default::default()
    };
    let (epochs, best) = train::train(
        &mut encoder,
        &train_set,
        &val_set,
        &train_config,
        &mut |p| progress(PhysicsEvent::Train(p)),
    )?;
    let extrapolation = extra_set
        .as_ref()
        .map(|s| train::accuracy(&encoder, &s.triplets))
        .transpose()?;
    let metadata = EncoderMetadata {
        format: FORMAT.into(),
        config: encoder.config.clone(),
        normalisation: Normalisation::current(siamese::FrameKind::Demo),
        seed: t.seed,
        data_hash: train_set.hash(),
        validation_accuracy: best,
        extrapolation_accuracy: extrapolation,
        train_letters: format!(
            "{} physics labels, {} frame: training settings 0..{split}",
            t.task.name(),
            t.frame.name()
        ),
        heldout_letters: format!("training settings {split}..{n_settings}"),
        triplets: train_set.triplets.len(),
        epochs: epochs.len(),
        members: 1,
        demos: None,
    };
    Ok(TrainedPhysics {
        encoder,
        metadata,
        runs: (runs.len(), success_rate(&runs)),
        extrapolation_runs: (extra_runs.len(), success_rate(&extra_runs)),
        validation_triplets: val_set.triplets.len(),
        extrapolation_triplets: extra_set.as_ref().map_or(0, |s| s.triplets.len()),
        train_set,
        validation_accuracy: best,
        extrapolation_accuracy: extrapolation,
        epochs,
        simulate_seconds,
    })
}
