//! Gaussian mixture model fitted by expectation-maximisation.
//!
//! Time-based initialisation (the data are split into `K` equal time bins, the usual choice for
//! trajectories) or seeded random responsibilities; a diagonal regulariser added to every
//! covariance; EM stops when the mean log-likelihood improves by less than `tolerance`.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{LfdError, Result, ensure_finite};
use crate::trajectory::Trajectory;

/// How EM starts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum GmmInit {
    /// Split by the first coordinate (time) into equal bins.
    TimeBased,
    /// Random responsibilities from a seed.
    Random {
        /// Seed.
        seed: u64,
    },
}

/// Builder-style EM settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GmmConfig {
    /// Number of components (default 8).
    pub components: usize,
    /// Added to every covariance's diagonal (default 1e-6).
    pub regularisation: f64,
    /// Stop when the mean log-likelihood per point changes by less than this (default 1e-4).
    pub tolerance: f64,
    /// Upper bound on EM iterations (default 300).
    pub max_iterations: usize,
    /// Initialisation (default time-based).
    pub init: GmmInit,
}

impl Default for GmmConfig {
    fn default() -> Self {
        GmmConfig {
            components: 8,
            regularisation: 1e-6,
            tolerance: 1e-4,
            max_iterations: 300,
            init: GmmInit::TimeBased,
        }
    }
}

impl GmmConfig {
    /// Sets the number of components.
    pub fn components(mut self, k: usize) -> Self {
        self.components = k;
        self
    }

    /// Sets the diagonal regulariser.
    pub fn regularisation(mut self, r: f64) -> Self {
        self.regularisation = r;
        self
    }

    /// Sets the initialisation.
    pub fn init(mut self, init: GmmInit) -> Self {
        self.init = init;
        self
    }
}

/// A fitted mixture over `D`-dimensional points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gmm {
    /// Mixing weights, summing to 1.
    pub weights: Vec<f64>,
    /// Component means.
    pub means: Vec<DVector<f64>>,
    /// Component covariances.
    pub covariances: Vec<DMatrix<f64>>,
    /// EM iterations run.
    pub iterations: usize,
    /// Final mean log-likelihood per point.
    pub log_likelihood: f64,
    /// Whether the tolerance was met before `max_iterations`.
    pub converged: bool,
}

/// `[t, x_1..x_O, v_1..v_O]` of every sample of every demonstration, row-major (`P x D`).
pub fn stack_demos(demos: &[Trajectory]) -> Result<(Vec<f64>, usize)> {
    let first = demos
        .first()
        .ok_or_else(|| LfdError::Invalid("a GMM needs at least one demonstration".into()))?;
    let o = first.dim();
    let d = 1 + 2 * o;
    let mut data = Vec::new();
    for (i, demo) in demos.iter().enumerate() {
        if demo.dim() != o {
            return Err(LfdError::dimension(
                format!("dimension of demonstration {i}"),
                o,
                demo.dim(),
            ));
        }
        for k in 0..demo.len() {
            data.push(demo.times()[k]);
            data.extend(demo.positions().column(k).iter());
            data.extend(demo.velocities().column(k).iter());
        }
    }
    Ok((data, d))
}

struct Component {
    /// Lower Cholesky factor, row-major `D x D`.
    chol: Vec<f64>,
    /// `1 / L_ii`.
    inv_diag: Vec<f64>,
    log_norm: f64,
}

fn factor(cov: &DMatrix<f64>, log_weight: f64, k: usize) -> Result<Component> {
    let d = cov.nrows();
    let ch = cov
        .clone()
        .cholesky()
        .ok_or_else(|| LfdError::NotPositiveDefinite {
            what: format!("GMM component {k} covariance"),
            hint: " (raise the regularisation or use fewer components)".into(),
        })?;
    let l = ch.l();
    let log_det: f64 = 2.0 * (0..d).map(|i| l[(i, i)].ln()).sum::<f64>();
    let chol = (0..d)
        .flat_map(|i| (0..d).map(move |j| (i, j)))
        .map(|(i, j)| l[(i, j)])
        .collect();
    Ok(Component {
        inv_diag: (0..d).map(|i| 1.0 / l[(i, i)]).collect(),
        chol,
        log_norm: log_weight - 0.5 * (d as f64 * (2.0 * std::f64::consts::PI).ln() + log_det),
    })
}

