//! The demonstration's frame: every trajectory the encoder sees is resampled to `N` points and
//! expressed relative to the *demo's* centre, scale and duration, so the same similarity
//! transform (translation and uniform scale) applied to demo and adapted trajectory leaves the
//! learned cost unchanged, and units (cm or m) do not matter.

use lfd_core::Trajectory;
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
        let p = demo.positions();
        let n = p.ncols() as f64;
        let centre = p.column_sum() / n;
        let scale = (p
            .column_iter()
            .map(|c| (c - &centre).norm_squared())
            .sum::<f64>()
            / n)
            .sqrt();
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
    /// positions then velocities, as the encoder's input channels.
    pub fn encode(&self, trajectory: &Trajectory, n: usize) -> Result<Vec<f32>> {
        if trajectory.dim() != self.centre.len() {
            return Err(SiameseError::Invalid(format!(
                "trajectory has dimension {} but the demo frame {}",
                trajectory.dim(),
                self.centre.len()
            )));
        }
        let r = trajectory.resample(n)?;
        let o = r.dim();
        let vscale = VELOCITY_WEIGHT * self.duration / self.scale;
        let mut out = vec![0.0f32; 2 * o * n];
        for d in 0..o {
            for k in 0..n {
                out[d * n + k] = ((r.positions()[(d, k)] - self.centre[d]) / self.scale) as f32;
                out[(o + d) * n + k] = (r.velocities()[(d, k)] * vscale) as f32;
            }
        }
        Ok(out)
    }

    /// Chain rule for [`DemoFrame::encode`]: maps a gradient with respect to the encoded input
    /// (`2·O x n`) back to positions and velocities of `trajectory` (`O x N` each), through the
    /// linear resampling.
    pub fn pull_back(
        &self,
        trajectory: &Trajectory,
        n: usize,
        grad: &[f32],
    ) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
        let (o, m) = (trajectory.dim(), trajectory.len());
        let mut gp = nalgebra::DMatrix::zeros(o, m);
        let mut gv = nalgebra::DMatrix::zeros(o, m);
        let times = trajectory.times();
        let vscale = VELOCITY_WEIGHT * self.duration / self.scale;
        let grid = Trajectory::uniform_times(trajectory.start_time(), trajectory.end_time(), n);
        for (k, &t) in grid.iter().enumerate() {
            // same bracketing as Trajectory::sample
            let (i, w) = if t <= times[0] {
                (0, 0.0)
            } else if t >= times[m - 1] {
                (m - 1, 0.0)
            } else {
                let i = times.partition_point(|&ti| ti <= t) - 1;
                (i, (t - times[i]) / (times[i + 1] - times[i]))
            };
            let j = (i + 1).min(m - 1);
            for d in 0..o {
                let g_p = grad[d * n + k] as f64 / self.scale;
                let g_v = grad[(o + d) * n + k] as f64 * vscale;
                gp[(d, i)] += g_p * (1.0 - w);
                gp[(d, j)] += g_p * w;
                gv[(d, i)] += g_v * (1.0 - w);
                gv[(d, j)] += g_v * w;
            }
        }
        (gp, gv)
    }
}
