//! Dynamic movement primitive whose forcing term is Gaussian-process regression.
//!
//! ```text
//! tau·s_dot      = -alpha·s
//! tau²·xi_ddot   = Kp (g - xi) - tau·Kv·xi_dot + s (g - xi_0) ⊙ f(s)
//! f_i(s*)        = k*(K + lambda I)^-1 U_i,      k(s, s') = exp(-k_h (s - s')²)
//! ```
//!
//! That per-axis scaling (the method's, [`ForcingScaling::PerAxis`], the default) stretches each
//! coordinate of the shape by its own ratio of new to demonstrated `g - xi_0`, so a new start and
//! goal nearly level in one axis flatten the motion there. [`ForcingScaling::Similarity`]
//! instead turns and scales the forcing term by the similarity that carries the demo's
//! `g - xi_0` onto the new one, `s·k·R·f(s)` with `f` learned unscaled: every adaptation is then
//! that similarity applied to the demo's own reproduction.
//!
//! Discretisation (one scheme for learning and rollout, so that with `lambda -> 0` the demo is
//! reproduced exactly): the demo's `N` samples are `dt` apart; the phase is the Euler-discretised
//! canonical system `s_n = (1 - alpha·dt/tau)^n`; the rollout is semi-implicit Euler from rest,
//! `v_{n+1} = v_n + dt·a_n`, `x_{n+1} = x_n + dt·v_{n+1}`. The training targets `f(s_n)`,
//! `n = 0 … N-2`, solve that same update for the demo (backward-difference velocities from rest,
//! central second differences for accelerations). The adapted trajectory's velocities are central
//! differences of its positions, as for any demonstration.
//!
//! Derivatives with respect to `Theta` are exact: the GP part differentiates the linear solve
//! ([`crate::gp`]), and the rollout is run in forward-mode dual numbers (`DualSVec64<2>`) seeded
//! with `df/dk_h` and `df/dlambda`.

use faer::Mat;
use nalgebra::{DMatrix, DVector, SVector};
use num_dual::{Derivative, DualNum, DualSVec64};
use serde::{Deserialize, Serialize};

use crate::constrained::{Correction, Limited, Representers, Row};
use crate::constraints::Constraints;
use crate::error::{LfdError, Result, ensure_finite};
use crate::gp;
use crate::limits::Limits;
use crate::linalg::SolveOptions;
use crate::theta::{Theta, ThetaBounds};
pub use crate::trajectory::{ThetaDerivatives, TrajectoryTangent};
use crate::trajectory::{
    Trajectory, central_differences, central_differences_adjoint, evenly_spaced,
};

/// Fixed DMP constants. `tau` is the demonstration's duration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DmpParams {
    /// Spring constant `Kp` (default 100).
    pub kp: f64,
    /// Damping `Kv` (default `2·sqrt(Kp)` = 20, critically damped).
    pub kv: f64,
    /// Phase decay `alpha` (default 4: the phase falls to about 2 % by the end).
    pub alpha: f64,
    /// How the forcing term follows a new start and goal (default: per axis, the method's).
    #[serde(default)]
    pub scaling: ForcingScaling,
}

/// How a DMP's forcing term is carried to a new start and goal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForcingScaling {
    /// `s (g - xi_0) ⊙ f(s)`, `f` learned divided by the demo's `g - xi_0` (the method's).
    #[default]
    PerAxis,
    /// `s·k·R·f(s)`: `R` the smallest rotation turning the demo's `g - xi_0` onto the new
    /// one, `k` the ratio of their lengths; `f` learned unscaled.
    Similarity,
}

impl std::str::FromStr for ForcingScaling {
    type Err = LfdError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "per-axis" | "per_axis" => Ok(ForcingScaling::PerAxis),
            "similarity" => Ok(ForcingScaling::Similarity),
            other => Err(LfdError::Invalid(format!(
                "DMP forcing scaling must be `per-axis` or `similarity`, got `{other}`"
            ))),
        }
    }
}

impl Default for DmpParams {
    fn default() -> Self {
        DmpParams::critically_damped(100.0, 4.0)
    }
}

impl DmpParams {
    /// `Kv = 2·sqrt(Kp)`, per-axis scaling.
    pub fn critically_damped(kp: f64, alpha: f64) -> Self {
        DmpParams {
            kp,
            kv: 2.0 * kp.sqrt(),
            alpha,
            scaling: ForcingScaling::PerAxis,
        }
    }

