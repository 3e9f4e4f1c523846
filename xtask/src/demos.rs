//! `cargo xtask letters` and `pour`: the project's own handwriting and pose demonstrations
//! written to files.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use lfd_core::io;
use lfd_core::letters::{Handwriting, available_letters};

/// Flags of `cargo xtask letters`.
#[derive(Args, Debug)]
pub struct LettersArgs {
    /// Letters to write (default: all available).
    #[arg(long)]
    pub letters: Option<String>,
    /// Demonstrations per letter.
    #[arg(long, default_value_t = 10)]
    pub count: usize,
    /// Generator seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder; one `<L>.<format>` file per letter.
    #[arg(long, default_value = "out/letters")]
    pub out: PathBuf,
    /// csv, npy or mat.
    #[arg(long, default_value = "mat")]
    pub format: String,
}

/// Most demonstrations per file `letters` and `pour` write (a PbDlib letter file holds about 10).
const MAX_LETTER_COUNT: usize = 1_000;

/// Writes the built-in demonstrations, one file per letter.
pub fn write_letters(args: &LettersArgs) -> Result<()> {
    let letters: Vec<char> = match &args.letters {
        Some(s) => s.chars().filter(|c| c.is_alphabetic()).collect(),
        None => available_letters(),
    };
    if args.count == 0 || args.count > MAX_LETTER_COUNT {
        bail!(
            "--count {}: write between 1 and {MAX_LETTER_COUNT} demonstrations per letter",
            args.count
        );
    }
    if letters.is_empty() {
        bail!("--letters names no letter; e.g. --letters AG");
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    for c in letters {
        let demos = Handwriting::default().demos(c, args.count, args.seed)?;
        let path = args.out.join(format!("{c}.{}", args.format));
        let bytes = match args.format.as_str() {
            "csv" => io::csv::to_string(&demos).into_bytes(),
            "npy" => io::npy::to_bytes(&demos)?,
            "mat" => io::mat::to_bytes(&demos),
            other => bail!("--format {other}: use csv, npy or mat"),
        };
        io::write_output(&path, &bytes)?;
        outln!("wrote {}", path.display())?;
    }
    Ok(())
}

/// Flags of `cargo xtask pour`.
#[derive(Args, Debug)]
pub struct PourArgs {
    /// Demonstrations to write.
    #[arg(long, default_value_t = 4)]
    pub count: usize,
    /// Generator seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The pose CSV to write (`demo,t,x,y,z,qw,qx,qy,qz`).
    #[arg(long, default_value = "out/pour.csv")]
    pub out: PathBuf,
}

/// Writes the scripted pours ([`lfd_core::pose::pour_demos`]) as one pose CSV.
pub fn write_pour(args: &PourArgs) -> Result<()> {
    if args.count == 0 || args.count > MAX_LETTER_COUNT {
        bail!(
            "--count {}: write between 1 and {MAX_LETTER_COUNT} demonstrations",
            args.count
        );
    }
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let poses = lfd_core::pose::pour_demos(args.count, args.seed)?;
    io::csv::write_poses(&args.out, &poses)?;
    outln!("wrote {}", args.out.display())?;
    Ok(())
}
