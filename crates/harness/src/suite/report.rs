//! What a suite's records say: success rates with Wilson intervals, the attainable ceiling,
//! learned-against-classic separations (McNemar), metric AUCs, robustness under perturbations,
//! the committed floors, and the markdown report.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use sim::suite::SetKind;
use sim::task_frame::FrameChoice;
use tuner::{MetricKind, OptimizerKind};

use super::job::{JobKind, Record, TaskKind, Weights};
use crate::error::{HarnessError, Result};
use crate::stats::{auc_lower_is_positive, mcnemar_exact, median, wilson_interval};

/// A success-rate floor.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Floor {
    /// The arm the floor holds for (its URDF's file stem); absent: the repository's `panda7`.
    #[serde(default = "primary_robot")]
    pub robot: String,
    /// The task.
    pub task: TaskKind,
    /// The suite set.
    pub set: SetKind,
    /// The coordinates the floor's runs adapt in (default `task`).
    #[serde(default)]
    pub frame: FrameChoice,
    /// The metric tuned.
    pub metric: MetricKind,
    /// `letters` or `physics` for the learned metric (default `letters`); ignored otherwise.
    #[serde(default = "letters_weights")]
    pub weights: String,
    /// The optimizer's name.
    pub optimizer: OptimizerKind,
    /// The lowest success rate allowed (0–1).
    pub min_success: f64,
}

fn primary_robot() -> String {
    "panda7".into()
}

fn letters_weights() -> String {
    "letters".into()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FloorsFile {
    #[serde(default)]
    floor: Vec<Floor>,
}

/// Where a group of runs ran: the arm, the task, the suite set and the coordinates the primitive
/// adapted in. Every report groups by it first.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub struct Scope {
    /// The arm (its URDF's file stem).
    pub robot: String,
    /// The task.
    pub task: TaskKind,
    /// The suite set.
    pub set: SetKind,
    /// The coordinates the primitive adapted in.
    pub frame: FrameChoice,
}

impl Scope {
    /// The scope a record ran in.
    pub fn of(r: &Record) -> Self {
        Scope {
            robot: r.robot.clone(),
            task: r.task,
            set: r.set,
            frame: r.frame,
        }
    }

    /// The four table cells `robot | task | set | frame`.
    fn cells(&self) -> String {
        format!(
            "{} | {} | {} | {}",
            self.robot,
            self.task.name(),
            self.set.name(),
            self.frame.name()
        )
    }

    /// The scope in a sentence: `robot task set frame`.
    fn words(&self) -> String {
        format!(
            "{} {} {} {}",
            self.robot,
            self.task.name(),
            self.set.name(),
            self.frame.name()
        )
    }
}

/// One tuned combination: a scope and how its runs chose `Theta`. Ordered by the scope, then
/// the metric's name, the weights and the optimizer (the reports' row order).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Combination {
    /// Where.
    #[serde(flatten)]
    pub scope: Scope,
    /// The metric tuned.
    pub metric: MetricKind,
    /// `letters` or `physics` for the learned metric, `-` otherwise.
    pub weights: String,
    /// The optimizer.
    pub optimizer: OptimizerKind,
}

impl Combination {
    /// The combination a record belongs to.
    pub fn of(r: &Record) -> Self {
        Combination {
            scope: Scope::of(r),
            metric: r.metric,
            weights: r.weights.clone(),
            optimizer: r.optimizer,
        }
    }

    fn order(&self) -> (&Scope, &'static str, &str, OptimizerKind) {
        (
            &self.scope,
            self.metric.name(),
            &self.weights,
            self.optimizer,
        )
    }
}

impl Ord for Combination {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.order().cmp(&other.order())
    }
}

