//! Throughput of the thesis networks on this machine (train step and inference, batch 20).

use std::time::Instant;

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::tensor::{Distribution, Tensor};
use serde::Serialize;

use crate::Result;
use crate::loss::Loss;
use crate::model::{ModelSpec, Net};
use crate::optim::OptimSpec;
use crate::train::{infer_device, train_device};

/// Samples per second of one network.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Throughput {
    /// Forward + backward + SGD step.
    pub train_samples_per_s: f64,
    /// Forward only, no autodiff.
    pub infer_samples_per_s: f64,
}

/// Measure a preset on random inputs of `[c, h, w]` with `outputs` targets: `warmup` untimed
/// then `iters` timed batches of `batch`. Image decoding is not included.
pub fn measure(
    preset: &str,
    input: [usize; 3],
    outputs: usize,
    batch: usize,
    warmup: usize,
    iters: usize,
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
    let x = Tensor::<4>::random([batch, c, h, w], Distribution::Default, &device);
    let y = Tensor::<2>::random([batch, outputs], Distribution::Default, &device);
    let ones = Tensor::<2>::ones([1, outputs], &device);
    let zeros = Tensor::<2>::zeros([1, outputs], &device);
    let mut step = |net: Net| {
        let loss = Loss::Mse.compute(
            net.forward(x.clone()),
            y.clone(),
            ones.clone(),
            zeros.clone(),
        );
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        let net = optim.step(0.001, net, grads);
        let _ = loss.into_scalar::<f32>();
        net
    };
    for _ in 0..warmup {
        net = step(net);
    }
    let t = Instant::now();
    for _ in 0..iters {
        net = step(net);
    }
    let train = (iters * batch) as f64 / t.elapsed().as_secs_f64();

    let plain = infer_device();
    let valid = net.valid();
    let xi = Tensor::<4>::random([batch, c, h, w], Distribution::Default, &plain);
    for _ in 0..warmup {
        let _ = valid.forward(xi.clone()).into_data();
    }
    let t = Instant::now();
    for _ in 0..iters {
        let _ = valid.forward(xi.clone()).into_data();
    }
    let infer = (iters * batch) as f64 / t.elapsed().as_secs_f64();
    Ok(Throughput {
        train_samples_per_s: train,
        infer_samples_per_s: infer,
    })
}
