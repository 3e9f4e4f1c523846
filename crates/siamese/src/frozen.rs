//! [`FrozenEncoder`]: the trained encoder's forward pass and its input gradient in plain Rust,
//! for scoring one trajectory at a time. candle's per-operation overhead dominates on tensors this
//! small (a forward and backward pass through candle took ~1.1 ms, most of a GD update); the same
//! arithmetic in loops over contiguous `f32` slices takes a fraction of that. Training keeps
//! candle (batched, autograd); a test holds both paths to the same numbers.

use candle_core::Tensor;

use crate::encoder::Encoder;
use crate::error::{Result, SiameseError};

const KERNEL: usize = 5;
const STRIDE: usize = 2;
const PADDING: usize = 2;

/// One 1-D convolution (kernel 5, stride 2, padding 2).
struct Conv {
    input: usize,
    output: usize,
    /// `[output][input][KERNEL]`.
    weight: Vec<f32>,
    bias: Vec<f32>,
}

/// One dense layer.
struct Dense {
    input: usize,
    output: usize,
    /// `[output][input]`.
    weight: Vec<f32>,
    bias: Vec<f32>,
}

/// The encoder's weights as plain arrays.
pub struct FrozenEncoder {
    convs: Vec<Conv>,
    fc1: Dense,
    fc2: Dense,
    n_points: usize,
}

/// Pre-activations of one forward pass: all the input gradient needs.
struct Trace {
    /// Pre-activation of each convolution.
    conv_pre: Vec<Vec<f32>>,
    /// Lengths of each convolution's input.
    lengths: Vec<usize>,
    fc1_pre: Vec<f32>,
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

fn silu(x: f32) -> f32 {
    x * sigmoid(x)
}

/// `d silu / dx`.
fn silu_slope(x: f32) -> f32 {
    let s = sigmoid(x);
    s * (1.0 + x * (1.0 - s))
}

fn values(t: &Tensor) -> Result<Vec<f32>> {
    Ok(t.flatten_all()?.to_vec1::<f32>()?)
}

fn conv_len(len: usize) -> usize {
    (len + 2 * PADDING - KERNEL) / STRIDE + 1
}

/// `sum a_i b_i` with eight partial sums, so the compiler can vectorise it.
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            lanes[l] += x[l] * y[l];
        }
    }
    let tail: f32 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    lanes.iter().sum::<f32>() + tail
}

