//! The experiments' figures: E1's pair where the classic metric and the learned one disagree,
//! E2–E3's adaptations and cost curves, the cross-validation's worst mistakes, and `tune`'s
//! result.

use std::path::Path;

use harness::experiments::{Case, SweepSummary};
use harness::human_cv::Mistake;
use lfd_core::{Constraints, Trajectory};
use plotters::style::RGBColor;
use tuner::{MetricKind, OptimizerKind, PrimitiveKind, TuneReport};

use crate::Result;
use crate::plot::{self, Curve};

/// `e1-<case>-pair.png`: the sweep's pair where the classic metric prefers the worse
/// adaptation and the learned one the better (`trajectories` in grid order), when it has one.
pub fn e1_pair(
    dir: &Path,
    case: &Case,
    summary: &SweepSummary,
    trajectories: &[Trajectory],
) -> Result<()> {
    let Some((good, bad)) = summary.pair else {
        return Ok(());
    };
    let pts = &summary.points;
    let name_of = |i: usize| {
        format!(
            "k_h={:.0e}, lambda={:.0e}",
            pts[i].theta.k_h, pts[i].theta.lambda
        )
    };
    let classic = match case.primitive.kind() {
        PrimitiveKind::Kmp => "MLE",
        PrimitiveKind::Dmp => "MSE",
    };
    let mut curves = plot::demo_curves(&case.demos);
    curves.push(Curve {
        label: format!("judge & learned prefer ({})", name_of(good)),
        trajectory: &trajectories[good],
        color: plot::ADAPTED,
        width: 3,
    });
    curves.push(Curve {
        label: format!("{classic} prefers ({})", name_of(bad)),
        trajectory: &trajectories[bad],
        color: plot::BASELINE,
        width: 3,
    });
    plot::xy(
        &dir.join(format!("e1-{}-pair.png", case.name)),
        &format!("E1 {}", case.name),
        &curves,
        &plot::desired_xy(case.constraints()),
    )
}

/// One tuning of an E2–E3 case: the optimizer, the objective, its report and result.
pub struct Tuned<'a> {
    /// The optimizer.
    pub optimizer: OptimizerKind,
    /// The objective tuned.
    pub metric: MetricKind,
    /// The tuning's history.
    pub report: &'a TuneReport,
    /// The adapted result.
    pub best: &'a Trajectory,
}

/// `e23-<case>-<optimizer>-cost.png` for every tuning of `learned`, and `e23-<case>-adapted.png`:
/// the demonstrations, the shape-preserving map (with its learned cost), the learned metric's
/// GD iterations (start, two intermediate) and results, and the classic metric's BO result.
pub fn e23_case(
    dir: &Path,
    case: &Case,
    learned: MetricKind,
    tunings: &[Tuned],
    shape_preserving: Option<(Trajectory, f64)>,
) -> Result<()> {
    let mut curves_data: Vec<(String, Trajectory, RGBColor)> = Vec::new();
    if let Some((ideal, l)) = shape_preserving {
        curves_data.push((
            format!("shape-preserving map (L = {l:.2})"),
            ideal,
            RGBColor(140, 86, 75),
        ));
    }
    for t in tunings {
        let optimizer = t.optimizer.name();
        let bo = t.optimizer == OptimizerKind::Bo;
        if t.metric != learned {
            if bo {
                curves_data.push((
                    format!("{}-tuned BO result", t.metric.name().to_uppercase()),
                    t.best.clone(),
                    RGBColor(255, 127, 14),
                ));
            }
            continue;
        }
        plot::cost_curve(
            &dir.join(format!("e23-{}-{optimizer}-cost.png", case.name)),
            &format!("{} {optimizer}: learned cost per evaluation", case.name),
            &t.report.history.iter().map(|e| e.cost).collect::<Vec<_>>(),
        )?;
        if !bo {
            // The paper's row of GD iterations: the start, two intermediate, the end.
            let n = t.report.history.len();
            for (i, color) in [
                (0, plot::BASELINE),
                (n / 6, RGBColor(120, 170, 120)),
                (n / 3, RGBColor(60, 140, 60)),
            ] {
                let e = &t.report.history[i.min(n - 1)];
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
                t.report.best_cost
            ),
            t.best.clone(),
            if bo {
                RGBColor(148, 103, 189)
            } else {
                plot::ADAPTED
            },
        ));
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
        &dir.join(format!("e23-{}-adapted.png", case.name)),
        &format!("E2/E3 {}", case.name),
        &curves,
        &plot::desired_xy(case.constraints()),
    )
}