impl PartialOrd for Combination {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// Success of one combination under each declared perturbation, beside its nominal rate.
#[derive(Clone, Debug, Serialize)]
pub struct Robustness {
    /// The combination.
    #[serde(flatten)]
    pub combination: Combination,
    /// Successes without a perturbation.
    pub nominal_successes: usize,
    /// Runs without a perturbation.
    pub nominal_runs: usize,
    /// Median task error of the nominal runs (m).
    pub nominal_median_task_error: f64,
    /// Median tracking RMS of the nominal runs (m).
    pub nominal_median_tracking_rms: f64,
    /// Per perturbation (by name, in the declared order): successes and runs.
    pub perturbed: Vec<PerturbedRate>,
}

/// Successes under one perturbation.
#[derive(Clone, Debug, Serialize)]
pub struct PerturbedRate {
    /// The perturbation's name.
    pub perturbation: String,
    /// Runs that succeeded.
    pub successes: usize,
    /// Runs.
    pub runs: usize,
    /// Median task error (m): the peg's lateral error at the hole, the block's distance from
    /// its target.
    pub median_task_error: f64,
    /// Median RMS tip tracking error while the paths ran (m).
    pub median_tracking_rms: f64,
}

/// Success rate of one combination.
#[derive(Clone, Debug, Serialize)]
pub struct Rate {
    /// The combination.
    #[serde(flatten)]
    pub combination: Combination,
    /// Runs.
    pub runs: usize,
    /// Runs that succeeded.
    pub successes: usize,
    /// `successes / runs`.
    pub rate: f64,
    /// Wilson 95 % interval of the rate.
    pub wilson95: (f64, f64),
    /// Runs and successes on the attainable settings only.
    pub attainable_runs: usize,
    /// Successes on the attainable settings.
    pub attainable_successes: usize,
    /// Runs per outcome class.
    pub classes: BTreeMap<String, usize>,
    /// Median learned cost (letter weights).
    pub median_learned: f64,
    /// Median MSE (peg) or MLE (push).
    pub median_baseline: f64,
    /// Push: median distance from the contact via-point (m); NaN for the peg.
    pub median_via_error: f64,
    /// Median wall time of a run (s).
    pub median_wall_seconds: f64,
}

/// How many settings of one task, set and frame some reference succeeded on.
#[derive(Clone, Debug, Serialize)]
pub struct Ceiling {
    /// Where.
    #[serde(flatten)]
    pub scope: Scope,
    /// Settings.
    pub settings: usize,
    /// Settings some reference succeeded on.
    pub attainable: usize,
    /// Settings the shape-preserving map alone succeeded on.
    pub shape_map: usize,
    /// Successes among the reference grid's runs, and the runs.
    pub grid_successes: usize,
    /// The reference grid's runs.
    pub grid_runs: usize,
}

/// Learned against the task's classic metric on the same settings (same optimizer, letter
/// weights): McNemar's exact test on the discordant pairs.
#[derive(Clone, Debug, Serialize)]
pub struct Separation {
    /// Where.
    #[serde(flatten)]
    pub scope: Scope,
    /// The optimizer's name.
    pub optimizer: OptimizerKind,
    /// The classic metric compared with.
    pub baseline: MetricKind,
    /// Settings both ran.
    pub pairs: usize,
    /// Successes of the learned metric.
    pub learned_successes: usize,
    /// Successes of the classic metric.
    pub baseline_successes: usize,
    /// Settings only the learned metric solved, and only the baseline.
    pub only_learned: usize,
    /// Settings only the classic metric solved.
    pub only_baseline: usize,
    /// McNemar's exact two-sided p-value.
    pub p_value: f64,
}

/// ROC AUC of one metric on one task.
#[derive(Clone, Debug, Serialize)]
pub struct Auc {
    /// Where.
    #[serde(flatten)]
    pub scope: Scope,
    /// `learned`, `learned (physics)`, `mse`, `mle` or `frechet`.
    pub metric: String,
    /// ROC AUC (lower cost = success); none with one class only.
    pub auc: Option<f64>,
    /// Runs that succeeded.
    pub successes: usize,
    /// Runs that failed.
    pub failures: usize,
}

/// Success per combination under each perturbation (tuned jobs beside their perturbed
/// executions); empty without `--perturb`.
pub fn robustness(records: &[Record]) -> Vec<Robustness> {
    let mut groups: BTreeMap<Combination, Vec<&Record>> = BTreeMap::new();
    for r in records
        .iter()
        .filter(|r| r.kind == JobKind::Tuned.name() || r.kind == JobKind::Perturbed.name())
    {
        groups.entry(Combination::of(r)).or_default().push(r);
    }
    groups
        .into_iter()
        .filter(|(_, rs)| rs.iter().any(|r| r.perturbation.is_some()))
        .map(|(combination, rs)| {
            let count = |name: Option<&str>| {
                let of: Vec<_> = rs
                    .iter()
                    .filter(|r| r.perturbation.as_deref() == name)
                    .collect();
                let errors: Vec<f64> = of.iter().filter_map(|r| r.task_error).collect();
                let tracking: Vec<f64> = of.iter().filter_map(|r| r.tracking_rms).collect();
                (
                    of.iter().filter(|r| r.success).count(),
                    of.len(),
                    median(&errors),
                    median(&tracking),
                )
            };
            let (nominal_successes, nominal_runs, nominal_median_task_error, nominal_tracking) =
                count(None);
            let mut names: Vec<&str> = Vec::new();
            for r in &rs {
                if let Some(name) = r.perturbation.as_deref()
                    && !names.contains(&name)
                {
                    names.push(name);
                }
            }
            let perturbed = names
                .into_iter()
                .map(|name| {
                    let (successes, runs, median_task_error, median_tracking_rms) =
                        count(Some(name));
                    PerturbedRate {
                        perturbation: name.to_string(),
                        successes,
                        runs,
                        median_task_error,
                        median_tracking_rms,
                    }
                })
                .collect();
            Robustness {
                combination,
                nominal_successes,
                nominal_runs,
                nominal_median_task_error,
                nominal_median_tracking_rms: nominal_tracking,
                perturbed,
            }
        })
        .collect()
}

/// The perturbation table, or nothing without perturbed runs.
pub fn robustness_markdown(rows: &[Robustness]) -> String {
    use std::fmt::Write as _;
    let Some(first) = rows.first() else {
        return String::new();
    };
    let mut s = String::from(
        "\n## Under perturbations\n\nThe tuned adaptations executed again with faults the controller's model does not know; successes of runs (median task error in mm: the peg's lateral error at the hole, the block's distance from its target; then the median tracking RMS in mm).\n\n| robot | task | set | frame | metric | optimizer | nominal |",
    );
    for p in &first.perturbed {
        let _ = write!(s, " {} |", p.perturbation);
    }
    s.push_str("\n|---|---|---|---|---|---|---|");
    s.push_str(&"---|".repeat(first.perturbed.len()));
    s.push('\n');
    for r in rows {
        let c = &r.combination;
        let metric = if c.weights == Weights::Physics.name() {
            format!("{} (physics)", c.metric.name())
        } else {
            c.metric.name().to_string()
        };
        let _ = write!(
            s,
            "| {} | {metric} | {} | {}/{} ({:.1}; {:.2}) |",
            c.scope.cells(),
            c.optimizer,
            r.nominal_successes,
            r.nominal_runs,
            r.nominal_median_task_error * 1e3,
            r.nominal_median_tracking_rms * 1e3
        );
        for p in &r.perturbed {
            let _ = write!(
                s,
                " {}/{} ({:.1}; {:.2}) |",
                p.successes,
                p.runs,
                p.median_task_error * 1e3,
                p.median_tracking_rms * 1e3
            );
        }
        s.push('\n');
    }
    s
}

/// A setting of one scope.
pub type SettingKey = (Scope, String);

/// The settings on which some reference (shape-preserving map or reference grid) succeeded.
pub fn attainable_settings(records: &[Record]) -> std::collections::BTreeSet<SettingKey> {
    records
        .iter()
        .filter(|r| r.kind == JobKind::Reference.name() && r.success)
        .map(|r| (Scope::of(r), r.setting.clone()))
        .collect()
}

/// Success rate of every tuned combination, over all and over the attainable settings.
pub fn rates(records: &[Record], attainable: &std::collections::BTreeSet<SettingKey>) -> Vec<Rate> {
    let mut groups: BTreeMap<Combination, Vec<&Record>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.kind == JobKind::Tuned.name()) {
        groups.entry(Combination::of(r)).or_default().push(r);
    }
    groups
        .into_iter()
        .map(|(combination, rs)| {
            let successes = rs.iter().filter(|r| r.success).count();
            let on_attainable: Vec<&&Record> = rs
                .iter()
                .filter(|r| attainable.contains(&(Scope::of(r), r.setting.clone())))
                .collect();
            let mut classes = BTreeMap::new();
            for r in &rs {
                *classes.entry(r.class.clone()).or_insert(0) += 1;
            }
            let col = |f: &dyn Fn(&Record) -> Option<f64>| {
                median(&rs.iter().filter_map(|r| f(r)).collect::<Vec<_>>())
            };
            Rate {
                combination,
                runs: rs.len(),
                successes,
                rate: successes as f64 / rs.len() as f64,
                wilson95: wilson_interval(successes, rs.len()),
                attainable_runs: on_attainable.len(),
                attainable_successes: on_attainable.iter().filter(|r| r.success).count(),
                classes,
                median_learned: col(&|r| r.learned),
                median_baseline: col(&|r| Some(r.baseline)),
                median_via_error: col(&|r| r.via_error),
                median_wall_seconds: col(&|r| Some(r.wall_seconds)),
            }
        })
        .collect()
}

