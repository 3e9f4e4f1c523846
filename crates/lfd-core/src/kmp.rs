//! Kernelised movement primitive on a GMM/GMR reference.
//!
//! `mu(t*) = k*(K + lambda·Sigma_hat)^-1 mu_hat` over points `[position; velocity]`. The kernel
//! is extended to velocities with the block
//! `[[k_tt, k_td], [k_dt, k_dd]] ⊗ I_O` of the squared-exponential `k(a, b) = exp(-k_h (a - b)²)`:
//! by default its exact derivatives (`k_td = ∂k/∂b`, `k_dt = ∂k/∂a`, `k_dd = ∂²k/∂a∂b`); the
//! reference code's forward differences with `delta = 0.001` are available as
//! [`DerivativeKernel::FiniteDifference`].
//!
//! Desired points are inserted into the reference: one whose time is within half a grid step of a
//! reference point replaces it (time, mean and covariance), otherwise it is appended. The start is
//! at the first grid time and the end at the last.
//!
//! Exact `Theta` derivatives of the mean differentiate the solve:
//! `dw = -A^-1 (dA) w` with `dA/dlambda = Sigma_hat`, `dA/dk_h = dK/dk_h`, then
//! `dmu = dk* w + k* dw`.

use faer::Mat;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::constrained::{Correction, Limited, Representers, Row};
use crate::constraints::{Constraints, Waypoint};
use crate::error::{LfdError, Result};
use crate::gmr::Reference;
use crate::limits::Limits;
use crate::linalg::{KernelSystem, SolveOptions, SolverKind, StructuredSolve};
use crate::theta::{Theta, ThetaBounds};
use crate::trajectory::{ThetaDerivatives, Trajectory, TrajectoryTangent};

/// How the kernel is extended to velocities.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum DerivativeKernel {
    /// Exact derivatives of the squared-exponential kernel (default).
    Analytic,
    /// Forward differences with step `delta`, as the reference KMP code (`delta = 0.001`).
    FiniteDifference {
        /// Step in seconds.
        delta: f64,
    },
}

/// KMP settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct KmpConfig {
    /// Velocity extension of the kernel.
    pub kernel: DerivativeKernel,
    /// Bounds `Theta` is checked against.
    pub bounds: ThetaBounds,
}

impl Default for KmpConfig {
    fn default() -> Self {
        KmpConfig {
            kernel: DerivativeKernel::Analytic,
            bounds: ThetaBounds::DEFAULT,
        }
    }
}

impl KmpConfig {
    /// Sets the kernel's velocity extension.
    pub fn kernel(mut self, kernel: DerivativeKernel) -> Self {
        self.kernel = kernel;
        self
    }
}

/// `[k_tt, k_td, k_dt, k_dd]` at lag `d = a - b` and their derivatives with respect to `k_h`.
fn block(kind: DerivativeKernel, k_h: f64, d: f64) -> ([f64; 4], [f64; 4]) {
    let se = |x: f64| {
        let e = k_h * x * x;
        if e > crate::gp::UNDERFLOW_EXPONENT {
            return (0.0, 0.0);
        }
        let k = (-e).exp();
        (k, -x * x * k)
    };
    match kind {
        DerivativeKernel::Analytic => {
            let (k, dk) = se(d);
            let a = 2.0 * k_h * d;
            let dd = 2.0 * k_h - 4.0 * k_h * k_h * d * d;
            (
                [k, a * k, -a * k, dd * k],
                [
                    dk,
                    2.0 * d * k * (1.0 - k_h * d * d),
                    -2.0 * d * k * (1.0 - k_h * d * d),
                    k * (2.0 - 10.0 * k_h * d * d + 4.0 * k_h * k_h * d.powi(4)),
                ],
            )
        }
        DerivativeKernel::FiniteDifference { delta } => {
            // k(a, b + δ) has lag d - δ; k(a + δ, b) has lag d + δ; k(a + δ, b + δ) has lag d.
            let (k, dk) = se(d);
            let (kb, dkb) = se(d - delta);
            let (ka, dka) = se(d + delta);
            (
                [
                    k,
                    (kb - k) / delta,
                    (ka - k) / delta,
                    (k - kb - ka + k) / (delta * delta),
                ],
                [
                    dk,
                    (dkb - dk) / delta,
                    (dka - dk) / delta,
                    (2.0 * dk - dkb - dka) / (delta * delta),
                ],
            )
        }
    }
}

