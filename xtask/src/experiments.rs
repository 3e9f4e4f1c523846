//! `cargo xtask experiments metric`: experiment E1, does the learned metric rank adaptations like
//! the evaluation judge where MSE/MLE and Fréchet do not?

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use lfd_core::gmm::GmmConfig;
use lfd_core::gmr::{self, DEFAULT_REFERENCE_POINTS};
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::letters::letter_demos;
use lfd_core::{Constraints, GpDmp, Theta, Trajectory, ViaPoint, Waypoint, metrics};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use serde_json::json;
use siamese::LearnedMetric;
use tuner::Adapter;

use crate::models::load_encoder;
use crate::plot::{self, Curve};
use crate::stats::{argmin, median, ranks, spearman};
use crate::tuning_experiments::{ABRUPT_JERK_RATIO, verdict};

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
    /// Gradient descent with a backtracking line search (`gd-ls`) instead of the paper's
    /// fixed step (`gd`) in E2–E4.
    #[arg(long)]
    pub line_search: bool,
    /// Adam's steps instead of plain gradient descent's in E2–E4 (with `--line-search`, both).
    #[arg(long)]
    pub adam: bool,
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
}

/// Demonstrations of one letter (or any 2-D motion) that the experiments adapt.
pub struct DemoSet {
    /// The name its cases carry (`A-dmp-seed0`).
    pub name: String,
    /// The demonstrations: DMP draws take one each, KMP draws a window of up to five.
    pub demos: Vec<Trajectory>,
}

impl DemoSet {
    /// One `--letters` entry: a letter of the project's handwriting or `NAME=FILE`.
    pub fn from_entry(entry: &str) -> Result<Self> {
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
                let demos = crate::demos::load_letter_file(std::path::Path::new(file.trim()))?;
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
    Ok([DemoSet::from_entry(first)?, DemoSet::from_entry(second)?])
}

/// A model adapted to fixed constraints, as a function of Theta.
pub struct Case {
    /// Name, e.g. `A-dmp-seed0`.
    pub name: String,
    /// The demo (DMP) or reference mean (KMP) the metrics compare with.
    pub reference: Trajectory,
    /// Demonstrations to draw.
    pub demos: Vec<Trajectory>,
    /// The constraints.
    pub constraints: Constraints,
    /// KMP reference precisions, for MLE.
    pub precisions: Option<Vec<DMatrix<f64>>>,
    /// KMP reference covariances (the MLE objective builds its own precisions).
    pub covariances: Option<Vec<DMatrix<f64>>>,
    /// The model behind the adaptation.
    pub model: CaseModel,
}

/// The movement primitive of a [`Case`] with its constraints applied.
pub enum CaseModel {
    /// DMP with a new start and goal.
    Dmp(GpDmp, DVector<f64>, DVector<f64>),
    /// KMP with its desired points inserted.
    Kmp(Kmp),
}

impl Case {
    /// The adapted trajectory at `theta`.
    pub fn adapt(&self, theta: Theta) -> lfd_core::Result<Trajectory> {
        match &self.model {
            CaseModel::Dmp(dmp, start, goal) => dmp.adapt(theta, start, goal),
            CaseModel::Kmp(kmp) => kmp.predict(theta),
        }
    }

    /// The reference mapped onto the new start and end by the similarity transform: with only
    /// a start and end to meet, the judge's ideal adaptation (via-points are ignored, so for
    /// KMP cases it is a reference, not a target). `None` when the constraints lack a start or
    /// end.
    pub fn shape_preserving(&self) -> Result<Option<Trajectory>> {
        let (Some(start), Some(end)) = (&self.constraints.start, &self.constraints.end) else {
            return Ok(None);
        };
        let r = &self.reference;
        let Some(mapped) = siamese::shape::similarity_map(
            r.positions(),
            (&r.start(), &r.end()),
            (&start.position, &end.position),
            f64::INFINITY,
        ) else {
            return Ok(None);
        };
        Ok(Some(Trajectory::from_positions(
            r.times().to_vec(),
            mapped,
        )?))
    }

    /// The tuner's view of the model.
    pub fn adapter(&self) -> Adapter<'_> {
        match &self.model {
            CaseModel::Dmp(dmp, start, goal) => Adapter::Dmp {
                dmp,
                start: start.clone(),
                goal: goal.clone(),
            },
            CaseModel::Kmp(kmp) => Adapter::Kmp(kmp),
        }
    }
}

fn offset(rng: &mut ChaCha8Rng, size: f64, lo: f64, hi: f64) -> DVector<f64> {
    let a = rng.random_range(0.0..std::f64::consts::TAU);
    let r = rng.random_range(lo..hi) * size;
    DVector::from_vec(vec![r * a.cos(), r * a.sin()])
}

