//! The burn module a model description builds: its layers and the forward pass.

use burn::module::{Module, Param};
use burn::nn::conv::Conv2d;
use burn::nn::pool::{AdaptiveAvgPool2d, AvgPool2d, MaxPool2d};
use burn::nn::{BatchNorm, Dropout, Linear};
use burn::tensor::{Device, Tensor};

use super::spec::Activation;

/// Convolution, optional batch norm, activation.
#[derive(Module, Debug)]
pub struct ConvBlock {
    /// The convolution.
    pub conv: Conv2d,
    /// Batch normalisation, when configured.
    pub norm: Option<BatchNorm>,
    #[module(skip)]
    pub(super) activation: Activation,
}

/// Dense layer and activation.
#[derive(Module, Debug)]
pub struct DenseBlock {
    /// The dense layer.
    pub linear: Linear,
    #[module(skip)]
    pub(super) activation: Activation,
}

/// A layer working on `B × C × H × W` feature maps (few per network: size is irrelevant).
#[allow(clippy::large_enum_variant)]
#[derive(Module, Debug)]
pub enum MapLayer {
    /// Convolution block.
    Conv(ConvBlock),
    /// Max pooling.
    MaxPool(MaxPool2d),
    /// Average pooling.
    AvgPool(AvgPool2d),
    /// Global average pooling.
    GlobalAvgPool(AdaptiveAvgPool2d),
    /// Dropout.
    Dropout(Dropout),
    /// Shared-weight tower over the two views.
    Siamese(SiameseTower),
    /// Horizontal correlation of the two views' features.
    Correlation(CorrelationLayer),
    /// The correlation's expected shift, appended as a channel.
    ExpectedShift(ExpectedShiftLayer),
    /// The central region of the map.
    CentreCrop(CentreCropLayer),
}

/// The region [`crate::model::LayerSpec::CentreCrop`] keeps, planned for the map size the layer sees.
#[derive(Module, Debug)]
pub struct CentreCropLayer {
    #[module(skip)]
    pub(super) top: usize,
    #[module(skip)]
    pub(super) left: usize,
    #[module(skip)]
    pub(super) height: usize,
    #[module(skip)]
    pub(super) width: usize,
}

/// The layers of a siamese tower, applied to both views with the same weights.
#[derive(Module, Debug)]
pub struct SiameseTower {
    /// Convolution, pooling and dropout layers.
    pub layers: Vec<MapLayer>,
}

/// Horizontal correlation at shifts `min_shift..=max_shift` ([`crate::stereo::correlation`]).
#[derive(Module, Debug)]
pub struct CorrelationLayer {
    #[module(skip)]
    pub(super) min_shift: i64,
    #[module(skip)]
    pub(super) max_shift: i64,
}

/// The expected-shift channel of [`crate::model::LayerSpec::ExpectedShift`], with its learned sharpness.
#[derive(Module, Debug)]
pub struct ExpectedShiftLayer {
    /// Multiplies the correlation before the softmax (a scalar).
    pub sharpness: Param<Tensor<1>>,
}

impl ExpectedShiftLayer {
    /// Correlations of matching features exceed others by a few tenths (channel means of
    /// products of batch-normalised, rectified features): a start of 10 makes the softmax
    /// pick the peak without being a hard arg-max.
    const INITIAL_SHARPNESS: f32 = 10.0;

    pub(super) fn new(device: &Device) -> Self {
        Self {
            sharpness: Param::from_tensor(Tensor::from_floats([Self::INITIAL_SHARPNESS], device)),
        }
    }
}

