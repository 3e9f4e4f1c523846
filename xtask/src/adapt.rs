//! `cargo xtask adapt`: one adaptation, printed as text or JSON, optionally written as CSV.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use lfd_core::Theta;
use serde_json::{Value, json};
use tuner::PrimitiveKind;

use harness::demos::{Demos, DesiredPoints};

/// Flags of `cargo xtask adapt`.
#[derive(Args, Debug)]
pub struct AdaptArgs {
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
    /// Kernel width k_h.
    #[arg(long, allow_hyphen_values = true, default_value_t = Theta::DEFAULT.k_h)]
    pub kh: f64,
    /// Regularisation lambda.
    #[arg(long, allow_hyphen_values = true, default_value_t = Theta::DEFAULT.lambda)]
    pub lambda: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write the adapted trajectory as CSV (t, positions, velocities).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Draw demonstrations, adapted trajectory and desired points (.png or .svg).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Encoder weights for `costs.learned` (default: the shipped letters weights).
    #[arg(long)]
    pub weights: Option<PathBuf>,
}

/// The encoder that scores `dim`-D trajectories with the learned metric, or `None` (with a
/// note) when no weights were given and the shipped ones do not cover this dimension.
pub fn learned_encoder(
    weights: Option<&std::path::Path>,
    dim: usize,
) -> Result<Option<siamese::Encoder>> {
    let default = crate::models::letters_weights();
    let path = weights.unwrap_or(&default);
    if weights.is_none() && (!path.exists() || !crate::models::learned_metric_supports(dim)) {
        eprintln!(
            "note: no learned metric for {dim}-D trajectories at {}; costs.learned is null",
            path.display()
        );
        return Ok(None);
    }
    Ok(Some(crate::models::load_encoder(Some(path), dim)?.0))
}

/// Runs `cargo xtask adapt`.
pub fn run(args: &AdaptArgs) -> Result<()> {
    let theta = Theta::new(args.kh, args.lambda);
    let (primitive, demos) = args
        .source
        .fit(args.model, args.dmp_scaling, &args.points)?;
    for w in primitive.warnings() {
        eprintln!("warning: {w}");
    }
    let adapted = primitive.adapt(theta)?;
    let encoder = learned_encoder(args.weights.as_deref(), adapted.dim())?;
    let costs = primitive.costs(&adapted, encoder.as_ref())?;
    let shown = harness::demos::Shown::of(&primitive, &demos, &adapted)?;
    let limits = harness::demos::LimitReport::of(&primitive, theta)?;
    if let Some(path) = &args.plot {
        let title = format!(
            "{} {}, k_h = {}, lambda = {}",
            args.model.name(),
            args.source.describe(),
            theta.k_h,
            theta.lambda
        );
        let kmp = args.model == PrimitiveKind::Kmp;
        let draw = |path: &std::path::Path, title: &str, d: &harness::demos::Drawn| {
            viz::experiments::adaptation_within(
                path,
                title,
                &d.demos,
                kmp.then_some(&d.reference),
                &d.adapted,
                &d.constraints,
                primitive.limits(),
                limits.as_ref().map(|l| &l.unlimited),
            )
        };
        draw(path, &title, &shown.position)?;
        if let Some(orientation) = &shown.orientation {
            draw(
                &crate::args::beside(path, "orientation"),
                &format!("{title}, orientation (rad, rotation vector at the base)"),
                orientation,
            )?;
        }
    }
    if let Some(path) = &args.out {
        shown.write(path)?;
    }
    let report = json!({
        "model": args.model.name(),
        "source": args.source.describe(),
        "dim": adapted.dim(),
        "n_points": adapted.len(),
        "theta": {"k_h": theta.k_h, "lambda": theta.lambda},
        "constraint_errors": shown.errors,
        "orientation_errors": shown.orientation_errors,
        "costs": costs,
        "limits": limits,
        "out": args.out.as_ref().map(|p| p.display().to_string()),
    });
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        print_text(&report, limits.as_ref())?;
    }
    Ok(())
}

fn print_text(r: &Value, limits: Option<&harness::demos::LimitReport>) -> Result<()> {
    outln!(
        "{} adaptation of {} ({}-D, {} points), k_h = {}, lambda = {}",
        r["model"].as_str().unwrap_or(""),
        r["source"].as_str().unwrap_or(""),
        r["dim"],
        r["n_points"],
        r["theta"]["k_h"],
        r["theta"]["lambda"]
    )?;
    outln!("constraint errors: {}", r["constraint_errors"])?;
    if !r["orientation_errors"].is_null() {
        outln!("orientation errors (rad): {}", r["orientation_errors"])?;
    }
    if let Some(limits) = limits {
        outln!("{}", limits.line())?;
    }
    if let Some(costs) = r["costs"].as_object() {
        for (k, v) in costs {
            outln!("  {k:>8}: {v}")?;
        }
    }
    if let Some(p) = r["out"].as_str() {
        outln!("wrote {p}")?;
    }
    Ok(())
}
