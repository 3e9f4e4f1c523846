//! What a tuner minimises: a [`FittedPrimitive`]'s adaptation scored by a [`MetricKind`]
//! against its reference, with the exact log-space gradient where the metric has one.

use lfd_core::pose::PoseCoordinates;
use lfd_core::{Constraints, Theta, Trajectory, metrics};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use siamese::LearnedMetric;

use crate::{FittedPrimitive, Result, TuneError};

/// The cost a tuner minimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum MetricKind {
    /// The learned metric, `||S(demo) - S(adapted)||`.
    Learned,
    /// Mean squared error to the demo / reference mean (DMP baseline).
    Mse,
    /// Mahalanobis error with the reference covariances (KMP baseline).
    Mle,
    /// Discrete Fréchet distance (no gradient: BO only).
    Frechet,
    /// Composite: the learned `L` plus [`CONSTRAINT_WEIGHT`] `x sum_i (e_i / r)^2`, `e_i` the
    /// distances from the desired points and `r` the reference's RMS radius. `L` alone cannot see
    /// whether the desired points are met (every training triplet meets them); use this where
    /// the primitive can miss them (KMP with a very wide kernel). Always report it beside the
    /// plain learned metric.
    #[serde(rename = "learned_constrained")]
    LearnedConstrained,
}

/// Weight of the constraint term of [`MetricKind::LearnedConstrained`]: a miss of 10 % of the
/// reference's RMS radius adds 1 to `L` (a good letter adaptation has `L` of about 5–10).
pub const CONSTRAINT_WEIGHT: f64 = 100.0;

impl MetricKind {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            MetricKind::Learned => "learned",
            MetricKind::Mse => "mse",
            MetricKind::Mle => "mle",
            MetricKind::Frechet => "frechet",
            MetricKind::LearnedConstrained => "learned_constrained",
        }
    }
}

/// Every metric's cost of one adaptation against its reference, as the reports quote them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Costs {
    /// The learned metric, when an encoder was given.
    pub learned: Option<f64>,
    /// Mean squared error.
    pub mse: f64,
    /// Mahalanobis error, when the reference has covariances (a KMP's GMR reference).
    pub mle: Option<f64>,
    /// Discrete Fréchet distance.
    pub frechet: f64,
}

impl Costs {
    /// The costs of `adapted` against `reference` (with its `covariances`, if any), the
    /// learned one under `encoder`; trajectories in `pose` coordinates take MSE's orientation
    /// part as the geodesic angle.
    pub fn of(
        adapted: &Trajectory,
        reference: &Trajectory,
        covariances: Option<&[DMatrix<f64>]>,
        encoder: Option<&siamese::Encoder>,
        pose: Option<&PoseCoordinates>,
    ) -> Result<Self> {
        let learned = match encoder {
            Some(e) => Some(LearnedMetric::new(e, reference)?.cost(adapted)?),
            None => None,
        };
        let mle = match covariances {
            Some(c) => Some(metrics::mle(adapted, reference, &metrics::precisions(c)?)?),
            None => None,
        };
        Ok(Costs {
            learned,
            mse: match pose {
                Some(c) => lfd_core::pose::metrics::mse(c, adapted, reference)?,
                None => metrics::mse(adapted, reference)?,
            },
            mle,
            frechet: metrics::frechet(adapted, reference)?,
        })
    }
}

enum Scorer<'a> {
    Learned(LearnedMetric<'a>),
    /// The learned metric, the desired points and `1 / r^2`.
    LearnedConstrained(LearnedMetric<'a>, &'a Constraints, f64),
    Mse,
    /// MSE on pose coordinates, the orientation part by the geodesic angle.
    PoseMse(PoseCoordinates),
    Mle(Vec<DMatrix<f64>>),
    Frechet,
}

/// A fitted primitive and a metric against its reference (the demo for DMP, the GMR mean for
/// KMP).
pub struct Objective<'a> {
    primitive: &'a FittedPrimitive,
    reference: &'a Trajectory,
    scorer: Scorer<'a>,
    kind: MetricKind,
}

