//! Bayesian optimization on a 2-D box: a Matérn 5/2 Gaussian-process surrogate with a constant
//! (generalised-least-squares) mean and expected improvement.
//!
//! Written for the tuner's case — two log-space parameters, about 100 evaluations, each
//! costing milliseconds — where a general EGO library spends more time refitting than the
//! objective takes. Every random choice (initial Latin hypercube, candidate points) is drawn
//! from one seeded stream, so a seed repeats a run exactly.
//!
//! - Inputs are scaled to the unit square; costs are standardised. A failed evaluation (NaN) is
//!   modelled at the worst finite cost seen, so the surrogate steers away from it without a
//!   huge penalty distorting the fit.
//! - Length scales (one per axis) maximise the concentrated log marginal likelihood: a coarse
//!   grid every [`GRID_REFIT_EVERY`] iterations, a compass search from the previous optimum in
//!   between.
//! - Expected improvement is maximised over seeded uniform candidates plus candidates around
//!   the incumbent, the best few refined by a compass search on EI.
//! - A batch of points (default 2) is proposed at once — each further point after the previous
//!   ones were added at the surrogate's mean — and evaluated in parallel. The proposals depend
//!   on the seed alone, so results do not change with the thread count.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

/// Relative nugget added to the correlation matrix's diagonal (a deterministic objective
/// still needs one for conditioning). Raised tenfold while a factorisation fails.
const NUGGET: f64 = 1e-8;
/// Bounds of the log length scales in the unit square.
const LOG_LENGTH_BOUNDS: (f64, f64) = (-4.6, 1.1);
/// The hyperparameters are re-searched on a grid every this many iterations.
pub const GRID_REFIT_EVERY: usize = 10;
/// Points of the grid per axis.
const GRID_POINTS: usize = 7;
/// Uniform candidates for the EI search per iteration.
const UNIFORM_CANDIDATES: usize = 256;
/// Candidates drawn around the incumbent per iteration.
const LOCAL_CANDIDATES: usize = 64;
/// Spread of the local candidates in the unit square.
const LOCAL_SPREAD: f64 = 0.05;
/// Best candidates refined by compass search.
const REFINED: usize = 3;
/// A new point closer than this to an evaluated one (unit square) is not taken.
const MIN_SEPARATION: f64 = 1e-4;

/// Matérn 5/2 correlation at scaled distance `r`.
fn matern52(r: f64) -> f64 {
    let s = 5f64.sqrt() * r;
    (1.0 + s + s * s / 3.0) * (-s).exp()
}

fn correlation(a: &[f64; 2], b: &[f64; 2], inv_length: &[f64; 2]) -> f64 {
    let dx = (a[0] - b[0]) * inv_length[0];
    let dy = (a[1] - b[1]) * inv_length[1];
    matern52((dx * dx + dy * dy).sqrt())
}

/// Evaluated points with their squared coordinate differences, computed once per iteration
/// for the many likelihood evaluations of the hyperparameter search.
struct Design<'a> {
    points: &'a [[f64; 2]],
    /// `(x_i - x_j)^2` and `(y_i - y_j)^2`, row-major `n x n`.
    squared_differences: [Vec<f64>; 2],
}

impl<'a> Design<'a> {
    fn new(points: &'a [[f64; 2]]) -> Self {
        let n = points.len();
        let axis = |k: usize| {
            (0..n * n)
                .map(|ij| (points[ij / n][k] - points[ij % n][k]).powi(2))
                .collect()
        };
        Design {
            points,
            squared_differences: [axis(0), axis(1)],
        }
    }
}

/// A fitted surrogate over points of the unit square.
struct Surrogate {
    points: Vec<[f64; 2]>,
    inv_length: [f64; 2],
    /// Lower Cholesky factor of the correlation matrix.
    chol: DMatrix<f64>,
    /// `R^-1 (y - beta)`.
    alpha: DVector<f64>,
    /// `L^-1 1`.
    ones_w: DVector<f64>,
    beta: f64,
    variance: f64,
}

