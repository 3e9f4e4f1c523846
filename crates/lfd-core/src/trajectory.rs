//! [`Trajectory`]: sample times with positions and velocities in any dimension `O >= 1`.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{LfdError, Result, ensure_finite};

/// A trajectory of `N` points in `O` dimensions: times, positions and velocities.
///
/// Positions and velocities are `O x N` matrices, one column a point, so that
/// `mu_n = [xi_n ; xi_dot_n]` is `point(n)`. Times strictly increase.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    times: Vec<f64>,
    positions: DMatrix<f64>,
    velocities: DMatrix<f64>,
}

/// The minimum-jerk blend `10 s³ - 15 s⁴ + 6 s⁵` from 0 to 1, `s` clamped to `[0, 1]`.
pub fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

impl Trajectory {
    /// Builds a trajectory from times, positions and velocities (`O x N` each), checking shapes,
    /// finiteness and strictly increasing times.
    pub fn new(times: Vec<f64>, positions: DMatrix<f64>, velocities: DMatrix<f64>) -> Result<Self> {
        let n = times.len();
        if n == 0 {
            return Err(LfdError::Invalid(
                "a trajectory needs at least one point".into(),
            ));
        }
        if positions.nrows() == 0 {
            return Err(LfdError::Invalid(
                "a trajectory needs dimension O >= 1".into(),
            ));
        }
        if positions.ncols() != n {
            return Err(LfdError::dimension(
                "positions (columns = points)",
                n,
                positions.ncols(),
            ));
        }
        if velocities.shape() != positions.shape() {
            return Err(LfdError::dimension(
                "velocities (rows = dimensions)",
                positions.nrows(),
                velocities.nrows(),
            )
            .or_columns(velocities.ncols(), n));
        }
        check_times(&times)?;
        ensure_finite("positions", positions.iter())?;
        ensure_finite("velocities", velocities.iter())?;
        Ok(Trajectory {
            times,
            positions,
            velocities,
        })
    }

    /// Builds a trajectory from positions alone; velocities come from central differences
    /// (one-sided at the two ends). Needs at least two points.
    pub fn from_positions(times: Vec<f64>, positions: DMatrix<f64>) -> Result<Self> {
        Trajectory::with_velocities_from(times, positions, central_differences)
    }

    /// Builds a trajectory from recorded positions (a file without velocities); velocities are
    /// [`recorded_velocities`], which stay calm where samples are noisy or unevenly spaced.
    /// Needs at least two points.
    pub fn from_recorded_positions(times: Vec<f64>, positions: DMatrix<f64>) -> Result<Self> {
        Trajectory::with_velocities_from(times, positions, recorded_velocities)
    }

    fn with_velocities_from(
        times: Vec<f64>,
        positions: DMatrix<f64>,
        velocities: fn(&[f64], &DMatrix<f64>) -> DMatrix<f64>,
    ) -> Result<Self> {
        if times.len() < 2 {
            return Err(LfdError::Invalid(
                "velocities from positions need at least 2 points".into(),
            ));
        }
        if positions.ncols() != times.len() {
            return Err(LfdError::dimension(
                "positions (columns = points)",
                times.len(),
                positions.ncols(),
            ));
        }
        check_times(&times)?;
        let velocities = velocities(&times, &positions);
        Trajectory::new(times, positions, velocities)
    }

