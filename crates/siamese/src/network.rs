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

use gemm::Parallelism;

use crate::encoder::EncoderConfig;

/// Convolution kernel width.
pub const KERNEL: usize = 5;
/// Convolution stride.
pub const STRIDE: usize = 2;
/// Zero padding on each side of a convolution's input.
pub const PADDING: usize = 2;

/// Output length of one convolution over `len` positions (`ceil(len / 2)`).
pub const fn conv_len(len: usize) -> usize {
    (len + 2 * PADDING - KERNEL) / STRIDE + 1
}

/// Parameter names in storage order (sorted, as the initialiser draws them).
pub const PARAMETER_NAMES: [&str; 10] = [
    "conv1.bias",
    "conv1.weight",
    "conv2.bias",
    "conv2.weight",
    "conv3.bias",
    "conv3.weight",
    "fc1.bias",
    "fc1.weight",
    "fc2.bias",
    "fc2.weight",
];

const FC1_BIAS: usize = 6;
const FC1_WEIGHT: usize = 7;
const FC2_BIAS: usize = 8;
const FC2_WEIGHT: usize = 9;

const fn conv_bias(layer: usize) -> usize {
    2 * layer
}

const fn conv_weight(layer: usize) -> usize {
    2 * layer + 1
}

/// Sizes of every layer, derived from an [`EncoderConfig`].
#[derive(Clone, Copy, Debug)]
pub struct Geometry {
    /// Input channels of each convolution (`2·O`, then the previous layer's channels).
    pub conv_in: [usize; 3],
    /// Output channels of each convolution.
    pub conv_out: [usize; 3],
    /// Input length of each convolution, then the last one's output length.
    pub lens: [usize; 4],
    /// Width of `fc1`.
    pub hidden: usize,
    /// Embedding size.
    pub embedding: usize,
}

impl Geometry {
    /// The layer sizes of `config`.
    pub fn of(config: &EncoderConfig) -> Self {
        let c = config.channels;
        let mut lens = [config.n_points; 4];
        for k in 1..4 {
            lens[k] = conv_len(lens[k - 1]);
        }
        Geometry {
            conv_in: [config.input_channels(), c[0], c[1]],
            conv_out: c,
            lens,
            hidden: config.hidden,
            embedding: config.embedding,
        }
    }

    /// Values in one encoded input (`2·O x N`).
    pub fn input_len(&self) -> usize {
        self.conv_in[0] * self.lens[0]
    }

    /// Inputs of `fc1`: the last convolution's output, flattened.
    pub fn flat(&self) -> usize {
        self.conv_out[2] * self.lens[3]
    }

    /// Shape of every parameter, in [`PARAMETER_NAMES`] order.
    pub fn shapes(&self) -> Vec<Vec<usize>> {
        let mut shapes = Vec::with_capacity(PARAMETER_NAMES.len());
        for k in 0..3 {
            shapes.push(vec![self.conv_out[k]]);
            shapes.push(vec![self.conv_out[k], self.conv_in[k], KERNEL]);
        }
        shapes.push(vec![self.hidden]);
        shapes.push(vec![self.hidden, self.flat()]);
        shapes.push(vec![self.embedding]);
        shapes.push(vec![self.embedding, self.hidden]);
        shapes
    }
}

/// Where element `(batch b, position t, channel c)` of an activation lives:
/// `b·batch + t·position + c·channel`.
#[derive(Clone, Copy)]
struct Layout {
    batch: usize,
    position: usize,
    channel: usize,
}

impl Layout {
    /// The encoded input: channel-major per trajectory.
    fn channel_major(len: usize, channels: usize) -> Self {
        Layout {
            batch: channels * len,
            position: 1,
            channel: len,
        }
    }

    /// Between layers: position-major per trajectory.
    fn position_major(len: usize, channels: usize) -> Self {
        Layout {
            batch: channels * len,
            position: channels,
            channel: 1,
        }
    }
}

/// A read-only matrix: element `(i, j)` at `data[i·rs + j·cs]`.
#[derive(Clone, Copy)]
struct Mat<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    rs: usize,
    cs: usize,
}

impl<'a> Mat<'a> {
    fn row_major(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Mat {
            data,
            rows,
            cols,
            rs: cols,
            cs: 1,
        }
    }

    fn t(self) -> Self {
        Mat {
            rows: self.cols,
            cols: self.rows,
            rs: self.cs,
            cs: self.rs,
            ..self
        }
    }
}

