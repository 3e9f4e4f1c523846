//! [`FittedPrimitive`]: a movement primitive fitted to demonstrations and given one setting's
//! desired points, with the reference its metrics compare with — what every command, physics
//! run and experiment adapts, tunes and scores.

use lfd_core::gmr::Reference;
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::pose::{
    PoseConstraints, PoseCoordinates, PoseDmp, PoseKmp, PoseTrajectory, PoseWaypoint,
};
use lfd_core::{
    Constraints, ForcingScaling, GpDmp, Limited, Limits, Theta, ThetaDerivatives, Trajectory,
    Waypoint,
};
use nalgebra::{DMatrix, DVector, Isometry3, Translation3};
use serde::{Deserialize, Serialize};

use crate::{Costs, MetricKind, Result, TuneError};

/// The two movement primitives of the method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum PrimitiveKind {
    /// DMP with a GP forcing term (one demonstration; new start and end).
    Dmp,
    /// KMP on a GMM/GMR reference (several demonstrations; start, via and end).
    Kmp,
}

impl PrimitiveKind {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            PrimitiveKind::Dmp => "dmp",
            PrimitiveKind::Kmp => "kmp",
        }
    }

    /// The classic metric the method compares this primitive's adaptations with: MSE to the
    /// demonstration for a DMP, MLE under the reference's covariances for KMP.
    pub fn baseline(self) -> MetricKind {
        match self {
            PrimitiveKind::Dmp => MetricKind::Mse,
            PrimitiveKind::Kmp => MetricKind::Mle,
        }
    }
}

enum Model {
    Dmp {
        dmp: GpDmp,
        start: DVector<f64>,
        goal: DVector<f64>,
    },
    Kmp(Kmp),
    /// A pose DMP, adapted in pose coordinates.
    PoseDmp {
        dmp: Box<PoseDmp>,
        start: Isometry3<f64>,
        goal: Isometry3<f64>,
    },
}

/// A DMP or KMP fitted to demonstrations with one setting's desired points, as a function of
/// `Theta`, beside the reference its metrics compare with (the DMP's demonstration, KMP's GMR
/// mean with its covariances).
///
/// On poses ([`FittedPrimitive::pose_dmp`], [`FittedPrimitive::pose_kmp`]) every trajectory is
/// 6-D in [`PoseCoordinates`] — position, then the rotation vector at a base orientation times
/// a length — so the metrics, the optimizers and the reports work unchanged; MSE takes its
/// orientation part as the geodesic angle ([`lfd_core::pose::metrics::mse`]), MLE the
/// reference's tangent-space precision, and [`FittedPrimitive::adapt_pose`] maps back.
pub struct FittedPrimitive {
    model: Model,
    reference: Trajectory,
    covariances: Option<Vec<DMatrix<f64>>>,
    constraints: Constraints,
    pose: Option<PoseCoordinates>,
    limits: Limits,
}

/// A limited adaptation may break its limits on the dense grid by at most this share of the
/// reference's extent before it counts as infeasible (the working set settles far below it).
pub const LIMIT_TOLERANCE: f64 = 1e-4;

impl FittedPrimitive {
    /// A DMP fitted to `demo` (its forcing term carried to new endpoints by `scaling`), to meet
    /// `constraints`' start and end; via-points are refused (a DMP adapts start and end only).
    pub fn dmp(
        demo: &Trajectory,
        scaling: ForcingScaling,
        constraints: &Constraints,
    ) -> Result<Self> {
        Self::from_dmp(GpDmp::fit_scaled(demo, scaling)?, constraints)
    }

    /// A DMP already fitted, to meet `constraints`' start and end.
    pub fn from_dmp(dmp: GpDmp, constraints: &Constraints) -> Result<Self> {
        if !constraints.via.is_empty() {
            return Err(TuneError::Invalid(
                "a DMP adapts start and end only; via-points need KMP".into(),
            ));
        }
        let point = |w: &Option<Waypoint>, which: &str| {
            w.as_ref().map(|w| w.position.clone()).ok_or_else(|| {
                TuneError::Invalid(format!(
                    "a DMP needs a new {which} (the demonstration's own will do)"
                ))
            })
        };
        let (start, goal) = (
            point(&constraints.start, "start")?,
            point(&constraints.end, "end")?,
        );
        Ok(FittedPrimitive {
            reference: dmp.demo().clone(),
            covariances: None,
            constraints: Constraints::start_end(start.clone(), goal.clone()),
            model: Model::Dmp { dmp, start, goal },
            pose: None,
            limits: Limits::none(),
        })
    }

