//! `cargo xtask experiments metric|letters --human DIR` ([`harness::human_cv`]): the recorded
//! letters in folds, an encoder per fold and training seed (kept under `<out>/folds/` and
//! reused when its letters and seed match), every held-out letter scored, `human-cv.md` /
//! `.json` with the criteria and the figures of the learned metric's worst mistakes.

use std::path::Path;

use anyhow::{Context, Result};
use harness::cross_validation::letter_folds;
use harness::experiments::Grade;
use harness::human_cv::HumanCv;
use harness::letter_training::{LetterRecipe, read_letter_folder};
use tuner::MetricKind;
use viz::experiments::GradePoint;

use crate::args::ExperimentArgs;

/// Runs the cross-validation; `bo` adds BO per draw with the learned metric (with
/// `--composite`, plus the desired-point term).
pub fn run(args: &ExperimentArgs, dir: &Path, bo: bool) -> Result<()> {
    std::fs::create_dir_all(args.out.join("folds"))?;
    let recorded = read_letter_folder(dir).with_context(|| format!("--human {}", dir.display()))?;
    crate::args::check_count(
        "--train-seeds",
        args.train_seeds as usize,
        1..=20,
        "each seed trains one encoder per fold",
    )?;
    let recipe = match &args.recipe {
        Some(path) => LetterRecipe::load(path).context("--recipe")?,
        None => LetterRecipe::default(),
    };
    let cv = HumanCv {
        data: dir,
        recorded: &recorded,
        folds: args.folds,
        train_seeds: args.train_seeds,
        triplets: args.triplets,
        recipe: (recipe, args.recipe.as_deref()),
        draws: args.seeds,
        scaling: args.dmp_scaling,
        grades: Grade::list(&args.grade)?,
        objective: if args.composite {
            MetricKind::LearnedConstrained
        } else {
            MetricKind::Learned
        },
        bo,
        fold_dir: args.out.join("folds"),
    };
    let letters: Vec<char> = recorded.keys().copied().collect();
    letter_folds(&letters, args.folds).context("--folds")?;
    let report = cv.run(&mut crate::train::train_with_progress, &|line| {
        eprintln!("{line}")
    })?;
    for mistake in cv.worst_mistakes(&report)? {
        viz::experiments::mistake(&args.out, &mistake)?;
    }
    if let Some(run) = report.runs.first() {
        let points: Vec<GradePoint> = run
            .summary
            .iter()
            .flat_map(|c| {
                c.mean_spearman
                    .iter()
                    .map(|(metric, &spearman)| GradePoint {
                        primitive: c.primitive,
                        grade: c.grade,
                        metric,
                        spearman,
                        regret: c.median_regret.get(metric).copied().unwrap_or(f64::NAN),
                    })
            })
            .collect();
        viz::experiments::grades(
            &args.out,
            "human-cv-grades",
            "recorded letters, cross-validated, by displacement grade",
            &points,
        )?;
    }
    lfd_core::io::write_output(
        &args.out.join("human-cv.json"),
        serde_json::to_string_pretty(&cv.json(&report))?.as_bytes(),
    )?;
    let md = cv.markdown(&report);
    lfd_core::io::write_output(&args.out.join("human-cv.md"), md.as_bytes())?;
    out!("{md}")?;
    Ok(())
}