    /// These constants with forcing scaling `scaling`.
    pub fn with_scaling(self, scaling: ForcingScaling) -> Self {
        DmpParams { scaling, ..self }
    }

    /// Refuses a constant that is not finite and positive, naming it.
    pub(crate) fn check(&self) -> Result<()> {
        for (name, v) in [("Kp", self.kp), ("Kv", self.kv), ("alpha", self.alpha)] {
            if !v.is_finite() || v <= 0.0 {
                return Err(LfdError::Invalid(format!(
                    "DMP constant {name} = {v} must be > 0"
                )));
            }
        }
        Ok(())
    }
}

/// The discrete clock of a DMP learned from uniform samples at `times`: `tau` the duration,
/// `dt` the step, the phase `s_n = (1 - alpha·dt/tau)^n` for `n = 0 … N-2`.
pub(crate) struct DmpClock {
    pub times: Vec<f64>,
    pub dt: f64,
    pub tau: f64,
    pub phase: Vec<f64>,
}

impl DmpClock {
    /// The clock of `times` (uniform, at least 3) under `params`' `alpha`.
    pub fn of(times: &[f64], params: &DmpParams) -> Result<Self> {
        let n = times.len();
        let tau = times[n - 1] - times[0];
        let dt = tau / (n - 1) as f64;
        let decay = 1.0 - params.alpha * dt / tau;
        if decay <= 0.0 {
            return Err(LfdError::Invalid(format!(
                "alpha·dt/tau = {} >= 1: the discrete phase would not decay monotonically; \
                 use more samples or a smaller alpha",
                params.alpha * dt / tau
            )));
        }
        Ok(DmpClock {
            times: times.to_vec(),
            dt,
            tau,
            phase: (0..n - 1).map(|k| decay.powi(k as i32)).collect(),
        })
    }
}

/// A DMP with GP forcing term learned from one demonstration.
#[derive(Clone, Debug)]
pub struct GpDmp {
    params: DmpParams,
    bounds: ThetaBounds,
    times: Vec<f64>,
    dt: f64,
    tau: f64,
    /// `s_n`, `n = 0 … N-2`.
    phase: Vec<f64>,
    /// Training targets `f(s_n)`, `(N-1) x O`.
    pub(crate) targets: Mat<f64>,
    demo: Trajectory,
    /// Which factors the GP's solve may use.
    pub(crate) solve: SolveOptions,
}

impl GpDmp {
    /// Learns the forcing-term targets from `demo` with default constants and bounds.
    pub fn fit(demo: &Trajectory) -> Result<Self> {
        GpDmp::fit_with(demo, DmpParams::default(), ThetaBounds::DEFAULT)
    }

    /// As [`GpDmp::fit`], with forcing scaling `scaling`.
    pub fn fit_scaled(demo: &Trajectory, scaling: ForcingScaling) -> Result<Self> {
        let params = DmpParams::default().with_scaling(scaling);
        GpDmp::fit_with(demo, params, ThetaBounds::DEFAULT)
    }