/// Points a component's densities are evaluated over at once: enough independent chains to hide
/// the latency of the triangular solve, few enough to stay in registers.
const LANES: usize = 8;

/// The data by coordinate (`D` rows of `P` values, each padded to a multiple of [`LANES`]), so
/// that one component's densities over [`LANES`] points run side by side.
struct Columns {
    d: usize,
    padded: usize,
    values: Vec<f64>,
}

impl Columns {
    fn new(data: &[f64], d: usize) -> Columns {
        let p = data.len() / d;
        let padded = p.div_ceil(LANES) * LANES;
        let mut values = vec![0.0; d * padded];
        for (i, x) in data.chunks_exact(d).enumerate() {
            for (a, v) in x.iter().enumerate() {
                values[a * padded + i] = *v;
            }
        }
        Columns { d, padded, values }
    }
}

/// The data as EM reads them: by coordinate for the E-step, and for the M-step one row of
/// sufficient statistics per point, `[1, x, x_a x_b (a >= b)]` padded with zeros to a multiple
/// of [`LANES`] so its sums have no remainder loop (fixed over the iterations, so formed once).
struct Points {
    p: usize,
    d: usize,
    /// Length of a statistics row after padding.
    width: usize,
    statistics: Vec<f64>,
    columns: Columns,
}

impl Points {
    fn new(data: &[f64], d: usize) -> Points {
        let p = data.len() / d;
        let width = (1 + d + d * (d + 1) / 2).div_ceil(LANES) * LANES;
        let mut statistics = Vec::with_capacity(p * width);
        for x in data.chunks_exact(d) {
            let start = statistics.len();
            statistics.push(1.0);
            statistics.extend_from_slice(x);
            for a in 0..d {
                statistics.extend((0..=a).map(|b| x[a] * x[b]));
            }
            statistics.resize(start + width, 0.0);
        }
        Points {
            p,
            d,
            width,
            statistics,
            columns: Columns::new(data, d),
        }
    }
}

impl Component {
    /// `log w_k + log N(x | mu_k, Sigma_k)` for every point of `columns` (padding included),
    /// into `out`; per point the same operations in the same order as one point at a time.
    #[inline(always)]
    fn log_densities(
        &self,
        mean: &[f64],
        columns: &Columns,
        z: &mut [[f64; LANES]],
        out: &mut [f64],
    ) {
        let (d, padded) = (columns.d, columns.padded);
        for start in (0..padded).step_by(LANES) {
            let mut q = [0.0; LANES];
            for i in 0..d {
                let x = &columns.values[i * padded + start..i * padded + start + LANES];
                let mut s = [0.0; LANES];
                for l in 0..LANES {
                    s[l] = x[l] - mean[i];
                }
                for j in 0..i {
                    let lij = self.chol[i * d + j];
                    for l in 0..LANES {
                        s[l] -= lij * z[j][l];
                    }
                }
                for l in 0..LANES {
                    z[i][l] = s[l] * self.inv_diag[i];
                    q[l] += z[i][l] * z[i][l];
                }
            }
            for l in 0..LANES {
                out[start + l] = self.log_norm - 0.5 * q[l];
            }
        }
    }
}

