//! Convolutions as im2col and its adjoint, and the bias terms of every layer.

use super::architecture::{KERNEL, PADDING, STRIDE, conv_len};
use super::gemm::sized;
use super::layout::Layout;

/// Adds `bias` to every row of the row-major `rows x bias.len()` matrix `z`.
pub(crate) fn add_bias(z: &mut [f32], bias: &[f32]) {
    for row in z.chunks_exact_mut(bias.len()) {
        for (v, b) in row.iter_mut().zip(bias) {
            *v += b;
        }
    }
}

/// Column sums of the row-major `rows x width` matrix `g` (a bias gradient).
pub(crate) fn column_sums(g: &[f32], width: usize) -> Vec<f32> {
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
pub(crate) fn im2col(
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
pub(crate) fn col2im(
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