    /// Learns the forcing-term targets from `demo`. A demo whose times are not uniform is first
    /// resampled to the same number of uniform samples.
    pub fn fit_with(demo: &Trajectory, params: DmpParams, bounds: ThetaBounds) -> Result<Self> {
        let n = demo.len();
        check_demo_length(n)?;
        params.check()?;
        let demo = if evenly_spaced(demo.times(), 1e-9) {
            demo.clone()
        } else {
            demo.resample(n)?
        };
        let DmpClock {
            times,
            dt,
            tau,
            phase,
        } = DmpClock::of(demo.times(), &params)?;
        let x = demo.positions();
        let o = demo.dim();
        let x0 = demo.start();
        let g = demo.end();
        match params.scaling {
            ForcingScaling::PerAxis => {
                for d in 0..o {
                    let gap = (g[d] - x0[d]).abs();
                    let scale = x.row(d).max() - x.row(d).min();
                    if gap <= 1e-6 * scale.max(f64::MIN_POSITIVE) || gap == 0.0 {
                        return Err(LfdError::DegenerateDemo { dim: d, gap });
                    }
                }
            }
            ForcingScaling::Similarity => {
                let gap = (&g - &x0).norm();
                if gap <= 1e-6 * demo.extent().max(f64::MIN_POSITIVE) || gap == 0.0 {
                    return Err(LfdError::ClosedDemo { gap });
                }
            }
        }
        // per axis, `f` is learned divided by the demo's gap; a similarity carries it unscaled
        let divisor = |d: usize| match params.scaling {
            ForcingScaling::PerAxis => g[d] - x0[d],
            ForcingScaling::Similarity => 1.0,
        };
        let targets = Mat::<f64>::from_fn(n - 1, o, |k, d| {
            let v = |j: usize| {
                if j == 0 {
                    0.0
                } else {
                    (x[(d, j)] - x[(d, j - 1)]) / dt
                }
            };
            let a = (v(k + 1) - v(k)) / dt;
            (tau * tau * a - params.kp * (g[d] - x[(d, k)]) + tau * params.kv * v(k))
                / (phase[k] * divisor(d))
        });
        ensure_finite(
            "DMP forcing targets",
            (0..o).flat_map(|d| targets.col_as_slice(d).iter()),
        )?;
        Ok(GpDmp {
            params,
            bounds,
            times,
            dt,
            tau,
            phase,
            targets,
            demo,
            solve: SolveOptions::default(),
        })
    }

    /// This DMP with its GP solved under `options` (e.g. [`SolveOptions::DENSE`] to compare
    /// against the dense factor).
    pub fn with_solve_options(mut self, options: SolveOptions) -> Self {
        self.solve = options;
        self
    }

    /// The factor the GP's solve uses at `theta`.
    pub fn solver_kind(&self, theta: Theta) -> Result<crate::linalg::SolverKind> {
        theta.check(&self.bounds)?;
        gp::solver_kind(&self.phase, theta, self.solve)
    }

    /// The demonstration the DMP was learned from (uniformly resampled if it was not).
    pub fn demo(&self) -> &Trajectory {
        &self.demo
    }

    /// The fixed constants.
    pub fn params(&self) -> DmpParams {
        self.params
    }

    /// The bounds `Theta` is checked against.
    pub fn bounds(&self) -> ThetaBounds {
        self.bounds
    }

    /// Phase values `s_n` at which the forcing term is learned and used.
    pub fn phase(&self) -> &[f64] {
        &self.phase
    }

    /// The forcing-term values the demonstration implies at every phase sample (the GP's
    /// training targets), `O x (N-1)`.
    pub fn forcing_targets(&self) -> DMatrix<f64> {
        to_nalgebra_transposed(&self.targets)
    }

    /// The forcing term predicted by the GP at every phase sample, `O x (N-1)`.
    pub fn forcing(&self, theta: Theta) -> Result<DMatrix<f64>> {
        theta.check(&self.bounds)?;
        let p = gp::predict_at_inputs_with(&self.phase, &self.targets, theta, false, self.solve)?;
        Ok(to_nalgebra_transposed(&p.mean))
    }

    /// Adapts the demo to a new `start` and `goal`.
    pub fn adapt(
        &self,
        theta: Theta,
        start: &DVector<f64>,
        goal: &DVector<f64>,
    ) -> Result<Trajectory> {
        self.check_endpoints(start, goal)?;
        theta.check(&self.bounds)?;
        let p = gp::predict_at_inputs_with(&self.phase, &self.targets, theta, false, self.solve)?;
        self.adapt_from(&p, 0, start, goal)
    }

    /// The rollout to `start` and `goal` with the forcing term in columns `column..column + O`
    /// of `p` (a prediction at this DMP's phase; a pose DMP solves for both its parts at once).
    pub(crate) fn adapt_from(
        &self,
        p: &gp::GpPrediction,
        column: usize,
        start: &DVector<f64>,
        goal: &DVector<f64>,
    ) -> Result<Trajectory> {
        let positions = self.rollout(start, goal, |k, d| p.mean[(k, column + d)]);
        self.finish(positions)
    }

    /// Adapts and returns the exact derivatives of every point with respect to `k_h` and `lambda`.
    pub fn adapt_with_derivatives(
        &self,
        theta: Theta,
        start: &DVector<f64>,
        goal: &DVector<f64>,
    ) -> Result<(Trajectory, ThetaDerivatives)> {
        self.check_endpoints(start, goal)?;
        theta.check(&self.bounds)?;
        let p = gp::predict_at_inputs_with(&self.phase, &self.targets, theta, true, self.solve)?;
        self.derivatives_from(&p, 0, start, goal)
    }