/// A KMP ready to predict: the reference with the desired points inserted.
#[derive(Clone, Debug)]
pub struct Kmp {
    config: KmpConfig,
    o: usize,
    /// Prediction grid: the reference's times.
    grid: Vec<f64>,
    grid_step: f64,
    /// Training set: times, means (`2·O` each), covariances.
    times: Vec<f64>,
    means: Vec<DVector<f64>>,
    covariances: Vec<DMatrix<f64>>,
    /// Grid index of each training point whose time is still the grid time (for the Toeplitz
    /// kernel table), `None` for moved or appended points.
    grid_index: Vec<Option<usize>>,
    warnings: Vec<String>,
    /// The desired points that were inserted.
    constraints: Constraints,
    /// Which factors the system's solve may use.
    solve: SolveOptions,
    /// The smallest eigenvalue of each training covariance (`D`'s blocks are `lambda` times them).
    smallest_variances: Vec<f64>,
}

fn check_spd(c: &DMatrix<f64>, what: &str) -> Result<()> {
    let asym = (c - c.transpose()).abs().max();
    if asym > 1e-9 * c.abs().max().max(1.0) {
        return Err(LfdError::NotPositiveDefinite {
            what: what.to_string(),
            hint: format!(" (it is not symmetric: largest |C - Cᵀ| = {asym:.3e})"),
        });
    }
    if c.clone().cholesky().is_none() {
        return Err(LfdError::NotPositiveDefinite {
            what: what.to_string(),
            hint: " (give positive variances; a pinned quantity uses 1e-6, a free one 1e3)".into(),
        });
    }
    Ok(())
}

