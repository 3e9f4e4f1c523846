//! `cargo xtask experiments metric|letters --human DIR` ([`harness::cross_validation`]): the
//! recorded letters in folds, an encoder per fold and training seed (kept under
//! `<out>/folds/` and reused when its letters and seed match), every held-out letter scored,
//! and `human-cv.md` / `.json` with the criteria.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use harness::cross_validation::{
    BEST_FIFTH_TOLERANCE, CriteriaSummary, GridDisagreement, LetterScore, ScoreOptions, criteria,
    demo_set, grid_disagreement, letter_folds, score_letters,
};
use harness::experiments::{SweepSummary, dmp_case, kmp_case};
use harness::letter_training::{LetterRecipe, LetterTraining, read_letter_folder};
use serde_json::json;
use siamese::Encoder;
use siamese::triplets::DemoSource;
use tuner::MetricKind;

use crate::args::ExperimentArgs;

/// Runs the cross-validation; `bo` adds BO per draw with the learned metric (with
/// `--composite`, plus the desired-point term).
pub fn run(args: &ExperimentArgs, dir: &Path, bo: bool) -> Result<()> {
    std::fs::create_dir_all(args.out.join("folds"))?;
    let recorded = read_letter_folder(dir).with_context(|| format!("--human {}", dir.display()))?;
    let letters: Vec<char> = recorded.keys().copied().collect();
    let folds = letter_folds(&letters, args.folds).context("--folds")?;
    crate::args::check_count(
        "--train-seeds",
        args.train_seeds as usize,
        1..=20,
        "each seed trains one encoder per fold",
    )?;
    let source = DemoSource::Recorded(recorded.clone());
    let options = ScoreOptions {
        draws: args.seeds,
        scaling: args.dmp_scaling,
        bo: bo.then_some(if args.composite {
            MetricKind::LearnedConstrained
        } else {
            MetricKind::Learned
        }),
    };
    let recipe = match &args.recipe {
        Some(path) => LetterRecipe::load(path).context("--recipe")?,
        None => LetterRecipe::default(),
    };
    let mut runs = Vec::new();
    for seed in 0..args.train_seeds {
        let mut scores: Vec<LetterScore> = Vec::new();
        for (f, held_out) in folds.iter().enumerate() {
            let encoder = fold_encoder(args, dir, &source, &recipe, &letters, held_out, (f, seed))?;
            eprintln!(
                "fold {} of {} (seed {seed}): scoring {}",
                f + 1,
                folds.len(),
                held_out.iter().collect::<String>()
            );
            let sets: Vec<_> = held_out
                .iter()
                .map(|c| demo_set(*c, &recorded[c]))
                .collect();
            scores.extend(score_letters(&sets, f, &encoder, &options)?);
        }
        let summary = criteria(&scores);
        runs.push((seed, scores, summary));
    }
    let disagreement = runs
        .first()
        .map(|(_, scores, _)| grid_disagreement(scores))
        .unwrap_or_default();
    if let Some((_, scores, _)) = runs.first() {
        mistake_figures(args, &recorded, scores)?;
    }
    let json_path = args.out.join("human-cv.json");
    lfd_core::io::write_output(
        &json_path,
        serde_json::to_string_pretty(&json!({
            "data": dir.display().to_string(),
            "folds": folds.iter().map(|f| f.iter().collect::<String>()).collect::<Vec<_>>(),
            "draws": args.seeds,
            "best_fifth_tolerance": BEST_FIFTH_TOLERANCE,
            "disagreement": &disagreement,
            "runs": runs.iter().map(|(seed, scores, summary)| json!({
                "train_seed": seed, "letters": scores, "criteria": summary,
            })).collect::<Vec<_>>(),
        }))?
        .as_bytes(),
    )?;
    let mut md = markdown(dir, &folds, args, &runs);
    disagreement_markdown(&mut md, &disagreement);
    lfd_core::io::write_output(&args.out.join("human-cv.md"), md.as_bytes())?;
    out!("{md}")?;
    Ok(())
}

