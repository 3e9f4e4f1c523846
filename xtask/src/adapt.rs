//! `cargo xtask adapt`: one adaptation, printed as text or JSON, optionally written as CSV.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use lfd_core::{Constraints, GpDmp, Theta, Trajectory, ViaPoint, Waypoint, io, metrics};
use serde_json::{Value, json};

use crate::args::{parse_point, parse_via};
use crate::demos::DemoSource;

/// Movement primitive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Model {
    /// DMP with a GP forcing term (one demonstration; new start and end).
    Dmp,
    /// KMP on a GMM/GMR reference (several demonstrations; start, via and end).
    Kmp,
}

/// Flags of `cargo xtask adapt`.
#[derive(Args, Debug)]
pub struct AdaptArgs {
    /// dmp or kmp.
    #[arg(long, value_enum, default_value = "dmp")]
    pub model: Model,
    #[command(flatten)]
    pub source: DemoSource,
    /// New start X,Y[,Z] (default: the demonstration's).
    #[arg(long, allow_hyphen_values = true)]
    pub start: Option<String>,
    /// New end X,Y[,Z] (default: the demonstration's).
    #[arg(long, allow_hyphen_values = true)]
    pub end: Option<String>,
    /// Via-point T:X,Y (KMP; time in seconds of the demonstration's clock); repeatable.
    #[arg(long, allow_hyphen_values = true)]
    pub via: Vec<String>,
    /// Kernel width k_h.
    #[arg(long, default_value_t = Theta::DEFAULT.k_h)]
    pub kh: f64,
    /// Regularisation lambda.
    #[arg(long, default_value_t = Theta::DEFAULT.lambda)]
    pub lambda: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write the adapted trajectory as CSV (t, positions, velocities).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Builds the constraints from the flags; `demo_*` fill what is not given.
pub fn constraints_from(
    start: &Option<String>,
    end: &Option<String>,
    via: &[String],
    demo: &Trajectory,
) -> Result<Constraints> {
    let start = match start {
        Some(s) => parse_point(s)?,
        None => demo.start(),
    };
    let end = match end {
        Some(s) => parse_point(s)?,
        None => demo.end(),
    };
    let via = via
        .iter()
        .map(|v| {
            let v = parse_via(v)?;
            Ok(ViaPoint {
                t: v.t,
                point: Waypoint {
                    position: v.position,
                    velocity: v.velocity,
                    covariance: None,
                },
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let c = Constraints {
        start: Some(Waypoint::position(start)),
        via,
        end: Some(Waypoint::position(end)),
    };
    c.validate(demo.dim(), demo.start_time(), demo.end_time())?;
    Ok(c)
}

/// Runs `cargo xtask adapt`.
pub fn run(args: &AdaptArgs) -> Result<()> {
    let theta = Theta::new(args.kh, args.lambda);
    let (adapted, constraints, costs) = match args.model {
        Model::Dmp => {
            let demo = args.source.single()?;
            let c = constraints_from(&args.start, &args.end, &args.via, &demo)?;
            if !c.via.is_empty() {
                bail!(
                    "--via is not supported by --model dmp (a DMP adapts start and end only); use --model kmp"
                );
            }
            let dmp = GpDmp::fit(&demo)?;
            let (s, g) = (
                &c.start.as_ref().expect("set").position,
                &c.end.as_ref().expect("set").position,
            );
            let out = dmp.adapt(theta, s, g)?;
            let costs = json!({
                "mse": metrics::mse(&out, dmp.demo())?,
                "frechet": metrics::frechet(&out, dmp.demo())?,
            });
            (out, c, costs)
        }
        Model::Kmp => bail!("--model kmp is not available yet"),
    };
    let errors = constraints.errors(&adapted);
    if let Some(path) = &args.out {
        io::csv::write(path, std::slice::from_ref(&adapted))?;
    }
    let report = json!({
        "model": format!("{:?}", args.model).to_lowercase(),
        "source": args.source.describe(),
        "dim": adapted.dim(),
        "n_points": adapted.len(),
        "theta": {"k_h": theta.k_h, "lambda": theta.lambda},
        "constraint_errors": errors,
        "costs": costs,
        "out": args.out.as_ref().map(|p| p.display().to_string()),
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_text(&report);
    }
    Ok(())
}

fn print_text(r: &Value) {
    println!(
        "{} adaptation of {} ({}-D, {} points), k_h = {}, lambda = {}",
        r["model"].as_str().unwrap_or(""),
        r["source"].as_str().unwrap_or(""),
        r["dim"],
        r["n_points"],
        r["theta"]["k_h"],
        r["theta"]["lambda"]
    );
    println!("constraint errors: {}", r["constraint_errors"]);
    if let Some(costs) = r["costs"].as_object() {
        for (k, v) in costs {
            println!("  {k:>8}: {v}");
        }
    }
    if let Some(p) = r["out"].as_str() {
        println!("wrote {p}");
    }
}