/// Per task, set and frame: how many settings are attainable, and what the references did.
pub fn ceilings(
    records: &[Record],
    attainable: &std::collections::BTreeSet<SettingKey>,
) -> Vec<Ceiling> {
    let mut groups: BTreeMap<Scope, Vec<&Record>> = BTreeMap::new();
    for r in records
        .iter()
        .filter(|r| r.kind == JobKind::Reference.name())
    {
        groups.entry(Scope::of(r)).or_default().push(r);
    }
    groups
        .into_iter()
        .map(|(scope, rs)| {
            let settings: std::collections::BTreeSet<&str> =
                rs.iter().map(|r| r.setting.as_str()).collect();
            let grid: Vec<&&Record> = rs
                .iter()
                .filter(|r| r.optimizer != OptimizerKind::ShapeMap)
                .collect();
            Ceiling {
                settings: settings.len(),
                attainable: settings
                    .iter()
                    .filter(|s| attainable.contains(&(scope.clone(), s.to_string())))
                    .count(),
                shape_map: rs
                    .iter()
                    .filter(|r| r.optimizer == OptimizerKind::ShapeMap && r.success)
                    .count(),
                grid_successes: grid.iter().filter(|r| r.success).count(),
                grid_runs: grid.len(),
                scope,
            }
        })
        .collect()
}