impl Kmp {
    /// Inserts `constraints` into `reference`. A user-given covariance that is not SPD is
    /// rejected; a reference covariance that is not SPD is regularised with a growing diagonal
    /// jitter and reported in [`Kmp::warnings`].
    pub fn new(reference: &Reference, constraints: &Constraints, config: KmpConfig) -> Result<Kmp> {
        let mean = &reference.mean;
        let (o, n) = (mean.dim(), mean.len());
        if n < 2 {
            return Err(LfdError::Invalid(
                "a KMP reference needs at least 2 points".into(),
            ));
        }
        if n.saturating_mul(2 * o) > crate::linalg::MAX_DENSE_SYSTEM {
            return Err(LfdError::TooLarge {
                what: format!("the KMP system (2 x {o} x {n} reference points)"),
                size: n.saturating_mul(2 * o),
                limit: crate::linalg::MAX_DENSE_SYSTEM,
                hint: "KMP factors a dense matrix over every reference point's position and \
                       velocity; use fewer reference points"
                    .into(),
            });
        }
        if reference.covariances.len() != n {
            return Err(LfdError::dimension(
                "reference covariances",
                n,
                reference.covariances.len(),
            ));
        }
        if let DerivativeKernel::FiniteDifference { delta } = config.kernel
            && (delta.is_nan() || delta <= 0.0)
        {
            return Err(LfdError::Invalid(format!(
                "finite-difference delta {delta} must be > 0"
            )));
        }
        constraints.validate(o, mean.start_time(), mean.end_time())?;
        let grid = mean.times().to_vec();
        let mut warnings = Vec::new();
        let idx: Vec<usize> = (0..n).collect();
        let grid_step = (grid[n - 1] - grid[0]) / (n - 1) as f64;
        let mut times = Vec::with_capacity(idx.len() + constraints.via.len() + 2);
        let mut means = Vec::with_capacity(times.capacity());
        let mut covariances = Vec::with_capacity(times.capacity());
        let mut grid_index = Vec::with_capacity(times.capacity());
        for &i in &idx {
            let mut c = reference.covariances[i].clone();
            if c.shape() != (2 * o, 2 * o) {
                return Err(LfdError::dimension(
                    format!("reference covariance {i} (2·O x 2·O)"),
                    2 * o,
                    c.nrows(),
                ));
            }
            c = (&c + c.transpose()) * 0.5;
            let mut jitter = 1e-9 * (c.trace() / (2 * o) as f64).abs().max(1e-12);
            let mut tries = 0;
            while c.clone().cholesky().is_none() {
                if tries == 12 || !jitter.is_finite() {
                    return Err(LfdError::NotPositiveDefinite {
                        what: format!("reference covariance at t = {}", grid[i]),
                        hint: " even after diagonal regularisation".into(),
                    });
                }
                for k in 0..2 * o {
                    c[(k, k)] += jitter;
                }
                jitter *= 10.0;
                tries += 1;
            }
            if tries > 0 {
                warnings.push(format!(
                    "reference covariance at t = {:.4} was not positive definite; added {:.1e} to its diagonal",
                    grid[i],
                    jitter / 10.0
                ));
            }
            times.push(grid[i]);
            means.push(mean.point(i));
            covariances.push(c);
            grid_index.push(Some(i));
        }
        let mut desired: Vec<(f64, &Waypoint, String)> = Vec::new();
        if let Some(s) = &constraints.start {
            desired.push((grid[0], s, "start".into()));
        }
        for (i, v) in constraints.via.iter().enumerate() {
            desired.push((v.t, &v.point, format!("via-point {i}")));
        }
        if let Some(e) = &constraints.end {
            desired.push((grid[n - 1], e, "end".into()));
        }
        for (t, point, what) in desired {
            // The reference's own variances at the grid time nearest to `t` (clamped positive
            // so a degenerate reference still pins its points).
            let g = (((t - grid[0]) / grid_step).round().max(0.0) as usize).min(n - 1);
            let floor = 1e-12 * reference.covariances[g].diagonal().max().max(1e-300);
            let variances = reference.covariances[g].diagonal().map(|v| v.max(floor));
            let cov = point.covariance_or_default(&variances);
            check_spd(&cov, &format!("{what} covariance"))?;
            let (_, ref_vel) = mean.sample(t);
            let mu = point.mean(&ref_vel);
            let nearest = (0..idx.len())
                .min_by(|&a, &b| (times[a] - t).abs().total_cmp(&(times[b] - t).abs()))
                .expect("non-empty");
            if (times[nearest] - t).abs() < 0.5 * grid_step {
                if times[nearest] != t {
                    grid_index[nearest] = None;
                }
                times[nearest] = t;
                means[nearest] = mu;
                covariances[nearest] = cov;
            } else {
                times.push(t);
                means.push(mu);
                covariances.push(cov);
                grid_index.push(None);
            }
        }
        Ok(Kmp {
            config,
            o,
            grid,
            grid_step: (mean.end_time() - mean.start_time()) / (n - 1) as f64,
            times,
            means,
            smallest_variances: covariances
                .iter()
                .map(|c| c.symmetric_eigenvalues().min())
                .collect(),
            covariances,
            grid_index,
            warnings,
            constraints: constraints.clone(),
            solve: SolveOptions::default(),
        })
    }

    /// This KMP with its system solved under `options` (e.g. [`SolveOptions::DENSE`] to compare
    /// against the dense factor).
    pub fn with_solve_options(mut self, options: SolveOptions) -> Self {
        self.solve = options;
        self
    }

    /// The factor [`Kmp::predict`] uses at `theta`.
    pub fn solver_kind(&self, theta: Theta) -> Result<SolverKind> {
        theta.check(&self.config.bounds)?;
        let table = self.lag_table(theta.k_h);
        Ok(self.system_solve(theta, &table)?.kind())
    }

    /// `K + lambda·Sigma_hat` at `theta`, factored.
    fn system_solve(
        &self,
        theta: Theta,
        table: &Option<Vec<([f64; 4], [f64; 4])>>,
    ) -> Result<StructuredSolve> {
        let system = KmpSystem {
            kmp: self,
            theta,
            blocks: self.blocks(theta.k_h, table),
        };
        StructuredSolve::new(&system, self.solve, "KMP system K + lambda·Sigma_hat")
    }

