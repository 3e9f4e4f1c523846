//! The learned generalisation metric `L = ||S(demo) - S(adapted)||` and its exact gradient with
//! respect to the adapted trajectory's positions (the encoder's hand-written input gradient, see
//! [`crate::network`], then the chain rule through the demo-frame normalisation, resampling and
//! the differencing that gives the encoder its velocities).

use std::borrow::Cow;

use lfd_core::Trajectory;
use nalgebra::DMatrix;

use crate::encoder::Encoder;
use crate::error::{Result, SiameseError};
use crate::frame::{DemoFrame, FrameKind, MIN_ENDPOINT_SEPARATION};

/// `L` for one demonstration: the demo's frame and embedding are computed once.
///
/// A 3-D trajectory scored by a 2-D encoder (the letter weights scoring a peg approach) is
/// projected onto the three coordinate planes, each with its own demo frame, and `L` is the sum
/// of the three planes' distances. That is a stand-in until task-specific weights exist: the
/// letter encoder knows shapes, not which plane matters for a task. A pose path scores its
/// position and its orientation's tangent path the same way (see [`tangent_frame`]).
pub struct LearnedMetric<'a> {
    encoder: &'a Encoder,
    planes: Vec<Plane>,
    /// The demonstration's dimension.
    dim: usize,
}

/// One projection of the trajectory that the encoder sees.
struct Plane {
    /// Rows of the trajectory in this projection (all rows when no projection is needed).
    rows: Vec<usize>,
    frame: DemoFrame,
    demo_embedding: Vec<f32>,
}

/// The rows of `trajectory` as a trajectory of their own (the trajectory itself when that is all
/// of them).
fn project<'t>(trajectory: &'t Trajectory, rows: &[usize]) -> Result<Cow<'t, Trajectory>> {
    if rows.len() == trajectory.dim() {
        return Ok(Cow::Borrowed(trajectory));
    }
    Ok(Cow::Owned(Trajectory::new(
        trajectory.times().to_vec(),
        trajectory.positions().select_rows(rows),
        trajectory.velocities().select_rows(rows),
    )?))
}

/// Which rows of `demo` each encoder input sees: all of them when the dimensions agree; the three
/// coordinate planes of a 3-D path for a 2-D encoder; for a 6-D pose path (position, then the
/// rotation vector at a base, [`lfd_core::pose::PoseCoordinates`]) the position part as a 3-D
/// path and the tangent part likewise. Every plane weighs 1; the tangent planes are normalised
/// by the position path's radius, not their own (see [`tangent_frame`]).
fn planes_for(encoder_dim: usize, demo: &Trajectory) -> Result<Vec<Vec<usize>>> {
    Ok(match demo.dim() {
        d if d == encoder_dim => vec![(0..d).collect()],
        3 if encoder_dim == 2 => vec![vec![0, 1], vec![0, 2], vec![1, 2]],
        6 if encoder_dim == 3 => vec![vec![0, 1, 2], vec![3, 4, 5]],
        6 if encoder_dim == 2 => vec![
            vec![0, 1],
            vec![0, 2],
            vec![1, 2],
            vec![3, 4],
            vec![3, 5],
            vec![4, 5],
        ],
        d => {
            return Err(SiameseError::Invalid(format!(
                "the encoder takes {encoder_dim}-D trajectories, the demonstration is {d}-D"
            )));
        }
    })
}

/// The demo frame of a pose path's tangent plane `tangent`: its own centre, the position
/// path's radius `position_radius` as its scale. In pose coordinates (`ρ` = the motion's extent
/// over π per radian) an orientation's deviation then counts as a position deviation of `ρ` per
/// radian; normalised by its own radius, a demonstration that barely turns would magnify every
/// small turn of an adaptation into a change of shape (measured on the tilted peg: the tangent
/// planes outweighed the position's twentyfold and led the tuning to the kernel's widest corner).
fn tangent_frame(tangent: &Trajectory, kind: FrameKind, position_radius: f64) -> Result<DemoFrame> {
    if !(position_radius.is_finite() && position_radius > 0.0) {
        return Err(SiameseError::Invalid(
            "a pose demonstration's positions must move to define the frame of its orientation"
                .into(),
        ));
    }
    let (s, e) = (tangent.start(), tangent.end());
    let aligned = kind == FrameKind::EndpointAligned
        && tangent.dim() == 2
        && (&e - &s).norm() >= MIN_ENDPOINT_SEPARATION * position_radius;
    Ok(DemoFrame {
        centre: tangent.positions().column_mean(),
        scale: position_radius,
        duration: tangent.duration(),
        endpoints: aligned.then(|| ([s[0], s[1]], [e[0], e[1]])),
        acceleration_weight: None,
    })
}

