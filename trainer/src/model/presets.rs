//! The built-in networks, by name.

use super::spec::{Activation, InitSpec, LayerSpec, ModelSpec, Padding, PoolKind};
use crate::{Error, Result};

/// The names of the built-in presets.
pub const PRESETS: [&str; 4] = ["parallax", "thesis-a", "thesis-b", "stereo"];

pub(super) fn conv(filters: usize, kernel: usize, batch_norm: bool) -> LayerSpec {
    LayerSpec::Conv {
        filters,
        kernel,
        stride: 1,
        padding: Padding::Same,
        activation: Activation::Relu,
        batch_norm,
    }
}

pub(super) fn max_pool() -> LayerSpec {
    LayerSpec::Pool {
        kind: PoolKind::Max,
        size: 2,
    }
}

/// The end of `parallax`'s and `stereo`'s heads: flatten the map (its layout is a cue) and a
/// dense 128 with ReLU; the output layer follows.
pub(super) fn dense_head() -> [LayerSpec; 2] {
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
}