impl Surrogate {
    /// Fits with log length scales `log_length` and returns the concentrated log marginal
    /// likelihood; `None` if no nugget makes the correlation matrix factorable.
    fn fit(design: &Design, y: &[f64], log_length: [f64; 2]) -> Option<(Surrogate, f64)> {
        let n = design.points.len();
        let inv_length = [(-log_length[0]).exp(), (-log_length[1]).exp()];
        let (w0, w1) = (inv_length[0].powi(2), inv_length[1].powi(2));
        let [sx, sy] = &design.squared_differences;
        // nalgebra's Cholesky reads the lower triangle only
        let mut r = DMatrix::zeros(n, n);
        for j in 0..n {
            for i in j..n {
                let ij = i * n + j;
                r[(i, j)] = matern52((sx[ij] * w0 + sy[ij] * w1).sqrt());
            }
        }
        let mut nugget = NUGGET;
        let chol = loop {
            let mut with_nugget = r.clone();
            for i in 0..n {
                with_nugget[(i, i)] += nugget;
            }
            if let Some(c) = with_nugget.cholesky() {
                break c.unpack();
            }
            nugget *= 10.0;
            if nugget > 1e-2 {
                return None;
            }
        };
        let lower_solve = |b: DVector<f64>| chol.solve_lower_triangular(&b);
        let ones_w = lower_solve(DVector::repeat(n, 1.0))?;
        let y_w = lower_solve(DVector::from_column_slice(y))?;
        let beta = ones_w.dot(&y_w) / ones_w.dot(&ones_w);
        let resid_w = &y_w - &ones_w * beta;
        let variance = (resid_w.dot(&resid_w) / n as f64).max(1e-300);
        let alpha = chol.transpose().solve_upper_triangular(&resid_w)?;
        let log_det: f64 = chol.diagonal().iter().map(|d| d.ln()).sum();
        let log_likelihood = -0.5 * n as f64 * variance.ln() - log_det;
        Some((
            Surrogate {
                points: design.points.to_vec(),
                inv_length,
                chol,
                alpha,
                ones_w,
                beta,
                variance,
            },
            log_likelihood,
        ))
    }

    /// Predictive mean and standard deviation at `u` (including the mean's uncertainty).
    fn predict(&self, u: &[f64; 2]) -> (f64, f64) {
        let n = self.points.len();
        let r = DVector::from_fn(n, |i, _| correlation(u, &self.points[i], &self.inv_length));
        let mean = self.beta + r.dot(&self.alpha);
        let v = self
            .chol
            .solve_lower_triangular(&r)
            .unwrap_or_else(|| DVector::zeros(n));
        let ww = self.ones_w.dot(&self.ones_w);
        let trend = 1.0 - self.ones_w.dot(&v);
        let var = self.variance * (1.0 - v.dot(&v) + trend * trend / ww);
        (mean, var.max(0.0).sqrt())
    }
}

/// How the surrogate's length scales are chosen for one fit.
#[derive(Clone, Copy, PartialEq)]
enum Search {
    /// A grid over both log length scales, then a compass search.
    Grid,
    /// A compass search from the previous optimum.
    Compass,
    /// The previous optimum as it is (a batch's fantasised points).
    Fixed,
}

/// Fits the surrogate with length scales chosen by `search`, starting from `start`.
fn fit_surrogate(
    design: &Design,
    y: &[f64],
    start: [f64; 2],
    search: Search,
) -> Option<(Surrogate, [f64; 2])> {
    let (lo, hi) = LOG_LENGTH_BOUNDS;
    let mut best: Option<(Surrogate, f64, [f64; 2])> = None;
    let consider = |theta: [f64; 2], best: &mut Option<(Surrogate, f64, [f64; 2])>| {
        if let Some((s, ll)) = Surrogate::fit(design, y, theta)
            && best.as_ref().is_none_or(|b| ll > b.1)
        {
            *best = Some((s, ll, theta));
        }
    };
    if search == Search::Fixed {
        return Surrogate::fit(design, y, start).map(|(s, _)| (s, start));
    }
    if search == Search::Grid {
        for i in 0..GRID_POINTS {
            for j in 0..GRID_POINTS {
                let at = |k: usize| lo + (hi - lo) * k as f64 / (GRID_POINTS - 1) as f64;
                consider([at(i), at(j)], &mut best);
            }
        }
    }
    consider(start, &mut best);
    // from a warm start the optimum moves little between iterations
    let mut step = if search == Search::Grid { 0.4 } else { 0.2 };
    while step >= 0.1 {
        let centre = best.as_ref()?.2;
        let mut moved = false;
        for (dx, dy) in [(step, 0.0), (-step, 0.0), (0.0, step), (0.0, -step)] {
            let theta = [
                (centre[0] + dx).clamp(lo, hi),
                (centre[1] + dy).clamp(lo, hi),
            ];
            let before = best.as_ref().map(|b| b.1);
            consider(theta, &mut best);
            moved |= best.as_ref().map(|b| b.1) != before;
        }
        if !moved {
            step *= 0.5;
        }
    }
    best.map(|(s, _, theta)| (s, theta))
}

