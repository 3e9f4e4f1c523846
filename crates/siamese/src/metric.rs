//! The learned generalisation metric `L = ||S(demo) - S(adapted)||` and its exact gradient with
//! respect to the adapted trajectory's positions and velocities (candle's autograd through the
//! encoder, then the chain rule through the demo-frame normalisation and resampling).

use candle_core::{D, Var};
use lfd_core::Trajectory;
use nalgebra::DMatrix;

use crate::encoder::Encoder;
use crate::error::{Result, SiameseError};
use crate::frame::DemoFrame;

/// `L` for one demonstration: the demo's frame and embedding are computed once.
pub struct LearnedMetric<'a> {
    encoder: &'a Encoder,
    frame: DemoFrame,
    demo_embedding: Vec<f32>,
}

impl<'a> LearnedMetric<'a> {
    /// Prepares the metric for `demo` (or a KMP reference mean).
    pub fn new(encoder: &'a Encoder, demo: &Trajectory) -> Result<Self> {
        if demo.dim() != encoder.config.dim {
            return Err(SiameseError::Invalid(format!(
                "the encoder takes {}-D trajectories, the demonstration is {}-D",
                encoder.config.dim,
                demo.dim()
            )));
        }
        let frame = DemoFrame::of(demo)?;
        let demo_embedding = encoder.embed(&frame.encode(demo, encoder.config.n_points)?)?;
        Ok(LearnedMetric {
            encoder,
            frame,
            demo_embedding,
        })
    }

    /// `L` of an adapted trajectory.
    pub fn cost(&self, adapted: &Trajectory) -> Result<f64> {
        let e = self
            .encoder
            .embed(&self.frame.encode(adapted, self.encoder.config.n_points)?)?;
        Ok(e.iter()
            .zip(&self.demo_embedding)
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum::<f64>()
            .sqrt())
    }

    /// `L` and `dL/d positions`, `dL/d velocities` (`O x N` each, `N` = the adapted length).
    pub fn cost_and_gradient(
        &self,
        adapted: &Trajectory,
    ) -> Result<(f64, DMatrix<f64>, DMatrix<f64>)> {
        let n = self.encoder.config.n_points;
        let input = self.frame.encode(adapted, n)?;
        let x = Var::from_tensor(&self.encoder.batch(&[&input])?)?;
        let e = self.encoder.forward(x.as_tensor())?;
        let target = candle_core::Tensor::from_vec(
            self.demo_embedding.clone(),
            (1, self.demo_embedding.len()),
            self.encoder.device(),
        )?;
        let l = ((e - target)?.sqr()?.sum(D::Minus1)? + 1e-12)?
            .sqrt()?
            .sum_all()?;
        let grads = l.backward()?;
        let g = grads
            .get(x.as_tensor())
            .ok_or_else(|| SiameseError::Invalid("no gradient reached the input".into()))?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let (gp, gv) = self.frame.pull_back(adapted, n, &g);
        Ok((l.to_scalar::<f32>()? as f64, gp, gv))
    }

    /// The demo's frame.
    pub fn frame(&self) -> &DemoFrame {
        &self.frame
    }
}