/// Per task, set, frame and optimizer: the learned metric (letter weights) against the task's
/// classic metric, paired by setting.
pub fn separations(records: &[Record]) -> Vec<Separation> {
    type Key = (Scope, OptimizerKind);
    let mut learned: BTreeMap<Key, BTreeMap<&str, bool>> = BTreeMap::new();
    let mut baseline: BTreeMap<Key, BTreeMap<&str, bool>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.kind == JobKind::Tuned.name()) {
        let key = (Scope::of(r), r.optimizer);
        if r.metric == MetricKind::Learned && r.weights == Weights::Letters.name() {
            learned
                .entry(key)
                .or_default()
                .insert(&r.setting, r.success);
        } else if r.metric == r.task.baseline() {
            baseline
                .entry(key)
                .or_default()
                .insert(&r.setting, r.success);
        }
    }
    learned
        .into_iter()
        .filter_map(|(key, mine)| {
            let theirs = baseline.get(&key)?;
            let pairs: Vec<(bool, bool)> = mine
                .iter()
                .filter_map(|(s, ok)| Some((*ok, *theirs.get(s)?)))
                .collect();
            let only_learned = pairs.iter().filter(|p| p.0 && !p.1).count();
            let only_baseline = pairs.iter().filter(|p| !p.0 && p.1).count();
            let (scope, optimizer) = key;
            Some(Separation {
                baseline: scope.task.baseline(),
                scope,
                optimizer,
                pairs: pairs.len(),
                learned_successes: pairs.iter().filter(|p| p.0).count(),
                baseline_successes: pairs.iter().filter(|p| p.1).count(),
                only_learned,
                only_baseline,
                p_value: mcnemar_exact(only_learned, only_baseline),
            })
        })
        .collect()
}

