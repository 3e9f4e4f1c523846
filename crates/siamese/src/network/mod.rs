//! The encoder's arithmetic on plain `f32` slices: a batched forward pass, and a backward pass to
//! the weights (training) and to the input (the learned metric's gradient). Convolutions are
//! im2col followed by one matrix product over the whole batch (the `gemm` crate, which picks
//! AVX2/AVX-512 kernels at run time), so a training step is a handful of large products instead
//! of thousands of small operations.
//!
//! Activations between layers are position-major (`[batch][t][channel]`), the layout the matrix
//! products produce. Parameters are held in the order that layout wants — a convolution's weight
//! `[out][kernel][in]`, `fc1`'s columns position-major — and converted to the weights file's
//! (PyTorch's) layout, `[out][in][kernel]` and channel-major `fc1` columns, only when saved or
//! loaded ([`to_file_layout`], [`from_file_layout`]).

mod activation;
mod architecture;
mod conv;
mod gemm;
mod layout;

use ::gemm::Parallelism;

use activation::{silu, silu_backward};
pub use architecture::{
    EncoderConfig, Geometry, KERNEL, PADDING, PARAMETER_NAMES, STRIDE, conv_len,
};
use architecture::{FC1_BIAS, FC1_WEIGHT, FC2_BIAS, FC2_WEIGHT, conv_bias, conv_weight};
use conv::{add_bias, col2im, column_sums, im2col};
use gemm::{Mat, matmul, sized};
use layout::Layout;
pub use layout::{from_file_layout, to_file_layout};

/// What a backward pass needs from its forward pass, and buffers both passes reuse (a training
/// loop keeps one, so steps do not return megabytes to the allocator and fault them back in).
#[derive(Default)]
pub struct Cache {
    batch: usize,
    /// im2col of each convolution's input.
    patches: [Vec<f32>; 3],
    /// Pre-activations of each convolution, `[batch·T][out]`.
    conv_pre: [Vec<f32>; 3],
    conv_sigmoid: [Vec<f32>; 3],
    /// The last convolution's output, `[batch][T][channel]`: `fc1`'s input.
    flat: Vec<f32>,
    hidden_pre: Vec<f32>,
    hidden_sigmoid: Vec<f32>,
    hidden: Vec<f32>,
    /// Backward scratch: patch gradients and activation gradients.
    g_patches: Vec<f32>,
    g_activation: Vec<f32>,
}

/// What to differentiate in [`backward`].
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Wrt {
    /// The parameters (training).
    Parameters,
    /// The input (the learned metric's gradient).
    Input,
}

/// The embeddings `[batch][embedding]` of `batch` encoded inputs laid end to end; `cache` keeps
/// what [`backward`] needs.
pub fn forward(
    geometry: &Geometry,
    params: &[Vec<f32>],
    input: &[f32],
    batch: usize,
    parallelism: Parallelism,
    cache: &mut Cache,
) -> Vec<f32> {
    assert_eq!(
        input.len(),
        batch * geometry.input_len(),
        "encoder input size"
    );
    cache.batch = batch;
    let mut activation = std::mem::take(&mut cache.flat);
    for k in 0..3 {
        let (len, c_in, c_out) = (geometry.lens[k], geometry.conv_in[k], geometry.conv_out[k]);
        let out_len = geometry.lens[k + 1];
        let (x, layout) = if k == 0 {
            (input, Layout::channel_major(len, c_in))
        } else {
            (activation.as_slice(), Layout::position_major(len, c_in))
        };
        im2col(x, layout, batch, len, c_in, &mut cache.patches[k]);
        let width = c_in * KERNEL;
        let z = sized(&mut cache.conv_pre[k], batch * out_len * c_out);
        matmul(
            z,
            Mat::row_major(&cache.patches[k], batch * out_len, width),
            Mat::row_major(&params[conv_weight(k)], c_out, width).t(),
            false,
            parallelism,
        );
        add_bias(z, &params[conv_bias(k)]);
        silu(
            &cache.conv_pre[k],
            &mut activation,
            &mut cache.conv_sigmoid[k],
        );
    }
    cache.flat = activation;
    let (hidden_width, embedding, flat_len) =
        (geometry.hidden, geometry.embedding, geometry.flat());
    let hidden_pre = sized(&mut cache.hidden_pre, batch * hidden_width);
    matmul(
        hidden_pre,
        Mat::row_major(&cache.flat, batch, flat_len),
        Mat::row_major(&params[FC1_WEIGHT], hidden_width, flat_len).t(),
        false,
        parallelism,
    );
    add_bias(hidden_pre, &params[FC1_BIAS]);
    silu(
        &cache.hidden_pre,
        &mut cache.hidden,
        &mut cache.hidden_sigmoid,
    );
    let mut out = vec![0.0f32; batch * embedding];
    matmul(
        &mut out,
        Mat::row_major(&cache.hidden, batch, hidden_width),
        Mat::row_major(&params[FC2_WEIGHT], embedding, hidden_width).t(),
        false,
        parallelism,
    );
    add_bias(&mut out, &params[FC2_BIAS]);
    out
}