impl<'a> LearnedMetric<'a> {
    /// Prepares the metric for `demo` (or a KMP reference mean).
    pub fn new(encoder: &'a Encoder, demo: &Trajectory) -> Result<Self> {
        let row_sets = planes_for(encoder.config.dim, demo)?;
        let position_radius = (demo.dim() == 6)
            .then(|| project(demo, &[0, 1, 2]).map(|p| p.rms_radius()))
            .transpose()?;
        let planes = row_sets
            .into_iter()
            .map(|rows| {
                let projected = project(demo, &rows)?;
                let frame = match position_radius {
                    Some(radius) if rows[0] >= 3 => {
                        tangent_frame(&projected, encoder.frame, radius)?
                    }
                    _ => DemoFrame::new(&projected, encoder.frame)?,
                }
                .with_accelerations(encoder.acceleration_weight);
                let demo_embedding =
                    encoder.embed(&frame.encode(&projected, encoder.config.n_points)?)?;
                Ok(Plane {
                    rows,
                    frame,
                    demo_embedding,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(LearnedMetric {
            encoder,
            planes,
            dim: demo.dim(),
        })
    }

    fn check_dim(&self, adapted: &Trajectory) -> Result<()> {
        if adapted.dim() != self.dim {
            return Err(SiameseError::Invalid(format!(
                "the demonstration is {}-D, the adapted trajectory {}-D",
                self.dim,
                adapted.dim()
            )));
        }
        Ok(())
    }

    /// `L` of an adapted trajectory.
    pub fn cost(&self, adapted: &Trajectory) -> Result<f64> {
        self.check_dim(adapted)?;
        let mut total = 0.0;
        for plane in &self.planes {
            let projected = project(adapted, &plane.rows)?;
            let e = self.encoder.embed(
                &plane
                    .frame
                    .encode(&projected, self.encoder.config.n_points)?,
            )?;
            total += e
                .iter()
                .zip(&plane.demo_embedding)
                .map(|(a, b)| ((a - b) as f64).powi(2))
                .sum::<f64>()
                .sqrt();
        }
        Ok(total)
    }

    /// `L` and `dL/d positions`, `dL/d velocities` (`O x N` each, `N` = the adapted length).
    /// The velocity gradient is zero: `L` reads velocities from the positions.
    pub fn cost_and_gradient(
        &self,
        adapted: &Trajectory,
    ) -> Result<(f64, DMatrix<f64>, DMatrix<f64>)> {
        self.check_dim(adapted)?;
        let n = self.encoder.config.n_points;
        let mut total = 0.0;
        let mut grad_positions = DMatrix::zeros(adapted.dim(), adapted.len());
        let grad_velocities = DMatrix::zeros(adapted.dim(), adapted.len());
        for plane in &self.planes {
            let projected = project(adapted, &plane.rows)?;
            let input = plane.frame.encode(&projected, n)?;
            let (l, g) = self
                .encoder
                .distance_and_gradient(&input, &plane.demo_embedding)?;
            let gp = plane.frame.pull_back(&projected, n, &g)?;
            for (k, row) in plane.rows.iter().enumerate() {
                let mut p = grad_positions.row_mut(*row);
                p += gp.row(k);
            }
            total += l as f64;
        }
        Ok((total, grad_positions, grad_velocities))
    }

    /// The demo's frame (of the first plane when the trajectory is projected).
    pub fn frame(&self) -> &DemoFrame {
        &self.planes[0].frame
    }
}
