//! The experiments' figures: E1's pair where the classic metric and the learned one disagree,
//! E2–E3's adaptations and cost curves, the cross-validation's worst mistakes, and `tune`'s
//! result.

use std::path::Path;

use harness::experiments::{Case, SweepSummary};
use harness::human_cv::Mistake;
use lfd_core::{Constraints, Limits, Quantity, Trajectory};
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
    limits: &Limits,
) -> Result<()> {
    let lines = limit_lines(limits, demos.iter().chain([initial, best]))?;
    let mut curves = plot::demo_curves(demos);
    curves.extend(limit_curves(&lines));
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
    adaptation_within(
        path,
        title,
        demos,
        reference,
        adapted,
        constraints,
        &Limits::none(),
        None,
    )
}

/// [`adaptation`] with the position limits drawn as lines across the figure (2-D; labelled
/// with their windows) and the adaptation without them (`unlimited`) beside it.
#[allow(clippy::too_many_arguments)]
pub fn adaptation_within(
    path: &Path,
    title: &str,
    demos: &[Trajectory],
    reference: Option<&Trajectory>,
    adapted: &Trajectory,
    constraints: &Constraints,
    limits: &Limits,
    unlimited: Option<&Trajectory>,
) -> Result<()> {
    let lines = limit_lines(limits, demos.iter().chain([adapted]).chain(unlimited))?;
    let mut curves = plot::demo_curves(demos);
    if let Some(u) = unlimited {
        curves.push(Curve {
            label: "without the limits".into(),
            trajectory: u,
            color: RGBColor(255, 160, 60),
            width: 2,
        });
    }
    curves.extend(limit_curves(&lines));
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

/// Each 2-D position limit as a segment across the box of `paths` (widened by a fifth),
/// labelled as the user wrote it; none in other dimensions.
fn limit_lines<'a>(
    limits: &Limits,
    paths: impl Iterator<Item = &'a Trajectory>,
) -> Result<Vec<(String, Trajectory)>> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut dim = 0;
    for p in paths {
        dim = p.dim();
        if dim != 2 {
            return Ok(Vec::new());
        }
        for d in 0..2 {
            lo[d] = lo[d].min(p.positions().row(d).min());
            hi[d] = hi[d].max(p.positions().row(d).max());
        }
    }
    if dim != 2 {
        return Ok(Vec::new());
    }
    let pad = 0.2 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
    let (lo, hi) = ([lo[0] - pad, lo[1] - pad], [hi[0] + pad, hi[1] + pad]);
    let mut lines = Vec::new();
    for l in limits
        .limits
        .iter()
        .filter(|l| l.quantity == Quantity::Position)
    {
        let (a, b, c) = (l.normal[0], l.normal[1], l.offset);
        // a·x + b·y = c across the box, along the axis the normal leans away from
        let (p, q) = if b.abs() >= a.abs() {
            ((lo[0], (c - a * lo[0]) / b), (hi[0], (c - a * hi[0]) / b))
        } else {
            (((c - b * lo[1]) / a, lo[1]), ((c - b * hi[1]) / a, hi[1]))
        };
        let positions = nalgebra::DMatrix::from_column_slice(2, 2, &[p.0, p.1, q.0, q.1]);
        let line = Trajectory::from_positions(vec![0.0, 1.0], positions)?;
        lines.push((format!("limit {}", l.label), line));
    }
    Ok(lines)
}

/// The limits' lines as thin grey curves.
fn limit_curves(lines: &[(String, Trajectory)]) -> impl Iterator<Item = Curve<'_>> {
    lines.iter().map(|(label, line)| Curve {
        label: label.clone(),
        trajectory: line,
        color: RGBColor(90, 90, 90),
        width: 1,
    })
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
