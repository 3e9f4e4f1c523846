//! The trajectory encoder `S`: three 1-D convolutions (kernel 5, stride 2, 32/64/64 channels)
//! over the `2·O x N` input, flatten, 128, a 16-d embedding; SiLU activations (smooth, so the
//! learned cost has a continuous gradient for the tuner). Weights initialised from a seed, stored
//! as safetensors in PyTorch's layout; the arithmetic is in [`crate::network`].

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use gemm::Parallelism;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SiameseError};
use crate::frame::{FrameKind, VELOCITY_WEIGHT};
use crate::network::{self, Cache, EncoderConfig, Geometry, PARAMETER_NAMES, Wrt};

thread_local! {
    /// Buffers of this thread's inference forwards: scoring a trajectory allocates none.
    static SCRATCH: std::cell::RefCell<Cache> = std::cell::RefCell::new(Cache::default());
}

/// Trajectories a batched forward pass hands each thread.
const EMBED_CHUNK: usize = 150;

/// Format tag of the metadata file.
pub const FORMAT: &str = "autolfd-trajectory-encoder-v1";

/// Everything a weights file must declare; checked on load.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EncoderMetadata {
    /// [`FORMAT`].
    pub format: String,
    /// Architecture.
    pub config: EncoderConfig,
    /// How inputs are normalised (`demo_frame`, velocity weight).
    pub normalisation: Normalisation,
    /// Seed of training (initialisation, triplets, shuffling).
    pub seed: u64,
    /// SHA-256 of the training triplets (of the first member; member `k`'s follow from
    /// `seed + k`).
    pub data_hash: String,
    /// Triplet accuracy on held-out letters.
    pub validation_accuracy: f64,
    /// Triplet accuracy in the extrapolation region (`None` when no triplet could be made there).
    #[serde(default)]
    pub extrapolation_accuracy: Option<f64>,
    /// Letters trained on.
    pub train_letters: String,
    /// Letters held out for validation.
    pub heldout_letters: String,
    /// Number of training triplets.
    pub triplets: usize,
    /// Epochs run (of the first member).
    pub epochs: usize,
    /// Encoders in the file, each trained from its own seed (`seed`, `seed + 1`, …); their
    /// embeddings are concatenated, so `L` is the root of the members' squared distances.
    #[serde(default = "one_member")]
    pub members: usize,
    /// Folder of the recorded demonstrations trained on (`train letters --demos DIR`); `None`:
    /// the project's handwriting.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub demos: Option<String>,
}

fn one_member() -> usize {
    1
}

/// Input normalisation declared in the metadata.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// `demo_frame` (centre and RMS radius of the demonstration) or `endpoint_aligned` (first
    /// the similarity that puts a trajectory's start and end on the demo's); see
    /// [`FrameKind`].
    pub frame: String,
    /// Multiplier of normalised velocities.
    pub velocity_weight: f64,
    /// How trajectories are brought to `N` points: `bin_average` (this build) or `linear`
    /// (weights written before bin averaging, which this build rejects).
    #[serde(default = "linear_resampling")]
    pub resampling: String,
    /// Multiplier of normalised accelerations, for weights that read them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceleration_weight: Option<f64>,
}

fn linear_resampling() -> String {
    "linear".into()
}

impl Normalisation {
    /// What this build of the crate does with trajectories placed by `frame`.
    pub fn current(frame: FrameKind) -> Self {
        Normalisation {
            frame: frame.name().into(),
            velocity_weight: VELOCITY_WEIGHT,
            resampling: "bin_average".into(),
            acceleration_weight: None,
        }
    }

    /// The same, for weights that read accelerations multiplied by `weight`.
    pub fn with_accelerations(mut self, weight: Option<f64>) -> Self {
        self.acceleration_weight = weight;
        self
    }

    /// The frame these weights expect, if this build knows it and does the rest the same way.
    pub fn frame_kind(&self) -> Option<FrameKind> {
        FrameKind::from_name(&self.frame).filter(|&k| {
            *self == Normalisation::current(k).with_accelerations(self.acceleration_weight)
        })
    }
}