/// Weight and bias gradients of a linear map `output = input Wᵀ + b` (a dense layer, or a
/// convolution on its im2col patches) from the gradient of its output: `(g_outᵀ input, column
/// sums of g_out)`, with `g_out` `[rows][outputs]` and `input` `[rows][inputs]`.
fn linear_parameter_gradients(
    g_out: &[f32],
    input: &[f32],
    (rows, outputs, inputs): (usize, usize, usize),
    parallelism: Parallelism,
) -> (Vec<f32>, Vec<f32>) {
    let mut gw = vec![0.0f32; outputs * inputs];
    matmul(
        &mut gw,
        Mat::row_major(g_out, rows, outputs).t(),
        Mat::row_major(input, rows, inputs),
        false,
        parallelism,
    );
    (gw, column_sums(g_out, outputs))
}

/// Backward pass from `g_embedding` (`[batch][embedding]`) through the pass [`forward`] left in
/// `cache`: the gradient of every parameter (in [`PARAMETER_NAMES`] order) for
/// [`Wrt::Parameters`], or of the input (its layout) for [`Wrt::Input`].
pub fn backward(
    geometry: &Geometry,
    params: &[Vec<f32>],
    cache: &mut Cache,
    g_embedding: &[f32],
    wrt: Wrt,
    parallelism: Parallelism,
) -> Vec<Vec<f32>> {
    let batch = cache.batch;
    let (hidden_width, embedding, flat_len) =
        (geometry.hidden, geometry.embedding, geometry.flat());
    let weights = wrt == Wrt::Parameters;
    let mut grads: Vec<Vec<f32>> = vec![Vec::new(); PARAMETER_NAMES.len()];
    let g_e = Mat::row_major(g_embedding, batch, embedding);
    if weights {
        (grads[FC2_WEIGHT], grads[FC2_BIAS]) = linear_parameter_gradients(
            g_embedding,
            &cache.hidden,
            (batch, embedding, hidden_width),
            parallelism,
        );
    }
    let mut g_hidden = vec![0.0f32; batch * hidden_width];
    matmul(
        &mut g_hidden,
        g_e,
        Mat::row_major(&params[FC2_WEIGHT], embedding, hidden_width),
        false,
        parallelism,
    );
    silu_backward(&mut g_hidden, &cache.hidden_pre, &cache.hidden_sigmoid);
    let g_h = Mat::row_major(&g_hidden, batch, hidden_width);
    if weights {
        (grads[FC1_WEIGHT], grads[FC1_BIAS]) = linear_parameter_gradients(
            &g_hidden,
            &cache.flat,
            (batch, hidden_width, flat_len),
            parallelism,
        );
    }
    let mut g = std::mem::take(&mut cache.g_activation);
    matmul(
        sized(&mut g, batch * flat_len),
        g_h,
        Mat::row_major(&params[FC1_WEIGHT], hidden_width, flat_len),
        false,
        parallelism,
    );
    let mut g_patches = std::mem::take(&mut cache.g_patches);
    for k in (0..3).rev() {
        let (len, c_in, c_out) = (geometry.lens[k], geometry.conv_in[k], geometry.conv_out[k]);
        let rows = batch * geometry.lens[k + 1];
        let width = c_in * KERNEL;
        silu_backward(&mut g, &cache.conv_pre[k], &cache.conv_sigmoid[k]);
        let g_z = Mat::row_major(&g, rows, c_out);
        if weights {
            (grads[conv_weight(k)], grads[conv_bias(k)]) = linear_parameter_gradients(
                &g,
                &cache.patches[k],
                (rows, c_out, width),
                parallelism,
            );
        }
        if k == 0 && weights {
            break;
        }
        matmul(
            sized(&mut g_patches, rows * width),
            g_z,
            Mat::row_major(&params[conv_weight(k)], c_out, width),
            false,
            parallelism,
        );
        let layout = if k == 0 {
            Layout::channel_major(len, c_in)
        } else {
            Layout::position_major(len, c_in)
        };
        col2im(&g_patches, layout, batch, len, c_in, &mut g);
    }
    cache.g_patches = g_patches;
    if weights {
        cache.g_activation = g;
        grads
    } else {
        vec![g]
    }
}

#[cfg(test)]
mod tests {
    use super::activation::exp;
    use super::*;

