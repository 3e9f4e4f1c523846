//! `cargo xtask experiments letters`, experiments E2–E4: auto-DMP (new start and end) and
//! auto-KMP (start, via, end) on two letters (A and G by default) with GD and BO, against the MSE/MLE-tuned baseline,
//! and the sensitivity of each optimiser to where it starts.
//!
//! Verdicts use the evaluation judge (never a tuning objective) with documented thresholds:
//! `abrupt` when the jerk ratio to the demo exceeds 3 (where the judge's roughness term starts),
//! `distorted` when the Procrustes shape residual exceeds 10 % of the demo's RMS radius, `misses`
//! when a desired point is off by more than 2 % of the letter's size.

use std::fmt::Write as _;

use anyhow::Result;
use lfd_core::{Theta, ThetaBounds, Trajectory};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use serde_json::json;
use tuner::{
    BoConfig, GdConfig, MetricKind, Objective, TuneReport, bayesian_optimisation, gradient_descent,
};

use harness::experiments::{
    ABRUPT_JERK_RATIO, Case, DISTORTED_SHAPE, MISSED_CONSTRAINT, Verdict, dmp_case, kmp_case,
    verdict,
};
use harness::stats::median;

use crate::args::{ExperimentArgs, demo_sets};
use crate::models::load_encoder;
use crate::plot::{self, Curve};

#[derive(Serialize)]
struct TunedRun {
    case: String,
    optimizer: String,
    metric: MetricKind,
    /// Cost at the default Theta (6, 1): where GD starts; BO's design does not contain it.
    default_cost: f64,
    best_cost: f64,
    /// `1 - best / default`.
    reduction: f64,
    /// The plain learned cost `L` at (6, 1).
    default_learned: f64,
    /// Reduction of the plain learned cost `L` from (6, 1) (equal to `reduction` when `L` is
    /// the objective).
    learned_reduction: f64,
    best_theta: Theta,
    /// Learned cost of the result (also for the baseline-tuned one).
    learned_cost: f64,
    /// Learned cost of the reference similarity-mapped onto the new start and end
    /// ([`Case::shape_preserving`]): what an ideal adaptation would score (DMP cases; KMP ones
    /// have a via-point the map ignores).
    shape_preserving_learned: Option<f64>,
    /// The judge's total for the adaptation at (6, 1): how much a tuner could improve at all.
    default_judge: f64,
    verdict: Verdict,
    evaluations: usize,
    seconds: f64,
}

fn baseline(case: &Case) -> MetricKind {
    if case.precisions.is_some() {
        MetricKind::Mle
    } else {
        MetricKind::Mse
    }
}

fn objective<'a>(
    case: &'a Case,
    kind: MetricKind,
    encoder: &'a siamese::Encoder,
) -> Result<Objective<'a>> {
    Ok(Objective::new(
        case.adapter(),
        &case.reference,
        kind,
        Some(encoder),
        case.covariances.as_deref(),
    )?)
}

fn tune(objective: &Objective, optimizer: &str, init: Theta, seed: u64) -> Result<TuneReport> {
    let bounds = ThetaBounds::DEFAULT;
    Ok(match optimizer {
        "gd" | "gd-ls" | "adam" | "adam-ls" => gradient_descent(
            objective,
            &bounds,
            &GdConfig {
                init,
                line_search: optimizer.ends_with("-ls"),
                adam: optimizer.starts_with("adam"),
                ..GdConfig::default()
            },
        )?,
        _ => bayesian_optimisation(
            objective,
            &bounds,
            &BoConfig {
                seed,
                ..BoConfig::default()
            },
        )?,
    })
}