/// The network's parameters and shape.
#[derive(Clone, Debug)]
pub struct Encoder {
    /// Architecture.
    pub config: EncoderConfig,
    geometry: Geometry,
    /// In [`PARAMETER_NAMES`] order, each in the network's layout (see [`crate::network`]).
    parameters: Vec<Vec<f32>>,
    /// Further members of an ensemble, laid out like `parameters`.
    others: Vec<Vec<Vec<f32>>>,
    /// How trajectories are placed before they are encoded (from the metadata on load).
    pub frame: FrameKind,
    /// Multiplier of normalised accelerations, for an architecture that reads them (from the
    /// metadata on load; [`crate::frame::ACCELERATION_WEIGHT`] for a new encoder).
    pub acceleration_weight: Option<f64>,
}

/// Most parameters an encoder may have (200 MB of f32); the shipped ones have about 10^5.
pub const MAX_PARAMETERS: usize = 50_000_000;

/// Most members an ensemble may have.
pub const MAX_MEMBERS: usize = 64;

/// Parameters of one member of `config`, or `None` when a size is beyond any sensible encoder
/// (each bounded first, so the layer arithmetic cannot overflow).
fn parameter_count(config: &EncoderConfig) -> Option<usize> {
    const MAX_SIZE: usize = 1 << 20;
    let sizes = [config.dim, config.n_points, config.hidden, config.embedding];
    if sizes.iter().chain(&config.channels).any(|&s| s > MAX_SIZE) {
        return None;
    }
    Geometry::of(config)
        .shapes()
        .iter()
        .try_fold(0usize, |total, shape| {
            let count = shape.iter().try_fold(1usize, |p, &d| p.checked_mul(d))?;
            total.checked_add(count)
        })
}

impl Encoder {
    /// A new encoder with weights drawn from `seed` (Kaiming-normal weights, zero biases).
    pub fn new(config: EncoderConfig, seed: u64) -> Result<Self> {
        if config.dim == 0
            || config.n_points == 0
            || config.hidden == 0
            || config.embedding == 0
            || config.channels.contains(&0)
        {
            return Err(SiameseError::Invalid(format!(
                "encoder configuration {config:?} has a zero size"
            )));
        }
        let count = parameter_count(&config);
        if count.is_none_or(|c| c > MAX_PARAMETERS) {
            return Err(SiameseError::Invalid(format!(
                "encoder configuration {config:?} has more than {MAX_PARAMETERS} parameters \
                 (the shipped encoders have about 10^5)"
            )));
        }
        let geometry = Geometry::of(&config);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // drawn in the file's layout, name by name, so a seed means the same weights as before
        // the network kept its own layout
        let parameters = PARAMETER_NAMES
            .iter()
            .zip(geometry.shapes())
            .enumerate()
            .map(|(index, (name, shape))| {
                let count: usize = shape.iter().product();
                if name.ends_with("bias") {
                    return Ok(vec![0.0; count]);
                }
                let fan_in: usize = shape[1..].iter().product();
                let sd = (2.0 / fan_in.max(1) as f64).sqrt();
                let normal =
                    Normal::new(0.0, sd).map_err(|e| SiameseError::Invalid(e.to_string()))?;
                let drawn: Vec<f32> = (0..count).map(|_| normal.sample(&mut rng) as f32).collect();
                Ok(network::from_file_layout(&geometry, index, &drawn))
            })
            .collect::<Result<Vec<_>>>()?;
        let acceleration_weight = config
            .accelerations
            .then_some(crate::frame::ACCELERATION_WEIGHT);
        Ok(Encoder {
            config,
            geometry,
            parameters,
            others: Vec::new(),
            frame: FrameKind::Demo,
            acceleration_weight,
        })
    }

    /// One encoder whose embedding is the concatenation of `members`' (same architecture).
    pub fn ensemble(members: Vec<Encoder>) -> Result<Encoder> {
        let mut members = members.into_iter();
        let mut first = members
            .next()
            .ok_or_else(|| SiameseError::Invalid("an ensemble needs a member".into()))?;
        for m in members {
            if m.config != first.config
                || m.frame != first.frame
                || m.acceleration_weight != first.acceleration_weight
            {
                return Err(SiameseError::Invalid(format!(
                    "ensemble members differ: {:?} ({:?}, {:?}) vs {:?} ({:?}, {:?})",
                    m.config,
                    m.frame,
                    m.acceleration_weight,
                    first.config,
                    first.frame,
                    first.acceleration_weight
                )));
            }
            first.others.push(m.parameters);
            first.others.extend(m.others);
        }
        Ok(first)
    }

