//! The demonstration's frame: every trajectory the encoder sees is resampled to `N` points and
//! expressed relative to the *demo's* centre, scale and duration, so the same similarity
//! transform (translation and uniform scale) applied to demo and adapted trajectory leaves the
//! learned cost unchanged, and units (cm or m) do not matter.

use lfd_core::Trajectory;
use lfd_core::trajectory::{central_differences, central_differences_adjoint};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SiameseError};

/// Velocities are multiplied by this after normalisation so that positions and velocities have
/// comparable magnitudes (a letter traced in unit time has speeds of about 3–5 of its radii).
pub const VELOCITY_WEIGHT: f64 = 0.25;

/// Centre, scale and duration of a demonstration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemoFrame {
    /// Mean position of the demo.
    pub centre: DVector<f64>,
    /// RMS distance of the demo's positions from `centre`.
    pub scale: f64,
    /// The demo's duration in seconds.
    pub duration: f64,
}

impl DemoFrame {
    /// The frame of `demo`.
    pub fn of(demo: &Trajectory) -> Result<Self> {
        let centre = demo.positions().column_mean();
        let scale = demo.rms_radius();
        if !(scale.is_finite() && scale > 0.0) || demo.duration() <= 0.0 {
            return Err(SiameseError::Invalid(
                "a demonstration must move and last longer than 0 s to define a frame".into(),
            ));
        }
        Ok(DemoFrame {
            centre,
            scale,
            duration: demo.duration(),
        })
    }

    /// `trajectory` resampled to `n` points in this frame: a `2·O x n` row-major buffer,
    /// positions then velocities, as the encoder's input channels. The velocities are always the
    /// positions' central differences, never the trajectory's own velocity channel: KMP predicts
    /// velocities separately from positions, and where it meets a desired point with a
    /// one-sample spike its velocities stay smooth (a metric reading them scored such a spiky G
    /// at L = 0.13 against 6.3 for a smooth one). Each output point averages
    /// the input samples nearest to it (linear interpolation where none is), so a narrow spike in
    /// a finely sampled trajectory still shows instead of falling between output points.
    pub fn encode(&self, trajectory: &Trajectory, n: usize) -> Result<Vec<f32>> {
        if trajectory.dim() != self.centre.len() {
            return Err(SiameseError::Invalid(format!(
                "trajectory has dimension {} but the demo frame {}",
                trajectory.dim(),
                self.centre.len()
            )));
        }
        if n < 2 || trajectory.len() < 2 {
            return Err(SiameseError::Invalid(
                "encoding needs at least 2 points in and out".into(),
            ));
        }
        let o = trajectory.dim();
        let vscale = VELOCITY_WEIGHT * self.duration / self.scale;
        let p = trajectory.positions();
        let v = central_differences(trajectory.times(), p);
        let mut out = vec![0.0f32; 2 * o * n];
        for (k, src) in sources(trajectory.times(), n).iter().enumerate() {
            for d in 0..o {
                let (pk, vk) = match src {
                    Source::Average(idx) => {
                        let w = 1.0 / idx.len() as f64;
                        (
                            idx.iter().map(|&i| p[(d, i)]).sum::<f64>() * w,
                            idx.iter().map(|&i| v[(d, i)]).sum::<f64>() * w,
                        )
                    }
                    Source::Lerp(i, j, w) => (
                        p[(d, *i)] * (1.0 - w) + p[(d, *j)] * w,
                        v[(d, *i)] * (1.0 - w) + v[(d, *j)] * w,
                    ),
                };
                out[d * n + k] = ((pk - self.centre[d]) / self.scale) as f32;
                out[(o + d) * n + k] = (vk * vscale) as f32;
            }
        }
        Ok(out)
    }

    /// Chain rule for [`DemoFrame::encode`]: maps a gradient with respect to the encoded input
    /// (`2·O x n`) back to the positions of `trajectory` (`O x N`; the velocities it encodes are
    /// the positions' differences, so they carry no gradient of their own).
    pub fn pull_back(
        &self,
        trajectory: &Trajectory,
        n: usize,
        grad: &[f32],
    ) -> nalgebra::DMatrix<f64> {
        let (o, m) = (trajectory.dim(), trajectory.len());
        let mut gp = nalgebra::DMatrix::zeros(o, m);
        let mut gv = nalgebra::DMatrix::zeros(o, m);
        let vscale = VELOCITY_WEIGHT * self.duration / self.scale;
        for (k, src) in sources(trajectory.times(), n).iter().enumerate() {
            for d in 0..o {
                let g_p = grad[d * n + k] as f64 / self.scale;
                let g_v = grad[(o + d) * n + k] as f64 * vscale;
                match src {
                    Source::Average(idx) => {
                        let w = 1.0 / idx.len() as f64;
                        for &i in idx {
                            gp[(d, i)] += g_p * w;
                            gv[(d, i)] += g_v * w;
                        }
                    }
                    Source::Lerp(i, j, w) => {
                        gp[(d, *i)] += g_p * (1.0 - w);
                        gp[(d, *j)] += g_p * w;
                        gv[(d, *i)] += g_v * (1.0 - w);
                        gv[(d, *j)] += g_v * w;
                    }
                }
            }
        }
        gp + central_differences_adjoint(trajectory.times(), &gv)
    }
}

/// Where an encoded point's value comes from.
enum Source {
    /// The mean of these input samples.
    Average(Vec<usize>),
    /// `(1 - w) x_i + w x_j`.
    Lerp(usize, usize, f64),
}

/// Assigns every input sample to the nearest of `n` equally spaced output times; outputs with no
/// sample interpolate linearly.
fn sources(times: &[f64], n: usize) -> Vec<Source> {
    let m = times.len();
    let (t0, t1) = (times[0], times[m - 1]);
    let span = (t1 - t0).max(f64::MIN_POSITIVE);
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, &t) in times.iter().enumerate() {
        let k = (((t - t0) / span) * (n - 1) as f64).round() as usize;
        bins[k.min(n - 1)].push(i);
    }
    bins.into_iter()
        .enumerate()
        .map(|(k, idx)| {
            if !idx.is_empty() {
                return Source::Average(idx);
            }
            let t = t0 + span * k as f64 / (n - 1) as f64;
            let i = times.partition_point(|&ti| ti <= t).clamp(1, m - 1) - 1;
            let w = ((t - times[i]) / (times[i + 1] - times[i])).clamp(0.0, 1.0);
            Source::Lerp(i, i + 1, w)
        })
        .collect()
}