    /// Messages about regularised covariances.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The desired points this KMP was built with.
    pub fn constraints(&self) -> &Constraints {
        &self.constraints
    }

    /// Number of training points (reference points kept plus appended desired points).
    pub fn training_len(&self) -> usize {
        self.times.len()
    }

    /// Times at which [`Kmp::predict`] evaluates the mean.
    pub fn grid(&self) -> &[f64] {
        &self.grid
    }

    /// Times of the predicted trajectory: the grid, with each grid time that a desired point
    /// replaced set to the desired point's time (always within half a grid step of it).
    pub fn output_times(&self) -> Vec<f64> {
        self.times[..self.grid.len()].to_vec()
    }

    /// Spacing of the prediction grid.
    pub fn grid_step(&self) -> f64 {
        self.grid_step
    }

    /// Kernel blocks at every lag of a uniform grid (`table[l]` is lag `(l - (n-1))·step`), so
    /// that grid-to-grid blocks cost a lookup instead of exponentials; `None` for other grids.
    fn lag_table(&self, k_h: f64) -> Option<Vec<([f64; 4], [f64; 4])>> {
        let n = self.grid.len();
        let uniform = self
            .grid
            .windows(2)
            .all(|w| ((w[1] - w[0]) - self.grid_step).abs() <= 1e-9 * self.grid_step);
        uniform.then(|| {
            (0..2 * n - 1)
                .map(|l| {
                    block(
                        self.config.kernel,
                        k_h,
                        (l as f64 - (n - 1) as f64) * self.grid_step,
                    )
                })
                .collect()
        })
    }

