//! `experiments metric|letters --human DIR` as a library: recorded letters dealt into folds, an
//! encoder per fold and training seed (trained without the fold's letters, or reused from a
//! folder when its letters and seed match), every held-out letter scored
//! ([`crate::cross_validation`]), and the report as JSON and markdown with the grid where the
//! learned metric and the judge disagree and the learned metric's worst mistakes.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use lfd_core::{ForcingScaling, Trajectory};
use serde_json::{Value, json};
use siamese::Encoder;
use siamese::triplets::DemoSource;
use tuner::MetricKind;

use crate::cross_validation::{
    BEST_FIFTH_TOLERANCE, CriteriaSummary, GridDisagreement, LetterScore, ScoreOptions, criteria,
    demo_set, grid_disagreement, letter_folds, score_letters,
};
use crate::error::Result;
use crate::experiments::{Case, Grade, SweepSummary, dmp_case, kmp_case};
use crate::letter_training::{LetterRecipe, LetterTraining, TrainedLetters};

/// A cross-validation of the learned metric on recorded letters.
pub struct HumanCv<'a> {
    /// The folder the letters were read from (named in the report).
    pub data: &'a Path,
    /// The recorded letters.
    pub recorded: &'a BTreeMap<char, Vec<Trajectory>>,
    /// Folds.
    pub folds: usize,
    /// Training seeds; each trains one encoder per fold.
    pub train_seeds: u64,
    /// Training triplets per encoder.
    pub triplets: usize,
    /// The triplet recipe, and the file it came from (none: the shipped recipe).
    pub recipe: (LetterRecipe, Option<&'a Path>),
    /// Constraint draws per letter and primitive.
    pub draws: u64,
    /// How the DMP's forcing term follows new endpoints.
    pub scaling: ForcingScaling,
    /// The grades each held-out letter is scored at.
    pub grades: Vec<Grade>,
    /// The learned objective BO tunes (the learned metric, or it plus the desired-point term).
    pub objective: MetricKind,
    /// BO per draw (`experiments letters`).
    pub bo: bool,
    /// Where fold encoders are kept and looked for.
    pub fold_dir: PathBuf,
}

/// One training seed's scores and criteria.
pub struct CvRun {
    /// The training seed.
    pub seed: u64,
    /// Every held-out letter's scores.
    pub scores: Vec<LetterScore>,
    /// The criteria per primitive.
    pub summary: Vec<CriteriaSummary>,
}

/// What a cross-validation found.
pub struct CvReport {
    /// The letters of each fold.
    pub folds: Vec<Vec<char>>,
    /// Per training seed.
    pub runs: Vec<CvRun>,
    /// Where the learned metric and the judge disagree (first training seed).
    pub disagreement: Vec<GridDisagreement>,
}

