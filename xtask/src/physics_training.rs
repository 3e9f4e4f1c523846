//! `cargo xtask train peg|push --labels physics`: executes random-`Theta` adaptations of the
//! suite's `training` settings in physics, pairs a success with a failure under the same
//! constraints into triplets `<demo, success, failure>`, trains a 3-D encoder on them and writes
//! its weights. Validation: held-out settings (the last fifth); extrapolation accuracy: the
//! `training_extrapolation` settings (other draws than `regress --extrapolation`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use harness::physics_labels::{LabelledRun, triplets};
use harness::suite::{
    Encoders, Job, JobKind, Scenarios, TaskKind, Weights, execute_all, physics_weights_name,
    random_thetas,
};
use harness::tuning::{Optimiser, Plan};
use serde_json::json;
use siamese::encoder::{EncoderMetadata, FORMAT, Normalisation};
use siamese::train::{self, TrainConfig};
use siamese::{Encoder, EncoderConfig};
use sim::suite::{SetKind, Suite};
use sim::task_frame::FrameChoice;
use tuner::MetricKind;

use crate::regress::load_encoders;
use crate::simulate::{progress, resolve};
use crate::train::{TrainArgs, train_with_progress, write_report};

/// Executes `thetas` random adaptations of every setting of `set` in `frame`; returns the
/// scenarios' demo (or reference mean) and the labelled runs, both in the frame's coordinates.
fn labelled_runs(
    suite: &Suite,
    set: SetKind,
    (task, frame): (TaskKind, FrameChoice),
    thetas: usize,
    encoders: &Encoders,
) -> Result<(lfd_core::Trajectory, Vec<LabelledRun>)> {
    let scenarios = Scenarios::draw(suite, set, &[frame])?;
    let jobs: Vec<Job> = (0..scenarios.settings(task))
        .flat_map(|setting| {
            random_thetas(suite.seed ^ 0x7a11, task, setting, thetas)
                .into_iter()
                .map(move |theta| Job {
                    task,
                    setting,
                    frame,
                    metric: MetricKind::Learned,
                    weights: Weights::Letters,
                    plan: Plan::Adapt(Optimiser::Fixed(theta)),
                    kind: JobKind::Random,
                    perturbation: sim::perturbation::Perturbation::NONE,
                })
        })
        .collect();
    let bar = progress(jobs.len(), false);
    bar.set_message(format!("{} {} in physics", task.name(), set.name()));
    let executed = execute_all::<anyhow::Error>(&scenarios, &jobs, encoders, None, &|_, _| {
        bar.inc(1);
        Ok(())
    })?;
    bar.finish_and_clear();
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

/// Runs `cargo xtask train peg|push --labels physics`.
pub fn run(args: &TrainArgs, task: TaskKind) -> Result<()> {
    let started = Instant::now();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("assets/models").join(physics_weights_name(task)));
    crate::train::check_weights_output(&out)?;
    use crate::args::check_count;
    check_count(
        "--thetas",
        args.thetas,
        1..=1_000,
        "each one is an executed episode per setting",
    )?;
    check_count(
        "--pairs-per-setting",
        args.pairs_per_setting,
        1..=10_000,
        "pairs of one setting's successes and failures",
    )?;
    crate::train::check_epochs(args)?;
    let suite = Suite::load(&resolve(&args.suite))?;
    if suite.size(SetKind::Training) < 5 {
        bail!(
            "{}: sets.training must be at least 5 settings to hold some out for validation",
            args.suite.display()
        );
    }
    let encoders = load_encoders(None, None)?;
    let frame = match args.frame.as_deref() {
        None | Some("task") => FrameChoice::Task,
        Some("world") => FrameChoice::World,
        Some(other) => bail!(
            "`train {}` takes --frame task or world, got `{other}`",
            task.name()
        ),
    };
    let task_frame = (task, frame);
    let (demo, runs) = labelled_runs(
        &suite,
        SetKind::Training,
        task_frame,
        args.thetas,
        &encoders,
    )?;
    let (_, extra_runs) = labelled_runs(
        &suite,
        SetKind::TrainingExtrapolation,
        task_frame,
        args.thetas,
        &encoders,
    )?;
    let simulated = started.elapsed().as_secs_f64();
    let n_settings = suite.size(SetKind::Training);
    let split = n_settings - n_settings / 5;
    let (train_runs, val_runs): (Vec<LabelledRun>, Vec<LabelledRun>) =
        runs.iter().cloned().partition(|r| r.setting < split);
    let config = EncoderConfig {
        dim: demo.dim(),
        ..EncoderConfig::letters()
    };
    let tag = task.name().chars().next().unwrap_or('t');
    let pairs = args.pairs_per_setting;
    let train_set = triplets(&demo, &train_runs, config.n_points, pairs, tag, args.seed)?;
    let val_set = triplets(&demo, &val_runs, config.n_points, pairs, tag, args.seed + 1)?;
    // Random Theta far outside the demonstrations' region may never succeed: then there is no
    // extrapolation triplet and no accuracy to report.
    let extra_set = triplets(
        &demo,
        &extra_runs,
        config.n_points,
        pairs,
        tag,
        args.seed + 2,
    )
    .ok();
    let success_rate = |rs: &[LabelledRun]| {
        rs.iter().filter(|r| r.success).count() as f64 / rs.len().max(1) as f64
    };
    eprintln!(
        "{} runs ({:.0} % succeeded) -> {} training, {} validation (held-out settings), {} extrapolation triplets",
        runs.len(),
        100.0 * success_rate(&runs),
        train_set.triplets.len(),
        val_set.triplets.len(),
        extra_set.as_ref().map_or(0, |s| s.triplets.len())
    );
    let mut encoder = Encoder::new(config, args.seed)?;
    let train_config = TrainConfig {
        epochs: args.epochs,
        seed: args.seed,
        ..Default::default()
    };
    let (reports, best) = train_with_progress(&mut encoder, &train_set, &val_set, &train_config)?;
    let extrapolation = extra_set
        .as_ref()
        .map(|s| train::accuracy(&encoder, &s.triplets))
        .transpose()?;
    let meta = EncoderMetadata {
        format: FORMAT.into(),
        config: encoder.config.clone(),
        normalisation: Normalisation::current(siamese::FrameKind::Demo),
        seed: args.seed,
        data_hash: train_set.hash(),
        validation_accuracy: best,
        extrapolation_accuracy: extrapolation,
        train_letters: format!(
            "{} physics labels, {} frame: training settings 0..{split}",
            task.name(),
            frame.name()
        ),
        heldout_letters: format!("training settings {split}..{n_settings}"),
        triplets: train_set.triplets.len(),
        epochs: reports.len(),
        members: 1,
        demos: None,
    };
    encoder.save(&out, &meta)?;
    let report = json!({
        "weights": out.display().to_string(),
        "task": task.name(),
        "labels": "physics",
        "frame": frame.name(),
        "seed": args.seed,
        "runs": {"training": runs.len(), "extrapolation": extra_runs.len(),
                 "training_success_rate": success_rate(&runs),
                 "extrapolation_success_rate": success_rate(&extra_runs)},
        "triplets": {"train": train_set.triplets.len(), "validation": val_set.triplets.len(),
                     "extrapolation": extra_set.as_ref().map_or(0, |s| s.triplets.len())},
        "negative_kinds": train_set.negative_kinds(),
        "validation_accuracy": best,
        "extrapolation_accuracy": extrapolation,
        "epochs": reports,
        "seconds": {"simulate": simulated, "total": started.elapsed().as_secs_f64()},
    });
    write_report(&out, &report, args.json)?;
    if !args.json {
        outln!(
            "held-out-setting triplet accuracy {best:.3}, extrapolation-region accuracy {}",
            extrapolation.map_or(
                "– (no setting there had both outcomes)".into(),
                |a| format!("{a:.3}")
            )
        )?;
        outln!(
            "wrote {} (and its .json metadata and .train-report.json) in {:.0} s",
            out.display(),
            started.elapsed().as_secs_f64()
        )?;
    }
    Ok(())
}
