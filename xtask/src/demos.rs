//! Where a command's demonstrations come from: a file (`--demos`) or the built-in letters.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use lfd_core::gmm::GmmConfig;
use lfd_core::gmr::{self, DEFAULT_REFERENCE_POINTS};
use lfd_core::io;
use lfd_core::kmp::KmpConfig;
use lfd_core::letters::{Handwriting, available_letters};
use lfd_core::{Constraints, Trajectory, ViaPoint, Waypoint};
use nalgebra::DVector;
use tuner::{FittedPrimitive, PrimitiveKind};

use crate::args::{parse_point, parse_via};

/// Demonstration source flags shared by every command that adapts.
#[derive(Args, Clone, Debug)]
pub struct DemoArgs {
    /// Built-in handwriting letter (A, G, …) used when no --demos file is given.
    #[arg(long, default_value = "A")]
    pub letter: char,
    /// Demonstrations from a file: .mat (PbDlib letters layout), .csv or .npy.
    #[arg(long)]
    pub demos: Option<PathBuf>,
    /// Which demonstration the DMP uses (0-based).
    #[arg(long, default_value_t = 0)]
    pub demo_index: usize,
    /// How many demonstrations KMP's GMM uses.
    #[arg(long, default_value_t = 5)]
    pub n_demos: usize,
    /// Seed of the built-in handwriting generator.
    #[arg(long, default_value_t = 0)]
    pub demo_seed: u64,
    /// Resample every demonstration evenly in time to N points (for recordings longer than a
    /// primitive can factor; off by default).
    #[arg(long)]
    pub resample: Option<usize>,
}

impl DemoArgs {
    /// All demonstrations: the file's, or 10 built-in ones of the letter.
    pub fn load_all(&self) -> Result<Vec<Trajectory>> {
        let demos = match &self.demos {
            Some(path) => io::load_demos(path)?,
            None => Handwriting::default().demos(self.letter, 10, self.demo_seed)?,
        };
        match self.resample {
            None => Ok(demos),
            Some(n) if (3..=lfd_core::linalg::MAX_DENSE_SYSTEM).contains(&n) => demos
                .iter()
                .map(|d| d.resample(n).map_err(Into::into))
                .collect(),
            Some(n) => bail!(
                "--resample {n}: resample to between 3 and {} points",
                lfd_core::linalg::MAX_DENSE_SYSTEM
            ),
        }
    }

    /// The one demonstration a DMP learns from.
    pub fn single(&self) -> Result<Trajectory> {
        let mut all = self.load_all()?;
        if self.demo_index >= all.len() {
            bail!(
                "--demo-index {} but {} holds {} demonstrations",
                self.demo_index,
                self.describe(),
                all.len()
            );
        }
        Ok(all.swap_remove(self.demo_index))
    }

    /// The first `--n-demos` demonstrations.
    pub fn several(&self) -> Result<Vec<Trajectory>> {
        let all = self.load_all()?;
        if self.n_demos == 0 {
            bail!("--n-demos must be at least 1");
        }
        if all.len() < self.n_demos {
            bail!(
                "--n-demos {} but {} holds only {} demonstrations",
                self.n_demos,
                self.describe(),
                all.len()
            );
        }
        Ok(all.into_iter().take(self.n_demos).collect())
    }

    /// The DMP learned from `demo` (this source's `--demo-index`), a failure naming both.
    pub fn fit_dmp(
        &self,
        demo: &Trajectory,
        scaling: lfd_core::ForcingScaling,
    ) -> Result<lfd_core::GpDmp> {
        lfd_core::GpDmp::fit_scaled(demo, scaling).map_err(|e| {
            // the library says what is wrong; which flag fixes it is the command line's to say
            let fix = if matches!(e, lfd_core::LfdError::TooLarge { .. }) {
                " (pass --resample N)"
            } else {
                ""
            };
            anyhow::Error::new(e).context(format!(
                "fitting the DMP to demonstration {} of {}{fix}",
                self.demo_index,
                self.describe()
            ))
        })
    }