/// Defines `$name` running the `#[inline(always)]` kernel `$lanes` compiled for AVX where the
/// CPU has it: the same operations (no fused multiply-adds), so the same numbers, twice as wide
/// as the SSE2 baseline.
macro_rules! with_avx {
    ($(#[$doc:meta])* fn $name:ident = $lanes:ident / $avx:ident ($($arg:ident: $ty:ty),*)) => {
        $(#[$doc])*
        fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: the CPU has AVX, checked just above.
                unsafe { $avx($($arg),*) };
                return;
            }
            $lanes($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx")]
        unsafe fn $avx($($arg: $ty),*) {
            $lanes($($arg),*)
        }
    };
}

with_avx! {
    /// One component's log densities over every point (see [`Component::log_densities`]).
    fn log_densities = log_densities_lanes / log_densities_avx(
        component: &Component, mean: &[f64], columns: &Columns, z: &mut [[f64; LANES]], out: &mut [f64]
    )
}

with_avx! {
    /// `Σ_i r_ik · statistics_i` for every component (see [`sum_statistics_lanes`]).
    fn sum_statistics = sum_statistics_lanes / sum_statistics_avx(
        points: &Points, resp: &[f64], sums: &mut [f64]
    )
}

#[inline(always)]
fn log_densities_lanes(
    component: &Component,
    mean: &[f64],
    columns: &Columns,
    z: &mut [[f64; LANES]],
    out: &mut [f64],
) {
    component.log_densities(mean, columns, z, out);
}

/// `Σ_i r_ik · statistics_i` for every component `k` over the points in order, into `sums`
/// (`K` rows of the statistics' width). A point's row is read once for all components; a zero
/// responsibility (EM's far components underflow to exactly 0) would add `+0`, which leaves a
/// sum unchanged, so it is skipped.
#[inline(always)]
fn sum_statistics_lanes(points: &Points, resp: &[f64], sums: &mut [f64]) {
    let width = points.width;
    let kc = sums.len() / width;
    sums.fill(0.0);
    for (row, r_i) in points
        .statistics
        .chunks_exact(width)
        .zip(resp.chunks_exact(kc))
    {
        for (acc, &r) in sums.chunks_exact_mut(width).zip(r_i) {
            if r == 0.0 {
                continue;
            }
            for (a, v) in acc.iter_mut().zip(row) {
                *a += r * v;
            }
        }
    }
}

/// Below this, `exp` is exactly 0 in f64 (the smallest subnormal is `exp(-744.44)`), so the call
/// and its underflow path are skipped without changing a bit.
const EXP_UNDERFLOW: f64 = -746.0;

impl Gmm {
    /// Fits a mixture to `P` points of dimension `d`, given row-major.
    pub fn fit(data: &[f64], d: usize, config: &GmmConfig) -> Result<Gmm> {
        let kc = config.components;
        if d == 0 || !data.len().is_multiple_of(d) {
            return Err(LfdError::Invalid(format!(
                "GMM data of {} values is not a multiple of D = {d}",
                data.len()
            )));
        }
        let p = data.len() / d;
        if kc == 0 {
            return Err(LfdError::Invalid(
                "a GMM needs at least one component".into(),
            ));
        }
        if p < kc * 2 {
            return Err(LfdError::Invalid(format!(
                "{p} points are too few for {kc} GMM components"
            )));
        }
        if config.regularisation.is_nan() || config.regularisation < 0.0 {
            return Err(LfdError::Invalid("GMM regularisation must be >= 0".into()));
        }
        ensure_finite("GMM data", data)?;
        let mut resp = vec![0.0; p * kc];
        match config.init {
            GmmInit::TimeBased => {
                let (lo, hi) = (0..p).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), i| {
                    (lo.min(data[i * d]), hi.max(data[i * d]))
                });
                let width = (hi - lo).max(f64::MIN_POSITIVE);
                for i in 0..p {
                    let b = (((data[i * d] - lo) / width) * kc as f64).floor() as usize;
                    resp[i * kc + b.min(kc - 1)] = 1.0;
                }
            }
            GmmInit::Random { seed } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                for i in 0..p {
                    let row = &mut resp[i * kc..(i + 1) * kc];
                    row.iter_mut().for_each(|r| *r = rng.random_range(0.0..1.0));
                    let s: f64 = row.iter().sum();
                    row.iter_mut().for_each(|r| *r /= s);
                }
            }
        }
        let mut gmm = Gmm {
            weights: vec![0.0; kc],
            means: vec![DVector::zeros(d); kc],
            covariances: vec![DMatrix::zeros(d, d); kc],
            iterations: 0,
            log_likelihood: f64::NEG_INFINITY,
            converged: false,
        };
        let points = Points::new(data, d);
        let mut z = vec![[0.0; LANES]; d];
        let mut logp = vec![0.0; kc * points.columns.padded];
        loop {
            gmm.m_step(&points, &resp, config.regularisation);
            if gmm.iterations >= config.max_iterations {
                break;
            }
            // E-step: densities component by component over all points, then per point
            let comps = gmm.components()?;
            let padded = points.columns.padded;
            for (k, c) in comps.iter().enumerate() {
                let out = &mut logp[k * padded..(k + 1) * padded];
                log_densities(c, gmm.means[k].as_slice(), &points.columns, &mut z, out);
            }
            let mut total = 0.0;
            for i in 0..p {
                let m = (0..kc)
                    .map(|k| logp[k * padded + i])
                    .fold(f64::NEG_INFINITY, f64::max);
                let row = &mut resp[i * kc..(i + 1) * kc];
                let mut s = 0.0;
                for (k, r) in row.iter_mut().enumerate() {
                    let e = logp[k * padded + i] - m;
                    *r = if e < EXP_UNDERFLOW { 0.0 } else { e.exp() };
                    s += *r;
                }
                row.iter_mut().for_each(|r| *r /= s);
                total += m + s.ln();
            }
            gmm.iterations += 1;
            let ll = total / p as f64;
            if !ll.is_finite() {
                return Err(LfdError::Invalid(
                    "GMM log-likelihood became non-finite; raise the regularisation".into(),
                ));
            }
            let improvement = ll - gmm.log_likelihood;
            gmm.log_likelihood = ll;
            if improvement.abs() < config.tolerance {
                gmm.m_step(&points, &resp, config.regularisation);
                gmm.converged = true;
                break;
            }
        }
        Ok(gmm)
    }

    /// Fits a mixture to `[t, position, velocity]` of the demonstrations.
    pub fn fit_demos(demos: &[Trajectory], config: &GmmConfig) -> Result<Gmm> {
        let (data, d) = stack_demos(demos)?;
        Gmm::fit(&data, d, config)
    }

    fn components(&self) -> Result<Vec<Component>> {
        (0..self.weights.len())
            .map(|k| {
                factor(
                    &self.covariances[k],
                    self.weights[k].max(f64::MIN_POSITIVE).ln(),
                    k,
                )
            })
            .collect()
    }

    /// Weights, means and covariances from responsibilities (`P x K`, point-major), component by
    /// component: `Sigma_k = Σ r x xᵀ / N_k - mu_k mu_kᵀ + reg·I` (the data here are O(10–100)
    /// with O(1) spreads, far from the cancellation this form can suffer).
    fn m_step(&mut self, points: &Points, resp: &[f64], reg: f64) {
        let kc = self.weights.len();
        let (p, d) = (points.p, points.d);
        let width = points.width;
        let mut all_sums = vec![0.0; kc * width];
        sum_statistics(points, resp, &mut all_sums);
        for (k, sums) in all_sums.chunks_exact(width).enumerate() {
            let nk = sums[0];
            let n = nk.max(1e-300);
            let mean: Vec<f64> = sums[1..=d].iter().map(|s| s / n).collect();
            let second = &sums[1 + d..];
            let c = &mut self.covariances[k];
            let mut idx = 0;
            for a in 0..d {
                for b in 0..=a {
                    let v = second[idx] / n - mean[a] * mean[b];
                    c[(a, b)] = v;
                    c[(b, a)] = v;
                    idx += 1;
                }
                c[(a, a)] += reg;
            }
            self.means[k] = DVector::from_vec(mean);
            self.weights[k] = nk / p as f64;
        }
    }

    /// Dimension `D`.
    pub fn dim(&self) -> usize {
        self.means.first().map_or(0, |m| m.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_two_separated_clusters() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut data = Vec::new();
        for i in 0..400 {
            let (t, c) = if i < 200 { (0.0, -5.0) } else { (1.0, 5.0) };
            data.push(t + rng.random_range(-0.1..0.1));
            data.push(c + rng.random_range(-1.0..1.0));
        }
        let g = Gmm::fit(&data, 2, &GmmConfig::default().components(2)).unwrap();
        assert!(g.converged);
        let mut m: Vec<f64> = g.means.iter().map(|m| m[1]).collect();
        m.sort_by(f64::total_cmp);
        assert!(
            (m[0] + 5.0).abs() < 0.2 && (m[1] - 5.0).abs() < 0.2,
            "{m:?}"
        );
        assert!((g.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn seeded_random_init_is_reproducible() {
        let data: Vec<f64> = (0..300).map(|i| ((i * 7919) % 101) as f64 / 10.0).collect();
        let cfg = GmmConfig::default()
            .components(3)
            .init(GmmInit::Random { seed: 9 });
        assert_eq!(
            Gmm::fit(&data, 3, &cfg).unwrap(),
            Gmm::fit(&data, 3, &cfg).unwrap()
        );
    }

    #[test]
    fn wide_kernels_give_the_baseline_numbers() {
        let (data, d) = stack_demos(&crate::letters::letter_demos('S', 3, 2).unwrap()).unwrap();
        let points = Points::new(&data, d);
        let gmm = Gmm::fit(&data, d, &GmmConfig::default().components(5)).unwrap();
        let comps = gmm.components().unwrap();
        let padded = points.columns.padded;
        let mut z = vec![[0.0; LANES]; d];
        let (mut wide, mut baseline) = (vec![0.0; padded], vec![0.0; padded]);
        log_densities(
            &comps[2],
            gmm.means[2].as_slice(),
            &points.columns,
            &mut z,
            &mut wide,
        );
        log_densities_lanes(
            &comps[2],
            gmm.means[2].as_slice(),
            &points.columns,
            &mut z,
            &mut baseline,
        );
        assert_eq!(wide, baseline);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let resp: Vec<f64> = (0..points.p * 5)
            .map(|_| {
                if rng.random_bool(0.4) {
                    0.0
                } else {
                    rng.random_range(0.0..1.0)
                }
            })
            .collect();
        let (mut wide, mut baseline) = (vec![0.0; 5 * points.width], vec![0.0; 5 * points.width]);
        sum_statistics(&points, &resp, &mut wide);
        sum_statistics_lanes(&points, &resp, &mut baseline);
        assert_eq!(wide, baseline);
        // and the sums are the sums: component 3's weight total and first coordinate
        let r3 = || (0..points.p).map(|i| resp[i * 5 + 3]);
        let total: f64 = r3().sum();
        let first: f64 = r3().zip(data.chunks_exact(d)).map(|(r, x)| r * x[0]).sum();
        assert_eq!(wide[3 * points.width], total);
        assert_eq!(wide[3 * points.width + 1], first);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(Gmm::fit(&[1.0, 2.0, 3.0], 2, &GmmConfig::default()).is_err());
        assert!(Gmm::fit(&[0.0; 10], 1, &GmmConfig::default()).is_err());
        let mut d = vec![0.5; 100];
        d[7] = f64::NAN;
        assert!(matches!(
            Gmm::fit(&d, 2, &GmmConfig::default().components(2)),
            Err(LfdError::NonFinite { .. })
        ));
    }
}
