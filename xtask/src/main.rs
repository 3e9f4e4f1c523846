//! `cargo xtask …`: the autolfd command line.

mod adapt;
mod args;
mod demos;
mod plot;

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
    /// Write the project's own handwriting demonstrations to a file (CSV, NPY or MAT).
    Letters(demos::LettersArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Adapt(a) => adapt::run(&a),
        Command::Letters(a) => demos::write_letters(&a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