    #[test]
    fn im2col_and_col2im_are_adjoint() {
        // <im2col(x), p> = <x, col2im(p)> for both layouts
        let (batch, len, channels) = (2, 9, 3);
        let x: Vec<f32> = (0..batch * len * channels)
            .map(|i| (i as f32 * 0.7).sin())
            .collect();
        for layout in [
            Layout::channel_major(len, channels),
            Layout::position_major(len, channels),
        ] {
            let mut p = Vec::new();
            im2col(&x, layout, batch, len, channels, &mut p);
            let q: Vec<f32> = (0..p.len()).map(|i| (i as f32 * 0.3).cos()).collect();
            let mut back = Vec::new();
            col2im(&q, layout, batch, len, channels, &mut back);
            let lhs: f32 = p.iter().zip(&q).map(|(a, b)| a * b).sum();
            let rhs: f32 = x.iter().zip(&back).map(|(a, b)| a * b).sum();
            assert!(
                (lhs - rhs).abs() < 1e-4 * lhs.abs().max(1.0),
                "{lhs} vs {rhs}"
            );
        }
    }

    #[test]
    fn file_layout_round_trips() {
        let geometry = Geometry::of(&EncoderConfig::letters());
        for (index, shape) in geometry.shapes().iter().enumerate() {
            let count: usize = shape.iter().product();
            let w: Vec<f32> = (0..count).map(|i| i as f32).collect();
            let network = from_file_layout(&geometry, index, &w);
            if index % 2 == 1 && index != FC2_WEIGHT {
                assert_ne!(network, w, "{}", PARAMETER_NAMES[index]);
            }
            assert_eq!(to_file_layout(&geometry, index, &network), w);
        }
    }

    #[test]
    fn exp_is_accurate() {
        for i in -8700..=8700 {
            let x = i as f32 * 0.01;
            let (approx, exact) = (exp(x), (x as f64).exp());
            assert!(
                ((approx as f64 - exact) / exact).abs() < 4e-7,
                "exp({x}) = {approx}, expected {exact}"
            );
        }
        assert_eq!(exp(-200.0), exp(-87.0));
    }

    #[test]
    fn exp_takes_2_to_the_k_from_the_rounding_bits_exactly() {
        // the integer conversion it replaced: `2^k` built from `k as i32`
        let by_conversion = |x: f32| {
            let x = x.clamp(-87.0, 87.0);
            let k = (x * std::f32::consts::LOG2_E + 12_582_912.0) - 12_582_912.0;
            f32::from_bits(((k as i32 + 127) as u32) << 23)
        };
        let by_bits = |x: f32| {
            let x = x.clamp(-87.0, 87.0);
            let shifted = x * std::f32::consts::LOG2_E + 12_582_912.0;
            f32::from_bits(
                shifted
                    .to_bits()
                    .wrapping_sub(12_582_912.0f32.to_bits())
                    .wrapping_add(127)
                    << 23,
            )
        };
        for i in -100_000..=100_000 {
            let x = i as f32 * 0.001;
            assert_eq!(by_bits(x).to_bits(), by_conversion(x).to_bits(), "x = {x}");
        }
    }

    #[test]
    fn long_inner_dimensions_are_summed_block_by_block_correctly() {
        // k = 1100 is three blocks; a transposed `a` exercises the column offset by `cs`
        let (m, k, n) = (3, 1100, 2);
        let at: Vec<f32> = (0..k * m)
            .map(|i| ((i * 7 % 13) as f32 - 6.0) / 8.0)
            .collect();
        let b: Vec<f32> = (0..k * n)
            .map(|i| ((i * 5 % 11) as f32 - 5.0) / 4.0)
            .collect();
        let mut c = vec![1.0f32; m * n];
        matmul(
            &mut c,
            Mat::row_major(&at, k, m).t(),
            Mat::row_major(&b, k, n),
            true,
            Parallelism::None,
        );
        for i in 0..m {
            for j in 0..n {
                let exact: f64 = (0..k)
                    .map(|p| at[p * m + i] as f64 * b[p * n + j] as f64)
                    .sum::<f64>()
                    + 1.0;
                assert!(
                    (c[i * n + j] as f64 - exact).abs() < 1e-3,
                    "({i}, {j}): {} vs {exact}",
                    c[i * n + j]
                );
            }
        }
    }

    #[test]
    fn matmul_handles_transposed_views() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 2 x 3
        let b = [1.0, 0.0, 2.0, 1.0, 0.0, 3.0]; // 3 x 2
        let mut c = [0.0f32; 4];
        matmul(
            &mut c,
            Mat::row_major(&a, 2, 3),
            Mat::row_major(&b, 3, 2),
            false,
            Parallelism::None,
        );
        assert_eq!(c, [5.0, 11.0, 14.0, 23.0]);
        // (a^T)^T · b via a transposed view of the transpose's storage
        let at = [1.0, 4.0, 2.0, 5.0, 3.0, 6.0]; // 3 x 2 = a^T
        let mut d = [1.0f32; 4];
        matmul(
            &mut d,
            Mat::row_major(&at, 3, 2).t(),
            Mat::row_major(&b, 3, 2),
            true,
            Parallelism::None,
        );
        assert_eq!(d, [6.0, 12.0, 15.0, 24.0]);
    }
}