    /// Kernel blocks between training points `i` and `j`.
    fn blocks<'a>(
        &'a self,
        k_h: f64,
        table: &'a Option<Vec<([f64; 4], [f64; 4])>>,
    ) -> impl Fn(usize, usize) -> ([f64; 4], [f64; 4]) + 'a {
        let n = self.grid.len();
        move |i: usize, j: usize| match (table, self.grid_index[i], self.grid_index[j]) {
            (Some(table), Some(a), Some(b)) => table[a + n - 1 - b],
            _ => block(self.config.kernel, k_h, self.times[i] - self.times[j]),
        }
    }

    /// Predicts the mean trajectory on the reference grid.
    pub fn predict(&self, theta: Theta) -> Result<Trajectory> {
        Ok(self.solve(theta, false)?.0)
    }

    /// Predicts the mean and its exact derivatives with respect to `k_h` and `lambda`.
    pub fn predict_with_derivatives(&self, theta: Theta) -> Result<(Trajectory, ThetaDerivatives)> {
        let (t, d) = self.solve(theta, true)?;
        Ok((t, d.expect("derivatives were requested")))
    }

    fn solve(
        &self,
        theta: Theta,
        with_derivatives: bool,
    ) -> Result<(Trajectory, Option<ThetaDerivatives>)> {
        theta.check(&self.config.bounds)?;
        let table = self.lag_table(theta.k_h);
        let factor = self.system_solve(theta, &table)?;
        self.solve_with(theta, with_derivatives, &table, &factor)
    }

    /// [`Kmp::solve`] on a system already factored.
    fn solve_with(
        &self,
        theta: Theta,
        with_derivatives: bool,
        table: &Option<Vec<([f64; 4], [f64; 4])>>,
        factor: &StructuredSolve,
    ) -> Result<(Trajectory, Option<ThetaDerivatives>)> {
        let o = self.o;
        let w2 = 2 * o;
        let m = self.times.len();
        let size = m * w2;
        let blocks = self.blocks(theta.k_h, table);

        let mu = Mat::<f64>::from_fn(size, 1, |r, _| self.means[r / w2][r % w2]);
        let w = factor.solve(&mu);
        // The outputs are the first `n` training points (a desired point that replaced a grid
        // point is output at its own time), so `k* x = K x` there, and `A w = mu` gives
        // `K w = mu - lambda·Sigma w` without the `n x m` kernel product. Likewise
        // `K A^-1 r = r - lambda·Sigma A^-1 r` for the derivatives' solves.
        let out_times = self.output_times();
        let n = self.grid.len();
        // `scale · x` at the output points, one column a point
        let on_grid =
            |x: &Mat<f64>, scale: f64| DMatrix::from_fn(w2, n, |p, g| scale * x[(g * w2 + p, 0)]);
        let sigma_w = self.sigma_times(&w);
        let mean = on_grid(&mu, 1.0) - on_grid(&sigma_w, theta.lambda);
        let traj = split(&out_times, &mean, o)?;
        if !with_derivatives {
            return Ok((traj, None));
        }
        // dA/dk_h = dK, dA/dlambda = Sigma (block diagonal):
        // d_k = dK w - K A^-1 dK w = lambda·Sigma A^-1 dK w,
        // d_l = -K A^-1 Sigma w = lambda·Sigma A^-1 Sigma w - Sigma w
        let mut dw_k = Mat::<f64>::zeros(size, 1);
        self.apply_kernel_blocks(&blocks, w.col_as_slice(0), dw_k.col_as_slice_mut(0), true);
        factor.solve_in_place(&mut dw_k);
        let mut dw_l = sigma_w.clone();
        factor.solve_in_place(&mut dw_l);
        let d_k = on_grid(&self.sigma_times(&dw_k), theta.lambda);
        let d_l = on_grid(&self.sigma_times(&dw_l), theta.lambda) - on_grid(&sigma_w, 1.0);
        let tangent = |d: DMatrix<f64>| TrajectoryTangent {
            positions: d.rows(0, o).into_owned(),
            velocities: d.rows(o, o).into_owned(),
        };
        Ok((
            traj,
            Some(ThetaDerivatives {
                k_h: tangent(d_k),
                lambda: tangent(d_l),
            }),
        ))
    }

    /// Predicts the mean kept within `limits` (LC-KMP, see [`crate::constrained`]), with its
    /// exact `Theta` derivatives if `with_derivatives`. Limits that cannot hold with the desired
    /// points are refused naming them.
    pub fn predict_limited(
        &self,
        theta: Theta,
        limits: &Limits,
        with_derivatives: bool,
    ) -> Result<Limited> {
        theta.check(&self.config.bounds)?;
        let grid = &self.grid;
        limits.validate(self.o, grid[0], grid[grid.len() - 1], &self.constraints)?;
        let table = self.lag_table(theta.k_h);
        let factor = self.system_solve(theta, &table)?;
        let (base, derivatives) = self.solve_with(theta, with_derivatives, &table, &factor)?;
        let representers = KmpRepresenters {
            kmp: self,
            theta,
            table: &table,
            factor: &factor,
        };
        crate::constrained::enforce(&base, derivatives.as_ref(), limits, &representers, false)
    }

    /// `Sigma_hat x` (block diagonal, the reference's covariances) for every column of `x`.
    fn sigma_times(&self, x: &Mat<f64>) -> Mat<f64> {
        let w2 = 2 * self.o;
        Mat::from_fn(x.nrows(), x.ncols(), |r, c| {
            let (j, p) = (r / w2, r % w2);
            (0..w2)
                .map(|q| self.covariances[j][(p, q)] * x[(j * w2 + q, c)])
                .sum()
        })
    }

    /// KMP's predictive covariance at time `t`:
    /// `(N / lambda) (k(t, t) - k*(K + lambda·Sigma_hat)^-1 k*ᵀ)`, `2·O x 2·O`.
    pub fn predict_covariance(&self, theta: Theta, t: f64) -> Result<DMatrix<f64>> {
        theta.check(&self.config.bounds)?;
        let (o, w2, m) = (self.o, 2 * self.o, self.times.len());
        let size = m * w2;
        let table = self.lag_table(theta.k_h);
        let factor = self.system_solve(theta, &table)?;
        let kstar = Mat::<f64>::from_fn(size, w2, |r, c| {
            let (j, p) = (r / w2, r % w2);
            if p % o != c % o {
                return 0.0;
            }
            let (b, _) = block(self.config.kernel, theta.k_h, self.times[j] - t);
            b[2 * (p / o) + c / o]
        });
        let sol = factor.solve(&kstar);
        let (b0, _) = block(self.config.kernel, theta.k_h, 0.0);
        let scale = self.grid.len() as f64 / theta.lambda;
        Ok(DMatrix::from_fn(w2, w2, |p, q| {
            let prior = if p % o == q % o {
                b0[2 * (p / o) + q / o]
            } else {
                0.0
            };
            let quad: f64 = (0..size).map(|r| kstar[(r, p)] * sol[(r, q)]).sum();
            scale * (prior - quad)
        }))
    }
}

