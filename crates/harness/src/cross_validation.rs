//! Letter-level cross-validation of the learned metric on recorded letters: the letters split
//! into folds, an encoder trained per fold without its letters ([`crate::letter_training`]),
//! and each held-out letter scored by E1's sweeps (DMP and KMP) and, optionally, by where BO
//! with the learned metric lands against the default `Theta`.
//!
//! The criteria: mean Spearman with the judge per metric; whether a metric's sweep minimum is
//! in the judge's best fifth, strictly (judge rank <= n / 5) or within a tolerance of 1 % of the
//! sweep's judge range of the fifth-best point ([`BestFifth`]); BO worsening the judge.

use std::collections::BTreeMap;

use lfd_core::{ForcingScaling, Trajectory};
use rayon::prelude::*;
use serde::Serialize;
use tuner::{BoConfig, MetricKind};

use crate::error::{HarnessError, Result};
use crate::experiments::{Case, DemoSet, Grade, SweepSummary, dmp_case, kmp_case, sweep};
use crate::tuning_experiments::tuned_run;
use tuner::Optimizer;

pub use crate::experiments::{BEST_FIFTH_TOLERANCE, BestFifth, best_fifth};

/// The letters dealt into `k` folds round-robin in the given order (fold `i` holds letters
/// `i, i + k, …`).
pub fn letter_folds(letters: &[char], k: usize) -> Result<Vec<Vec<char>>> {
    if k < 2 || k > letters.len() {
        return Err(HarnessError::Invalid(format!(
            "{k} folds of {} letters: cross-validation needs 2 to {} folds",
            letters.len(),
            letters.len()
        )));
    }
    let mut folds = vec![Vec::new(); k];
    for (i, &c) in letters.iter().enumerate() {
        folds[i % k].push(c);
    }
    Ok(folds)
}

/// One held-out letter and primitive over its constraint draws.
#[derive(Clone, Debug, Serialize)]
pub struct LetterScore {
    /// The letter.
    pub letter: String,
    /// `dmp` or `kmp`.
    pub primitive: &'static str,
    /// How far the draws moved the endpoints.
    pub grade: Grade,
    /// The fold whose encoder scored it.
    pub fold: usize,
    /// Constraint draws.
    pub draws: usize,
    /// Mean Spearman with the judge per metric.
    pub spearman: BTreeMap<String, f64>,
    /// Draws whose minimum is strictly in the judge's best fifth, per metric.
    pub strict_best_fifth: BTreeMap<String, usize>,
    /// Draws whose minimum is in the best fifth with near-ties, per metric.
    pub tolerant_best_fifth: BTreeMap<String, usize>,
    /// Median judge regret of each metric's minimum.
    pub median_regret: BTreeMap<String, f64>,
    /// Draws where BO with the learned metric landed on a worse judge score than the default
    /// `Theta`'s (when BO was run).
    pub bo_worsened: Option<usize>,
    /// The judge regret of each BO result against the sweep's best and range (when BO was run).
    pub bo_regret: Vec<f64>,
    /// Each BO result's judge minus the default Theta's, over the sweep's judge range: how much
    /// BO worsened (positive) or improved the judge (when BO was run).
    pub bo_judge_change: Vec<f64>,
    /// Why the primitive could not adapt this letter (e.g. a DMP on a closed letter, whose
    /// start and goal coincide); the other fields are then empty.
    pub skipped: Option<String>,
    /// Draws skipped because the primitive could not adapt the draw's demonstration.
    pub skipped_draws: usize,
    /// Each scored draw's sweep (every point's costs and judge), in draw order.
    pub sweeps: Vec<SweepSummary>,
}

/// What [`score_letter`] does per draw.
#[derive(Clone, Copy, Debug)]
pub struct ScoreOptions {
    /// Constraint draws (seeds `0..draws`).
    pub draws: u64,
    /// How the DMP's forcing term follows new endpoints.
    pub scaling: ForcingScaling,
    /// Also tune each draw with BO (100 evaluations, seed 0) and this objective (the learned
    /// metric, or it plus the desired-point term).
    pub bo: Option<MetricKind>,
    /// How far the draws move the endpoints.
    pub grade: Grade,
}

