//! `cargo xtask train peg|push --labels physics` ([`harness::physics_training`]): flags, progress
//! and the report beside the weights.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use harness::physics_training::{PhysicsEvent, PhysicsTraining, train_physics};
use harness::suite::{TaskKind, physics_weights_name};
use sim::suite::Suite;
use sim::task_frame::FrameChoice;

use crate::models::load_encoders;
use crate::models::resolve;
use crate::train::{TrainArgs, write_report};
use viz::progress::EpochBar;
use viz::progress::progress;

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
    let encoders = load_encoders(None, None)?;
    let frame = args.frame.unwrap_or(FrameChoice::Task);
    let training = PhysicsTraining {
        suite: &suite,
        task,
        frame,
        thetas: args.thetas,
        pairs_per_setting: args.pairs_per_setting,
        epochs: args.epochs,
        seed: args.seed,
    };
    let episodes = progress(0, false);
    let epochs = EpochBar::new();
    let trained = train_physics(&training, &encoders, &|event| match event {
        PhysicsEvent::Executing(set, jobs) => {
            episodes.reset();
            episodes.set_length(jobs as u64);
            episodes.set_message(format!("{} {} in physics", task.name(), set.name()));
        }
        PhysicsEvent::Executed => episodes.inc(1),
        PhysicsEvent::SetDone => episodes.finish_and_clear(),
        PhysicsEvent::Labelled {
            runs,
            success_rate,
            train,
            validation,
            extrapolation,
        } => eprintln!(
            "{runs} runs ({:.0} % succeeded) -> {train} training, {validation} validation \
             (held-out settings), {extrapolation} extrapolation triplets",
            100.0 * success_rate
        ),
        PhysicsEvent::Train(p) => epochs.update(p),
    })
    .with_context(|| format!("--suite {}", args.suite.display()))?;
    drop(epochs);
    trained.encoder.save(&out, &trained.metadata)?;
    let (best, extrapolation) = (trained.validation_accuracy, trained.extrapolation_accuracy);
    let report = trained.report(&out, &training, started.elapsed().as_secs_f64());
    write_report(&out, &report, args.json)?;
    if !args.json {
        outln!(
            "held-out-setting triplet accuracy {best:.3}, extrapolation-region accuracy {}",
            extrapolation.map_or(
                "– (no setting there had both outcomes)".into(),
                |a| format!("{a:.3}")
            )
        )?;
        crate::train::wrote(&out, started)?;
    }
    Ok(())
}
