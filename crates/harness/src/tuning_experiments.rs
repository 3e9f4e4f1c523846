//! Experiments E2–E4 on the letter cases: auto-DMP (new start and end) and auto-KMP (start,
//! via, end) tuned with the learned metric against the MSE/MLE-tuned baseline (E2/E3), over
//! several constraint draws, and each optimizer's sensitivity to where it starts (E4).
//!
//! Every outcome is scored by the evaluation judge ([`verdict`]), never by a tuning objective.

use std::fmt::Write as _;

use lfd_core::{ForcingScaling, Theta, ThetaBounds, Trajectory};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tuner::{BoConfig, GdConfig, MetricKind, Objective, Optimizer, OptimizerKind, TuneReport};

use crate::error::Result;
use crate::experiments::{
    ABRUPT_JERK_RATIO, Case, DISTORTED_SHAPE, DemoSet, Grade, MISSED_CONSTRAINT, Verdict, dmp_case,
    kmp_case, verdict,
};
use crate::stats::{median, quantile};

/// One tuning of one case with one metric and optimizer, scored by the learned metric and the
/// judge.
#[derive(Clone, Debug, Serialize)]
pub struct TunedRun {
    /// The case's name (`A-dmp-seed0`).
    pub case: String,
    /// The optimizer (`gd`, `adam`, `bo` …).
    pub optimizer: OptimizerKind,
    /// The objective tuned.
    pub metric: MetricKind,
    /// Cost at the default Theta (6, 1): where GD starts; BO's design does not contain it.
    pub default_cost: f64,
    /// The best cost the optimizer found.
    pub best_cost: f64,
    /// `1 - best / default`.
    pub reduction: f64,
    /// The plain learned cost `L` at (6, 1).
    pub default_learned: f64,
    /// Reduction of the plain learned cost `L` from (6, 1) (equal to `reduction` when `L` is
    /// the objective).
    pub learned_reduction: f64,
    /// Where the optimizer landed.
    pub best_theta: Theta,
    /// Learned cost of the result (also for the baseline-tuned one).
    pub learned_cost: f64,
    /// Learned cost of the reference similarity-mapped onto the new start and end
    /// ([`Case::shape_preserving`]): what an ideal adaptation would score (DMP cases; KMP ones
    /// have a via-point the map ignores).
    pub shape_preserving_learned: Option<f64>,
    /// The judge's total for the adaptation at (6, 1): how much a tuner could improve at all.
    pub default_judge: f64,
    /// The judge's verdict on the result.
    pub verdict: Verdict,
    /// Objective evaluations the optimizer spent.
    pub evaluations: usize,
    /// Wall time of the run.
    pub seconds: f64,
}

/// The optimizer E2–E4 run: `gd` with `config`'s step rule from `init`, or BO with `seed`.
pub fn optimizer(gd: &GdConfig, bo: bool, init: Theta, seed: u64) -> Optimizer {
    if bo {
        Optimizer::Bo(BoConfig {
            seed,
            ..BoConfig::default()
        })
    } else {
        Optimizer::Gd(GdConfig { init, ..*gd })
    }
}