impl MapLayer {
    /// Apply the layer to a `B × C × H × W` map.
    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        match self {
            MapLayer::Conv(b) => {
                // A ReLU is fused into the op before it (the batch norm, else the convolution).
                let relu = b.activation == Activation::Relu;
                let y = match &b.norm {
                    Some(n) => {
                        let y = crate::fast_conv::conv2d(&b.conv, x);
                        crate::fast_norm::batch_norm(n, y, relu)
                    }
                    None if relu => crate::fast_conv::conv2d_relu(&b.conv, x),
                    None => crate::fast_conv::conv2d(&b.conv, x),
                };
                if relu { y } else { b.activation.apply(y) }
            }
            MapLayer::MaxPool(p) => crate::fast_pool::max_pool2d(p, x),
            MapLayer::AvgPool(p) => p.forward(x),
            MapLayer::GlobalAvgPool(p) => p.forward(x),
            MapLayer::Dropout(d) => d.forward(x),
            MapLayer::Siamese(t) => {
                let both = crate::stereo::views_to_batch(x);
                crate::stereo::batch_to_views(t.layers.iter().fold(both, |x, l| l.forward(x)))
            }
            MapLayer::Correlation(c) => crate::stereo::correlation(x, c.min_shift, c.max_shift),
            MapLayer::ExpectedShift(e) => crate::stereo::expected_shift(x, e.sharpness.val()),
            MapLayer::CentreCrop(c) => x.narrow(2, c.top, c.height).narrow(3, c.left, c.width),
        }
    }

    /// The first convolution of this layer (itself, or the first one inside a tower).
    fn first_conv(&self) -> Option<&Conv2d> {
        match self {
            MapLayer::Conv(b) => Some(&b.conv),
            MapLayer::Siamese(t) => t.layers.iter().find_map(MapLayer::first_conv),
            _ => None,
        }
    }
}

/// A layer working on `B × N` vectors.
#[derive(Module, Debug)]
pub enum VecLayer {
    /// Dense block (the last one is the output layer).
    Dense(DenseBlock),
    /// Dropout.
    Dropout(Dropout),
}

/// The network: feature-map layers, flatten, vector layers ending in the output layer.
#[derive(Module, Debug)]
pub struct Net {
    /// Convolution and pooling layers.
    pub features: Vec<MapLayer>,
    /// Dense and dropout layers; the last is the output layer.
    pub head: Vec<VecLayer>,
}

impl Net {
    /// The feature-map layers only: `B × C × H × W` inputs to the map that is flattened.
    pub fn feature_maps(&self, input: Tensor<4>) -> Tensor<4> {
        self.features
            .iter()
            .fold(input, |x, layer| layer.forward(x))
    }

    /// `B × C × H × W` inputs to `B × outputs` (normalised) predictions.
    pub fn forward(&self, input: Tensor<4>) -> Tensor<2> {
        self.forward_with_hidden(input).1
    }

    /// The last hidden layer's `B × N` activations (what the output layer reads) and the
    /// `B × outputs` predictions, from one pass: the answer's interval reads the first.
    pub fn forward_with_hidden(&self, input: Tensor<4>) -> (Tensor<2>, Tensor<2>) {
        let x = self.feature_maps(input);
        let mut v: Tensor<2> = x.flatten(1, 3);
        let Some((output, hidden_layers)) = self.head.split_last() else {
            return (v.clone(), v);
        };
        for layer in hidden_layers {
            v = Self::vec_forward(layer, v);
        }
        (v.clone(), Self::vec_forward(output, v))
    }

    /// The width of the last hidden layer: the inputs of the output layer (its weight is
    /// `[inputs, outputs]`, the layout the model plan builds). `None` for a head that does not
    /// end in a dense layer.
    pub fn hidden_units(&self) -> Option<usize> {
        match self.head.last()? {
            VecLayer::Dense(b) => Some(b.linear.weight.val().dims()[0]),
            VecLayer::Dropout(_) => None,
        }
    }

    fn vec_forward(layer: &VecLayer, v: Tensor<2>) -> Tensor<2> {
        match layer {
            VecLayer::Dense(b) => b.activation.apply(b.linear.forward(v)),
            VecLayer::Dropout(d) => d.forward(v),
        }
    }

    /// The first convolution's weights as `[out, in, k, k]` values, for plotting.
    pub fn first_conv_weights(&self) -> Option<(Vec<f32>, [usize; 4])> {
        let conv = self.features.iter().find_map(MapLayer::first_conv)?;
        let w = conv.weight.val();
        let dims = w.dims();
        let data = w.into_data().try_into_vec::<f32>().ok()?;
        Some((data, dims))
    }
}