impl HumanCv<'_> {
    /// Runs every fold and seed; `train` trains an encoder that no saved one stands in for,
    /// `log` hears what is being done.
    pub fn run(
        &self,
        train: &mut dyn FnMut(&LetterTraining) -> Result<TrainedLetters>,
        log: &dyn Fn(&str),
    ) -> Result<CvReport> {
        let letters: Vec<char> = self.recorded.keys().copied().collect();
        let folds = letter_folds(&letters, self.folds)?;
        let source = DemoSource::Recorded(self.recorded.clone());
        let options = |grade| ScoreOptions {
            draws: self.draws,
            scaling: self.scaling,
            bo: self.bo.then_some(self.objective),
            grade,
        };
        let mut runs = Vec::new();
        for seed in 0..self.train_seeds {
            let mut scores: Vec<LetterScore> = Vec::new();
            for (f, held_out) in folds.iter().enumerate() {
                let encoder =
                    self.fold_encoder(&source, &letters, held_out, (f, seed), train, log)?;
                log(&format!(
                    "fold {} of {} (seed {seed}): scoring {}",
                    f + 1,
                    folds.len(),
                    held_out.iter().collect::<String>()
                ));
                let sets: Vec<_> = held_out
                    .iter()
                    .map(|c| demo_set(*c, &self.recorded[c]))
                    .collect();
                for &grade in &self.grades {
                    scores.extend(score_letters(&sets, f, &encoder, &options(grade))?);
                }
            }
            let summary = criteria(&scores);
            runs.push(CvRun {
                seed,
                scores,
                summary,
            });
        }
        let disagreement = runs
            .first()
            .map(|r| grid_disagreement(&r.scores))
            .unwrap_or_default();
        Ok(CvReport {
            folds,
            runs,
            disagreement,
        })
    }

    /// The encoder of fold `f` and `seed`: trained on every letter outside `held_out` (its last
    /// two validate), or the one saved by an earlier run with the same letters and seed.
    fn fold_encoder(
        &self,
        source: &DemoSource,
        letters: &[char],
        held_out: &[char],
        (f, seed): (usize, u64),
        train: &mut dyn FnMut(&LetterTraining) -> Result<TrainedLetters>,
        log: &dyn Fn(&str),
    ) -> Result<Encoder> {
        let mut train_letters: Vec<char> = letters
            .iter()
            .copied()
            .filter(|c| !held_out.contains(c))
            .collect();
        let validation = train_letters.split_off(train_letters.len().saturating_sub(2));
        // a recipe names its weights, so that runs of several recipes can share a folder
        let recipe_tag = self
            .recipe
            .1
            .and_then(|r| r.file_stem())
            .map_or(String::new(), |s| format!("-{}", s.to_string_lossy()));
        let path = self.fold_dir.join(format!(
            "fold{f}-of{}-seed{seed}-{}{recipe_tag}.safetensors",
            self.folds,
            held_out.iter().collect::<String>()
        ));
        if path.exists()
            && let Ok((encoder, meta)) = Encoder::load(&path, 2)
            && meta.train_letters == train_letters.iter().collect::<String>()
            && meta.seed == seed
            && meta.triplets == self.triplets
        {
            return Ok(encoder);
        }
        log(&format!(
            "fold {f}: training on {} (validating on {}), seed {seed}",
            train_letters.iter().collect::<String>(),
            validation.iter().collect::<String>()
        ));
        let training = LetterTraining {
            source,
            train: train_letters,
            validation,
            all: letters.to_vec(),
            triplets: self.triplets,
            epochs: 20,
            members: 1,
            seed,
            recipe: self.recipe.0.clone(),
            demos: Some(self.data.display().to_string()),
        };
        let trained = train(&training)?;
        trained.encoder.save(&path, &trained.metadata)?;
        Ok(trained.encoder)
    }

    /// The report as `human-cv.json` holds it.
    pub fn json(&self, report: &CvReport) -> Value {
        json!({
            "data": self.data.display().to_string(),
            "folds": report.folds.iter().map(|f| f.iter().collect::<String>()).collect::<Vec<_>>(),
            "draws": self.draws,
            "grades": self.grades,
            "best_fifth_tolerance": BEST_FIFTH_TOLERANCE,
            "disagreement": &report.disagreement,
            "runs": report.runs.iter().map(|r| json!({
                "train_seed": r.seed, "letters": r.scores, "criteria": r.summary,
            })).collect::<Vec<_>>(),
        })
    }

    /// The report as `human-cv.md` holds it.
    pub fn markdown(&self, report: &CvReport) -> String {
        let mut md = String::new();
        let _ = writeln!(
            md,
            "# The learned metric on recorded letters, letter-level cross-validation\n\nData: `{}`; folds {}; {} constraint draws per letter, primitive and grade ({}); encoders trained per fold without its letters ({} triplets, recipe {}).\n\nTolerant best fifth: the minimum's judge score within {:.0} % of the sweep's judge range of the fifth-best point's; counts per 10 draws. BO (where run: `experiments letters`): 100 evaluations, seed 0, objective `{}`, compared with the default Theta (6, 1) by the judge.\n",
            self.data.display(),
            report
                .folds
                .iter()
                .map(|f| f.iter().collect::<String>())
                .collect::<Vec<_>>()
                .join(" / "),
            self.draws,
            self.grades
                .iter()
                .map(|g| g.name())
                .collect::<Vec<_>>()
                .join(", "),
            self.triplets,
            self.recipe
                .1
                .map_or("shipped".to_string(), |r| format!("`{}`", r.display())),
            100.0 * BEST_FIFTH_TOLERANCE,
            self.objective.name()
        );
        let _ = writeln!(
            md,
            "| train seed | grade | primitive | letters | mean Spearman: learned | MSE | MLE | Fréchet | median regret: learned | MSE | MLE | Fréchet | tolerant best fifth (of 10): learned | MSE | MLE | Fréchet | strict: learned | BO worsens judge | bars: Spearman / regret / best fifth / BO |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        let yes = |b: bool| if b { "met" } else { "**missed**" };
        for run in &report.runs {
            for c in &run.summary {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} / {} / {} / {} |",
                    run.seed,
                    c.grade.name(),
                    c.primitive,
                    c.letters,
                    metric_cells(&c.mean_spearman, 2),
                    metric_cells(&c.median_regret, 3),
                    metric_cells(&c.mean_tolerant_best_fifth, 1),
                    cell(&c.mean_strict_best_fifth, "learned", 1),
                    c.bo_worsened
                        .map_or("–".to_string(), |(w, n)| format!("{w}/{n}")),
                    yes(c.spearman_bar),
                    yes(c.regret_bar),
                    yes(c.best_fifth_bar),
                    c.bo_bar.map_or("–", yes)
                );
            }
        }
        let _ = writeln!(
            md,
            "\nPer letter (mean Spearman learned / MSE / MLE / Fréchet; tolerant best fifth of the learned metric):\n\n| train seed | letter | fold | grade | primitive | learned | MSE | MLE | Fréchet | learned best fifth | BO worsens |\n|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for run in &report.runs {
            let seed = run.seed;
            for s in &run.scores {
                if let Some(why) = &s.skipped {
                    let _ = writeln!(
                        md,
                        "| {seed} | {} | {} | {} | {} | skipped: {why} |||||||",
                        s.letter,
                        s.fold,
                        s.grade.name(),
                        s.primitive
                    );
                    continue;
                }
                let _ = writeln!(
                    md,
                    "| {seed} | {} | {} | {} | {} | {} | {}/{} | {} |",
                    s.letter,
                    s.fold,
                    s.grade.name(),
                    s.primitive,
                    metric_cells(&s.spearman, 2),
                    s.tolerant_best_fifth.get("learned").copied().unwrap_or(0),
                    s.draws,
                    s.bo_worsened
                        .map_or("–".to_string(), |w| format!("{w}/{}", s.draws))
                );
            }
        }
        disagreement_markdown(&mut md, &report.disagreement);
        md
    }

    /// For each primitive, the two sweeps of the first training seed where the learned
    /// metric's worst preference is largest: the pair it orders against the judge with the
    /// largest judge gap, the judge's choice free of abrupt changes.
    pub fn worst_mistakes(&self, report: &CvReport) -> Result<Vec<Mistake>> {
        let Some(scores) = report.runs.first().map(|r| &r.scores) else {
            return Ok(Vec::new());
        };
        let mut out = Vec::new();
        for primitive in ["dmp", "kmp"] {
            let mut mistakes: Vec<(f64, &LetterScore, &SweepSummary, usize, usize)> = Vec::new();
            for s in scores.iter().filter(|s| s.primitive == primitive) {
                for sweep in &s.sweeps {
                    if let Some((gap, a, b)) = worst_preference(sweep) {
                        mistakes.push((gap, s, sweep, a, b));
                    }
                }
            }
            mistakes.sort_by(|x, y| y.0.total_cmp(&x.0));
            for (k, &(gap, score, sweep, a, b)) in mistakes.iter().take(2).enumerate() {
                let (Some(c), Some(seed)) = (
                    score.letter.chars().next(),
                    sweep
                        .case
                        .rsplit_once("-seed")
                        .and_then(|(_, n)| n.parse::<u64>().ok()),
                ) else {
                    continue;
                };
                let set = demo_set(c, &self.recorded[&c]);
                let case = if primitive == "dmp" {
                    dmp_case(&set, seed, score.grade, self.scaling)?
                } else {
                    kmp_case(&set, seed, score.grade)?
                };
                out.push(Mistake {
                    name: format!("cv-{primitive}-mistake-{k}"),
                    gap,
                    case,
                    sweep: sweep.clone(),
                    judge_prefers: a,
                    learned_prefers: b,
                });
            }
        }
        Ok(out)
    }
}

