//! `cargo xtask …`: the autolfd command line.

mod adapt;
mod args;
mod demos;
mod experiments;
mod models;
mod physics_training;
mod plot;
mod record;
mod regress;
mod simulate;
mod stats;
mod train;
mod tune;
mod tuning_experiments;

use clap::{Parser, Subcommand};

/// autolfd: adapt demonstrations with DMP or KMP, score and tune them, prove them in physics.
#[derive(Parser)]
#[command(name = "cargo xtask", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Adapt a demonstration to new start, via and end points and print the result.
    Adapt(adapt::AdaptArgs),
    /// Run experiments of the paper (`metric`: E1; `letters`: E1–E4) and write a report with figures.
    Experiments(experiments::ExperimentArgs),
    /// Execute tuned adaptations in physics: `sim peg` (peg-in-hole, experiment E5).
    Sim(simulate::SimArgs),
    /// Success rates over a randomised scenario suite, metric AUCs, floors (CI runs `--quick`).
    Regress(regress::RegressArgs),
    /// Tune Theta = [k_h, lambda] of one adaptation by GD or BO with a chosen metric.
    Tune(tune::TuneArgs),
    /// Train a trajectory encoder (the learned metric) with the triplet loss.
    Train(train::TrainArgs),
    /// Write the project's own handwriting demonstrations to a file (CSV, NPY or MAT).
    Letters(demos::LettersArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Adapt(a) => adapt::run(&a),
        Command::Letters(a) => demos::write_letters(&a),
        Command::Train(a) => train::run(&a),
        Command::Tune(a) => tune::run(&a),
        Command::Sim(a) => simulate::run(&a),
        Command::Regress(a) => regress::run(&a),
        Command::Experiments(a) => experiments::run(&a),
    };
    if let Err(e) = result {
        eprintln!("error: {}", error_text(&e));
        std::process::exit(1);
    }
}

/// The error and its causes, each cause once: a library error that already quotes its source
/// ("FILE: No such file …") does not get the source appended again.
fn error_text(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}
