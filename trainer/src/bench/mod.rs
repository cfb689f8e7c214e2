//! Throughput of the benchmarked networks on this machine (train step and inference, batch 20),
//! on deterministic data that the PyTorch twin (`trainer/benches/torch_twin.py`) makes the same
//! way, the description of each network's parameters (and of its correlation's convention) the
//! twin is checked against ([`TwinRun`]: the protocol with the twin), and the peak resident
//! memory.

use std::time::Instant;

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};
use serde::Serialize;

mod twin;

pub use twin::{
    OurDescription, TwinBench, TwinDescription, TwinNetDescription, TwinRun, TwinTiming,
    compare_twin, fingerprint,
};

use crate::Result;
use crate::loss::{Loss, ToMetres};
use crate::model::{Activation, LayerSpec, MapLayer, ModelSpec, Net, VecLayer};
use crate::optim::OptimSpec;
use crate::train::{infer_device, train_device};

/// Samples per second of one network.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize)]
pub struct Throughput {
    /// Forward + backward + SGD step.
    pub train_samples_per_s: f64,
    /// Forward only: no autodiff, batch norm folded into the convolutions
    /// (as `eval` does) unless measured without.
    pub infer_samples_per_s: f64,
}

/// One benchmarked network: preset, input `[c, h, w]`, outputs.
pub type BenchNet = (&'static str, [usize; 3], usize);

/// The networks `parallax bench train` measures, each at the input `train` gives it
/// ([`crate::preset`]): the thesis's two, and with `all` the default one and `parallax`.
pub fn bench_nets(all: bool) -> Vec<BenchNet> {
    let mut names = vec!["thesis-a", "thesis-b"];
    if all {
        names.extend([crate::preset::DEFAULT_MODEL, "parallax"]);
    }
    names
        .into_iter()
        .filter_map(|name| {
            crate::preset::preset_shape(name).map(|(input, outputs)| (name, input, outputs))
        })
        .collect()
}

/// Best and range of one figure over the rounds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Figure {
    /// The largest value (samples/s: higher is better).
    pub best: f64,
    /// The smallest and the largest value.
    pub range: [f64; 2],
}

impl Figure {
    /// The figure of one or more rounds' values.
    pub fn of(values: &[f64]) -> Figure {
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Figure {
            best: hi,
            range: [lo, hi],
        }
    }

    /// `best (lo–hi)`.
    pub fn text(&self) -> String {
        format!(
            "{:.1} ({:.1}–{:.1})",
            self.best, self.range[0], self.range[1]
        )
    }
}

/// The PyTorch twin: builds a network from the same model config and times it the same way.
pub const TORCH_TWIN_PY: &str = include_str!("../../benches/torch_twin.py");

/// Distinct batches of deterministic data, cycled through.
pub const DATA_BATCHES: usize = 4;

/// `n` values in `[0, 1)`: the murmur3 finaliser of `i · 0x9E3779B1 + seed · 0x632BE5AB`
/// (mod 2³²), its top 24 bits over 2²⁴. The twin computes the same values.
pub fn hashed_uniform(seed: u32, n: usize) -> Vec<f32> {
    (0..n as u32)
        .map(|i| {
            let mut h = i
                .wrapping_mul(0x9E37_79B1)
                .wrapping_add(seed.wrapping_mul(0x632B_E5AB));
            h ^= h >> 16;
            h = h.wrapping_mul(0x85EB_CA6B);
            h ^= h >> 13;
            h = h.wrapping_mul(0xC2B2_AE35);
            h ^= h >> 16;
            (h >> 8) as f32 / (1u32 << 24) as f32
        })
        .collect()
}

/// Batch `k` of a network's data: inputs (`batch × c × h × w`, NCHW) from seed `1000 + 2k`,
/// targets (`batch × outputs`) from seed `1001 + 2k`, mapped to `[−1, 1)` unless the output is a
/// sigmoid.
pub fn data_batch(
    spec: &ModelSpec,
    input: [usize; 3],
    outputs: usize,
    batch: usize,
    k: usize,
) -> (Vec<f32>, Vec<f32>) {
    let [c, h, w] = input;
    let x = hashed_uniform(1000 + 2 * k as u32, batch * c * h * w);
    let mut y = hashed_uniform(1001 + 2 * k as u32, batch * outputs);
    if spec.output_activation != Activation::Sigmoid {
        y.iter_mut().for_each(|v| *v = *v * 2.0 - 1.0);
    }
    (x, y)
}

/// One parameterised layer: kind, parameter count and weight shape in PyTorch's layout
/// (`[out, in, k, k]` convolutions, `[out, in]` dense layers, `[channels]` batch norm).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct LayerParams {
    /// `conv`, `batch_norm` or `dense`.
    pub kind: String,
    /// Trainable parameters (weights and biases; batch norm's scale and shift).
    pub params: usize,
    /// The weight's shape.
    pub weight_shape: Vec<usize>,
}