/// DMP on one demo of `set` (the `seed`-th, cyclically) with a new start and end drawn from
/// `seed` (moved 10–25 % of the size).
pub fn dmp_case(set: &DemoSet, seed: u64, scaling: lfd_core::ForcingScaling) -> Result<Case> {
    let index = seed as usize % set.demos.len();
    let demo = set.demos[index].clone();
    let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
    let size = demo.extent();
    let start = demo.start() + offset(&mut rng, size, 0.1, 0.25);
    let end = demo.end() + offset(&mut rng, size, 0.1, 0.25);
    let dmp = GpDmp::fit_scaled(&demo, scaling)
        .with_context(|| format!("fitting the DMP to demonstration {index} of {}", set.name))?;
    Ok(Case {
        name: format!("{}-dmp-seed{seed}", set.name),
        reference: dmp.demo().clone(),
        demos: vec![demo],
        constraints: Constraints::start_end(start.clone(), end.clone()),
        precisions: None,
        covariances: None,
        model: CaseModel::Dmp(dmp, start, end),
    })
}

/// Demonstrations a KMP case fits its GMM/GMR reference to.
const KMP_DEMOS: usize = 5;

/// KMP on a window of five demos of `set` (fewer if it has fewer; the window moves with
/// `seed`) with a new start, a via-point and a new end from `seed`.
pub fn kmp_case(set: &DemoSet, seed: u64) -> Result<Case> {
    let all = &set.demos;
    if all.len() < 2 {
        bail!(
            "{}: KMP learns from several demonstrations, the set holds {}",
            set.name,
            all.len()
        );
    }
    let window = all.len().min(KMP_DEMOS);
    let k = seed as usize % (all.len() - window + 1);
    let demos: Vec<Trajectory> = all[k..k + window].to_vec();
    let reference =
        gmr::reference_from_demos(&demos, &GmmConfig::default(), DEFAULT_REFERENCE_POINTS)?;
    let mut rng = ChaCha8Rng::seed_from_u64(200 + seed);
    let mean = &reference.mean;
    let size = mean.extent();
    let t_via = mean.start_time() + rng.random_range(0.35..0.65) * mean.duration();
    let via_pos = mean.sample(t_via).0 + offset(&mut rng, size, 0.05, 0.15);
    let constraints = Constraints {
        start: Some(Waypoint::position(
            mean.start() + offset(&mut rng, size, 0.1, 0.25),
        )),
        via: vec![ViaPoint {
            t: t_via,
            point: Waypoint::position(via_pos),
        }],
        end: Some(Waypoint::position(
            mean.end() + offset(&mut rng, size, 0.1, 0.25),
        )),
    };
    let kmp = Kmp::new(&reference, &constraints, KmpConfig::default())?;
    Ok(Case {
        name: format!("{}-kmp-seed{seed}", set.name),
        reference: reference.mean.clone(),
        precisions: Some(metrics::precisions(&reference.covariances)?),
        covariances: Some(reference.covariances.clone()),
        demos,
        constraints,
        model: CaseModel::Kmp(kmp),
    })
}

/// The sweep grids: 5 x 5 values of Theta.
pub fn sweep_grid(kmp: bool) -> Vec<Theta> {
    let ks: [f64; 5] = if kmp {
        [1.0, 10.0, 100.0, 1e3, 1e4]
    } else {
        [10.0, 100.0, 1e3, 1e4, 1e5]
    };
    let ls: [f64; 5] = if kmp {
        [1e-4, 1e-2, 1.0, 10.0, 100.0]
    } else {
        [1e-6, 1e-4, 1e-2, 1.0, 100.0]
    };
    ks.iter()
        .flat_map(|&k| ls.iter().map(move |&l| Theta::new(k, l)))
        .collect()
}

#[derive(Serialize)]
struct SweepPoint {
    theta: Theta,
    learned: f64,
    mse: f64,
    mle: Option<f64>,
    frechet: f64,
    judge: f64,
    /// The judge's verdict: an abrupt change (jerk ratio above the E2/E3 threshold).
    abrupt: bool,
}

#[derive(Serialize)]
struct SweepSummary {
    case: String,
    spearman: serde_json::Value,
    argmin_judge_rank: serde_json::Value,
    /// `(J(argmin) - J_best) / (J_worst - J_best)` over the sweep: 0 when the metric's minimum is
    /// the judge's best, small when it sits on a plateau of near-equal good adaptations.
    argmin_judge_regret: serde_json::Value,
    points: Vec<SweepPoint>,
    pair: Option<(usize, usize)>,
}