/// ROC AUC of every metric per task, set and frame over the tuned and random-Theta runs.
pub fn aucs(records: &[Record]) -> Vec<Auc> {
    let mut groups: BTreeMap<Scope, Vec<&Record>> = BTreeMap::new();
    // The references are not a metric's choice, and the grid would weigh them heavily: the AUC
    // stays over tuned and random-Theta runs.
    for r in records
        .iter()
        .filter(|r| r.kind == JobKind::Tuned.name() || r.kind == JobKind::Random.name())
    {
        groups.entry(Scope::of(r)).or_default().push(r);
    }
    let mut out = Vec::new();
    for (scope, rs) in groups {
        let success: Vec<bool> = rs.iter().map(|r| r.success).collect();
        let mut columns: Vec<(&str, Vec<f64>)> = vec![
            (
                "learned",
                rs.iter().map(|r| r.learned.unwrap_or(f64::NAN)).collect(),
            ),
            (
                scope.task.baseline().name(),
                rs.iter().map(|r| r.baseline).collect(),
            ),
            ("frechet", rs.iter().map(|r| r.frechet).collect()),
        ];
        if rs.iter().all(|r| r.learned_physics.is_some()) {
            let physics = rs.iter().filter_map(|r| r.learned_physics).collect();
            columns.insert(1, ("learned (physics)", physics));
        }
        for (name, costs) in columns {
            out.push(Auc {
                scope: scope.clone(),
                metric: name.into(),
                auc: auc_lower_is_positive(&costs, &success),
                successes: success.iter().filter(|s| **s).count(),
                failures: success.iter().filter(|s| !**s).count(),
            });
        }
    }
    out
}

