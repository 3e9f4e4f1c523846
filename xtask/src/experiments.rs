//! `cargo xtask experiments metric`: experiment E1, does the learned metric rank adaptations like
//! the evaluation judge where MSE/MLE and Fréchet do not?

use std::fmt::Write as _;

use std::collections::BTreeMap;

use anyhow::{Context, Result, bail};
use harness::experiments::{ABRUPT_JERK_RATIO, SweepSummary, dmp_case, kmp_case, sweep};
use harness::stats::median;
use serde_json::json;

use crate::args::{ExperimentArgs, demo_sets};
use crate::models::load_encoder;
use viz::plot::{self, Curve};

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
    let mut summaries = Vec::new();
    for seed in 0..args.seeds {
        for case in [
            dmp_case(&sets[0], seed, args.dmp_scaling)?,
            kmp_case(&sets[1], seed)?,
        ] {
            let (summary, trajs) = sweep(&case, &encoder)?;
            let pts = &summary.points;
            if let Some((good, bad)) = summary.pair {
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
                        if case.primitive.kind() == tuner::PrimitiveKind::Kmp {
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
                    &viz::plot::desired_xy(case.constraints()),
                )?;
            }
            summaries.push(summary);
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
        "\nOver the {} draws: mean Spearman, how often the metric's minimum is in the judge's best fifth (rank <= 5), and the judge regret of the minimum, `(J(argmin) - J_best) / (J_worst - J_best)` (0 = the judge's best; the judge's top ranks are often a plateau of near-equal adaptations, where a rank says little and the regret says how much worse the chosen adaptation is).\n\n| cases | metric | mean Spearman | min in best fifth | median regret | largest regret |\n|---|---|---|---|---|---|",
        args.seeds
    );
    let families = [
        format!("{}-dmp", sets[0].name),
        format!("{}-kmp", sets[1].name),
    ];
    for family in &families {
        for metric in ["learned", "mse", "mle", "frechet"] {
            let of = |v: &BTreeMap<String, f64>| v.get(metric).copied().filter(|x| x.is_finite());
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
