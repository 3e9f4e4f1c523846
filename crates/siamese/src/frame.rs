//! The demonstration's frame: every trajectory the encoder sees is resampled to `N` points and
//! expressed relative to the *demo's* centre, scale and duration, so the same similarity
//! transform (translation and uniform scale) applied to demo and adapted trajectory leaves the
//! learned cost unchanged, and units (cm or m) do not matter.
//!
//! With [`FrameKind::EndpointAligned`] (2-D) a trajectory is first moved by the similarity
//! transform (rotation, uniform scale, translation) that puts its own start and end on the
//! demo's: a similarity-mapped demo then encodes exactly as the demo (`L = 0`), so what the
//! encoder compares is shape, not where the constraints moved the trajectory to.

use lfd_core::Trajectory;
use lfd_core::trajectory::{central_differences, central_differences_adjoint};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SiameseError};

/// Velocities are multiplied by this after normalisation so that positions and velocities have
/// comparable magnitudes (a letter traced in unit time has speeds of about 3–5 of its radii).
pub const VELOCITY_WEIGHT: f64 = 0.25;

/// The default multiplier of normalised accelerations ([`DemoFrame::with_accelerations`],
/// a recipe's `accelerations`): it brings a letter's acceleration channels to about the
/// size of its velocity channels (RMS 0.5–4.6 against 1.3–2.8 for A, B, G and S).
pub const ACCELERATION_WEIGHT: f64 = 0.01;

/// Input channels per position dimension: position and velocity, and acceleration when
/// `accelerations`.
pub fn channels_per_dim(accelerations: bool) -> usize {
    if accelerations { 3 } else { 2 }
}

/// A demo whose start and end are closer than this fraction of its RMS radius is not aligned
/// by its endpoints (the rotation they define would swing with every small endpoint move).
pub const MIN_ENDPOINT_SEPARATION: f64 = 0.15;

/// How a trajectory is placed before it is encoded; named in the weights' metadata.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrameKind {
    /// The demo's centre, RMS radius and duration only.
    #[default]
    #[serde(rename = "demo_frame")]
    Demo,
    /// Aligned by its own start and end onto the demo's first (2-D), then the demo frame.
    #[serde(rename = "endpoint_aligned")]
    EndpointAligned,
}

impl FrameKind {
    /// The name the metadata uses.
    pub fn name(self) -> &'static str {
        match self {
            FrameKind::Demo => "demo_frame",
            FrameKind::EndpointAligned => "endpoint_aligned",
        }
    }

    /// Parses a metadata name.
    pub fn from_name(name: &str) -> Option<Self> {
        [FrameKind::Demo, FrameKind::EndpointAligned]
            .into_iter()
            .find(|k| k.name() == name)
    }
}

/// Centre, scale and duration of a demonstration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemoFrame {
    /// Mean position of the demo.
    pub centre: DVector<f64>,
    /// RMS distance of the demo's positions from `centre`.
    pub scale: f64,
    /// The demo's duration in seconds.
    pub duration: f64,
    /// The demo's start and end when trajectories are aligned onto them before encoding.
    #[serde(default)]
    pub endpoints: Option<([f64; 2], [f64; 2])>,
    /// The multiplier of normalised accelerations when they follow the velocities as a third
    /// set of input channels; `None`: positions and velocities only.
    #[serde(default)]
    pub acceleration_weight: Option<f64>,
}

/// The 2-D similarity `w = p0 + c (q - q0)` (complex numbers) sending a trajectory's start `q0`
/// and end `q1` onto the demo's `p0` and `p1`.
struct EndpointAlignment {
    q0: (f64, f64),
    p0: (f64, f64),
    /// `q1 - q0`.
    base: (f64, f64),
    /// `(p1 - p0) / (q1 - q0)`.
    c: (f64, f64),
}

fn cmul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

fn cdiv(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let d = b.0 * b.0 + b.1 * b.1;
    ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
}

fn conj(a: (f64, f64)) -> (f64, f64) {
    (a.0, -a.1)
}

impl EndpointAlignment {
    fn apply(&self, p: &DMatrix<f64>) -> DMatrix<f64> {
        let mut out = p.clone();
        for mut col in out.column_iter_mut() {
            let w = cmul(self.c, (col[0] - self.q0.0, col[1] - self.q0.1));
            col[0] = self.p0.0 + w.0;
            col[1] = self.p0.1 + w.1;
        }
        out
    }