    /// A pose DMP (position and quaternion DMP under one `Theta`) fitted to `demo`, to meet
    /// `constraints`' start and end poses (the demonstration's own where not given); via poses
    /// are refused.
    pub fn pose_dmp(
        demo: &PoseTrajectory,
        scaling: ForcingScaling,
        constraints: &PoseConstraints,
    ) -> Result<Self> {
        if !constraints.via.is_empty() {
            return Err(TuneError::Invalid(
                "a DMP adapts start and end only; via poses need KMP".into(),
            ));
        }
        let dmp = PoseDmp::fit(demo, scaling)?;
        let demo = dmp.demo();
        let coordinates = PoseCoordinates::for_demos(std::slice::from_ref(demo))?;
        let own =
            |i: usize| PoseWaypoint::new(demo.pose(i).translation.vector, demo.orientations()[i]);
        let start = constraints.start.clone().unwrap_or_else(|| own(0));
        let goal = constraints
            .end
            .clone()
            .unwrap_or_else(|| own(demo.len() - 1));
        let isometry =
            |w: &PoseWaypoint| Isometry3::from_parts(Translation3::from(w.position), w.orientation);
        let desired = coordinates.constraints(&PoseConstraints {
            start: Some(start.clone()),
            via: Vec::new(),
            end: Some(goal.clone()),
        });
        Ok(FittedPrimitive {
            reference: coordinates.encode(demo, "the pose demonstration")?,
            covariances: None,
            constraints: desired,
            model: Model::PoseDmp {
                dmp: Box::new(dmp),
                start: isometry(&start),
                goal: isometry(&goal),
            },
            pose: Some(coordinates),
            limits: Limits::none(),
        })
    }

    /// KMP on pose demonstrations ([`PoseKmp`]) with one setting's desired poses inserted.
    pub fn pose_kmp(kmp: PoseKmp) -> Self {
        FittedPrimitive {
            reference: kmp.reference().mean.clone(),
            covariances: Some(kmp.reference().covariances.clone()),
            constraints: kmp.kmp().constraints().clone(),
            pose: Some(*kmp.coordinates()),
            model: Model::Kmp(kmp.kmp().clone()),
            limits: Limits::none(),
        }
    }

    /// The pose coordinates every trajectory is in, for a primitive on poses.
    pub fn pose_coordinates(&self) -> Option<&PoseCoordinates> {
        self.pose.as_ref()
    }

    /// The adapted poses at `theta`, for a primitive on poses.
    pub fn adapt_pose(&self, theta: Theta) -> Result<PoseTrajectory> {
        let coordinates = self.pose.as_ref().ok_or_else(|| {
            TuneError::Invalid("this primitive adapts positions, not poses".into())
        })?;
        Ok(coordinates.decode(&self.adapt(theta)?)?)
    }

    /// KMP on the GMR `reference` with `constraints` inserted as desired points (those not
    /// given keep the reference's own).
    pub fn kmp(
        reference: &Reference,
        constraints: &Constraints,
        config: KmpConfig,
    ) -> Result<Self> {
        let kmp = Kmp::new(reference, constraints, config)?;
        Ok(FittedPrimitive {
            reference: reference.mean.clone(),
            covariances: Some(reference.covariances.clone()),
            constraints: kmp.constraints().clone(),
            model: Model::Kmp(kmp),
            pose: None,
            limits: Limits::none(),
        })
    }

    /// Which primitive.
    pub fn kind(&self) -> PrimitiveKind {
        match self.model {
            Model::Dmp { .. } | Model::PoseDmp { .. } => PrimitiveKind::Dmp,
            Model::Kmp(_) => PrimitiveKind::Kmp,
        }
    }

    /// The classic metric this primitive's adaptations are compared with.
    pub fn baseline(&self) -> MetricKind {
        self.kind().baseline()
    }

    /// This primitive keeping `limits` (in the frame of its demonstrations) in every
    /// adaptation: LC-KMP, or the DMP's forcing term changed least in the GP's norm. Limits that
    /// break a desired point, contradict each other or do not fit the demonstrations are
    /// refused; pose primitives take none yet.
    pub fn with_limits(mut self, limits: Limits) -> Result<Self> {
        if limits.is_empty() {
            return Ok(self);
        }
        if self.pose.is_some() {
            return Err(TuneError::Invalid(
                "limits on pose skills are not supported yet: give them on a position skill".into(),
            ));
        }
        let r = &self.reference;
        limits.validate(r.dim(), r.start_time(), r.end_time(), &self.constraints)?;
        self.limits = limits;
        Ok(self)
    }

