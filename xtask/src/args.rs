//! Flags and checks several commands share: `experiments`' flags, `--letters` entries and
//! count bounds.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use harness::experiments::DemoSet;
use tuner::OptimizerKind;

/// Fails before any work when an output flag's file (`files`: flag and path) or folder
/// (`folders`) cannot be written.
pub fn check_outputs(
    files: &[(&str, Option<&std::path::Path>)],
    folders: &[(&str, Option<&std::path::Path>)],
) -> Result<()> {
    use anyhow::Context as _;
    for &(flag, path) in files {
        if let Some(path) = path {
            lfd_core::io::check_output(path)
                .with_context(|| format!("{flag} {}: cannot be written", path.display()))?;
        }
    }
    for &(flag, dir) in folders {
        if let Some(dir) = dir {
            lfd_core::io::check_output_dir(dir)
                .with_context(|| format!("{flag} {}: cannot be written", dir.display()))?;
        }
    }
    Ok(())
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
    /// How the DMP's forcing term follows new endpoints: `similarity` (turned and scaled as a
    /// whole; the default: on recorded letters the method's per-axis sweeps rank as noise) or
    /// `per-axis` (the method's: each coordinate scaled by its own gap ratio).
    #[arg(long, default_value = "similarity")]
    pub dmp_scaling: lfd_core::ForcingScaling,
    /// How far E1's draws move start and end, as a share of the letter's size: `near`
    /// (10–25 %), `far` (25–50 %), `extrapolation` (50–100 %; a KMP via-point in proportion),
    /// several comma-separated, or `all`. Each grade gets its rows, and `e1-grades-*.png`
    /// (or `human-cv-grades-*.png`) draws the scores against the grade.
    #[arg(long, default_value = "near")]
    pub grade: String,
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
    Ok([DemoSet::parse(first)?, DemoSet::parse(second)?])
}

/// `path` with `-<suffix>` added to its stem (`adapt.png` -> `adapt-orientation.png`): a
/// second figure beside the one a flag names.
pub fn beside(path: &std::path::Path, suffix: &str) -> std::path::PathBuf {
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("figure");
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("png");
    path.with_file_name(format!("{stem}-{suffix}.{ext}"))
}
