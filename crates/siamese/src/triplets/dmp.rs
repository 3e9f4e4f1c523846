//! GP-DMP labels: a triplet's demonstration as a family of adaptations indexed by `Theta`,
//! labelled by how well the primitive reproduces its own demonstration.

use lfd_core::Trajectory;
use nalgebra::{DMatrix, DVector};
use rand_chacha::ChaCha8Rng;

use super::setting::Setting;
use crate::shape;

/// The unrotated demonstration a triplet's anchor was made from, and its rotation.
pub(crate) struct DmpInput<'a> {
    pub(crate) demo: &'a Trajectory,
    pub(crate) centre: &'a DVector<f64>,
    pub(crate) angle: f64,
    pub(crate) scaling: lfd_core::ForcingScaling,
}

/// A point of a triplet rotated by `angle` about `centre`, back in the demo's own frame.
pub(crate) fn unrotate(p: &DVector<f64>, centre: &DVector<f64>, angle: f64) -> DVector<f64> {
    let m = DMatrix::from_column_slice(p.len(), 1, p.as_slice());
    shape::rotate(&m, centre, -angle).column(0).into_owned()
}

impl DmpInput<'_> {
    /// A point of the rotated triplet back in the demo's own frame.
    pub(crate) fn unrotate(&self, p: &DVector<f64>) -> DVector<f64> {
        unrotate(p, self.centre, self.angle)
    }
}

/// RMS distance, as a fraction of the demo's RMS radius, by which a GP-DMP at some `Theta` may
/// miss its own demonstration (reproduced with the demo's own start and goal) and still count
/// as carrying the demo's shape; a `dmp_shape_lost` negative misses by more.
pub(crate) const SHAPE_LOST: f64 = 0.15;

/// A graded DMP pair needs the negative's reproduction error at least this many times the
/// positive's, and at least [`GRADED_DMP_GAP`] above it.
pub(crate) const GRADED_DMP_RATIO: f64 = 2.0;
/// See [`GRADED_DMP_RATIO`] (a fraction of the demo's RMS radius).
pub(crate) const GRADED_DMP_GAP: f64 = 0.02;

/// The GP-DMP of a triplet's demonstration, as a family of adaptations indexed by `Theta`.
///
/// Its labels come from how well the primitive at a `Theta` reproduces *its own demonstration*
/// (with the demo's own start and goal: a property of the fitted primitive, the "DMP
/// reproduction" of the crate README), never from comparing an adapted sample with the demo.
pub(crate) struct DmpFamily<'a> {
    pub(crate) input: &'a DmpInput<'a>,
    pub(crate) dmp: lfd_core::GpDmp,
    pub(crate) radius: f64,
}

impl<'a> DmpFamily<'a> {
    pub(crate) fn new(input: &'a DmpInput<'a>) -> Option<Self> {
        let dmp = lfd_core::GpDmp::fit_scaled(input.demo, input.scaling).ok()?;
        let radius = input.demo.rms_radius();
        (radius > 0.0).then_some(DmpFamily { input, dmp, radius })
    }

    /// A `Theta` drawn log-uniformly over the primitive's bounds.
    pub(crate) fn draw(&self, rng: &mut ChaCha8Rng) -> lfd_core::Theta {
        self.dmp.bounds().sample_log_uniform(rng)
    }

    /// RMS distance between the demo and its own reproduction at `theta`, over the RMS radius.
    pub(crate) fn reproduction_error(&self, theta: lfd_core::Theta) -> Option<f64> {
        let demo = self.input.demo.positions();
        let n = demo.ncols();
        let (start, goal) = (demo.column(0).into_owned(), demo.column(n - 1).into_owned());
        let reproduced = self.dmp.adapt(theta, &start, &goal).ok()?;
        let q = reproduced.positions();
        if q.shape() != demo.shape() {
            return None;
        }
        let e = ((q - demo).norm_squared() / n as f64).sqrt() / self.radius;
        e.is_finite().then_some(e)
    }

    /// The primitive at `theta` adapted to the setting's endpoints (and warped through its via).
    pub(crate) fn adapted(&self, theta: lfd_core::Theta, s: &Setting) -> Option<DMatrix<f64>> {
        let input = self.input;
        let adapted = self
            .dmp
            .adapt(theta, &input.unrotate(&s.s1), &input.unrotate(&s.e1))
            .ok()?;
        let path = shape::rotate(adapted.positions(), input.centre, input.angle);
        Some(s.through_via(&path, 0.15))
    }

    /// The DMP's own failure: an adaptation at a `Theta` whose reproduction of the demo misses
    /// by more than [`SHAPE_LOST`] (averaged away by a large `lambda`, smoothed away by a small
    /// `k_h`). `None` if no draw qualifies.
    pub(crate) fn shape_lost(&self, s: &Setting, rng: &mut ChaCha8Rng) -> Option<DMatrix<f64>> {
        for _ in 0..6 {
            let theta = self.draw(rng);
            if self.reproduction_error(theta)? > SHAPE_LOST {
                return self.adapted(theta, s);
            }
        }
        None
    }

    /// Two adaptations to the same setting at two `Theta`s, the one that reproduces the demo
    /// better first; only where the other misses clearly more (ratio and gap above).
    pub(crate) fn graded_pair(
        &self,
        s: &Setting,
        rng: &mut ChaCha8Rng,
    ) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
        for _ in 0..6 {
            let (a, b) = (self.draw(rng), self.draw(rng));
            let (ea, eb) = (self.reproduction_error(a)?, self.reproduction_error(b)?);
            let ((better, e_better), (worse, e_worse)) = if ea <= eb {
                ((a, ea), (b, eb))
            } else {
                ((b, eb), (a, ea))
            };
            if e_worse >= GRADED_DMP_RATIO * e_better && e_worse - e_better >= GRADED_DMP_GAP {
                return Some((self.adapted(better, s)?, self.adapted(worse, s)?));
            }
        }
        None
    }
}
