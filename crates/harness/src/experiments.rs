//! The letter experiments' cases (E1–E4): a primitive adapted to drawn constraints as a
//! function of `Theta`, the sweep grids, and the judge's verdict on an adaptation.

use lfd_core::gmm::GmmConfig;
use lfd_core::gmr::{self, DEFAULT_REFERENCE_POINTS};
use lfd_core::kmp::KmpConfig;
use lfd_core::{Constraints, Theta, Trajectory, ViaPoint, Waypoint, metrics};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

use serde::Serialize;
use siamese::LearnedMetric;
use siamese::judge::{Judgement, judge};
use tuner::FittedPrimitive;

use crate::error::{HarnessError, Result};
use crate::stats::{argmin, ranks, spearman};

/// Demonstrations of one letter (or any 2-D motion) that the experiments adapt.
pub struct DemoSet {
    /// The name its cases carry (`A-dmp-seed0`).
    pub name: String,
    /// The demonstrations: DMP draws take one each, KMP draws a window of up to five.
    pub demos: Vec<Trajectory>,
}

impl DemoSet {
    /// One `--letters` entry: a letter of the project's handwriting or `NAME=FILE`.
    pub fn parse(entry: &str) -> Result<DemoSet> {
        let entry = entry.trim();
        let (name, demos) = match entry.split_once('=') {
            Some((name, file)) => {
                let name = name.trim();
                if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                    return Err(HarnessError::Invalid(format!(
                        "--letters entry `{entry}`: the name before `=` names report rows and \
                         figure files; use letters, digits or `_`"
                    )));
                }
                if file.trim().is_empty() {
                    return Err(HarnessError::Invalid(format!(
                        "--letters entry `{entry}`: give a demonstration file after `=`"
                    )));
                }
                let demos =
                    crate::letter_training::load_letter_file(std::path::Path::new(file.trim()))?;
                (name.to_string(), demos)
            }
            None => {
                let mut letters = entry.chars();
                let (Some(letter), None) = (letters.next(), letters.next()) else {
                    return Err(HarnessError::Invalid(format!(
                        "--letters entry `{entry}`: give one letter of the project's handwriting \
                         (e.g. `A`) or `NAME=FILE`"
                    )));
                };
                (
                    letter.to_string(),
                    lfd_core::letters::letter_demos(letter, 10, 0)?,
                )
            }
        };
        if demos.is_empty() {
            return Err(HarnessError::Invalid(format!(
                "--letters entry `{entry}`: no demonstrations"
            )));
        }
        Ok(DemoSet { name, demos })
    }
}

/// A primitive fitted to a drawn setting, as a function of Theta.
pub struct Case {
    /// Name, e.g. `A-dmp-seed0`.
    pub name: String,
    /// Demonstrations to draw.
    pub demos: Vec<Trajectory>,
    /// The primitive with the setting's desired points and its reference.
    pub primitive: FittedPrimitive,
    /// KMP reference precisions, for MLE.
    pub precisions: Option<Vec<DMatrix<f64>>>,
}

impl Case {
    /// The demo (DMP) or reference mean (KMP) the metrics compare with.
    pub fn reference(&self) -> &Trajectory {
        self.primitive.reference()
    }

    /// The desired points.
    pub fn constraints(&self) -> &Constraints {
        self.primitive.constraints()
    }

    /// The adapted trajectory at `theta`.
    pub fn adapt(&self, theta: Theta) -> tuner::Result<Trajectory> {
        self.primitive.adapt(theta)
    }

    /// The reference mapped onto the new start and end by the similarity transform: with only
    /// a start and end to meet, the judge's ideal adaptation (via-points are ignored, so for
    /// KMP cases it is a reference, not a target). `None` when the constraints lack a start or
    /// end.
    pub fn shape_preserving(&self) -> Result<Option<Trajectory>> {
        let constraints = self.constraints();
        let (Some(start), Some(end)) = (&constraints.start, &constraints.end) else {
            return Ok(None);
        };
        let r = self.reference();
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
}

/// How far a drawn setting moves the demonstration's start and end, as a fraction of its
/// size: E1 asks its question at each.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Grade {
    /// Start and end moved 10–25 % of the size (the via-point 5–15 %).
    Near,
    /// Start and end moved 25–50 % (the via-point 12.5–30 %).
    Far,
    /// Start and end moved 50–100 % (the via-point 25–60 %): beyond what the letter
    /// weights were trained on.
    Extrapolation,
}

