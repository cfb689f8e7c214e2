//! Checking a model's layer order and sizes for an input and building its burn layers.

use burn::nn::conv::Conv2dConfig;
use burn::nn::pool::{AdaptiveAvgPool2dConfig, AvgPool2dConfig, MaxPool2dConfig};
use burn::nn::{BatchNormConfig, DropoutConfig, Initializer, LinearConfig, PaddingConfig2d};
use burn::tensor::Device;

use super::net::{
    CentreCropLayer, ConvBlock, CorrelationLayer, DenseBlock, ExpectedShiftLayer, MapLayer, Net,
    SiameseTower, VecLayer,
};
use super::spec::{Activation, LayerSpec, ModelSpec, Padding, PoolKind};
use crate::{Error, Result};

impl ModelSpec {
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
pub(super) fn build_steps(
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
pub(super) fn plan_layers(
    layers: &[LayerSpec],
    input: [usize; 3],
) -> Result<(Vec<Planned>, [usize; 3], Option<usize>)> {
    let [c, h, w] = input;
    let mut planner = Planner {
        c,
        h,
        w,
        flat: None,
        plan: Vec::new(),
    };
    for (i, layer) in layers.iter().enumerate() {
        planner.layer(i, layer)?;
    }
    let Planner {
        c,
        h,
        w,
        flat,
        plan,
    } = planner;
    Ok((plan, [c, h, w], flat))
}

/// The error of model layer `i` (0-based).
fn bad(i: usize, m: String) -> Error {
    Error::Invalid(format!("model layer {}: {m}", i + 1))
}

/// The map size `[c, h, w]` after the layers planned so far, the flattened size once a dense
/// layer or `flatten` came, and the steps.
struct Planner {
    c: usize,
    h: usize,
    w: usize,
    flat: Option<usize>,
    plan: Vec<Planned>,
}

impl Planner {
    /// Plan layer `i`: map layers only before the flattening, each checked against the map
    /// it sees.
    fn layer(&mut self, i: usize, layer: &LayerSpec) -> Result<()> {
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
        if map_layer && self.flat.is_some() {
            return Err(bad(
                i,
                "convolution/pooling must come before flatten and dense".into(),
            ));
        }
        let (c, h, w) = (self.c, self.h, self.w);
        match layer {
            LayerSpec::Conv { .. } => self.conv(i, layer)?,
            LayerSpec::Pool { kind, size } => {
                if *size == 0 || h < *size || w < *size {
                    return Err(bad(i, format!("pool {size} does not fit the {h}×{w} map")));
                }
                self.h /= size;
                self.w /= size;
                self.plan.push(Planned::Pool(*kind, *size));
            }
            LayerSpec::GlobalAvgPool => {
                self.h = 1;
                self.w = 1;
                self.plan.push(Planned::GlobalPool);
            }
            LayerSpec::Flatten => {
                self.flat.get_or_insert(c * h * w);
            }
            LayerSpec::Dense { units, activation } => {
                if *units == 0 {
                    return Err(bad(i, "dense units must be ≥ 1".into()));
                }
                let inputs = *self.flat.get_or_insert(c * h * w);
                self.plan.push(Planned::Dense {
                    inputs,
                    units: *units,
                    activation: *activation,
                });
                self.flat = Some(*units);
            }
            LayerSpec::Dropout { rate } => {
                if !(0.0..1.0).contains(rate) {
                    return Err(bad(i, "dropout rate must be in [0, 1)".into()));
                }
                self.plan.push(if self.flat.is_some() {
                    Planned::VecDropout(*rate)
                } else {
                    Planned::MapDropout(*rate)
                });
            }
            LayerSpec::Siamese { layers: tower } => self.siamese(i, tower)?,
            LayerSpec::Correlation {
                max_shift,
                min_shift,
            } => self.correlation(i, min_shift.unwrap_or(-max_shift), *max_shift)?,
            LayerSpec::ExpectedShift => self.expected_shift(i)?,
            LayerSpec::CentreCrop { height, width } => self.centre_crop(i, *height, *width)?,
        }
        Ok(())
    }

    /// A convolution: its kernel must fit the (padded) map; `same` padding needs an odd
    /// kernel and stride 1.
    fn conv(&mut self, i: usize, layer: &LayerSpec) -> Result<()> {
        let LayerSpec::Conv {
            filters,
            kernel,
            stride,
            padding,
            ..
        } = layer
        else {
            return Ok(());
        };
        let (h, w) = (self.h, self.w);
        if *filters == 0 || *kernel == 0 || *stride == 0 {
            return Err(bad(i, "filters, kernel and stride must be ≥ 1".into()));
        }
        if *padding == Padding::Same && (kernel % 2 == 0 || *stride != 1) {
            return Err(bad(
                i,
                "'same' padding needs an odd kernel and stride 1".into(),
            ));
        }
        let pad = if *padding == Padding::Same {
            (kernel - 1) / 2
        } else {
            0
        };
        if h + 2 * pad < *kernel || w + 2 * pad < *kernel {
            return Err(bad(
                i,
                format!("kernel {kernel} is larger than the {h}×{w} map"),
            ));
        }
        self.h = (h + 2 * pad - kernel) / stride + 1;
        self.w = (w + 2 * pad - kernel) / stride + 1;
        self.plan.push(Planned::Conv {
            cin: self.c,
            spec: layer.clone(),
        });
        self.c = *filters;
        Ok(())
    }

    /// A siamese tower: the two views stacked as channels, the tower (conv, pool, dropout and
    /// centre crop only) planned for one view, its output stacked again.
    fn siamese(&mut self, i: usize, tower: &[LayerSpec]) -> Result<()> {
        let (c, h, w) = (self.c, self.h, self.w);
        if c % 2 != 0 {
            return Err(bad(
                i,
                format!(
                    "a siamese tower needs the two views stacked as channels \
                         (layout 'channels'), got {c} channel(s)"
                ),
            ));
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
            return Err(bad(
                i,
                format!(
                    "siamese layer {}: a tower holds only conv, pool, dropout and centre_crop layers",
                    j + 1
                ),
            ));
        }
        let (steps, [tc, th, tw], _) = plan_layers(tower, [c / 2, h, w])
            .map_err(|e| Error::Invalid(format!("model layer {} (siamese): {e}", i + 1)))?;
        self.plan.push(Planned::Siamese(steps));
        [self.c, self.h, self.w] = [2 * tc, th, tw];
        Ok(())
    }

    /// A correlation of the two views' features over shifts `min..=max`, which must fit the
    /// map's columns: one channel per shift.
    fn correlation(&mut self, i: usize, min: i64, max: i64) -> Result<()> {
        let (c, w) = (self.c, self.w);
        if c % 2 != 0 {
            return Err(bad(
                i,
                format!("correlation needs two views' features as channels, got {c}"),
            ));
        }
        if min > max {
            return Err(bad(
                i,
                format!("min_shift {min} is larger than max_shift {max}"),
            ));
        }
        if min.unsigned_abs() as usize >= w || max.unsigned_abs() as usize >= w {
            return Err(bad(
                i,
                format!("shifts {min}..{max} do not fit the map's {w} columns"),
            ));
        }
        self.plan.push(Planned::Correlation { min, max });
        self.c = (max - min + 1) as usize;
        Ok(())
    }

    /// The expected shift: one more channel, after a correlation.
    fn expected_shift(&mut self, i: usize) -> Result<()> {
        // Its channels must be a correlation's shifts: right after one, or after a crop of one
        // (a per-pixel op, it may as well run on the kept pixels only).
        let source = self
            .plan
            .iter()
            .rev()
            .find(|p| !matches!(p, Planned::CentreCrop { .. }));
        if !matches!(source, Some(Planned::Correlation { .. })) {
            return Err(bad(
                i,
                "expected_shift must follow a correlation layer (or a centre crop of one)".into(),
            ));
        }
        self.plan.push(Planned::ExpectedShift);
        self.c += 1;
        Ok(())
    }

    /// A centre crop to `height × width`, which must fit the map.
    fn centre_crop(&mut self, i: usize, height: usize, width: usize) -> Result<()> {
        let (h, w) = (self.h, self.w);
        if height == 0 || width == 0 || height > h || width > w {
            return Err(bad(
                i,
                format!(
                    "centre_crop {height}×{width} must be at least 1×1 and fit the {h}×{w} map"
                ),
            ));
        }
        self.plan.push(Planned::CentreCrop {
            top: (h - height) / 2,
            left: (w - width) / 2,
            height,
            width,
        });
        [self.h, self.w] = [height, width];
        Ok(())
    }
}

pub(super) enum Planned {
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