/// `y += alpha x`.
fn axpy(y: &mut [f32], alpha: f32, x: &[f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

impl Conv {
    /// The receptive fields as rows (`out_len x input·KERNEL`, im2col), zero where padded.
    fn patches(&self, x: &[f32], len: usize) -> Vec<f32> {
        let out_len = conv_len(len);
        let width = self.input * KERNEL;
        let mut p = vec![0.0f32; out_len * width];
        for t in 0..out_len {
            let row = &mut p[t * width..(t + 1) * width];
            for i in 0..self.input {
                let xi = &x[i * len..(i + 1) * len];
                for k in 0..KERNEL {
                    if let Some(src) = (STRIDE * t + k).checked_sub(PADDING)
                        && src < len
                    {
                        row[i * KERNEL + k] = xi[src];
                    }
                }
            }
        }
        p
    }

    fn forward(&self, x: &[f32], len: usize) -> Vec<f32> {
        let out_len = conv_len(len);
        let width = self.input * KERNEL;
        let patches = self.patches(x, len);
        let mut z = vec![0.0f32; self.output * out_len];
        for o in 0..self.output {
            let w = &self.weight[o * width..(o + 1) * width];
            for t in 0..out_len {
                z[o * out_len + t] = self.bias[o] + dot(w, &patches[t * width..(t + 1) * width]);
            }
        }
        z
    }

    /// Gradient with respect to the input from the gradient `g` of the pre-activation.
    fn backward(&self, g: &[f32], len: usize) -> Vec<f32> {
        let out_len = conv_len(len);
        let width = self.input * KERNEL;
        // gradient of the patches: row t = sum_o g[o][t] W[o]
        let mut gp = vec![0.0f32; out_len * width];
        for o in 0..self.output {
            let w = &self.weight[o * width..(o + 1) * width];
            for t in 0..out_len {
                axpy(&mut gp[t * width..(t + 1) * width], g[o * out_len + t], w);
            }
        }
        // scatter the patches back (col2im)
        let mut gx = vec![0.0f32; self.input * len];
        for t in 0..out_len {
            let row = &gp[t * width..(t + 1) * width];
            for i in 0..self.input {
                for k in 0..KERNEL {
                    if let Some(src) = (STRIDE * t + k).checked_sub(PADDING)
                        && src < len
                    {
                        gx[i * len + src] += row[i * KERNEL + k];
                    }
                }
            }
        }
        gx
    }
}

impl Dense {
    fn forward(&self, x: &[f32]) -> Vec<f32> {
        (0..self.output)
            .map(|o| self.bias[o] + dot(&self.weight[o * self.input..(o + 1) * self.input], x))
            .collect()
    }

    fn backward(&self, g: &[f32]) -> Vec<f32> {
        let mut gx = vec![0.0f32; self.input];
        for (o, go) in g.iter().enumerate() {
            axpy(
                &mut gx,
                *go,
                &self.weight[o * self.input..(o + 1) * self.input],
            );
        }
        gx
    }
}

impl FrozenEncoder {
    /// Copies the weights of `encoder`.
    pub fn of(encoder: &Encoder) -> Result<Self> {
        let named = encoder.named_tensors()?;
        let get = |name: &str| -> Result<Vec<f32>> {
            named
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, t)| values(t))
                .ok_or_else(|| SiameseError::Invalid(format!("encoder has no variable {name}")))?
        };
        let c = encoder.config.channels;
        let inputs = [2 * encoder.config.dim, c[0], c[1]];
        let convs = (0..3)
            .map(|k| {
                Ok(Conv {
                    input: inputs[k],
                    output: c[k],
                    weight: get(&format!("conv{}.weight", k + 1))?,
                    bias: get(&format!("conv{}.bias", k + 1))?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let len = (0..3).fold(encoder.config.n_points, |l, _| conv_len(l));
        let fc1 = Dense {
            input: c[2] * len,
            output: encoder.config.hidden,
            weight: get("fc1.weight")?,
            bias: get("fc1.bias")?,
        };
        let fc2 = Dense {
            input: encoder.config.hidden,
            output: encoder.config.embedding,
            weight: get("fc2.weight")?,
            bias: get("fc2.bias")?,
        };
        for (name, ok) in [
            (
                "conv weights",
                convs
                    .iter()
                    .all(|c| c.weight.len() == c.output * c.input * KERNEL),
            ),
            ("fc1.weight", fc1.weight.len() == fc1.input * fc1.output),
            ("fc2.weight", fc2.weight.len() == fc2.input * fc2.output),
        ] {
            if !ok {
                return Err(SiameseError::Invalid(format!(
                    "{name} do not fit the encoder's configuration"
                )));
            }
        }
        Ok(FrozenEncoder {
            convs,
            fc1,
            fc2,
            n_points: encoder.config.n_points,
        })
    }

    fn trace(&self, input: &[f32]) -> Result<(Vec<f32>, Trace)> {
        let channels = self.convs[0].input;
        if input.len() != channels * self.n_points {
            return Err(SiameseError::Invalid(format!(
                "encoder input of {} values, expected {channels} x {}",
                input.len(),
                self.n_points
            )));
        }
        let mut x = input.to_vec();
        let mut len = self.n_points;
        let (mut conv_pre, mut lengths) = (Vec::new(), Vec::new());
        for conv in &self.convs {
            let z = conv.forward(&x, len);
            lengths.push(len);
            len = conv_len(len);
            x = z.iter().map(|&v| silu(v)).collect();
            conv_pre.push(z);
        }
        let fc1_pre = self.fc1.forward(&x);
        let hidden: Vec<f32> = fc1_pre.iter().map(|&v| silu(v)).collect();
        let embedding = self.fc2.forward(&hidden);
        Ok((
            embedding,
            Trace {
                conv_pre,
                lengths,
                fc1_pre,
            },
        ))
    }

    /// The embedding of one encoded trajectory (`2·O x N`, row-major).
    pub fn embed(&self, input: &[f32]) -> Result<Vec<f32>> {
        Ok(self.trace(input)?.0)
    }

    /// `||S(input) - target||` (with the training code's `1e-12` inside the root) and its
    /// gradient with respect to `input`.
    pub fn distance_and_gradient(&self, input: &[f32], target: &[f32]) -> Result<(f32, Vec<f32>)> {
        let (e, trace) = self.trace(input)?;
        let squared: f32 = e.iter().zip(target).map(|(a, b)| (a - b) * (a - b)).sum();
        let distance = (squared + 1e-12).sqrt();
        let g_embedding: Vec<f32> = e
            .iter()
            .zip(target)
            .map(|(a, b)| (a - b) / distance)
            .collect();
        let g_hidden = self.fc2.backward(&g_embedding);
        let g_fc1: Vec<f32> = g_hidden
            .iter()
            .zip(&trace.fc1_pre)
            .map(|(g, &z)| g * silu_slope(z))
            .collect();
        let mut g = self.fc1.backward(&g_fc1);
        for (k, conv) in self.convs.iter().enumerate().rev() {
            let g_pre: Vec<f32> = g
                .iter()
                .zip(&trace.conv_pre[k])
                .map(|(g, &z)| g * silu_slope(z))
                .collect();
            g = conv.backward(&g_pre, trace.lengths[k]);
        }
        Ok((distance, g))
    }
}
