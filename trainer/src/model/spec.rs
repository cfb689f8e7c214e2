//! The JSON description of a network: layers, activations, padding, pooling, initialiser
//! and the whole model.

use burn::nn::Initializer;
use burn::tensor::{Tensor, activation};
use serde::{Deserialize, Serialize};

/// An element-wise activation function.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// `max(0, x)`.
    #[default]
    Relu,
    /// `x` for `x > 0`, else `eˣ − 1`.
    Elu,
    /// `ln(1 + eˣ)`.
    Softplus,
    /// `x / (1 + |x|)`.
    Softsign,
    /// Hyperbolic tangent.
    Tanh,
    /// Logistic sigmoid.
    Sigmoid,
    /// `eˣ`.
    Exponential,
    /// Identity.
    Linear,
}

impl Activation {
    /// Apply the activation.
    pub fn apply<const D: usize>(self, x: Tensor<D>) -> Tensor<D> {
        match self {
            Activation::Relu => activation::relu(x),
            Activation::Elu => activation::elu(x, 1.0),
            Activation::Softplus => activation::softplus(x, 1.0),
            Activation::Softsign => activation::softsign(x),
            Activation::Tanh => activation::tanh(x),
            Activation::Sigmoid => activation::sigmoid(x),
            Activation::Exponential => x.exp(),
            Activation::Linear => x,
        }
    }

    /// The interval the activation's output lives in (for target normalisation).
    pub fn range(self) -> (f64, f64) {
        match self {
            Activation::Sigmoid => (0.0, 1.0),
            Activation::Tanh | Activation::Softsign => (-1.0, 1.0),
            Activation::Relu | Activation::Softplus | Activation::Exponential => {
                (0.0, f64::INFINITY)
            }
            Activation::Elu => (-1.0, f64::INFINITY),
            Activation::Linear => (f64::NEG_INFINITY, f64::INFINITY),
        }
    }
}

/// Convolution padding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Padding {
    /// Keep the size (stride 1, odd kernels): `(k − 1)/2` zeros on every side.
    #[default]
    Same,
    /// No padding.
    Valid,
}

/// Pooling kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PoolKind {
    /// Maximum.
    #[default]
    Max,
    /// Mean.
    Avg,
}

/// One layer of a JSON model config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum LayerSpec {
    /// 2-D convolution, optional batch norm, activation.
    Conv {
        /// Output channels.
        filters: usize,
        /// Square kernel size.
        #[serde(default = "default_kernel")]
        kernel: usize,
        /// Stride.
        #[serde(default = "one")]
        stride: usize,
        /// Padding.
        #[serde(default)]
        padding: Padding,
        /// Activation after the (normalised) convolution.
        #[serde(default)]
        activation: Activation,
        /// Batch normalisation between convolution and activation.
        #[serde(default)]
        batch_norm: bool,
    },
    /// Square pooling window with stride equal to its size.
    Pool {
        /// Max or average.
        #[serde(default)]
        kind: PoolKind,
        /// Window size and stride.
        #[serde(default = "two")]
        size: usize,
    },
    /// Average over the whole feature map (`C × 1 × 1`).
    GlobalAvgPool,
    /// Flatten the feature map to a vector (implied before the first dense layer).
    Flatten,
    /// Fully connected layer.
    Dense {
        /// Output units.
        units: usize,
        /// Activation.
        #[serde(default)]
        activation: Activation,
    },
    /// Dropout (active only while training).
    Dropout {
        /// Probability of zeroing a unit.
        rate: f64,
    },
    /// One shared-weight tower applied to each view separately: the input's channels are split
    /// in two halves (view 1, view 2, as the `channels` layout stacks them), both go through the
    /// same `layers` (convolution, pooling, dropout, centre crop), and the two outputs are stacked as
    /// channels again, view 1 first.
    Siamese {
        /// The tower's layers.
        layers: Vec<LayerSpec>,
    },
    /// Horizontal correlation (cost volume) of the two halves of the channels (view 1's
    /// features, view 2's): one output channel per shift `d` in `min_shift..=max_shift` (feature
    /// pixels), the channel mean of `L(x + ⌈d/2⌉) · R(x − ⌊d/2⌋)` (see [`crate::stereo`]).
    Correlation {
        /// Largest shift (disparity), feature pixels.
        max_shift: i64,
        /// Smallest shift; default `−max_shift`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        min_shift: Option<i64>,
    },
    /// After a correlation: appends one channel, the *expected shift* at each pixel — the
    /// mean of the shift channels' positions (0 for the first, 1 for the last) weighted by a
    /// softmax over the channels with a learned sharpness ([`crate::stereo::expected_shift`]).
    /// A sub-pixel disparity estimate that later layers can read directly, instead of
    /// interpolating it from the channels themselves.
    ExpectedShift,
    /// Keep only the central `height × width` region of the map (rows and columns cut equally
    /// from both sides; an odd remainder is cut from the bottom and right). Both rigs aim at
    /// the target, so it sits at the middle of a correlation's (cyclopean) map: the crop keeps
    /// the target and its surroundings and drops the rest of the room, which a network could
    /// otherwise learn to read the distance from.
    CentreCrop {
        /// Rows kept.
        height: usize,
        /// Columns kept.
        width: usize,
    },
}

pub(super) fn default_kernel() -> usize {
    3
}
pub(super) fn one() -> usize {
    1
}
pub(super) fn two() -> usize {
    2
}

/// Weight initialiser for convolution and dense layers (burn's initialisers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitSpec {
    /// burn's default (Kaiming uniform with gain 1/√3, like PyTorch).
    #[default]
    Default,
    /// Kaiming (He) uniform, gain √2.
    KaimingUniform,
    /// Kaiming (He) normal, gain √2.
    KaimingNormal,
    /// Xavier (Glorot) uniform, gain 1.
    XavierUniform,
    /// Xavier (Glorot) normal, gain 1.
    XavierNormal,
}

impl InitSpec {
    pub(super) fn initializer(self) -> Option<Initializer> {
        let sqrt2 = std::f64::consts::SQRT_2;
        match self {
            InitSpec::Default => None,
            InitSpec::KaimingUniform => Some(Initializer::KaimingUniform {
                gain: sqrt2,
                fan_out_only: false,
            }),
            InitSpec::KaimingNormal => Some(Initializer::KaimingNormal {
                gain: sqrt2,
                fan_out_only: false,
            }),
            InitSpec::XavierUniform => Some(Initializer::XavierUniform { gain: 1.0 }),
            InitSpec::XavierNormal => Some(Initializer::XavierNormal { gain: 1.0 }),
        }
    }
}

/// A whole network: hidden layers, then a dense output layer sized to the target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// Hidden layers, feature-map layers first.
    pub layers: Vec<LayerSpec>,
    /// Activation of the output layer.
    #[serde(default = "linear")]
    pub output_activation: Activation,
    /// Weight initialiser.
    #[serde(default)]
    pub init: InitSpec,
}

pub(super) fn linear() -> Activation {
    Activation::Linear
}
