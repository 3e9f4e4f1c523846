//! `cargo xtask adapt`: one adaptation, printed as text or JSON, optionally written as CSV.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use lfd_core::gmm::GmmConfig;
use lfd_core::gmr::{self, DEFAULT_REFERENCE_POINTS};
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::{Constraints, Theta, Trajectory, ViaPoint, Waypoint, io};
use nalgebra::DVector;
use serde_json::{Value, json};

use crate::args::{parse_point, parse_via};
use crate::demos::DemoArgs;
use crate::plot::{self, Curve};

/// Movement primitive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Model {
    /// DMP with a GP forcing term (one demonstration; new start and end).
    Dmp,
    /// KMP on a GMM/GMR reference (several demonstrations; start, via and end).
    Kmp,
}

impl Model {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Model::Dmp => "dmp",
            Model::Kmp => "kmp",
        }
    }
}

/// The desired positions (start, via-points, end), for figures.
pub fn desired_positions(c: &Constraints) -> Vec<&[f64]> {
    c.start
        .iter()
        .chain(c.via.iter().map(|v| &v.point))
        .chain(c.end.iter())
        .map(|w| w.position.as_slice())
        .collect()
}

/// The desired positions' first two coordinates, for x-y figures.
pub fn desired_xy(c: &Constraints) -> Vec<(f64, f64)> {
    desired_positions(c)
        .into_iter()
        .map(|p| (p[0], p.get(1).copied().unwrap_or(0.0)))
        .collect()
}

/// The desired-point flags shared by `adapt` and `tune`.
#[derive(Args, Debug)]
pub struct PointArgs {
    /// New start X,Y[,Z] (DMP default: the demonstration's; KMP: the reference's stays).
    #[arg(long, allow_hyphen_values = true)]
    pub start: Option<String>,
    /// New end X,Y[,Z] (DMP default: the demonstration's; KMP: the reference's stays).
    #[arg(long, allow_hyphen_values = true)]
    pub end: Option<String>,
    /// Via-point T:X,Y or T:X,Y;VX,VY (KMP; time in seconds of the demonstration's clock);
    /// repeatable.
    #[arg(long, allow_hyphen_values = true)]
    pub via: Vec<String>,
}

impl PointArgs {
    /// The constraints these flags describe; see [`constraints_from`].
    pub fn constraints(&self, demo: &Trajectory, fill_endpoints: bool) -> Result<Constraints> {
        constraints_from(&self.start, &self.end, &self.via, demo, fill_endpoints)
    }
}

/// Flags of `cargo xtask adapt`.
#[derive(Args, Debug)]
pub struct AdaptArgs {
    /// dmp or kmp.
    #[arg(long, value_enum, default_value = "dmp")]
    pub model: Model,
    /// How the DMP's forcing term follows new endpoints: `per-axis` (the method's: each
    /// coordinate scaled by its own gap ratio) or `similarity` (turned and scaled as a whole).
    #[arg(long, default_value = "per-axis")]
    pub dmp_scaling: lfd_core::ForcingScaling,
    #[command(flatten)]
    pub source: DemoArgs,
    #[command(flatten)]
    pub points: PointArgs,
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

/// Builds the constraints from the flags. With `fill_endpoints` (DMP), the demonstration's own
/// start and end stand in for those not given; otherwise (KMP) they stay unconstrained and the
/// reference's own points remain.
pub fn constraints_from(
    start: &Option<String>,
    end: &Option<String>,
    via: &[String],
    demo: &Trajectory,
    fill_endpoints: bool,
) -> Result<Constraints> {
    let endpoint = |given: &Option<String>, own: DVector<f64>| -> Result<Option<Waypoint>> {
        Ok(match given {
            Some(s) => Some(Waypoint::position(parse_point(s)?)),
            None if fill_endpoints => Some(Waypoint::position(own)),
            None => None,
        })
    };
    let start = endpoint(start, demo.start())?;
    let end = endpoint(end, demo.end())?;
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
    let c = Constraints { start, via, end };
    c.validate(demo.dim(), demo.start_time(), demo.end_time())?;
    Ok(c)
}

/// Runs `cargo xtask adapt`.
pub fn run(args: &AdaptArgs) -> Result<()> {
    let theta = Theta::new(args.kh, args.lambda);
    let (adapted, constraints, costs, shown) = match args.model {
        Model::Dmp => {
            let demo = args.source.single()?;
            let c = args.points.constraints(&demo, true)?;
            if !c.via.is_empty() {
                bail!(
                    "--via is not supported by --model dmp (a DMP adapts start and end only); use --model kmp"
                );
            }
            let dmp = args.source.fit_dmp(&demo, args.dmp_scaling)?;
            let (s, g) = (
                &c.start.as_ref().expect("set").position,
                &c.end.as_ref().expect("set").position,
            );
            let out = dmp.adapt(theta, s, g)?;
            let encoder = learned_encoder(args.weights.as_deref(), demo.dim())?;
            let costs = tuner::Costs::of(&out, dmp.demo(), None, encoder.as_ref())?;
            (out, c, costs, vec![dmp.demo().clone()])
        }
        Model::Kmp => {
            let demos = args.source.several()?;
            let reference =
                gmr::reference_from_demos(&demos, &GmmConfig::default(), DEFAULT_REFERENCE_POINTS)?;
            let c = args.points.constraints(&reference.mean, false)?;
            let kmp = Kmp::new(&reference, &c, KmpConfig::default())?;
            for w in kmp.warnings() {
                eprintln!("warning: {w}");
            }
            let out = kmp.predict(theta)?;
            let encoder = learned_encoder(args.weights.as_deref(), reference.mean.dim())?;
            let costs = tuner::Costs::of(
                &out,
                &reference.mean,
                Some(&reference.covariances),
                encoder.as_ref(),
            )?;
            let mut shown = demos;
            shown.push(reference.mean.clone());
            (out, c, costs, shown)
        }
    };
    let errors = constraints.errors(&adapted);
    if let Some(path) = &args.plot {
        let mut curves = plot::demo_curves(&shown);
        if args.model == Model::Kmp
            && let Some(last) = curves.last_mut()
        {
            last.label = "GMR reference".into();
            last.color = plot::BASELINE;
        }
        curves.push(Curve {
            label: "adapted".into(),
            trajectory: &adapted,
            color: plot::ADAPTED,
            width: 3,
        });
        let title = format!(
            "{} {}, k_h = {}, lambda = {}",
            args.model.name(),
            args.source.describe(),
            theta.k_h,
            theta.lambda
        );
        plot::views(path, &title, &curves, &desired_positions(&constraints))?;
    }
    if let Some(path) = &args.out {
        io::csv::write(path, std::slice::from_ref(&adapted))?;
    }
    let report = json!({
        "model": args.model.name(),
        "source": args.source.describe(),
        "dim": adapted.dim(),
        "n_points": adapted.len(),
        "theta": {"k_h": theta.k_h, "lambda": theta.lambda},
        "constraint_errors": errors,
        "costs": costs,
        "out": args.out.as_ref().map(|p| p.display().to_string()),
    });
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        print_text(&report)?;
    }
    Ok(())
}

fn print_text(r: &Value) -> Result<()> {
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
