//! [`Constraints`]: the new start, via-points and end an adaptation must meet.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{LfdError, Result, ensure_finite};
use crate::trajectory::Trajectory;

/// Variance of a pinned quantity in a desired point (KMP), relative to the reference's own
/// variance of that quantity there: the point is met almost exactly, in any units.
pub const PINNED_VARIANCE: f64 = 1e-6;
/// Relative variance of a free quantity in a desired point (KMP): e.g. a velocity left to the
/// reference.
pub const FREE_VARIANCE: f64 = 1e3;

/// A desired point: a position, optionally a velocity, and optionally a full `2·O x 2·O`
/// covariance over `[position; velocity]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Waypoint {
    /// Desired position.
    pub position: DVector<f64>,
    /// Desired velocity; `None` leaves it free.
    pub velocity: Option<DVector<f64>>,
    /// Covariance of `[position; velocity]`; `None` means [`Waypoint::default_covariance`].
    pub covariance: Option<DMatrix<f64>>,
}

/// A desired point at a time `t` inside the demonstration's time range.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViaPoint {
    /// Time in seconds of the demonstration's clock.
    pub t: f64,
    /// What must hold at `t`.
    pub point: Waypoint,
}

/// New start, via-points and new end. `None` keeps the demonstration's own.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Constraints {
    /// New start (at the first time).
    pub start: Option<Waypoint>,
    /// Via-points, any order.
    pub via: Vec<ViaPoint>,
    /// New end (at the last time).
    pub end: Option<Waypoint>,
}

/// How far an adapted trajectory is from each desired position (Euclidean).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ConstraintErrors {
    /// Distance of the first point from the desired start, if one was given.
    pub start: Option<f64>,
    /// Distance of the last point from the desired end, if one was given.
    pub end: Option<f64>,
    /// Distance at each via-point's time, in the order of [`Constraints::via`].
    pub via: Vec<f64>,
}

/// Largest coordinate a desired point may have: a squared distance of 1e18 is far below any
/// overflow, and no demonstration in metres, millimetres or pixels comes near it.
pub const MAX_COORDINATE: f64 = 1e9;

impl Waypoint {
    /// A position-only desired point.
    pub fn position(position: DVector<f64>) -> Self {
        Waypoint {
            position,
            velocity: None,
            covariance: None,
        }
    }

    /// A desired point with both position and velocity pinned.
    pub fn with_velocity(position: DVector<f64>, velocity: DVector<f64>) -> Self {
        Waypoint {
            position,
            velocity: Some(velocity),
            covariance: None,
        }
    }

    /// Dimension `O`.
    pub fn dim(&self) -> usize {
        self.position.len()
    }

    /// Diagonal, relative to `reference_variances` (the reference's `2·O` variances of
    /// `[position; velocity]` at the point's time): position pinned at [`PINNED_VARIANCE`]
    /// times the reference's, velocity pinned too when given, else free ([`FREE_VARIANCE`]).
    /// Relative variances keep the pin equally tight in metres and in centimetres.
    pub fn default_covariance(&self, reference_variances: &DVector<f64>) -> DMatrix<f64> {
        let o = self.dim();
        let v = if self.velocity.is_some() {
            PINNED_VARIANCE
        } else {
            FREE_VARIANCE
        };
        DMatrix::from_fn(2 * o, 2 * o, |i, j| match (i == j, i < o) {
            (true, true) => PINNED_VARIANCE * reference_variances[i],
            (true, false) => v * reference_variances[i],
            _ => 0.0,
        })
    }

    /// The covariance to use: the given one or the default relative to `reference_variances`.
    pub fn covariance_or_default(&self, reference_variances: &DVector<f64>) -> DMatrix<f64> {
        self.covariance
            .clone()
            .unwrap_or_else(|| self.default_covariance(reference_variances))
    }

    /// `[position; velocity]`, with the given `fallback` velocity where none is desired.
    pub fn mean(&self, fallback_velocity: &DVector<f64>) -> DVector<f64> {
        let o = self.dim();
        let v = self.velocity.as_ref().unwrap_or(fallback_velocity);
        DVector::from_fn(
            2 * o,
            |i, _| {
                if i < o { self.position[i] } else { v[i - o] }
            },
        )
    }