    /// `n` equally spaced times from `t0` to `t1` inclusive.
    pub fn uniform_times(t0: f64, t1: f64, n: usize) -> Vec<f64> {
        if n == 1 {
            return vec![t0];
        }
        (0..n)
            .map(|i| t0 + (t1 - t0) * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// A straight minimum-jerk line from `from` to `to` (one value per coordinate) in
    /// `duration` seconds, sampled at `n` equally spaced times from 0.
    pub fn min_jerk_line(from: &[f64], to: &[f64], duration: f64, n: usize) -> Result<Self> {
        if from.len() != to.len() {
            return Err(LfdError::dimension("end of a line", from.len(), to.len()));
        }
        let times = Trajectory::uniform_times(0.0, duration, n);
        let positions = DMatrix::from_fn(from.len(), n, |r, c| {
            from[r] + (to[r] - from[r]) * min_jerk(times[c] / duration)
        });
        Trajectory::from_positions(times, positions)
    }

    /// Number of points `N`.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Always false: a trajectory has at least one point.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Dimension `O` of a position.
    pub fn dim(&self) -> usize {
        self.positions.nrows()
    }

    /// Sample times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Positions, `O x N`.
    pub fn positions(&self) -> &DMatrix<f64> {
        &self.positions
    }

    /// Velocities, `O x N`.
    pub fn velocities(&self) -> &DMatrix<f64> {
        &self.velocities
    }

    /// First time.
    pub fn start_time(&self) -> f64 {
        self.times[0]
    }

    /// Last time.
    pub fn end_time(&self) -> f64 {
        self.times[self.len() - 1]
    }

    /// `end_time - start_time`.
    pub fn duration(&self) -> f64 {
        self.end_time() - self.start_time()
    }

    /// Position of point `n`.
    pub fn position(&self, n: usize) -> DVector<f64> {
        self.positions.column(n).into_owned()
    }

    /// Velocity of point `n`.
    pub fn velocity(&self, n: usize) -> DVector<f64> {
        self.velocities.column(n).into_owned()
    }

    /// First position.
    pub fn start(&self) -> DVector<f64> {
        self.position(0)
    }

    /// Last position.
    pub fn end(&self) -> DVector<f64> {
        self.position(self.len() - 1)
    }

    /// `mu_n = [xi_n ; xi_dot_n]`, 2·O numbers.
    pub fn point(&self, n: usize) -> DVector<f64> {
        let o = self.dim();
        DVector::from_fn(2 * o, |i, _| {
            if i < o {
                self.positions[(i, n)]
            } else {
                self.velocities[(i - o, n)]
            }
        })
    }

    /// All points stacked as a `2·O x N` matrix (positions on top of velocities).
    pub fn stacked(&self) -> DMatrix<f64> {
        let (o, n) = self.positions.shape();
        DMatrix::from_fn(2 * o, n, |i, j| {
            if i < o {
                self.positions[(i, j)]
            } else {
                self.velocities[(i - o, j)]
            }
        })
    }

    /// Position and velocity at time `t` by linear interpolation (clamped at the ends).
    pub fn sample(&self, t: f64) -> (DVector<f64>, DVector<f64>) {
        let (i, w) = self.bracket(t);
        let j = (i + 1).min(self.len() - 1);
        let lerp = |m: &DMatrix<f64>| m.column(i) * (1.0 - w) + m.column(j) * w;
        (lerp(&self.positions), lerp(&self.velocities))
    }

    /// Index `i` and weight `w` such that `t` lies at `(1 - w) t_i + w t_{i+1}` (`w = 0` at
    /// and beyond the ends).
    pub fn bracket(&self, t: f64) -> (usize, f64) {
        let n = self.len();
        if n == 1 || t <= self.times[0] {
            return (0, 0.0);
        }
        if t >= self.times[n - 1] {
            return (n - 1, 0.0);
        }
        let i = self.times.partition_point(|&ti| ti <= t) - 1;
        let w = (t - self.times[i]) / (self.times[i + 1] - self.times[i]);
        (i, w)
    }

    /// The same path at `n` equally spaced times over the same interval, positions and
    /// velocities linearly interpolated.
    pub fn resample(&self, n: usize) -> Result<Trajectory> {
        if n < 2 {
            return Err(LfdError::Invalid(format!(
                "resampling needs at least 2 points, got {n}"
            )));
        }
        if self.len() < 2 {
            return Err(LfdError::Invalid(
                "cannot resample a single-point trajectory".into(),
            ));
        }
        let times = Trajectory::uniform_times(self.start_time(), self.end_time(), n);
        let o = self.dim();
        let mut positions = DMatrix::zeros(o, n);
        let mut velocities = DMatrix::zeros(o, n);
        for (k, &t) in times.iter().enumerate() {
            let (p, v) = self.sample(t);
            positions.set_column(k, &p);
            velocities.set_column(k, &v);
        }
        Trajectory::new(times, positions, velocities)
    }

    /// A copy whose times are shifted and scaled so that they run from `t0` to `t1`; velocities
    /// are rescaled accordingly.
    pub fn retimed(&self, t0: f64, t1: f64) -> Result<Trajectory> {
        let d = self.duration();
        if t1.is_nan() || t0.is_nan() || t1 <= t0 || d <= 0.0 {
            return Err(LfdError::Invalid(format!(
                "cannot retime to [{t0}, {t1}] a trajectory of duration {d}"
            )));
        }
        let scale = (t1 - t0) / d;
        let t_start = self.start_time();
        let times = self
            .times
            .iter()
            .map(|t| t0 + (t - t_start) * scale)
            .collect();
        Trajectory::new(times, self.positions.clone(), &self.velocities / scale)
    }

    /// Replaces velocities by central differences of the positions.
    pub fn with_differenced_velocities(&self) -> Result<Trajectory> {
        Trajectory::from_positions(self.times.clone(), self.positions.clone())
    }

    /// RMS distance of the positions from their mean (the trajectory's scale).
    pub fn rms_radius(&self) -> f64 {
        let centre = self.positions.column_mean();
        (self
            .positions
            .column_iter()
            .map(|c| (c - &centre).norm_squared())
            .sum::<f64>()
            / self.len() as f64)
            .sqrt()
    }

    /// Largest extent of the positions over all dimensions (the "size" of a letter).
    pub fn extent(&self) -> f64 {
        self.positions
            .row_iter()
            .map(|r| r.max() - r.min())
            .fold(0.0, f64::max)
    }
}

/// Times must be finite and strictly increasing.
fn check_times(times: &[f64]) -> Result<()> {
    ensure_finite("times", times)?;
    if let Some(i) = times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(LfdError::Invalid(format!(
            "times must strictly increase, but t[{}] = {} and t[{}] = {}",
            i,
            times[i],
            i + 1,
            times[i + 1]
        )));
    }
    Ok(())
}

/// The samples the difference at `k` of `n` is taken between: neighbours, one-sided at the ends.
fn difference_pair(k: usize, n: usize) -> (usize, usize) {
    match k {
        0 => (0, 1),
        k if k == n - 1 => (n - 2, n - 1),
        k => (k - 1, k + 1),
    }
}

/// Central differences of `values` (`O x N`) with respect to `times`, one-sided at the ends.
pub fn central_differences(times: &[f64], values: &DMatrix<f64>) -> DMatrix<f64> {
    let n = times.len();
    let mut out = DMatrix::zeros(values.nrows(), n);
    if n < 2 {
        return out;
    }
    for k in 0..n {
        let (a, b) = difference_pair(k, n);
        let dt = times[b] - times[a];
        for d in 0..values.nrows() {
            out[(d, k)] = (values[(d, b)] - values[(d, a)]) / dt;
        }
    }
    out
}

/// Fewest samples a [`recorded_velocities`] fit uses (the nearest ones when the time window
/// holds fewer).
const RECORDED_FIT_SAMPLES: usize = 5;

/// Half-width of a [`recorded_velocities`] window, in median sample spacings.
const RECORDED_FIT_SPACINGS: f64 = 2.0;

/// Whether every gap of `times` is within `relative` of the mean gap (fewer than three times
/// count as even).
pub(crate) fn evenly_spaced(times: &[f64], relative: f64) -> bool {
    let n = times.len();
    if n < 3 {
        return true;
    }
    let dt = (times[n - 1] - times[0]) / (n - 1) as f64;
    times
        .windows(2)
        .all(|w| ((w[1] - w[0]) - dt).abs() <= relative * dt.abs())
}

/// Gaps within this fraction of the mean count as even for [`recorded_velocities`] (times
/// written to text with a few decimals stay even).
const EVEN_SAMPLING: f64 = 1e-3;

/// Velocities of recorded positions (`O x N`). Evenly sampled: central differences, the
/// convention of the public letter data. Unevenly sampled: at each sample, the slope of the
/// least-squares quadratic through the samples within two median spacings of it in time (at
/// least the five nearest), so that two samples a microsecond apart do not divide their noise
/// by that microsecond.
pub fn recorded_velocities(times: &[f64], positions: &DMatrix<f64>) -> DMatrix<f64> {
    let n = times.len();
    if n < 3 || evenly_spaced(times, EVEN_SAMPLING) {
        return central_differences(times, positions);
    }
    let mut gaps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    gaps.sort_by(f64::total_cmp);
    let spacing = gaps[gaps.len() / 2];
    let reach = RECORDED_FIT_SPACINGS * spacing;
    let fewest = RECORDED_FIT_SAMPLES.min(n);
    let mut out = DMatrix::zeros(positions.nrows(), n);
    for k in 0..n {
        let (mut lo, mut hi) = (k, k);
        while lo > 0 && times[k] - times[lo - 1] <= reach {
            lo -= 1;
        }
        while hi + 1 < n && times[hi + 1] - times[k] <= reach {
            hi += 1;
        }
        while hi - lo + 1 < fewest {
            let left = (lo > 0).then(|| times[k] - times[lo - 1]);
            let right = (hi + 1 < n).then(|| times[hi + 1] - times[k]);
            match (left, right) {
                (Some(l), Some(r)) if l <= r => lo -= 1,
                (Some(_), None) => lo -= 1,
                _ => hi += 1,
            }
        }
        // the quadratic in tau = (t - t_k) / (window span): normal equations of [1, tau, tau²]
        let scale = (times[hi] - times[lo]).max(f64::MIN_POSITIVE);
        let mut moments = [0.0; 5];
        for &t in &times[lo..=hi] {
            let tau = (t - times[k]) / scale;
            let mut p = 1.0;
            for m in &mut moments {
                *m += p;
                p *= tau;
            }
        }
        let normal = nalgebra::Matrix3::from_fn(|r, c| moments[r + c]);
        let Some(inverse) = normal.try_inverse() else {
            let (a, b) = difference_pair(k, n);
            for d in 0..positions.nrows() {
                out[(d, k)] = (positions[(d, b)] - positions[(d, a)]) / (times[b] - times[a]);
            }
            continue;
        };
        for d in 0..positions.nrows() {
            let mut rhs = nalgebra::Vector3::zeros();
            for (j, &t) in times[lo..=hi].iter().enumerate() {
                let tau = (t - times[k]) / scale;
                let x = positions[(d, lo + j)];
                rhs += nalgebra::Vector3::new(x, x * tau, x * tau * tau);
            }
            out[(d, k)] = (inverse * rhs)[1] / scale;
        }
    }
    out
}

/// The adjoint (transpose) of [`central_differences`]: maps a gradient with respect to the
/// differences back to the values they were taken of.
pub fn central_differences_adjoint(times: &[f64], grad: &DMatrix<f64>) -> DMatrix<f64> {
    let n = times.len();
    let mut out = DMatrix::zeros(grad.nrows(), n);
    if n < 2 {
        return out;
    }
    for k in 0..n {
        let (a, b) = difference_pair(k, n);
        let dt = times[b] - times[a];
        for d in 0..grad.nrows() {
            let g = grad[(d, k)] / dt;
            out[(d, b)] += g;
            out[(d, a)] -= g;
        }
    }
    out
}

trait OrColumns {
    fn or_columns(self, got: usize, expected: usize) -> Self;
}

impl OrColumns for LfdError {
    /// Reports a column mismatch instead when the rows agree.
    fn or_columns(self, got: usize, expected: usize) -> Self {
        match self {
            LfdError::Dimension {
                expected: e,
                got: g,
                ..
            } if e == g => LfdError::dimension("velocities (columns = points)", expected, got),
            other => other,
        }
    }
}

/// Derivative of a trajectory's positions and velocities (`O x N` each) along one parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryTangent {
    /// `d positions / d parameter`.
    pub positions: DMatrix<f64>,
    /// `d velocities / d parameter`.
    pub velocities: DMatrix<f64>,
}

