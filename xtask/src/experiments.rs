//! `cargo xtask experiments metric`: experiment E1, does the learned metric rank adaptations like
//! the evaluation judge where MSE/MLE and Fréchet do not?

use anyhow::{Context, Result, bail};
use harness::experiments::{Grade, dmp_case, e1_markdown, grade_rows, kmp_case, sweep};
use serde_json::json;
use viz::experiments::GradePoint;

use crate::args::{ExperimentArgs, demo_sets};
use crate::models::load_encoder;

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
    if let Some(dir) = &args.human {
        return match args.which.as_str() {
            "metric" => crate::cross_validation::run(args, dir, false),
            "letters" => crate::cross_validation::run(args, dir, true),
            other => bail!("unknown experiment `{other}`: use `metric` (E1) or `letters` (E1–E4)"),
        };
    }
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
    let grades = Grade::list(&args.grade)?;
    let mut summaries = Vec::new();
    for &grade in &grades {
        for seed in 0..args.seeds {
            for case in [
                dmp_case(&sets[0], seed, grade, args.dmp_scaling)?,
                kmp_case(&sets[1], seed, grade)?,
            ] {
                let (summary, trajectories) = sweep(&case, &encoder)?;
                viz::experiments::e1_pair(&args.out, &case, &summary, &trajectories)?;
                summaries.push(summary);
            }
        }
    }
    let rows = grade_rows(&summaries, [&sets[0].name, &sets[1].name], &grades);
    let points: Vec<GradePoint> = rows
        .iter()
        .map(|r| GradePoint {
            primitive: r.primitive.name(),
            grade: r.grade,
            metric: &r.metric,
            spearman: r.mean_spearman,
            regret: r.median_regret,
        })
        .collect();
    viz::experiments::grades(&args.out, "e1-grades", "E1 by displacement grade", &points)?;
    lfd_core::io::write_output(
        &args.out.join("e1-metric.json"),
        serde_json::to_string_pretty(
            &json!({"weights": meta, "grades": rows, "cases": summaries}),
        )?
        .as_bytes(),
    )?;
    let md = e1_markdown(&meta, &summaries, &rows, args.seeds);
    lfd_core::io::write_output(&args.out.join("e1-metric.md"), md.as_bytes())?;
    out!("{md}")?;
    Ok(())
}