/// The encoder of fold `f` and `seed`: trained on every letter outside `held_out` (its last two
/// validate), or the one saved by an earlier run with the same letters and seed.
fn fold_encoder(
    args: &ExperimentArgs,
    dir: &Path,
    source: &DemoSource,
    recipe: &LetterRecipe,
    letters: &[char],
    held_out: &[char],
    (f, seed): (usize, u64),
) -> Result<Encoder> {
    let mut train: Vec<char> = letters
        .iter()
        .copied()
        .filter(|c| !held_out.contains(c))
        .collect();
    let validation = train.split_off(train.len().saturating_sub(2));
    // a recipe names its weights, so that runs of several recipes can share a folder
    let recipe_tag = args
        .recipe
        .as_ref()
        .and_then(|r| r.file_stem())
        .map_or(String::new(), |s| format!("-{}", s.to_string_lossy()));
    let path = args.out.join("folds").join(format!(
        "fold{f}-of{}-seed{seed}-{}{recipe_tag}.safetensors",
        args.folds,
        held_out.iter().collect::<String>()
    ));
    if path.exists()
        && let Ok((encoder, meta)) = Encoder::load(&path, 2)
        && meta.train_letters == train.iter().collect::<String>()
        && meta.seed == seed
        && meta.triplets == args.triplets
    {
        return Ok(encoder);
    }
    eprintln!(
        "fold {f}: training on {} (validating on {}), seed {seed}",
        train.iter().collect::<String>(),
        validation.iter().collect::<String>()
    );
    let training = LetterTraining {
        source,
        train,
        validation,
        all: letters.to_vec(),
        triplets: args.triplets,
        epochs: 20,
        members: 1,
        seed,
        recipe: recipe.clone(),
        demos: Some(dir.display().to_string()),
    };
    let trained = crate::train::train_with_progress(&training)?;
    trained.encoder.save(&path, &trained.metadata)?;
    Ok(trained.encoder)
}

/// One metric's value of `m` with `digits` decimals, or `–`.
fn cell(m: &std::collections::BTreeMap<String, f64>, metric: &str, digits: usize) -> String {
    m.get(metric)
        .map_or("–".to_string(), |v| format!("{v:.digits$}"))
}

/// The cells of the learned metric, MSE, MLE and Fréchet, in that order.
fn metric_cells(m: &std::collections::BTreeMap<String, f64>, digits: usize) -> String {
    ["learned", "mse", "mle", "frechet"]
        .map(|k| cell(m, k, digits))
        .join(" | ")
}