/// Runs `cargo xtask experiments`.
pub fn run(args: &ExperimentArgs) -> Result<()> {
    if !(1..=1_000).contains(&args.seeds) {
        bail!(
            "--seeds {}: give 1 to 1000 constraint draws per case (each one tunes and scores \
             every metric)",
            args.seeds
        );
    }
    lfd_core::io::check_output_dir(&args.out)
        .with_context(|| format!("--out {}: the report cannot be written", args.out.display()))?;
    match args.which.as_str() {
        "metric" => metric(args),
        "letters" => {
            metric(args)?;
            crate::tuning_experiments::run(args)
        }
        other => bail!("unknown experiment `{other}`: use `metric` (E1) or `letters` (E1–E4)"),
    }
}

/// Experiment E1.
fn metric(args: &ExperimentArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)?;
    let (encoder, meta) = load_encoder(args.weights.as_deref(), 2)?;
    let sets = demo_sets(args)?;
    let mut summaries = Vec::new();
    for seed in 0..args.seeds {
        for case in [
            dmp_case(&sets[0], seed, args.dmp_scaling)?,
            kmp_case(&sets[1], seed)?,
        ] {
            let learned = LearnedMetric::new(&encoder, &case.reference)?;
            let mut pts = Vec::new();
            let mut trajs = Vec::new();
            for theta in sweep_grid(case.precisions.is_some()) {
                let t = case.adapt(theta)?;
                let verdict = verdict(&case, &t)?;
                pts.push(SweepPoint {
                    theta,
                    learned: learned.cost(&t)?,
                    mse: metrics::mse(&t, &case.reference)?,
                    mle: case
                        .precisions
                        .as_ref()
                        .map(|p| metrics::mle(&t, &case.reference, p))
                        .transpose()?,
                    frechet: metrics::frechet(&t, &case.reference)?,
                    judge: verdict.judge.total,
                    abrupt: verdict.abrupt,
                });
                trajs.push(t);
            }
            let col = |f: &dyn Fn(&SweepPoint) -> f64| pts.iter().map(f).collect::<Vec<f64>>();
            let j = col(&|p| p.judge);
            let judge_rank = ranks(&j);
            let mut corr = serde_json::Map::new();
            let mut rank = serde_json::Map::new();
            let mut regret = serde_json::Map::new();
            let (j_best, j_worst) = j
                .iter()
                .fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            let mut metrics_list: Vec<(&str, Vec<f64>)> = vec![
                ("learned", col(&|p| p.learned)),
                ("mse", col(&|p| p.mse)),
                ("frechet", col(&|p| p.frechet)),
            ];
            if case.precisions.is_some() {
                metrics_list.push(("mle", col(&|p| p.mle.unwrap_or(f64::NAN))));
            }
            for (name, v) in &metrics_list {
                corr.insert(name.to_string(), json!(spearman(v, &j)));
                rank.insert(name.to_string(), json!(judge_rank[argmin(v)]));
                regret.insert(
                    name.to_string(),
                    json!((j[argmin(v)] - j_best) / (j_worst - j_best).max(1e-300)),
                );
            }
            // a pair where the classic metric prefers the worse adaptation and the learned one the
            // better, the better one free of abrupt changes (a spiky "better" shows nothing)
            let classic = if case.precisions.is_some() {
                col(&|p| p.mle.unwrap_or(f64::NAN))
            } else {
                col(&|p| p.mse)
            };
            let lc = col(&|p| p.learned);
            let mut pair = None;
            let mut best_gap = 0.0;
            for a in 0..pts.len() {
                for b in 0..pts.len() {
                    if j[a] < j[b]
                        && !pts[a].abrupt
                        && classic[a] > classic[b]
                        && lc[a] < lc[b]
                        && j[b] - j[a] > best_gap
                    {
                        best_gap = j[b] - j[a];
                        pair = Some((a, b));
                    }
                }
            }
            if let Some((good, bad)) = pair {
                let mut curves = plot::demo_curves(&case.demos);
                let name_of = |i: usize| {
                    format!(
                        "k_h={:.0e}, lambda={:.0e}",
                        pts[i].theta.k_h, pts[i].theta.lambda
                    )
                };
                curves.push(Curve {
                    label: format!("judge & learned prefer ({})", name_of(good)),
                    trajectory: &trajs[good],
                    color: plot::ADAPTED,
                    width: 3,
                });
                curves.push(Curve {
                    label: format!(
                        "{} prefers ({})",
                        if case.precisions.is_some() {
                            "MLE"
                        } else {
                            "MSE"
                        },
                        name_of(bad)
                    ),
                    trajectory: &trajs[bad],
                    color: plot::BASELINE,
                    width: 3,
                });
                plot::xy(
                    &args.out.join(format!("e1-{}-pair.png", case.name)),
                    &format!("E1 {}", case.name),
                    &curves,
                    &crate::adapt::desired_xy(&case.constraints),
                )?;
            }
            summaries.push(SweepSummary {
                case: case.name.clone(),
                spearman: corr.into(),
                argmin_judge_rank: rank.into(),
                argmin_judge_regret: regret.into(),
                points: pts,
                pair,
            });
        }
    }
    let json_path = args.out.join("e1-metric.json");
    lfd_core::io::write_output(
        &json_path,
        serde_json::to_string_pretty(&json!({"weights": meta, "cases": summaries}))?.as_bytes(),
    )?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# E1 — metric validity\n\nEncoder: validation accuracy {:.3} on held-out letters {}, trained on {} triplets (seed {}).\n",
        meta.validation_accuracy, meta.heldout_letters, meta.triplets, meta.seed
    );
    let _ = writeln!(
        md,
        "Spearman correlation with the evaluation judge over a 25-point Theta sweep (higher is better), and the judge's rank (1 = best of 25) of each metric's minimum.\n"
    );
    let _ = writeln!(
        md,
        "| case | learned | MSE | MLE | Fréchet | rank of min: learned | MSE | MLE | Fréchet |\n|---|---|---|---|---|---|---|---|---|"
    );
    for s in &summaries {
        let g = |v: &serde_json::Value, k: &str| {
            v.get(k)
                .and_then(|x| x.as_f64())
                .map(|x| format!("{x:.2}"))
                .unwrap_or("–".into())
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            s.case,
            g(&s.spearman, "learned"),
            g(&s.spearman, "mse"),
            g(&s.spearman, "mle"),
            g(&s.spearman, "frechet"),
            g(&s.argmin_judge_rank, "learned"),
            g(&s.argmin_judge_rank, "mse"),
            g(&s.argmin_judge_rank, "mle"),
            g(&s.argmin_judge_rank, "frechet")
        );
    }
    let _ = writeln!(
        md,
        "\nOver the {} draws: mean Spearman, how often the metric's minimum is in the judge's best fifth (rank <= 5), and the judge regret of the minimum, `(J(argmin) - J_best) / (J_worst - J_best)` (0 = the judge's best; the judge's top ranks are often a plateau of near-equal adaptations, where a rank says little and the regret says how much worse the chosen adaptation is).\n\n| cases | metric | mean Spearman | min in best fifth | median regret | largest regret |\n|---|---|---|---|---|---|",
        args.seeds
    );
    let families = [
        format!("{}-dmp", sets[0].name),
        format!("{}-kmp", sets[1].name),
    ];
    for family in &families {
        for metric in ["learned", "mse", "mle", "frechet"] {
            let of = |v: &serde_json::Value| v.get(metric).and_then(|x| x.as_f64());
            let rows: Vec<&SweepSummary> = summaries
                .iter()
                .filter(|s| {
                    s.case
                        .strip_prefix(family.as_str())
                        .is_some_and(|rest| rest.starts_with("-seed"))
                        && of(&s.spearman).is_some()
                })
                .collect();
            if rows.is_empty() {
                continue;
            }
            let n = rows.len() as f64;
            let mean_rho = rows.iter().filter_map(|s| of(&s.spearman)).sum::<f64>() / n;
            let fifth = rows
                .iter()
                .filter(|s| of(&s.argmin_judge_rank).is_some_and(|r| r <= 5.0))
                .count();
            let regrets: Vec<f64> = rows
                .iter()
                .filter_map(|s| of(&s.argmin_judge_regret))
                .collect();
            let _ = writeln!(
                md,
                "| {family} | {metric} | {mean_rho:.2} | {fifth}/{} | {:.3} | {:.3} |",
                rows.len(),
                median(&regrets),
                regrets.iter().copied().fold(f64::NAN, f64::max)
            );
        }
    }
    let _ = writeln!(
        md,
        "\nFigures `e1-<case>-pair.png` show, where one exists, the pair with the largest judge gap on which MSE (DMP) or MLE (KMP) prefers the worse adaptation and the learned metric the better one, the better one without an abrupt change (jerk ratio <= {ABRUPT_JERK_RATIO})."
    );
    lfd_core::io::write_output(&args.out.join("e1-metric.md"), md.as_bytes())?;
    out!("{md}")?;
    Ok(())
}
