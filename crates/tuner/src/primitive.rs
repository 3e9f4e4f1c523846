//! [`FittedPrimitive`]: a movement primitive fitted to demonstrations and given one setting's
//! desired points, with the reference its metrics compare with — what every command, physics
//! run and experiment adapts, tunes and scores.

use lfd_core::gmr::Reference;
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::{Constraints, ForcingScaling, GpDmp, Theta, ThetaDerivatives, Trajectory, Waypoint};
use nalgebra::{DMatrix, DVector};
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
}

/// A DMP or KMP fitted to demonstrations with one setting's desired points, as a function of
/// `Theta`, beside the reference its metrics compare with (the DMP's demonstration, KMP's GMR
/// mean with its covariances).
pub struct FittedPrimitive {
    model: Model,
    reference: Trajectory,
    covariances: Option<Vec<DMatrix<f64>>>,
    constraints: Constraints,
}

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
        })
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
        })
    }

    /// Which primitive.
    pub fn kind(&self) -> PrimitiveKind {
        match self.model {
            Model::Dmp { .. } => PrimitiveKind::Dmp,
            Model::Kmp(_) => PrimitiveKind::Kmp,
        }
    }

    /// The classic metric this primitive's adaptations are compared with.
    pub fn baseline(&self) -> MetricKind {
        self.kind().baseline()
    }

    /// The adapted trajectory at `theta`.
    pub fn adapt(&self, theta: Theta) -> Result<Trajectory> {
        Ok(match &self.model {
            Model::Dmp { dmp, start, goal } => dmp.adapt(theta, start, goal)?,
            Model::Kmp(kmp) => kmp.predict(theta)?,
        })
    }

    /// The adapted trajectory and its exact `Theta` derivatives.
    pub fn adapt_with_derivatives(&self, theta: Theta) -> Result<(Trajectory, ThetaDerivatives)> {
        Ok(match &self.model {
            Model::Dmp { dmp, start, goal } => dmp.adapt_with_derivatives(theta, start, goal)?,
            Model::Kmp(kmp) => kmp.predict_with_derivatives(theta)?,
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
            Model::Dmp { .. } => &[],
            Model::Kmp(kmp) => kmp.warnings(),
        }
    }

    /// The fitted DMP, when this is one.
    pub fn dmp_model(&self) -> Option<&GpDmp> {
        match &self.model {
            Model::Dmp { dmp, .. } => Some(dmp),
            Model::Kmp(_) => None,
        }
    }

    /// Every metric's cost of `adapted` against the reference, the learned one under `encoder`.
    pub fn costs(&self, adapted: &Trajectory, encoder: Option<&siamese::Encoder>) -> Result<Costs> {
        Costs::of(adapted, &self.reference, self.covariances(), encoder)
    }
}
