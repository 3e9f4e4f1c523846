//! The trajectory encoder `S`: three 1-D convolutions (kernel 5, stride 2, 32/64/64 channels)
//! over the `2·O x N` input, flatten, 128, a 16-d embedding; SiLU activations (smooth, so the
//! learned cost has a continuous gradient for the tuner). Weights initialised from a seed.

use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Module, Tensor, Var};
use candle_nn::{Conv1d, Conv1dConfig, Linear, VarBuilder, VarMap};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SiameseError};
use crate::frame::VELOCITY_WEIGHT;

/// Format tag of the metadata file.
pub const FORMAT: &str = "autolfd-trajectory-encoder-v1";

/// Shape of the network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EncoderConfig {
    /// Position dimension `O` (input channels are `2·O`).
    pub dim: usize,
    /// Points per trajectory `N`.
    pub n_points: usize,
    /// Channels of the three convolutions.
    pub channels: [usize; 3],
    /// Width of the hidden dense layer.
    pub hidden: usize,
    /// Embedding size `h`.
    pub embedding: usize,
}

impl EncoderConfig {
    /// The architecture shipped for letters: O = 2, N = 100, 32/64/64, 128, 16.
    pub fn letters() -> Self {
        EncoderConfig {
            dim: 2,
            n_points: 100,
            channels: [32, 64, 64],
            hidden: 128,
            embedding: 16,
        }
    }

    fn conv_len(&self) -> usize {
        // kernel 5, stride 2, padding 2: L -> ceil(L / 2)
        (0..3).fold(self.n_points, |l, _| (l + 2 * 2 - 5) / 2 + 1)
    }
}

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
    /// SHA-256 of the training triplets.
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
    /// Epochs run.
    pub epochs: usize,
}

/// Input normalisation declared in the metadata.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// Always `demo_frame`: centre and RMS radius of the demonstration.
    pub frame: String,
    /// Multiplier of normalised velocities.
    pub velocity_weight: f64,
    /// How trajectories are brought to `N` points: `bin_average` (this build) or `linear`
    /// (weights written before bin averaging, which this build rejects).
    #[serde(default = "linear_resampling")]
    pub resampling: String,
}

fn linear_resampling() -> String {
    "linear".into()
}

impl Normalisation {
    /// What this build of the crate does.
    pub fn current() -> Self {
        Normalisation {
            frame: "demo_frame".into(),
            velocity_weight: VELOCITY_WEIGHT,
            resampling: "bin_average".into(),
        }
    }
}

/// The network and its variables.
pub struct Encoder {
    /// Architecture.
    pub config: EncoderConfig,
    varmap: VarMap,
    convs: [Conv1d; 3],
    fc1: Linear,
    fc2: Linear,
    device: Device,
}

