//! Where values live: activations between layers ([`Layout`]) and each parameter in the
//! network's order against the weights file's (PyTorch's).

use super::architecture::{FC1_WEIGHT, Geometry, KERNEL};

/// Where element `(batch b, position t, channel c)` of an activation lives:
/// `b·batch + t·position + c·channel`.
#[derive(Clone, Copy)]
pub(crate) struct Layout {
    pub(crate) batch: usize,
    pub(crate) position: usize,
    pub(crate) channel: usize,
}

impl Layout {
    /// The encoded input: channel-major per trajectory.
    pub(crate) fn channel_major(len: usize, channels: usize) -> Self {
        Layout {
            batch: channels * len,
            position: 1,
            channel: len,
        }
    }

    /// Between layers: position-major per trajectory.
    pub(crate) fn position_major(len: usize, channels: usize) -> Self {
        Layout {
            batch: channels * len,
            position: channels,
            channel: 1,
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