/// A pair of one sweep that the learned metric orders against the judge.
pub struct Mistake {
    /// The figure's name (`cv-<primitive>-mistake-<k>`).
    pub name: String,
    /// The judge's gap between the two.
    pub gap: f64,
    /// The case the sweep adapted.
    pub case: Case,
    /// The sweep.
    pub sweep: SweepSummary,
    /// The point the judge prefers.
    pub judge_prefers: usize,
    /// The point the learned metric prefers.
    pub learned_prefers: usize,
}

/// The pair `(a, b)` of `sweep` with the largest judge gap on which the learned metric prefers
/// `b` and the judge the smooth `a`.
fn worst_preference(sweep: &SweepSummary) -> Option<(f64, usize, usize)> {
    let p = &sweep.points;
    let mut worst = None;
    for a in 0..p.len() {
        for b in 0..p.len() {
            let gap = p[b].judge - p[a].judge;
            // a spiky "better" adaptation shows the judge's roughness term, not the metric's
            // mistake
            if gap > 0.0
                && !p[a].abrupt
                && p[b].learned < p[a].learned
                && worst.is_none_or(|(g, _, _)| gap > g)
            {
                worst = Some((gap, a, b));
            }
        }
    }
    worst
}

/// One metric's value of `m` with `digits` decimals, or `–`.
fn cell(m: &BTreeMap<String, f64>, metric: &str, digits: usize) -> String {
    m.get(metric)
        .map_or("–".to_string(), |v| format!("{v:.digits$}"))
}