    /// Adjoint of [`EndpointAlignment::apply`] for positions `p`: `grad` (with respect to the
    /// aligned positions) to the gradient with respect to `p`, including how the transform
    /// itself moves with the first and last point.
    fn pull_back(&self, p: &DMatrix<f64>, grad: &DMatrix<f64>) -> DMatrix<f64> {
        let m = p.ncols();
        let mut out = DMatrix::zeros(2, m);
        let (mut to_start, mut to_end) = ((0.0, 0.0), (0.0, 0.0));
        for k in 0..m {
            let g = (grad[(0, k)], grad[(1, k)]);
            let direct = cmul(conj(self.c), g);
            out[(0, k)] += direct.0;
            out[(1, k)] += direct.1;
            // t = (q_k - q0) / (q1 - q0); dw_k/dq0 = c (t - 1), dw_k/dq1 = -c t
            let t = cdiv((p[(0, k)] - self.q0.0, p[(1, k)] - self.q0.1), self.base);
            let ct = cmul(self.c, t);
            let a = cmul(conj((ct.0 - self.c.0, ct.1 - self.c.1)), g);
            let b = cmul(conj(ct), g);
            to_start = (to_start.0 + a.0, to_start.1 + a.1);
            to_end = (to_end.0 - b.0, to_end.1 - b.1);
        }
        out[(0, 0)] += to_start.0;
        out[(1, 0)] += to_start.1;
        out[(0, m - 1)] += to_end.0;
        out[(1, m - 1)] += to_end.1;
        out
    }
}

impl DemoFrame {
    /// The frame of `demo` for weights of `kind`. Endpoint alignment needs a 2-D demo; a demo
    /// whose start and end are closer than [`MIN_ENDPOINT_SEPARATION`] of its radius keeps the
    /// plain demo frame.
    pub fn new(demo: &Trajectory, kind: FrameKind) -> Result<Self> {
        let mut frame = Self::of(demo)?;
        if kind == FrameKind::EndpointAligned {
            if demo.dim() != 2 {
                return Err(SiameseError::Invalid(format!(
                    "endpoint-aligned weights take 2-D trajectories, the demonstration is {}-D",
                    demo.dim()
                )));
            }
            let (s, e) = (demo.start(), demo.end());
            if (&e - &s).norm() >= MIN_ENDPOINT_SEPARATION * frame.scale {
                frame.endpoints = Some(([s[0], s[1]], [e[0], e[1]]));
            }
        }
        Ok(frame)
    }