impl Encoder {
    /// A new encoder with weights drawn from `seed` (Kaiming-normal weights, zero biases).
    pub fn new(config: EncoderConfig, seed: u64) -> Result<Self> {
        let device = Device::Cpu;
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &device);
        let cfg = Conv1dConfig {
            padding: 2,
            stride: 2,
            ..Default::default()
        };
        let c = config.channels;
        let convs = [
            candle_nn::conv1d(2 * config.dim, c[0], 5, cfg, vb.pp("conv1"))?,
            candle_nn::conv1d(c[0], c[1], 5, cfg, vb.pp("conv2"))?,
            candle_nn::conv1d(c[1], c[2], 5, cfg, vb.pp("conv3"))?,
        ];
        let flat = c[2] * config.conv_len();
        let fc1 = candle_nn::linear(flat, config.hidden, vb.pp("fc1"))?;
        let fc2 = candle_nn::linear(config.hidden, config.embedding, vb.pp("fc2"))?;
        let enc = Encoder {
            config,
            varmap,
            convs,
            fc1,
            fc2,
            device,
        };
        enc.reseed(seed)?;
        Ok(enc)
    }

    /// candle's CPU initialisers are not seedable; overwrite every variable, in name order, from
    /// a seeded generator.
    fn reseed(&self, seed: u64) -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let data = self
            .varmap
            .data()
            .lock()
            .map_err(|_| SiameseError::Invalid("variable map poisoned".into()))?;
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        for name in names {
            let var = &data[name];
            let shape = var.shape().clone();
            let dims = shape.dims();
            let values: Vec<f32> = if name.ends_with("bias") {
                vec![0.0; shape.elem_count()]
            } else {
                let fan_in: usize = dims[1..].iter().product();
                let sd = (2.0 / fan_in.max(1) as f64).sqrt();
                let normal =
                    Normal::new(0.0, sd).map_err(|e| SiameseError::Invalid(e.to_string()))?;
                (0..shape.elem_count())
                    .map(|_| normal.sample(&mut rng) as f32)
                    .collect()
            };
            var.set(&Tensor::from_vec(values, shape, &self.device)?)?;
        }
        Ok(())
    }

    /// Every variable with its name (`conv1.weight`, `fc2.bias` …), sorted by name.
    pub fn named_tensors(&self) -> Result<Vec<(String, Tensor)>> {
        let data = self
            .varmap
            .data()
            .lock()
            .map_err(|_| SiameseError::Invalid("variable map poisoned".into()))?;
        let mut out: Vec<(String, Tensor)> = data
            .iter()
            .map(|(n, v)| (n.clone(), v.as_tensor().clone()))
            .collect();
        out.sort_by(|a, b| a.0.cmp(&b.0));
        Ok(out)
    }

    /// The trainable variables.
    pub fn vars(&self) -> Vec<Var> {
        self.varmap.all_vars()
    }

    /// The device (CPU).
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Embeddings of a batch `[B, 2·O, N]` -> `[B, h]`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut h = x.clone();
        for c in &self.convs {
            h = c.forward(&h)?.silu()?;
        }
        let h = h.flatten_from(1)?;
        let h = self.fc1.forward(&h)?.silu()?;
        Ok(self.fc2.forward(&h)?)
    }

    /// Input tensor `[B, 2·O, N]` from encoded trajectories.
    pub fn batch(&self, inputs: &[&[f32]]) -> Result<Tensor> {
        let c = 2 * self.config.dim;
        let n = self.config.n_points;
        let mut flat = Vec::with_capacity(inputs.len() * c * n);
        for x in inputs {
            if x.len() != c * n {
                return Err(SiameseError::Invalid(format!(
                    "encoder input of {} values, expected {c} x {n}",
                    x.len()
                )));
            }
            flat.extend_from_slice(x);
        }
        Ok(Tensor::from_vec(flat, (inputs.len(), c, n), &self.device)?)
    }

    /// Embedding of one encoded trajectory.
    pub fn embed(&self, input: &[f32]) -> Result<Vec<f32>> {
        let e = self.forward(&self.batch(&[input])?)?;
        Ok(e.flatten_all()?.to_vec1::<f32>()?)
    }

    /// Writes `<path>` (safetensors) and `<path>.json` (metadata), each to a temporary file
    /// renamed into place.
    pub fn save(&self, path: &Path, metadata: &EncoderMetadata) -> Result<()> {
        let io = |p: &Path| {
            let p = p.to_path_buf();
            move |source| SiameseError::Io { path: p, source }
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io(dir))?;
        }
        let tmp = path.with_extension("safetensors.tmp");
        self.varmap.save(&tmp)?;
        let meta = metadata_path(path);
        let json = serde_json::to_string_pretty(metadata)
            .map_err(|e| SiameseError::Invalid(e.to_string()))?;
        lfd_core::io::write_atomic(&meta, json.as_bytes())?;
        std::fs::rename(&tmp, path).map_err(io(path))?;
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
        if meta.normalisation != Normalisation::current() {
            return Err(bad(format!(
                "normalisation {:?} differs from this build's {:?}; retrain the weights",
                meta.normalisation,
                Normalisation::current()
            )));
        }
        let mut enc = Encoder::new(meta.config.clone(), 0)?;
        enc.varmap.load(path).map_err(|e| SiameseError::Metadata {
            path: path.to_path_buf(),
            message: format!("weights do not fit the architecture in the metadata: {e}"),
        })?;
        Ok((enc, meta))
    }
}

/// `<weights>.json`.
pub fn metadata_path(weights: &Path) -> PathBuf {
    let mut p = weights.as_os_str().to_owned();
    p.push(".json");
    PathBuf::from(p)
}
