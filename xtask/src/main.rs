//! `cargo xtask …`: the autolfd command line.

/// `println!` that returns the write's error instead of panicking: a closed pipe, a full disk
/// or a closed standard output is an error the command reports (or, for a pipe, exits on quietly).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
            .map_err(|e| anyhow::Error::new(e).context("writing to standard output"))
    }};
}

/// `print!` counterpart of [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($arg)*)
            .map_err(|e| anyhow::Error::new(e).context("writing to standard output"))
    }};
}

mod adapt;
mod args;
mod cli_reference;
mod cross_validation;
mod demos;
mod experiments;
mod models;
mod physics_training;
mod regress;
mod robot;
mod simulate;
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
    Experiments(args::ExperimentArgs),
    /// Execute tuned adaptations in physics: `sim peg` (peg-in-hole, E5), `sim push` (E6).
    Sim(simulate::SimArgs),
    /// Success rates over a randomised scenario suite, metric AUCs, floors (CI runs `--quick`).
    Regress(regress::RegressArgs),
    /// Tune Theta = [k_h, lambda] of one adaptation by GD or BO with a chosen metric.
    Tune(tune::TuneArgs),
    /// Train a trajectory encoder (the learned metric) with the triplet loss.
    Train(train::TrainArgs),
    /// Write the project's own handwriting demonstrations to a file (CSV, NPY or MAT).
    Letters(demos::LettersArgs),
    /// Write the project's own pose demonstrations (a scripted pour) as a pose CSV.
    Pour(demos::PourArgs),
    /// Write a robot description the project generates itself (`robot iiwa14`).
    Robot(robot::RobotArgs),
    /// Rewrite `docs/cli.md`, this reference, from the command line's definitions.
    #[command(hide = true)]
    CliReference,
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = stdout_is_open() {
        eprintln!("error: {}", error_text(&e));
        std::process::exit(1);
    }
    let result = match cli.command {
        Command::Adapt(a) => adapt::run(&a),
        Command::Letters(a) => demos::write_letters(&a),
        Command::Pour(a) => demos::write_pour(&a),
        Command::Robot(a) => robot::run(&a),
        Command::Train(a) => match a.training() {
            Ok(train::Training::Letters) => train::run(&a),
            Ok(train::Training::Physics(task)) => physics_training::run(&a, task),
            Err(e) => Err(e),
        },
        Command::Tune(a) => tune::run(&a),
        Command::Sim(a) => simulate::run(&a),
        Command::Regress(a) => regress::run(&a),
        Command::Experiments(a) => experiments::run(&a),
        Command::CliReference => cli_reference::write(<Cli as clap::CommandFactory>::command()),
    };
    // what is still buffered must reach its reader too, or the run failed
    let result = result.and_then(|()| {
        use std::io::Write as _;
        std::io::stdout()
            .flush()
            .map_err(|e| anyhow::Error::new(e).context("writing to standard output"))
    });
    if let Err(e) = result {
        if is_broken_pipe(&e) {
            // the reader went away (`… | head`): stop quietly, as a Unix filter does
            std::process::exit(0);
        }
        eprintln!("error: {}", error_text(&e));
        std::process::exit(1);
    }
}

/// Every command prints its result; a closed standard output would swallow it silently.
/// Rust's runtime reopens a closed descriptor 1 on `/dev/null` for reading and writing before
/// `main`, which a shell's `> /dev/null` (write only) never does: that is how a closed output is
/// told apart from a discarded one (Linux, where `/proc` shows it).
fn stdout_is_open() -> anyhow::Result<()> {
    #[cfg(target_os = "linux")]
    {
        let target = std::fs::read_link("/proc/self/fd/1").ok();
        let flags = std::fs::read_to_string("/proc/self/fdinfo/1")
            .ok()
            .and_then(|info| {
                info.lines()
                    .find_map(|l| l.strip_prefix("flags:"))
                    .and_then(|f| u32::from_str_radix(f.trim(), 8).ok())
            });
        const ACCESS_MODE: u32 = 0o3;
        const READ_WRITE: u32 = 0o2;
        if target.as_deref() == Some(std::path::Path::new("/dev/null"))
            && flags.is_some_and(|f| f & ACCESS_MODE == READ_WRITE)
        {
            anyhow::bail!(
                "standard output is closed, so the result would be lost; redirect it to a file \
                 (or to /dev/null to discard it)"
            );
        }
    }
    Ok(())
}

/// Whether the error is a write to a pipe whose reader has closed it.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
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