impl Grade {
    /// Every grade, nearest first.
    pub const ALL: [Grade; 3] = [Grade::Near, Grade::Far, Grade::Extrapolation];

    /// The grades `text` names: `all`, or names separated by commas (`near,far`), each once,
    /// nearest first.
    pub fn list(text: &str) -> Result<Vec<Grade>> {
        if text.trim() == "all" {
            return Ok(Grade::ALL.to_vec());
        }
        let mut grades = Vec::new();
        for name in text.split(',').map(str::trim) {
            let grade = Grade::ALL
                .into_iter()
                .find(|g| g.name() == name)
                .ok_or_else(|| {
                    HarnessError::Invalid(format!(
                        "--grade {text}: `{name}` is not a grade; give near, far, \
                         extrapolation (comma-separated) or all"
                    ))
                })?;
            if !grades.contains(&grade) {
                grades.push(grade);
            }
        }
        grades.sort();
        Ok(grades)
    }

    /// `near`, `far` or `extrapolation`.
    pub fn name(self) -> &'static str {
        match self {
            Grade::Near => "near",
            Grade::Far => "far",
            Grade::Extrapolation => "extrapolation",
        }
    }

    /// The range of the start's and end's displacement, as fractions of the size.
    pub fn endpoint_range(self) -> (f64, f64) {
        match self {
            Grade::Near => (0.1, 0.25),
            Grade::Far => (0.25, 0.5),
            Grade::Extrapolation => (0.5, 1.0),
        }
    }

    /// The range of a KMP via-point's displacement: in proportion to the endpoints' (half
    /// their lower bound to 0.6 of their upper).
    pub fn via_range(self) -> (f64, f64) {
        let (lo, hi) = self.endpoint_range();
        (0.5 * lo, 0.6 * hi)
    }

    /// What a case of this grade adds to its name: nothing for `near` (the cases E1 has always
    /// drawn), `-far` or `-extrapolation` otherwise.
    fn tag(self) -> String {
        match self {
            Grade::Near => String::new(),
            other => format!("-{}", other.name()),
        }
    }
}

fn offset(rng: &mut ChaCha8Rng, size: f64, (lo, hi): (f64, f64)) -> DVector<f64> {
    let a = rng.random_range(0.0..std::f64::consts::TAU);
    let r = rng.random_range(lo..hi) * size;
    DVector::from_vec(vec![r * a.cos(), r * a.sin()])
}

/// DMP on one demo of `set` (the `seed`-th, cyclically) with a new start and end drawn from
/// `seed`, moved as far as `grade` says.
pub fn dmp_case(
    set: &DemoSet,
    seed: u64,
    grade: Grade,
    scaling: lfd_core::ForcingScaling,
) -> Result<Case> {
    let index = seed as usize % set.demos.len();
    let demo = set.demos[index].clone();
    let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
    let size = demo.extent();
    let start = demo.start() + offset(&mut rng, size, grade.endpoint_range());
    let end = demo.end() + offset(&mut rng, size, grade.endpoint_range());
    let primitive = FittedPrimitive::dmp(&demo, scaling, &Constraints::start_end(start, end))
        .map_err(|e| {
            HarnessError::Invalid(format!(
                "fitting the DMP to demonstration {index} of {}: {e}",
                set.name
            ))
        })?;
    Ok(Case {
        name: format!("{}-dmp{}-seed{seed}", set.name, grade.tag()),
        demos: vec![demo],
        primitive,
        precisions: None,
    })
}

/// Demonstrations a KMP case fits its GMM/GMR reference to.
const KMP_DEMOS: usize = 5;