/// Scores one held-out letter with `encoder`: its DMP and KMP sweeps over `options.draws`.
pub fn score_letter(
    set: &DemoSet,
    fold: usize,
    encoder: &siamese::Encoder,
    options: &ScoreOptions,
) -> Result<[LetterScore; 2]> {
    Ok([
        score_primitive(set, "dmp", fold, encoder, options, &|seed| {
            dmp_case(set, seed, options.grade, options.scaling)
        })?,
        score_primitive(set, "kmp", fold, encoder, options, &|seed| {
            kmp_case(set, seed, options.grade)
        })?,
    ])
}

/// One letter and primitive over the draws; `case_of` builds a draw's case.
fn score_primitive(
    set: &DemoSet,
    primitive: &'static str,
    fold: usize,
    encoder: &siamese::Encoder,
    options: &ScoreOptions,
    case_of: &dyn Fn(u64) -> Result<Case>,
) -> Result<LetterScore> {
    let mut summaries = Vec::new();
    let mut worsened = 0;
    let mut bo_regret = Vec::new();
    let mut skipped_draws = Vec::new();
    let mut bo_change = Vec::new();
    for seed in 0..options.draws {
        // a primitive that cannot represent a demonstration (a DMP on a closed letter, whose
        // start and goal coincide) skips that draw
        let case = match case_of(seed) {
            Ok(case) => case,
            Err(e @ HarnessError::Invalid(_)) => {
                skipped_draws.push(e.to_string());
                continue;
            }
            Err(e) => return Err(e),
        };
        let (summary, _) = sweep(&case, encoder)?;
        if let Some(objective) = options.bo {
            let bo = Optimizer::Bo(BoConfig {
                seed: 0,
                ..BoConfig::default()
            });
            let (run, _, _) = tuned_run(&case, objective, &bo, encoder)?;
            worsened += (run.verdict.judge.total > run.default_judge) as usize;
            let judge: Vec<f64> = summary.points.iter().map(|p| p.judge).collect();
            let (lo, hi) = judge
                .iter()
                .fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            bo_regret.push((run.verdict.judge.total - lo) / (hi - lo).max(1e-300));
            bo_change.push((run.verdict.judge.total - run.default_judge) / (hi - lo).max(1e-300));
        }
        summaries.push(summary);
    }
    let mut score = summarise(
        &set.name,
        (primitive, options.grade),
        fold,
        &summaries,
        options.bo.map(|_| worsened),
        bo_regret,
    );
    if summaries.is_empty() {
        score.skipped = skipped_draws.first().cloned();
    }
    score.bo_judge_change = bo_change;
    score.skipped_draws = skipped_draws.len();
    Ok(score)
}

/// [`score_letter`] for every set of one fold, in parallel; scores in the sets' order.
pub fn score_letters(
    sets: &[DemoSet],
    fold: usize,
    encoder: &siamese::Encoder,
    options: &ScoreOptions,
) -> Result<Vec<LetterScore>> {
    let scored: Vec<Result<[LetterScore; 2]>> = sets
        .par_iter()
        .map(|set| score_letter(set, fold, encoder, options))
        .collect();
    let mut out = Vec::new();
    for s in scored {
        out.extend(s?);
    }
    Ok(out)
}