/// Standard normal density and distribution function.
fn normal_pdf_cdf(z: f64) -> (f64, f64) {
    let pdf = (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt();
    (pdf, 0.5 * libm::erfc(-z / std::f64::consts::SQRT_2))
}

/// Expected improvement below `best` of a prediction `(mean, sd)`.
fn expected_improvement(best: f64, mean: f64, sd: f64) -> f64 {
    let gain = best - mean;
    if sd <= 1e-12 {
        return gain.max(0.0);
    }
    let z = gain / sd;
    let (pdf, cdf) = normal_pdf_cdf(z);
    (gain * cdf + sd * pdf).max(0.0)
}

/// BO settings of [`minimise`].
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// Total evaluations.
    pub evaluations: usize,
    /// Latin-hypercube initial design size.
    pub initial: usize,
    /// Seed of every random draw.
    pub seed: u64,
    /// Points proposed together and evaluated in parallel: the first by expected improvement,
    /// each further one after the previous ones were added at the surrogate's mean (the
    /// "kriging believer"). 1 is plain sequential BO.
    pub batch: usize,
    /// A point (in the box's coordinates) evaluated first, before the Latin hypercube: where a
    /// user would start by hand, so the run's first cost is the one it improves on.
    pub first: Option<[f64; 2]>,
}

/// Minimises `f` over the box `bounds` (`[(lo, hi); 2]`) and returns every evaluated point with
/// its value, in order. `f` returns NaN where it cannot be evaluated. The proposals depend on
/// the seed only, never on the thread count, so a seed repeats a run on any machine.
pub fn minimise(
    f: impl Fn([f64; 2]) -> f64 + Sync,
    bounds: [(f64, f64); 2],
    settings: Settings,
) -> Vec<([f64; 2], f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let to_box = |u: &[f64; 2]| {
        [
            bounds[0].0 + u[0] * (bounds[0].1 - bounds[0].0),
            bounds[1].0 + u[1] * (bounds[1].1 - bounds[1].0),
        ]
    };
    let evaluate =
        |batch: &[[f64; 2]]| -> Vec<f64> { batch.par_iter().map(|u| f(to_box(u))).collect() };
    let to_unit = |x: &[f64; 2]| {
        [
            ((x[0] - bounds[0].0) / (bounds[0].1 - bounds[0].0)).clamp(0.0, 1.0),
            ((x[1] - bounds[1].0) / (bounds[1].1 - bounds[1].0)).clamp(0.0, 1.0),
        ]
    };
    let mut points: Vec<[f64; 2]> = settings.first.iter().map(to_unit).collect();
    points.extend(latin_hypercube(settings.initial, &mut rng));
    let mut values: Vec<f64> = evaluate(&points);
    let mut log_length = [-1.0, -1.0];
    let mut iteration: usize = 0;
    while points.len() < settings.evaluations {
        let size = settings
            .batch
            .max(1)
            .min(settings.evaluations - points.len());
        let (mut with_fantasies, mut fantasised) = (points.clone(), values.clone());
        let mut batch = Vec::with_capacity(size);
        for slot in 0..size {
            let search = if slot > 0 {
                Search::Fixed
            } else if iteration.is_multiple_of(GRID_REFIT_EVERY) {
                Search::Grid
            } else {
                Search::Compass
            };
            let (next, mean) = propose(
                &with_fantasies,
                &fantasised,
                &mut log_length,
                search,
                &mut rng,
            );
            with_fantasies.push(next);
            fantasised.push(mean);
            batch.push(next);
        }
        values.extend(evaluate(&batch));
        points.extend(batch);
        iteration += 1;
    }
    points.iter().map(to_box).zip(values).collect()
}