/// The cells of the learned metric, MSE, MLE and Fréchet, in that order.
fn metric_cells(m: &BTreeMap<String, f64>, digits: usize) -> String {
    ["learned", "mse", "mle", "frechet"]
        .map(|k| cell(m, k, digits))
        .join(" | ")
}

/// The grid of rank gaps per primitive: where the learned metric ranks adaptations worse
/// (positive) or better (negative) than the judge, and how often they are abrupt there.
fn disagreement_markdown(md: &mut String, grids: &[GridDisagreement]) {
    for g in grids {
        let (abrupt, smooth) = g.gap_abrupt_smooth;
        let _ = writeln!(
            md,
            "\n## Where the learned metric and the judge disagree: {} sweeps ({} of them, first training seed)\n\nMean learned rank minus judge rank per grid point (positive: the learned metric ranks it worse than the judge), with the share of abrupt adaptations there. Over abrupt adaptations the mean gap is {abrupt:+.1}, over smooth ones {smooth:+.1}.\n",
            g.primitive.to_uppercase(),
            g.sweeps
        );
        let mut ks: Vec<f64> = g.thetas.iter().map(|t| t.k_h).collect();
        ks.dedup();
        let mut ls: Vec<f64> = g.thetas.iter().map(|t| t.lambda).collect();
        ls.sort_by(f64::total_cmp);
        ls.dedup();
        let _ = write!(md, "| k_h \\ lambda |");
        for l in &ls {
            let _ = write!(md, " {l:.0e} |");
        }
        let _ = writeln!(md, "\n|---|{}", "---|".repeat(ls.len()));
        for k in &ks {
            let _ = write!(md, "| {k:.0e} |");
            for l in &ls {
                if let Some(i) = g.thetas.iter().position(|t| t.k_h == *k && t.lambda == *l) {
                    let _ = write!(
                        md,
                        " {:+.1} ({:.0} % abrupt) |",
                        g.rank_gap[i],
                        100.0 * g.abrupt[i]
                    );
                }
            }
            let _ = writeln!(md);
        }
    }
}