fn tuned_run(
    case: &Case,
    kind: MetricKind,
    optimizer: &str,
    init: Theta,
    seed: u64,
    encoder: &siamese::Encoder,
) -> Result<(TunedRun, TuneReport, Trajectory)> {
    let started = std::time::Instant::now();
    let objective = objective(case, kind, encoder)?;
    let report = tune(&objective, optimizer, init, seed)?;
    let default_cost = objective.value(Theta::DEFAULT)?;
    let best = case.adapt(report.best_theta)?;
    let metric = siamese::LearnedMetric::new(encoder, &case.reference)?;
    let learned = metric.cost(&best)?;
    let at_default = case.adapt(Theta::DEFAULT)?;
    let default_learned = metric.cost(&at_default)?;
    let shape_preserving_learned = match case.shape_preserving()? {
        Some(ideal) => Some(metric.cost(&ideal)?),
        None => None,
    };
    let run = TunedRun {
        case: case.name.clone(),
        optimizer: optimizer.into(),
        metric: kind,
        default_cost,
        best_cost: report.best_cost,
        reduction: 1.0 - report.best_cost / default_cost,
        default_learned,
        learned_reduction: 1.0 - learned / default_learned,
        best_theta: report.best_theta,
        learned_cost: learned,
        shape_preserving_learned,
        default_judge: verdict(case, &at_default)?.judge.total,
        verdict: verdict(case, &best)?,
        evaluations: report.history.len(),
        seconds: started.elapsed().as_secs_f64(),
    };
    Ok((run, report, best))
}

#[derive(Serialize)]
struct Spread {
    case: String,
    optimizer: String,
    runs: usize,
    min: f64,
    median: f64,
    max: f64,
    /// Interquartile range of the final learned cost.
    iqr: f64,
    abrupt: usize,
    distorted: usize,
    misses: usize,
    /// Judge total of each run's result.
    judge: Vec<f64>,
    final_costs: Vec<f64>,
}

/// E2/E3 outcomes of one case family and optimiser over constraint draws.
#[derive(Serialize, Default)]
struct DrawTally {
    family: String,
    optimizer: String,
    /// Reduction of the plain learned cost from (6, 1), per draw.
    cuts: Vec<f64>,
    /// The reduction the shape-preserving map would show, per draw: what an ideal adaptation cuts.
    ideal_cuts: Vec<f64>,
    /// The judge's total at (6, 1) and of the learned result, per draw.
    judges: Vec<(f64, f64)>,
    /// Draws whose learned result meets every desired point.
    met: usize,
    /// Draws where the judge prefers the learned result over the MSE/MLE-tuned one.
    preferred: usize,
    /// Draws whose learned / MSE-MLE result has an abrupt change (the judge's verdict).
    abrupt: (usize, usize),
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let x = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (x - lo as f64)
}