/// The parameterised layers of a preset built for `input` and `outputs`, in order.
pub fn describe(preset: &str, input: [usize; 3], outputs: usize) -> Result<Vec<LayerParams>> {
    let net = ModelSpec::preset(preset)?.build(input, outputs, &Device::flex())?;
    Ok(layer_params(&net))
}

/// The parameterised layers of a network, in order (see [`LayerParams`]); a siamese tower's
/// layers count once (both views share them), where the tower stands.
pub fn layer_params(net: &Net) -> Vec<LayerParams> {
    let mut out = Vec::new();
    map_layer_params(&net.features, &mut out);
    for layer in &net.head {
        if let VecLayer::Dense(b) = layer {
            // burn keeps dense weights as [in, out]; PyTorch as [out, in].
            let [i, o] = b.linear.weight.val().dims();
            out.push(LayerParams {
                kind: "dense".into(),
                params: b.linear.num_params(),
                weight_shape: vec![o, i],
            });
        }
    }
    out
}

fn map_layer_params(layers: &[MapLayer], out: &mut Vec<LayerParams>) {
    for layer in layers {
        match layer {
            MapLayer::Conv(b) => {
                out.push(LayerParams {
                    kind: "conv".into(),
                    params: b.conv.num_params(),
                    weight_shape: b.conv.weight.val().dims().to_vec(),
                });
                if let Some(n) = &b.norm {
                    // Scale and shift only: burn's `num_params` also counts the running mean
                    // and variance, which PyTorch keeps as buffers, not parameters.
                    let channels = n.gamma.val().dims()[0];
                    out.push(LayerParams {
                        kind: "batch_norm".into(),
                        params: channels + n.beta.val().dims()[0],
                        weight_shape: n.gamma.val().dims().to_vec(),
                    });
                }
            }
            MapLayer::Siamese(t) => map_layer_params(&t.layers, out),
            MapLayer::ExpectedShift(e) => out.push(LayerParams {
                kind: "expected_shift".into(),
                params: e.sharpness.val().dims()[0],
                weight_shape: e.sharpness.val().dims().to_vec(),
            }),
            _ => {}
        }
    }
}

/// The first correlation layer's shifts in a model config, top level first.
fn first_correlation(layers: &[LayerSpec]) -> Option<(i64, i64)> {
    layers.iter().find_map(|l| match l {
        LayerSpec::Correlation {
            max_shift,
            min_shift,
        } => Some((min_shift.unwrap_or(-max_shift), *max_shift)),
        LayerSpec::Siamese { layers } => first_correlation(layers),
        _ => None,
    })
}

/// The shape [`correlation_fingerprint`] correlates: `1 × 2·4 × 3 × W`, `W` two columns wider
/// than the largest shift.
pub fn correlation_probe_shape(min_shift: i64, max_shift: i64) -> [usize; 4] {
    let w = min_shift.unsigned_abs().max(max_shift.unsigned_abs()) as usize + 2;
    [1, 8, 3, w]
}

/// A number that pins down the correlation's convention (shift split, sign, zero outside the
/// map, 1/C scale), for a model config with a correlation layer: the correlation (our op, at
/// the config's first correlation layer's shifts) of [`hashed_uniform`]`(5, ·)` inputs shaped
/// [`correlation_probe_shape`], weighted by [`hashed_uniform`]`(6, ·)` and summed in `f64`. The
/// twin computes the same number with its own correlation; `None` without a correlation layer.
pub fn correlation_fingerprint(spec: &ModelSpec) -> Option<f64> {
    let (min, max) = first_correlation(&spec.layers)?;
    let shape = correlation_probe_shape(min, max);
    let x = hashed_uniform(5, shape.iter().product());
    let x = Tensor::<4>::from_data(TensorData::new(x, shape), &infer_device());
    let out = crate::stereo::correlation(x, min, max)
        .into_data()
        .try_into_vec::<f32>()
        .ok()?;
    let weights = hashed_uniform(6, out.len());
    Some(
        out.iter()
            .zip(&weights)
            .map(|(&o, &w)| f64::from(o) * f64::from(w))
            .sum(),
    )
}