/// `K + lambda·Sigma_hat` over a KMP's training points, for [`StructuredSolve`].
struct KmpSystem<'a, B: Fn(usize, usize) -> ([f64; 4], [f64; 4])> {
    kmp: &'a Kmp,
    theta: Theta,
    blocks: B,
}

impl<B: Fn(usize, usize) -> ([f64; 4], [f64; 4])> KernelSystem for KmpSystem<'_, B> {
    fn points(&self) -> usize {
        self.kmp.times.len()
    }
    fn block_size(&self) -> usize {
        2 * self.kmp.o
    }
    fn coordinate(&self, i: usize) -> f64 {
        self.kmp.times[i]
    }
    fn kernel_block(&self, i: usize, j: usize, out: &mut [f64]) {
        let o = self.kmp.o;
        let w2 = 2 * o;
        let (v, _) = (self.blocks)(i, j);
        out.fill(0.0);
        for e in 0..o {
            out[e * w2 + e] = v[0];
            out[e * w2 + o + e] = v[1];
            out[(o + e) * w2 + e] = v[2];
            out[(o + e) * w2 + o + e] = v[3];
        }
    }
    fn apply_kernel(&self, x: &[f64], out: &mut [f64]) {
        self.kmp.apply_kernel_blocks(&self.blocks, x, out, false);
    }
    fn noise_smallest_eigenvalue(&self, i: usize, _block: &[f64]) -> f64 {
        self.theta.lambda * self.kmp.smallest_variances[i]
    }
    fn noise_block(&self, i: usize, out: &mut [f64]) {
        let c = &self.kmp.covariances[i];
        let w2 = c.nrows();
        for p in 0..w2 {
            for q in 0..w2 {
                out[p * w2 + q] = self.theta.lambda * c[(p, q)];
            }
        }
    }
    fn kernel_bound(&self, distance: f64) -> f64 {
        let k_h = self.theta.k_h;
        match self.kmp.config.kernel {
            // |k|, |∂k/∂b| = 2 k_h |d| k and |∂²k/∂a∂b| <= (2 k_h + 4 k_h² d²) k
            DerivativeKernel::Analytic => {
                let d = distance.abs();
                let scale = 1.0_f64
                    .max(2.0 * k_h * d)
                    .max(2.0 * k_h + 4.0 * k_h * k_h * d * d);
                scale * (-k_h * d * d).exp()
            }
            // differences of k at lags d and d ± delta over delta and delta²
            DerivativeKernel::FiniteDifference { delta } => {
                let d = (distance.abs() - delta).max(0.0);
                let scale = 1.0_f64.max(2.0 / delta).max(4.0 / (delta * delta));
                scale * (-k_h * d * d).exp()
            }
        }
    }
}

impl Kmp {
    /// `out = K x` (or `dK/dk_h x` with `derivative`) over the training points, block by block.
    fn apply_kernel_blocks(
        &self,
        blocks: &impl Fn(usize, usize) -> ([f64; 4], [f64; 4]),
        x: &[f64],
        out: &mut [f64],
        derivative: bool,
    ) {
        let (o, m) = (self.o, self.times.len());
        let w2 = 2 * o;
        out.fill(0.0);
        for i in 0..m {
            let row = &mut out[i * w2..(i + 1) * w2];
            for j in 0..m {
                let (v, dv) = blocks(i, j);
                let b = if derivative { dv } else { v };
                if b == [0.0; 4] {
                    continue;
                }
                let xj = &x[j * w2..(j + 1) * w2];
                for e in 0..o {
                    let (wp, wv) = (xj[e], xj[o + e]);
                    row[e] += b[0] * wp + b[1] * wv;
                    row[o + e] += b[2] * wp + b[3] * wv;
                }
            }
        }
    }
}