    /// A human-readable name of the source.
    pub fn describe(&self) -> String {
        match &self.demos {
            Some(p) => p.display().to_string(),
            None => format!("built-in letter {}", self.letter),
        }
    }
}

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

/// Most demonstrations per letter `letters` writes (a PbDlib letter file holds about 10).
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

/// The desired-point flags shared by `adapt` and `tune`.
#[derive(Args, Debug)]
pub struct PointArgs {
    /// New start X,Y[,Z] (DMP default: the demonstration's; KMP: the reference's stays).
    #[arg(long, allow_hyphen_values = true)]
    pub start: Option<String>,
    /// New end X,Y[,Z] (DMP default: the demonstration's; KMP: the reference's stays).
    #[arg(long, allow_hyphen_values = true)]
    pub end: Option<String>,
    /// Via-point T:X,Y or T:X,Y;VX,VY (KMP; time in seconds of the demonstration's clock);
    /// repeatable.
    #[arg(long, allow_hyphen_values = true)]
    pub via: Vec<String>,
}

impl PointArgs {
    /// The constraints these flags describe; see [`constraints_from`].
    pub fn constraints(&self, demo: &Trajectory, fill_endpoints: bool) -> Result<Constraints> {
        constraints_from(&self.start, &self.end, &self.via, demo, fill_endpoints)
    }
}

/// Builds the constraints from the flags. With `fill_endpoints` (DMP), the demonstration's own
/// start and end stand in for those not given; otherwise (KMP) they stay unconstrained and the
/// reference's own points remain.
pub fn constraints_from(
    start: &Option<String>,
    end: &Option<String>,
    via: &[String],
    demo: &Trajectory,
    fill_endpoints: bool,
) -> Result<Constraints> {
    let endpoint = |given: &Option<String>, own: DVector<f64>| -> Result<Option<Waypoint>> {
        Ok(match given {
            Some(s) => Some(Waypoint::position(parse_point(s)?)),
            None if fill_endpoints => Some(Waypoint::position(own)),
            None => None,
        })
    };
    let start = endpoint(start, demo.start())?;
    let end = endpoint(end, demo.end())?;
    let via = via
        .iter()
        .map(|v| {
            let v = parse_via(v)?;
            Ok(ViaPoint {
                t: v.t,
                point: Waypoint {
                    position: v.position,
                    velocity: v.velocity,
                    covariance: None,
                },
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let c = Constraints { start, via, end };
    c.validate(demo.dim(), demo.start_time(), demo.end_time())?;
    Ok(c)
}

impl DemoArgs {
    /// The primitive `model` fitted to these demonstrations with the desired points `points`
    /// gives, and the demonstrations it was fitted to (for figures). A DMP takes the
    /// `--demo-index`-th demonstration and its own start and end where none is given; KMP the
    /// first `--n-demos`, its GMR reference keeping its own points where none is given.
    pub fn fit(
        &self,
        model: PrimitiveKind,
        scaling: lfd_core::ForcingScaling,
        points: &PointArgs,
    ) -> Result<(FittedPrimitive, Vec<Trajectory>)> {
        match model {
            PrimitiveKind::Dmp => {
                let demo = self.single()?;
                let c = points.constraints(&demo, true)?;
                if !c.via.is_empty() {
                    bail!(
                        "--via is not supported by --model dmp (a DMP adapts start and end only); use --model kmp"
                    );
                }
                let dmp = self.fit_dmp(&demo, scaling)?;
                Ok((FittedPrimitive::from_dmp(dmp, &c)?, vec![demo]))
            }
            PrimitiveKind::Kmp => {
                let demos = self.several()?;
                let reference = gmr::reference_from_demos(
                    &demos,
                    &GmmConfig::default(),
                    DEFAULT_REFERENCE_POINTS,
                )?;
                let c = points.constraints(&reference.mean, false)?;
                let kmp = FittedPrimitive::kmp(&reference, &c, KmpConfig::default())?;
                Ok((kmp, demos))
            }
        }
    }
}