/// The peak resident memory of this process, MiB: `VmHWM` of `/proc/self/status` (Linux; `None`
/// elsewhere).
pub fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// Restart the peak of [`peak_rss_mib`] at the current resident memory (writing `5` to
/// `/proc/self/clear_refs`, Linux ≥ 4.0), so the next reading is the peak of what follows.
/// Returns whether it worked.
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Measure a preset on the deterministic data of `[c, h, w]` with `outputs` targets ([`data_batch`],
/// [`DATA_BATCHES`] batches cycled): `warmup` untimed then `iters` timed batches of `batch`.
/// Image decoding is not included. Inference runs without autodiff, with the batch norms
/// folded into their convolutions unless `fold` is false (burn's eval-mode batch norm, for an
/// A/B of the fold).
pub fn measure(
    preset: &str,
    input: [usize; 3],
    outputs: usize,
    batch: usize,
    warmup: usize,
    iters: usize,
    fold: bool,
) -> Result<Throughput> {
    let spec = ModelSpec::preset(preset)?;
    let device = train_device();
    device.seed(1);
    let mut net = spec.build(input, outputs, &device)?;
    let mut optim = OptimSpec::Sgd {
        momentum: 0.9,
        nesterov: false,
        weight_decay: 0.0,
    }
    .build();
    let [c, h, w] = input;
    let data: Vec<(Vec<f32>, Vec<f32>)> = (0..DATA_BATCHES)
        .map(|k| data_batch(&spec, input, outputs, batch, k))
        .collect();
    let tensors = |device: &Device| -> Vec<(Tensor<4>, Tensor<2>)> {
        data.iter()
            .map(|(x, y)| {
                (
                    Tensor::<4>::from_data(TensorData::new(x.clone(), [batch, c, h, w]), device),
                    Tensor::<2>::from_data(TensorData::new(y.clone(), [batch, outputs]), device),
                )
            })
            .collect()
    };
    let batches = tensors(&device);
    let raw = ToMetres::identity(outputs, &device);
    let mut step = |net: Net, i: usize| {
        let (x, y) = &batches[i % DATA_BATCHES];
        let loss = Loss::Mse.compute(net.forward(x.clone()), y.clone(), &raw);
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        let net = optim.step(0.001, net, grads);
        let _ = loss.into_scalar::<f32>();
        net
    };
    for i in 0..warmup {
        net = step(net, i);
    }
    let t = Instant::now();
    for i in 0..iters {
        net = step(net, i);
    }
    let train = (iters * batch) as f64 / t.elapsed().as_secs_f64();

    let plain = infer_device();
    let valid = if fold {
        crate::fold::for_inference(&net)
    } else {
        net.valid()
    };
    let inputs = tensors(&plain);
    for i in 0..warmup {
        let _ = valid
            .forward(inputs[i % DATA_BATCHES].0.clone())
            .into_data();
    }
    let t = Instant::now();
    for i in 0..iters {
        let _ = valid
            .forward(inputs[i % DATA_BATCHES].0.clone())
            .into_data();
    }
    let infer = (iters * batch) as f64 / t.elapsed().as_secs_f64();
    Ok(Throughput {
        train_samples_per_s: train,
        infer_samples_per_s: infer,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_network_is_measured_at_its_training_input() {
        // --all measures what `train` trains by default, at the input `train` gives it.
        let default_net = ("stereo", [2, 96, 128], 1);
        assert_eq!(
            bench_nets(true),
            vec![
                ("thesis-a", [1, 48, 128], 1),
                ("thesis-b", [3, 48, 128], 3),
                default_net,
                ("parallax", [2, 48, 64], 1)
            ]
        );
        assert!(!bench_nets(false).contains(&default_net));
    }

    #[test]
    fn a_figure_keeps_the_best_and_the_range() {
        let f = Figure::of(&[3.0, 5.0, 4.0]);
        assert_eq!(
            f,
            Figure {
                best: 5.0,
                range: [3.0, 5.0]
            }
        );
        assert_eq!(f.text(), "5.0 (3.0–5.0)");
    }

    #[test]
    fn hashed_data_matches_the_twins_definition() {
        // murmur3 finaliser of 0 is 0; of seed·0x632BE5AB for i = 0 by hand below.
        let v = hashed_uniform(0, 2);
        assert_eq!(v[0], 0.0);
        let mut h: u32 = 0x9E37_79B1;
        h ^= h >> 16;
        h = h.wrapping_mul(0x85EB_CA6B);
        h ^= h >> 13;
        h = h.wrapping_mul(0xC2B2_AE35);
        h ^= h >> 16;
        assert_eq!(v[1], (h >> 8) as f32 / 16_777_216.0);
        assert!(
            hashed_uniform(1000, 10_000)
                .iter()
                .all(|x| (0.0..1.0).contains(x))
        );
        // Linear outputs get targets in [−1, 1), sigmoid ones in [0, 1).
        let b = ModelSpec::preset("thesis-b").unwrap();
        let (_, y) = data_batch(&b, [3, 48, 128], 3, 20, 1);
        assert!(y.iter().any(|&v| v < 0.0) && y.iter().all(|v| (-1.0..1.0).contains(v)));
        let a = ModelSpec::preset("thesis-a").unwrap();
        let (x, y) = data_batch(&a, [1, 48, 128], 1, 20, 0);
        assert_eq!(x.len(), 20 * 48 * 128);
        assert!(y.iter().all(|v| (0.0..1.0).contains(v)));
    }

    #[test]
    fn parameter_counts_of_the_benchmarked_networks() {
        let count = |layers: &[LayerParams]| layers.iter().map(|l| l.params).sum::<usize>();
        let a = describe("thesis-a", [1, 48, 128], 1).unwrap();
        let shapes: Vec<_> = a.iter().map(|l| l.weight_shape.clone()).collect();
        assert_eq!(
            shapes,
            [vec![32, 1, 5, 5], vec![64, 32, 5, 5], vec![1, 64 * 12 * 32]]
        );
        assert_eq!(count(&a), 832 + 51_264 + 24_577);
        let b = describe("thesis-b", [3, 48, 128], 3).unwrap();
        assert_eq!(count(&b), 2_432 + 51_264 + 102_464 + (64 * 6 * 16 + 1) * 3);
        // parallax on 2×48×64: convs 2→32, 32→32, 32→64, 64→64, 64→128, 128→128 (3×3, each with
        // batch norm: 2 per channel), pooled to 128×3×4, dense 1536→128, output 128→1.
        let p = describe("parallax", [2, 48, 64], 1).unwrap();
        let conv = |i: usize, o: usize| i * o * 9 + o;
        let convs = conv(2, 32)
            + conv(32, 32)
            + conv(32, 64)
            + conv(64, 64)
            + conv(64, 128)
            + conv(128, 128);
        let norms = 2 * (32 + 32 + 64 + 64 + 128 + 128);
        assert_eq!(count(&p), convs + norms + (128 * 3 * 4 * 128 + 128) + 129);
        let kinds: Vec<&str> = p.iter().map(|l| l.kind.as_str()).collect();
        assert_eq!(kinds.iter().filter(|k| **k == "batch_norm").count(), 6);
        assert_eq!(p.last().unwrap().weight_shape, vec![1, 128]);
        // stereo on 2×96×128: the tower (1→16, 16→32, 32→32 twice, 3×3, batch norm) counted
        // once though both views use it, correlation (no parameters) to 80 shifts, the
        // expected shift (one sharpness) making 81 channels, the middle 24×32, 1×1 81→64,
        // three 3×3 convs to 96 (batch norm each), pooled to 96×1×2, dense 192→128, output.
        let st = describe("stereo", [2, 96, 128], 1).unwrap();
        let conv = |i: usize, o: usize, k: usize| i * o * k * k + o;
        let convs = conv(1, 16, 3)
            + conv(16, 32, 3)
            + 2 * conv(32, 32, 3)
            + conv(81, 64, 1)
            + conv(64, 96, 3)
            + 2 * conv(96, 96, 3);
        let norms = 2 * (16 + 3 * 32 + 64 + 3 * 96);
        assert_eq!(count(&st), convs + norms + 1 + (192 * 128 + 128) + 129);
        assert_eq!(st[0].weight_shape, vec![16, 1, 3, 3]);
        assert_eq!(st[8].kind, "expected_shift");
        assert_eq!(st[9].weight_shape, vec![64, 81, 1, 1]);
    }

    #[test]
    fn correlation_fingerprint_pins_the_convention() {
        assert_eq!(
            correlation_fingerprint(&ModelSpec::preset("thesis-a").unwrap()),
            None
        );
        let stereo = ModelSpec::preset("stereo").unwrap();
        let got = correlation_fingerprint(&stereo).unwrap();
        assert_eq!(first_correlation(&stereo.layers), Some((-16, 63)));
        // The same number from the composed reference correlation, and a different one with
        // the views swapped (the sign of the shift) or the shift range moved by one.
        let probe = |swap: bool, min: i64, max: i64| {
            let shape = correlation_probe_shape(-16, 63);
            let x = hashed_uniform(5, shape.iter().product());
            let x = Tensor::<4>::from_data(TensorData::new(x, shape), &infer_device());
            let x = if swap {
                let c = shape[1] / 2;
                Tensor::cat(vec![x.clone().narrow(1, c, c), x.narrow(1, 0, c)], 1)
            } else {
                x
            };
            let out = crate::stereo::correlation_composed(x, min, max)
                .into_data()
                .try_into_vec::<f32>()
                .unwrap();
            let w = hashed_uniform(6, out.len());
            out.iter()
                .zip(&w)
                .map(|(&o, &w)| f64::from(o) * f64::from(w))
                .sum::<f64>()
        };
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-5 * a.abs().max(b.abs());
        assert!(
            close(got, probe(false, -16, 63)),
            "{got} vs {}",
            probe(false, -16, 63)
        );
        assert!(!close(got, probe(true, -16, 63)));
        assert!(!close(got, probe(false, -15, 64)));
    }
}
