//! Writes `crates/siamese/tests/fixtures/candle-reference.json`: candle 0.11's forward pass,
//! input gradient and triplet-loss gradients on seeded encoders, the independent reference
//! `crates/siamese/tests/network.rs` holds the plain-Rust network to.

use anyhow::{Context, Result};
use candle_core::{D, DType, Device, Module, Tensor, Var};
use candle_nn::{Conv1dConfig, VarBuilder, VarMap};
use serde::Serialize;
use siamese::{Encoder, EncoderConfig};

/// Gradients longer than this are stored as an evenly spread sample of entries.
const FULL_GRADIENT_LEN: usize = 4096;
/// Entries stored of a longer gradient.
const SAMPLED_ENTRIES: usize = 512;

/// candle's version of the encoder, with its variables set to `enc`'s parameters.
struct Reference {
    varmap: VarMap,
    convs: Vec<candle_nn::Conv1d>,
    fc1: candle_nn::Linear,
    fc2: candle_nn::Linear,
}

impl Reference {
    fn of(enc: &Encoder) -> Result<Self> {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        let cfg = Conv1dConfig {
            padding: 2,
            stride: 2,
            ..Default::default()
        };
        let c = enc.config.channels;
        let inputs = [2 * enc.config.dim, c[0], c[1]];
        let convs = (0..3)
            .map(|k| candle_nn::conv1d(inputs[k], c[k], 5, cfg, vb.pp(format!("conv{}", k + 1))))
            .collect::<candle_core::Result<_>>()?;
        let flat = enc.geometry().flat();
        let fc1 = candle_nn::linear(flat, enc.config.hidden, vb.pp("fc1"))?;
        let fc2 = candle_nn::linear(enc.config.hidden, enc.config.embedding, vb.pp("fc2"))?;
        {
            let data = varmap.data().lock().expect("candle's variable map");
            for (name, shape, values) in enc.named_parameters() {
                let t = Tensor::from_vec(values, shape, &Device::Cpu)?;
                data[name.as_str()].set(&t)?;
            }
        }
        Ok(Reference {
            varmap,
            convs,
            fc1,
            fc2,
        })
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut h = x.clone();
        for c in &self.convs {
            h = c.forward(&h)?.silu()?;
        }
        let h = h.flatten_from(1)?;
        let h = self.fc1.forward(&h)?.silu()?;
        Ok(self.fc2.forward(&h)?)
    }

    fn var(&self, name: &str) -> Var {
        self.varmap.data().lock().expect("candle's variable map")[name].clone()
    }
}

/// What identifies an encoder's initial weights: a changed initialisation shows as a changed sum.
fn parameter_checksum(enc: &Encoder) -> [f64; 2] {
    enc.named_parameters()
        .iter()
        .flat_map(|(_, _, v)| v.iter().map(|&x| x as f64))
        .fold([0.0, 0.0], |[s, a], x| [s + x, a + x.abs()])
}

/// A smooth, seeded-free test input of the encoder's length.
fn input(enc: &Encoder, phase: f32) -> Vec<f32> {
    (0..enc.geometry().input_len())
        .map(|k| ((k as f32) * 0.37 + phase).sin() * (1.0 + 0.3 * phase))
        .collect()
}

#[derive(Serialize)]
struct Embeddings {
    dim: usize,
    seed: u64,
    parameter_checksum: [f64; 2],
    inputs: Vec<Vec<f32>>,
    /// The inputs' embeddings end to end.
    embeddings: Vec<f32>,
    target: Vec<f32>,
    /// `||S(inputs[0]) - target||`.
    distance: f32,
    /// Its gradient with respect to `inputs[0]`.
    input_gradient: Vec<f32>,
}

#[derive(Serialize)]
struct Gradient {
    name: String,
    len: usize,
    indices: Vec<usize>,
    values: Vec<f32>,
    abs_sum: f64,
}

#[derive(Serialize)]
struct TripletLossReference {
    seed: u64,
    parameter_checksum: [f64; 2],
    margin: f64,
    /// `[anchor, positive, negative]` inputs; every one violates the margin.
    triplets: Vec<[Vec<f32>; 3]>,
    loss: f32,
    /// Bias and dense-layer gradients in the weight file's layout.
    gradients: Vec<Gradient>,
}

#[derive(Serialize)]
struct Fixture {
    generated_by: &'static str,
    embeddings: Vec<Embeddings>,
    triplet_loss: TripletLossReference,
}