    /// Number of member networks.
    pub fn members(&self) -> usize {
        1 + self.others.len()
    }

    /// Length of an embedding: the members' embeddings end to end.
    pub fn embedding_len(&self) -> usize {
        self.config.embedding * self.members()
    }

    fn member_parameters(&self) -> impl Iterator<Item = &Vec<Vec<f32>>> {
        std::iter::once(&self.parameters).chain(&self.others)
    }

    /// Embeddings of `batch` stacked inputs `x` by every member, interleaved per trajectory.
    fn forward_members(&self, x: &[f32], batch: usize) -> Vec<f32> {
        let h = self.config.embedding;
        let k = self.members();
        let mut out = vec![0.0; batch * h * k];
        for (m, params) in self.member_parameters().enumerate() {
            let e = SCRATCH.with_borrow_mut(|cache| {
                network::forward(&self.geometry, params, x, batch, Parallelism::None, cache)
            });
            for b in 0..batch {
                out[(b * k + m) * h..(b * k + m + 1) * h].copy_from_slice(&e[b * h..(b + 1) * h]);
            }
        }
        out
    }

    /// Every parameter with its name (`conv1.weight`, `fc2.bias` …; a further ensemble member's
    /// prefixed `member1.` …) and shape, in the weights file's (PyTorch's) layout.
    pub fn named_parameters(&self) -> Vec<(String, Vec<usize>, Vec<f32>)> {
        self.member_parameters()
            .enumerate()
            .flat_map(|(m, params)| {
                PARAMETER_NAMES
                    .iter()
                    .zip(self.geometry.shapes())
                    .zip(params)
                    .enumerate()
                    .map(move |(index, ((name, shape), values))| {
                        (
                            member_name(m, name),
                            shape,
                            network::to_file_layout(&self.geometry, index, values),
                        )
                    })
            })
            .collect()
    }

    /// The parameters in [`PARAMETER_NAMES`] order, in the network's layout.
    pub fn parameters(&self) -> &[Vec<f32>] {
        &self.parameters
    }

    /// The parameters in [`PARAMETER_NAMES`] order, in the network's layout (for an optimizer).
    pub fn parameters_mut(&mut self) -> &mut [Vec<f32>] {
        &mut self.parameters
    }

    /// Layer sizes.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// Encoded trajectories laid end to end, checked against the input size.
    fn stack(&self, inputs: &[&[f32]]) -> Result<Vec<f32>> {
        let expected = self.geometry.input_len();
        let mut flat = Vec::with_capacity(inputs.len() * expected);
        for x in inputs {
            if x.len() != expected {
                return Err(SiameseError::Invalid(format!(
                    "encoder input of {} values, expected {} x {}",
                    x.len(),
                    self.config.input_channels(),
                    self.config.n_points
                )));
            }
            flat.extend_from_slice(x);
        }
        Ok(flat)
    }

    /// Embeddings `[B][h]`, laid end to end, of a batch of encoded trajectories (`2·O x N`
    /// each, row-major).
    pub fn embed_batch(&self, inputs: &[&[f32]]) -> Result<Vec<f32>> {
        // fixed-size chunks in parallel: the numbers do not depend on the thread count
        let chunks: Vec<Vec<f32>> = inputs
            .chunks(EMBED_CHUNK)
            .collect::<Vec<_>>()
            .par_iter()
            .map(|chunk| {
                let x = self.stack(chunk)?;
                Ok(self.forward_members(&x, chunk.len()))
            })
            .collect::<Result<_>>()?;
        Ok(chunks.concat())
    }

    /// Embedding of one encoded trajectory.
    pub fn embed(&self, input: &[f32]) -> Result<Vec<f32>> {
        let x = self.stack(&[input])?;
        Ok(self.forward_members(&x, 1))
    }