/// `dst = a · b`, or `dst += a · b` when `accumulate`; `dst` is row-major `a.rows x b.cols`.
fn matmul(dst: &mut [f32], a: Mat, b: Mat, accumulate: bool, parallelism: Parallelism) {
    assert_eq!(a.cols, b.rows, "inner dimensions of a matrix product");
    assert!(
        dst.len() >= a.rows * b.cols,
        "product's destination too small"
    );
    for m in [&a, &b] {
        if m.rows > 0 && m.cols > 0 {
            assert!(
                (m.rows - 1) * m.rs + (m.cols - 1) * m.cs < m.data.len(),
                "matrix view outside its data"
            );
        }
    }
    if a.rows == 0 || b.cols == 0 {
        return;
    }
    if a.cols == 0 {
        if !accumulate {
            dst[..a.rows * b.cols].fill(0.0);
        }
        return;
    }
    // SAFETY: the asserts above keep every index gemm touches inside `dst`, `a.data` and
    // `b.data`; `dst` is borrowed mutably, so it aliases neither input.
    unsafe {
        gemm::gemm(
            a.rows,
            b.cols,
            a.cols,
            dst.as_mut_ptr(),
            1,
            b.cols as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
}

/// `e^x` to within 2 ulp for `|x| <= 87` (saturating beyond), branch-free so a loop over a
/// slice vectorises (the libm call does not, and was 6 % of a training step).
#[inline(always)]
fn exp(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    // ln 2 split so that k·LN2_HI is exact for the k that occur
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // adding and subtracting 1.5·2^23 rounds to the nearest integer
    const ROUND: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 87.0);
    // k + ROUND: its low mantissa bits hold k as an integer
    let shifted = x * LOG2E + ROUND;
    let k = shifted - ROUND;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    // e^r on |r| <= ln2 / 2: Taylor to degree 6 (relative error < 2e-7 there)
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    // 2^k from those bits: integer lane arithmetic, where `k as i32` (a saturating conversion)
    // was done one lane at a time
    let biased = shifted
        .to_bits()
        .wrapping_sub(ROUND.to_bits())
        .wrapping_add(127);
    let scale = f32::from_bits(biased << 23);
    p * scale
}

/// `pre ⊙ sigmoid(pre)` into `out`, with the sigmoid kept in `sigmoid` for the backward pass.
fn silu(pre: &[f32], out: &mut Vec<f32>, sigmoid: &mut Vec<f32>) {
    sized(sigmoid, pre.len());
    sized(out, pre.len());
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        unsafe { silu_avx2(pre, out, sigmoid) };
        return;
    }
    silu_lanes(pre, out, sigmoid);
}

/// [`silu_lanes`] compiled for AVX2: the same operations per element (no fused multiply-adds),
/// so the same numbers, eight at a time instead of four.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn silu_avx2(pre: &[f32], out: &mut [f32], sigmoid: &mut [f32]) {
    silu_lanes(pre, out, sigmoid);
}

#[inline(always)]
fn silu_lanes(pre: &[f32], out: &mut [f32], sigmoid: &mut [f32]) {
    for ((o, s), &z) in out.iter_mut().zip(sigmoid.iter_mut()).zip(pre) {
        *s = 1.0 / (1.0 + exp(-z));
        *o = z * *s;
    }
}

/// `g ⊙ silu'(pre)` in place, from the kept sigmoid.
fn silu_backward(g: &mut [f32], pre: &[f32], sigmoid: &[f32]) {
    for ((g, z), s) in g.iter_mut().zip(pre).zip(sigmoid) {
        *g *= s * (1.0 + z * (1.0 - s));
    }
}

/// Adds `bias` to every row of the row-major `rows x bias.len()` matrix `z`.
fn add_bias(z: &mut [f32], bias: &[f32]) {
    for row in z.chunks_exact_mut(bias.len()) {
        for (v, b) in row.iter_mut().zip(bias) {
            *v += b;
        }
    }
}

/// Column sums of the row-major `rows x width` matrix `g` (a bias gradient).
fn column_sums(g: &[f32], width: usize) -> Vec<f32> {
    let mut sums = vec![0.0f32; width];
    for row in g.chunks_exact(width) {
        for (s, v) in sums.iter_mut().zip(row) {
            *s += v;
        }
    }
    sums
}

/// Index into an input of `len` positions read by output position `t`, kernel tap `k`.
fn tap(t: usize, k: usize, len: usize) -> Option<usize> {
    (STRIDE * t + k).checked_sub(PADDING).filter(|&s| s < len)
}

