//! `cargo xtask experiments metric|letters --human DIR` ([`harness::cross_validation`]): the
//! recorded letters in folds, an encoder per fold and training seed (kept under
//! `<out>/folds/` and reused when its letters and seed match), every held-out letter scored,
//! and `human-cv.md` / `.json` with the criteria.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use harness::cross_validation::{
    BEST_FIFTH_TOLERANCE, CriteriaSummary, LetterScore, ScoreOptions, criteria, demo_set,
    letter_folds, score_letters,
};
use harness::letter_training::{LetterRecipe, LetterTraining, read_letter_folder};
use serde_json::json;
use siamese::Encoder;
use siamese::triplets::DemoSource;

use crate::args::ExperimentArgs;

/// Runs the cross-validation; `bo` adds BO with the learned metric per draw.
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
        bo,
    };
    let mut runs = Vec::new();
    for seed in 0..args.train_seeds {
        let mut scores: Vec<LetterScore> = Vec::new();
        for (f, held_out) in folds.iter().enumerate() {
            let encoder = fold_encoder(args, dir, &source, &letters, held_out, f, seed)?;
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
    let json_path = args.out.join("human-cv.json");
    lfd_core::io::write_output(
        &json_path,
        serde_json::to_string_pretty(&json!({
            "data": dir.display().to_string(),
            "folds": folds.iter().map(|f| f.iter().collect::<String>()).collect::<Vec<_>>(),
            "draws": args.seeds,
            "best_fifth_tolerance": BEST_FIFTH_TOLERANCE,
            "runs": runs.iter().map(|(seed, scores, summary)| json!({
                "train_seed": seed, "letters": scores, "criteria": summary,
            })).collect::<Vec<_>>(),
        }))?
        .as_bytes(),
    )?;
    let md = markdown(dir, &folds, args, &runs);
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
    letters: &[char],
    held_out: &[char],
    f: usize,
    seed: u64,
) -> Result<Encoder> {
    let mut train: Vec<char> = letters
        .iter()
        .copied()
        .filter(|c| !held_out.contains(c))
        .collect();
    let validation = train.split_off(train.len().saturating_sub(2));
    let path = args.out.join("folds").join(format!(
        "fold{f}-of{}-seed{seed}-{}.safetensors",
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
        recipe: LetterRecipe::default(),
        demos: Some(dir.display().to_string()),
    };
    let trained = crate::train::train_with_progress(&training)?;
    trained.encoder.save(&path, &trained.metadata)?;
    Ok(trained.encoder)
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
        "# The learned metric on recorded letters, letter-level cross-validation\n\nData: `{}`; folds {}; {} constraint draws per letter and primitive; encoders trained per fold without its letters ({} triplets, shipped recipe).\n\nTolerant best fifth: the minimum's judge score within {:.0} % of the sweep's judge range of the fifth-best point's; counts per 10 draws.\n",
        dir.display(),
        folds
            .iter()
            .map(|f| f.iter().collect::<String>())
            .collect::<Vec<_>>()
            .join(" / "),
        args.seeds,
        args.triplets,
        100.0 * BEST_FIFTH_TOLERANCE
    );
    let _ = writeln!(
        md,
        "| train seed | primitive | letters | mean Spearman: learned | MSE | MLE | Fréchet | tolerant best fifth (of 10): learned | MSE | MLE | Fréchet | strict: learned | BO worsens judge | bars: Spearman / best fifth / BO |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let f2 = |m: &std::collections::BTreeMap<String, f64>, k: &str| {
        m.get(k).map_or("–".to_string(), |v| format!("{v:.2}"))
    };
    let f1 = |m: &std::collections::BTreeMap<String, f64>, k: &str| {
        m.get(k).map_or("–".to_string(), |v| format!("{v:.1}"))
    };
    let yes = |b: bool| if b { "met" } else { "**missed**" };
    for (seed, _, summary) in runs {
        for c in summary {
            let _ = writeln!(
                md,
                "| {seed} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} / {} / {} |",
                c.primitive,
                c.letters,
                f2(&c.mean_spearman, "learned"),
                f2(&c.mean_spearman, "mse"),
                f2(&c.mean_spearman, "mle"),
                f2(&c.mean_spearman, "frechet"),
                f1(&c.mean_tolerant_best_fifth, "learned"),
                f1(&c.mean_tolerant_best_fifth, "mse"),
                f1(&c.mean_tolerant_best_fifth, "mle"),
                f1(&c.mean_tolerant_best_fifth, "frechet"),
                f1(&c.mean_strict_best_fifth, "learned"),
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
                "| {seed} | {} | {} | {} | {} | {} | {} | {} | {}/{} | {} |",
                s.letter,
                s.fold,
                s.primitive,
                f2(&s.spearman, "learned"),
                f2(&s.spearman, "mse"),
                f2(&s.spearman, "mle"),
                f2(&s.spearman, "frechet"),
                s.tolerant_best_fifth.get("learned").copied().unwrap_or(0),
                s.draws,
                s.bo_worsened
                    .map_or("–".to_string(), |w| format!("{w}/{}", s.draws))
            );
        }
    }
    md
}