fn embeddings(dim: usize, seed: u64) -> Result<Embeddings> {
    let config = EncoderConfig {
        dim,
        ..EncoderConfig::letters()
    };
    let enc = Encoder::new(config.clone(), seed)?;
    let reference = Reference::of(&enc)?;
    let inputs: Vec<Vec<f32>> = (0..3).map(|k| input(&enc, k as f32)).collect();
    let x = Tensor::from_vec(inputs.concat(), (3, 2 * dim, config.n_points), &Device::Cpu)?;
    let embeddings = reference.forward(&x)?.flatten_all()?.to_vec1::<f32>()?;
    let target: Vec<f32> = (0..config.embedding)
        .map(|k| (k as f32 * 0.1).cos())
        .collect();
    let xv = Var::from_tensor(&x.narrow(0, 0, 1)?)?;
    let t = Tensor::from_vec(target.clone(), (1, config.embedding), &Device::Cpu)?;
    let distance = ((reference.forward(xv.as_tensor())? - t)?
        .sqr()?
        .sum(D::Minus1)?
        + 1e-12)?
        .sqrt()?
        .sum_all()?;
    let grads = distance.backward()?;
    let input_gradient = grads
        .get(xv.as_tensor())
        .context("candle gave no input gradient")?
        .flatten_all()?
        .to_vec1::<f32>()?;
    Ok(Embeddings {
        dim,
        seed,
        parameter_checksum: parameter_checksum(&enc),
        inputs,
        embeddings,
        target,
        distance: distance.to_scalar::<f32>()?,
        input_gradient,
    })
}

fn triplet_loss(seed: u64, margin: f64) -> Result<TripletLossReference> {
    let enc = Encoder::new(EncoderConfig::letters(), seed)?;
    let reference = Reference::of(&enc)?;
    let triplets: Vec<[Vec<f32>; 3]> = (0..5)
        .map(|k| {
            let k = k as f32;
            // the positive far, the negative near: every triplet violates the margin
            [input(&enc, k), input(&enc, k + 1.7), input(&enc, k + 0.05)]
        })
        .collect();
    let (n, c, b) = (enc.config.n_points, 2 * enc.config.dim, triplets.len());
    let stacked: Vec<f32> = (0..3)
        .flat_map(|role| triplets.iter().flat_map(move |t| t[role].clone()))
        .collect();
    let x = Tensor::from_vec(stacked, (3 * b, c, n), &Device::Cpu)?;
    let e = reference.forward(&x)?;
    let dist = |u: &Tensor, v: &Tensor| -> candle_core::Result<Tensor> {
        ((u - v)?.sqr()?.sum(D::Minus1)? + 1e-9)?.sqrt()
    };
    let (a, p, q) = (
        e.narrow(0, 0, b)?,
        e.narrow(0, b, b)?,
        e.narrow(0, 2 * b, b)?,
    );
    let loss = ((dist(&a, &p)? - dist(&a, &q)?)? + margin)?
        .relu()?
        .mean_all()?;
    let store = loss.backward()?;
    let mut gradients = Vec::new();
    for (name, _, _) in enc.named_parameters() {
        // candle's convolution-kernel gradients are wrong for stride 2 with padding 2
        if name.starts_with("conv") && name.ends_with("weight") {
            continue;
        }
        let values = store
            .get(reference.var(&name).as_tensor())
            .with_context(|| format!("candle gave no gradient for {name}"))?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let indices: Vec<usize> = if values.len() <= FULL_GRADIENT_LEN {
            (0..values.len()).collect()
        } else {
            (0..SAMPLED_ENTRIES)
                .map(|j| j * values.len() / SAMPLED_ENTRIES)
                .collect()
        };
        gradients.push(Gradient {
            len: values.len(),
            values: indices.iter().map(|&i| values[i]).collect(),
            abs_sum: values.iter().map(|&v| v.abs() as f64).sum(),
            indices,
            name,
        });
    }
    Ok(TripletLossReference {
        seed,
        parameter_checksum: parameter_checksum(&enc),
        margin,
        triplets,
        loss: loss.to_scalar::<f32>()?,
        gradients,
    })
}

fn main() -> Result<()> {
    let fixture = Fixture {
        generated_by: "cargo run --manifest-path peers/Cargo.toml --bin candle_reference (candle 0.11)",
        embeddings: vec![embeddings(2, 11)?, embeddings(3, 11)?],
        triplet_loss: triplet_loss(4, 0.5)?,
    };
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../crates/siamese/tests/fixtures/candle-reference.json");
    let temporary = path.with_extension("json.tmp");
    std::fs::write(&temporary, serde_json::to_string(&fixture)?)
        .with_context(|| format!("writing {}", temporary.display()))?;
    std::fs::rename(&temporary, &path).with_context(|| format!("writing {}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}