/// `<mistake name>.png`: the pair the learned metric orders against the judge, over the
/// demonstrations.
pub fn mistake(dir: &Path, m: &Mistake) -> Result<()> {
    let points = &m.sweep.points;
    let (a, b) = (m.judge_prefers, m.learned_prefers);
    let (good, bad) = (
        m.case.adapt(points[a].theta)?,
        m.case.adapt(points[b].theta)?,
    );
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
    let mut curves = plot::demo_curves(&m.case.demos);
    curves.push(Curve {
        label: label(a, "judge prefers"),
        trajectory: &good,
        color: plot::ADAPTED,
        width: 3,
    });
    curves.push(Curve {
        label: label(b, "learned prefers"),
        trajectory: &bad,
        color: plot::BASELINE,
        width: 3,
    });
    plot::xy(
        &dir.join(format!("{}.png", m.name)),
        &format!("{}: judge gap {:.2}", m.case.name, m.gap),
        &curves,
        &plot::desired_xy(m.case.constraints()),
    )
}

/// `adapted.png` (the demonstrations, the initial and the best adaptation, all views) and
/// `cost.png` (the cost per evaluation) of one tuning titled `title`.
pub fn tuning(
    dir: &Path,
    title: &str,
    report: &TuneReport,
    demos: &[Trajectory],
    (initial, best): (&Trajectory, &Trajectory),
    constraints: &Constraints,
) -> Result<()> {
    let mut curves = plot::demo_curves(demos);
    for (what, theta, trajectory, color, width) in [
        ("initial", report.initial_theta, initial, plot::BASELINE, 2),
        ("best", report.best_theta, best, plot::ADAPTED, 3),
    ] {
        curves.push(Curve {
            label: format!(
                "{what} (k_h={:.2e}, lambda={:.2e})",
                theta.k_h, theta.lambda
            ),
            trajectory,
            color,
            width,
        });
    }
    plot::views(
        &dir.join("adapted.png"),
        title,
        &curves,
        &plot::desired_positions(constraints),
    )?;
    let costs: Vec<f64> = report.history.iter().map(|e| e.cost).collect();
    plot::cost_curve(
        &dir.join("cost.png"),
        &format!("{} cost per evaluation", report.metric.name()),
        &costs,
    )
}

/// `adapt`'s figure at `path`, all views: the demonstrations, the GMR reference (KMP), the
/// adapted trajectory and the desired points.
pub fn adaptation(
    path: &Path,
    title: &str,
    demos: &[Trajectory],
    reference: Option<&Trajectory>,
    adapted: &Trajectory,
    constraints: &Constraints,
) -> Result<()> {
    let mut curves = plot::demo_curves(demos);
    if let Some(reference) = reference {
        curves.push(Curve {
            label: "GMR reference".into(),
            trajectory: reference,
            color: plot::BASELINE,
            width: 2,
        });
    }
    curves.push(Curve {
        label: "adapted".into(),
        trajectory: adapted,
        color: plot::ADAPTED,
        width: 3,
    });
    plot::views(path, title, &curves, &plot::desired_positions(constraints))
}

/// One metric's scores at one grade for one primitive, as [`grades`] draws them.
pub struct GradePoint<'a> {
    /// `dmp` or `kmp`.
    pub primitive: &'a str,
    /// The grade.
    pub grade: harness::experiments::Grade,
    /// `learned`, `mse`, `mle` or `frechet`.
    pub metric: &'a str,
    /// Mean Spearman with the judge.
    pub spearman: f64,
    /// Median judge regret of the metric's minimum.
    pub regret: f64,
}

/// `<stem>-<primitive>.png` for each primitive in `points`: mean Spearman (higher is better)
/// and median regret (lower is better) against the displacement grade, one line per metric.
pub fn grades(dir: &Path, stem: &str, title: &str, points: &[GradePoint]) -> Result<()> {
    use harness::experiments::Grade;
    let x: Vec<&str> = Grade::ALL.iter().map(|g| g.name()).collect();
    for primitive in ["dmp", "kmp"] {
        let of = |metric: &str, value: &dyn Fn(&GradePoint) -> f64| -> Vec<f64> {
            Grade::ALL
                .iter()
                .map(|&g| {
                    points
                        .iter()
                        .find(|p| p.primitive == primitive && p.metric == metric && p.grade == g)
                        .map_or(f64::NAN, value)
                })
                .collect()
        };
        let metrics = [
            ("learned", plot::ADAPTED),
            ("mse", plot::BASELINE),
            ("mle", RGBColor(44, 160, 44)),
            ("frechet", RGBColor(148, 103, 189)),
        ];
        let lines = |value: &dyn Fn(&GradePoint) -> f64| -> Vec<plot::Line> {
            metrics
                .iter()
                .map(|&(metric, color)| plot::Line {
                    label: metric.to_string(),
                    color,
                    values: of(metric, value),
                })
                .filter(|l| l.values.iter().any(|v| v.is_finite()))
                .collect()
        };
        let (spearman, regret) = (lines(&|p| p.spearman), lines(&|p| p.regret));
        if spearman.is_empty() {
            continue;
        }
        plot::panels(
            &dir.join(format!("{stem}-{primitive}.png")),
            &format!("{title}: {}", primitive.to_uppercase()),
            &x,
            &[
                ("mean Spearman with the judge (higher is better)", spearman),
                ("median regret of the minimum (lower is better)", regret),
            ],
        )?;
    }
    Ok(())
}