    /// [`GpDmp::adapt_from`] with the exact `Theta` derivatives (`p` must carry them).
    pub(crate) fn derivatives_from(
        &self,
        p: &gp::GpPrediction,
        column: usize,
        start: &DVector<f64>,
        goal: &DVector<f64>,
    ) -> Result<(Trajectory, ThetaDerivatives)> {
        let dual = self.rollout(start, goal, dual_forcing(p, column));
        let o = dual.nrows();
        let n = dual.ncols();
        let part = |i: Option<usize>| {
            DMatrix::from_fn(o, n, |d, k| {
                let x = &dual[(d, k)];
                match i {
                    None => x.re,
                    Some(i) => x.eps.0.map_or(0.0, |e| e[i]),
                }
            })
        };
        let tangent = |i| {
            let positions = part(Some(i));
            let velocities = central_differences(&self.times, &positions);
            TrajectoryTangent {
                positions,
                velocities,
            }
        };
        let derivatives = ThetaDerivatives {
            k_h: tangent(0),
            lambda: tangent(1),
        };
        Ok((self.finish(part(None))?, derivatives))
    }

    /// Adapts to `start` and `goal` keeping `limits` (see [`crate::constrained`]): the forcing
    /// term changed as little as the GP's prior norm at `theta`'s `k_h` allows, the last point
    /// held where the unconstrained rollout ends, with the exact
    /// `Theta` derivatives if `with_derivatives`. Limits that cannot hold are refused naming
    /// them (a limit the start or goal breaks, or one the forcing term cannot reach).
    pub fn adapt_limited(
        &self,
        theta: Theta,
        start: &DVector<f64>,
        goal: &DVector<f64>,
        limits: &Limits,
        with_derivatives: bool,
    ) -> Result<Limited> {
        self.check_endpoints(start, goal)?;
        let t = &self.times;
        limits.validate(
            start.len(),
            t[0],
            t[t.len() - 1],
            &Constraints::start_end(start.clone(), goal.clone()),
        )?;
        let (base, derivatives) = if with_derivatives {
            let (b, d) = self.adapt_with_derivatives(theta, start, goal)?;
            (b, Some(d))
        } else {
            (self.adapt(theta, start, goal)?, None)
        };
        if limits.is_empty() {
            return crate::constrained::enforce(
                &base,
                derivatives.as_ref(),
                limits,
                &NoRows,
                false,
            );
        }
        // a change of the forcing late in the skill would move where the rollout ends (the
        // spring has no time left to pull it back): the correction is held at zero there
        let representers = DmpRepresenters::new(self, theta, start, goal);
        crate::constrained::enforce(&base, derivatives.as_ref(), limits, &representers, true)
    }

    pub(crate) fn check_endpoints(&self, start: &DVector<f64>, goal: &DVector<f64>) -> Result<()> {
        let o = self.demo.dim();
        if start.len() != o {
            return Err(LfdError::dimension("DMP start", o, start.len()));
        }
        if goal.len() != o {
            return Err(LfdError::dimension("DMP goal", o, goal.len()));
        }
        ensure_finite("DMP start", start.iter())?;
        ensure_finite("DMP goal", goal.iter())
    }

    fn finish(&self, positions: DMatrix<f64>) -> Result<Trajectory> {
        ensure_finite("DMP rollout", positions.iter())?;
        Trajectory::from_positions(self.times.clone(), positions)
    }

    /// The matrix `T` of the forcing term `s·T·f(s)` for a new `start` and `goal`.
    fn forcing_map(&self, start: &DVector<f64>, goal: &DVector<f64>) -> DMatrix<f64> {
        let new = goal - start;
        match self.params.scaling {
            ForcingScaling::PerAxis => DMatrix::from_diagonal(&new),
            ForcingScaling::Similarity => {
                let old = self.demo.end() - self.demo.start();
                similarity_between(&old, &new)
            }
        }
    }