/// Tunes `case` with `kind` and `optimizer` and scores the result; returns the run, the
/// optimizer's report (its history for the cost curves) and the adapted trajectory.
pub fn tuned_run(
    case: &Case,
    kind: MetricKind,
    optimizer: &Optimizer,
    encoder: &siamese::Encoder,
) -> Result<(TunedRun, TuneReport, Trajectory)> {
    let started = std::time::Instant::now();
    let objective = Objective::new(&case.primitive, kind, Some(encoder))?;
    let report = optimizer.minimise(&objective, &ThetaBounds::DEFAULT)?;
    let default_cost = objective.value(Theta::DEFAULT)?;
    let best = case.adapt(report.best_theta)?;
    let metric = siamese::LearnedMetric::new(encoder, case.reference())?;
    let learned = metric.cost(&best)?;
    let at_default = case.adapt(Theta::DEFAULT)?;
    let default_learned = metric.cost(&at_default)?;
    let shape_preserving_learned = match case.shape_preserving()? {
        Some(ideal) => Some(metric.cost(&ideal)?),
        None => None,
    };
    let run = TunedRun {
        case: case.name.clone(),
        optimizer: optimizer.kind(),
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

/// The four E2/E3 cases of one constraint draw: DMP on each set, then KMP on each set.
pub fn cases(sets: &[DemoSet; 2], seed: u64, scaling: ForcingScaling) -> Result<[Case; 4]> {
    Ok([
        dmp_case(&sets[0], seed, Grade::Near, scaling)?,
        dmp_case(&sets[1], seed, Grade::Near, scaling)?,
        kmp_case(&sets[0], seed, Grade::Near)?,
        kmp_case(&sets[1], seed, Grade::Near)?,
    ])
}

/// E4's spread of the final learned cost over random starts (GD) or seeds (BO).
#[derive(Clone, Debug, Serialize)]
pub struct Spread {
    /// The case's name.
    pub case: String,
    /// The optimizer.
    pub optimizer: OptimizerKind,
    /// Runs (starts or seeds).
    pub runs: usize,
    /// Smallest final cost.
    pub min: f64,
    /// Median final cost.
    pub median: f64,
    /// Largest final cost.
    pub max: f64,
    /// Interquartile range of the final learned cost.
    pub iqr: f64,
    /// Runs whose result the judge calls abrupt.
    pub abrupt: usize,
    /// Runs whose result the judge calls distorted.
    pub distorted: usize,
    /// Runs whose result misses a desired point.
    pub misses: usize,
    /// Judge total of each run's result.
    pub judge: Vec<f64>,
    /// Final cost of each run.
    pub final_costs: Vec<f64>,
}

/// E4 on one case: `runs` tunings with `kind`, GD from Theta drawn log-uniformly in the bounds
/// (seed 4) or BO with seeds `0..runs`.
pub fn initialisation_spread(
    case: &Case,
    kind: MetricKind,
    gd: &GdConfig,
    bo: bool,
    runs: usize,
    encoder: &siamese::Encoder,
    mut progress: impl FnMut(usize),
) -> Result<Spread> {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut finals = Vec::new();
    let mut judges = Vec::new();
    let (mut abrupt, mut distorted, mut misses) = (0, 0, 0);
    let name = optimizer(gd, bo, Theta::DEFAULT, 0).kind();
    for k in 0..runs {
        let init = ThetaBounds::DEFAULT.sample_log_uniform(&mut rng);
        progress(k);
        let optimizer = optimizer(gd, bo, init, k as u64);
        let (run, _, _) = tuned_run(case, kind, &optimizer, encoder)?;
        finals.push(run.best_cost);
        judges.push(run.verdict.judge.total);
        abrupt += run.verdict.abrupt as usize;
        distorted += run.verdict.distorted as usize;
        misses += run.verdict.misses as usize;
    }
    let mut sorted = finals.clone();
    sorted.sort_by(f64::total_cmp);
    Ok(Spread {
        case: case.name.clone(),
        optimizer: name,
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
    })
}

/// E2/E3 outcomes of one case family and optimizer over constraint draws.
#[derive(Clone, Debug, Serialize)]
pub struct DrawTally {
    /// The case family (`A-dmp`).
    pub family: String,
    /// The optimizer.
    pub optimizer: OptimizerKind,
    /// Reduction of the plain learned cost from (6, 1), per draw.
    pub cuts: Vec<f64>,
    /// The reduction the shape-preserving map would show, per draw: what an ideal adaptation cuts.
    pub ideal_cuts: Vec<f64>,
    /// The judge's total at (6, 1) and of the learned result, per draw.
    pub judges: Vec<(f64, f64)>,
    /// Draws whose learned result meets every desired point.
    pub met: usize,
    /// Draws where the judge prefers the learned result over the MSE/MLE-tuned one.
    pub preferred: usize,
    /// Draws whose learned / MSE-MLE result has an abrupt change (the judge's verdict).
    pub abrupt: (usize, usize),
}

/// What E2/E3 compare over draws: the learned objective against each case's baseline, GD
/// (`gd`'s step rule from the default Theta) and BO (seed 0).
pub struct DrawPlan<'a> {
    /// The two demonstration sets.
    pub sets: &'a [DemoSet; 2],
    /// How the DMP's forcing term follows new endpoints.
    pub scaling: ForcingScaling,
    /// Constraint draws (seeds `0..draws`).
    pub draws: u64,
    /// The objective the learned runs tune.
    pub learned: MetricKind,
    /// GD's step rule.
    pub gd: GdConfig,
}

/// E2/E3 over draws: tallies per case family and optimizer. Runs already in `earlier` (the same
/// case, optimizer and metric) are reused rather than repeated.
pub fn draw_tallies(
    plan: &DrawPlan,
    earlier: &[TunedRun],
    encoder: &siamese::Encoder,
    mut progress: impl FnMut(&str, &str),
) -> Result<Vec<DrawTally>> {
    let mut tallies: Vec<DrawTally> = Vec::new();
    for seed in 0..plan.draws {
        for (f, case) in cases(plan.sets, seed, plan.scaling)?.iter().enumerate() {
            for (o, bo) in [false, true].into_iter().enumerate() {
                let optimizer = optimizer(&plan.gd, bo, Theta::DEFAULT, 0);
                let name = optimizer.kind();
                let find = |kind: MetricKind| {
                    earlier
                        .iter()
                        .find(|r| r.case == case.name && r.optimizer == name && r.metric == kind)
                };
                let (learned_run, classic_run);
                let learned = match find(plan.learned) {
                    Some(r) => r,
                    None => {
                        progress(&case.name, name.name());
                        learned_run = tuned_run(case, plan.learned, &optimizer, encoder)?.0;
                        &learned_run
                    }
                };
                let classic = match find(case.primitive.baseline()) {
                    Some(r) => r,
                    None => {
                        classic_run =
                            tuned_run(case, case.primitive.baseline(), &optimizer, encoder)?.0;
                        &classic_run
                    }
                };
                let index = f * 2 + o;
                if tallies.len() <= index {
                    tallies.push(DrawTally {
                        family: case
                            .name
                            .rsplit_once("-seed")
                            .map_or(case.name.clone(), |(a, _)| a.to_string()),
                        optimizer: name,
                        cuts: Vec::new(),
                        ideal_cuts: Vec::new(),
                        judges: Vec::new(),
                        met: 0,
                        preferred: 0,
                        abrupt: (0, 0),
                    });
                }
                let t = &mut tallies[index];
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
    Ok(tallies)
}

/// Everything E2–E4 measured, as its report is written.
#[derive(Serialize)]
pub struct TuningReport<'a> {
    /// The E2/E3 runs of draw 0.
    pub tuned: &'a [TunedRun],
    /// E4's spreads.
    pub e4: &'a [Spread],
    /// E2/E3 over draws.
    pub e23_draws: &'a [DrawTally],
}

impl TuningReport<'_> {
    /// The report as markdown: `learned` is the objective the learned runs tuned, `draws` and
    /// `inits` the E2/E3 draw count and the E4 runs per optimizer.
    pub fn markdown(&self, learned: MetricKind, draws: u64, inits: usize) -> String {
        let runs = self.tuned;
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
        for r in runs {
            let v = &r.verdict;
            let flags: Vec<&str> = [
                (v.abrupt, "abrupt"),
                (v.distorted, "distorted"),
                (v.misses, "misses"),
            ]
            .into_iter()
            .filter_map(|(on, flag)| on.then_some(flag))
            .collect();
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
            "\nDoes the judge prefer the learned-metric result over the MSE/MLE-tuned one (same optimizer)?\n"
        );
        // the runs come in case order, each case's optimizers in order, learned then baseline
        let mut seen: Vec<(&str, OptimizerKind)> = Vec::new();
        for r in runs {
            let key = (r.case.as_str(), r.optimizer);
            if seen.contains(&key) {
                continue;
            }
            seen.push(key);
            let find = |learned_side: bool| {
                runs.iter().find(|o| {
                    (o.case.as_str(), o.optimizer) == key && (o.metric == learned) == learned_side
                })
            };
            if let (Some(l), Some(b)) = (find(true), find(false)) {
                let _ = writeln!(
                    md,
                    "- {} {}: judge learned {:.3} vs {} {:.3} — {}{}",
                    r.case,
                    r.optimizer,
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
        let _ = writeln!(
            md,
            "\n## E2/E3 over {} constraint draws (seeds 0–{}), learned metric from (6, 1)\n\nThe shape-preserving map is the reference moved onto the new start and end by the similarity transform. For DMP cases (start and end only) it meets every constraint with the judge's ideal shape, so its cut is what the check's 50 % asks of a metric for an ideal adaptation; for KMP cases it ignores the via-point (and a short start–end baseline can rotate and enlarge it strongly), so there it is a reference, not a target.\n\nThe column \"where the map's is\" counts the cuts >= 50 % among the draws whose shape-preserving map is itself cut >= 50 %: what a metric that scores the ideal adaptation as good can show.\n\n| cases | optimizer | median cut | cut >= 50 % | shape-preserving map's cut (median) | cut >= 50 % where the map's is | judge at (6, 1) -> learned result (medians) | judge: learned result better than (6, 1) | constraints met | judge prefers learned over MSE/MLE | abrupt: learned / MSE-MLE |\n|---|---|---|---|---|---|---|---|---|---|---|",
            draws,
            draws.saturating_sub(1)
        );
        for t in self.e23_draws {
            let n = t.cuts.len();
            let reachable = t
                .cuts
                .iter()
                .zip(&t.ideal_cuts)
                .filter(|&(_, &ideal)| ideal >= 0.5)
                .collect::<Vec<_>>();
            let _ = writeln!(
                md,
                "| {} | {} | {:.0} % | {}/{n} | {:.0} % | {}/{} | {:.3} -> {:.3} | {}/{n} | {}/{n} | {}/{n} | {} / {} |",
                t.family,
                t.optimizer,
                100.0 * median(&t.cuts),
                t.cuts.iter().filter(|&&c| c >= 0.5).count(),
                100.0 * median(&t.ideal_cuts),
                reachable.iter().filter(|&&(&c, _)| c >= 0.5).count(),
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
            "\n## E4 — {inits} random initialisations (GD) vs {inits} seeds (BO), learned metric\n"
        );
        let _ = writeln!(
            md,
            "| case | optimizer | final L min | median | max | IQR | abrupt | distorted | misses |\n|---|---|---|---|---|---|---|---|---|"
        );
        for s in self.e4 {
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
        md
    }
}
