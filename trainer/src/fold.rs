//! The inference network: a trained [`Net`] without the autodiff graph and with every batch
//! norm folded into the convolution before it.
//!
//! In inference mode a batch norm is a fixed per-channel affine map, `y = (x − μ)·s + β` with
//! `s = γ / √(σ² + ε)` (μ, σ² its running mean and variance, ε burn's epsilon, 1e-5 unless
//! configured), so applied to a convolution's output `x = w ∗ i + b` it is the same as one
//! convolution with
//!
//! `w' = w · s` (each output channel's filter scaled) and `b' = (b − μ)·s + β`
//!
//! (`b = 0` when the convolution has no bias; the folded one always has one). The batch norm
//! then disappears: each stage runs one convolution and its activation instead of a convolution
//! plus the several whole-map passes of burn's batch-norm inference op. Only the inference copy
//! is folded; a run's saved weights keep their batch norms, so training can resume from them.

use burn::module::{Module, Param};
use burn::nn::BatchNorm;
use burn::nn::conv::Conv2d;
use burn::tensor::Tensor;

use crate::model::{MapLayer, Net};

/// `net` for inference: on the plain (non-autodiff) device, batch norms in eval mode (running
/// statistics), each folded into its convolution (see the module documentation). Dropout is
/// already the identity off the autodiff device.
pub fn for_inference(net: &Net) -> Net {
    let mut net = net.valid();
    net.features = net.features.into_iter().map(fold_layer).collect();
    net
}

/// Fold the batch norm of a convolution block (and of every block inside a siamese tower).
fn fold_layer(layer: MapLayer) -> MapLayer {
    match layer {
        MapLayer::Conv(mut block) => {
            if let Some(norm) = block.norm.take() {
                block.conv = fold_into(block.conv, &norm);
            }
            MapLayer::Conv(block)
        }
        MapLayer::Siamese(mut tower) => {
            tower.layers = tower.layers.into_iter().map(fold_layer).collect();
            MapLayer::Siamese(tower)
        }
        other => other,
    }
}

/// The convolution that computes `norm(conv(x))` in eval mode: `w' = w·s`, `b' = (b − μ)·s + β`,
/// `s = γ / √(σ² + ε)`.
pub fn fold_into(mut conv: Conv2d, norm: &BatchNorm) -> Conv2d {
    let weight = conv.weight.val();
    let device = weight.device();
    let [filters, _, _, _] = weight.dims();
    let scale = norm.gamma.val().to_device(&device)
        / norm
            .running_var
            .value()
            .to_device(&device)
            .add_scalar(norm.epsilon)
            .sqrt();
    let bias = match &conv.bias {
        Some(b) => b.val(),
        None => Tensor::zeros([filters], &device),
    };
    let bias = (bias - norm.running_mean.value().to_device(&device)) * scale.clone()
        + norm.beta.val().to_device(&device);
    conv.weight = Param::from_tensor(weight * scale.reshape([filters, 1, 1, 1]));
    conv.bias = Some(Param::from_tensor(bias));
    conv
}

/// How many batch norms a network has (inside siamese towers too).
#[cfg(test)]
fn batch_norm_count(net: &Net) -> usize {
    fn count(layers: &[MapLayer]) -> usize {
        layers
            .iter()
            .map(|l| match l {
                MapLayer::Conv(b) => usize::from(b.norm.is_some()),
                MapLayer::Siamese(t) => count(&t.layers),
                _ => 0,
            })
            .sum()
    }
    count(&net.features)
}

#[cfg(test)]
mod tests {
    use burn::module::RunningState;
    use burn::optim::GradientsParams;
    use burn::tensor::{Device, TensorData};

    use super::*;
    use crate::bench::{data_batch, hashed_uniform};
    use crate::loss::{Loss, ToMetres};
    use crate::model::{Activation, InitSpec, LayerSpec, ModelSpec, Padding};
    use crate::optim::OptimSpec;
    use crate::train::{infer_device, train_device};

