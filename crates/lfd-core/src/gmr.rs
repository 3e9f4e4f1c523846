//! Gaussian mixture regression on time: the reference `{t_n, mu_hat_n, Sigma_hat_n}` that KMP
//! adapts, from a [`Gmm`] over `[t, outputs…]` (time is the first coordinate).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::error::{LfdError, Result};
use crate::gmm::Gmm;
use crate::trajectory::Trajectory;

/// A probabilistic reference trajectory: mean points and their covariances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// Mean trajectory (positions and velocities) at the query times.
    pub mean: Trajectory,
    /// `Sigma_hat_n`, `2·O x 2·O` each, over `[position; velocity]`.
    pub covariances: Vec<DMatrix<f64>>,
}

/// Conditions `gmm` on time at each of `times`.
pub fn regress(gmm: &Gmm, times: &[f64]) -> Result<Reference> {
    let d = gmm.dim();
    if d < 3 || !(d - 1).is_multiple_of(2) {
        return Err(LfdError::Invalid(format!(
            "GMR on time needs a GMM over [t, position, velocity] (D = 1 + 2·O), got D = {d}"
        )));
    }
    let o = (d - 1) / 2;
    let kc = gmm.weights.len();
    let n = times.len();
    // per component: input variance, regression gain Sigma_ot / Sigma_tt, conditional covariance
    let mut gains = Vec::with_capacity(kc);
    let mut cond = Vec::with_capacity(kc);
    for k in 0..kc {
        let c = &gmm.covariances[k];
        let stt = c[(0, 0)];
        if stt.is_nan() || stt <= 0.0 {
            return Err(LfdError::NotPositiveDefinite {
                what: format!("GMM component {k} time variance"),
                hint: String::new(),
            });
        }
        let sot = c.view((1, 0), (2 * o, 1)).into_owned();
        let soo = c.view((1, 1), (2 * o, 2 * o)).into_owned();
        gains.push(&sot / stt);
        cond.push(soo - &sot * sot.transpose() / stt);
    }
    let q = 2 * o;
    let mut pos = DMatrix::zeros(o, n);
    let mut vel = DMatrix::zeros(o, n);
    let mut covariances = Vec::with_capacity(n);
    // log h_k(t) = log w_k - (dt²/stt + log stt)/2, up to a shared constant; then h_k itself
    let mut logh = vec![0.0; kc];
    let log_weights: Vec<f64> = gmm
        .weights
        .iter()
        .map(|w| w.max(f64::MIN_POSITIVE).ln())
        .collect();
    let log_stt: Vec<f64> = gmm.covariances.iter().map(|c| c[(0, 0)].ln()).collect();
    let (mut mean, mut mk, mut second) = (vec![0.0; q], vec![0.0; q], vec![0.0; q * q]);
    for (j, &t) in times.iter().enumerate() {
        for k in 0..kc {
            let stt = gmm.covariances[k][(0, 0)];
            let dt = t - gmm.means[k][0];
            logh[k] = log_weights[k] - 0.5 * (dt * dt / stt + log_stt[k]);
        }
        let m = logh.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        logh.iter_mut().for_each(|l| *l = (*l - m).exp());
        let s: f64 = logh.iter().sum();
        mean.fill(0.0);
        second.fill(0.0);
        for k in 0..kc {
            let h = logh[k] / s;
            let dt = t - gmm.means[k][0];
            for (a, v) in mk.iter_mut().enumerate() {
                *v = gmm.means[k][1 + a] + gains[k][a] * dt;
            }
            // Sigma_hat += h·(Sigma_k|t + m_k m_kᵀ), mean += h·m_k
            for a in 0..q {
                for b in 0..q {
                    second[b * q + a] += (cond[k][(a, b)] + mk[a] * mk[b]) * h;
                }
                mean[a] += mk[a] * h;
            }
        }
        let cov = DMatrix::from_fn(q, q, |a, b| {
            let upper = second[b * q + a] - mean[a] * mean[b];
            let lower = second[a * q + b] - mean[b] * mean[a];
            (upper + lower) * 0.5
        });
        for i in 0..o {
            pos[(i, j)] = mean[i];
            vel[(i, j)] = mean[o + i];
        }
        covariances.push(cov);
    }
    Ok(Reference {
        mean: Trajectory::new(times.to_vec(), pos, vel)?,
        covariances,
    })
}

impl Reference {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.mean.len()
    }

    /// True when the reference has no points.
    pub fn is_empty(&self) -> bool {
        self.mean.is_empty()
    }
}

/// The default number of reference points: 400 (the reference KMP code's dt = 0.005 over 2 s).
pub const DEFAULT_REFERENCE_POINTS: usize = 400;

/// `n` reference times ending at the demonstrations' last time and spaced by
/// `duration / n`, where the clock starts at 0 when the first sample lies within 5 % of the
/// duration from 0 (as in the letters data, sampled at 0.01 … 2.0 s: the grid is 0.005 … 2.0 s),
/// and at the first sample otherwise.
pub fn reference_times(demos: &[Trajectory], n: usize) -> Result<Vec<f64>> {
    if demos.is_empty() || n < 2 {
        return Err(LfdError::Invalid(
            "a reference needs demonstrations and at least 2 points".into(),
        ));
    }
    let t0 = demos
        .iter()
        .map(|d| d.start_time())
        .fold(f64::INFINITY, f64::min);
    let t1 = demos
        .iter()
        .map(|d| d.end_time())
        .fold(f64::NEG_INFINITY, f64::max);
    let clock = if t0 >= 0.0 && t0 <= 0.05 * (t1 - t0) {
        0.0
    } else {
        t0
    };
    let dt = (t1 - clock) / n as f64;
    Ok((1..=n).map(|i| clock + dt * i as f64).collect())
}

/// GMM on the demonstrations, then GMR at [`reference_times`].
pub fn reference_from_demos(
    demos: &[Trajectory],
    config: &crate::gmm::GmmConfig,
    n: usize,
) -> Result<Reference> {
    let gmm = Gmm::fit_demos(demos, config)?;
    regress(&gmm, &reference_times(demos, n)?)
}