/// LC-KMP's representers: a row `c` (a functional of the output points) shifts the training
/// means by `Sigma_hat c`, so the outputs move by `K A^-1 Sigma_hat c = Sigma_hat c - lambda·
/// Sigma_hat A^-1 Sigma_hat c` (the outputs are training points).
struct KmpRepresenters<'a> {
    kmp: &'a Kmp,
    theta: Theta,
    table: &'a Option<Vec<([f64; 4], [f64; 4])>>,
    factor: &'a StructuredSolve,
}

impl Representers for KmpRepresenters<'_> {
    fn corrections(&self, rows: &[Row], derivatives: bool) -> Result<Vec<Correction>> {
        let kmp = self.kmp;
        let (o, w2, n) = (kmp.o, 2 * kmp.o, kmp.grid.len());
        let size = kmp.times.len() * w2;
        let lambda = self.theta.lambda;
        let mut c = Mat::<f64>::zeros(size, rows.len());
        for (k, r) in rows.iter().enumerate() {
            for d in 0..o {
                c[(r.sample * w2 + d, k)] += r.weights[0] * r.normal[d];
                c[(r.sample * w2 + o + d, k)] += r.weights[1] * r.normal[d];
                c[(r.next * w2 + d, k)] += r.weights[2] * r.normal[d];
                c[(r.next * w2 + o + d, k)] += r.weights[3] * r.normal[d];
            }
        }
        let sigma_c = kmp.sigma_times(&c);
        let v = self.factor.solve(&sigma_c);
        let sigma_v = kmp.sigma_times(&v);
        // outputs of column `k` of `x`, scaled
        let split = |x: &Mat<f64>, k: usize, scale: f64| {
            (
                DMatrix::from_fn(o, n, |d, g| scale * x[(g * w2 + d, k)]),
                DMatrix::from_fn(o, n, |d, g| scale * x[(g * w2 + o + d, k)]),
            )
        };
        let extra = if derivatives {
            // d/dlambda = -Sigma v + lambda·Sigma A^-1 Sigma v; d/dk_h = lambda·Sigma A^-1 dK v
            let mut dk_v = Mat::<f64>::zeros(size, rows.len());
            let blocks = kmp.blocks(self.theta.k_h, self.table);
            for k in 0..rows.len() {
                kmp.apply_kernel_blocks(&blocks, v.col_as_slice(k), dk_v.col_as_slice_mut(k), true);
            }
            let mut a_sigma_v = sigma_v.clone();
            self.factor.solve_in_place(&mut a_sigma_v);
            self.factor.solve_in_place(&mut dk_v);
            Some((kmp.sigma_times(&dk_v), kmp.sigma_times(&a_sigma_v)))
        } else {
            None
        };
        Ok((0..rows.len())
            .map(|k| {
                let (pc, vc) = split(&sigma_c, k, 1.0);
                let (ps, vs) = split(&sigma_v, k, lambda);
                let derivatives = extra.as_ref().map(|(dk, dl)| {
                    let (pk, vk) = split(dk, k, lambda);
                    let (pl, vl) = split(dl, k, lambda);
                    let (p1, v1) = split(&sigma_v, k, 1.0);
                    [
                        TrajectoryTangent {
                            positions: pk,
                            velocities: vk,
                        },
                        TrajectoryTangent {
                            positions: pl - p1,
                            velocities: vl - v1,
                        },
                    ]
                });
                Correction {
                    positions: pc - ps,
                    velocities: vc - vs,
                    derivatives,
                }
            })
            .collect())
    }
}

fn split(times: &[f64], stacked: &DMatrix<f64>, o: usize) -> Result<Trajectory> {
    Trajectory::new(
        times.to_vec(),
        stacked.rows(0, o).into_owned(),
        stacked.rows(o, o).into_owned(),
    )
}