    /// `preset` built for `input` after `steps` SGD steps (batch 4) on the bench's data, so the
    /// batch norms' running statistics and γ, β have moved from their initial 0, 1, 1, 0.
    fn trained(preset: &str, input: [usize; 3], steps: usize) -> Net {
        let spec = ModelSpec::preset(preset).unwrap();
        let device = train_device();
        device.seed(7);
        let mut net = spec.build(input, 1, &device).unwrap();
        let mut optim = OptimSpec::Sgd {
            momentum: 0.9,
            nesterov: false,
            weight_decay: 0.0,
        }
        .build();
        let raw = ToMetres::identity(1, &device);
        let [c, h, w] = input;
        for k in 0..steps {
            let (x, y) = data_batch(&spec, input, 1, 4, k);
            let x = Tensor::<4>::from_data(TensorData::new(x, [4, c, h, w]), &device);
            let y = Tensor::<2>::from_data(TensorData::new(y, [4, 1]), &device);
            let loss = Loss::Mse.compute(net.forward(x), y, &raw);
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            net = optim.step(0.05, net, grads);
        }
        net
    }

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_into_vec::<f32>().unwrap()
    }

    /// Largest difference relative to the largest reference magnitude.
    fn relative_difference(got: &[f32], want: &[f32]) -> f64 {
        crate::compare::relative_difference(got, want, 1e-30) as f64
    }

    /// Random `batch × c × h × w` inputs on the inference device.
    fn random_input(seed: u32, batch: usize, input: [usize; 3]) -> Tensor<4> {
        let [c, h, w] = input;
        let x = hashed_uniform(seed, batch * c * h * w);
        Tensor::from_data(TensorData::new(x, [batch, c, h, w]), &infer_device())
    }

    #[test]
    fn folded_presets_match_eval_mode_after_training() {
        // The stereo preset at a lower height than its default 96 (the correlation needs the
        // 128-px width, the tower's crop 28 feature rows) to keep the test short; the layers
        // are the same.
        let cases: [(&str, [usize; 3], usize); 4] = [
            ("thesis-a", [1, 48, 128], 0),
            ("thesis-b", [3, 48, 128], 0),
            ("parallax", [2, 48, 64], 6),
            ("stereo", [2, 56, 128], 8),
        ];
        for (preset, input, norms) in cases {
            let net = trained(preset, input, 3);
            let reference = net.valid();
            let folded = for_inference(&net);
            assert_eq!(batch_norm_count(&reference), norms, "{preset}");
            assert_eq!(batch_norm_count(&folded), 0, "{preset}");
            assert!(!folded.features.is_empty());
            if norms > 0 {
                // The running statistics moved: a fold of the initial 0/1 statistics would be
                // a no-op and prove nothing.
                let MapLayer::Conv(b) = first_block(&reference) else {
                    unreachable!()
                };
                let var = values(b.norm.as_ref().unwrap().running_var.value());
                assert!(
                    var.iter().any(|v| (v - 1.0).abs() > 1e-3),
                    "{preset}: {var:?}"
                );
            }
            for seed in [11, 12] {
                let x = random_input(seed, 3, input);
                let want = values(reference.feature_maps(x.clone()));
                let got = values(folded.feature_maps(x.clone()));
                let d = relative_difference(&got, &want);
                assert!(d <= 1e-4, "{preset} feature maps: relative difference {d}");
                let want = values(reference.forward(x.clone()));
                let got = values(folded.forward(x));
                let d = relative_difference(&got, &want);
                assert!(d <= 1e-4, "{preset} outputs {got:?} vs {want:?}: {d}");
            }
        }
    }

    /// The first convolution block (inside the tower for the stereo preset).
    fn first_block(net: &Net) -> &MapLayer {
        match &net.features[0] {
            MapLayer::Siamese(t) => &t.layers[0],
            other => other,
        }
    }

    /// One 3×3 convolution with batch norm and no activation, whose batch norm has running
    /// variances as small as burn's ε and scales γ of the same order (so `s` is about 1 and β
    /// is as large as the normalised output): a fold that dropped β or ε would be far off.
    fn one_stage(bias: bool) -> (Net, [usize; 3]) {
        let device = infer_device();
        let spec = ModelSpec {
            layers: vec![LayerSpec::Conv {
                filters: 4,
                kernel: 3,
                stride: 1,
                padding: Padding::Same,
                activation: Activation::Linear,
                batch_norm: true,
            }],
            output_activation: Activation::Linear,
            init: InitSpec::Default,
        };
        let input = [2, 6, 7];
        device.seed(3);
        let mut net = spec.build(input, 1, &device).unwrap();
        let t = |v: [f32; 4]| Tensor::<1>::from_data(TensorData::new(v.to_vec(), [4]), &device);
        let MapLayer::Conv(b) = &mut net.features[0] else {
            unreachable!()
        };
        if !bias {
            b.conv.bias = None;
        }
        let n = b.norm.as_mut().unwrap();
        n.gamma = Param::from_tensor(t([0.002, -0.006, 0.009, 0.004]));
        n.beta = Param::from_tensor(t([0.7, -0.4, 1.1, 0.25]));
        n.running_mean = RunningState::new(t([0.1, -0.2, 0.3, 0.05]));
        n.running_var = RunningState::new(t([1e-5, 4e-5, 2e-5, 1e-4]));
        (net, input)
    }

    #[test]
    fn fold_keeps_beta_and_epsilon_with_and_without_a_bias() {
        for bias in [true, false] {
            let (net, input) = one_stage(bias);
            let x = random_input(21, 2, input);
            let want = values(net.valid().feature_maps(x.clone()));
            let got = values(for_inference(&net).feature_maps(x.clone()));
            let d = relative_difference(&got, &want);
            assert!(d <= 1e-4, "bias {bias}: relative difference {d}");

            // This comparison can fail: the same network with β = 0, or with ε ≈ 0, gives
            // outputs far from the reference.
            let mut no_beta = net.valid();
            let mut no_eps = net.valid();
            let MapLayer::Conv(b) = &mut no_beta.features[0] else {
                unreachable!()
            };
            let n = b.norm.as_mut().unwrap();
            n.beta = Param::from_tensor(Tensor::zeros([4], &Device::flex()));
            let MapLayer::Conv(b) = &mut no_eps.features[0] else {
                unreachable!()
            };
            b.norm.as_mut().unwrap().epsilon = 1e-12;
            let without_beta = values(no_beta.feature_maps(x.clone()));
            let without_eps = values(no_eps.feature_maps(x));
            assert!(
                relative_difference(&without_beta, &want) > 1e-2,
                "bias {bias}"
            );
            assert!(
                relative_difference(&without_eps, &want) > 1e-2,
                "bias {bias}"
            );
        }
    }

    #[test]
    fn folded_convolution_has_the_hand_computed_weights() {
        let (net, _) = one_stage(false);
        let MapLayer::Conv(b) = &net.valid().features[0] else {
            unreachable!()
        };
        let folded = fold_into(b.conv.clone(), b.norm.as_ref().unwrap());
        let w = values(b.conv.weight.val());
        let w2 = values(folded.weight.val());
        let b2 = values(folded.bias.unwrap().val());
        let (gamma, beta) = ([0.002f64, -0.006, 0.009, 0.004], [0.7f64, -0.4, 1.1, 0.25]);
        let (mean, var) = ([0.1f64, -0.2, 0.3, 0.05], [1e-5f64, 4e-5, 2e-5, 1e-4]);
        let per_filter = w.len() / 4;
        for o in 0..4 {
            let s = gamma[o] / (var[o] + 1e-5).sqrt();
            // No bias before: b' = −μ·s + β.
            let want_bias = -mean[o] * s + beta[o];
            assert!((b2[o] as f64 - want_bias).abs() <= 1e-4 * want_bias.abs().max(1.0));
            for i in o * per_filter..(o + 1) * per_filter {
                let want = w[i] as f64 * s;
                assert!((w2[i] as f64 - want).abs() <= 1e-5 * want.abs().max(1e-3));
            }
        }
    }
}