/// The floors of `path` (`[[floor]]` tables); each `min_success` within [0, 1].
pub fn load_floors(path: &Path) -> Result<Vec<Floor>> {
    let text = std::fs::read_to_string(path).map_err(|source| HarnessError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file: FloorsFile = toml::from_str(&text).map_err(|e| HarnessError::File {
        path: path.to_path_buf(),
        message: format!("bad floors file: {e}"),
    })?;
    for (i, f) in file.floor.iter().enumerate() {
        if !(0.0..=1.0).contains(&f.min_success) {
            return Err(HarnessError::File {
                path: path.to_path_buf(),
                message: format!(
                    "floor[{i}].min_success must lie in [0, 1], got {}",
                    f.min_success
                ),
            });
        }
    }
    Ok(file.floor)
}

/// Every floor whose combination ran and fell below it, as a sentence.
pub fn check_floors(rates: &[Rate], floors: &[Floor]) -> Vec<String> {
    floors
        .iter()
        .filter_map(|f| {
            let rate = rates.iter().find(|r| {
                let (c, s) = (&r.combination, &r.combination.scope);
                s.robot == f.robot
                    && s.task == f.task
                    && s.set == f.set
                    && s.frame == f.frame
                    && c.metric == f.metric
                    && (c.metric != MetricKind::Learned || c.weights == f.weights)
                    && c.optimizer == f.optimizer
            })?;
            (rate.rate < f.min_success).then(|| {
                format!(
                    "{} {} {} {} {} {}: {:.0} % < floor {:.0} %",
                    f.robot,
                    f.task.name(),
                    f.set.name(),
                    f.frame.name(),
                    metric_label(rate.combination.metric, &rate.combination.weights),
                    f.optimizer,
                    100.0 * rate.rate,
                    100.0 * f.min_success
                )
            })
        })
        .collect()
}

/// `learned`, `learned (physics)`, `mse` …
pub fn metric_label(metric: MetricKind, weights: &str) -> String {
    if metric == MetricKind::Learned && weights == "physics" {
        "learned (physics)".into()
    } else {
        metric.name().into()
    }
}

/// The suite's report: ceilings, rates, separations, AUCs and the floors' verdict.
pub fn markdown(
    rates: &[Rate],
    ceilings: &[Ceiling],
    separations: &[Separation],
    aucs: &[Auc],
    breaches: &[String],
) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "# Scenario suite\n\nAttainable settings: some reference that no metric chose (the demonstration's shape-preserving map, or one of a fixed 5 x 5 log grid of Theta) succeeded there.\n\n| robot | task | set | frame | settings | attainable | shape map succeeds | grid successes |\n|---|---|---|---|---|---|---|---|\n",
    );
    for c in ceilings {
        let _ = writeln!(
            s,
            "| {} | {} | {} ({:.0} %) | {} | {}/{} |",
            c.scope.cells(),
            c.settings,
            c.attainable,
            100.0 * c.attainable as f64 / c.settings.max(1) as f64,
            c.shape_map,
            c.grid_successes,
            c.grid_runs
        );
    }
    s.push_str(
        "\n| robot | task | set | frame | metric | optimizer | runs | success | Wilson 95 % | on attainable | failure classes | median learned | median MSE/MLE | median via mm | median wall s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rates {
        let classes: Vec<String> = r
            .classes
            .iter()
            .filter(|(c, _)| c.as_str() != "success")
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.0} % | [{:.0}, {:.0}] % | {}/{} | {} | {:.2} | {:.3e} | {} | {:.2} |",
            r.combination.scope.cells(),
            metric_label(r.combination.metric, &r.combination.weights),
            r.combination.optimizer,
            r.runs,
            100.0 * r.rate,
            100.0 * r.wilson95.0,
            100.0 * r.wilson95.1,
            r.attainable_successes,
            r.attainable_runs,
            if classes.is_empty() {
                "–".into()
            } else {
                classes.join(", ")
            },
            r.median_learned,
            r.median_baseline,
            if r.median_via_error.is_nan() {
                "–".into()
            } else {
                format!("{:.1}", 1e3 * r.median_via_error)
            },
            r.median_wall_seconds
        );
    }
    if !separations.is_empty() {
        s.push_str("\nDoes the learned metric (letter weights) solve settings its classic rival does not? McNemar's exact test on the settings only one of them solved:\n\n");
        for p in separations {
            let verdict = if p.p_value < 0.05 && p.only_learned > p.only_baseline {
                "the learned metric is better (p < 0.05)"
            } else if p.p_value < 0.05 {
                "the classic metric is better (p < 0.05)"
            } else {
                "no significant difference"
            };
            let _ = writeln!(
                s,
                "- {} {}: learned {}/{} vs {} {}/{}; only learned {}, only {} {}; p = {}: {verdict}",
                p.scope.words(),
                p.optimizer,
                p.learned_successes,
                p.pairs,
                p.baseline.name(),
                p.baseline_successes,
                p.pairs,
                p.only_learned,
                p.baseline.name(),
                p.only_baseline,
                if p.p_value < 1e-3 {
                    format!("{:.1e}", p.p_value)
                } else {
                    format!("{:.3}", p.p_value)
                }
            );
        }
    }
    s.push_str("\nROC AUC of each metric for predicting physical success (lower cost = success), over the tuned runs and the random-Theta runs:\n\n| robot | task | set | frame | metric | AUC | successes | failures |\n|---|---|---|---|---|---|---|---|\n");
    for a in aucs {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            a.scope.cells(),
            a.metric,
            a.auc
                .map_or("– (one class only)".into(), |v| format!("{v:.2}")),
            a.successes,
            a.failures
        );
    }
    if breaches.is_empty() {
        s.push_str("\nAll floors met.\n");
    } else {
        s.push_str("\nBelow floor:\n");
        for b in breaches {
            let _ = writeln!(s, "- {b}");
        }
    }
    s
}