    /// Semi-implicit Euler rollout from rest; `f(k, d)` is the forcing term at phase sample `k`.
    fn rollout<T: DualNum<Primitive = f64> + Copy>(
        &self,
        start: &DVector<f64>,
        goal: &DVector<f64>,
        f: impl Fn(usize, usize) -> T,
    ) -> DMatrix<T> {
        let o = start.len();
        let n = self.times.len();
        let DmpParams { kp, kv, .. } = self.params;
        let (tau, dt) = (self.tau, self.dt);
        let map = self.forcing_map(start, goal);
        let mut out = DMatrix::from_element(o, n, T::from(0.0));
        for d in 0..o {
            let (x0, g) = (start[d], goal[d]);
            let mut x = T::from(x0);
            let mut v = T::from(0.0);
            out[(d, 0)] = x;
            for k in 0..n - 1 {
                let mut forcing = T::from(0.0);
                for j in 0..o {
                    let m = map[(d, j)];
                    if m != 0.0 {
                        forcing += f(k, j) * (self.phase[k] * m);
                    }
                }
                let a = ((-x + g) * kp - v * (tau * kv) + forcing) * (1.0 / (tau * tau));
                v += a * dt;
                x += v * dt;
                out[(d, k + 1)] = x;
            }
        }
        out
    }
}

/// The constrained DMP's representers. The rollout is affine in the forcing values `f` at the
/// phase samples, `x = x(0) + B f` (`B` from unit impulses through the rollout itself, so it is
/// the rollout's own response); the change `Δf` is measured in the GP prior norm
/// `Δfᵀ (K ⊗ I)⁻¹ Δf` at `k_h`, whose representer of a row `l` is `Δf = (K ⊗ I) Bᵀ l`.
struct DmpRepresenters<'a> {
    dmp: &'a GpDmp,
    /// `B`: rows `n·O + d` (position `d` at sample `n`), columns `k·O + j` (forcing `j` at
    /// phase sample `k`).
    response: DMatrix<f64>,
    gram: DMatrix<f64>,
    gram_k_h: DMatrix<f64>,
}

impl<'a> DmpRepresenters<'a> {
    fn new(dmp: &'a GpDmp, theta: Theta, start: &DVector<f64>, goal: &DVector<f64>) -> Self {
        let (o, n) = (start.len(), dmp.times.len());
        let free = dmp.rollout(start, goal, |_, _| 0.0);
        let mut response = DMatrix::zeros(n * o, (n - 1) * o);
        // the rollout's spring, damper and step do not change along the skill, so a unit
        // forcing value at phase sample k answers as one at sample 0 would, k steps later and
        // scaled by the phase s_k / s_0: one impulse rollout per axis gives all of B (a
        // rollout whose response changed along the skill would need one per column)
        for j in 0..o {
            let x = dmp.rollout(start, goal, |kk, jj| {
                f64::from(u8::from(kk == 0 && jj == j))
            });
            for k in 0..n - 1 {
                let scale = dmp.phase[k] / dmp.phase[0];
                for m in k + 1..n {
                    for d in 0..o {
                        response[(m * o + d, k * o + j)] =
                            scale * (x[(d, m - k)] - free[(d, m - k)]);
                    }
                }
            }
        }
        let s = &dmp.phase;
        let gram = DMatrix::from_fn(n - 1, n - 1, |a, b| gp::kernel(theta.k_h, s[a], s[b]));
        let gram_k_h = DMatrix::from_fn(n - 1, n - 1, |a, b| -(s[a] - s[b]).powi(2) * gram[(a, b)]);
        DmpRepresenters {
            dmp,
            response,
            gram,
            gram_k_h,
        }
    }

    /// `B vec(K g)` as positions and their central-difference velocities.
    fn through(&self, kernel: &DMatrix<f64>, g: &DMatrix<f64>) -> TrajectoryTangent {
        let (n1, o) = g.shape();
        let df = kernel * g;
        let flat = DVector::from_fn(n1 * o, |r, _| df[(r / o, r % o)]);
        let x = &self.response * flat;
        let positions = DMatrix::from_fn(o, n1 + 1, |d, m| x[m * o + d]);
        let velocities = central_differences(&self.dmp.times, &positions);
        TrajectoryTangent {
            positions,
            velocities,
        }
    }
}