/// `dmu*/dk_h` and `dmu*/dlambda` at every point.
#[derive(Clone, Debug, PartialEq)]
pub struct ThetaDerivatives {
    /// Along `k_h`.
    pub k_h: TrajectoryTangent,
    /// Along `lambda`.
    pub lambda: TrajectoryTangent,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize) -> Trajectory {
        let t = Trajectory::uniform_times(0.0, 1.0, n);
        let p = DMatrix::from_fn(2, n, |d, k| (d as f64 + 1.0) * t[k]);
        Trajectory::from_positions(t, p).unwrap()
    }

    #[test]
    fn central_differences_adjoint_is_the_transpose() {
        let times = vec![0.0, 0.1, 0.25, 0.3, 0.5];
        let x =
            DMatrix::from_row_slice(2, 5, &[1.0, -2.0, 0.5, 3.0, 0.2, 0.0, 1.0, 4.0, -1.0, 2.0]);
        let y =
            DMatrix::from_row_slice(2, 5, &[0.3, 0.1, -0.7, 2.0, 1.0, -1.0, 0.5, 0.2, 0.9, -0.4]);
        // <D x, y> == <x, D^T y> for any x, y.
        let lhs = central_differences(&times, &x).dot(&y);
        let rhs = x.dot(&central_differences_adjoint(&times, &y));
        assert!((lhs - rhs).abs() < 1e-12, "{lhs} vs {rhs}");
    }

    #[test]
    fn central_differences_are_exact_on_a_line() {
        let tr = line(11);
        for k in 0..11 {
            assert!((tr.velocities()[(0, k)] - 1.0).abs() < 1e-12);
            assert!((tr.velocities()[(1, k)] - 2.0).abs() < 1e-12);
        }
    }

    /// Uneven times: 0, 0.013, 0.021, … (gaps cycling through three lengths).
    fn uneven_times(n: usize) -> Vec<f64> {
        let gaps = [0.013, 0.008, 0.004];
        let mut t = vec![0.0];
        for k in 1..n {
            t.push(t[k - 1] + gaps[k % 3]);
        }
        t
    }

    #[test]
    fn recorded_velocities_are_exact_on_a_quadratic_at_uneven_times() {
        let t = uneven_times(40);
        let x = DMatrix::from_fn(1, t.len(), |_, k| 3.0 - 2.0 * t[k] + 5.0 * t[k] * t[k]);
        let v = recorded_velocities(&t, &x);
        for (k, &tk) in t.iter().enumerate() {
            assert!((v[(0, k)] - (-2.0 + 10.0 * tk)).abs() < 1e-9, "sample {k}");
        }
    }

    #[test]
    fn recorded_velocities_are_central_differences_when_evenly_sampled() {
        let t: Vec<f64> = (0..30)
            .map(|k| (k as f64 * 0.01 * 1e4).round() / 1e4)
            .collect();
        let x = DMatrix::from_fn(2, t.len(), |d, k| ((d + 1) as f64 * 7.0 * t[k]).sin());
        assert_eq!(recorded_velocities(&t, &x), central_differences(&t, &x));
    }

    #[test]
    fn two_samples_a_microsecond_apart_make_no_velocity_spike() {
        let mut t = uneven_times(60);
        // three samples within two microseconds: the middle one's central difference spans them
        t.insert(31, t[30] + 1e-6);
        t.insert(32, t[31] + 1e-6);
        // a sine with up to 1e-3 of measurement noise (a fixed pseudo-random pattern)
        let noise = |k: usize| 1e-3 * (((k * 7919) % 13) as f64 - 6.0) / 6.0;
        let x = DMatrix::from_fn(1, t.len(), |_, k| (4.0 * t[k]).sin() + noise(k));
        let truth = |tk: f64| 4.0 * (4.0 * tk).cos();
        let worst = |v: &DMatrix<f64>| {
            (0..t.len())
                .map(|k| (v[(0, k)] - truth(t[k])).abs())
                .fold(0.0, f64::max)
        };
        let fitted = worst(&recorded_velocities(&t, &x));
        let differenced = worst(&central_differences(&t, &x));
        assert!(differenced > 100.0, "central differences: {differenced}");
        assert!(fitted < 1.0, "fitted: {fitted}");
    }

    #[test]
    fn resample_keeps_endpoints() {
        let tr = line(11).resample(7).unwrap();
        assert_eq!(tr.len(), 7);
        assert!((tr.end()[1] - 2.0).abs() < 1e-12);
        assert!((tr.times()[3] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_shapes_and_values() {
        let t = vec![0.0, 1.0, 2.0];
        assert!(Trajectory::new(t.clone(), DMatrix::zeros(2, 3), DMatrix::zeros(2, 2)).is_err());
        assert!(Trajectory::new(t.clone(), DMatrix::zeros(2, 3), DMatrix::zeros(3, 3)).is_err());
        let mut p = DMatrix::zeros(1, 3);
        p[(0, 1)] = f64::NAN;
        assert!(matches!(
            Trajectory::from_positions(t, p),
            Err(LfdError::NonFinite { .. })
        ));
        assert!(
            Trajectory::new(vec![0.0, 0.0], DMatrix::zeros(1, 2), DMatrix::zeros(1, 2)).is_err()
        );
    }
}