    /// The plain demo frame of `demo` ([`FrameKind::Demo`]).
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
            endpoints: None,
            acceleration_weight: None,
        })
    }

    /// The same frame, encoding accelerations too, multiplied by `weight` after normalisation,
    /// when it is `Some` (weights trained with a recipe's `accelerations`).
    pub fn with_accelerations(mut self, weight: Option<f64>) -> Self {
        self.acceleration_weight = weight;
        self
    }

    /// Input channels per position dimension ([`channels_per_dim`] of this frame).
    pub fn channels_per_dim(&self) -> usize {
        channels_per_dim(self.acceleration_weight.is_some())
    }

    /// Multipliers of normalised velocities and accelerations.
    fn derivative_scales(&self) -> (f64, f64) {
        (
            VELOCITY_WEIGHT * self.duration / self.scale,
            self.acceleration_weight.unwrap_or(0.0) * self.duration * self.duration / self.scale,
        )
    }

    /// The alignment of `positions` onto the demo's endpoints, if this frame aligns.
    fn alignment(&self, positions: &DMatrix<f64>) -> Result<Option<EndpointAlignment>> {
        let Some((p0, p1)) = self.endpoints else {
            return Ok(None);
        };
        let m = positions.ncols();
        let q0 = (positions[(0, 0)], positions[(1, 0)]);
        let base = (positions[(0, m - 1)] - q0.0, positions[(1, m - 1)] - q0.1);
        let d = (p1[0] - p0[0], p1[1] - p0[1]);
        if base.0.hypot(base.1) <= 1e-6 * d.0.hypot(d.1) {
            return Err(SiameseError::Invalid(
                "the trajectory's start and end coincide, so endpoint-aligned weights cannot \
                 place it; move the end away from the start"
                    .into(),
            ));
        }
        Ok(Some(EndpointAlignment {
            q0,
            p0: (p0[0], p0[1]),
            base,
            c: cdiv(d, base),
        }))
    }

    /// `trajectory` resampled to `n` points in this frame: a `2·O x n` row-major buffer,
    /// positions then velocities (then accelerations, `3·O x n`, when the frame encodes them),
    /// as the encoder's input channels. Accelerations are the velocities' central differences;
    /// the velocities are always the positions' central differences, never the trajectory's own
    /// velocity channel: KMP predicts velocities separately from positions, and where it meets a
    /// desired point with a one-sample spike its velocities stay smooth (a metric reading them
    /// scored such a spiky G at L = 0.13 against 6.3 for a smooth one). Each output point averages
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
        let (vscale, ascale) = self.derivative_scales();
        let aligned = self
            .alignment(trajectory.positions())?
            .map(|a| a.apply(trajectory.positions()));
        let p = aligned.as_ref().unwrap_or(trajectory.positions());
        let v = central_differences(trajectory.times(), p);
        let a = self
            .acceleration_weight
            .map(|_| central_differences(trajectory.times(), &v));
        let mut out = vec![0.0f32; self.channels_per_dim() * o * n];
        for (k, src) in sources(trajectory.times(), n).iter().enumerate() {
            for d in 0..o {
                out[d * n + k] = ((src.sample(p, d) - self.centre[d]) / self.scale) as f32;
                out[(o + d) * n + k] = (src.sample(&v, d) * vscale) as f32;
                if let Some(a) = &a {
                    out[(2 * o + d) * n + k] = (src.sample(a, d) * ascale) as f32;
                }
            }
        }
        Ok(out)
    }

    /// Chain rule for [`DemoFrame::encode`]: maps a gradient with respect to the encoded input
    /// (`2·O x n`, or `3·O x n`) back to the positions of `trajectory` (`O x N`; the velocities
    /// and accelerations it encodes are the positions' differences, so they carry no gradient of
    /// their own).
    pub fn pull_back(
        &self,
        trajectory: &Trajectory,
        n: usize,
        grad: &[f32],
    ) -> Result<DMatrix<f64>> {
        let placed = self.pull_back_placed(trajectory, n, grad);
        Ok(match self.alignment(trajectory.positions())? {
            Some(a) => a.pull_back(trajectory.positions(), &placed),
            None => placed,
        })
    }

    /// [`DemoFrame::pull_back`] to the positions after endpoint alignment.
    fn pull_back_placed(&self, trajectory: &Trajectory, n: usize, grad: &[f32]) -> DMatrix<f64> {
        let (o, m) = (trajectory.dim(), trajectory.len());
        let mut gp = DMatrix::zeros(o, m);
        let mut gv = DMatrix::zeros(o, m);
        let accelerations = self.acceleration_weight.is_some();
        let mut ga = DMatrix::zeros(o, if accelerations { m } else { 0 });
        let (vscale, ascale) = self.derivative_scales();
        for (k, src) in sources(trajectory.times(), n).iter().enumerate() {
            for d in 0..o {
                src.spread(grad[d * n + k] as f64 / self.scale, &mut gp, d);
                src.spread(grad[(o + d) * n + k] as f64 * vscale, &mut gv, d);
                if accelerations {
                    src.spread(grad[(2 * o + d) * n + k] as f64 * ascale, &mut ga, d);
                }
            }
        }
        if accelerations {
            gv += central_differences_adjoint(trajectory.times(), &ga);
        }
        gp + central_differences_adjoint(trajectory.times(), &gv)
    }
}

/// Where an encoded point's value comes from.
enum Source {
    /// The mean of these input samples (consecutive: the times increase).
    Average(std::ops::Range<usize>),
    /// `(1 - w) x_i + w x_j`.
    Lerp(usize, usize, f64),
}

impl Source {
    /// The value of row `d` of `x` at this encoded point.
    fn sample(&self, x: &DMatrix<f64>, d: usize) -> f64 {
        match self {
            Source::Average(idx) => {
                idx.clone().map(|i| x[(d, i)]).sum::<f64>() * (1.0 / idx.len() as f64)
            }
            Source::Lerp(i, j, w) => x[(d, *i)] * (1.0 - w) + x[(d, *j)] * w,
        }
    }

    /// Adjoint of [`Source::sample`]: adds `g`'s share to row `d` of `into`.
    fn spread(&self, g: f64, into: &mut DMatrix<f64>, d: usize) {
        match self {
            Source::Average(idx) => {
                let w = 1.0 / idx.len() as f64;
                for i in idx.clone() {
                    into[(d, i)] += g * w;
                }
            }
            Source::Lerp(i, j, w) => {
                into[(d, *i)] += g * (1.0 - w);
                into[(d, *j)] += g * w;
            }
        }
    }
}

/// Assigns every input sample to the nearest of `n` equally spaced output times; outputs with no
/// sample interpolate linearly.
fn sources(times: &[f64], n: usize) -> Vec<Source> {
    let m = times.len();
    let (t0, t1) = (times[0], times[m - 1]);
    let span = (t1 - t0).max(f64::MIN_POSITIVE);
    // increasing times fall into non-decreasing bins, so each bin is a run of samples
    let mut bins: Vec<std::ops::Range<usize>> = vec![0..0; n];
    for (i, &t) in times.iter().enumerate() {
        let k = ((((t - t0) / span) * (n - 1) as f64).round() as usize).min(n - 1);
        if bins[k].is_empty() {
            bins[k] = i..i + 1;
        } else {
            bins[k].end = i + 1;
        }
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