impl<'a> Objective<'a> {
    /// Builds an objective. `encoder` is needed for the learned metrics; MLE needs the
    /// reference's covariances (a KMP primitive).
    pub fn new(
        primitive: &'a FittedPrimitive,
        kind: MetricKind,
        encoder: Option<&'a siamese::Encoder>,
    ) -> Result<Self> {
        let reference = primitive.reference();
        let scorer = match kind {
            MetricKind::Learned => {
                let enc = encoder.ok_or_else(|| {
                    TuneError::Invalid("the learned metric needs encoder weights".into())
                })?;
                Scorer::Learned(LearnedMetric::new(enc, reference)?)
            }
            MetricKind::LearnedConstrained => {
                let enc = encoder.ok_or_else(|| {
                    TuneError::Invalid("the learned metric needs encoder weights".into())
                })?;
                let radius = siamese::frame::DemoFrame::of(reference)?.scale;
                Scorer::LearnedConstrained(
                    LearnedMetric::new(enc, reference)?,
                    primitive.constraints(),
                    1.0 / (radius * radius),
                )
            }
            MetricKind::Mse => match primitive.pose_coordinates() {
                Some(c) => Scorer::PoseMse(*c),
                None => Scorer::Mse,
            },
            MetricKind::Mle => {
                let c = primitive.covariances().ok_or_else(|| {
                    TuneError::Invalid("MLE needs reference covariances (KMP)".into())
                })?;
                Scorer::Mle(metrics::precisions(c)?)
            }
            MetricKind::Frechet => Scorer::Frechet,
        };
        Ok(Objective {
            primitive,
            reference,
            scorer,
            kind,
        })
    }

    /// Which metric.
    pub fn kind(&self) -> MetricKind {
        self.kind
    }

    /// The primitive it adapts.
    pub fn primitive(&self) -> &'a FittedPrimitive {
        self.primitive
    }

    /// The cost of an adapted trajectory.
    pub fn score(&self, adapted: &Trajectory) -> Result<f64> {
        Ok(match &self.scorer {
            Scorer::Learned(m) => m.cost(adapted)?,
            Scorer::LearnedConstrained(m, c, inv_r2) => {
                m.cost(adapted)?
                    + CONSTRAINT_WEIGHT * inv_r2 * c.squared_error_and_gradient(adapted).0
            }
            Scorer::Mse => metrics::mse(adapted, self.reference)?,
            Scorer::PoseMse(c) => lfd_core::pose::metrics::mse(c, adapted, self.reference)?,
            Scorer::Mle(p) => metrics::mle(adapted, self.reference, p)?,
            Scorer::Frechet => metrics::frechet(adapted, self.reference)?,
        })
    }

    /// Cost at `theta`.
    pub fn value(&self, theta: Theta) -> Result<f64> {
        self.score(&self.primitive.adapt(theta)?)
    }

    /// Cost and its exact gradient with respect to `[ln k_h, ln lambda]`.
    pub fn value_and_log_gradient(&self, theta: Theta) -> Result<(f64, [f64; 2])> {
        let (adapted, d) = self.primitive.adapt_with_derivatives(theta)?;
        let (cost, gp, gv) = match &self.scorer {
            Scorer::Learned(m) => m.cost_and_gradient(&adapted)?,
            Scorer::LearnedConstrained(m, c, inv_r2) => {
                let (l, gp, gv) = m.cost_and_gradient(&adapted)?;
                let (e2, ge) = c.squared_error_and_gradient(&adapted);
                let w = CONSTRAINT_WEIGHT * inv_r2;
                (l + w * e2, gp + ge * w, gv)
            }
            Scorer::Mse => {
                let (gp, gv) = metrics::mse_gradient(&adapted, self.reference)?;
                (metrics::mse(&adapted, self.reference)?, gp, gv)
            }
            Scorer::PoseMse(c) => {
                let (gp, gv) = lfd_core::pose::metrics::mse_gradient(c, &adapted, self.reference)?;
                (
                    lfd_core::pose::metrics::mse(c, &adapted, self.reference)?,
                    gp,
                    gv,
                )
            }
            Scorer::Mle(p) => {
                let (gp, gv) = metrics::mle_gradient(&adapted, self.reference, p)?;
                (metrics::mle(&adapted, self.reference, p)?, gp, gv)
            }
            Scorer::Frechet => return Err(TuneError::NoGradient("Fréchet")),
        };
        let dot = |t: &lfd_core::TrajectoryTangent| gp.dot(&t.positions) + gv.dot(&t.velocities);
        Ok((
            cost,
            [theta.k_h * dot(&d.k_h), theta.lambda * dot(&d.lambda)],
        ))
    }
}