impl Representers for DmpRepresenters<'_> {
    fn corrections(&self, rows: &[Row], derivatives: bool) -> Result<Vec<Correction>> {
        let times = &self.dmp.times;
        let n = times.len();
        Ok(rows
            .iter()
            .map(|r| {
                let (cp, cv) = r.coefficients(n);
                let on_positions = cp + central_differences_adjoint(times, &cv);
                let o = on_positions.nrows();
                let flat = DVector::from_fn(n * o, |i, _| on_positions[(i % o, i / o)]);
                let g = self.response.transpose() * flat;
                let g = DMatrix::from_fn(n - 1, o, |k, j| g[k * o + j]);
                let c = self.through(&self.gram, &g);
                let derivatives = derivatives.then(|| {
                    let zero = TrajectoryTangent {
                        positions: DMatrix::zeros(o, n),
                        velocities: DMatrix::zeros(o, n),
                    };
                    [self.through(&self.gram_k_h, &g), zero]
                });
                Correction {
                    positions: c.positions,
                    velocities: c.velocities,
                    derivatives,
                }
            })
            .collect())
    }
}

/// Representers of no rows, for limits that are empty.
struct NoRows;

impl Representers for NoRows {
    fn corrections(&self, _: &[Row], _: bool) -> Result<Vec<Correction>> {
        Ok(Vec::new())
    }
}

/// The forcing term of columns `column..` of `p` as dual numbers seeded with its `k_h` and
/// `lambda` derivatives (`p` must carry them).
pub(crate) fn dual_forcing(
    p: &gp::GpPrediction,
    column: usize,
) -> impl Fn(usize, usize) -> DualSVec64<2> + '_ {
    let [dk, dl] = p.derivatives.as_ref().expect("derivatives were requested");
    move |k, d| {
        let c = column + d;
        DualSVec64::<2>::new(
            p.mean[(k, c)],
            Derivative::some(SVector::from([dk[(k, c)], dl[(k, c)]])),
        )
    }
}

/// Refuses a demonstration of `n` samples a DMP cannot learn from: fewer than 3, or more than
/// the GP forcing term's dense factor takes.
pub(crate) fn check_demo_length(n: usize) -> Result<()> {
    if n < 3 {
        return Err(LfdError::Invalid(format!(
            "a DMP needs a demonstration of at least 3 points, got {n}"
        )));
    }
    if n > crate::linalg::MAX_DENSE_SYSTEM {
        return Err(LfdError::TooLarge {
            what: "the demonstration's number of points".into(),
            size: n,
            limit: crate::linalg::MAX_DENSE_SYSTEM,
            hint: "the GP forcing term factors an N x N matrix; resample the demonstration \
                   evenly to fewer points"
                .into(),
        });
    }
    Ok(())
}

/// `k·R`: `R` the smallest rotation turning `from` onto the direction of `to` (in the plane
/// they span; by half a turn in some plane when they point opposite ways), `k = |to| / |from|`.
/// `from` must not be zero; a zero `to` gives the zero matrix.
pub fn similarity_between(from: &DVector<f64>, to: &DVector<f64>) -> DMatrix<f64> {
    let o = from.len();
    let (lf, lt) = (from.norm(), to.norm());
    if lt == 0.0 {
        return DMatrix::zeros(o, o);
    }
    let k = lt / lf;
    if o == 1 {
        return DMatrix::from_element(1, 1, to[0] / from[0]);
    }
    let u = from / lf;
    let b = to / lt;
    let c = u.dot(&b).clamp(-1.0, 1.0);
    let mut w = &b - &u * c;
    let mut sin = w.norm();
    if sin <= 1e-12 {
        if c > 0.0 {
            return DMatrix::identity(o, o) * k;
        }
        // opposite: half a turn in the plane of `u` and the axis least aligned with it
        let i = (0..o)
            .min_by(|&a, &b| u[a].abs().total_cmp(&u[b].abs()))
            .expect("o >= 2");
        let mut e = DVector::zeros(o);
        e[i] = 1.0;
        w = &e - &u * u[i];
        sin = 0.0;
    }
    let w = &w / w.norm();
    let rotation = DMatrix::identity(o, o)
        + (&u * u.transpose() + &w * w.transpose()) * (c - 1.0)
        + (&w * u.transpose() - &u * w.transpose()) * sin;
    rotation * k
}

fn to_nalgebra_transposed(m: &Mat<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.ncols(), m.nrows(), |d, k| m[(k, d)])
}