/// Everything `regress` reports of a run's records, with the floors' verdict.
pub struct Report {
    /// Success rates per combination.
    pub rates: Vec<Rate>,
    /// The attainable settings per scope.
    pub ceilings: Vec<Ceiling>,
    /// Paired tests of the learned metric against the classic ones.
    pub separations: Vec<Separation>,
    /// How well each metric predicts success.
    pub aucs: Vec<Auc>,
    /// Success under each perturbation beside the nominal rate.
    pub robustness: Vec<Robustness>,
    /// The rates below their floor, described.
    pub breaches: Vec<String>,
}

impl Report {
    /// The report of `records` checked against `floors`.
    pub fn of(records: &[Record], floors: &[Floor]) -> Self {
        let attainable = attainable_settings(records);
        let rates = rates(records, &attainable);
        let breaches = check_floors(&rates, floors);
        Report {
            ceilings: ceilings(records, &attainable),
            separations: separations(records),
            aucs: aucs(records),
            robustness: robustness(records),
            rates,
            breaches,
        }
    }

    /// The report as markdown: ceilings, rates, separations, AUCs, the floors' verdict and the
    /// robustness under perturbations.
    pub fn markdown(&self) -> String {
        let mut md = markdown(
            &self.rates,
            &self.ceilings,
            &self.separations,
            &self.aucs,
            &self.breaches,
        );
        md.push_str(&robustness_markdown(&self.robustness));
        md
    }

    /// The report as `regress --json` writes it, with every record.
    pub fn json(&self, records: &[Record]) -> serde_json::Value {
        serde_json::json!({
            "records": records,
            "rates": self.rates,
            "ceilings": self.ceilings,
            "separations": self.separations,
            "auc": self.aucs,
            "perturbations": self.robustness,
            "floor_breaches": self.breaches,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rate(weights: &str, value: f64) -> Rate {
        Rate {
            combination: Combination {
                scope: Scope {
                    robot: "panda7".into(),
                    task: TaskKind::Peg,
                    set: SetKind::Quick,
                    frame: FrameChoice::Task,
                },
                metric: MetricKind::Learned,
                weights: weights.into(),
                optimizer: OptimizerKind::Gd,
            },
            runs: 10,
            successes: (10.0 * value) as usize,
            rate: value,
            wilson95: (0.0, 1.0),
            attainable_runs: 10,
            attainable_successes: (10.0 * value) as usize,
            classes: BTreeMap::new(),
            median_learned: 0.0,
            median_baseline: 0.0,
            median_via_error: f64::NAN,
            median_wall_seconds: 0.0,
        }
    }

    fn floor(weights: &str, min_success: f64) -> Floor {
        Floor {
            robot: "panda7".into(),
            task: TaskKind::Peg,
            set: SetKind::Quick,
            frame: FrameChoice::Task,
            metric: MetricKind::Learned,
            weights: weights.into(),
            optimizer: OptimizerKind::Gd,
            min_success,
        }
    }

    #[test]
    fn a_floor_checks_the_rate_of_its_own_weights() {
        let rates = [rate("letters", 0.0), rate("physics", 1.0)];
        assert!(check_floors(&rates, &[floor("physics", 0.8)]).is_empty());
        let breaches = check_floors(&rates, &[floor("letters", 0.5)]);
        assert_eq!(breaches.len(), 1, "{breaches:?}");
        assert!(breaches[0].contains("0 % < floor 50 %"), "{breaches:?}");
        // a floor holds for its own arm only
        let other = Floor {
            robot: "iiwa14".into(),
            ..floor("letters", 0.5)
        };
        assert!(check_floors(&rates, &[other]).is_empty());
    }
}
