//! The network's shape: the architecture a weights file declares ([`EncoderConfig`]), the
//! layer sizes it implies ([`Geometry`]) and the parameters' names in storage order.

use serde::{Deserialize, Serialize};

/// Shape of the network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EncoderConfig {
    /// Position dimension `O` (input channels are `2·O`, `3·O` with accelerations).
    pub dim: usize,
    /// Points per trajectory `N`.
    pub n_points: usize,
    /// Channels of the three convolutions.
    pub channels: [usize; 3],
    /// Width of the hidden dense layer.
    pub hidden: usize,
    /// Embedding size `h`.
    pub embedding: usize,
    /// Whether accelerations are input channels too (a recipe's `accelerations`; measured,
    /// not shipped: see the crate README).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub accelerations: bool,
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
            accelerations: false,
        }
    }

    /// Input channels: positions and velocities (and accelerations) of each dimension.
    pub fn input_channels(&self) -> usize {
        self.dim * crate::frame::channels_per_dim(self.accelerations)
    }
}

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

pub(crate) const FC1_BIAS: usize = 6;
pub(crate) const FC1_WEIGHT: usize = 7;
pub(crate) const FC2_BIAS: usize = 8;
pub(crate) const FC2_WEIGHT: usize = 9;

pub(crate) const fn conv_bias(layer: usize) -> usize {
    2 * layer
}

pub(crate) const fn conv_weight(layer: usize) -> usize {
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