    fn validate(&self, what: &str, o: usize) -> Result<()> {
        if self.dim() != o {
            return Err(LfdError::dimension(
                format!("{what} position"),
                o,
                self.dim(),
            ));
        }
        ensure_finite(&format!("{what} position"), self.position.iter())?;
        if let Some(x) = self.position.iter().find(|x| x.abs() > MAX_COORDINATE) {
            return Err(LfdError::Invalid(format!(
                "{what} position has the coordinate {x:e}, beyond +-{MAX_COORDINATE:e}: squared \
                 distances that large overflow every cost; give the points in the \
                 demonstration's units"
            )));
        }
        if let Some(v) = &self.velocity {
            if v.len() != o {
                return Err(LfdError::dimension(format!("{what} velocity"), o, v.len()));
            }
            ensure_finite(&format!("{what} velocity"), v.iter())?;
        }
        if let Some(c) = &self.covariance {
            if c.shape() != (2 * o, 2 * o) {
                return Err(LfdError::dimension(
                    format!("{what} covariance (2·O x 2·O)"),
                    2 * o,
                    c.nrows(),
                ));
            }
            ensure_finite(&format!("{what} covariance"), c.iter())?;
        }
        Ok(())
    }
}

impl Constraints {
    /// Only a new start and a new end (the DMP setting).
    pub fn start_end(start: DVector<f64>, end: DVector<f64>) -> Self {
        Constraints {
            start: Some(Waypoint::position(start)),
            via: Vec::new(),
            end: Some(Waypoint::position(end)),
        }
    }

    /// Checks dimensions, finiteness and that via times lie in `[t0, t1]`.
    pub fn validate(&self, o: usize, t0: f64, t1: f64) -> Result<()> {
        if let Some(s) = &self.start {
            s.validate("start", o)?;
        }
        if let Some(e) = &self.end {
            e.validate("end", o)?;
        }
        for (i, v) in self.via.iter().enumerate() {
            let what = format!("via-point {i}");
            v.point.validate(&what, o)?;
            let tol = 1e-9 * (t1 - t0).abs().max(1.0);
            if !v.t.is_finite() || v.t < t0 - tol || v.t > t1 + tol {
                return Err(LfdError::Invalid(format!(
                    "{what} at t = {} s lies outside the demonstration's time range [{t0}, {t1}] s",
                    v.t
                )));
            }
        }
        Ok(())
    }

    /// Euclidean position errors of `adapted` at every desired point.
    pub fn errors(&self, adapted: &Trajectory) -> ConstraintErrors {
        ConstraintErrors {
            start: self
                .start
                .as_ref()
                .map(|s| (adapted.start() - &s.position).norm()),
            end: self
                .end
                .as_ref()
                .map(|e| (adapted.end() - &e.position).norm()),
            via: self
                .via
                .iter()
                .map(|v| (adapted.sample(v.t).0 - &v.point.position).norm())
                .collect(),
        }
    }
}

impl Constraints {
    /// `sum_i ||p(t_i) - x_i||^2` over the desired positions and its gradient with respect to
    /// `adapted`'s positions (`O x N`): the smooth constraint term of a composite tuning cost.
    pub fn squared_error_and_gradient(&self, adapted: &Trajectory) -> (f64, DMatrix<f64>) {
        let n = adapted.len();
        let mut grad = DMatrix::zeros(adapted.dim(), n);
        let mut total = 0.0;
        let points = self
            .start
            .iter()
            .map(|s| (adapted.start_time(), s))
            .chain(self.via.iter().map(|v| (v.t, &v.point)))
            .chain(self.end.iter().map(|e| (adapted.end_time(), e)));
        for (t, point) in points {
            let (i, w) = adapted.bracket(t);
            let j = (i + 1).min(n - 1);
            let e = adapted.sample(t).0 - &point.position;
            total += e.norm_squared();
            for d in 0..e.len() {
                grad[(d, i)] += 2.0 * e[d] * (1.0 - w);
                grad[(d, j)] += 2.0 * e[d] * w;
            }
        }
        (total, grad)
    }
}

impl ConstraintErrors {
    /// The largest of all errors (0 when there are no constraints).
    pub fn max(&self) -> f64 {
        self.start
            .into_iter()
            .chain(self.end)
            .chain(self.via.iter().copied())
            .fold(0.0, f64::max)
    }
}
