//! KMP labels: the `Theta`s at which KMP loses its own GMR reference, and `kmp_shape_lost`
//! negatives solved in parallel after the seeded draws.

use lfd_core::Trajectory;
use nalgebra::{DMatrix, DVector};
use rand_chacha::ChaCha8Rng;

use super::dmp::{SHAPE_LOST, unrotate};
use super::setting::Setting;
use crate::error::Result;
use crate::frame::DemoFrame;
use crate::shape;

/// Where KMP collapses toward its zero prior mean between the desired points: a `k_h` too
/// small to carry the reference's correlations, a `lambda` that lets the prior outweigh it.
pub(crate) const KMP_COLLAPSE: lfd_core::ThetaBounds = lfd_core::ThetaBounds {
    k_h: (0.5, 10.0),
    lambda: (100.0, 1e3),
};

/// `Theta`s drawn log-uniformly per GMR run, to find where KMP loses its own reference.
pub(crate) const KMP_THETA_DRAWS: usize = 8;

/// One GMR reference of [`GMR_DEMOS`] consecutive demos of a letter.
pub(crate) struct GmrRun {
    /// The reference at [`lfd_core::gmr::DEFAULT_REFERENCE_POINTS`], as the KMP cases use.
    pub(crate) reference: lfd_core::gmr::Reference,
    /// Of [`KMP_THETA_DRAWS`] seeded draws, the `Theta`s at which KMP's reproduction of this
    /// reference misses by more than [`SHAPE_LOST`] (only when the recipe has KMP negatives).
    pub(crate) lost: Vec<lfd_core::Theta>,
}

/// RMS distance between `reference`'s mean and KMP's reproduction of it at `theta` (pinned at
/// the reference's own start and end), over the mean's RMS radius.
///
/// As with [`DmpFamily`], this is a property of the primitive at a `Theta` (a large `lambda`
/// pulls the reference toward KMP's zero prior mean, a small `k_h` smooths it away), never a
/// comparison of an adapted sample with the demo.
pub(crate) fn kmp_reproduction_error(
    reference: &lfd_core::gmr::Reference,
    theta: lfd_core::Theta,
) -> Option<f64> {
    let mean = &reference.mean;
    let own_points = lfd_core::Constraints::start_end(mean.start(), mean.end());
    let own = lfd_core::kmp::Kmp::new(reference, &own_points, Default::default()).ok()?;
    let reproduced = own.predict(theta).ok()?;
    let (q, m) = (reproduced.positions(), mean.positions());
    if q.shape() != m.shape() {
        return None;
    }
    let e = ((q - m).norm_squared() / m.ncols() as f64).sqrt() / mean.rms_radius();
    e.is_finite().then_some(e)
}

/// The `Theta`s, of [`KMP_THETA_DRAWS`] log-uniform draws, at which KMP loses `reference`.
pub(crate) fn kmp_lost_thetas(
    reference: &lfd_core::gmr::Reference,
    rng: &mut ChaCha8Rng,
) -> Vec<lfd_core::Theta> {
    (0..KMP_THETA_DRAWS)
        .map(|_| lfd_core::ThetaBounds::DEFAULT.sample_log_uniform(rng))
        .filter(|&t| kmp_reproduction_error(reference, t).is_some_and(|e| e > SHAPE_LOST))
        .collect()
}

/// A triplet's negative as drawn: a path, or KMP on a GMR run at a `Theta`, solved later as a
/// [`KmpNegative`].
pub(crate) enum Negative<'a> {
    Path(DMatrix<f64>),
    Kmp(&'a GmrRun, lfd_core::Theta),
}

/// A `kmp_shape_lost` negative still to be computed: KMP solves are the slow part of a split,
/// so they run in parallel after the (sequential, seeded) draws.
pub(crate) struct KmpNegative<'a> {
    /// Index of its triplet.
    pub(crate) index: usize,
    pub(crate) reference: &'a lfd_core::gmr::Reference,
    pub(crate) theta: lfd_core::Theta,
    /// The setting's desired points in the reference's (unrotated) frame.
    pub(crate) points: lfd_core::Constraints,
    pub(crate) centre: DVector<f64>,
    pub(crate) angle: f64,
    /// The triplet's times and frame, to encode the result like the other members.
    pub(crate) times: Vec<f64>,
    pub(crate) frame: DemoFrame,
}

impl<'a> KmpNegative<'a> {
    pub(crate) fn new(
        index: usize,
        run: &'a GmrRun,
        theta: lfd_core::Theta,
        s: &Setting,
        (centre, angle): (&DVector<f64>, f64),
        times: &[f64],
        frame: &DemoFrame,
    ) -> Self {
        let mean = &run.reference.mean;
        let via = s.via.iter().map(|(u, p)| lfd_core::ViaPoint {
            t: mean.start_time() + u * mean.duration(),
            point: lfd_core::Waypoint::position(unrotate(p, centre, angle)),
        });
        let points = lfd_core::Constraints {
            start: Some(lfd_core::Waypoint::position(unrotate(&s.s1, centre, angle))),
            via: via.collect(),
            end: Some(lfd_core::Waypoint::position(unrotate(&s.e1, centre, angle))),
        };
        KmpNegative {
            index,
            reference: &run.reference,
            theta,
            points,
            centre: centre.clone(),
            angle,
            times: times.to_vec(),
            frame: frame.clone(),
        }
    }

    /// KMP at `theta` through the desired points, rotated like the triplet, at the triplet's
    /// times.
    pub(crate) fn path(&self) -> Result<DMatrix<f64>> {
        let kmp = lfd_core::kmp::Kmp::new(self.reference, &self.points, Default::default())?;
        let adapted = kmp.predict(self.theta)?.resample(self.times.len())?;
        Ok(shape::rotate(adapted.positions(), &self.centre, self.angle))
    }

    pub(crate) fn encode(&self, n_points: usize) -> Result<Vec<f32>> {
        let t = Trajectory::from_positions(self.times.clone(), self.path()?)?;
        self.frame.encode(&t, n_points)
    }
}