/// Receptive fields as rows into `patches`: `[batch·T][KERNEL·channels]`, columns ordered
/// `[kernel][in]` (so a position-major input is copied a run of channels at a time), zero where
/// the input is padded.
fn im2col(
    x: &[f32],
    layout: Layout,
    batch: usize,
    len: usize,
    channels: usize,
    patches: &mut Vec<f32>,
) {
    let out_len = conv_len(len);
    let width = channels * KERNEL;
    sized(patches, batch * out_len * width);
    for (r, row) in patches.chunks_exact_mut(width).enumerate() {
        let (b, t) = (r / out_len, r % out_len);
        for k in 0..KERNEL {
            let dst = &mut row[k * channels..(k + 1) * channels];
            match tap(t, k, len) {
                None => dst.fill(0.0),
                Some(src) => {
                    let base = b * layout.batch + src * layout.position;
                    if layout.channel == 1 {
                        dst.copy_from_slice(&x[base..base + channels]);
                    } else {
                        for (c, v) in dst.iter_mut().enumerate() {
                            *v = x[base + c * layout.channel];
                        }
                    }
                }
            }
        }
    }
}

/// The adjoint of [`im2col`]: patch gradients summed back onto the input they were read from.
fn col2im(
    patches: &[f32],
    layout: Layout,
    batch: usize,
    len: usize,
    channels: usize,
    x: &mut Vec<f32>,
) {
    let out_len = conv_len(len);
    let width = channels * KERNEL;
    x.clear();
    x.resize(batch * layout.batch, 0.0);
    for (r, row) in patches.chunks_exact(width).enumerate() {
        let (b, t) = (r / out_len, r % out_len);
        for k in 0..KERNEL {
            if let Some(src) = tap(t, k, len) {
                let base = b * layout.batch + src * layout.position;
                let from = &row[k * channels..(k + 1) * channels];
                if layout.channel == 1 {
                    for (v, g) in x[base..base + channels].iter_mut().zip(from) {
                        *v += g;
                    }
                } else {
                    for (c, g) in from.iter().enumerate() {
                        x[base + c * layout.channel] += g;
                    }
                }
            }
        }
    }
}

/// Columns of a `rows x (a·b)` matrix, read as `[a][b]`, reordered to `[b][a]`.
fn swap_column_blocks(m: &[f32], rows: usize, a: usize, b: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; m.len()];
    for r in 0..rows {
        let (src, dst) = (
            &m[r * a * b..(r + 1) * a * b],
            &mut out[r * a * b..(r + 1) * a * b],
        );
        for i in 0..a {
            for j in 0..b {
                dst[j * a + i] = src[i * b + j];
            }
        }
    }
    out
}

/// How parameter `index` (of [`PARAMETER_NAMES`]) is laid out in the network: `(rows, a, b)`
/// when the file's columns, read as `[a][b]`, are `[b][a]` in the network (a convolution's
/// `[in][kernel]` becomes `[kernel][in]`, `fc1`'s `[channel][t]` becomes `[t][channel]`); `None`
/// where both layouts agree.
fn column_blocks(geometry: &Geometry, index: usize) -> Option<(usize, usize, usize)> {
    match index {
        1 | 3 | 5 => {
            let k = index / 2;
            Some((geometry.conv_out[k], geometry.conv_in[k], KERNEL))
        }
        FC1_WEIGHT => Some((geometry.hidden, geometry.conv_out[2], geometry.lens[3])),
        _ => None,
    }
}

/// Parameter `index` (of [`PARAMETER_NAMES`]) from the network's layout to the file's.
pub fn to_file_layout(geometry: &Geometry, index: usize, values: &[f32]) -> Vec<f32> {
    match column_blocks(geometry, index) {
        Some((rows, a, b)) => swap_column_blocks(values, rows, b, a),
        None => values.to_vec(),
    }
}

/// Parameter `index` (of [`PARAMETER_NAMES`]) from the file's layout to the network's.
pub fn from_file_layout(geometry: &Geometry, index: usize, values: &[f32]) -> Vec<f32> {
    match column_blocks(geometry, index) {
        Some((rows, a, b)) => swap_column_blocks(values, rows, a, b),
        None => values.to_vec(),
    }
}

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

/// `out` resized to `len` values without clearing them: for outputs written in full.
fn sized(out: &mut Vec<f32>, len: usize) -> &mut Vec<f32> {
    out.resize(len, 0.0);
    out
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