    /// The limits every adaptation keeps (empty unless [`FittedPrimitive::with_limits`]).
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The adaptation at `theta` keeping the limits, with how they were met (and the exact
    /// `Theta` derivatives if `with_derivatives`). One that still breaks them on the dense
    /// grid by more than [`LIMIT_TOLERANCE`] of the reference's extent is an error: tuners
    /// treat it as infeasible.
    pub fn adapt_limited(&self, theta: Theta, with_derivatives: bool) -> Result<Limited> {
        let limited = match &self.model {
            Model::Dmp { dmp, start, goal } => {
                dmp.adapt_limited(theta, start, goal, &self.limits, with_derivatives)?
            }
            Model::Kmp(kmp) => kmp.predict_limited(theta, &self.limits, with_derivatives)?,
            Model::PoseDmp { .. } => {
                let (trajectory, derivatives) = if with_derivatives {
                    let (t, d) = self.adapt_with_derivatives(theta)?;
                    (t, Some(d))
                } else {
                    (self.adapt(theta)?, None)
                };
                return Ok(Limited {
                    trajectory,
                    derivatives,
                    enforcement: Default::default(),
                });
            }
        };
        let tolerance = LIMIT_TOLERANCE * self.reference.extent();
        let dense = limited.enforcement.dense;
        let speed = tolerance / self.reference.duration().max(f64::MIN_POSITIVE);
        if !dense.within(tolerance, speed) {
            return Err(TuneError::Invalid(format!(
                "at k_h = {}, lambda = {} the adaptation breaks its limits on the dense grid by                  {:.3e} (position) and {:.3e} (velocity): infeasible",
                theta.k_h, theta.lambda, dense.position, dense.velocity
            )));
        }
        Ok(limited)
    }

    /// The adapted trajectory at `theta` (keeping the limits, if any).
    pub fn adapt(&self, theta: Theta) -> Result<Trajectory> {
        if !self.limits.is_empty() {
            return Ok(self.adapt_limited(theta, false)?.trajectory);
        }
        self.adapt_unlimited(theta)
    }

    /// The adaptation at `theta` without its limits.
    pub fn adapt_unlimited(&self, theta: Theta) -> Result<Trajectory> {
        Ok(match &self.model {
            Model::Dmp { dmp, start, goal } => dmp.adapt(theta, start, goal)?,
            Model::Kmp(kmp) => kmp.predict(theta)?,
            Model::PoseDmp { dmp, start, goal } => {
                let coordinates = self.pose.as_ref().expect("a pose DMP has pose coordinates");
                dmp.adapt_coordinates(theta, start, goal, coordinates)?
            }
        })
    }

    /// The adapted trajectory and its exact `Theta` derivatives.
    pub fn adapt_with_derivatives(&self, theta: Theta) -> Result<(Trajectory, ThetaDerivatives)> {
        if !self.limits.is_empty() && self.pose.is_none() {
            let limited = self.adapt_limited(theta, true)?;
            let derivatives = limited.derivatives.ok_or_else(|| {
                TuneError::Invalid("the limited adaptation came without derivatives".into())
            })?;
            return Ok((limited.trajectory, derivatives));
        }
        Ok(match &self.model {
            Model::Dmp { dmp, start, goal } => dmp.adapt_with_derivatives(theta, start, goal)?,
            Model::Kmp(kmp) => kmp.predict_with_derivatives(theta)?,
            Model::PoseDmp { dmp, start, goal } => {
                let coordinates = self.pose.as_ref().expect("a pose DMP has pose coordinates");
                dmp.adapt_coordinates_with_derivatives(theta, start, goal, coordinates)?
            }
        })
    }

    /// What every metric compares an adaptation with: the DMP's demonstration (uniformly
    /// resampled if it was not), KMP's GMR mean.
    pub fn reference(&self) -> &Trajectory {
        &self.reference
    }

    /// The reference's covariances (KMP), which MLE weighs errors by.
    pub fn covariances(&self) -> Option<&[DMatrix<f64>]> {
        self.covariances.as_deref()
    }

    /// The desired points the primitive is asked to meet.
    pub fn constraints(&self) -> &Constraints {
        &self.constraints
    }

    /// What the primitive noticed while fitting (KMP: desired points replacing reference points).
    pub fn warnings(&self) -> &[String] {
        match &self.model {
            Model::Dmp { .. } | Model::PoseDmp { .. } => &[],
            Model::Kmp(kmp) => kmp.warnings(),
        }
    }

    /// The fitted DMP, when this is one.
    pub fn dmp_model(&self) -> Option<&GpDmp> {
        match &self.model {
            Model::Dmp { dmp, .. } => Some(dmp),
            Model::Kmp(_) => None,
            Model::PoseDmp { dmp, .. } => Some(dmp.position()),
        }
    }

    /// Every metric's cost of `adapted` against the reference, the learned one under `encoder`.
    pub fn costs(&self, adapted: &Trajectory, encoder: Option<&siamese::Encoder>) -> Result<Costs> {
        Costs::of(
            adapted,
            &self.reference,
            self.covariances(),
            encoder,
            self.pose.as_ref(),
        )
    }
}
