//! `cargo xtask tune`: tune Theta for one adaptation with GD or BO and a chosen metric.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use clap::Args;
use lfd_core::{Theta, ThetaBounds};
use serde_json::json;
use tuner::{BoConfig, GdConfig, MetricKind, Optimizer, OptimizerKind, PrimitiveKind};

use harness::demos::{Demos, DesiredPoints, parse_point};

/// Flags of `cargo xtask tune`.
#[derive(Args, Debug)]
pub struct TuneArgs {
    /// The movement primitive.
    #[arg(long, value_enum, default_value = "dmp")]
    pub model: PrimitiveKind,
    /// How the DMP's forcing term follows new endpoints: `similarity` (turned and scaled as a
    /// whole; the default: on recorded letters the method's per-axis sweeps rank as noise) or
    /// `per-axis` (the method's: each coordinate scaled by its own gap ratio).
    #[arg(long, default_value = "similarity")]
    pub dmp_scaling: lfd_core::ForcingScaling,
    #[command(flatten)]
    pub source: Demos,
    #[command(flatten)]
    pub points: DesiredPoints,
    /// The optimizer.
    #[arg(long, value_enum, default_value = "bo")]
    pub optimizer: OptimizerKind,
    /// The metric minimised.
    #[arg(long, value_enum, default_value = "learned")]
    pub metric: MetricKind,
    /// GD updates (default 30) or BO evaluations (default 100).
    #[arg(long)]
    pub iters: Option<usize>,
    /// BO points proposed together and evaluated in parallel (1: sequential BO).
    #[arg(long, default_value_t = 2)]
    pub batch: usize,
    /// Initial KH,LAMBDA (default 6,1): where GD starts and BO's first evaluation.
    #[arg(long)]
    pub init: Option<String>,
    /// GD learning rate in log space.
    #[arg(long, default_value_t = GdConfig::default().learning_rate)]
    pub learning_rate: f64,
    /// Seed of BO's initial design.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Folder for figures (adapted trajectories, cost curve).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write the best adapted trajectory as CSV.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Encoder weights (default: the shipped letters weights).
    #[arg(long)]
    pub weights: Option<PathBuf>,
}

/// Runs `cargo xtask tune`.
pub fn run(args: &TuneArgs) -> Result<()> {
    let started = Instant::now();
    crate::args::check_outputs(
        &[("--out", args.out.as_deref())],
        &[("--plot", args.plot.as_deref())],
    )?;
    let metric = args.metric;
    let bounds = ThetaBounds::DEFAULT;
    let (primitive, demos) = args
        .source
        .fit(args.model, args.dmp_scaling, &args.points)?;
    let reference = primitive.reference();
    let encoder = if matches!(metric, MetricKind::Learned | MetricKind::LearnedConstrained) {
        Some(crate::models::load_encoder(args.weights.as_deref(), reference.dim())?.0)
    } else {
        None
    };
    let init = match &args.init {
        Some(s) => {
            let p = parse_point(s)?;
            if p.len() != 2 {
                bail!("--init takes KH,LAMBDA");
            }
            Theta::new(p[0], p[1])
        }
        None => Theta::DEFAULT,
    };
    init.check(&bounds)?;
    let bar = viz::progress::spinner(format!(
        "tuning {} with {} on {}",
        args.model.name(),
        metric.name(),
        args.source.describe()
    ));
    // the flags this command adds to the optimizer's defaults
    let optimizer = match Optimizer::of_kind(args.optimizer, args.iters, args.seed)? {
        Optimizer::Gd(gd) => Optimizer::Gd(GdConfig {
            learning_rate: args.learning_rate,
            init,
            ..gd
        }),
        Optimizer::Bo(bo) => Optimizer::Bo(BoConfig {
            batch: args.batch,
            start: Some(init),
            ..bo
        }),
        fixed @ Optimizer::Fixed(_) => fixed,
    };
    let tuning =
        harness::tuning::tune(&primitive, metric, encoder.as_ref(), &optimizer).map_err(|e| {
            let fix = matches!(
                e,
                harness::HarnessError::Tuning(tuner::TuneError::NoGradient(_))
            );
            let e = anyhow::Error::new(e);
            if fix {
                e.context("--metric without a gradient: pass --optimizer bo")
            } else {
                e
            }
        })?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    let (report, best, costs, judgement) = (
        &tuning.report,
        &tuning.best,
        tuning.costs,
        &tuning.judgement,
    );
    let shown = harness::demos::Shown::of(&primitive, &demos, best)?;
    let limits = harness::demos::LimitReport::of(&primitive, report.best_theta)?;
    if let Some(path) = &args.out {
        shown.write(path)?;
    }
    if let Some(dir) = &args.plot {
        let title = format!(
            "{} {} {} — {}",
            args.model.name(),
            report.optimizer,
            report.metric.name(),
            args.source.describe()
        );
        viz::experiments::tuning(
            dir,
            &title,
            report,
            &shown.position.demos,
            (
                &harness::demos::Shown::of(&primitive, &demos, &tuning.initial)?
                    .position
                    .adapted,
                &shown.position.adapted,
            ),
            &shown.position.constraints,
            primitive.limits(),
        )?;
        if let Some(o) = &shown.orientation {
            viz::experiments::adaptation(
                &dir.join("orientation.png"),
                &format!("{title}, orientation (rad, rotation vector at the base)"),
                &o.demos,
                (args.model == PrimitiveKind::Kmp).then_some(&o.reference),
                &o.adapted,
                &o.constraints,
            )?;
        }
    }
    let out = json!({
        "model": args.model.name(),
        "source": args.source.describe(),
        "optimizer": report.optimizer,
        "metric": metric.name(),
        "initial_theta": report.initial_theta,
        "initial_cost": report.initial_cost,
        "best_theta": report.best_theta,
        "best_cost": report.best_cost,
        "evaluations": report.history.len(),
        "history": report.history,
        "constraint_errors": shown.errors,
        "orientation_errors": shown.orientation_errors,
        "costs": costs,
        "limits": limits,
        "judge": judgement,
        "seconds": seconds,
    });
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&out)?)?;
    } else {
        outln!(
            "{} {} on {}: {} from {:.4} at k_h = {:.4e}, lambda = {:.4e} to {:.4} at k_h = {:.4e}, lambda = {:.4e} ({} evaluations, {:.2} s)",
            args.model.name(),
            report.optimizer,
            args.source.describe(),
            metric.name(),
            report.initial_cost,
            report.initial_theta.k_h,
            report.initial_theta.lambda,
            report.best_cost,
            report.best_theta.k_h,
            report.best_theta.lambda,
            report.history.len(),
            seconds
        )?;
        outln!("constraint errors: {}", json!(shown.errors))?;
        if let Some(e) = &shown.orientation_errors {
            outln!("orientation errors (rad): {}", json!(e))?;
        }
        outln!("costs of the result: {}", serde_json::to_value(costs)?)?;
        if let Some(l) = &limits {
            outln!("{}", l.line())?;
        }
        outln!(
            "judge: shape {:.3}, constraints {:.3}, jerk ratio {:.1}, total {:.3}",
            judgement.shape,
            judgement.constraints,
            judgement.jerk_ratio,
            judgement.total
        )?;
    }
    Ok(())
}