/// `n` points of a Latin hypercube in the unit square.
fn latin_hypercube(n: usize, rng: &mut ChaCha8Rng) -> Vec<[f64; 2]> {
    let mut axes = [(0..n).collect::<Vec<_>>(), (0..n).collect::<Vec<_>>()];
    for axis in &mut axes {
        for i in (1..n).rev() {
            axis.swap(i, rng.random_range(0..=i));
        }
    }
    (0..n)
        .map(|i| {
            [
                (axes[0][i] as f64 + rng.random::<f64>()) / n as f64,
                (axes[1][i] as f64 + rng.random::<f64>()) / n as f64,
            ]
        })
        .collect()
}

/// The next point to evaluate, the EI maximiser of a surrogate fitted to `points`, and the
/// surrogate's mean there (NaN where no surrogate could be fitted).
fn propose(
    points: &[[f64; 2]],
    values: &[f64],
    log_length: &mut [f64; 2],
    search: Search,
    rng: &mut ChaCha8Rng,
) -> ([f64; 2], f64) {
    let random_point = |rng: &mut ChaCha8Rng| [rng.random::<f64>(), rng.random::<f64>()];
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    // The candidates are drawn before any early return so that the stream does not depend on
    // whether the surrogate could be fitted.
    let mut candidates: Vec<[f64; 2]> =
        (0..UNIFORM_CANDIDATES).map(|_| random_point(rng)).collect();
    let incumbent = values
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| points[i]);
    for _ in 0..LOCAL_CANDIDATES {
        let centre = incumbent.unwrap_or([0.5, 0.5]);
        let dx: f64 = StandardNormal.sample(rng);
        let dy: f64 = StandardNormal.sample(rng);
        candidates.push([
            (centre[0] + LOCAL_SPREAD * dx).clamp(0.0, 1.0),
            (centre[1] + LOCAL_SPREAD * dy).clamp(0.0, 1.0),
        ]);
    }
    let fallback = candidates[0];
    if finite.len() < 2 {
        return (fallback, f64::NAN);
    }
    let mean = finite.iter().sum::<f64>() / finite.len() as f64;
    let sd = (finite.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / finite.len() as f64)
        .sqrt()
        .max(1e-12);
    let worst = finite.iter().copied().fold(f64::MIN, f64::max);
    let y: Vec<f64> = values
        .iter()
        .map(|v| ((if v.is_finite() { *v } else { worst }) - mean) / sd)
        .collect();
    let best = y.iter().copied().fold(f64::MAX, f64::min);
    let Some((surrogate, fitted)) = fit_surrogate(&Design::new(points), &y, *log_length, search)
    else {
        return (fallback, f64::NAN);
    };
    let mean_at = |u: [f64; 2]| (u, mean + sd * surrogate.predict(&u).0);
    *log_length = fitted;
    let far_enough = |u: &[f64; 2]| {
        points
            .iter()
            .all(|p| (p[0] - u[0]).hypot(p[1] - u[1]) > MIN_SEPARATION)
    };
    let ei = |u: &[f64; 2]| {
        let (m, s) = surrogate.predict(u);
        expected_improvement(best, m, s)
    };
    let mut scored: Vec<([f64; 2], f64)> = candidates.iter().map(|u| (*u, ei(u))).collect();
    scored.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut chosen: Option<([f64; 2], f64)> = None;
    for &(start, start_ei) in scored.iter().take(REFINED) {
        let (mut at, mut value) = (start, start_ei);
        let mut step = 0.02;
        while step >= 1e-3 {
            let mut moved = false;
            for (dx, dy) in [(step, 0.0), (-step, 0.0), (0.0, step), (0.0, -step)] {
                let u = [(at[0] + dx).clamp(0.0, 1.0), (at[1] + dy).clamp(0.0, 1.0)];
                let e = ei(&u);
                if e > value {
                    (at, value, moved) = (u, e, true);
                }
            }
            if !moved {
                step *= 0.5;
            }
        }
        if far_enough(&at) && chosen.is_none_or(|c| value > c.1) {
            chosen = Some((at, value));
        }
    }
    if let Some((u, e)) = chosen
        && e > 0.0
    {
        return mean_at(u);
    }
    // No improvement expected anywhere (or only at evaluated points): explore where the
    // surrogate is least certain.
    candidates
        .iter()
        .filter(|u| far_enough(u))
        .max_by(|a, b| surrogate.predict(a).1.total_cmp(&surrogate.predict(b).1))
        .copied()
        .map_or((fallback, f64::NAN), mean_at)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn branin(x: [f64; 2]) -> f64 {
        let pi = std::f64::consts::PI;
        let (b, c, t) = (5.1 / (4.0 * pi * pi), 5.0 / pi, 1.0 / (8.0 * pi));
        (x[1] - b * x[0] * x[0] + c * x[0] - 6.0).powi(2) + 10.0 * (1.0 - t) * x[0].cos() + 10.0
    }

    const BRANIN_BOX: [(f64, f64); 2] = [(-5.0, 10.0), (0.0, 15.0)];

    #[test]
    fn finds_the_branin_minimum() {
        for seed in 0..3 {
            let history = minimise(
                branin,
                BRANIN_BOX,
                Settings {
                    evaluations: 60,
                    initial: 10,
                    seed,
                    batch: 1 + seed as usize % 2,
                    first: None,
                },
            );
            let best = history.iter().map(|h| h.1).fold(f64::MAX, f64::min);
            // global minimum 0.397887
            assert!(best < 0.40, "seed {seed}: best {best}");
        }
    }

    #[test]
    fn a_seed_repeats_a_run_and_another_seed_differs() {
        let s = |seed| Settings {
            evaluations: 25,
            initial: 8,
            seed,
            batch: 2,
            first: None,
        };
        assert_eq!(
            minimise(branin, BRANIN_BOX, s(4)),
            minimise(branin, BRANIN_BOX, s(4))
        );
        assert_ne!(
            minimise(branin, BRANIN_BOX, s(4)),
            minimise(branin, BRANIN_BOX, s(5))
        );
    }

    #[test]
    fn failed_evaluations_are_avoided() {
        // NaN on the right half: the optimizer must find the left half's minimum at x = 0.2.
        let f = |x: [f64; 2]| {
            if x[0] > 0.5 {
                f64::NAN
            } else {
                (x[0] - 0.2).powi(2) + (x[1] - 0.7).powi(2)
            }
        };
        let history = minimise(
            f,
            [(0.0, 1.0), (0.0, 1.0)],
            Settings {
                evaluations: 40,
                initial: 8,
                seed: 1,
                batch: 2,
                first: None,
            },
        );
        let best = history
            .iter()
            .map(|h| h.1)
            .filter(|v| v.is_finite())
            .fold(f64::MAX, f64::min);
        assert!(best < 1e-3, "best {best}");
        let failed = history.iter().filter(|h| h.1.is_nan()).count();
        assert!(
            failed < 15,
            "{failed} of 40 evaluations in the failing half"
        );
    }

    #[test]
    fn expected_improvement_matches_its_closed_form() {
        // at mean == best: EI = sd * phi(0)
        let e = expected_improvement(1.0, 1.0, 2.0);
        assert!((e - 2.0 / (2.0 * std::f64::consts::PI).sqrt()).abs() < 1e-12);
        // far below best with tiny sd: the plain gain
        assert!((expected_improvement(1.0, -3.0, 1e-13) - 4.0).abs() < 1e-12);
        // Phi(1.96) = 0.975002
        assert!((normal_pdf_cdf(1.96).1 - 0.9750021).abs() < 1e-6);
    }

    #[test]
    fn a_first_point_is_evaluated_before_the_design() {
        let bounds = [(-2.0, 3.0), (-5.0, 1.0)];
        let run = minimise(
            |x| (x[0] - 1.0).powi(2) + (x[1] + 2.0).powi(2),
            bounds,
            Settings {
                evaluations: 20,
                initial: 6,
                seed: 3,
                batch: 2,
                first: Some([0.5, -1.5]),
            },
        );
        assert_eq!(run.len(), 20);
        assert!((run[0].0[0] - 0.5).abs() < 1e-12 && (run[0].0[1] + 1.5).abs() < 1e-12);
        assert!((run[0].1 - 0.5).abs() < 1e-12);
    }

    #[test]
    fn the_surrogate_interpolates_its_points() {
        let points = [[0.1, 0.2], [0.5, 0.5], [0.9, 0.3], [0.3, 0.8]];
        let y = [1.0, -0.5, 0.3, 2.0];
        let (s, _) = Surrogate::fit(&Design::new(&points), &y, [-1.0, -1.0]).unwrap();
        for (p, v) in points.iter().zip(y) {
            let (m, sd) = s.predict(p);
            assert!((m - v).abs() < 1e-5, "{m} vs {v}");
            assert!(sd < 1e-3);
        }
        assert!(s.predict(&[0.7, 0.95]).1 > 0.1);
    }
}
