//! Parsers for the command line's point and via-point arguments.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use harness::experiments::DemoSet;
use lfd_core::letters::letter_demos;
use nalgebra::DVector;
use sim::task_frame::FrameChoice;
use tuner::OptimizerKind;

/// `X,Y[,Z…]` as a vector.
pub fn parse_point(text: &str) -> Result<DVector<f64>> {
    let values: Vec<f64> = text
        .split(',')
        .map(|s| {
            s.trim()
                .parse::<f64>()
                .with_context(|| format!("`{s}` in `{text}` is not a number"))
        })
        .collect::<Result<_>>()?;
    if values.iter().any(|v| !v.is_finite()) {
        bail!("`{text}` contains a non-finite value");
    }
    Ok(DVector::from_vec(values))
}

/// A via-point `T:X,Y[,…]` or `T:X,Y,…;VX,VY,…` (time in seconds, position, optional velocity).
pub struct ViaArg {
    /// Time in seconds.
    pub t: f64,
    /// Position.
    pub position: DVector<f64>,
    /// Velocity, if given after a `;`.
    pub velocity: Option<DVector<f64>>,
}

/// Parses [`ViaArg`].
pub fn parse_via(text: &str) -> Result<ViaArg> {
    let (t, rest) = text
        .split_once(':')
        .with_context(|| format!("via-point `{text}` should look like T:X,Y (time in seconds)"))?;
    let t: f64 = t
        .trim()
        .parse()
        .with_context(|| format!("via-point time `{t}` is not a number"))?;
    let (p, v) = match rest.split_once(';') {
        Some((p, v)) => (p, Some(v)),
        None => (rest, None),
    };
    Ok(ViaArg {
        t,
        position: parse_point(p)?,
        velocity: v.map(parse_point).transpose()?,
    })
}

/// Fails unless `value` of `flag` lies in `range`; `why` says what the bound protects.
pub fn check_count(
    flag: &str,
    value: usize,
    range: std::ops::RangeInclusive<usize>,
    why: &str,
) -> Result<()> {
    if !range.contains(&value) {
        anyhow::bail!(
            "{flag} {value}: give {} to {} ({why})",
            range.start(),
            range.end()
        );
    }
    Ok(())
}

/// Flags of `cargo xtask experiments`.
#[derive(Args, Debug)]
pub struct ExperimentArgs {
    /// `metric` (E1) or `letters` (E1–E4).
    pub which: String,
    /// Output folder for the report, JSON and figures.
    #[arg(long, default_value = "out/experiments")]
    pub out: PathBuf,
    /// Number of constraint draws per letter (E1 sweeps; E2/E3 draw summary).
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Encoder weights (default: the shipped letters weights).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Random initialisations (GD) and seeds (BO) of E4.
    #[arg(long, default_value_t = 20)]
    pub inits: usize,
    /// The gradient descent E2–E4 run beside BO: the paper's fixed step (`gd`), a backtracking
    /// line search (`gd-ls`), Adam (`adam`) or Adam with the line search (`adam-ls`).
    #[arg(long, value_enum, default_value = "gd")]
    pub descent: OptimizerKind,
    /// Tune the "learned" runs of E2–E4 with `learned_constrained` (the learned cost plus the
    /// desired-point term) instead of the plain learned cost; cuts stay those of plain `L`.
    #[arg(long)]
    pub composite: bool,
    /// How the DMP's forcing term follows new endpoints: `per-axis` (the method's: each
    /// coordinate scaled by its own gap ratio) or `similarity` (turned and scaled as a whole).
    #[arg(long, default_value = "per-axis")]
    pub dmp_scaling: lfd_core::ForcingScaling,
    /// The two demonstration sets, comma-separated: a letter of the project's handwriting (ten
    /// seeded demos) or `NAME=FILE` (2-D demos from a .mat, .csv or .npy file). E1 adapts the
    /// first with DMP and the second with KMP; E2–E4 adapt both with both.
    #[arg(long, default_value = "A,G", value_delimiter = ',')]
    pub letters: Vec<String>,
    /// Recorded letters (a folder of `<L>.mat|csv|npy`): cross-validate instead — an encoder
    /// trained per fold without the fold's letters scores each of them (E1 sweeps, DMP and KMP;
    /// `letters` adds where BO with the learned metric lands).
    #[arg(long)]
    pub human: Option<PathBuf>,
    /// Folds of the letter-level cross-validation (`--human`).
    #[arg(long, default_value_t = 3)]
    pub folds: usize,
    /// Training seeds per fold (`--human`): the spread of every figure over them.
    #[arg(long, default_value_t = 1)]
    pub train_seeds: u64,
    /// Training triplets per fold's encoder (`--human`).
    #[arg(long, default_value_t = 60000)]
    pub triplets: usize,
    /// A letter recipe (TOML) for the fold encoders (`--human`; default: the shipped recipe).
    #[arg(long)]
    pub recipe: Option<PathBuf>,
}

/// The two sets `--letters` names.
pub fn demo_sets(args: &ExperimentArgs) -> Result<[DemoSet; 2]> {
    let [first, second] = args.letters.as_slice() else {
        bail!(
            "--letters takes two entries (the first for E1's DMP sweep, the second for its KMP \
             sweep), got {}",
            args.letters.len()
        );
    };
    Ok([demo_set(first)?, demo_set(second)?])
}

/// One `--letters` entry: a letter of the project's handwriting or `NAME=FILE`.
pub fn demo_set(entry: &str) -> Result<DemoSet> {
    let entry = entry.trim();
    let (name, demos) = match entry.split_once('=') {
        Some((name, file)) => {
            let name = name.trim();
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                bail!(
                    "--letters entry `{entry}`: the name before `=` names report rows and \
                     figure files; use letters, digits or `_`"
                );
            }
            if file.trim().is_empty() {
                bail!("--letters entry `{entry}`: give a demonstration file after `=`");
            }
            let demos =
                harness::letter_training::load_letter_file(std::path::Path::new(file.trim()))?;
            (name.to_string(), demos)
        }
        None => {
            let mut letters = entry.chars();
            let (Some(letter), None) = (letters.next(), letters.next()) else {
                bail!(
                    "--letters entry `{entry}`: give one letter of the project's handwriting \
                     (e.g. `A`) or `NAME=FILE`"
                );
            };
            (letter.to_string(), letter_demos(letter, 10, 0)?)
        }
    };
    if demos.is_empty() {
        bail!("--letters entry `{entry}`: no demonstrations");
    }
    Ok(DemoSet { name, demos })
}

/// `--frame` flag.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum FrameArg {
    /// The task frame: at the hole (peg) or the block, x toward the target (push).
    Task,
    /// World coordinates.
    World,
}

impl FrameArg {
    /// The library's choice.
    pub(crate) fn choice(self) -> FrameChoice {
        match self {
            FrameArg::Task => FrameChoice::Task,
            FrameArg::World => FrameChoice::World,
        }
    }
}