/// Runs E2–E4 and writes `e2-e4-letters.md` and `.json` with figures into `args.out`.
pub fn run(args: &ExperimentArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)?;
    let (encoder, _) = load_encoder(args.weights.as_deref(), 2)?;
    // the objective the "learned" runs tune; their cuts are always of the plain `L`
    let learned_kind = if args.composite {
        MetricKind::LearnedConstrained
    } else {
        MetricKind::Learned
    };
    let gd = GdConfig {
        adam: args.adam,
        line_search: args.line_search,
        ..GdConfig::default()
    }
    .name();
    let sets = demo_sets(args)?;
    let cases = [
        dmp_case(&sets[0], 0, args.dmp_scaling)?,
        dmp_case(&sets[1], 0, args.dmp_scaling)?,
        kmp_case(&sets[0], 0)?,
        kmp_case(&sets[1], 0)?,
    ];
    let mut runs = Vec::new();
    for case in &cases {
        let mut curves_data: Vec<(String, Trajectory, plotters::style::RGBColor)> = Vec::new();
        for optimizer in [gd, "bo"] {
            for kind in [learned_kind, baseline(case)] {
                eprintln!("E2/E3 {} {optimizer} {}", case.name, kind.name());
                let (run, report, best) =
                    tuned_run(case, kind, optimizer, Theta::DEFAULT, 0, &encoder)?;
                if kind == learned_kind {
                    plot::cost_curve(
                        &args
                            .out
                            .join(format!("e23-{}-{optimizer}-cost.png", case.name)),
                        &format!("{} {optimizer}: learned cost per evaluation", case.name),
                        &report.history.iter().map(|e| e.cost).collect::<Vec<_>>(),
                    )?;
                    if optimizer != "bo" {
                        // The paper's row of GD iterations: the start, two intermediate, the end.
                        let n = report.history.len();
                        for (i, color) in [
                            (0, plot::BASELINE),
                            (n / 6, plotters::style::RGBColor(120, 170, 120)),
                            (n / 3, plotters::style::RGBColor(60, 140, 60)),
                        ] {
                            let e = &report.history[i.min(n - 1)];
                            // a line search's history also holds its rejected trials
                            let label = match optimizer {
                                "gd" => "GD iteration",
                                "adam" => "Adam iteration",
                                _ => "line-search evaluation",
                            };
                            curves_data.push((
                                format!("{label} {i} (L = {:.2})", e.cost),
                                case.adapt(e.theta)?,
                                color,
                            ));
                        }
                    }
                    curves_data.push((
                        format!(
                            "{} result (L = {:.2})",
                            optimizer.to_uppercase(),
                            report.best_cost
                        ),
                        best,
                        if optimizer != "bo" {
                            plot::ADAPTED
                        } else {
                            plotters::style::RGBColor(148, 103, 189)
                        },
                    ));
                } else if optimizer == "bo" {
                    curves_data.push((
                        format!("{}-tuned BO result", kind.name().to_uppercase()),
                        best,
                        plotters::style::RGBColor(255, 127, 14),
                    ));
                }
                runs.push(run);
            }
        }
        // Every run of this case scored the map with the same encoder; take that score.
        let scored = runs
            .iter()
            .find(|r: &&TunedRun| r.case == case.name)
            .and_then(|r| r.shape_preserving_learned);
        if let (Some(ideal), Some(l)) = (case.shape_preserving()?, scored) {
            curves_data.insert(
                0,
                (
                    format!("shape-preserving map (L = {l:.2})"),
                    ideal,
                    plotters::style::RGBColor(140, 86, 75),
                ),
            );
        }
        let mut curves = plot::demo_curves(&case.demos);
        for (label, t, color) in &curves_data {
            curves.push(Curve {
                label: label.clone(),
                trajectory: t,
                color: *color,
                width: 2,
            });
        }
        plot::xy(
            &args.out.join(format!("e23-{}-adapted.png", case.name)),
            &format!("E2/E3 {}", case.name),
            &curves,
            &crate::adapt::desired_xy(&case.constraints),
        )?;
    }

    // E4: GD from random initial Theta (log-uniform in the bounds) vs BO with different seeds.
    let mut spreads = Vec::new();
    for case in [&cases[0], &cases[3]] {
        for optimizer in [gd, "bo"] {
            let mut rng = ChaCha8Rng::seed_from_u64(4);
            let lb = ThetaBounds::DEFAULT.log_box();
            let mut finals = Vec::new();
            let mut judges = Vec::new();
            let (mut abrupt, mut distorted, mut misses) = (0, 0, 0);
            for k in 0..args.inits {
                let init = Theta::from_log([
                    rng.random_range(lb[0].0..lb[0].1),
                    rng.random_range(lb[1].0..lb[1].1),
                ]);
                eprintln!("E4 {} {optimizer} run {k}", case.name);
                let (run, _, _) =
                    tuned_run(case, learned_kind, optimizer, init, k as u64, &encoder)?;
                finals.push(run.best_cost);
                judges.push(run.verdict.judge.total);
                abrupt += run.verdict.abrupt as usize;
                distorted += run.verdict.distorted as usize;
                misses += run.verdict.misses as usize;
            }
            let mut sorted = finals.clone();
            sorted.sort_by(f64::total_cmp);
            spreads.push(Spread {
                case: case.name.clone(),
                optimizer: optimizer.into(),
                runs: finals.len(),
                min: quantile(&sorted, 0.0),
                median: quantile(&sorted, 0.5),
                max: quantile(&sorted, 1.0),
                iqr: quantile(&sorted, 0.75) - quantile(&sorted, 0.25),
                abrupt,
                distorted,
                misses,
                judge: judges,
                final_costs: finals,
            });
        }
    }

    // E2/E3 over several constraint draws: one draw says little (the learned metric's landscape
    // changes with the draw and with the training run).
    let mut draws: Vec<DrawTally> = Vec::new();
    for seed in 0..args.seeds {
        for (f, case) in [
            dmp_case(&sets[0], seed, args.dmp_scaling)?,
            dmp_case(&sets[1], seed, args.dmp_scaling)?,
            kmp_case(&sets[0], seed)?,
            kmp_case(&sets[1], seed)?,
        ]
        .iter()
        .enumerate()
        {
            for (o, optimizer) in [gd, "bo"].into_iter().enumerate() {
                // draw 0's runs are the E2/E3 runs above
                let earlier = |kind: MetricKind| {
                    runs.iter().find(|r| {
                        r.case == case.name && r.optimizer == optimizer && r.metric == kind
                    })
                };
                let (learned_run, classic_run);
                let learned = match earlier(learned_kind) {
                    Some(r) => r,
                    None => {
                        eprintln!("E2/E3 draws: {} {optimizer}", case.name);
                        learned_run =
                            tuned_run(case, learned_kind, optimizer, Theta::DEFAULT, 0, &encoder)?
                                .0;
                        &learned_run
                    }
                };
                let classic = match earlier(baseline(case)) {
                    Some(r) => r,
                    None => {
                        classic_run = tuned_run(
                            case,
                            baseline(case),
                            optimizer,
                            Theta::DEFAULT,
                            0,
                            &encoder,
                        )?
                        .0;
                        &classic_run
                    }
                };
                let index = f * 2 + o;
                if draws.len() <= index {
                    draws.push(DrawTally {
                        family: case
                            .name
                            .rsplit_once("-seed")
                            .map_or(case.name.clone(), |(a, _)| a.to_string()),
                        optimizer: optimizer.into(),
                        ..DrawTally::default()
                    });
                }
                let t = &mut draws[index];
                t.cuts.push(learned.learned_reduction);
                if let Some(ideal) = learned.shape_preserving_learned {
                    t.ideal_cuts.push(1.0 - ideal / learned.default_learned);
                }
                t.judges
                    .push((learned.default_judge, learned.verdict.judge.total));
                t.met += !learned.verdict.misses as usize;
                t.preferred += (learned.verdict.judge.total < classic.verdict.judge.total) as usize;
                t.abrupt.0 += learned.verdict.abrupt as usize;
                t.abrupt.1 += classic.verdict.abrupt as usize;
            }
        }
    }

    lfd_core::io::write_output(
        &args.out.join("e2-e4-letters.json"),
        serde_json::to_string_pretty(&json!({
            "thresholds": {"abrupt_jerk_ratio": ABRUPT_JERK_RATIO, "distorted_shape": DISTORTED_SHAPE, "missed_constraint": MISSED_CONSTRAINT},
            "tuned": runs,
            "e4": spreads,
            "e23_draws": draws,
        }))?
        .as_bytes(),
    )?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# E2–E4 — auto-DMP, auto-KMP and initialisation sensitivity on letters\n"
    );
    let _ = writeln!(
        md,
        "DMP cases: a new start and end; KMP cases: start, via-point and end (`experiments.rs`, seed 0). GD: 30 updates from Theta = (6, 1); BO: 100 evaluations, seed 0. Verdicts by the evaluation judge: abrupt = jerk ratio > {ABRUPT_JERK_RATIO}, distorted = shape residual > {DISTORTED_SHAPE} of the demo's RMS radius, misses = a desired point off by > {:.0} % of the letter's size.\n",
        MISSED_CONSTRAINT * 100.0
    );
    let _ = writeln!(
        md,
        "| case | optimizer | metric | cost at (6, 1) | best | cut | best Theta (k_h, lambda) | learned L of result | L of shape-preserving map | judge at (6, 1) | judge | constraint err | verdict |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in &runs {
        let v = &r.verdict;
        let mut flags = Vec::new();
        if v.abrupt {
            flags.push("abrupt");
        }
        if v.distorted {
            flags.push("distorted");
        }
        if v.misses {
            flags.push("misses");
        }
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.3} | {:.3} | {:.0} % | ({:.3e}, {:.3e}) | {:.2} | {} | {:.3} | {:.3} | {:.2} % | {} |",
            r.case,
            r.optimizer,
            r.metric.name(),
            r.default_cost,
            r.best_cost,
            r.reduction * 100.0,
            r.best_theta.k_h,
            r.best_theta.lambda,
            r.learned_cost,
            r.shape_preserving_learned
                .map_or("–".to_string(), |l| format!("{l:.2}")),
            r.default_judge,
            v.judge.total,
            v.constraint_error * 100.0,
            if flags.is_empty() {
                "ok".to_string()
            } else {
                flags.join(", ")
            }
        );
    }
    let _ = writeln!(
        md,
        "\nDoes the judge prefer the learned-metric result over the MSE/MLE-tuned one (same optimiser)?\n"
    );
    for case in &cases {
        for optimizer in [gd, "bo"] {
            let find = |k: MetricKind| {
                runs.iter()
                    .find(|r| r.case == case.name && r.optimizer == optimizer && r.metric == k)
            };
            if let (Some(l), Some(b)) = (find(learned_kind), find(baseline(case))) {
                let _ = writeln!(
                    md,
                    "- {} {optimizer}: judge learned {:.3} vs {} {:.3} — {}{}",
                    case.name,
                    l.verdict.judge.total,
                    b.metric.name(),
                    b.verdict.judge.total,
                    if l.verdict.judge.total < b.verdict.judge.total {
                        "learned preferred"
                    } else {
                        "**baseline preferred**"
                    },
                    match (l.verdict.abrupt, b.verdict.abrupt) {
                        (false, true) => " (the baseline's result is abrupt)",
                        (true, false) => " (the learned result is abrupt)",
                        (true, true) => " (both results are abrupt)",
                        (false, false) => "",
                    }
                );
            }
        }
    }
    let _ = writeln!(
        md,
        "\n## E2/E3 over {} constraint draws (seeds 0–{}), learned metric from (6, 1)\n\nThe shape-preserving map is the reference moved onto the new start and end by the similarity transform. For DMP cases (start and end only) it meets every constraint with the judge's ideal shape, so its cut is what the check's 50 % asks of a metric for an ideal adaptation; for KMP cases it ignores the via-point (and a short start–end baseline can rotate and enlarge it strongly), so there it is a reference, not a target.\n\nThe column \"where the map's is\" counts the cuts >= 50 % among the draws whose shape-preserving map is itself cut >= 50 %: what a metric that scores the ideal adaptation as good can show.\n\n| cases | optimizer | median cut | cut >= 50 % | shape-preserving map's cut (median) | cut >= 50 % where the map's is | judge at (6, 1) -> learned result (medians) | judge: learned result better than (6, 1) | constraints met | judge prefers learned over MSE/MLE | abrupt: learned / MSE-MLE |\n|---|---|---|---|---|---|---|---|---|---|---|",
        args.seeds,
        args.seeds.saturating_sub(1)
    );
    for t in &draws {
        let n = t.cuts.len();
        let reachable = t
            .cuts
            .iter()
            .zip(&t.ideal_cuts)
            .map(|(&c, &ideal)| (c, ideal))
            .filter(|&(_, ideal)| ideal >= 0.5)
            .collect::<Vec<_>>();
        let _ = writeln!(
            md,
            "| {} | {} | {:.0} % | {}/{n} | {:.0} % | {}/{} | {:.3} -> {:.3} | {}/{n} | {}/{n} | {}/{n} | {} / {} |",
            t.family,
            t.optimizer,
            100.0 * median(&t.cuts),
            t.cuts.iter().filter(|&&c| c >= 0.5).count(),
            100.0 * median(&t.ideal_cuts),
            reachable.iter().filter(|&&(c, _)| c >= 0.5).count(),
            reachable.len(),
            median(&t.judges.iter().map(|j| j.0).collect::<Vec<_>>()),
            median(&t.judges.iter().map(|j| j.1).collect::<Vec<_>>()),
            t.judges
                .iter()
                .filter(|(at_default, result)| result < at_default)
                .count(),
            t.met,
            t.preferred,
            t.abrupt.0,
            t.abrupt.1
        );
    }
    let _ = writeln!(
        md,
        "\n## E4 — {} random initialisations (GD) vs {} seeds (BO), learned metric\n",
        args.inits, args.inits
    );
    let _ = writeln!(
        md,
        "| case | optimizer | final L min | median | max | IQR | abrupt | distorted | misses |\n|---|---|---|---|---|---|---|---|---|"
    );
    for s in &spreads {
        let _ = writeln!(
            md,
            "| {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {}/{} | {}/{} | {}/{} |",
            s.case,
            s.optimizer,
            s.min,
            s.median,
            s.max,
            s.iqr,
            s.abrupt,
            s.runs,
            s.distorted,
            s.runs,
            s.misses,
            s.runs
        );
    }
    let _ = writeln!(
        md,
        "\nFigures: `e23-<case>-adapted.png` (demonstrations, the shape-preserving map, GD iterations 0, n/6, n/3 and the GD and BO results, the MSE/MLE-tuned BO result), `e23-<case>-<optimizer>-cost.png`."
    );
    lfd_core::io::write_output(&args.out.join("e2-e4-letters.md"), md.as_bytes())?;
    out!("{md}")?;
    Ok(())
}