fn markdown(
    dir: &Path,
    folds: &[Vec<char>],
    args: &ExperimentArgs,
    runs: &[(u64, Vec<LetterScore>, Vec<CriteriaSummary>)],
) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# The learned metric on recorded letters, letter-level cross-validation\n\nData: `{}`; folds {}; {} constraint draws per letter and primitive; encoders trained per fold without its letters ({} triplets, recipe {}).\n\nTolerant best fifth: the minimum's judge score within {:.0} % of the sweep's judge range of the fifth-best point's; counts per 10 draws. BO (where run: `experiments letters`): 100 evaluations, seed 0, objective `{}`, compared with the default Theta (6, 1) by the judge.\n",
        dir.display(),
        folds
            .iter()
            .map(|f| f.iter().collect::<String>())
            .collect::<Vec<_>>()
            .join(" / "),
        args.seeds,
        args.triplets,
        args.recipe
            .as_ref()
            .map_or("shipped".to_string(), |r| format!("`{}`", r.display())),
        100.0 * BEST_FIFTH_TOLERANCE,
        if args.composite {
            "learned_constrained"
        } else {
            "learned"
        }
    );
    let _ = writeln!(
        md,
        "| train seed | primitive | letters | mean Spearman: learned | MSE | MLE | Fréchet | tolerant best fifth (of 10): learned | MSE | MLE | Fréchet | strict: learned | BO worsens judge | bars: Spearman / best fifth / BO |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let yes = |b: bool| if b { "met" } else { "**missed**" };
    for (seed, _, summary) in runs {
        for c in summary {
            let _ = writeln!(
                md,
                "| {seed} | {} | {} | {} | {} | {} | {} | {} / {} / {} |",
                c.primitive,
                c.letters,
                metric_cells(&c.mean_spearman, 2),
                metric_cells(&c.mean_tolerant_best_fifth, 1),
                cell(&c.mean_strict_best_fifth, "learned", 1),
                c.bo_worsened
                    .map_or("–".to_string(), |(w, n)| format!("{w}/{n}")),
                yes(c.spearman_bar),
                yes(c.best_fifth_bar),
                c.bo_bar.map_or("–", yes)
            );
        }
    }
    let _ = writeln!(
        md,
        "\nPer letter (mean Spearman learned / MSE / MLE / Fréchet; tolerant best fifth of the learned metric):\n\n| train seed | letter | fold | primitive | learned | MSE | MLE | Fréchet | learned best fifth | BO worsens |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for (seed, scores, _) in runs {
        for s in scores {
            if let Some(why) = &s.skipped {
                let _ = writeln!(
                    md,
                    "| {seed} | {} | {} | {} | skipped: {why} |||||||",
                    s.letter, s.fold, s.primitive
                );
                continue;
            }
            let _ = writeln!(
                md,
                "| {seed} | {} | {} | {} | {} | {}/{} | {} |",
                s.letter,
                s.fold,
                s.primitive,
                metric_cells(&s.spearman, 2),
                s.tolerant_best_fifth.get("learned").copied().unwrap_or(0),
                s.draws,
                s.bo_worsened
                    .map_or("–".to_string(), |w| format!("{w}/{}", s.draws))
            );
        }
    }
    md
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

/// For each primitive, the two sweeps where the learned metric's worst preference is largest:
/// the pair it orders against the judge with the largest judge gap, the judge's choice free of
/// abrupt changes, drawn over the demos (`cv-<primitive>-mistake-<k>.png`).
fn mistake_figures(
    args: &ExperimentArgs,
    recorded: &std::collections::BTreeMap<char, Vec<lfd_core::Trajectory>>,
    scores: &[LetterScore],
) -> Result<()> {
    for primitive in ["dmp", "kmp"] {
        let mut mistakes: Vec<(f64, &str, &SweepSummary, usize, usize)> = Vec::new();
        for s in scores.iter().filter(|s| s.primitive == primitive) {
            for sweep in &s.sweeps {
                let p = &sweep.points;
                let mut worst = None;
                for a in 0..p.len() {
                    for b in 0..p.len() {
                        let gap = p[b].judge - p[a].judge;
                        // a spiky "better" adaptation shows the judge's roughness term, not
                        // the metric's mistake
                        if gap > 0.0
                            && !p[a].abrupt
                            && p[b].learned < p[a].learned
                            && worst.is_none_or(|(g, _, _)| gap > g)
                        {
                            worst = Some((gap, a, b));
                        }
                    }
                }
                if let Some((gap, a, b)) = worst {
                    mistakes.push((gap, s.letter.as_str(), sweep, a, b));
                }
            }
        }
        mistakes.sort_by(|x, y| y.0.total_cmp(&x.0));
        for (k, &(gap, letter, sweep, a, b)) in mistakes.iter().take(2).enumerate() {
            let (Some(c), Some(seed)) = (
                letter.chars().next(),
                sweep
                    .case
                    .rsplit_once("-seed")
                    .and_then(|(_, n)| n.parse::<u64>().ok()),
            ) else {
                continue;
            };
            let set = demo_set(c, &recorded[&c]);
            let case = if primitive == "dmp" {
                dmp_case(&set, seed, args.dmp_scaling)?
            } else {
                kmp_case(&set, seed)?
            };
            let points = &sweep.points;
            let (good, bad) = (case.adapt(points[a].theta)?, case.adapt(points[b].theta)?);
            let label = |i: usize, who: &str| {
                let p = &points[i];
                format!(
                    "{who} (k_h={:.0e}, lambda={:.0e}; J={:.2}, L={:.1}{})",
                    p.theta.k_h,
                    p.theta.lambda,
                    p.judge,
                    p.learned,
                    if p.abrupt { ", abrupt" } else { "" }
                )
            };
            let mut curves = viz::plot::demo_curves(&case.demos);
            curves.push(viz::plot::Curve {
                label: label(a, "judge prefers"),
                trajectory: &good,
                color: viz::plot::ADAPTED,
                width: 3,
            });
            curves.push(viz::plot::Curve {
                label: label(b, "learned prefers"),
                trajectory: &bad,
                color: viz::plot::BASELINE,
                width: 3,
            });
            viz::plot::xy(
                &args.out.join(format!("cv-{primitive}-mistake-{k}.png")),
                &format!("{}: judge gap {gap:.2}", case.name),
                &curves,
                &viz::plot::desired_xy(case.constraints()),
            )?;
        }
    }
    Ok(())
}