/// KMP on a window of five demos of `set` (fewer if it has fewer; the window moves with
/// `seed`) with a new start, a via-point and a new end from `seed`, moved as far as `grade`
/// says.
pub fn kmp_case(set: &DemoSet, seed: u64, grade: Grade) -> Result<Case> {
    let all = &set.demos;
    if all.len() < 2 {
        return Err(HarnessError::Invalid(format!(
            "{}: KMP learns from several demonstrations, the set holds {}",
            set.name,
            all.len()
        )));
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
    let via_pos = mean.sample(t_via).0 + offset(&mut rng, size, grade.via_range());
    let constraints = Constraints {
        start: Some(Waypoint::position(
            mean.start() + offset(&mut rng, size, grade.endpoint_range()),
        )),
        via: vec![ViaPoint {
            t: t_via,
            point: Waypoint::position(via_pos),
        }],
        end: Some(Waypoint::position(
            mean.end() + offset(&mut rng, size, grade.endpoint_range()),
        )),
    };
    Ok(Case {
        name: format!("{}-kmp{}-seed{seed}", set.name, grade.tag()),
        precisions: Some(metrics::precisions(&reference.covariances)?),
        primitive: FittedPrimitive::kmp(&reference, &constraints, KmpConfig::default())?,
        demos,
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

pub use siamese::judge::ABRUPT_JERK_RATIO;
/// Shape residual (fraction of the demo's RMS radius) above which it is distorted.
pub const DISTORTED_SHAPE: f64 = 0.10;
/// Constraint error (fraction of the letter's size) above which a desired point is missed.
pub const MISSED_CONSTRAINT: f64 = 0.02;

/// What the judge says of one adaptation, with the thresholds above applied.
#[derive(Serialize, Clone, Debug)]
pub struct Verdict {
    /// The judge's scores.
    pub judge: Judgement,
    /// Largest desired-point error / letter size.
    pub constraint_error: f64,
    /// Jerk ratio above [`ABRUPT_JERK_RATIO`].
    pub abrupt: bool,
    /// Shape residual above [`DISTORTED_SHAPE`].
    pub distorted: bool,
    /// A desired point missed by more than [`MISSED_CONSTRAINT`].
    pub misses: bool,
}

/// The judge's verdict on `adapted` as an adaptation of `case`.
pub fn verdict(case: &Case, adapted: &Trajectory) -> Result<Verdict> {
    let j = judge(case.reference(), adapted, case.constraints())?;
    let constraint_error = case.constraints().errors(adapted).max() / case.reference().extent();
    Ok(Verdict {
        abrupt: j.abrupt,
        distorted: j.shape > DISTORTED_SHAPE,
        misses: constraint_error > MISSED_CONSTRAINT,
        judge: j,
        constraint_error,
    })
}

/// One `Theta` of an E1 sweep: every metric's cost and the judge's verdict.
#[derive(Clone, Debug, Serialize)]
pub struct SweepPoint {
    /// The swept `Theta`.
    pub theta: Theta,
    /// Learned cost.
    pub learned: f64,
    /// MSE to the reference.
    pub mse: f64,
    /// MLE to the reference (KMP cases).
    pub mle: Option<f64>,
    /// Discrete Fréchet distance to the reference.
    pub frechet: f64,
    /// The judge's total score (lower is better).
    pub judge: f64,
    /// The judge's verdict: an abrupt change (jerk ratio above the E2/E3 threshold).
    pub abrupt: bool,
}

/// Experiment E1 on one case: how each metric ranks the sweep against the judge.
#[derive(Clone, Debug, Serialize)]
pub struct SweepSummary {
    /// The case's name.
    pub case: String,
    /// Spearman correlation of each metric with the judge over the sweep.
    pub spearman: BTreeMap<String, f64>,
    /// The judge's rank (1 = best) of each metric's minimum.
    pub argmin_judge_rank: BTreeMap<String, f64>,
    /// `(J(argmin) - J_best) / (J_worst - J_best)` over the sweep: 0 when the metric's minimum is
    /// the judge's best, small when it sits on a plateau of near-equal good adaptations.
    pub argmin_judge_regret: BTreeMap<String, f64>,
    /// Every point of the sweep, in grid order.
    pub points: Vec<SweepPoint>,
    /// The pair `(better, worse)` with the largest judge gap on which the classic metric
    /// prefers the worse and the learned metric the better, the better one free of abrupt
    /// changes.
    pub pair: Option<(usize, usize)>,
}

/// Sweeps `case` over its [`sweep_grid`] with the learned metric of `encoder`: the summary,
/// and the adapted trajectories in grid order.
pub fn sweep(case: &Case, encoder: &siamese::Encoder) -> Result<(SweepSummary, Vec<Trajectory>)> {
    let learned = LearnedMetric::new(encoder, case.reference())?;
    let mut pts = Vec::new();
    let mut trajs = Vec::new();
    for theta in sweep_grid(case.primitive.kind() == tuner::PrimitiveKind::Kmp) {
        let t = case.adapt(theta)?;
        let verdict = verdict(case, &t)?;
        pts.push(SweepPoint {
            theta,
            learned: learned.cost(&t)?,
            mse: metrics::mse(&t, case.reference())?,
            mle: case
                .precisions
                .as_ref()
                .map(|p| metrics::mle(&t, case.reference(), p))
                .transpose()?,
            frechet: metrics::frechet(&t, case.reference())?,
            judge: verdict.judge.total,
            abrupt: verdict.abrupt,
        });
        trajs.push(t);
    }
    let col = |f: &dyn Fn(&SweepPoint) -> f64| pts.iter().map(f).collect::<Vec<f64>>();
    let j = col(&|p| p.judge);
    let judge_rank = ranks(&j);
    let (mut corr, mut rank, mut regret) = (BTreeMap::new(), BTreeMap::new(), BTreeMap::new());
    let (j_best, j_worst) = j
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let mut metrics_list: Vec<(&str, Vec<f64>)> = vec![
        ("learned", col(&|p| p.learned)),
        ("mse", col(&|p| p.mse)),
        ("frechet", col(&|p| p.frechet)),
    ];
    if case.primitive.kind() == tuner::PrimitiveKind::Kmp {
        metrics_list.push(("mle", col(&|p| p.mle.unwrap_or(f64::NAN))));
    }
    for (name, v) in &metrics_list {
        corr.insert(name.to_string(), spearman(v, &j));
        rank.insert(name.to_string(), judge_rank[argmin(v)]);
        regret.insert(
            name.to_string(),
            (j[argmin(v)] - j_best) / (j_worst - j_best).max(1e-300),
        );
    }
    // a pair where the classic metric prefers the worse adaptation and the learned one the
    // better, the better one free of abrupt changes (a spiky "better" shows nothing)
    let classic = if case.primitive.kind() == tuner::PrimitiveKind::Kmp {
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
    Ok((
        SweepSummary {
            case: case.name.clone(),
            spearman: corr,
            argmin_judge_rank: rank,
            argmin_judge_regret: regret,
            points: pts,
            pair,
        },
        trajs,
    ))
}

/// Tolerance of the tolerant best-fifth count, as a fraction of the sweep's judge range.
pub const BEST_FIFTH_TOLERANCE: f64 = 0.01;

/// Whether a metric's sweep minimum is among the judge's best fifth.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct BestFifth {
    /// Its judge rank is at most `n / 5`.
    pub strict: bool,
    /// Its judge score is within [`BEST_FIFTH_TOLERANCE`] of the sweep's judge range of the
    /// fifth-best point's (near-ties count).
    pub tolerant: bool,
}

/// [`BestFifth`] of `metric`'s minimum over `summary`'s sweep (`None` when the sweep has no
/// such metric, e.g. MLE on a DMP case).
pub fn best_fifth(summary: &SweepSummary, metric: &str) -> Option<BestFifth> {
    let values: Vec<f64> = summary
        .points
        .iter()
        .map(|p| match metric {
            "learned" => Some(p.learned),
            "mse" => Some(p.mse),
            "mle" => p.mle,
            "frechet" => Some(p.frechet),
            _ => None,
        })
        .collect::<Option<_>>()?;
    if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let judge: Vec<f64> = summary.points.iter().map(|p| p.judge).collect();
    let chosen = judge[crate::stats::argmin(&values)];
    let mut sorted = judge.clone();
    sorted.sort_by(f64::total_cmp);
    let fifth = (sorted.len() / 5).max(1);
    let boundary = sorted[fifth - 1];
    let range = sorted[sorted.len() - 1] - sorted[0];
    Some(BestFifth {
        strict: chosen <= boundary,
        tolerant: chosen <= boundary + BEST_FIFTH_TOLERANCE * range,
    })
}

/// One family of E1's cases (a demo set, a primitive, a grade) under one metric, over its
/// draws.
#[derive(Clone, Debug, Serialize)]
pub struct GradeRow {
    /// The cases' common name (`A-dmp`, `G-kmp-far` …).
    pub family: String,
    /// How far the draws moved the endpoints.
    pub grade: Grade,
    /// The primitive.
    pub primitive: tuner::PrimitiveKind,
    /// `learned`, `mse`, `mle` or `frechet`.
    pub metric: String,
    /// Draws with a finite Spearman for this metric.
    pub draws: usize,
    /// Mean Spearman with the judge.
    pub mean_spearman: f64,
    /// Draws whose minimum has a judge rank of at most 5 of 25.
    pub best_fifth: usize,
    /// Draws whose minimum is in the best fifth with near-ties ([`BestFifth::tolerant`]).
    pub tolerant_best_fifth: usize,
    /// Median judge regret of the minimum.
    pub median_regret: f64,
    /// Largest judge regret of the minimum.
    pub largest_regret: f64,
}

/// E1's rows: per grade, the DMP family of `names[0]` and the KMP family of `names[1]`, per
/// metric, over `summaries` (cases named as [`dmp_case`] and [`kmp_case`] name them).
pub fn grade_rows(summaries: &[SweepSummary], names: [&str; 2], grades: &[Grade]) -> Vec<GradeRow> {
    let mut out = Vec::new();
    for &grade in grades {
        for (name, primitive, kind) in [
            (names[0], "dmp", tuner::PrimitiveKind::Dmp),
            (names[1], "kmp", tuner::PrimitiveKind::Kmp),
        ] {
            let family = format!("{name}-{primitive}{}", grade.tag());
            for metric in ["learned", "mse", "mle", "frechet"] {
                let of =
                    |v: &BTreeMap<String, f64>| v.get(metric).copied().filter(|x| x.is_finite());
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
                let regrets: Vec<f64> = rows
                    .iter()
                    .filter_map(|s| of(&s.argmin_judge_regret))
                    .collect();
                out.push(GradeRow {
                    family: family.clone(),
                    grade,
                    primitive: kind,
                    metric: metric.to_string(),
                    draws: rows.len(),
                    mean_spearman: rows.iter().filter_map(|s| of(&s.spearman)).sum::<f64>() / n,
                    best_fifth: rows
                        .iter()
                        .filter(|s| of(&s.argmin_judge_rank).is_some_and(|r| r <= 5.0))
                        .count(),
                    tolerant_best_fifth: rows
                        .iter()
                        .filter(|s| best_fifth(s, metric).is_some_and(|b| b.tolerant))
                        .count(),
                    median_regret: crate::stats::median(&regrets),
                    largest_regret: regrets.iter().copied().fold(f64::NAN, f64::max),
                });
            }
        }
    }
    out
}

/// E1's report (`e1-metric.md`): each case's Spearman and the judge's rank of each metric's
/// minimum, then per family of cases over the `draws` ([`grade_rows`]) the mean Spearman,
/// the best-fifth counts and the regrets.
pub fn e1_markdown(
    meta: &siamese::EncoderMetadata,
    summaries: &[SweepSummary],
    rows: &[GradeRow],
    draws: u64,
) -> String {
    use std::fmt::Write as _;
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
    for s in summaries {
        let g = |v: &BTreeMap<String, f64>, k: &str| {
            v.get(k)
                .copied()
                .filter(|x| x.is_finite())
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
        "\nOver the {} draws of each grade (start and end moved 10–25 % of the size: near; 25–50 %: far; 50–100 %: extrapolation): mean Spearman, how often the metric's minimum is in the judge's best fifth (rank <= 5; tolerant: within {:.0} % of the judge's range of the fifth-best), and the judge regret of the minimum, `(J(argmin) - J_best) / (J_worst - J_best)` (0 = the judge's best; the judge's top ranks are often a plateau of near-equal adaptations, where a rank says little and the regret says how much worse the chosen adaptation is).\n\n| cases | grade | metric | mean Spearman | min in best fifth | tolerant | median regret | largest regret |\n|---|---|---|---|---|---|---|---|",
        draws,
        100.0 * BEST_FIFTH_TOLERANCE
    );
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} | {}/{} | {}/{} | {:.3} | {:.3} |",
            r.family,
            r.grade.name(),
            r.metric,
            r.mean_spearman,
            r.best_fifth,
            r.draws,
            r.tolerant_best_fifth,
            r.draws,
            r.median_regret,
            r.largest_regret
        );
    }
    let _ = writeln!(
        md,
        "\nFigures `e1-<case>-pair.png` show, where one exists, the pair with the largest judge gap on which MSE (DMP) or MLE (KMP) prefers the worse adaptation and the learned metric the better one, the better one without an abrupt change (jerk ratio <= {ABRUPT_JERK_RATIO})."
    );
    md
}