    /// `||S(input) - target||` (with `1e-12` inside the root) and its gradient with respect to
    /// `input`.
    pub fn distance_and_gradient(&self, input: &[f32], target: &[f32]) -> Result<(f32, Vec<f32>)> {
        if target.len() != self.embedding_len() {
            return Err(SiameseError::Invalid(format!(
                "target embedding of {} values, expected {}",
                target.len(),
                self.embedding_len()
            )));
        }
        let x = self.stack(&[input])?;
        let h = self.config.embedding;
        let mut caches: Vec<Cache> = Vec::with_capacity(self.members());
        let mut e = Vec::with_capacity(self.embedding_len());
        for params in self.member_parameters() {
            let mut cache = Cache::default();
            e.extend(network::forward(
                &self.geometry,
                params,
                &x,
                1,
                Parallelism::None,
                &mut cache,
            ));
            caches.push(cache);
        }
        let squared: f32 = e.iter().zip(target).map(|(a, b)| (a - b) * (a - b)).sum();
        let distance = (squared + 1e-12).sqrt();
        let g: Vec<f32> = e
            .iter()
            .zip(target)
            .map(|(a, b)| (a - b) / distance)
            .collect();
        let mut gradient = vec![0.0f32; x.len()];
        for (m, (params, cache)) in self.member_parameters().zip(&mut caches).enumerate() {
            let mut grads = network::backward(
                &self.geometry,
                params,
                cache,
                &g[m * h..(m + 1) * h],
                Wrt::Input,
                Parallelism::None,
            );
            for (acc, v) in gradient.iter_mut().zip(grads.swap_remove(0)) {
                *acc += v;
            }
        }
        Ok((distance, gradient))
    }

