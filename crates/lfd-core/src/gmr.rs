//! Gaussian mixture regression on time: the reference `{t_n, mu_hat_n, Sigma_hat_n}` that KMP
//! adapts, from a [`Gmm`] over `[t, outputs…]` (time is the first coordinate).

use nalgebra::{DMatrix, DVector};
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
    let mut pos = DMatrix::zeros(o, n);
    let mut vel = DMatrix::zeros(o, n);
    let mut covariances = Vec::with_capacity(n);
    let mut logh = vec![0.0; kc];
    for (j, &t) in times.iter().enumerate() {
        for k in 0..kc {
            let stt = gmm.covariances[k][(0, 0)];
            let dt = t - gmm.means[k][0];
            logh[k] = gmm.weights[k].max(f64::MIN_POSITIVE).ln() - 0.5 * (dt * dt / stt + stt.ln());
        }
        let m = logh.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let s: f64 = logh.iter().map(|l| (l - m).exp()).sum();
        let mut mean = DVector::zeros(2 * o);
        let mut second = DMatrix::zeros(2 * o, 2 * o);
        for k in 0..kc {
            let h = (logh[k] - m).exp() / s;
            let mk = gmm.means[k].rows(1, 2 * o) + &gains[k] * (t - gmm.means[k][0]);
            second += (&cond[k] + &mk * mk.transpose()) * h;
            mean += mk * h;
        }
        let mut cov = second - &mean * mean.transpose();
        cov = (&cov + cov.transpose()) * 0.5;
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
