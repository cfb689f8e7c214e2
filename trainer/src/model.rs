//! Network description (presets and JSON model configs) and the burn module built from it.

use burn::module::{Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{
    AdaptiveAvgPool2d, AdaptiveAvgPool2dConfig, AvgPool2d, AvgPool2dConfig, MaxPool2d,
    MaxPool2dConfig,
};
use burn::nn::{
    BatchNorm, BatchNormConfig, Dropout, DropoutConfig, Initializer, Linear, LinearConfig,
    PaddingConfig2d,
};
use burn::tensor::{Device, Tensor, activation};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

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

fn default_kernel() -> usize {
    3
}
fn one() -> usize {
    1
}
fn two() -> usize {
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
    fn initializer(self) -> Option<Initializer> {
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

fn linear() -> Activation {
    Activation::Linear
}

/// The names of the built-in presets.
pub const PRESETS: [&str; 4] = ["parallax", "thesis-a", "thesis-b", "stereo"];

fn conv(filters: usize, kernel: usize, batch_norm: bool) -> LayerSpec {
    LayerSpec::Conv {
        filters,
        kernel,
        stride: 1,
        padding: Padding::Same,
        activation: Activation::Relu,
        batch_norm,
    }
}

fn max_pool() -> LayerSpec {
    LayerSpec::Pool {
        kind: PoolKind::Max,
        size: 2,
    }
}

/// The end of `parallax`'s and `stereo`'s heads: flatten the map (its layout is a cue) and a
/// dense 128 with ReLU; the output layer follows.
fn dense_head() -> [LayerSpec; 2] {
    [
        LayerSpec::Flatten,
        LayerSpec::Dense {
            units: 128,
            activation: Activation::Relu,
        },
    ]
}

impl ModelSpec {
    /// A built-in preset by name (see [`PRESETS`]).
    pub fn preset(name: &str) -> Result<ModelSpec> {
        let layers = match name {
            // Thesis Fig 4.9.
            "thesis-a" => vec![
                conv(32, 5, false),
                max_pool(),
                conv(64, 5, false),
                max_pool(),
            ],
            // Thesis Fig 4.13.
            "thesis-b" => vec![
                conv(32, 5, false),
                max_pool(),
                conv(64, 5, false),
                max_pool(),
                conv(64, 5, false),
                max_pool(),
            ],
            // Ours: pairs of 3×3 convolutions with batch norm (fast, stable with Adam), the
            // spatial map kept (where the target sits in the image is a cue), a small dense head.
            "parallax" => vec![
                conv(32, 3, true),
                conv(32, 3, true),
                max_pool(),
                conv(64, 3, true),
                conv(64, 3, true),
                max_pool(),
                conv(128, 3, true),
                max_pool(),
                conv(128, 3, true),
                max_pool(),
            ]
            .into_iter()
            .chain(dense_head())
            .chain([LayerSpec::Dropout { rate: 0.1 }])
            .collect(),
            // Stereo-aware (issue 13): a siamese tower per view — one convolution at full
            // resolution, then three at half resolution (a 128-px-wide input gives 64 feature
            // columns: a disparity step of one feature pixel is 2 input pixels) — a correlation
            // over −16..63 feature pixels (with the parallel rig, f ≈ 89 feature pixels at this
            // width and B = 1 m, so 63 is 1.4 m, the nearest target both cameras see, and 10 px
            // is 8.6 m; the negative shifts cover the converged rig, whose target sits at 0),
            // then a head like `parallax`'s on the middle of the cost volume only. Both rigs aim
            // at the target, so it sits at the map's centre: the head sees it and its
            // surroundings (24×32 feature pixels, a quarter of the view), not the rest of the
            // room, and the tower computes only the rows that reach the head (the 24 kept rows
            // and two above and below for its 3×3 convolutions). Measured on held-out scene
            // families (docs/training.md): the extra tower convolutions, and then the MAE loss
            // `train` gives this network, each lowered MAPE on every varied family; the crops
            // pay for the convolutions' time. The head's widths (64 after the cost volume,
            // then 96) and no dropout: 2026-12-23, lower MAPE on the held-out families at
            // 18 % more training time.
            "stereo" => vec![
                LayerSpec::Siamese {
                    layers: vec![
                        conv(16, 3, true),
                        max_pool(),
                        LayerSpec::CentreCrop {
                            height: 28,
                            width: 64,
                        },
                        conv(32, 3, true),
                        conv(32, 3, true),
                        conv(32, 3, true),
                    ],
                },
                LayerSpec::Correlation {
                    max_shift: 63,
                    min_shift: Some(-16),
                },
                LayerSpec::CentreCrop {
                    height: 24,
                    width: 32,
                },
                // A sub-pixel disparity channel: measured on held-out scene families at 3
                // epochs it lowered MAPE on 5 of 6 (docs/training.md). A per-pixel op, so after
                // the crop it gives the same values on 43 % of the pixels (until 2026-12-24 it
                // ran before the crop, on all of them: ~4 % of a training step).
                LayerSpec::ExpectedShift,
                // 1×1: mixes the 81 channels per pixel, the cheap way (a 3×3 here
                // would be the most expensive layer of the network).
                conv(64, 1, true),
                max_pool(),
                conv(96, 3, true),
                max_pool(),
                conv(96, 3, true),
                max_pool(),
                conv(96, 3, true),
                max_pool(),
            ]
            .into_iter()
            // No dropout: the network underfits (training error above validation error
            // to the last epoch), and without it MAPE fell on every family measured.
            .chain(dense_head())
            .collect(),
            other => {
                return Err(Error::Invalid(format!(
                    "unknown model preset {other:?} (presets: {}; or give a JSON model file)",
                    PRESETS.join(", ")
                )));
            }
        };
        Ok(ModelSpec {
            layers,
            output_activation: if name == "thesis-a" {
                Activation::Sigmoid
            } else {
                Activation::Linear
            },
            init: InitSpec::Default,
        })
    }

    /// Check the layer order and sizes for an input of `[c, h, w]`; returns the flattened size
    /// feeding the first dense layer (or the output layer).
    pub fn check(&self, input: [usize; 3]) -> Result<()> {
        self.plan(input, 1).map(|_| ())
    }

    /// Build the network for an input of `[c, h, w]` and `outputs` target values.
    pub fn build(&self, input: [usize; 3], outputs: usize, device: &Device) -> Result<Net> {
        let plan = self.plan(input, outputs)?;
        let init = self.init.initializer();
        let (features, head) = build_steps(plan, &init, device);
        Ok(Net { features, head })
    }

    fn plan(&self, input: [usize; 3], outputs: usize) -> Result<Vec<Planned>> {
        let (mut plan, [c, h, w], flat) = plan_layers(&self.layers, input)?;
        plan.push(Planned::Dense {
            inputs: flat.unwrap_or(c * h * w),
            units: outputs,
            activation: self.output_activation,
        });
        Ok(plan)
    }
}

/// Build the layers of a plan: feature-map layers and vector layers.
fn build_steps(
    plan: Vec<Planned>,
    init: &Option<Initializer>,
    device: &Device,
) -> (Vec<MapLayer>, Vec<VecLayer>) {
    let mut features = Vec::new();
    let mut head = Vec::new();
    for step in plan {
        match step {
            Planned::Conv {
                cin,
                spec:
                    LayerSpec::Conv {
                        filters,
                        kernel,
                        stride,
                        padding,
                        activation,
                        batch_norm,
                    },
            } => {
                let pad = match padding {
                    Padding::Same => (kernel - 1) / 2,
                    Padding::Valid => 0,
                };
                let mut config = Conv2dConfig::new([cin, filters], [kernel, kernel])
                    .with_stride([stride, stride])
                    .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad));
                if let Some(i) = init.clone() {
                    config = config.with_initializer(i);
                }
                features.push(MapLayer::Conv(ConvBlock {
                    conv: config.init(device),
                    norm: batch_norm.then(|| BatchNormConfig::new(filters).init(device)),
                    activation,
                }));
            }
            Planned::Conv { .. } => {}
            Planned::Pool(PoolKind::Max, s) => features.push(MapLayer::MaxPool(
                MaxPool2dConfig::new([s, s]).with_strides([s, s]).init(),
            )),
            Planned::Pool(PoolKind::Avg, s) => features.push(MapLayer::AvgPool(
                AvgPool2dConfig::new([s, s]).with_strides([s, s]).init(),
            )),
            Planned::GlobalPool => features.push(MapLayer::GlobalAvgPool(
                AdaptiveAvgPool2dConfig::new([1, 1]).init(),
            )),
            Planned::MapDropout(rate) => {
                features.push(MapLayer::Dropout(DropoutConfig::new(rate).init()))
            }
            Planned::Dense {
                inputs,
                units,
                activation,
            } => {
                let mut config = LinearConfig::new(inputs, units);
                if let Some(i) = init.clone() {
                    config = config.with_initializer(i);
                }
                head.push(VecLayer::Dense(DenseBlock {
                    linear: config.init(device),
                    activation,
                }));
            }
            Planned::VecDropout(rate) => {
                head.push(VecLayer::Dropout(DropoutConfig::new(rate).init()))
            }
            Planned::Siamese(tower) => {
                let (layers, _) = build_steps(tower, init, device);
                features.push(MapLayer::Siamese(SiameseTower { layers }));
            }
            Planned::Correlation { min, max } => {
                features.push(MapLayer::Correlation(CorrelationLayer {
                    min_shift: min,
                    max_shift: max,
                }))
            }
            Planned::ExpectedShift => {
                features.push(MapLayer::ExpectedShift(ExpectedShiftLayer::new(device)))
            }
            Planned::CentreCrop {
                top,
                left,
                height,
                width,
            } => features.push(MapLayer::CentreCrop(CentreCropLayer {
                top,
                left,
                height,
                width,
            })),
        }
    }
    (features, head)
}

/// Plan `layers` for an input of `[c, h, w]`: the steps, the final map size and the flattened
/// size if a dense layer or `flatten` came.
#[allow(clippy::type_complexity)]
fn plan_layers(
    layers: &[LayerSpec],
    input: [usize; 3],
) -> Result<(Vec<Planned>, [usize; 3], Option<usize>)> {
    let [mut c, mut h, mut w] = input;
    let mut flat: Option<usize> = None;
    let mut plan = Vec::new();
    let bad = |i: usize, m: String| Err(Error::Invalid(format!("model layer {}: {m}", i + 1)));
    for (i, layer) in layers.iter().enumerate() {
        let map_layer = matches!(
            layer,
            LayerSpec::Conv { .. }
                | LayerSpec::Pool { .. }
                | LayerSpec::GlobalAvgPool
                | LayerSpec::Siamese { .. }
                | LayerSpec::Correlation { .. }
                | LayerSpec::ExpectedShift
                | LayerSpec::CentreCrop { .. }
        );
        if map_layer && flat.is_some() {
            return bad(
                i,
                "convolution/pooling must come before flatten and dense".into(),
            );
        }
        match layer {
            LayerSpec::Conv {
                filters,
                kernel,
                stride,
                padding,
                ..
            } => {
                if *filters == 0 || *kernel == 0 || *stride == 0 {
                    return bad(i, "filters, kernel and stride must be ≥ 1".into());
                }
                if *padding == Padding::Same && (kernel % 2 == 0 || *stride != 1) {
                    return bad(i, "'same' padding needs an odd kernel and stride 1".into());
                }
                let pad = if *padding == Padding::Same {
                    (kernel - 1) / 2
                } else {
                    0
                };
                if h + 2 * pad < *kernel || w + 2 * pad < *kernel {
                    return bad(i, format!("kernel {kernel} is larger than the {h}×{w} map"));
                }
                h = (h + 2 * pad - kernel) / stride + 1;
                w = (w + 2 * pad - kernel) / stride + 1;
                plan.push(Planned::Conv {
                    cin: c,
                    spec: layer.clone(),
                });
                c = *filters;
            }
            LayerSpec::Pool { kind, size } => {
                if *size == 0 || h < *size || w < *size {
                    return bad(i, format!("pool {size} does not fit the {h}×{w} map"));
                }
                h /= size;
                w /= size;
                plan.push(Planned::Pool(*kind, *size));
            }
            LayerSpec::GlobalAvgPool => {
                h = 1;
                w = 1;
                plan.push(Planned::GlobalPool);
            }
            LayerSpec::Flatten => {
                flat.get_or_insert(c * h * w);
            }
            LayerSpec::Dense { units, activation } => {
                if *units == 0 {
                    return bad(i, "dense units must be ≥ 1".into());
                }
                let inputs = *flat.get_or_insert(c * h * w);
                plan.push(Planned::Dense {
                    inputs,
                    units: *units,
                    activation: *activation,
                });
                flat = Some(*units);
            }
            LayerSpec::Dropout { rate } => {
                if !(0.0..1.0).contains(rate) {
                    return bad(i, "dropout rate must be in [0, 1)".into());
                }
                plan.push(if flat.is_some() {
                    Planned::VecDropout(*rate)
                } else {
                    Planned::MapDropout(*rate)
                });
            }
            LayerSpec::Siamese { layers: tower } => {
                if c % 2 != 0 {
                    return bad(
                        i,
                        format!(
                            "a siamese tower needs the two views stacked as channels \
                                 (layout 'channels'), got {c} channel(s)"
                        ),
                    );
                }
                if let Some(j) = tower.iter().position(|l| {
                    !matches!(
                        l,
                        LayerSpec::Conv { .. }
                            | LayerSpec::Pool { .. }
                            | LayerSpec::Dropout { .. }
                            | LayerSpec::CentreCrop { .. }
                    )
                }) {
                    return bad(
                        i,
                        format!(
                            "siamese layer {}: a tower holds only conv, pool, dropout and centre_crop layers",
                            j + 1
                        ),
                    );
                }
                let (steps, [tc, th, tw], _) = plan_layers(tower, [c / 2, h, w])
                    .map_err(|e| Error::Invalid(format!("model layer {} (siamese): {e}", i + 1)))?;
                plan.push(Planned::Siamese(steps));
                [c, h, w] = [2 * tc, th, tw];
            }
            LayerSpec::Correlation {
                max_shift,
                min_shift,
            } => {
                let (min, max) = (min_shift.unwrap_or(-max_shift), *max_shift);
                if c % 2 != 0 {
                    return bad(
                        i,
                        format!("correlation needs two views' features as channels, got {c}"),
                    );
                }
                if min > max {
                    return bad(i, format!("min_shift {min} is larger than max_shift {max}"));
                }
                if min.unsigned_abs() as usize >= w || max.unsigned_abs() as usize >= w {
                    return bad(
                        i,
                        format!("shifts {min}..{max} do not fit the map's {w} columns"),
                    );
                }
                plan.push(Planned::Correlation { min, max });
                c = (max - min + 1) as usize;
            }
            LayerSpec::ExpectedShift => {
                // Its channels must be a correlation's shifts: right after one, or after a
                // crop of one (a per-pixel op, it may as well run on the kept pixels only).
                let source = plan
                    .iter()
                    .rev()
                    .find(|p| !matches!(p, Planned::CentreCrop { .. }));
                if !matches!(source, Some(Planned::Correlation { .. })) {
                    return bad(
                        i,
                        "expected_shift must follow a correlation layer (or a centre crop of one)"
                            .into(),
                    );
                }
                plan.push(Planned::ExpectedShift);
                c += 1;
            }
            LayerSpec::CentreCrop { height, width } => {
                if *height == 0 || *width == 0 || *height > h || *width > w {
                    return bad(
                        i,
                        format!(
                            "centre_crop {height}×{width} must be at least 1×1 and fit the \
                             {h}×{w} map"
                        ),
                    );
                }
                plan.push(Planned::CentreCrop {
                    top: (h - height) / 2,
                    left: (w - width) / 2,
                    height: *height,
                    width: *width,
                });
                [h, w] = [*height, *width];
            }
        }
    }
    Ok((plan, [c, h, w], flat))
}

enum Planned {
    Conv {
        cin: usize,
        spec: LayerSpec,
    },
    Pool(PoolKind, usize),
    GlobalPool,
    MapDropout(f64),
    Dense {
        inputs: usize,
        units: usize,
        activation: Activation,
    },
    VecDropout(f64),
    Siamese(Vec<Planned>),
    Correlation {
        min: i64,
        max: i64,
    },
    ExpectedShift,
    CentreCrop {
        top: usize,
        left: usize,
        height: usize,
        width: usize,
    },
}

/// Convolution, optional batch norm, activation.
#[derive(Module, Debug)]
pub struct ConvBlock {
    /// The convolution.
    pub conv: Conv2d,
    /// Batch normalisation, when configured.
    pub norm: Option<BatchNorm>,
    #[module(skip)]
    activation: Activation,
}

/// Dense layer and activation.
#[derive(Module, Debug)]
pub struct DenseBlock {
    /// The dense layer.
    pub linear: Linear,
    #[module(skip)]
    activation: Activation,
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

/// The region [`LayerSpec::CentreCrop`] keeps, planned for the map size the layer sees.
#[derive(Module, Debug)]
pub struct CentreCropLayer {
    #[module(skip)]
    top: usize,
    #[module(skip)]
    left: usize,
    #[module(skip)]
    height: usize,
    #[module(skip)]
    width: usize,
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
    min_shift: i64,
    #[module(skip)]
    max_shift: i64,
}

/// The expected-shift channel of [`LayerSpec::ExpectedShift`], with its learned sharpness.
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

    fn new(device: &Device) -> Self {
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
        let x = self.feature_maps(input);
        let mut v: Tensor<2> = x.flatten(1, 3);
        for layer in &self.head {
            v = match layer {
                VecLayer::Dense(b) => b.activation.apply(b.linear.forward(v)),
                VecLayer::Dropout(d) => d.forward(v),
            };
        }
        v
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_presets_have_the_expected_sizes() {
        let device = Device::flex();
        let a = ModelSpec::preset("thesis-a")
            .unwrap()
            .build([1, 48, 128], 1, &device)
            .unwrap();
        // conv 1→32 5×5: 832, conv 32→64 5×5: 51 264, dense 64·12·32 → 1: 24 577.
        assert_eq!(a.num_params(), 832 + 51_264 + 24_577);
        let b = ModelSpec::preset("thesis-b")
            .unwrap()
            .build([3, 48, 128], 3, &device)
            .unwrap();
        assert_eq!(
            b.num_params(),
            2_432 + 51_264 + 102_464 + (64 * 6 * 16 + 1) * 3
        );
        let y = b.forward(Tensor::zeros([2, 3, 48, 128], &device));
        assert_eq!(y.dims(), [2, 3]);
    }

    #[test]
    fn json_config_parses_and_rejects_bad_order() {
        let spec: ModelSpec = serde_json::from_str(
            r#"{"layers":[{"type":"conv","filters":4,"kernel":3,"activation":"elu"},
            {"type":"pool","kind":"avg"},{"type":"dense","units":5,"activation":"softsign"},
            {"type":"dropout","rate":0.5}],"output_activation":"exponential"}"#,
        )
        .unwrap();
        let net = spec.build([1, 4, 6], 2, &Device::flex()).unwrap();
        // conv 1→4 3×3 = 40, dense 4·2·3 → 5 = 125, out 5 → 2 = 12.
        assert_eq!(net.num_params(), 40 + 125 + 12);
        let bad: ModelSpec = serde_json::from_str(
            r#"{"layers":[{"type":"dense","units":5},{"type":"conv","filters":4}]}"#,
        )
        .unwrap();
        let e = bad.check([1, 8, 8]).unwrap_err().to_string();
        assert!(e.contains("layer 2"), "{e}");
        assert!(serde_json::from_str::<ModelSpec>(r#"{"layers":[{"type":"lstm"}]}"#).is_err());
    }
}