    /// Writes `<path>` (safetensors) and `<path>.json` (metadata), each to a temporary file
    /// renamed into place.
    pub fn save(&self, path: &Path, metadata: &EncoderMetadata) -> Result<()> {
        if metadata.members != self.members() {
            return Err(SiameseError::Invalid(format!(
                "metadata declares {} member(s), the encoder has {}",
                metadata.members,
                self.members()
            )));
        }
        let named = self.named_parameters();
        let bytes: Vec<Vec<u8>> = named
            .iter()
            .map(|(_, _, v)| v.iter().flat_map(|x| x.to_le_bytes()).collect())
            .collect();
        let views = named
            .iter()
            .zip(&bytes)
            .map(|((name, shape, _), b)| {
                safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), b)
                    .map(|v| (name.clone(), v))
            })
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| SiameseError::Invalid(format!("cannot lay out the weights: {e}")))?;
        let file = safetensors::serialize(views, None)
            .map_err(|e| SiameseError::Invalid(format!("cannot serialise the weights: {e}")))?;
        let json = serde_json::to_string_pretty(metadata)
            .map_err(|e| SiameseError::Invalid(e.to_string()))?;
        lfd_core::io::write_output(&metadata_path(path), json.as_bytes())?;
        lfd_core::io::write_output(path, &file)?;
        Ok(())
    }

    /// Loads weights and checks their metadata against `expect` (dimension and points), the
    /// format and the normalisation this build uses.
    pub fn load(path: &Path, expect_dim: usize) -> Result<(Encoder, EncoderMetadata)> {
        Self::load_accepting(path, &[expect_dim])
    }

    /// [`Encoder::load`] for a task that can use weights of any of `dims` (a 3-D task takes
    /// 3-D weights, or 2-D ones scored over the coordinate planes).
    pub fn load_accepting(path: &Path, dims: &[usize]) -> Result<(Encoder, EncoderMetadata)> {
        let meta_path = metadata_path(path);
        let text = std::fs::read_to_string(&meta_path).map_err(|source| SiameseError::Io {
            path: meta_path.clone(),
            source,
        })?;
        let bad = |m: String| SiameseError::Metadata {
            path: meta_path.clone(),
            message: m,
        };
        let meta: EncoderMetadata = serde_json::from_str(&text)
            .map_err(|e| bad(format!("not valid encoder metadata: {e}")))?;
        if meta.format != FORMAT {
            return Err(bad(format!(
                "format `{}`, expected `{FORMAT}`",
                meta.format
            )));
        }
        if !dims.contains(&meta.config.dim) {
            let wanted: Vec<String> = dims.iter().map(|d| format!("{d}-D")).collect();
            return Err(bad(format!(
                "weights were trained on {}-D trajectories, this task takes {}; train weights for it \
                 (`cargo xtask train …`)",
                meta.config.dim,
                wanted.join(" or ")
            )));
        }
        let Some(frame) = meta.normalisation.frame_kind() else {
            return Err(bad(format!(
                "normalisation {:?} differs from this build's {:?} (or its `endpoint_aligned` \
                 variant); retrain the weights",
                meta.normalisation,
                Normalisation::current(FrameKind::Demo)
            )));
        };
        let weight = meta.normalisation.acceleration_weight;
        if meta.config.accelerations != weight.is_some()
            || weight.is_some_and(|w| !(w.is_finite() && w > 0.0))
        {
            return Err(bad(format!(
                "`config.accelerations` is {} but `normalisation.acceleration_weight` is {:?}; \
                 weights that read accelerations declare a positive weight, others none \
                 (retrain the weights)",
                meta.config.accelerations, weight
            )));
        }
        // sizes declared by the metadata are checked against the weights file before any
        // allocation: a hostile metadata file cannot ask for terabytes
        if meta.members == 0 || meta.members > MAX_MEMBERS {
            return Err(bad(format!(
                "`members` is {}; an ensemble has 1 to {MAX_MEMBERS} members",
                meta.members
            )));
        }
        let bytes = std::fs::read(path).map_err(|source| SiameseError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let misfit = |m: String| SiameseError::Metadata {
            path: path.to_path_buf(),
            message: format!("weights do not fit the architecture in the metadata: {m}"),
        };
        let file = safetensors::SafeTensors::deserialize(&bytes)
            .map_err(|e| misfit(format!("not a safetensors file ({e})")))?;
        let declared = parameter_count(&meta.config)
            .and_then(|c| c.checked_mul(meta.members))
            .and_then(|c| c.checked_mul(std::mem::size_of::<f32>()));
        let file_bytes = bytes.len() as u64;
        if declared.is_none_or(|d| d as u64 > file_bytes) {
            return Err(SiameseError::Metadata {
                path: path.to_path_buf(),
                message: format!(
                    "the metadata declares an architecture ({:?}, {} members) whose parameters \
                     do not fit in the weights file's {file_bytes} bytes; the weights and their \
                     .json belong together",
                    meta.config, meta.members
                ),
            });
        }
        let mut enc = Encoder::new(meta.config.clone(), 0)?;
        enc.frame = frame;
        enc.acceleration_weight = weight;
        let stored: HashMap<String, _> = file.tensors().into_iter().collect();
        let geometry = enc.geometry;
        enc.others = vec![enc.parameters.clone(); meta.members - 1];
        let slots = std::iter::once(&mut enc.parameters)
            .chain(enc.others.iter_mut())
            .enumerate()
            .flat_map(|(m, params)| {
                PARAMETER_NAMES
                    .iter()
                    .zip(geometry.shapes())
                    .zip(params.iter_mut())
                    .enumerate()
                    .map(move |(index, ((name, shape), values))| {
                        (index, member_name(m, name), shape, values)
                    })
            });
        for (index, name, shape, values) in slots {
            let view = stored
                .get(&name)
                .ok_or_else(|| misfit(format!("no tensor `{name}`")))?;
            if view.dtype() != safetensors::Dtype::F32 || view.shape() != shape.as_slice() {
                return Err(misfit(format!(
                    "`{name}` is {:?} {:?}, expected F32 {shape:?}",
                    view.dtype(),
                    view.shape()
                )));
            }
            let file_values: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            if file_values.iter().any(|v| !v.is_finite()) {
                return Err(misfit(format!("`{name}` holds NaN or infinite values")));
            }
            *values = network::from_file_layout(&geometry, index, &file_values);
        }
        if stored.len() != PARAMETER_NAMES.len() * meta.members {
            return Err(misfit(format!(
                "{} tensors, the architecture has {} ({} member(s))",
                stored.len(),
                PARAMETER_NAMES.len() * meta.members,
                meta.members
            )));
        }
        Ok((enc, meta))
    }
}

/// A parameter's name in the file: member 0 unprefixed (files of one encoder are unchanged).
fn member_name(member: usize, name: &str) -> String {
    if member == 0 {
        name.to_string()
    } else {
        format!("member{member}.{name}")
    }
}

/// `<weights>.json`.
pub fn metadata_path(weights: &Path) -> PathBuf {
    let mut p = weights.as_os_str().to_owned();
    p.push(".json");
    PathBuf::from(p)
}