fn summarise(
    letter: &str,
    (primitive, grade): (&'static str, Grade),
    fold: usize,
    summaries: &[SweepSummary],
    bo_worsened: Option<usize>,
    bo_regret: Vec<f64>,
) -> LetterScore {
    let mut spearman = BTreeMap::new();
    let mut strict = BTreeMap::new();
    let mut tolerant = BTreeMap::new();
    let mut median_regret = BTreeMap::new();
    for metric in ["learned", "mse", "mle", "frechet"] {
        let rhos: Vec<f64> = summaries
            .iter()
            .filter_map(|s| s.spearman.get(metric).copied())
            .filter(|r| r.is_finite())
            .collect();
        if rhos.is_empty() {
            continue;
        }
        spearman.insert(
            metric.to_string(),
            rhos.iter().sum::<f64>() / rhos.len() as f64,
        );
        let fifths: Vec<BestFifth> = summaries
            .iter()
            .filter_map(|s| best_fifth(s, metric))
            .collect();
        strict.insert(
            metric.to_string(),
            fifths.iter().filter(|f| f.strict).count(),
        );
        tolerant.insert(
            metric.to_string(),
            fifths.iter().filter(|f| f.tolerant).count(),
        );
        let regrets: Vec<f64> = summaries
            .iter()
            .filter_map(|s| s.argmin_judge_regret.get(metric).copied())
            .collect();
        median_regret.insert(metric.to_string(), crate::stats::median(&regrets));
    }
    LetterScore {
        letter: letter.to_string(),
        primitive,
        grade,
        fold,
        draws: summaries.len(),
        spearman,
        strict_best_fifth: strict,
        tolerant_best_fifth: tolerant,
        median_regret,
        bo_worsened,
        bo_regret,
        bo_judge_change: vec![],
        skipped: None,
        skipped_draws: 0,
        sweeps: summaries.to_vec(),
    }
}

/// One primitive's criteria at one grade over every held-out letter.
#[derive(Clone, Debug, Serialize)]
pub struct CriteriaSummary {
    /// `dmp` or `kmp`.
    pub primitive: &'static str,
    /// How far the draws moved the endpoints.
    pub grade: Grade,
    /// Letters scored.
    pub letters: usize,
    /// Mean over letters of the mean Spearman, per metric.
    pub mean_spearman: BTreeMap<String, f64>,
    /// Mean over letters of the tolerant best-fifth count (out of the draws), per metric.
    pub mean_tolerant_best_fifth: BTreeMap<String, f64>,
    /// Mean over letters of the strict best-fifth count, per metric.
    pub mean_strict_best_fifth: BTreeMap<String, f64>,
    /// Median judge regret of the minimum over every scored draw, per metric.
    pub median_regret: BTreeMap<String, f64>,
    /// BO with the learned metric worsened the judge on this many of `bo_draws`.
    pub bo_worsened: Option<(usize, usize)>,
    /// The learned metric's mean Spearman is at least every classic metric's and 0.7.
    pub spearman_bar: bool,
    /// The learned metric's tolerant best-fifth count is at least 7 in 10 on average.
    pub best_fifth_bar: bool,
    /// The learned metric's median regret is at most every classic metric's.
    pub regret_bar: bool,
    /// BO worsens the judge on at most 1 in 10 draws (when BO was run).
    pub bo_bar: Option<bool>,
}

/// The criteria per grade and primitive over `scores`.
pub fn criteria(scores: &[LetterScore]) -> Vec<CriteriaSummary> {
    Grade::ALL
        .into_iter()
        .flat_map(|grade| ["dmp", "kmp"].map(|primitive| (grade, primitive)))
        .filter_map(|(grade, primitive)| {
            let rows: Vec<&LetterScore> = scores
                .iter()
                .filter(|s| s.primitive == primitive && s.grade == grade && s.skipped.is_none())
                .collect();
            if rows.is_empty() {
                return None;
            }
            let mean = |f: &dyn Fn(&LetterScore) -> Option<f64>| {
                let v: Vec<f64> = rows.iter().filter_map(|s| f(s)).collect();
                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
            };
            let mut mean_spearman = BTreeMap::new();
            let mut tolerant = BTreeMap::new();
            let mut strict = BTreeMap::new();
            let mut median_regret = BTreeMap::new();
            for metric in ["learned", "mse", "mle", "frechet"] {
                let regrets: Vec<f64> = rows
                    .iter()
                    .flat_map(|s| &s.sweeps)
                    .filter_map(|sweep| sweep.argmin_judge_regret.get(metric).copied())
                    .filter(|r| r.is_finite())
                    .collect();
                if !regrets.is_empty() {
                    median_regret.insert(metric.to_string(), crate::stats::median(&regrets));
                }
                if let Some(m) = mean(&|s| s.spearman.get(metric).copied()) {
                    mean_spearman.insert(metric.to_string(), m);
                }
                // counts scaled to 10 draws, so the bar reads "7 in 10" whatever the draws
                let per_ten = |counts: &BTreeMap<String, usize>, s: &LetterScore| {
                    counts
                        .get(metric)
                        .map(|&c| 10.0 * c as f64 / s.draws.max(1) as f64)
                };
                if let Some(m) = mean(&|s| per_ten(&s.tolerant_best_fifth, s)) {
                    tolerant.insert(metric.to_string(), m);
                }
                if let Some(m) = mean(&|s| per_ten(&s.strict_best_fifth, s)) {
                    strict.insert(metric.to_string(), m);
                }
            }
            let learned = mean_spearman.get("learned").copied().unwrap_or(f64::NAN);
            let spearman_bar = learned >= 0.7
                && mean_spearman
                    .iter()
                    .filter(|(k, _)| k.as_str() != "learned")
                    .all(|(_, &v)| learned >= v);
            let best_fifth_bar = tolerant.get("learned").is_some_and(|&t| t >= 7.0);
            let learned_regret = median_regret.get("learned").copied().unwrap_or(f64::NAN);
            let regret_bar = median_regret
                .iter()
                .filter(|(k, _)| k.as_str() != "learned")
                .all(|(_, &v)| learned_regret <= v);
            let bo = rows
                .iter()
                .map(|s| s.bo_worsened.map(|w| (w, s.draws)))
                .collect::<Option<Vec<_>>>()
                .map(|v| v.iter().fold((0, 0), |(w, n), &(a, b)| (w + a, n + b)));
            Some(CriteriaSummary {
                primitive,
                grade,
                letters: rows.len(),
                mean_spearman,
                mean_tolerant_best_fifth: tolerant,
                mean_strict_best_fifth: strict,
                median_regret,
                bo_worsened: bo,
                spearman_bar,
                best_fifth_bar,
                regret_bar,
                bo_bar: bo.map(|(w, n)| 10 * w <= n),
            })
        })
        .collect()
}

/// Where on the sweep grid the learned metric and the judge disagree, for one primitive.
#[derive(Clone, Debug, Serialize)]
pub struct GridDisagreement {
    /// `dmp` or `kmp`.
    pub primitive: &'static str,
    /// The grid, in sweep order.
    pub thetas: Vec<lfd_core::Theta>,
    /// Mean over sweeps of (learned rank - judge rank) per grid point: positive where the
    /// learned metric ranks the point worse than the judge does.
    pub rank_gap: Vec<f64>,
    /// Mean over sweeps of |learned rank - judge rank| per grid point.
    pub abs_rank_gap: Vec<f64>,
    /// Fraction of sweeps in which the point's adaptation is abrupt (the judge's verdict).
    pub abrupt: Vec<f64>,
    /// Mean rank gap over the abrupt and over the smooth adaptations.
    pub gap_abrupt_smooth: (f64, f64),
    /// Sweeps counted.
    pub sweeps: usize,
}

/// [`GridDisagreement`] per primitive over every scored sweep of `scores`.
pub fn grid_disagreement(scores: &[LetterScore]) -> Vec<GridDisagreement> {
    ["dmp", "kmp"]
        .into_iter()
        .filter_map(|primitive| {
            let sweeps: Vec<&SweepSummary> = scores
                .iter()
                .filter(|s| s.primitive == primitive)
                .flat_map(|s| &s.sweeps)
                .collect();
            let first = sweeps.first()?;
            let n = first.points.len();
            let mut gap = vec![0.0; n];
            let mut abs_gap = vec![0.0; n];
            let mut abrupt = vec![0.0; n];
            let (mut by_abrupt, mut by_smooth) = ((0.0, 0usize), (0.0, 0usize));
            let mut counted = 0;
            for sweep in &sweeps {
                if sweep.points.len() != n {
                    continue;
                }
                counted += 1;
                let learned: Vec<f64> = sweep.points.iter().map(|p| p.learned).collect();
                let judge: Vec<f64> = sweep.points.iter().map(|p| p.judge).collect();
                let (rl, rj) = (crate::stats::ranks(&learned), crate::stats::ranks(&judge));
                for i in 0..n {
                    let d = rl[i] - rj[i];
                    gap[i] += d;
                    abs_gap[i] += d.abs();
                    let side = if sweep.points[i].abrupt {
                        abrupt[i] += 1.0;
                        &mut by_abrupt
                    } else {
                        &mut by_smooth
                    };
                    side.0 += d;
                    side.1 += 1;
                }
            }
            let scale = 1.0 / counted.max(1) as f64;
            let mean = |(sum, k): (f64, usize)| if k == 0 { f64::NAN } else { sum / k as f64 };
            Some(GridDisagreement {
                primitive,
                thetas: first.points.iter().map(|p| p.theta).collect(),
                rank_gap: gap.iter().map(|g| g * scale).collect(),
                abs_rank_gap: abs_gap.iter().map(|g| g * scale).collect(),
                abrupt: abrupt.iter().map(|a| a * scale).collect(),
                gap_abrupt_smooth: (mean(by_abrupt), mean(by_smooth)),
                sweeps: counted,
            })
        })
        .collect()
}

/// A held-out letter's demonstrations as a [`DemoSet`] named by the letter.
pub fn demo_set(letter: char, demos: &[Trajectory]) -> DemoSet {
    DemoSet {
        name: letter.to_string(),
        demos: demos.to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::SweepPoint;
    use lfd_core::Theta;

    fn summary(learned: &[f64], judge: &[f64]) -> SweepSummary {
        SweepSummary {
            case: "X-dmp-seed0".into(),
            spearman: BTreeMap::new(),
            argmin_judge_rank: BTreeMap::new(),
            argmin_judge_regret: BTreeMap::new(),
            points: learned
                .iter()
                .zip(judge)
                .map(|(&l, &j)| SweepPoint {
                    theta: Theta::DEFAULT,
                    learned: l,
                    mse: l,
                    mle: None,
                    frechet: l,
                    judge: j,
                    abrupt: false,
                })
                .collect(),
            pair: None,
        }
    }

    #[test]
    fn grid_disagreement_is_the_mean_rank_gap_per_point() {
        // the learned metric ranks point 0 last and point 2 first; the judge the reverse
        let sweep = summary(&[3.0, 2.0, 1.0], &[1.0, 2.0, 3.0]);
        let score = LetterScore {
            letter: "X".into(),
            primitive: "kmp",
            grade: Grade::Near,
            fold: 0,
            draws: 2,
            spearman: BTreeMap::new(),
            strict_best_fifth: BTreeMap::new(),
            tolerant_best_fifth: BTreeMap::new(),
            median_regret: BTreeMap::new(),
            bo_worsened: None,
            bo_regret: vec![],
            bo_judge_change: vec![],
            skipped: None,
            skipped_draws: 0,
            sweeps: vec![sweep.clone(), sweep],
        };
        let grids = grid_disagreement(&[score]);
        assert_eq!(grids.len(), 1, "no DMP sweeps, no DMP grid");
        let g = &grids[0];
        assert_eq!(g.sweeps, 2);
        assert_eq!(g.rank_gap, vec![2.0, 0.0, -2.0]);
        assert_eq!(g.abs_rank_gap, vec![2.0, 0.0, 2.0]);
        assert_eq!(g.abrupt, vec![0.0; 3]);
    }

    #[test]
    fn folds_deal_letters_round_robin_and_refuse_one_fold() {
        let letters: Vec<char> = "BCDEFGH".chars().collect();
        let folds = letter_folds(&letters, 3).unwrap();
        assert_eq!(
            folds,
            vec![vec!['B', 'E', 'H'], vec!['C', 'F'], vec!['D', 'G']]
        );
        assert!(letter_folds(&letters, 1).is_err());
        assert!(letter_folds(&letters, 8).is_err());
    }

    #[test]
    fn best_fifth_counts_near_ties_only_when_tolerant() {
        // ten points: judge 0..9 (range 9); best fifth = judge <= 1
        let judge: Vec<f64> = (0..10).map(f64::from).collect();
        // the learned minimum at judge 1: strictly in the best fifth
        let mut learned = vec![5.0; 10];
        learned[1] = 0.0;
        let at_boundary = best_fifth(&summary(&learned, &judge), "learned").unwrap();
        assert!(at_boundary.strict && at_boundary.tolerant);
        // judge 1.05 at the minimum: 0.05 above the boundary, within 1 % of the range (0.09)
        let mut near = judge.clone();
        near[2] = 1.05;
        let mut learned = vec![5.0; 10];
        learned[2] = 0.0;
        let near_tie = best_fifth(&summary(&learned, &near), "learned").unwrap();
        assert!(!near_tie.strict && near_tie.tolerant);
        // judge 2 at the minimum: outside either way
        let mut learned = vec![5.0; 10];
        learned[2] = 0.0;
        let outside = best_fifth(&summary(&learned, &judge), "learned").unwrap();
        assert!(!outside.strict && !outside.tolerant);
        // MLE is absent from a DMP sweep
        assert!(best_fifth(&summary(&learned, &judge), "mle").is_none());
    }
}
